"""Task-space velocity (8g) and acceleration (8h) bounds on the TCP."""

from __future__ import annotations

import numpy as np

from reactive_lang.control.constraints import RowContext, Rows

_AXES = ("x", "y", "z", "rx", "ry", "rz")


class TaskVelocity:
    """-ẋmax <= J q̇ + T (J̇q̇ + J u) <= ẋmax for the TCP (8g).

    From a state already beyond the bound (a push, a joint stop) the row asks for braking at
    ``brake`` × the acceleration bound rather than for the one-step jump back that no admissible
    input can give, so the QP stays feasible and the excess decays.

    Args:
        xd_max: [m/s ×3, rad/s ×3], shape (6,).
        xdd_max: the task acceleration bound (8h), shape (6,).
        frame: the task frame (default ``tcp``).
        brake: fraction of xdd_max used to come back within the bound.
    """

    name = "task_velocity"

    def __init__(self, xd_max: np.ndarray, xdd_max: np.ndarray, frame: str = "tcp", brake: float = 0.5):
        self.xd_max = np.asarray(xd_max, float)
        self.xdd_max = np.asarray(xdd_max, float)
        self.frame = frame
        self.brake = brake
        self._names = tuple(f"{frame}_vel_{a}" for a in _AXES)

    def rows(self, ctx: RowContext) -> Rows:
        f, T = ctx.snapshot.frame(self.frame), ctx.period
        xd = f.jac @ ctx.snapshot.qd + T * f.jdot_qdot
        slack = T * self.brake * self.xdd_max
        return Rows(T * f.jac, np.minimum(-self.xd_max - xd, slack), np.maximum(self.xd_max - xd, -slack),
                    self._names)


class TaskAcceleration:
    """-ẍmax <= J̇q̇ + J u <= ẍmax for the TCP (8h).

    Args:
        xdd_max: [m/s² ×3, rad/s² ×3], shape (6,).
        frame: the task frame (default ``tcp``).
    """

    name = "task_acceleration"

    def __init__(self, xdd_max: np.ndarray, frame: str = "tcp"):
        self.xdd_max = np.asarray(xdd_max, float)
        self.frame = frame
        self._names = tuple(f"{frame}_acc_{a}" for a in _AXES)

    def rows(self, ctx: RowContext) -> Rows:
        f = ctx.snapshot.frame(self.frame)
        return Rows(f.jac, -self.xdd_max - f.jdot_qdot, self.xdd_max - f.jdot_qdot, self._names)
