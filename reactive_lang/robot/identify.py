"""Friction identification by least squares (paper, Section 6.2: "experimentally identified offline,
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
from reactive_lang.sim.scenario import Scenario
from reactive_lang.sim.world import World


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


def excite(scenario: Scenario, robot: RobotModel, seconds: float = 20.0, seed: int = 0,
           amplitude: float = 0.5) -> Excitation:
    """Run a sum-of-sines excitation on the plant and collect samples."""
    rng = np.random.default_rng(seed)
    world = World(scenario.with_(axis_mode="position", pushes=()))
    n, T = robot.nq, scenario.control_dt
    lim = robot.limits
    q0 = np.array(scenario.q0)
    center = np.clip(q0, lim.q_min + amplitude + 0.1, lim.q_max - amplitude - 0.1)
    freqs = rng.uniform(0.15, 0.6, (n, 3))
    phases = rng.uniform(0, 2 * np.pi, (n, 3))
    amps = amplitude / 3 * rng.uniform(0.6, 1.0, (n, 3))

    def ref(t):
        w = 2 * np.pi * freqs
        ramp = min(1.0, t / 2.0)  # fade in from rest
        q = center + ramp * np.sum(amps * np.sin(w * t + phases), axis=1)
        qd = ramp * np.sum(amps * w * np.cos(w * t + phases), axis=1)
        qdd = ramp * np.sum(-amps * w * w * np.sin(w * t + phases), axis=1)
        return q, qd, qdd

    # glide to the centre first
    world.reset(q0)
    steps = int(seconds / T)
    qs, qds, taus = [], [], []
    for k in range(steps + 1):
        st = world.state()
        qs.append(st.q)
        qds.append(st.qd)
        taus.append(st.tau_applied)
        t1 = (k + 1) * T
        q_ref, qd_ref, qdd_ref = ref(t1)
        q_ref = q0 + (q_ref - q0) * min(1.0, t1 / 2.0)
        ff = robot.inverse_dynamics(st.q, st.qd, qdd_ref)
        world.step(q_ref, qd_ref, qdd_ref, ff)
    q, qd, tau = np.array(qs), np.array(qds), np.array(taus)
    # period k -> k+1: mean acceleration, mid state, mean applied torque (logged at k+1)
    qdd = np.diff(qd, axis=0) / T
    qm, qdm = 0.5 * (q[1:] + q[:-1]), 0.5 * (qd[1:] + qd[:-1])
    skip = int(2.5 / T)  # drop the fade-in
    return Excitation(qm[skip:], qdm[skip:], qdd[skip:], tau[1:][skip:])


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


def identify(scenario: Scenario, seconds: float = 20.0, seed: int = 0) -> FrictionModel:
    """Excite the plant and fit its friction."""
    robot = RobotModel()
    ex = excite(scenario, robot, seconds, seed)
    return fit_friction(ex.qd, friction_samples(robot, ex))
