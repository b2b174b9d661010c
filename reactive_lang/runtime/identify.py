"""Friction identification on the simulated plant: the excitation run and the fit
(``robot/identify.py``; paper, Section 6.2).

An excitation run drives every joint along a sum of sines on the simulated plant (whose friction
the controller does not know), in position mode with model-based feed-forward.
"""

from __future__ import annotations

import numpy as np

from reactive_lang.robot.friction import FrictionModel
from reactive_lang.robot.identify import Excitation, fit_friction, friction_samples
from reactive_lang.robot.model import RobotModel
from reactive_lang.robot.spec import RobotSpec
from reactive_lang.sim.scenario import Scenario
from reactive_lang.sim.world import World


def excite(scenario: Scenario, robot: RobotModel, seconds: float = 20.0, seed: int = 0,
           amplitude: float = 0.5) -> Excitation:
    """Run a sum-of-sines excitation on the plant and collect samples."""
    rng = np.random.default_rng(seed)
    world = World(scenario.with_(axis_mode="position", pushes=()), robot.spec)
    n, T = robot.nq, scenario.control_dt
    lim = robot.limits
    q0 = scenario.start_posture(robot.spec.home)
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


def identify(scenario: Scenario, seconds: float = 20.0, seed: int = 0, robot: RobotSpec | None = None
             ) -> FrictionModel:
    """Excite the plant and fit its friction (of ``robot``, default the project's arm)."""
    robot = RobotModel(robot)
    ex = excite(scenario, robot, seconds, seed)
    return fit_friction(ex.qd, friction_samples(robot, ex))
