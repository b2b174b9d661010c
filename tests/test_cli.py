"""The `rlang` entry point: exit codes, JSON AST, summary and log written also on failure."""

import json
import os
import stat
import subprocess
import sys

import numpy as np

from reactive_lang.cli.main import main
from reactive_lang.runtime.log import SCHEMA

SUMMARY_KEYS = {"status", "reason", "sim_time_s", "cycles", "statements", "cycle_time_us", "qp_time_us",
                "qp_size", "min_wall_margin_m", "min_image_margin_px", "max_joint_limit_violation",
                "max_torque_ratio", "events"}
LOG_KEYS = {"t", "q", "qd", "u", "tau", "tcp_pos", "elbow_pos", "tcp_ref", "features", "features_true",
            "f_ext_est", "f_ext_true", "qp_time_us", "cycle_time_us", "status", "ball_pos", "image_size"}


def test_version_and_help():
    out = subprocess.run([sys.executable, "-m", "reactive_lang.cli.main", "--version"], capture_output=True,
                         text=True)
    assert out.returncode == 0 and out.stdout.startswith("rlang ")
    assert main([]) == 2


def run_headless(tmp_path, source: str):
    """``rlang run`` on ``source`` without the camera: (exit code, log path, summary path)."""
    prog = tmp_path / "p.rl"
    prog.write_text(source)
    log, summ = tmp_path / "log.npz", tmp_path / "s.json"
    return main(["run", str(prog), "--log", str(log), "--summary", str(summ), "--quiet", "--no-camera"]), log, summ


def test_run_completed_writes_contract_files(tmp_path):
    rc, log, summ = run_headless(tmp_path, "MoveTo pose(0.40, 0.05, 0.35);\n")
    assert rc == 0
    s = json.loads(summ.read_text())
    assert SUMMARY_KEYS <= set(s) and s["status"] == "completed"
    assert s["qp_size"]["variables"] == 7 and s["statements"][0]["status"] == "completed"
    data = np.load(log)
    assert LOG_KEYS <= set(data.files) and set(SCHEMA) <= set(data.files)
    k = s["cycles"]
    assert data["q"].shape == (k, 7) and data["f_ext_true"].shape == (k, 6) and data["features"].shape == (k, 2)
    assert list(data["image_size"]) == [320, 240]
    assert np.all(np.isfinite(data["features_true"]))  # the exact projection, camera or not


def test_run_failure_exits_1_and_still_writes_log_and_summary(tmp_path):
    rc, log, summ = run_headless(tmp_path, "MoveTo pose(0.45, -0.05, 0.30);\n"
                                                  "MoveTo here + (0, -0.3, 0) with \\y-wall>=-0.15 \\timeout=3s;\n")
    assert rc == 1
    s = json.loads(summ.read_text())
    assert s["status"] == "failed" and s["reason"].startswith("line 2: MoveTo:")
    assert np.load(log)["t"].shape[0] == s["cycles"] > 0
    assert not list(tmp_path.glob(".*tmp"))  # atomic writes leave no temporary files
    mask = os.umask(0)
    os.umask(mask)
    for f in (log, summ):  # written as open() writes files (mkstemp alone would leave them 0600)
        assert stat.S_IMODE(f.stat().st_mode) == 0o666 & ~mask


