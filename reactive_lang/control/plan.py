"""The motion plan of one statement: what the controller executes (built by the runtime from a
compiled statement)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from reactive_lang.control.constraints import Constraint
from reactive_lang.control.otg import MotionLimits
from reactive_lang.control.path import Arc
from reactive_lang.robot.spec import TCP
from reactive_lang.robot.tool import Tool

#: Task-space defaults for a Panda-sized arm (well inside its 1.7 m/s, 13 m/s² Cartesian limits).
DEFAULT_SPEED = 0.5  # m/s
DEFAULT_ACCEL = 2.0  # m/s²
DEFAULT_JERK = 20.0  # m/s³
DEFAULT_ANG_SPEED = 1.0  # rad/s
DEFAULT_ANG_ACCEL = 4.0  # rad/s²
DEFAULT_ANG_JERK = 40.0  # rad/s³
#: Statement completion tolerances.
POS_TOLERANCE = 1e-3  # m
ROT_TOLERANCE = 0.01  # rad
JOINT_TOLERANCE = 2e-3  # rad


#: The Cartesian plan's coordinates (x, y, z, rx, ry, rz): the TCP position and orientation, each
#: limited by the norm of its velocity, acceleration and jerk (``otg.MotionLimits.norm_groups``).
CARTESIAN_NORM_GROUPS = ((0, 1, 2), (3, 4, 5))


def cartesian_limits(speed: float = DEFAULT_SPEED, accel: float = DEFAULT_ACCEL, jerk: float = DEFAULT_JERK,
                     ang_speed: float = DEFAULT_ANG_SPEED, ang_accel: float | None = None,
                     ang_jerk: float | None = None) -> MotionLimits:
    """OTG limits of a Cartesian move: norms of the TCP's linear and angular motion.

    Args:
        speed: TCP speed |ṗ| [m/s] (``\\speed``).
        accel: TCP acceleration |p̈| [m/s²] (``\\accel``).
        jerk: TCP jerk norm [m/s³].
        ang_speed: angular speed of the tool |ω| [rad/s] (``\\orientation-speed``).
        ang_accel, ang_jerk: angular acceleration [rad/s²] and jerk [rad/s³]; default: the
            defaults' ratio to the angular speed (4 rad/s² and 40 rad/s³ at 1 rad/s).

    Raises:
        ValueError: a limit that is not finite and positive.
    """
    if ang_accel is None:
        ang_accel = DEFAULT_ANG_ACCEL * ang_speed / DEFAULT_ANG_SPEED
    if ang_jerk is None:
        ang_jerk = DEFAULT_ANG_JERK * ang_speed / DEFAULT_ANG_SPEED
    for name, value in (("speed", speed), ("accel", accel), ("jerk", jerk), ("ang_speed", ang_speed),
                        ("ang_accel", ang_accel), ("ang_jerk", ang_jerk)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be finite and positive, got {value!r}")
    return MotionLimits(
        v_max=np.array([speed] * 3 + [ang_speed] * 3, dtype=float),
        a_max=np.array([accel] * 3 + [ang_accel] * 3, dtype=float),
        j_max=np.array([jerk] * 3 + [ang_jerk] * 3, dtype=float),
        norm_groups=CARTESIAN_NORM_GROUPS,
    )


def joint_motion_limits(qd_max: np.ndarray, qdd_max: np.ndarray, fraction: float = 0.5,
                        accel_fraction: float | None = None) -> MotionLimits:
    """OTG limits of a joint-space move: a fraction of the robot's capability, per joint.

    Args:
        qd_max, qdd_max: the robot's joint velocity [rad/s] and acceleration [rad/s²] limits (n,).
        fraction: share of ``qd_max`` the move may use, in (0, 1] (MoveJ's speed override;
            default one half).
        accel_fraction: share of ``qdd_max`` (acceleration, and jerk 10 × that), in (0, 1];
            default: ``fraction``.

    Raises:
        ValueError: a fraction outside (0, 1].
    """
    if accel_fraction is None:
        accel_fraction = fraction
    for name, value in (("fraction", fraction), ("accel_fraction", accel_fraction)):
        if not (math.isfinite(value) and 0.0 < value <= 1.0):
            raise ValueError(f"{name} must be in (0, 1], got {value!r}")
    qdd = accel_fraction * np.asarray(qdd_max, float)
    return MotionLimits(fraction * np.asarray(qd_max, float), qdd, 10.0 * qdd)


@dataclass(frozen=True)
class CartesianTarget:
    """TCP goal: position [m] (3,) and orientation world_R_tcp (3, 3)."""

    pos: np.ndarray
    rot: np.ndarray


@dataclass(frozen=True)
class JointTarget:
    """Joint-space goal [rad], shape (n,)."""

    q: np.ndarray


@dataclass(frozen=True)
class Compliance:
    """Admittance filter parameters (eq. 13): mass M [kg] and damping D [N·s/m] per task axis."""

    mass: np.ndarray = field(default_factory=lambda: np.ones(3))
    damping: np.ndarray = field(default_factory=lambda: np.full(3, 20.0))


@dataclass(frozen=True)
class Plan:
    """One statement, compiled.

    Attributes:
        target: Cartesian (TCP) or joint goal.
        limits: OTG limits (6 DOF for Cartesian, n for joint goals).
        xd_max, xdd_max: QP task velocity/acceleration bounds (8g, 8h) [m/s, rad/s; m/s², rad/s²].
        constraints: sensor/task constraints (8i): walls, visibility.
        nominal: robust tightening off for this statement.
        compliance: admittance parameters, or None for a stiff move.
        path: the circular arc a Cartesian move follows to its target (``MoveC``), or None: the
            straight line.
        time_scale: a Cartesian move's time-scaling to what the joints can follow
            (``timing.path_time_scale``, >= 1), computed where the statement is lowered; None:
            the controller computes it on the plan's first cycle (a plan made while a statement
            runs: a hold, a brake).
        tool: the active tool (``\\tool=``), or None for the robot's TCP: a Cartesian target,
            the task limits, the walls on the TCP and the admittance are all on its frame.
    """

    target: CartesianTarget | JointTarget
    limits: MotionLimits
    xd_max: np.ndarray = field(default_factory=lambda: np.array([1.0] * 3 + [2.0] * 3))
    xdd_max: np.ndarray = field(default_factory=lambda: np.array([6.0] * 3 + [12.0] * 3))
    constraints: tuple[Constraint, ...] = ()
    nominal: bool = False
    compliance: Compliance | None = None
    path: Arc | None = None
    time_scale: float | None = None
    tool: Tool | None = None

    @property
    def frame(self) -> str:
        """The controlled frame: the active tool's, or the TCP (``tcp``)."""
        return TCP if self.tool is None else self.tool.frame

    def controlled(self, tcp_pos: np.ndarray, tcp_rot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The controlled frame's pose from the TCP's [m] (3,), (3, 3): the tool's, or the TCP's
        itself."""
        return (tcp_pos, tcp_rot) if self.tool is None else self.tool.point(tcp_pos, tcp_rot)

    @property
    def is_cartesian(self) -> bool:
        return isinstance(self.target, CartesianTarget)

    @property
    def return_speed(self) -> float:
        """The TCP speed limit of this statement [m/s] (a joint-space move: the default one): how
        fast a constraint brings back a frame that is beyond its limit."""
        return float(self.limits.v_max[0]) if self.is_cartesian else DEFAULT_SPEED
