"""The Python API as a user who knows only issue #19's page uses it (``import reactive_lang as rl``).

Promises are checked from the log (the MuJoCo plant's true TCP), not from the controller's belief.
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest

import reactive_lang as rl

ROOT = Path(__file__).resolve().parents[1]
TARGET = (0.45, 0.10, 0.35)
GOOD = f"MoveTo pose({TARGET[0]}, {TARGET[1]}, {TARGET[2]}) with \\z-wall>=0.2;\n"
#: a typo'd modifier on line 2 and an undefined name on line 3: both reported at once
BAD = ("# two mistakes\n"
       "MoveTo pose(0.45, 0.10, 0.35) with \\visiblity;\n"
       "MoveTo nowhere;\n")
#: the documented completion tolerance of a Cartesian move (docs/language.md) [m]
POS_TOLERANCE = 1e-3


@pytest.fixture(scope="module")
def good():
    return rl.compile(GOOD, file="good.rl")


@pytest.fixture(scope="module")
def good_run(good, tmp_path_factory):
    out = tmp_path_factory.mktemp("api")
    res = rl.run(good, camera=False, seed=7, log_path=out / "log.npz", summary_path=out / "summary.json")
    return res, out


def test_public_names_are_exported_with_type_hints():
    for name in ("compile", "run", "sweep", "ProgramError", "ScenarioError", "RobotError", "Program",
                 "RunResult", "Scenario", "load_scenario"):
        assert name in rl.__all__ and hasattr(rl, name)
    for fn in (rl.compile, rl.run, rl.sweep, rl.load_scenario):
        assert fn.__annotations__.get("return"), fn.__name__
        assert fn.__doc__ and "Args:" in fn.__doc__


def test_a_bad_program_raises_one_located_error_with_every_diagnostic():
    with pytest.raises(rl.ProgramError) as info:
        rl.compile(BAD, file="bad.rl")
    diags = info.value.diagnostics
    assert len(diags) == 2
    line, col, message, hint = diags[0]
    assert (line, col) == (2, 36)
    assert message == "unknown modifier \\visiblity" and hint == "did you mean \\visibility?"
    assert (diags[1].line, diags[1].col) == (3, 8) and "nowhere" in diags[1].message
    assert diags[1].hint and "let nowhere" in diags[1].hint
    # rendered as the CLI does: file:line:col, the source line, a caret under the column, the hint
    text = str(info.value).splitlines()
    assert text[0] == "bad.rl:2:36: error: unknown modifier \\visiblity"
    assert text[1] == "  MoveTo pose(0.45, 0.10, 0.35) with \\visiblity;"
    assert text[2].index("^") == 2 + 36 - 1
    assert text[3] == "  hint: did you mean \\visibility?"
    assert isinstance(info.value, rl.ReactiveLangError)


def test_a_syntax_error_is_located_too():
    with pytest.raises(rl.ProgramError) as info:
        rl.compile("MoveTo pose(0.4, 0.0, 0.3)\n", file="s.rl")
    (d,) = info.value.diagnostics
    assert d.line == 1 and d.col >= 1 and d.message


def test_the_start_pose_check_uses_the_scenario_the_program_is_compiled_for():
    # the home pose's TCP is at x = 0.307 m: a wall x >= 0.35 is already violated there
    src = "MoveTo pose(0.45, 0.0, 0.35) with \\x-wall>=0.35;\n"
    with pytest.raises(rl.ProgramError) as info:
        rl.compile(src)
    assert "start already violates" in info.value.diagnostics[0].message
    assert info.value.diagnostics[0].line == 1


def test_a_good_run_reaches_its_target_in_the_log(good, good_run):
    res, _ = good_run
    assert isinstance(res, rl.RunResult) and len(good) == 1
    assert res.status == "completed" and res.reason == "" and res.completed
    tcp = res.log["tcp_pos"]
    assert tcp.ndim == 2 and tcp.shape[1] == 3 and len(tcp) == res.summary["cycles"] > 10
    err = float(np.linalg.norm(tcp[-1] - np.array(TARGET)))
    assert err <= POS_TOLERANCE, f"{1e3 * err:.2f} mm from the target"
    start = float(np.linalg.norm(tcp[0] - np.array(TARGET)))
    assert start > 0.1  # it did move
    assert np.all(tcp[:, 2] >= 0.2)  # the declared wall, on the plant's TCP
    assert res.log["t"].shape == (len(tcp),) and res.log["q"].shape == (len(tcp), 7)
    assert list(res.log["image_size"]) == [320, 240]


def test_summary_and_log_are_what_rlang_run_writes(good_run, tmp_path):
    from reactive_lang.cli.main import main

    res, out = good_run
    prog = tmp_path / "good.rl"
    prog.write_text(GOOD)
    code = main(["run", str(prog), "--no-camera", "--seed", "7", "--quiet",
                 "--summary", str(tmp_path / "s.json"), "--log", str(tmp_path / "l.npz")])
    assert code == 0
    cli = json.loads((tmp_path / "s.json").read_text())
    assert set(res.summary) == set(cli)
    assert res.summary["status"] == cli["status"] == "completed"
    for key in ("reason", "cycles", "sim_time_s", "final_tcp_pos", "nominal", "min_wall_margin_m", "qp_size"):
        assert res.summary[key] == cli[key], key
    assert [(s["kind"], s["line"], s["status"]) for s in res.statements] == \
        [(s["kind"], s["line"], s["status"]) for s in cli["statements"]]
    # the summary is the JSON document itself (the file written by summary_path= is equal to it)
    assert json.loads((out / "summary.json").read_text()) == res.summary
    with np.load(tmp_path / "l.npz") as cli_log, np.load(out / "log.npz") as api_log:
        assert set(cli_log.files) == set(res.log) == set(api_log.files)
        np.testing.assert_array_equal(api_log["tcp_pos"], res.log["tcp_pos"])
        np.testing.assert_allclose(cli_log["tcp_pos"], res.log["tcp_pos"], atol=1e-9)


def test_a_blocked_run_is_a_status_not_an_exception():
    prog = rl.compile_file(ROOT / "programs" / "wall_slide.rl")
    res = rl.run(prog, camera=False)
    assert res.status == "failed" and "line 5" in res.reason and "MoveTo" in res.reason
    y = res.log["tcp_pos"][:, 1]
    assert y.min() >= -0.15 - 1e-3  # the wall, kept by the plant's TCP (robust margin: 1 mm)
    assert abs(y[-1] + 0.15) <= 3e-3  # and the arm rests on it
    assert res.statements[-1]["status"] == "blocked"


def test_typed_errors_for_scenarios_robots_and_options(good, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[ball]\nradius = 7.0\n")
    with pytest.raises(rl.ScenarioError) as info:
        rl.run(good, scenario=bad, camera=False)
    assert isinstance(info.value, rl.ProgramError)
    (d,) = info.value.diagnostics
    assert "radius" in d.message and str(bad) in str(info.value)
    with pytest.raises(rl.ProgramError):
        rl.load_scenario(tmp_path / "missing.toml")
    with pytest.raises(rl.ScenarioError):
        rl.parse_scenario("[robot]\nspeed = 3\n")
    with pytest.raises(rl.RobotError) as info:
        rl.compile(GOOD, robot="pandaa")
    assert "unknown robot" in str(info.value) and rl.DEFAULT_ROBOT in str(info.value) and "panda" in str(info.value)
    assert rl.compile(GOOD, robot=rl.DEFAULT_ROBOT).robot == rl.compile(GOOD).robot
    with pytest.raises(ValueError, match="unknown solver"):
        rl.run(good, camera=False, solver="nope")
    with pytest.raises(TypeError):
        rl.run(GOOD)  # a string is not a compiled program
    with pytest.raises(rl.ProgramError) as info:
        rl.compile_file(tmp_path / "nothing.rl")
    assert info.value.diagnostics[0][:2] == (1, 1) and "cannot read" in info.value.diagnostics[0].message


def test_a_scenario_object_and_seed_override(good):
    sc = rl.parse_scenario("seed = 1\n[robot]\nq0 = [0.0, -0.6, 0.0, -2.2, 0.0, 1.6, 0.785]\n")
    res = rl.run(good, scenario=sc, camera=False, seed=5)
    assert res.status == "completed"
    assert res.summary["scenario"] == "<string>"
    # the run started from the scenario's posture (joint 2 in the log's first row)
    assert math.isclose(float(res.log["q"][0, 1]), -0.6, abs_tol=0.01)


def test_sweep_returns_the_trials_as_dicts(tmp_path):
    prog = rl.compile("MoveTo pose(0.40, 0.0, 0.35) with \\compliant-behaviour \\y-wall>=-0.3;\n", "p.rl")
    scenario = ROOT / "programs" / "scenarios" / "push_side.toml"
    seen = []
    trials = rl.sweep(prog, scenario, 2, seed=3, jobs=1, out=tmp_path, progress=seen.append)
    assert isinstance(trials, list) and [t["seed"] for t in trials] == [3, 4] and len(seen) == 2
    for t in trials:
        assert isinstance(t, dict)
        for key in ("reason", "wall_tcp_m", "wall_elbow_m", "joint_position_ratio", "joint_velocity_ratio",
                    "torque_ratio"):
            assert key in t
        # completed or failed, never crashed; a failure names the statement; either way the y-wall held
        assert t["status"] in ("completed", "failed"), t
        if t["status"] == "completed":
            assert t["reason"] == ""
        else:
            assert "line 1" in t["reason"] and "MoveTo" in t["reason"], t["reason"]
        assert t["wall_tcp_m"] >= 0.0 and t["wall_elbow_m"] >= 0.0, t
    data = json.loads((tmp_path / "sweep.json").read_text())
    assert data["trials"] == json.loads(json.dumps(trials)) and data["totals"] == rl.sweep_totals(trials)
    assert (tmp_path / "sweep.csv").read_text().startswith("seed,status,reason")
    with pytest.raises(ValueError):
        rl.sweep(prog, scenario, 0)
