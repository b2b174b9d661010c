"""Task-space velocity (8g) and acceleration (8h) bounds on the TCP."""

from __future__ import annotations

import numpy as np

from reactive_lang.control.constraints import RowContext
from reactive_lang.control.qp import Block
from reactive_lang.jit import njit

_AXES = ("x", "y", "z", "rx", "ry", "rz")


@njit(cache=True)
def _velocity_rows(jac, jdqd, qd, T, xd_max, brake_acc, E, lo, hi):
    """Rows lo <= E u <= hi of (8g): E = T J (m, n), the task velocity at k+1 less its part
    T J u within ±xd_max (m,), and no tighter than braking at ``brake_acc`` (m,) for one period.

    Args:
        jac: J (m, n); jdqd: J̇q̇ (m,); qd: q̇ (n,); T: period [s].
        E, lo, hi: out, (m, n), (m,), (m,).
    """
    for r in range(jac.shape[0]):
        xd = T * jdqd[r]
        for j in range(jac.shape[1]):
            E[r, j] = T * jac[r, j]
            xd += jac[r, j] * qd[j]
        slack = T * brake_acc[r]  # the most one period of braking may ask for
        lo[r] = min(-xd_max[r] - xd, slack)
        hi[r] = max(xd_max[r] - xd, -slack)


@njit(cache=True)
def _acceleration_rows(jac, jdqd, xdd_max, E, lo, hi):
    """Rows lo <= E u <= hi of (8h): E = J (m, n), lo, hi = ∓xdd_max - J̇q̇ (m,); jdqd and xdd_max (m,)."""
    for r in range(jac.shape[0]):
        E[r, :] = jac[r, :]
        lo[r] = -xdd_max[r] - jdqd[r]
        hi[r] = xdd_max[r] - jdqd[r]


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
    soft_weight = 1.0

    def __init__(self, xd_max: np.ndarray, xdd_max: np.ndarray, frame: str = "tcp", brake: float = 0.5):
        self.xd_max = np.asarray(xd_max, float)
        self.xdd_max = np.asarray(xdd_max, float)
        self.frame = frame
        self.brake = brake
        self._brake_acc = brake * self.xdd_max
        self.names = tuple(f"{frame}_vel_{a}" for a in _AXES)

    def fill(self, ctx: RowContext, block: Block) -> bool:
        s, T = ctx.snapshot, ctx.period
        k = s.index(self.frame)
        _velocity_rows(s.jac[k], s.jdot_qdot[k], s.qd, T, self.xd_max, self._brake_acc,
                       block.E, block.lo, block.hi)
        return True


class TaskAcceleration:
    """-ẍmax <= J̇q̇ + J u <= ẍmax for the TCP (8h).

    Args:
        xdd_max: [m/s² ×3, rad/s² ×3], shape (6,).
        frame: the task frame (default ``tcp``).
    """

    name = "task_acceleration"
    soft_weight = 1.0

    def __init__(self, xdd_max: np.ndarray, frame: str = "tcp"):
        self.xdd_max = np.asarray(xdd_max, float)
        self.frame = frame
        self.names = tuple(f"{frame}_acc_{a}" for a in _AXES)

    def fill(self, ctx: RowContext, block: Block) -> bool:
        s = ctx.snapshot
        k = s.index(self.frame)
        _acceleration_rows(s.jac[k], s.jdot_qdot[k], self.xdd_max, block.E, block.lo, block.hi)
        return True