def test_usage_parse_and_scenario_errors_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.rl"
    bad.write_text("MoveTo object with \\visibilty;\n")
    assert main(["run", str(bad), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "did you mean \\visibility?" in err and "Traceback" not in err
    assert main(["run", str(tmp_path / "missing.rl"), "--quiet"]) == 2
    assert "cannot read program" in capsys.readouterr().err
    sc = tmp_path / "s.toml"
    sc.write_text("[ball]\nradius = -1\n")
    good = tmp_path / "good.rl"
    good.write_text("Stop;\n")
    assert main(["run", str(good), "--scenario", str(sc), "--quiet"]) == 2
    assert "'radius' = -1 is invalid" in capsys.readouterr().err
    assert main(["run", str(good), "--solver", "nope", "--quiet"]) == 2


def test_ast_prints_json(tmp_path, capsys):
    prog = tmp_path / "p.rl"
    prog.write_text("MoveTo object with \\y-wall>=-0.4;\n")
    assert main(["ast", str(prog)]) == 0
    tree = json.loads(capsys.readouterr().out)
    st = tree["statements"][0]
    assert tree["node"] == "Program" and st["node"] == "MoveTo"
    assert st["modifiers"][0]["condition"]["value"]["value"] == -0.4
    assert st["span"]["line"] == 1


def test_check_reports_ok(tmp_path, capsys):
    prog = tmp_path / "p.rl"
    prog.write_text("let a = pose(0.4, 0, 0.3);\nMoveTo a;\nStop;\n")
    assert main(["check", str(prog)]) == 0
    assert "ok, 2 statement(s)" in capsys.readouterr().out


def test_bench_json_has_every_stage(capsys):
    assert main(["bench", "--cycles", "200", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for stage in ("snapshot", "otg", "rows", "qp1", "qp2", "total"):
        assert set(out[stage]) == {"median_us", "p99_us", "max_us"} and out[stage]["median_us"] > 0
    assert out["qp_size"]["variables"] == 7 and out["qp_size"]["constraints"] > 20
    assert out["peer_mink"]["median_us"] > 0  # mink is a test dependency: the peer always runs


def test_interrupt_brings_the_arm_to_rest_and_keeps_the_data(tmp_path):
    """Ctrl-C / SIGTERM set the session's interrupt flag: the move brakes, log and summary remain."""
    from reactive_lang.runtime.session import RunOptions, Session

    session = Session(None, RunOptions(camera=False))
    program = session.load("MoveTo pose(0.45, -0.2, 0.25);", "p.rl")
    session.cycle_hooks.append(lambda s, cmd, t: s.t > 0.3 and s.interrupt())
    result = session.run_program(program)
    assert result.status == "failed" and "interrupted" in result.reason
    assert float(np.linalg.norm(session.state.qd)) < 2e-3  # at rest
    summary = session.write(result, tmp_path / "l.npz", tmp_path / "s.json")
    assert summary["statements"][0]["status"] == "interrupted"
    assert np.load(tmp_path / "l.npz")["t"].shape[0] == summary["cycles"]


def test_log_spills_full_chunks_to_disk_and_reads_them_back(tmp_path):
    from reactive_lang.runtime.log import CHUNK, RunLog

    log = RunLog(tmp_path / "spill")
    for k in range(CHUNK * 2 + 10):
        log.append(t=k * 0.004, q=np.full(7, k), status=k % 3)
    assert len(list((tmp_path / "spill").glob("t.*.npy"))) == 2
    t, q, st = log.column("t"), log.column("q"), log.column("status")
    assert t.shape == (CHUNK * 2 + 10,) and q.shape == (CHUNK * 2 + 10, 7)
    assert t[-1] == (CHUNK * 2 + 9) * 0.004 and q[CHUNK + 3, 0] == CHUNK + 3 and st[5] == 2


def test_run_reports_typed_errors_only_as_usage_errors(tmp_path, monkeypatch):
    """Issue 15 item 6: `rlang run` turns rl.ProgramError / ScenarioError / RobotError into exit 2,
    not any ValueError: an internal ValueError is a bug and must not pass for bad input."""
    import pytest

    from reactive_lang import api

    prog = tmp_path / "p.rl"
    prog.write_text("Wait 10ms;\n")

    def broken(*args, **kwargs):
        raise ValueError("an internal bug")

    monkeypatch.setattr(api, "prepare_run", broken)
    with pytest.raises(ValueError, match="an internal bug"):
        main(["run", str(prog), "--no-camera", "--quiet", "--log", str(tmp_path / "l.npz"),
              "--summary", str(tmp_path / "s.json")])
