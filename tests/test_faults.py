"""Run-level faults: what a run reports when the world makes a constraint impossible to keep."""

from pathlib import Path

import numpy as np

from conftest import run_source
from reactive_lang.sim.scenario import Push, Scenario, load_scenario

ROOT = Path(__file__).resolve().parents[1]  # the checkout: tests run from any directory


def test_a_push_no_admissible_motion_can_resist_is_reported_and_limits_still_hold(robot):
    """100 N sideways for 0.5 s against a wall 6 cm away, in position mode: the motors saturate and
    the arm is carried through the wall.  The run says which constraint could not be kept and from
    when, names the crossing as a violation (the run is not "completed"), and never commands past
    the joint or torque limits."""
    push = Push(start=0.2, duration=0.5, force=(0.0, -100.0, 0.0))
    session, result, summary = run_source("always \\y-wall>=-0.06; Wait 1.5s;", Scenario(pushes=(push,)), camera=False)
    assert result.status != "completed"
    crossed = [e for e in summary["events"] if e["kind"] == "violation" and "wall y >= -0.06" in e["detail"]]
    assert crossed and 0.2 <= crossed[0]["t"] <= 0.4 and crossed[0]["detail"].startswith("tcp")
    # issue 16 item 6: a robust set's prediction that the wall cannot be kept relaxes nothing and
    # is no event (the log's status column has it); what the elastic QP relaxed is, naming the rows
    assert not [e for e in summary["events"] if e["kind"] == "unrecoverable"]
    relaxed = [e for e in summary["events"] if e["kind"] == "relaxed"]
    assert relaxed and all(e["detail"].startswith("constraints in conflict: relaxed ") for e in relaxed)
    assert all(" by " in e["detail"] for e in relaxed)
    assert len(relaxed) < 20  # episodes, not one event per cycle
    assert summary["min_wall_margin_m"] < 0  # it really was carried through
    a = session.log.arrays()
    lim = robot.limits
    assert summary["max_joint_limit_violation"] == 0.0
    assert np.all(np.abs(a["tau"]) <= lim.tau_max + 1e-9)  # the commanded torques
    assert summary["max_torque_ratio"] <= 1.0 + 1e-9  # and those the motors applied
    status = a["status"]
    assert np.any(status == 3) and not np.any(status == 5)  # UNRECOVERABLE in the log, no invalid input
    # the log says when the wall could not be kept: from the push's start, while it was carried
    unkept_t = a["t"][status == 3]
    assert 0.2 <= unkept_t[0] <= 0.3


def test_a_move_stalled_at_joint_limits_after_a_push_recovers_through_joint_space(robot, monkeypatch):
    """A 25 N push on compliant moves (the paper's admittance yields ~1 m/s) carries the TCP 0.5 m
    and stretches the elbow against joint 4's limit (20 N no longer does since the straight-line
    generator caps its start acceleration); the Cartesian re-plan cannot unwind that (it stalled
    there before).  The move re-plans in joint space to the target's inverse kinematics from the
    start posture, then completes; limits and walls hold throughout.

    Since stage 1 keeps the push's direction when joint bounds bind (``Controller._keep_path``,
    issue 23) this push, at 25, 30 or 40 N, no longer stalls the move; the test turns that stage
    off to bring about the stall the recovery is there for."""
    import reactive_lang.control.controller as controller

    monkeypatch.setattr(controller.Controller, "_limits_bind", lambda self, active: False)
    program = """
always \\y-wall>=-0.3 \\z-wall>=0.12;
MoveTo pose(0.45, -0.20, 0.30) with \\compliant-behaviour;
MoveTo pose(0.35, 0.25, 0.45) with \\compliant-behaviour;
Wait 0.5s with \\compliant-behaviour;
MoveTo pose(0.45, -0.20, 0.30) with \\compliant-behaviour;
MoveTo pose(0.35, 0.25, 0.45) with \\compliant-behaviour;
"""
    push = Push(start=5.0, duration=0.8, force=(0.0, 25.0, 0.0))
    session, result, summary = run_source(program, Scenario(pushes=(push,)), camera=False)
    assert result.status == "completed", result.reason
    recoveries = [e for e in summary["events"] if e["kind"] == "recovery"]
    assert len(recoveries) == 1 and "joint" in recoveries[0]["detail"]
    assert summary["max_joint_limit_violation"] == 0.0
    assert summary["min_wall_margin_m"] > 0.0
    # issue 16 item 8, from the log: the recovery never took the TCP farther from its target than
    # the move, or the recovery, started (the Distance row's robust set allows its 1 mm error)
    a = session.recorder.arrays()
    targets = [np.array([0.45, -0.20, 0.30]), np.array([0.35, 0.25, 0.45]), None,
               np.array([0.45, -0.20, 0.30]), np.array([0.35, 0.25, 0.45])]
    t_rec = recoveries[0]["t"]
    k = int(a["statement"][np.searchsorted(a["t"], t_rec)])
    rows = np.flatnonzero(a["statement"] == k)
    d = np.linalg.norm(a["tcp_pos"][rows] - targets[k], axis=1)
    during = a["t"][rows] >= t_rec
    limit = max(d[0], d[np.argmax(during)])
    assert d[during].max() <= limit + 1e-3, (d[during].max(), limit)


