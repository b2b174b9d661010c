"""Motion semantics a robot programmer can trust (the runtime's part of issue 16): each promise is
checked on a program of our own, from the log (the plant's measured state, the ball's true
position), never from what the controller believes."""

import json
from pathlib import Path

import numpy as np
import pytest

from conftest import run_source
from reactive_lang.cli.main import main
from reactive_lang.sim.scenario import Push, Scenario

ROOT = Path(__file__).resolve().parents[1]


def test_the_papers_nominal_run_exits_1_and_names_the_crossing(tmp_path):
    """Item 5: the paper's experiment 1 (no uncertainty bounds) crosses the wall by a fraction of a
    millimetre; that is the paper's failure, not a completion."""
    summ = tmp_path / "s.json"
    rc = main(["run", str(ROOT / "programs" / "paper_grasp.rl"), "--scenario",
               str(ROOT / "programs" / "scenarios" / "paper_push.toml"), "--nominal", "--quiet",
               "--summary", str(summ), "--log", str(tmp_path / "l.npz")])
    s = json.loads(summ.read_text())
    a = np.load(tmp_path / "l.npz")
    # the wall is y >= -0.4, from the log: the rows and the physics steps between them
    crossed = float(np.min(np.fmin(a["tcp_pos"][:, 1], a["tcp_pos_steps_min"][:, 1]) + 0.4))
    assert crossed < 0 and rc == 1 and s["status"] == "violated"
    v = [e for e in s["events"] if e["kind"] == "violation"]
    assert v and v[0]["detail"].startswith("tcp broke the wall y >= -0.4 (line 6)")
    assert f"{-1e3 * crossed:.3g} mm" in v[0]["detail"]
    assert s["min_wall_margin_m"] == pytest.approx(crossed)


def test_margins_count_only_the_statements_that_declared_the_wall():
    """Item 5: the first move goes to y = 0.25; the wall y <= 0 is declared only for the last."""
    session, result, s = run_source("MoveTo pose(0.45, 0.25, 0.30);\nMoveTo pose(0.45, -0.10, 0.30);\n"
                                    "MoveTo pose(0.45, -0.20, 0.30) with \\y-wall<=0.0;", camera=False)
    a = session.log.arrays()
    last = a["statement"] == 2
    assert result.status == "completed" and np.max(a["tcp_pos"][:, 1]) > 0.24  # beyond, but before the wall
    worst = min(np.min(-a["tcp_pos"][last, 1]), np.min(-a["elbow_pos"][last, 1]))  # links=both by default
    assert s["min_wall_margin_m"] == pytest.approx(float(worst), abs=1e-9) and worst > 0
    assert not [e for e in s["events"] if e["kind"] == "violation"]


def test_a_joint_velocity_violation_under_a_violent_push_is_an_outcome():
    """Item 5: 100 N for 0.5 s drives joint 5 past its velocity limit: the run says so, by joint."""
    push = Push(start=0.2, duration=0.5, force=(0.0, -100.0, 0.0))
    session, result, s = run_source("Wait 1.0s;", Scenario(pushes=(push,)), camera=False)
    a = session.log.arrays()
    over = np.abs(a["qd"]) / session.robot.limits.qd_max
    assert over.max() > 1 and result.status != "completed"
    worst = int(np.argmax(over.max(axis=0)))
    assert any(e["kind"] == "violation" and e["detail"].startswith(f"joint{worst + 1} broke the joint velocity")
               for e in s["events"])


def test_a_statement_that_starts_beyond_its_wall_is_refused_before_motion():
    """Item 4: the elbow starts 109 mm beyond x >= 0: refused, nothing moves, the run fails."""
    session, result, s = run_source("MoveTo pose(0.35, 0, 0.30);\nMoveTo pose(0.55, 0, 0.30) with \\x-wall>=0.0;",
                                    camera=False)
    a = session.log.arrays()
    first = a["statement"] == 0
    assert result.status == "failed" and "elbow starts" in result.reason and "beyond the wall x >= 0" in result.reason
    assert not np.any(a["statement"] == 1)  # not one cycle of the refused statement
    assert np.linalg.norm(a["tcp_pos"][first][-1] - [0.35, 0, 0.30]) < 2e-3


def test_a_pushed_stiff_move_finishes():
    """Item 8: a stiff move pushed for 0.3 s and released comes back and completes at its target."""
    push = Push(start=0.4, duration=0.3, force=(0.0, 40.0, 0.0))
    session, result, s = run_source("MoveTo pose(0.45, -0.15, 0.35) with \\speed<=0.2;", Scenario(pushes=(push,)),
                                    camera=False)
    a = session.log.arrays()
    assert result.status == "completed", result.reason
    assert np.linalg.norm(a["tcp_pos"][-1] - [0.45, -0.15, 0.35]) < 1.5e-3


