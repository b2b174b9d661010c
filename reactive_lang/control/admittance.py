"""Admittance filter for compliant motion (Section 4.2, eqs. 13-14) with the paper's anti-windup.

State: the admittance velocity Δẋ (TCP translation) and the plan's own velocity ẋ_plan.  Each
cycle, with the estimated force μ,

    Δẋ_{k+1} = Δẋ_k + T M⁻¹ (μ_k - D Δẋ_k)                         (13)
    Δx_{k+1} = T Δẋ_k + ½ T² M⁻¹ (μ_k - D Δẋ_k)   (one-step displacement)

and the reference becomes x̃_ref = x_ref + Δx, ẋ̃_ref = ẋ_ref + Δẋ (14).  The trajectory generator
re-plans every cycle from the measured *position* and the plan's own velocity ẋ_plan: the
displacement a push produced is already in the measured position, so when the push ends the arm
goes straight to the target from where it is, without returning (paper, Section 6.3).

Anti-windup (paper: "the output of the direct kinematics is sent back to the admittance filter"):
after each cycle the realised velocity ẋ_{k+1} (direct kinematics of the command) is reconciled with
the reference ẋ_plan + Δẋ.  A shortfall first shrinks Δẋ towards zero (the push could not be
followed: a wall, a limit), the rest goes to ẋ_plan within the plan's speed limit, so
ẋ_plan + Δẋ tracks what the arm does and neither state winds up (docs/decisions.md, "control").
The controller takes the admittance's own acceleration out of the trajectory generator's start
acceleration, so the decay of Δẋ when a push ends is not mistaken for the plan's.
"""

from __future__ import annotations

import math

import numpy as np

from reactive_lang.control.plan import Compliance
from reactive_lang.jit import njit


class Admittance:
    """Mass-damper admittance on the TCP position.

    Args:
        params: M and D per axis.
        period: T_s [s].
        plan_vel: the plan's velocity at the start [m/s] (3,), normally the measured one.
        v_max: the plan's speed limit per axis [m/s] (3,).
    """

    def __init__(self, params: Compliance, period: float, plan_vel: np.ndarray | None = None,
                 v_max: np.ndarray | float = np.inf):
        self.minv = 1.0 / np.asarray(params.mass, float)
        self.damping = np.asarray(params.damping, float)
        self.period = period
        self.dv = np.zeros(3)
        self.plan_vel = np.zeros(3) if plan_vel is None else np.asarray(plan_vel, float).copy()
        self.v_max = np.ascontiguousarray(np.broadcast_to(np.asarray(v_max, float), (3,)))
        self.wound = np.zeros(3, dtype=np.bool_)

    def step(self, force: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance with the estimated force μ [N]; returns (Δx, Δẋ) for the reference [m, m/s].

        On an axis where a push held by a wall or a limit has wound ẋ_plan and Δẋ up against each
        other (``_hand_over``), the part of Δẋ that decays is handed over to ẋ_plan, so that the
        plan starts its return from what the arm does instead of from its own wound-up speed.
        """
        T = self.period
        acc = self.minv * (force - self.damping * self.dv)
        dx = T * self.dv + 0.5 * T * T * acc
        dv = self.dv + T * acc
        self.plan_vel = _hand_over(self.dv, dv, self.plan_vel, self.wound)
        self.dv = dv
        return dx, self.dv.copy()

    def reconcile(self, plan_vel_next: np.ndarray, realised_vel: np.ndarray) -> None:
        """Anti-windup after a cycle: the OTG's velocity at k+1 and the commanded one [m/s] (3,)."""
        if not math.isfinite(plan_vel_next.sum() + realised_vel.sum()):
            # a safe stop realised nothing of the reference: start over from what the arm does
            self.dv = np.zeros(3)
            self.plan_vel = np.nan_to_num(realised_vel)
            return
        self.dv, self.plan_vel = _reconcile(plan_vel_next, realised_vel, self.dv, self.v_max)


#: An axis is wound when ẋ_plan and Δẋ oppose each other, each at least this fast [m/s] ...
WOUND_SPEED = 0.05
#: ... and cancel to within this fraction of the smaller of the two: the arm is held still.
WOUND_NET = 0.2


@njit(cache=True)
def _hand_over(dv, dv_next, plan_vel, wound):
    """ẋ_plan after Δẋ went from ``dv`` to ``dv_next`` [m/s] (3,); ``wound`` (3,) is updated in
    place.

    A push that a wall (or a joint bound) stops leaves the arm at rest with ẋ_plan at the
    statement's speed towards the hold pose and Δẋ equal and opposite.  When the push ends, Δẋ
    decays in M/D, and a ẋ_plan kept at full speed would make the return jump to that speed in
    those 50 ms, several times the statement's acceleration.  So on a wound axis (latched from
    the moment both oppose, each at least ``WOUND_SPEED``, their sum at most ``WOUND_NET`` of the
    smaller, until Δẋ has decayed to zero) ẋ_plan shrinks towards zero by as much as Δẋ decays,
    never past zero: ẋ_plan + Δẋ keeps what the arm does, and the generator plans the return from
    there within its limits.  A steady or growing push hands nothing over, and neither does an
    axis that is not wound, so the yield under a push is unchanged.  (A free push's axis is wound
    from the moment its Δẋ passes −ẋ_plan at the push's onset: its return is gentled, not
    bounded; docs/compliance.md.)
    """
    out = plan_vel.copy()
    for i in range(3):
        a, b = abs(plan_vel[i]), abs(dv[i])
        if plan_vel[i] * dv[i] < 0.0 and a >= WOUND_SPEED and b >= WOUND_SPEED \
                and abs(plan_vel[i] + dv[i]) <= WOUND_NET * min(a, b):
            wound[i] = True
        if not wound[i]:
            continue
        if dv_next[i] * dv[i] <= 0.0:  # Δẋ has decayed through zero: the hold is over
            wound[i] = False
            continue
        decay = abs(dv[i]) - abs(dv_next[i])
        if decay > 0.0 and plan_vel[i] * dv[i] < 0.0:
            out[i] = math.copysign(max(abs(plan_vel[i]) - decay, 0.0), plan_vel[i])
    return out


@njit(cache=True)
def _reconcile(plan_vel_next, realised_vel, dv, v_max):
    """(Δẋ, ẋ_plan) after a cycle (see the module docstring): the shortfall first shrinks Δẋ
    towards zero, the rest goes to ẋ_plan, clipped to ±v_max."""
    new_dv, new_plan = np.empty(3), np.empty(3)
    for i in range(3):
        short = realised_vel[i] - (plan_vel_next[i] + dv[i])
        shrink = min(max(short, -dv[i]), 0.0) if dv[i] > 0 else min(max(short, 0.0), -dv[i])
        new_dv[i] = dv[i] + shrink
        new_plan[i] = min(max(plan_vel_next[i] + (short - shrink), -v_max[i]), v_max[i])
    return new_dv, new_plan
