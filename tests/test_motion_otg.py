"""Issue 17 (ruckig item): any failure of the trajectory generator is one, with the braking
fallback; and the fallback keeps a norm group's acceleration within its norm."""

import numpy as np
import pytest

import reactive_lang.control.otg as otg_module
from reactive_lang.control.otg import TrajectoryGenerator
from reactive_lang.control.plan import cartesian_limits


class _Raises:
    def __init__(self, exc):
        self.exc = exc

    def calculate(self, inp, traj):
        raise self.exc


@pytest.mark.parametrize("kind, message", [(ValueError, "-101 is not a valid Result"),
                                           (RuntimeError, "error in step 1")])
def test_any_generator_failure_falls_back_to_braking(kind, message, monkeypatch):
    # the generator's Ruckig (the module's name, looked up at construction) fails every calculation;
    # Ruckig 0.19's binding raised ValueError for a code its enum lacks.  The exception is made
    # here, not in the parameters: one that outlives the test keeps the traceback of its last raise,
    # and with it the generator and its ruckig objects, which nanobind reports as leaked at exit
    exc = kind(message)
    monkeypatch.setattr(otg_module, "Ruckig", lambda dofs: _Raises(exc))
    otg = TrajectoryGenerator(6, 0.004)
    lim = cartesian_limits()
    x = np.array([0.4, 0.0, 0.3, 0.0, 0.0, 0.0])
    v = np.array([0.3, -0.3, 0.3, 0.0, 0.0, 0.0])
    ref = otg.plan(x, v, np.zeros(6), np.zeros(6), lim)
    assert not ref.ok and np.isnan(ref.duration)
    assert np.linalg.norm(ref.vel[:3]) < np.linalg.norm(v[:3])  # braking
    assert np.linalg.norm(ref.acc[:3]) <= lim.a_max[0] * (1 + 1e-12)  # within the norm, not per axis
    assert otg.sample_last_plan() is None


def test_the_controller_reports_the_fallback_and_brakes(robot, monkeypatch):
    from reactive_lang.control.controller import Controller, Measurement, Status
    from reactive_lang.control.plan import CartesianTarget, Plan

    monkeypatch.setattr(otg_module, "Ruckig", lambda dofs: _Raises(ValueError("-101 is not a valid Result")))
    ctl = Controller(robot)  # both of its generators fail; the plan is Cartesian
    q = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    snap = robot.snapshot(q, np.zeros(7))
    f = snap.frame("tcp")
    plan = Plan(CartesianTarget(f.pos + [0.1, 0.0, 0.0], f.rot.copy()), cartesian_limits())
    cmd = ctl.step(Measurement(snap, np.zeros(6)), plan)
    assert cmd.status == Status.OTG_FALLBACK and "trajectory generation failed" in cmd.reason
    assert np.all(np.isfinite(cmd.q_next))


@pytest.mark.parametrize("a0", [2.0, 6.0])
def test_a_start_acceleration_towards_the_limit_does_not_overshoot_the_speed(a0):
    """Re-planned from a state that still accelerates (a push, a constraint's floor: here 0.45 m/s
    and a0 along the path), the generator keeps the speed limit rather than the jerk: Ruckig
    would keep the jerk and overshoot by a0²/2j (0.1 m/s at 2 m/s², 0.9 m/s at 6 m/s²)."""
    otg = TrajectoryGenerator(6, 0.004)
    lim = cartesian_limits()
    target = np.array([0.6, 0.3, 0.3, 0.0, 0.0, 0.0])
    x = np.array([0.1, 0.3, 0.3, 0.0, 0.0, 0.0])
    v = np.array([0.45, 0.0, 0.0, 0.0, 0.0, 0.0])
    a = np.array([a0, 0.0, 0.0, 0.0, 0.0, 0.0])
    peak = 0.0
    for _ in range(200):  # closed on its own reference, as the controller re-plans every cycle
        ref = otg.plan(x, v, a, target, lim)
        assert ref.ok
        x, v, a = ref.pos, ref.vel, ref.acc
        peak = max(peak, float(np.linalg.norm(v[:3])))
    assert peak <= lim.v_max[0] * (1 + 1e-9), peak