def test_an_internal_error_mid_run_fails_the_run_but_keeps_log_and_summary(tmp_path, monkeypatch):
    """Never lost data: a defect that raises inside the loop (simulated here in the render thread's
    result) ends the run as failed with the error named, and the log and summary still get written."""
    import json

    from reactive_lang.runtime.session import RunOptions, Session
    import reactive_lang.vision.camera as camera

    calls = {"n": 0}
    real = camera.examined

    def flaky(frame, rim_index, look=None):
        calls["n"] += 1
        if calls["n"] > 5:
            raise RuntimeError("GL context lost")
        return real(frame, rim_index, look)

    monkeypatch.setattr(camera, "examined", flaky)
    session = Session(Scenario(), RunOptions())
    result = session.run_program(session.load("MoveTo pose(0.40, 0.05, 0.35) with \\visibility;", "x.rl"))
    assert result.status == "failed" and "internal error: RuntimeError: GL context lost" in result.reason
    summary = session.write(result, tmp_path / "log.npz", tmp_path / "summary.json")
    session.close()
    assert json.loads((tmp_path / "summary.json").read_text())["status"] == "failed"
    assert any(e["kind"] == "internal_error" for e in summary["events"])
    assert session.log.rows > 0 and (tmp_path / "log.npz").stat().st_size > 0


def test_a_push_released_at_a_joints_velocity_limit_does_not_carry_it_past():
    """The campaign's worst case (paper scenario, seed 197): joint 5 runs at its velocity limit
    while the axis PD holds a 4 mrad position error against the push; when the push lets go, that
    error turns into velocity.  Without room for it the real joint reached 1.062 of its limit; the
    joint bounds keep (ω/e)·|e_q| of room at the measured state."""

    from reactive_lang.runtime.sweep import TrialSpec, run_trial

    source = (ROOT / "programs/paper_grasp.rl").read_text()
    row = run_trial(TrialSpec(source, "paper_grasp.rl", load_scenario(ROOT / "programs/scenarios/paper_push.toml"), 197, False))
    assert row["status"] != "crashed", row
    assert row["joint_velocity_ratio"] <= 1.0, row["joint_velocity_ratio"]  # measured 0.996


def test_after_a_push_towards_the_base_the_recovery_keeps_its_distance_and_completes(monkeypatch):
    """Issue 16 item 8 where it binds: in the paper's campaign, seed 32's push carries the TCP up
    along the wall and stretches the elbow; the straight joint line of the recovery would first
    lead farther from the ball than the 0.77 m it started at (before the Distance row that
    recovery was forbidden and the trial failed).  From the log: the TCP stays within the start
    distance of the recovery's target (its 1 mm box allowed), the distance comes within 1 cm of
    that limit (the row binds), and the grasp completes.

    Since stage 1 keeps the push's direction when joint bounds bind (``Controller._keep_path``,
    issue 23) seed 32 no longer stretches the elbow into a stall (it completes without a
    recovery), nor since the admittance hands a decaying offset over to the plan (issue 23 item
    3); the test turns both off to bring about the recovery it checks."""
    import re

    import reactive_lang.control.admittance as admittance
    import reactive_lang.control.controller as controller
    from reactive_lang.runtime.session import RunOptions, Session
    from reactive_lang.runtime.sweep import perturb

    monkeypatch.setattr(controller.Controller, "_limits_bind", lambda self, active: False)
    monkeypatch.setattr(admittance, "_hand_over", lambda dv, dv_next, plan_vel, vel, handing: (plan_vel, dv))
    root = Path(__file__).resolve().parents[1]
    session = Session(perturb(load_scenario(root / "programs" / "scenarios" / "paper_push.toml"), 32), RunOptions())
    result = session.run_program(session.load((root / "programs" / "paper_grasp.rl").read_text(), "paper_grasp.rl"))
    assert result.status == "completed", result.reason
    (rec,) = [e for e in session.events if e["kind"] == "recovery"]
    m = re.search(r"kept within ([\d.]+) mm of the target \(([-\d.]+), ([-\d.]+), ([-\d.]+)\) m", rec["detail"])
    radius, centre = float(m.group(1)) * 1e-3, np.array([float(m.group(k)) for k in (2, 3, 4)])
    a = session.recorder.arrays()
    during = (a["t"] >= rec["t"]) & (a["statement"] == 0)
    d = np.linalg.norm(a["tcp_pos"][during] - centre, axis=1)
    assert d.max() <= radius + 1e-3, (d.max(), radius)
    assert d.max() >= radius - 1e-2  # the row held it there: the joint line alone would leave


def test_an_elbow_pushed_through_its_wall_is_reported_as_the_elbows_violation():
    """500 N on link4 for 0.5 s against a wall on the elbow alone, 1 mm away: the elbow is carried
    7 mm through it (measured from the log's elbow_pos).  The end-of-statement check names the
    elbow, the wall and the amount; the run is not completed."""
    push = Push(start=0.2, duration=0.5, force=(0.0, -500.0, 0.0), site=None, body="link4")
    session, result, summary = run_source("Wait 1.5s with \\y-wall(links=elbow)>=-0.001;", Scenario(pushes=(push,)),
                                          camera=False)
    a = session.log.arrays()
    crossed = -0.001 - float(np.min(np.fmin(a["elbow_pos"][:, 1], a["elbow_pos_steps_min"][:, 1])))
    assert crossed > 0.005
    assert result.status != "completed"
    v = [e["detail"] for e in summary["events"] if e["kind"] == "violation"]
    assert v and v[0].startswith("elbow broke the wall y >= -0.001 (line 1)"), v
    assert f"by {1e3 * crossed:.3g} mm" in v[0]
