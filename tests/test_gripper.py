"""The gripper, in the physics: pick-and-place of a free ball checked from the log's true object
position, a missed grasp and an object out of reach fail with their reason, a slipping object is a
``drop``, the payload goes into the controller's model, and the gripper statements compile only
where there are fingers to move.

One run of ``programs/pick_place.rl`` (no camera: the scene's position, ~6 s simulated) serves
several tests; the others are short runs.
"""

from pathlib import Path

import numpy as np
import pytest

import reactive_lang as rl
from reactive_lang.errors import ProgramError
from reactive_lang.runtime.session import RunOptions, Session
from reactive_lang.runtime.sweep import task_outcomes
from reactive_lang.sim.scenario import load_scenario, table_height

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = load_scenario(ROOT / "programs" / "scenarios" / "pick_place.toml")
PLACE = np.array([0.50, -0.10])  # where pick_place.rl puts the ball: 15 cm sideways of (0.50, 0.05)


def _run(source: str, scenario=SCENARIO, camera: bool = False):
    session = Session(scenario, RunOptions(camera=camera))
    result = session.run_program(session.load(source, "test.rl"))
    return session, result, session.summary(result), session.arrays()


@pytest.fixture(scope="module")
def pick_place():
    return _run((ROOT / "programs" / "pick_place.rl").read_text())


def test_pick_and_place_lifts_the_ball_carries_it_and_leaves_it_resting_on_the_table(pick_place):
    _, result, summary, log = pick_place
    assert summary["status"] == "completed", summary["reason"]
    assert [s["kind"] for s in summary["statements"]] == ["Grasp", "MoveTo", "MoveTo", "MoveTo", "Release"]
    ball = log["object_pos"][:, 0]  # the true position (the simulator's), not the controller's belief
    np.testing.assert_allclose(ball, log["ball_pos"])
    start = ball[0]
    assert ball[:, 2].max() - start[2] > 0.05  # really lifted (by ~10 cm)
    assert np.linalg.norm(ball[-1, :2] - PLACE) < 0.02  # put down at the place
    radius = SCENARIO.ball_radius
    assert abs(ball[-1, 2] - (table_height() + radius)) < 2e-3  # resting on the table ...
    last = log["t"] > log["t"][-1] - 0.2
    assert np.ptp(ball[last], axis=0).max() < 1e-3  # ... at rest
    # the fingers let it go and the hand retreated above it
    assert log["gripper_width"][-1] > 2 * radius + 0.01
    assert log["tcp_pos"][-1, 2] > ball[-1, 2] + radius + 0.02


def test_the_ball_is_carried_only_while_held(pick_place):
    """Before the grasp's close and after the release the ball does not move; between them it moves
    with the TCP (within a centimetre)."""
    session, _, summary, log = pick_place
    ball, tcp, k = log["object_pos"][:, 0], log["tcp_pos"], log["statement"]
    grasp_end = np.argmax(k == 1)
    assert np.ptp(ball[: grasp_end - 200], axis=0).max() < 1e-3  # untouched during the approach
    carry = (k >= 1) & (k <= 2)
    offset = ball[carry] - tcp[carry]
    assert np.ptp(offset, axis=0).max() < 0.01
    assert session.hand.held is None and session.robot.payload_kg == 0.0


def test_a_grasp_of_an_object_out_of_reach_fails_with_the_reason():
    far = SCENARIO.with_(ball_pos=(1.4, 0.0, 0.03))
    _, _, summary, log = _run("Grasp ball;", far)
    assert summary["status"] == "failed"
    st = summary["statements"][0]
    assert st["status"] == "failed" and "out of reach" in st["reason"]
    assert len(log["t"]) == 0  # refused before motion: not one control cycle ran


def test_a_missed_grasp_fails_and_names_the_miss():
    """A ball welded in place meets nothing (the scenario's default, ``free = false``): the fingers
    close through it, and the grasp says so from their opening."""
    welded = SCENARIO.with_(ball_free=False)
    session, result, summary, log = _run("Grasp ball;", welded)
    st = summary["statements"][0]
    assert st["status"] == "failed" and st["reason"].startswith("missed ball: the fingers closed to")
    assert log["gripper_width"][-1] < 0.8 * 2 * welded.ball_radius
    assert session.hand.held is None
    # a campaign's trial counts it as a failed grasp, without a drop
    outcome = task_outcomes(result, session.recorder.events, log, session.spec, ())
    assert outcome == {"grasp_failed": True, "drops": 0, "obstacle_gap_m": None}


