"""The gripper over a run: the command its fingers follow, what they hold, and how a grip is judged.

One ``Hand`` lives as long as a run (the session's, the executor's).  The gripper statements
(``Open``, ``Close``, ``Grasp``, ``Release``: ``reactive_lang/statements``) set its ``command``;
every runner's ``Drive`` carries that command to the plant, so the fingers keep the last one while
other statements move the arm.  A grasp that holds puts the object's mass into the controller's
model (``RobotModel.set_payload``: the dynamics, the torque limits' rows, the force observer); a
held object that slips out (the fingers close past where they gripped it) is a ``drop``, and the
running statement fails (``runtime/runners.py``).  Everything is judged from what a gripper
measures, its opening and its servo force (``GripperReading``), never from the simulator's truth.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

import numpy as np

from reactive_lang.robot.geometry import HeldObject
from reactive_lang.robot.spec import GripperCommand, GripperSpec

if TYPE_CHECKING:  # the model the payload goes into (pinocchio: loaded by the run, not the compiler)
    from reactive_lang.robot.model import RobotModel

#: The grip force of ``Close`` and ``Grasp`` without ``\force`` [N] (per finger).
DEFAULT_FORCE_N = 20.0
#: The fingers' speed without ``\speed`` (the opening's rate) [m/s].
DEFAULT_SPEED = 0.1
#: A grasp holds when the fingers stopped no narrower than this fraction of the object's width
#: across them (narrower: they closed past it, a miss) ...
GRIP_WIDTH_FRACTION = 0.8
#: ... and push with at least this fraction of the commanded force (the object resists them).
GRIP_FORCE_FRACTION = 0.6
#: A held object is lost once the fingers close this much past where they gripped it [m].
SLIP_M = 0.006
#: The fingers have settled when their opening changed by less than this ...
SETTLE_M = 2e-4
#: ... over this long [s].
SETTLE_S = 0.1


@dataclass(frozen=True)
class GripperReading:
    """What the gripper measures at one cycle.

    Attributes:
        width: the opening between the pads [m].
        force: the fingers' servo force [N] (their mean magnitude).
    """

    width: float
    force: float


@dataclass(frozen=True)
class ObjectInfo:
    """What the run knows of a scene object that the gripper may take.

    Attributes:
        width: its extent across the fingers [m] (a sphere's diameter).
        mass: its mass [kg].
        radius: the radius of the sphere that stands for its inertia [m].
        across: a box's axis the fingers close along, as its angle from the box's x axis about
            world z [rad] (0: x, π/2: y, the narrower side's); NaN for a round object (any).
    """

    width: float
    mass: float
    radius: float
    across: float = math.nan


class Settle:
    """Whether the fingers have come to rest: their opening moved less than ``SETTLE_M`` over the
    last ``SETTLE_S``.

    Args:
        period: the control period [s].
    """

    def __init__(self, period: float) -> None:
        self._widths: deque = deque(maxlen=max(2, int(round(SETTLE_S / period)) + 1))

    def __call__(self, reading: GripperReading | None) -> bool:
        if reading is None:
            return True
        self._widths.append(reading.width)
        full = len(self._widths) == self._widths.maxlen
        return full and max(self._widths) - min(self._widths) < SETTLE_M


class Hand:
    """The run's gripper: the command in force and the object held.

    Args:
        spec: the robot's gripper (actuated).
        robot: the controller's model (the payload goes into it).
        objects: what the run knows of a named object, None for a name it does not know.

    Attributes:
        command: what the fingers do now (``Drive.gripper``).
        held: the name of the object held, or None.
        held_width: the opening at which the grip was confirmed [m] (NaN when nothing is held).
        held_object: the held object as the obstacle rows keep it clear of the obstacles (a
            sphere on the TCP, ``robot.geometry.HeldObject``), None when nothing is held.
    """

    def __init__(self, spec: GripperSpec, robot: RobotModel, objects: Callable[[str], ObjectInfo | None]) -> None:
        self.spec, self.robot, self.objects = spec, robot, objects
        self.command = GripperCommand(float(sum(spec.opening)), DEFAULT_FORCE_N, DEFAULT_SPEED)
        self.held: str | None = None
        self.held_width = math.nan
        self.held_object: HeldObject | None = None

    def move(self, width: float, force: float | None = None, speed: float | None = None) -> GripperCommand:
        """Command an opening [m] (clipped to the gripper's range), a force [N] and a speed [m/s]
        (None: the defaults); returns the command."""
        width = min(max(width, float(sum(self.spec.lower))), self.spec.max_width)
        self.command = GripperCommand(width, min(force or DEFAULT_FORCE_N, self.spec.force_max),
                                      speed or DEFAULT_SPEED)
        return self.command

    def grip(self, name: str, reading: GripperReading | None, centre: np.ndarray) -> str | None:
        """Judge a closed grip on ``name``, whose centre is at ``centre`` in the TCP frame [m] (3,):
        hold it (its mass into the model, its sphere into ``held_object``) and return None, or the
        reason it is not held (a miss)."""
        info = self.objects(name)
        if reading is None or info is None:
            return f"cannot confirm the grip on {name}: no gripper reading" if reading is None else \
                f"unknown object {name}"
        if reading.width < GRIP_WIDTH_FRACTION * info.width:
            return (f"missed {name}: the fingers closed to {1e3 * reading.width:.1f} mm, the object is "
                    f"{1e3 * info.width:.0f} mm wide (nothing between them)")
        if reading.force < GRIP_FORCE_FRACTION * self.command.force:
            return (f"no grip on {name}: the fingers stopped at {1e3 * reading.width:.1f} mm pushing only "
                    f"{reading.force:.1f} N of the {self.command.force:g} N commanded")
        self.held, self.held_width = name, reading.width
        self.held_object = HeldObject(name, np.asarray(centre, float).copy(), float(info.radius))
        self.robot.set_payload(info.mass, radius=info.radius)
        return None

    def slipped(self, reading: GripperReading | None) -> str | None:
        """The reason the held object is lost (the fingers closed ``SLIP_M`` past the grip), or None."""
        if self.held is None or reading is None or reading.width >= self.held_width - SLIP_M:
            return None
        return (f"dropped {self.held}: the fingers closed from {1e3 * self.held_width:.1f} mm to "
                f"{1e3 * reading.width:.1f} mm")

    def let_go(self) -> None:
        """Nothing is held any more (released or dropped): the payload leaves the model."""
        self.held, self.held_width, self.held_object = None, math.nan, None
        self.robot.set_payload(0.0)
