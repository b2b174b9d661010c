"""Constraint families.  Each writes its QP part, two-sided rows ``lo <= E u <= hi``, every cycle.

A family declares its rows once (``names``, one label per row, a fixed count) and in each cycle
fills the block of the stage-1 problem that ``control/qp.py``'s ``QpLayout`` hands it (views, so
nothing is allocated or stacked per cycle).  It reads the cycle's ``RowContext`` (one kinematics
snapshot, nothing recomputed) and owns nothing else: what it latches during a statement (the
visibility constraint released once the object came near) lives in the context's ``RunState``,
which the caller keeps for the statement.  A family with nothing to say this cycle (the visibility
constraint released) writes free rows (E = 0, ±inf).

A family also says what it needs and checks itself: ``needs`` names the robot frames (any link of
the model) its rows read, which the snapshot then carries, and ``check(truth)`` measures it
against the plant's ground truth over a statement's rows (``GroundTruth``: the simulator's in a
simulated run, the measured state under ``rl.Executor``), returning the ``Violation`` s found.
The recorder calls every family's check the same way, so a new family is checked against the
real plant with no change to the recorder (``runtime/recorder.py``).

Per-cycle value types in the control path (``RowContext``, ``Snapshot``, ``Command``, ...) are
slotted dataclasses, not frozen ones: a frozen ``__init__`` costs about 0.1 µs per field.  They are
treated as immutable all the same.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Mapping, Protocol, runtime_checkable

import numpy as np

from reactive_lang.control.qp import Block

if TYPE_CHECKING:  # the pinocchio model: the rows only read a snapshot of it
    from reactive_lang.robot.model import Snapshot


@dataclass(slots=True)
class RunState:
    """What the constraint families of one statement latch, kept by the caller for the statement
    and passed to every cycle (``Controller.step(meas, plan, run)``, ``RowContext.run``).

    Attributes:
        released: names of the families released for the rest of the statement: they write free
            rows from then on (``visibility``, and the line-of-sight rows with it, once the object
            came nearer than the constraint's ``near_m``).
        labels: what a row of a family whose rows change meaning from cycle to cycle stands for
            this cycle: row label -> name (the obstacle rows: ``obstacle_0`` ->
            ``obstacle:post/hand/palm``); the controller reports active rows by these names.
    """

    released: set[str] = field(default_factory=set)
    labels: dict[str, str] = field(default_factory=dict)

    def release(self, name: str) -> None:
        """Release family ``name`` for the rest of the statement."""
        self.released.add(name)

    def is_released(self, name: str) -> bool:
        return name in self.released


@dataclass(slots=True)
class RowContext:
    """What a constraint may read in one cycle.

    Attributes:
        snapshot: the robot's kinematics and dynamics at (q_k, q̇_k).
        period: control period T_s [s].
        bias: the torque the motors must add to B u + τ_f [N·m], shape (n,): h(q, q̇), less the
            estimated external torque where the controller compensates it (torque mode).
        nominal: uncertainty bounds set to zero (``--nominal`` / ``\\nominal``).
        features: each scene object's measured image features by name (``vision.camera.Features``,
            None while not detected; the mapping None without a camera): a family reads the object
            it was given (``Visibility.of``).
        tracking: measured minus commanded position of each snapshot frame [m], shape (F, 3) in
            ``snapshot.frame_names`` order (position mode: the axis controller's tracking error,
            e.g. its deflection under a push), or None.
        joint_tracking: measured minus commanded joint position [rad] and velocity [rad/s],
            shape (2, n) (position mode), or None.
        margins: filled by the families: name -> current margin of a constrained quantity (SI
            units or px, >= 0 inside), for the log.
        return_speed: the statement's linear speed limit [m/s]: the fastest a task-space
            constraint may bring a frame back that is beyond its limit (a wall the arm starts
            behind, or was pushed across); ``inf``: maximum braking without end.
        run: the statement's run state (latches); a fresh one unless the caller passes the
            statement's (the runners do), so that a family never keeps run state itself.
    """

    snapshot: Snapshot
    period: float
    bias: np.ndarray
    nominal: bool = False
    features: Mapping[str, object] | None = None
    tracking: np.ndarray | None = None
    joint_tracking: np.ndarray | None = None
    margins: dict[str, float] = field(default_factory=dict)
    return_speed: float = np.inf
    run: RunState = field(default_factory=RunState)


@dataclass(frozen=True)
class Violation:
    """A declared constraint or a joint limit the measured plant broke during a statement.

    Attributes:
        constraint: what was broken, in words (``wall y >= -0.4 (line 3)``, ``joint position limit``,
            ``joint velocity limit``, ``image border``).
        link: the frame, object or joint that broke it (``tcp``, ``elbow``, ``held ball``,
            ``joint3``, ``camera``).
        amount: how far at worst, in ``unit``.
        unit: ``mm``, ``rad``, ``%`` (over the limit) or ``px``.
        t: when it first happened [s].
    """

    constraint: str
    link: str
    amount: float
    unit: str
    t: float

    def text(self) -> str:
        return f"{self.link} broke the {self.constraint} by {self.amount:.3g} {self.unit} at t = {self.t:.3f} s"


def first_breach(constraint: str, link: str, margin: np.ndarray, t: np.ndarray, scale: float = 1e3,
                 unit: str = "mm") -> Violation | None:
    """The ``Violation`` of a margin (K,) that must stay >= 0 over rows at times ``t`` [s] (K,):
    its worst depth (``-scale`` times the least margin, in ``unit``) and the time of the first row
    below 0; None when there was none (NaN rows do not count)."""
    bad = margin < 0
    if not np.any(bad):
        return None
    return Violation(constraint, link, -scale * float(margin[bad].min()), unit, float(t[np.argmax(bad)]))


class GroundTruth(Protocol):
    """What the plant really did over one statement's rows, for the families' checks
    (``Checked.check``): the recorder's log in a simulated run, the measured rows under
    ``rl.Executor``.

    Attributes:
        t: each row's time [s], shape (K,).
    """

    t: np.ndarray

    def column(self, key: str) -> np.ndarray | None:
        """A log column over the rows (DESIGN.md keys: ``q`` (K, n), ``visibility_active`` (K,),
        ...), None where this truth has none."""

    def positions(self, frame: str) -> np.ndarray:
        """The true world position [m] (K, 3) of a frame: ``tcp``, ``elbow`` or ``tool`` as
        programs name them (the log's ``*_pos`` columns), or any frame or link of the robot's
        model (a site or body of its MJCF: the plant's kinematics at each row's true joints)."""

    def poses(self, frames: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
        """The true world poses of frames or links (F,) of the robot's model at each row (the
        plant's kinematics at the row's true joints, and in a simulated run its fingers at the
        row's opening): positions [m] (K, F, 3) and rotation matrices (K, F, 3, 3), world from
        frame."""

    def gaps(self, part: str, other: str, rows: np.ndarray, reach: float) -> np.ndarray | None:
        """The plant's own distance [m] between the surfaces of ``part`` (a body of the robot:
        its geoms; ``held(<object>)``: the object) and ``other`` (an obstacle's name, or
        ``table``) at the rows ``rows`` (R,) int (negative: they overlap; ``reach`` [m] where
        farther), by its own geometry; None where the truth has none of them (``rl.Executor``:
        the caller's world is not known to it)."""

    def boxes(self, frame: str) -> tuple[np.ndarray, np.ndarray] | None:
        """The lowest and highest world coordinates [m] (K, 3) each that ``frame`` took over the
        physics steps of each row's cycle (NaN: a row whose cycle was not stepped), or None where
        the truth has no steps of it (a frame checked per row)."""

    def object_pos(self, name: str) -> np.ndarray | None:
        """The named scene object's true centre [m] (K, 3), None without such an object."""

    def held(self, name: str) -> np.ndarray:
        """Whether the gripper held the named object in each row (K,) bool."""


@runtime_checkable
class Checked(Protocol):
    """A constraint family that checks itself against the plant (module docstring).

    Attributes:
        needs: the robot frames (model names: sites, bodies) its rows read; the snapshot carries
            them (``Plan.needs``).
    """

    needs: tuple[str, ...]

    def check(self, truth: GroundTruth) -> list[Violation]:
        """What the plant broke of this family over ``truth``'s rows, in the order found."""
        ...


class Constraint(Protocol):
    """A constraint family instance.

    Attributes:
        name: the family's label.
        names: one label per row (the row count is fixed for the family's lifetime).
        soft_weight: 0 for a hard family; otherwise the weight of its rows' violation when the
            constraints conflict and the controller relaxes them (``qp.elastic``): the larger, the
            later it gives way.  Joint and torque limits are hard; walls (1e4) outrank visibility
            (1e2), which outranks the task's velocity and acceleration limits (1).
    """

    name: str
    names: tuple[str, ...]
    soft_weight: float

    def fill(self, ctx: RowContext, block: Block) -> bool:
        """Write this cycle's rows into ``block``; return False when a robust bound could not be
        kept from the current state (the family is then reported as unrecoverable)."""
        ...


def free_rows(block: Block) -> None:
    """Make a block's rows inactive (E = 0, lo = -inf, hi = inf)."""
    block.E[:] = 0.0
    block.lo[:] = -np.inf
    block.hi[:] = np.inf
