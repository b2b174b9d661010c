"""Sensorless estimate of the external wrench: generalized-momentum residual (De Luca & Mattone 2005).

With p = B(q) q̇ and the model B q̈ + C q̇ + g + τ_f = τ_m + τ_ext, ṗ = τ_m - τ_f + Cᵀq̇ - g + τ_ext.
The residual

    r_k = K_O (p_k - p_0 - Σ T (τ_m - τ_f + Cᵀq̇ - g + r))

is a first-order filtered τ_ext (bandwidth K_O) that needs no acceleration.  The TCP wrench follows
through a damped pseudo-inverse of Jᵀ.  A dead-band on the force removes what modelling error
(mostly friction the model does not know) leaves in the residual, so it does not make the arm
drift; its default was set from the residual measured with no push during fast moves
(``tests/test_compliance.py``).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from reactive_lang.jit import njit
from reactive_lang.robot.model import RobotModel

#: Force dead-band [N]: |F| below it reads as 0; between it and twice it the estimate is blended in
#: linearly, above that it passes unbiased.
DEAD_BAND_N = 4.0


@njit(cache=True)
def _damped_force(J, r, damping):
    """F = (J Jᵀ + λI)⁻¹ J r for the 3×n linear Jacobian (numpy's solve wrapper costs ~30 µs)."""
    A = J @ J.T
    for i in range(3):
        A[i, i] += damping
    return np.linalg.solve(A, J @ r)


class MomentumObserver:
    """Residual observer on the controller's model.

    Args:
        robot: the model (with its friction model).
        gain: K_O [1/s].
        dead_band: force dead-band [N].
        damping: pseudo-inverse damping of Jᵀ.
    """

    def __init__(self, robot: RobotModel, gain: float = 60.0, dead_band: float = DEAD_BAND_N,
                 damping: float = 1e-3):
        self.robot = robot
        self.gain = gain
        self.dead_band = dead_band
        self.damping = damping
        self._data = robot.model.createData()
        self.reset()

    def reset(self) -> None:
        self._integral = None
        self._p0 = None
        self.residual = np.zeros(self.robot.nq)

    def update(self, q: np.ndarray, qd: np.ndarray, tau_m: np.ndarray, mass: np.ndarray,
               friction: np.ndarray, period: float) -> np.ndarray:
        """Advance one period with the measured state and the applied motor torque.

        Returns:
            The residual r ≈ τ_ext [N·m], shape (n,).
        """
        m, d = self.robot.model, self._data
        p = mass @ qd
        if self._p0 is None:
            self._p0 = p.copy()
            self._integral = np.zeros_like(p)
        C = pin.computeCoriolisMatrix(m, d, q, qd)
        g = pin.computeGeneralizedGravity(m, d, q)
        self._integral += period * (tau_m - friction + C.T @ qd - g + self.residual)
        self.residual = self.gain * (p - self._p0 - self._integral)
        return self.residual

    def wrench(self, jac: np.ndarray, torque: np.ndarray | None = None) -> np.ndarray:
        """TCP force [N] (3,) from the residual r (or a measured external joint ``torque`` [N·m]
        (n,)): F = (J Jᵀ + λI)⁻¹ J r (linear part only), with the dead-band applied (zero below it,
        unbiased above twice it, continuous between)."""
        r = self.residual if torque is None else np.ascontiguousarray(torque, dtype=float)
        F = _damped_force(np.ascontiguousarray(jac[:3]), r, self.damping)
        norm = math.sqrt(F[0] * F[0] + F[1] * F[1] + F[2] * F[2])
        weight = min(max((norm - self.dead_band) / self.dead_band, 0.0), 1.0) if self.dead_band > 0 else 1.0
        return F * weight
