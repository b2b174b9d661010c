"""Joint position/velocity/acceleration bounds (8e) and torque bounds (8d, 8f, eq. 29)."""

from __future__ import annotations

import numpy as np
from numba import njit

from reactive_lang.control.bounds import NOMINAL, JointLimitBounds, Uncertainty, torque_bounds
from reactive_lang.control.constraints import RowContext
from reactive_lang.control.qp import Block
from reactive_lang.robot.model import JointLimits


class JointBox:
    """u_inf <= u <= u_sup from the robust joint-space invariant bounds (eq. 3, Section 5).

    Written into the problem's simple bounds (the layout's ``box``, E = I).

    In position mode the controller plans on the commanded state and the real joint sits off it by
    the axis controller's tracking error (``RowContext.joint_tracking``; a push makes a joint run
    ahead of its command).  The bounds then hold at both states: at the measured one, so the real
    joint stays within its limits while the error lasts, and at the commanded one, which the real
    joint converges to (a lagging joint catches up: the measured state alone let the command past
    the limit).  Where the two intervals do not meet, the measured state's wins; the error's change
    over one period is left to the uncertainty box.

    Args:
        limits: the robot's joint limits.
        period: control period [s].
        unc: uncertainty of the joint positions/velocities (encoders, discretisation).
        variant: ``"tightened"`` or ``"paper"``.
    """

    name = "joint"

    def __init__(self, limits: JointLimits, period: float, unc: Uncertainty, variant: str = "tightened"):
        self.limits = limits
        self._robust = JointLimitBounds(limits.q_min, limits.q_max, limits.qd_max, limits.qdd_max,
                                        period, unc, variant=variant)
        self._nominal = JointLimitBounds(limits.q_min, limits.q_max, limits.qd_max, limits.qdd_max,
                                         period, NOMINAL, variant=variant)
        self.names = tuple(f"joint{i + 1}" for i in range(len(limits.q_min)))
        n = len(limits.q_min)
        self._state = np.empty((2, n))  # the real joint state
        self._real = np.empty((2, n))  # the bounds at it

    def fill(self, ctx: RowContext, block: Block) -> bool:
        s = ctx.snapshot
        bounds = self._nominal if ctx.nominal else self._robust
        ok = bounds.into(s.q, s.qd, block.lo, block.hi)
        if ctx.joint_tracking is None:
            return ok
        q, qd = np.add(s.q, ctx.joint_tracking[0], out=self._state[0]), np.add(s.qd, ctx.joint_tracking[1],
                                                                                 out=self._state[1])
        lo, hi = self._real
        ok = bounds.into(q, qd, lo, hi) and ok
        _intersect(block.lo, block.hi, lo, hi)
        return ok


@njit(cache=True)
def _intersect(lo, hi, lo2, hi2):
    """[lo, hi] ∩ [lo2, hi2] in place, per element; [lo2, hi2] where they do not meet."""
    for i in range(lo.shape[0]):
        a, b = max(lo[i], lo2[i]), min(hi[i], hi2[i])
        if a <= b:
            lo[i], hi[i] = a, b
        else:
            lo[i], hi[i] = lo2[i], hi2[i]


class TorqueRows:
    """-tau_max <= B u + h + tau_f <= tau_max for every friction in its band (eqs. 8d, 8f, 28),
    with h the context's bias (less the compensated external torque, in torque mode).

    The lower row is -tau_max - tau_f,min, not the paper's -tau_max + tau_f,min (see
    ``bounds.torque_bounds``).
    """

    name = "torque"
    soft_weight = 0.0

    def __init__(self, tau_max: np.ndarray):
        self.tau_max = np.asarray(tau_max, float)
        self.names = tuple(f"torque{i + 1}" for i in range(len(self.tau_max)))

    def fill(self, ctx: RowContext, block: Block) -> bool:
        s = ctx.snapshot
        lo_f, hi_f = (s.friction, s.friction) if ctx.nominal else (s.friction_min, s.friction_max)
        inf, sup = torque_bounds(self.tau_max, lo_f, hi_f)
        block.E[:] = s.mass
        np.subtract(inf, ctx.bias, out=block.lo)
        np.subtract(sup, ctx.bias, out=block.hi)
        return True
