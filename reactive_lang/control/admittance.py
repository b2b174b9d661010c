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
acceleration, so the growth of Δẋ under a push is not mistaken for the plan's.

Hand-over (issue 23 item 3): where Δẋ decays, because a push weakens or has ended, the part of
the decay that stops the arm's yield stays in Δẋ (the damper's stop, which the compliance (M, D)
prescribes), and the rest, which would carry the arm past rest into the return in M/D = 50 ms
whatever the statement's limits, is handed over to ẋ_plan, so ẋ_plan + Δẋ keeps what the arm
does and the generator, which plans from ẋ_plan, starts the return within the statement's
acceleration and jerk limits (``_hand_over``; docs/compliance.md).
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
        self.handing = np.zeros(3, dtype=np.bool_)

    def step(self, force: np.ndarray, vel: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Advance with the estimated force μ [N] (3,); returns (Δx, Δẋ) for the reference [m, m/s].

        ``vel`` is the compliant frame's measured linear velocity [m/s] (3,), which tells whether
        the arm still yields (None: the filter's own ẋ_plan + Δẋ, which a wall holding the arm
        leaves a little short of rest).

        Where Δẋ decays (a push weakens or has ended), the decay is handed over to ẋ_plan at the
        period's start (``_hand_over``), so Δẋ stays at its new value over the period and the
        generator brakes the yield and plans the return within the statement's limits.
        """
        T = self.period
        acc = self.minv * (force - self.damping * self.dv)
        dv = self.dv + T * acc
        moving = self.plan_vel + self.dv if vel is None else np.asarray(vel, float)
        self.plan_vel, start = _hand_over(self.dv, dv, self.plan_vel, moving, self.handing)
        # Δẋ goes from ``start`` to ``dv`` over the period (``start`` is Δẋ_k where nothing was handed over)
        dx = np.where(start == self.dv, T * self.dv + 0.5 * T * T * acc, 0.5 * T * (start + dv))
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


#: Δẋ at or above this speed [m/s] hands its decay over to ẋ_plan (``_hand_over``).  Under it
#: stays the estimate's noise (±1 N across a push moves Δẋ by about ±0.01 m/s at D = 20 N·s/m),
#: whose decays handed over would pump the plan, and whose own decay (at most D/M times this,
#: 1 m/s² at M = 1 kg) the generator's braking does not need.
HAND_OVER_SPEED = 0.05


@njit(cache=True)
def _hand_over(dv, dv_next, plan_vel, vel, handing):
    """(ẋ_plan, Δẋ at the period's start) after Δẋ went from ``dv`` to ``dv_next``, with the arm
    moving at ``vel`` [m/s] (3,) each; ``handing`` (3,) is updated in place.

    When a push weakens or ends, Δẋ decays in M/D = 50 ms, whatever the statement's acceleration
    limit.  Kept in the admittance, that decay was the return's acceleration: after a push a wall
    held, from rest to the plan's full return speed (4.7 m/s²); after a free push, from the yield
    to it (5.3 m/s²).  So the decay is split.  While the arm still moves along Δẋ, as much of it
    as stops the arm stays in Δẋ: it is the damper stopping the yield, which the statement's
    compliance (M, D) prescribes as it does the yield itself.  The rest, which would carry the
    arm past rest into the return, is handed over to ẋ_plan: ẋ_plan + Δẋ keeps what the arm does,
    and the generator, which plans from ẋ_plan, starts the return from rest within its limits.
    An axis hands over from the moment Δẋ reaches ``HAND_OVER_SPEED`` until it has decayed
    through zero (the part past zero is a new push's); a growth of Δẋ is the push's and stays.
    """
    out, start = plan_vel.copy(), dv.copy()
    for i in range(3):
        before, after = dv[i], dv_next[i]
        if abs(before) >= HAND_OVER_SPEED:
            handing[i] = True
        if not handing[i]:
            continue
        kept = after if before * after > 0.0 else 0.0
        decay = abs(before) - abs(kept)  # (a growth is the push's: it stays in Δẋ)
        if vel[i] * before > 0.0:  # still yielding: the damper stops the yield
            decay -= abs(vel[i])
        if decay > 0.0:
            handed = math.copysign(decay, before)
            out[i] += handed
            start[i] = before - handed
        if kept == 0.0:
            handing[i] = False
    return out, start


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
