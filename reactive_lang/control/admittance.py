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

    def step(self, force: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance with the estimated force μ [N]; returns (Δx, Δẋ) for the reference [m, m/s]."""
        T = self.period
        acc = self.minv * (force - self.damping * self.dv)
        dx = T * self.dv + 0.5 * T * T * acc
        self.dv = self.dv + T * acc
        return dx, self.dv.copy()

    def reconcile(self, plan_vel_next: np.ndarray, realised_vel: np.ndarray) -> None:
        """Anti-windup after a cycle: the OTG's velocity at k+1 and the commanded one [m/s] (3,)."""
        if not math.isfinite(plan_vel_next.sum() + realised_vel.sum()):
            # a safe stop realised nothing of the reference: start over from what the arm does
            self.dv = np.zeros(3)
            self.plan_vel = np.nan_to_num(realised_vel)
            return
        self.dv, self.plan_vel = _reconcile(plan_vel_next, realised_vel, self.dv, self.v_max)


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