def test_an_object_too_heavy_for_the_grip_slips_out_a_drop_fails_the_move():
    """1 kg held with 3 N per finger (friction 1.2: 7 N < 9.8 N): the grasp holds it on the table,
    the lift loses it; the drop is an event and the MoveTo fails."""
    heavy = SCENARIO.with_(ball_mass=1.0)
    session, result, summary, log = _run("Grasp ball with \\force=3N;\nMoveTo here + (0, 0, 0.10);", heavy)
    kinds = [(s["kind"], s["status"]) for s in summary["statements"]]
    assert kinds == [("Grasp", "completed"), ("MoveTo", "failed")]
    outcome = task_outcomes(result, session.recorder.events, log, session.spec, ())
    assert not outcome["grasp_failed"] and outcome["drops"] == 1  # (a campaign's trial: dropped)
    assert summary["statements"][1]["reason"].startswith("dropped ball")
    assert any(e["kind"] == "drop" for e in summary["events"])
    assert log["object_pos"][:, 0, 2].max() - log["object_pos"][0, 0, 2] < 0.05  # it was not carried up
    assert session.hand.held is None and session.robot.payload_kg == 0.0


def test_the_payload_is_in_the_model_while_held():
    """A 0.5 kg ball carried: the plant feels its weight (f_ext_true, ~4.9 N down), the sensorless
    force estimate does not (the payload is in the model's dynamics; without it the estimate read
    up to 3.5 N, measured)."""
    heavy = SCENARIO.with_(ball_mass=0.5)
    session, _, summary, log = _run("Grasp ball;\nMoveTo here + (0, 0, 0.10) with \\speed<=0.2;", heavy)
    assert summary["status"] == "completed", summary["reason"]
    lift = log["statement"] == 1
    assert log["f_ext_true"][lift, 2].mean() < -4.0
    assert np.abs(log["f_ext_est"][lift, :3]).max() < 1.0
    assert session.hand.held == "ball" and session.robot.payload_kg == pytest.approx(0.5)


def test_open_and_close_move_the_fingers_to_their_width():
    session, _, summary, log = _run("Open with \\speed=0.2;\nClose with \\width=2cm;\nOpen with \\width=5cm;")
    assert summary["status"] == "completed", summary["reason"]
    width, k, t = log["gripper_width"], log["statement"], log["t"]
    assert width[np.flatnonzero(k == 0)[-1]] > 0.078
    assert abs(width[np.flatnonzero(k == 1)[-1]] - 0.02) < 2e-3
    assert abs(width[-1] - 0.05) < 2e-3
    # \\speed=0.2: the opening grows at 0.2 m/s between 55 and 75 mm; Close's default 0.1 m/s
    a, b = np.flatnonzero((k == 0) & (width > 0.055))[0], np.flatnonzero((k == 0) & (width > 0.075))[0]
    assert 0.17 < (width[b] - width[a]) / (t[b] - t[a]) < 0.21
    a, b = np.flatnonzero((k == 1) & (width < 0.075))[0], np.flatnonzero((k == 1) & (width < 0.035))[0]
    assert 0.085 < (width[a] - width[b]) / (t[b] - t[a]) < 0.105


def test_gripper_statements_compile_only_with_fingers_and_in_range():
    with pytest.raises(ProgramError) as err:
        rl.compile("Grasp ball;", robot="ur5")
    assert "needs a gripper" in str(err.value)
    with pytest.raises(ProgramError) as err:
        rl.compile("Open with \\width=12cm;")
    assert "outside the gripper's range" in str(err.value)
    with pytest.raises(ProgramError) as err:
        rl.compile("Grasp pose(0.5, 0, 0.1);")
    assert "Grasp takes a scene object" in str(err.value)
    with pytest.raises(ProgramError) as err:
        rl.compile("Close with \\force=100N;")
    assert "70 N" in str(err.value)
    prog = rl.compile("Grasp ball with \\force=30N \\speed<=0.2;\nif holding { Release; }")
    assert [s.kind for s in prog.statements] == ["Grasp", "if"]


def test_the_executor_commands_the_fingers_and_reads_them_back():
    """rl.Executor: the step result carries the gripper command; the statement ends when the
    caller's measured opening has settled (a first-order gripper stands in for the caller's)."""
    ex = rl.Executor(rl.compile("Open with \\width=6cm;"))
    q, qd, width = np.array(ex.spec.home, float), np.zeros(7), 0.044
    commands = []
    while not ex.done and len(commands) < 500:
        cmd = ex.step(q, qd, gripper=(width, 0.0))
        if cmd.gripper is not None:
            commands.append(cmd.gripper)
            width += (cmd.gripper.width - width) * 0.2  # the caller's fingers follow
    assert ex.status == "completed", ex.reason
    assert commands and all(abs(c.width - 0.06) < 1e-12 for c in commands)
    assert abs(width - 0.06) < 1e-3 and len(commands) < 100