def test_move_to_object_ends_at_the_object_when_it_starts_near_the_image_border():
    """Item 9: the target follows the camera's estimate as it approaches; the TCP ends within 3 mm
    of the ball's true centre (the first estimate, near the border, is centimetres off)."""
    sc = Scenario(ball_pos=(0.30, 0.20, 0.05))
    session, result, s = run_source("MoveTo object with \\visibility;", sc)
    a = session.log.arrays()
    assert result.status == "completed", result.reason
    assert np.linalg.norm(a["tcp_pos"][-1] - a["ball_pos"][-1]) < 3e-3


def test_without_a_camera_the_object_is_the_true_position_and_the_run_says_so():
    """Item 9: --no-camera moves to the scene's true object position, and the event says so."""
    session, result, s = run_source("MoveTo object;", Scenario(ball_pos=(0.45, 0.05, 0.05)), camera=False)
    located = [e["detail"] for e in s["events"] if e["kind"] == "located"]
    assert result.status == "completed" and located and "true position (no camera)" in located[0]


def test_a_guarded_move_that_touches_nothing_has_failed_and_here_keeps_the_pose():
    """Item 10: \\until force>.. that reaches its target without contact fails (as RAPID SearchL);
    ``here`` is the TCP pose at the statement's start."""
    session, result, s = run_source("MoveTo pose(0.45, 0.0, 0.30);\nMoveTo here + (0, 0, 5cm);\n"
                                    "MoveTo here + (0, 0, -0.10) with \\until force>15N \\speed<=0.1;", camera=False)
    a = session.log.arrays()
    second = a["statement"] == 1
    assert np.linalg.norm(a["tcp_pos"][second][-1] - [0.45, 0.0, 0.35]) < 1.5e-3  # here + 5 cm
    assert result.status == "failed" and "no contact" in result.reason and "line 3" in result.reason


def test_wait_ends_at_rest():
    """Item 12: a Wait pushed until its last moment does not end while the arm still moves."""
    push = Push(start=0.5, duration=0.45, force=(0.0, -20.0, 0.0))
    session, result, s = run_source("Wait 1s with \\compliant-behaviour;\nStop;", Scenario(pushes=(push,)),
                                    camera=False)
    a = session.log.arrays()
    after_wait = np.flatnonzero(a["statement"] == 0)[-1] + 1  # the state the Wait's last command led to
    assert s["statements"][0]["duration_s"] >= 1.0
    if s["statements"][0]["status"] == "completed":
        assert np.linalg.norm(a["qd"][after_wait]) < 0.05
    else:  # or it says it could not come to rest
        assert "still moves" in s["statements"][0]["reason"]


@pytest.mark.parametrize("source,message", [
    ("MoveTo pose(1.5, 0, 0.3);", "out of reach"),
    ("MoveJ [0, 0, 0, 0, 0, 0, 0];", "1:17: error: joint4 = 0.000 rad is outside its limits"),
    ("MoveTo pose(0.5, 0, 0.3) with \\x-wall<=0.4;", "beyond its own wall x <= 0.4"),
    ("always \\z-wall>=0.35;\nMoveTo pose(0.5, 0, 0.3);", "beyond its own wall z >= 0.35 (line 1)"),
    ("MoveJ [0, -0.785, 0, -135, 0, 1.571, 0.785];", "more than a full turn: radians by mistake?"),
    ("MoveTo pose(0.4, 0, 0.3, 0, 0, 90);", "more than a full turn"),
])
def test_what_a_constant_program_gets_wrong_is_refused_before_motion(tmp_path, capsys, source, message):
    """Item 11: exit 2 and a located error; nothing runs."""
    prog = tmp_path / "p.rl"
    prog.write_text(source + "\n")
    assert main(["check", str(prog)]) == 2
    err = capsys.readouterr().err
    assert f"{prog}:" in err and message in err


def test_visibility_without_the_camera_is_refused_before_motion(tmp_path, capsys):
    prog = tmp_path / "p.rl"
    prog.write_text("MoveTo object with\n  \\visibility;\n")
    assert main(["run", str(prog), "--no-camera", "--quiet", "--summary", str(tmp_path / "s.json")]) == 2
    err = capsys.readouterr().err
    assert f"{prog}:2:3:" in err and "needs the camera" in err


