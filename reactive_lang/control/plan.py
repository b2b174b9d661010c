"""The motion plan of one statement: what the compiler produces and the controller executes."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from reactive_lang.control.constraints import Constraint
from reactive_lang.control.otg import MotionLimits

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


def cartesian_limits(speed: float = DEFAULT_SPEED, accel: float = DEFAULT_ACCEL,
                     jerk: float = DEFAULT_JERK) -> MotionLimits:
    """OTG limits for (x, y, z, rx, ry, rz); angular limits keep their defaults' ratio to linear."""
    s = speed / DEFAULT_SPEED
    a = accel / DEFAULT_ACCEL
    return MotionLimits(
        v_max=np.array([speed] * 3 + [DEFAULT_ANG_SPEED * s] * 3),
        a_max=np.array([accel] * 3 + [DEFAULT_ANG_ACCEL * a] * 3),
        j_max=np.array([jerk] * 3 + [DEFAULT_ANG_JERK * jerk / DEFAULT_JERK] * 3),
    )


def joint_motion_limits(qd_max: np.ndarray, qdd_max: np.ndarray, fraction: float = 0.5) -> MotionLimits:
    """OTG limits for a joint-space move: a fraction of the robot's capability."""
    return MotionLimits(fraction * np.asarray(qd_max), fraction * np.asarray(qdd_max),
                        10.0 * fraction * np.asarray(qdd_max))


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
    """

    target: CartesianTarget | JointTarget
    limits: MotionLimits
    xd_max: np.ndarray = field(default_factory=lambda: np.array([1.0] * 3 + [2.0] * 3))
    xdd_max: np.ndarray = field(default_factory=lambda: np.array([6.0] * 3 + [12.0] * 3))
    constraints: tuple[Constraint, ...] = ()
    nominal: bool = False
    compliance: Compliance | None = None

    @property
    def is_cartesian(self) -> bool:
        return isinstance(self.target, CartesianTarget)
