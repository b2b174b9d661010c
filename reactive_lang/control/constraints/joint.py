"""Joint position/velocity/acceleration bounds (8e) and torque bounds (8d, 8f, eq. 29)."""

from __future__ import annotations

from typing import Callable

import numpy as np

from reactive_lang.control.bounds import NOMINAL, JointLimitBounds, Uncertainty, torque_bounds_into
from reactive_lang.control.constraints import GroundTruth, RowContext, Violation, first_breach
from reactive_lang.control.qp import Block
from reactive_lang.jit import njit
from reactive_lang.robot.model import JointLimits


def joint_extremes(column: Callable[[str], np.ndarray | None]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lowest q, highest q [rad] and largest |q̇| [rad/s] (K, n) in each row of a log (``column``:
    its rows by key, None for a key it lacks): at the row's state and, where the log has them,
    at every physics step of its cycle (``q_steps_min``, ``q_steps_max``, ``qd_steps_absmax``)."""
    q = column("q")
    lo, hi, speed = q, q, np.abs(column("qd"))
    if column("q_steps_min") is not None:
        lo, hi = np.fmin(lo, column("q_steps_min")), np.fmax(hi, column("q_steps_max"))
        speed = np.fmax(speed, column("qd_steps_absmax"))
    return lo, hi, speed


class JointBox:
    """u_inf <= u <= u_sup from the robust joint-space invariant bounds (eq. 3, Section 5).

    Written into the problem's simple bounds (the layout's ``box``, E = I).

    In position mode the controller plans on the commanded state and the real joint sits off it by
    the axis controller's tracking error (``RowContext.joint_tracking``; a push makes a joint run
    ahead of its command).  The bounds then hold at both states: at the measured one, so the real
    joint stays within its limits while the error lasts, and at the commanded one, which the real
    joint converges to.  Where the two intervals do not meet, the measured state's wins; the error's change
    over one period is left to the uncertainty box.  A position error held against a push turns
    into velocity when the push lets go (the PD's stored effort): up to ``release_gain`` · |e_q|, so
    the measured state's upper bound is taken at q̇ + that and its lower at q̇ - that.

    Args:
        limits: the robot's joint limits.
        period: control period [s].
        unc: uncertainty of the joint positions/velocities (encoders, discretisation).
        variant: ``"tightened"`` or ``"paper"``.
        release_gain: peak velocity error per unit position error when a disturbance is released
            [1/s] (``ControllerConfig.axis_release_gain``).
    """

    name = "joint"
    needs: tuple[str, ...] = ()

    def __init__(self, limits: JointLimits, period: float, unc: Uncertainty, variant: str = "tightened",
                 release_gain: float = 0.0):
        self.limits = limits
        self._robust = JointLimitBounds(limits.q_min, limits.q_max, limits.qd_max, limits.qdd_max,
                                        period, unc, variant=variant)
        self._nominal = JointLimitBounds(limits.q_min, limits.q_max, limits.qd_max, limits.qdd_max,
                                         period, NOMINAL, variant=variant)
        self.names = tuple(f"joint{i + 1}" for i in range(len(limits.q_min)))
        self.release_gain = float(release_gain)

    def check(self, truth: GroundTruth) -> list[Violation]:
        """The joints the plant took beyond their position limits, then those beyond their speed
        limits, over ``truth``'s rows at every physics step where it has them (``joint_extremes``),
        each named as ``truth.joint_names``."""
        lim = self.limits
        lo, hi, speed = joint_extremes(truth.column)
        beyond = np.maximum(lim.q_min - lo, hi - lim.q_max)
        over = speed / lim.qd_max - 1.0
        out = []
        for name, excess, scale, unit in (("joint position limit", beyond, 1.0, "rad"),
                                          ("joint velocity limit", over, 100.0, "%")):
            for j in np.flatnonzero(np.any(excess > 0, axis=0)):
                out.append(first_breach(name, truth.joint_names[j], -excess[:, j], truth.t, scale, unit))
        return out

    def fill(self, ctx: RowContext, block: Block) -> bool:
        s = ctx.snapshot
        bounds = self._nominal if ctx.nominal else self._robust
        if ctx.joint_tracking is None:
            return bounds.into(s.q, s.qd, block.lo, block.hi)
        return bounds.into_tracked(s.q, s.qd, ctx.joint_tracking, self.release_gain, block.lo, block.hi)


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
        _torque_rows(s.mass, ctx.bias, self.tau_max, lo_f, hi_f, block.E, block.lo, block.hi)
        return True


@njit(cache=True)
def _torque_rows(mass, bias, tau_max, tau_f_min, tau_f_max, E, lo, hi):
    """The torque rows in one call: E = B (n, n), lo, hi (n,) the torque bounds less the bias
    (``bounds.torque_bounds_into``)."""
    E[:, :] = mass
    torque_bounds_into(tau_max, tau_f_min, tau_f_max, bias, lo, hi)