def test_duplicates_and_statements_after_stop_are_warnings(tmp_path, capsys):
    prog = tmp_path / "p.rl"
    prog.write_text("let a = pose(0.4, 0, 0.3);\nlet a = pose(0.45, 0, 0.3);\n"
                    "MoveTo a with \\speed<=0.2 \\speed<=0.3;\nStop;\nWait 1s;\n")
    assert main(["check", str(prog)]) == 0
    out = capsys.readouterr()
    text = out.out + out.err
    assert f"{prog}:2:1: warning: 'a' is defined again" in text
    assert f"{prog}:3:" in text and "\\speed is given twice" in text
    assert f"{prog}:5:1: warning: this statement is never executed" in text


def test_every_run_is_bounded_by_the_scenarios_maximum_time():
    """Issue 17: [sim] max_time_s bounds the run: a 5 s Wait under a 1 s bound ends on time, braked,
    with a timeout that says why."""
    session, result, s = run_source("Wait 5s;", Scenario(max_time_s=1.0), camera=False)
    a = session.log.arrays()
    assert result.status == "failed" and "maximum time" in result.reason
    assert s["statements"][0]["status"] == "timeout"
    assert 0.99 <= a["t"][-1] <= 1.1 and np.linalg.norm(a["qd"][-1]) < 1e-2  # the last row is one cycle before


def test_a_stop_brakes_to_rest_where_it_ends_and_never_drives_back():
    """Interrupts, the run's maximum time and timeouts brake the arm to rest along its path; it is
    not driven back to where the stop was asked for (it reversed 86 mm at 0.33 m/s before)."""
    for scenario, program in ((Scenario(max_time_s=1.5), "MoveTo pose(0.45, 0.25, 0.35);\nMoveTo pose(0.45, -0.25, 0.35);"),
                              (None, "MoveTo pose(0.45, 0.25, 0.35);\nMoveTo pose(0.45, -0.25, 0.35) with \\timeout=0.8s;")):
        session, result, s = run_source(program, scenario, camera=False)
        a = session.log.arrays()
        last = a["statement"] == 1
        y = a["tcp_pos"][last, 1]
        moving = np.flatnonzero(np.diff(y) < -1e-3 * 0.004)  # rows still going towards -y
        assert s["statements"][1]["status"] == "timeout"
        assert y[-1] - y.min() < 2e-3  # no reversal beyond 2 mm from the furthest point
        assert np.linalg.norm(session.state.qd) < 1e-2 and len(moving) > 10  # at rest at the end; it did move


def test_modifiers_are_case_insensitive_and_limits_raised_over_always_are_warned(tmp_path, capsys):
    prog = tmp_path / "p.rl"
    prog.write_text("always \\speed<=0.1;\nmoveto POSE(0.4, 0, 0.3) WITH \\SPEED<=0.4;\n")
    assert main(["check", str(prog)]) == 0
    err = capsys.readouterr().err
    assert f"{prog}:2:31: warning: this speed limit (0.4) raises the always one (0.1 (line 1))" in err
    session, result, s = run_source("moveto POSE(0.40, 0, 0.30) WITH \\SPEED<=0.05;", camera=False)
    a = session.log.arrays()
    assert result.status == "completed"
    assert np.max(np.linalg.norm(np.diff(a["tcp_pos"], axis=0), axis=1)) / 0.004 < 0.05 * 1.03


def test_a_constant_target_within_its_walls_robust_margin_is_refused(tmp_path, capsys):
    """1 mm inside y >= -0.201 is within the 2.5 mm the robust bound keeps the TCP from the wall:
    the move could never complete (it ended blocked 1 mm short)."""
    prog = tmp_path / "p.rl"
    prog.write_text("MoveTo pose(0.45, 0, 0.35);\nMoveTo pose(0.45, -0.2, 0.35) with \\y-wall>=-0.201;\n")
    assert main(["check", str(prog)]) == 2
    err = capsys.readouterr().err
    assert f"{prog}:2:8: error: the target lies 1.0 mm inside its wall y >= -0.201" in err


@pytest.mark.parametrize("source,hint", [
    ("MoveTo pose(0.45, 0, 0.35\nWait 1s;\n", "hint: is a ')' missing? the '(' at line 1, column 12 is not closed"),
    ("MoveJ [0, 0, 0, -1.5, 0, 1.5, 0;\n", "hint: is a ']' missing? the '[' at line 1, column 7 is not closed"),
    ("MoveTo above object by 10 cm;\n", "hint: write the unit right after the number, without a space: 10cm"),
])
def test_syntax_errors_hint_at_the_real_mistake(tmp_path, capsys, source, hint):
    """Item 11: a missing bracket names the bracket left open (not a missing ';'); `by 10 cm`."""
    prog = tmp_path / "p.rl"
    prog.write_text(source)
    assert main(["check", str(prog)]) == 2
    err = capsys.readouterr().err
    assert hint in err and "expected ')', ',', ']'" not in err
