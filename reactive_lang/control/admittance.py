"""Admittance filter for compliant motion (Section 4.2, eqs. 13-14) with the paper's anti-windup.

State: the velocity offset Δẋ (TCP translation).  Each cycle, with the estimated force μ,

    Δẋ_{k+1} = Δẋ_k + T M⁻¹ (μ_k - D Δẋ_k)                         (13)
    Δx_{k+1} = T Δẋ_k + ½ T² M⁻¹ (μ_k - D Δẋ_k)   (one-step displacement)

and the reference becomes x̃_ref = x_ref + Δx, ẋ̃_ref = ẋ_ref + Δẋ (14).  Because the trajectory
generator re-plans from the measured state, the displacement the push produced is already in that
state: when the push ends the arm goes straight to the target from where it is, without returning.
The OTG's start velocity is the measured one minus Δẋ, the part the plan itself owns.

Anti-windup (paper: "the output of the direct kinematics is sent back to the admittance filter"):
the filter's velocity is limited, per axis, to what the arm actually did beyond the plan,
ẋ_k - ẋ_plan,k (plus a small tolerance for tracking error).  A motion blocked by a wall or a limit
therefore does not wind up.  Overwriting Δẋ with that difference every cycle, the literal reading,
turns the controller's own tracking lag into admittance velocity that the plan no longer owns:
measured here, a 0.25 m move with no push overshot its target by 0.2 m.
"""

from __future__ import annotations

import numpy as np

from reactive_lang.control.plan import Compliance


class Admittance:
    """Mass-damper admittance on the TCP position.

    Args:
        params: M and D per axis.
        period: T_s [s].
    """

    #: tracking error tolerated before the anti-windup limits Δẋ [m/s]
    TOLERANCE = 0.02

    def __init__(self, params: Compliance, period: float):
        self.minv = 1.0 / np.asarray(params.mass, float)
        self.damping = np.asarray(params.damping, float)
        self.period = period
        self.dv = np.zeros(3)

    def reset(self) -> None:
        self.dv = np.zeros(3)

    def sync(self, measured_vel: np.ndarray, planned_vel: np.ndarray | None) -> None:
        """Anti-windup: limit Δẋ to the velocity achieved beyond the plan (direct kinematics)."""
        if planned_vel is None:
            return
        achieved = measured_vel - planned_vel
        tol = self.TOLERANCE
        up = np.maximum(achieved, 0.0) + tol
        down = np.minimum(achieved, 0.0) - tol
        self.dv = np.where(self.dv > 0, np.minimum(self.dv, up), np.maximum(self.dv, down))

    def step(self, force: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance with the estimated force μ [N]; returns (Δx, Δẋ) for the reference [m, m/s]."""
        T = self.period
        acc = self.minv * (force - self.damping * self.dv)
        dx = T * self.dv + 0.5 * T * T * acc
        self.dv = self.dv + T * acc
        return dx, self.dv.copy()
