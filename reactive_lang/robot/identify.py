"""Friction identification by least squares (the fit; ``runtime/identify.py`` runs the excitation) (paper, Section 6.2: "experimentally identified offline,
using standard Least Squares").

An excitation run drives every joint along a sum of sines on the simulated plant (whose friction
the controller does not know), in position mode with model-based feed-forward.  Per control period
the measured state gives the mean acceleration Δq̇/T, and the friction torque follows from the
applied motor torque and the rigid-body model: τ_f = τ_m − B(q) q̈ − h(q, q̇) at the period's mid
state.  Per joint, τ_f = v q̇ + c tanh(q̇/ε) is linear in (v, c): ordinary least squares.  The
variability band of eq. (28) comes from the residuals: a constant half-width (their 99.9th
percentile at low speed, at least the Coulomb level) plus a velocity-proportional part (the 99.9th
percentile of the excess over it per unit speed).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reactive_lang.robot.friction import FrictionModel
from reactive_lang.robot.model import RobotModel


@dataclass(frozen=True)
class Excitation:
    """Samples of an excitation run, one per control period (mid-period values).

    Attributes:
        q, qd, qdd: [rad, rad/s, rad/s²], shape (K, n); tau: mean applied torque [N·m], (K, n).
    """

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray


def friction_samples(robot: RobotModel, ex: Excitation) -> np.ndarray:
    """τ_f = τ_m − (B q̈ + h) per sample [N·m], shape (K, n)."""
    return ex.tau - np.array([robot.inverse_dynamics(q, qd, qdd) for q, qd, qdd in zip(ex.q, ex.qd, ex.qdd)])


def fit_friction(qd: np.ndarray, tau_f: np.ndarray, v_eps: float = 0.02) -> FrictionModel:
    """Least-squares viscous + Coulomb fit per joint, with the residual band (eq. 28)."""
    n = qd.shape[1]
    visc, coul, bc, bv = (np.zeros(n) for _ in range(4))
    for j in range(n):
        moving = np.abs(qd[:, j]) > 2 * v_eps  # the smooth sign is saturated there
        A = np.column_stack([qd[moving, j], np.tanh(qd[moving, j] / v_eps)])
        (v, c), *_ = np.linalg.lstsq(A, tau_f[moving, j], rcond=None)
        visc[j], coul[j] = max(v, 0.0), max(c, 0.0)
        res = np.abs(tau_f[:, j] - (visc[j] * qd[:, j] + coul[j] * np.tanh(qd[:, j] / v_eps)))
        speed = np.abs(qd[:, j])
        slow = speed < np.percentile(speed, 20)
        bc[j] = float(np.percentile(res[slow], 99.9)) if np.any(slow) else float(np.max(res))
        excess = np.maximum(res - bc[j], 0.0)
        fast = speed > 0.2
        bv[j] = float(np.percentile(excess[fast] / speed[fast], 99.9)) if np.any(fast) else 0.0
        bc[j] = max(bc[j], coul[j])  # at rest the smooth model reads 0: the band must cover sticking
    return FrictionModel(viscous=visc, coulomb=coul, band_const=bc, band_visc=bv, v_eps=v_eps)
