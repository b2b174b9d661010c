"""Sensorless force estimation and the admittance filter (Section 4.2)."""

from pathlib import Path

import numpy as np
import pytest

from conftest import run_source
from reactive_lang.sim.scenario import Push, Scenario, load_scenario

ROOT = Path(__file__).resolve().parents[1]  # the checkout: tests run from any directory


@pytest.mark.parametrize("mode", ["position", "torque"])
def test_steady_push_is_estimated_within_10_percent(mode):
    push = Push(start=0.2, duration=2.0, force=(0.0, -20.0, 0.0))
    sc = Scenario(axis_mode=mode, pushes=(push,), friction_scale=1.3)
    session, result, _ = run_source("Wait 0.6s;", sc, camera=False)
    a = session.log.arrays()
    # from 0.2 s after the push began, for 0.1 s (torque mode: the controller compensates the
    # estimated external torque, so the arm stays slow and the friction model's error small)
    k, e = np.searchsorted(a["t"], [0.4, 0.5])
    est, true = a["f_ext_est"][k:e, :3], a["f_ext_true"][k:e, :3]
    err = np.linalg.norm(est - true, axis=1)
    assert np.all(err <= np.maximum(0.1 * np.linalg.norm(true, axis=1), 2.0)), err.max()


def test_no_push_stays_under_the_dead_band_while_moving_fast():
    sc = Scenario(friction_scale=1.3)
    session, result, summary = run_source("MoveTo pose(0.45, -0.2, 0.25) with \\speed<=1.0;", sc, camera=False)
    assert result.status == "completed"
    a = session.log.arrays()
    assert np.max(np.abs(a["qd"])) > 1.0  # fast
    assert np.all(a["f_ext_est"] == 0.0)


def test_push_towards_a_wall_yields_up_to_it_never_through_no_windup():
    sc = load_scenario(ROOT / "programs/scenarios/push_side.toml")
    session, result, summary = run_source("Wait 3s with \\compliant-behaviour \\y-wall>=-0.08;", sc, camera=False)
    a = session.log.arrays()
    assert result.status == "completed"
    assert np.min(a["tcp_pos"][:, 1]) < -0.07  # yielded towards the wall ...
    assert np.min(a["tcp_pos"][:, 1]) >= -0.08  # ... and never through it
    assert np.min(a["elbow_pos"][:, 1]) >= -0.08
    speed = np.linalg.norm(np.diff(a["tcp_pos"], axis=0), axis=1) / 0.004
    assert np.max(speed) <= 1.0 + 1e-6  # no wind-up jump after release: within the task bound


def test_compliant_move_yields_in_the_push_direction():
    push = Push(start=0.3, duration=0.6, force=(0.0, 25.0, 0.0))
    sc = Scenario(pushes=(push,))
    stiff, _, _ = run_source("Wait 1.2s;", sc, camera=False)
    soft, _, _ = run_source("Wait 1.2s with \\compliant-behaviour;", sc, camera=False)
    k = np.searchsorted(soft.log.column("t"), 0.9)
    dy_soft = soft.log.column("tcp_pos")[k, 1] - soft.log.column("tcp_pos")[0, 1]
    dy_stiff = stiff.log.column("tcp_pos")[k, 1] - stiff.log.column("tcp_pos")[0, 1]
    assert dy_soft > 0.05 and abs(dy_stiff) < 2e-3


def test_ideal_wrist_sensor_reads_the_push_for_comparison():
    """Position mode: the hand barely accelerates, so the sensor minus the hand's weight is the push.
    (The hand's inertial force is not removed: in torque mode, where a push accelerates the arm
    freely, that leaves up to ~1 N.)"""
    push = Push(start=0.2, duration=2.0, force=(5.0, -20.0, 3.0))
    sc = Scenario(pushes=(push,))
    session, _, _ = run_source("Wait 0.5s;", sc, camera=False, force="ideal")
    a = session.log.arrays()
    k = np.searchsorted(a["t"], 0.21)
    # the inertial force of what hangs below the sensor (the hand and its fingers: the model's
    # subtree mass, 0.13 kg) at the 2 m/s² the hand reaches in the first cycles after the push begins
    hand = session.world.model.site_bodyid[session.world.model.site("tcp").id]
    tol = 2.0 * float(session.world.model.body_subtreemass[hand])
    assert 0.1 < tol < 0.3
    np.testing.assert_allclose(a["f_ext_est"][k:, :3], a["f_ext_true"][k:, :3], atol=tol)


def test_torque_mode_holds_against_a_push_and_yields_only_when_compliant():
    """Torque mode (Fig. 2a): the observer's estimate is compensated, so a stiff Wait deflects only
    for the observer's lag (1/K_O = 17 ms) and returns to its pose; a compliant one yields, and
    stops yielding when the push ends (the admittance's damping)."""
    push = Push(start=0.3, duration=0.6, force=(0.0, 25.0, 0.0))
    sc = Scenario(pushes=(push,), axis_mode="torque", friction_scale=1.3)
    stiff, res, _ = run_source("Wait 2.5s;", sc, camera=False)
    soft, _, _ = run_source("Wait 1.2s with \\compliant-behaviour;", sc, camera=False)
    y = stiff.log.column("tcp_pos")[:, 1]
    assert res.status == "completed"
    assert np.max(np.abs(y - y[0])) < 0.04  # measured 30 mm (without compensation: wrist > 6 rad/s)
    assert abs(y[-1] - y[0]) < 1e-3  # back at its hold pose
    assert np.max(np.abs(stiff.log.column("qd"))) < 1.5
    t, ys = soft.log.column("t"), soft.log.column("tcp_pos")[:, 1]
    k = np.searchsorted(t, 0.9)
    assert ys[k] - ys[0] > 0.3  # F/D for 0.6 s: ~0.6 m
    # ... and as a damper: once the push ends (0.9 s), the yield's velocity decays with M/D = 50 ms
    # (measured: 25 mm further, 9 mm/s at 1.0 s; an undamped filter went on 150 mm, 0.41 m/s)
    assert np.max(ys[k:]) - ys[k] < 0.05
    i = np.searchsorted(t, 1.0)
    assert abs(ys[i + 1] - ys[i - 1]) / (t[i + 1] - t[i - 1]) < 0.1
