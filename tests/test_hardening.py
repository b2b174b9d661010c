"""Issue 17 (hardening): every input that used to give a traceback, an endless run or a lost log.

Each test reproduces one defect of the issue and checks the clean outcome: exit code 2 with a
message naming the file (line, key, index) or the option, before anything moves.
"""

import json
import math
import os
import signal

from pathlib import Path

import numpy as np
import pytest

from reactive_lang.cli.main import main
from reactive_lang.lang.ast import Quantity, Span, to_json
from reactive_lang.lang.errors import RlangError
from reactive_lang.lang.parser import MAX_TARGET_DEPTH, parse, read_source
from reactive_lang.lang.units import split_quantity
from reactive_lang.robot.spec import default_spec
from reactive_lang.sim.scenario import (
    MAX_TOML_NESTING, Scenario, ScenarioError, check_against_limits, load_scenario, parse_scenario,
    scene_names,
)

ROOT = Path(__file__).resolve().parents[1]  # the checkout: tests run from any directory

MOVE = "MoveTo pose(0.40, 0.05, 0.35);\n"


def write(tmp_path, name, content):
    p = tmp_path / name
    (p.write_bytes if isinstance(content, bytes) else p.write_text)(content)
    return p


@pytest.fixture
def no_session(monkeypatch):
    """Fail the test if a Session (the simulated arm) is created: the check must come first."""
    from reactive_lang.runtime import session

    def refuse(*a, **k):
        raise AssertionError("a session was started before the inputs were checked")

    monkeypatch.setattr(session.Session, "__init__", refuse)


# ----------------------------------------------------------------------------- non-finite values
@pytest.mark.parametrize("source, col", [
    ("Wait 1e309s;", 6),
    ("Wait " + "9" * 400 + "s;", 6),
    ("MoveTo pose(0.4,0.1,0.3,1e309,0,0);", 25),
    ("MoveTo pose(0.4, 0.1, 0.3) + (1e400mm, 0, 0);", 31),
])
def test_non_finite_numbers_are_refused_where_they_are_written(source, col):
    with pytest.raises(RlangError) as info:
        parse(source, "inf.rl")
    (d,) = info.value.diagnostics
    assert (d.span.file, d.span.line, d.span.column) == ("inf.rl", 1, col)
    assert "not a finite value" in d.message and len(d.message) < 120  # a 400-digit number is cut short


def test_ast_json_is_strict_even_for_a_non_finite_node(tmp_path, capsys):
    """The parser refuses 1e309, so `rlang ast` never meets one; to_json still writes null."""
    q = Quantity(math.inf, "time", "1e309s", Span("f", 1, 1, 1, 6))
    assert json.loads(json.dumps(to_json(q), allow_nan=False))["value"] is None
    prog = write(tmp_path, "p.rl", "Wait 1e309s;\n")
    assert main(["ast", str(prog)]) == 2
    assert "Infinity" not in capsys.readouterr().out
    prog = write(tmp_path, "q.rl", "Wait 2s; MoveTo pose(0.4, 0, 0.3) + (1cm, 0, 0);\n")
    assert main(["ast", str(prog)]) == 0
    json.loads(capsys.readouterr().out, parse_constant=lambda c: pytest.fail(f"non-strict JSON {c}"))


# ----------------------------------------------------------------------------- large inputs
def test_split_quantity_takes_the_grammars_number_and_a_long_unit_whole():
    assert split_quantity("1e3mm") == (1000.0, "mm")
    assert split_quantity(".5s") == (0.5, "s")
    assert split_quantity("2.e-3m/s") == (0.002, "m/s")
    assert split_quantity("1em") == (1.0, "em")
    unit = "x" * 400_000  # took 99 s when every prefix was tried with float()
    assert split_quantity("3" + unit) == (3.0, unit)
    with pytest.raises(RlangError) as info:
        parse(f"Wait 3{unit};")
    (d,) = info.value.diagnostics
    assert d.message.startswith("unknown unit 'xxx") and len(d.message) < 200
    assert len(info.value.render()) < 1000  # the 400k-character line is shown as a window


def test_every_error_of_a_large_program_is_rendered_at_its_own_line():
    """Rendering split the source once per diagnostic (50k errors took 310 s); the split is shared
    now, and each diagnostic still shows its own line."""
    n = 3000
    source = "".join(f"MoveTo pose(0.4, 0, 0.3) with \\bogus{i};\n" for i in range(n))
    with pytest.raises(RlangError) as info:
        from reactive_lang.lang.compiler import compile_program

        compile_program(parse(source), source)
    text = info.value.render()
    assert len(info.value.diagnostics) == n
    assert text.count("error: unknown modifier") == n
    assert f"<input>:{n}:31: error: unknown modifier \\bogus{n - 1}" in text
    assert f"  MoveTo pose(0.4, 0, 0.3) with \\bogus{n - 1};" in text


@pytest.mark.parametrize("depth", [500, 3000])
def test_long_offset_chains_are_refused_with_a_located_error(depth):
    source = "MoveTo pose(0.4, 0, 0.3)" + " + (0, 0, 0)" * depth + ";"
    with pytest.raises(RlangError) as info:
        parse(source, "deep.rl")
    (d,) = info.value.diagnostics
    assert (d.span.line, d.span.column) == (1, 8)
    assert f"{depth} offsets chained" in d.message and "pose + (dx, dy, dz)" in d.hint


def test_the_longest_allowed_offset_chain_compiles(tmp_path, capsys):
    prog = write(tmp_path, "p.rl", "MoveTo pose(0.4, 0, 0.3)" + " + (0, 0, 1mm)" * MAX_TARGET_DEPTH + ";\n")
    assert main(["check", str(prog)]) == 0
    assert main(["ast", str(prog)]) == 0
    assert capsys.readouterr().out.count('"node": "Offset"') == MAX_TARGET_DEPTH


# ----------------------------------------------------------------------------- encodings
def test_a_byte_order_mark_is_accepted_in_programs_and_scenarios(tmp_path, capsys):
    prog = write(tmp_path, "p.rl", b"\xef\xbb\xbfWait 100ms;\n")
    sc = write(tmp_path, "s.toml", b"\xef\xbb\xbfseed = 3\n")
    assert type(parse(read_source(prog)).statements[0]).__name__ == "Wait"
    assert load_scenario(sc).seed == 3
    assert main(["check", str(prog), "--scenario", str(sc)]) == 0
    # the columns of the first line are those of the file (the mark is read as a space)
    with pytest.raises(RlangError) as info:
        parse("\ufeffWiat 1s;")
    assert info.value.diagnostics[0].span.column == 2


def test_a_program_that_is_not_utf8_is_located_at_its_bad_byte(tmp_path, capsys):
    prog = write(tmp_path, "latin.rl", b"Wait 1s;\nWait 2s; # \xe9t\xe9\n")
    with pytest.raises(RlangError) as info:
        read_source(prog)
    (d,) = info.value.diagnostics
    assert (d.span.file, d.span.line, d.span.column) == (str(prog), 2, 12)
    for argv in (["check", str(prog)], ["ast", str(prog)], ["bench", str(prog)],
                 ["run", str(prog), "--no-camera", "--quiet", "--log", str(tmp_path / "l.npz")]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert f"{prog}:2:12: error: cannot read program: byte 0xe9 is not UTF-8" in err, argv
    assert not (tmp_path / "l.npz").exists()


def test_a_scenario_that_is_not_utf8_is_refused_by_every_command(tmp_path, capsys, no_session):
    sc = write(tmp_path, "latin.toml", b"seed = 1\n# \xe9\n")
    prog = write(tmp_path, "p.rl", MOVE)
    for argv in (["check", str(prog), "--scenario", str(sc)],
                 ["run", str(prog), "--scenario", str(sc), "--no-camera", "--quiet"],
                 ["sweep", str(prog), "--scenario", str(sc), "--trials", "1", "--out", str(tmp_path / "o")],
                 ["identify", "--scenario", str(sc), "--out", str(tmp_path / "f.toml")],
                 ["repl", "--scenario", str(sc)]):
        assert main(argv) == 2, argv
        assert f"{sc}: line 2, column 3: cannot read scenario: byte 0xe9 is not UTF-8" in capsys.readouterr().err


def test_a_scenario_nested_3000_deep_is_refused(tmp_path, capsys, no_session):
    for text in ("a = " + "[" * 3000 + "]" * 3000 + "\n", "a = " + "{x = " * 3000 + "}" * 3000 + "\n"):
        with pytest.raises(ScenarioError, match=f"nested 3000 deep; at most {MAX_TOML_NESTING}"):
            parse_scenario(text, "deep.toml")
    sc = write(tmp_path, "deep.toml", "a = " + "[" * 3000 + "]" * 3000 + "\n")
    assert main(["check", str(write(tmp_path, "p.rl", MOVE)), "--scenario", str(sc)]) == 2
    assert "deep.toml: arrays or tables nested 3000 deep" in capsys.readouterr().err
    # brackets in strings and comments do not count
    assert parse_scenario("# " + "[" * 100 + "\n[[push]]\nstart = 0\nduration = 1\nforce = [0, 0, 1]\n"
                          "site = 'tcp'\n").pushes[0].site == "tcp"


# ----------------------------------------------------------------------------- scenario ranges
def test_q0_outside_the_joint_limits_is_refused_with_file_line_index_and_range(tmp_path, capsys, robot):
    """q0[0] = 3.9 rad swung joint 1 at 18.5 rad/s (8.5x its limit) and the run said 'completed'."""
    lim = robot.limits
    for i in range(7):
        for side, edge in ((-1, lim.q_min[i]), (1, lim.q_max[i])):
            q = list(default_spec().home)
            q[i] = float(edge)  # at the limit: accepted
            check_against_limits(Scenario(q0=tuple(q)), lim.q_min, lim.q_max)
            q[i] = float(edge) + side * 1e-3
            with pytest.raises(ScenarioError) as info:
                check_against_limits(Scenario(q0=tuple(q), source="s.toml"), lim.q_min, lim.q_max)
            assert f"[robot] 'q0'[{i}] = {q[i]:g} rad is outside joint{i + 1}'s limits " \
                   f"[{lim.q_min[i]:g}, {lim.q_max[i]:g}] rad" in str(info.value)
    sc = write(tmp_path, "q0.toml", "seed = 1\n[robot]\nq0 = [3.9, 0, 0, -1, 0, 1, 0]\n")
    prog = write(tmp_path, "p.rl", "Wait 2s;\n")
    for argv in (["check", str(prog), "--scenario", str(sc)],
                 ["run", str(prog), "--scenario", str(sc), "--no-camera", "--quiet",
                  "--log", str(tmp_path / "l.npz")]):
        assert main(argv) == 2
        assert f"{sc}: line 3: [robot] 'q0'[0] = 3.9 rad is outside joint1's limits [-2.8973, 2.8973] rad" \
               in capsys.readouterr().err
    assert not (tmp_path / "l.npz").exists()


@pytest.mark.parametrize("key, value, allowed", [("site", "nope", "elbow, tcp"),
                                                  ("body", "link0", "link1, link2"),
                                                  ("body", "ball", "link7, hand")])
def test_a_push_at_an_unknown_site_or_body_is_refused_by_check_run_and_sweep(tmp_path, capsys, key, value, allowed):
    sc = write(tmp_path, "push.toml", "[[push]]\nstart = 0.5\nduration = 0.5\nforce = [0, 1, 0]\n\n"
                                      f"[[push]]\nstart = 1\nduration = 0.5\nforce = [0, 1, 0]\n{key} = '{value}'\n")
    prog = write(tmp_path, "p.rl", MOVE)
    for argv in (["check", str(prog), "--scenario", str(sc)],
                 ["run", str(prog), "--scenario", str(sc), "--no-camera", "--quiet"],
                 ["sweep", str(prog), "--scenario", str(sc), "--trials", "1", "--out", str(tmp_path / "o")]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert f"{sc}: line 10: [[push]] #2 '{key}' = '{value}' is not a {key} of the scene; allowed: " in err
        assert allowed in err
    assert "tcp" in scene_names()[0] and "hand" in scene_names()[1]


def test_scenario_messages_name_the_line_and_the_element(tmp_path):
    with pytest.raises(ScenarioError) as info:
        parse_scenario("seed = 2\n\n[ball]\npos = [0.4, 0.1, 7.0]\n", "b.toml")
    assert str(info.value).startswith("b.toml: line 4: [ball] 'pos' = [0.4, 0.1, 7.0] is invalid")
    assert "(element [2] = 7.0 is not)" in str(info.value)
    with pytest.raises(ScenarioError, match=r"duration' = 1e\+300 is invalid; expected a number in \(0.0, 3600.0\]"):
        parse_scenario("[[occlusion]]\nstart = 1\nduration = 1e300\n", "o.toml")


# ----------------------------------------------------------------------------- output paths
def _run_argv(tmp_path, *extra):
    prog = write(tmp_path, "p.rl", MOVE)
    return ["run", str(prog), "--no-camera", "--quiet", *extra]


@pytest.mark.parametrize("option", ["--log", "--summary", "--video"])
def test_an_output_file_that_is_a_folder_is_refused_before_motion(tmp_path, capsys, no_session, option):
    folder = tmp_path / "adir"
    folder.mkdir()
    assert main(_run_argv(tmp_path, option, str(folder))) == 2
    assert f"rlang run: error: {option} {folder}: is a folder; give a file name" in capsys.readouterr().err


@pytest.mark.parametrize("option", ["--log", "--summary", "--video", "--plot"])
def test_an_output_below_a_file_or_unwritable_is_refused_before_motion(tmp_path, capsys, no_session, option):
    afile = write(tmp_path, "afile", "x")
    assert main(_run_argv(tmp_path, option, str(afile / "x.out"))) == 2
    assert f"{option} {afile / 'x.out'}: {afile} is a file, not a folder" in capsys.readouterr().err
    assert main(_run_argv(tmp_path, option, "/proc/self/nope/x.out")) == 2  # even root cannot write there
    assert f"{option} /proc/self/nope/x.out: cannot write to " in capsys.readouterr().err


def test_plot_into_a_file_and_one_path_for_log_and_summary_are_refused(tmp_path, capsys, no_session):
    afile = write(tmp_path, "afile", "x")
    assert main(_run_argv(tmp_path, "--plot", str(afile))) == 2
    assert f"--plot {afile}: is a file, not a folder" in capsys.readouterr().err
    same = tmp_path / "same"
    assert main(_run_argv(tmp_path, "--log", str(same), "--summary", str(same))) == 2
    assert f"--summary {same}: the same path as --log" in capsys.readouterr().err
    assert not same.exists()


def test_sweep_identify_and_bench_options_are_checked_first(tmp_path, capsys, no_session, monkeypatch):
    import reactive_lang.runtime.identify as identify

    monkeypatch.setattr(identify, "identify", lambda *a: pytest.fail("identify ran before --out was checked"))
    prog = write(tmp_path, "p.rl", MOVE)
    sc = str(ROOT / "programs/scenarios/push_side.toml")
    afile = write(tmp_path, "afile", "x")
    cases = [
        (["sweep", str(prog), "--scenario", sc, "--trials", "2", "--out", str(afile)], f"--out {afile}: is a file"),
        (["sweep", str(prog), "--scenario", sc, "--trials", "2", "--seed", "-5", "--out", str(tmp_path / "o")],
         "--seed -5: a seed must be a non-negative integer"),
        (["run", str(prog), "--seed", "-5"], "--seed -5: a seed must be a non-negative integer"),
        (["identify", "--out", str(tmp_path)], f"--out {tmp_path}: is a folder"),
        (["identify", "--out", str(tmp_path / "f.toml"), "--seed", "-1"], "--seed -1: a seed must be"),
        (["bench", "--solver", "nope"], "rlang bench: error: --solver 'nope' is unknown; available: daqp"),
        (["run", str(prog), "--solver", "nope"], "rlang run: error: --solver 'nope' is unknown"),
    ]
    for argv, needle in cases:
        assert main(argv) == 2, argv
        assert needle in capsys.readouterr().err, argv


# ----------------------------------------------------------------------------- --quiet, signals
def test_quiet_still_prints_a_failure_on_one_line(tmp_path, capsys):
    prog = write(tmp_path, "far.rl", "MoveTo here + (1.7, 0, 0);\n")  # out of reach, known at run time
    assert main(["run", str(prog), "--no-camera", "--quiet", "--log", str(tmp_path / "l.npz"),
                 "--summary", str(tmp_path / "s.json")]) == 1
    out = capsys.readouterr()
    assert out.out == ""
    (line,) = out.err.strip().splitlines()
    assert line.startswith(f"rlang run: {prog}: failed: line 1: MoveTo: target") and "out of reach" in line


def _no_tmp(folder):
    return [p.name for p in folder.iterdir() if p.name.endswith(".tmp")]


def test_signals_during_the_final_write_are_deferred_and_nothing_is_lost(tmp_path, monkeypatch):
    """A second Ctrl-C, then SIGTERM, while the log and summary are written: both files are
    written whole, no .tmp is left, and the exit code says Ctrl-C (130)."""
    from reactive_lang.runtime import session as rs

    real_write = rs.Session.write

    def write_under_signals(self, *a, **k):
        os.kill(os.getpid(), signal.SIGINT)
        os.kill(os.getpid(), signal.SIGINT)
        os.kill(os.getpid(), signal.SIGTERM)
        return real_write(self, *a, **k)

    monkeypatch.setattr(rs.Session, "write", write_under_signals)
    log, summ = tmp_path / "l.npz", tmp_path / "s.json"
    before = signal.getsignal(signal.SIGINT)  # the default handler, or SIG_IGN in a background CI job
    assert main(_run_argv(tmp_path, "--log", str(log), "--summary", str(summ))) == 130
    assert json.loads(summ.read_text())["status"] == "completed"
    assert len(np.load(log)["t"]) == json.loads(summ.read_text())["cycles"] > 0
    assert _no_tmp(tmp_path) == []
    assert signal.getsignal(signal.SIGINT) is before  # handlers restored after


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_during_motion_brakes_writes_and_exits_130_or_143(tmp_path, monkeypatch, signum, code):
    from reactive_lang.runtime import session as rs

    real = rs.Session.run_program

    def signal_in_motion(session, command, timings):
        if session.t >= 0.5 and not sent:
            sent.append(session.t)
            os.kill(os.getpid(), signum)
            os.kill(os.getpid(), signum)  # a second one changes nothing

    def signalled(session, *a, **k):
        session.cycle_hooks.append(signal_in_motion)
        return real(session, *a, **k)

    sent = []
    monkeypatch.setattr(rs.Session, "run_program", signalled)
    prog = write(tmp_path, "long.rl", "MoveTo pose(0.3, -0.3, 0.5) with \\speed<=0.1;\nWait 300s;\n")
    log, summ = tmp_path / "l.npz", tmp_path / "s.json"
    assert main(["run", str(prog), "--no-camera", "--quiet", "--log", str(log), "--summary", str(summ)]) == code
    s = json.loads(summ.read_text())
    assert s["status"] == "failed" and "line 1: MoveTo: interrupted: arm brought to rest" in s["reason"]
    assert len(s["statements"]) == 1 and s["sim_time_s"] < sent[0] + 2.5
    a = np.load(log)
    moving = a["t"] >= sent[0] - 0.01
    assert np.linalg.norm(a["qd"][moving][0]) > 0.05  # it was moving when the signal came
    assert np.linalg.norm(a["qd"][-1]) < 1e-2  # and it is at rest at the end
    assert _no_tmp(tmp_path) == []


@pytest.mark.parametrize("signum, code, word", [(signal.SIGINT, 130, "interrupted"),
                                                 (signal.SIGTERM, 143, "terminated")])
def test_a_signal_during_start_up_exits_cleanly(tmp_path, capsys, monkeypatch, signum, code, word):
    import reactive_lang.sim.scenario as scenarios

    real = scenarios.load_scenario  # what `rlang run` reads its scenario with, at start-up

    def signalled(*a, **k):
        os.kill(os.getpid(), signum)
        return real(*a, **k)

    monkeypatch.setattr(scenarios, "load_scenario", signalled)
    log = tmp_path / "l.npz"
    assert main(_run_argv(tmp_path, "--log", str(log))) == code
    err = capsys.readouterr().err
    assert f"rlang run: {word}" in err and "Traceback" not in err
    assert not log.exists()


def test_an_interrupted_atomic_write_keeps_the_old_file_and_leaves_no_tmp(tmp_path):
    from reactive_lang.runtime.log import write_npz

    target = write(tmp_path, "s.npz", "old")
    seen = []

    class Interrupting:
        """An array that a Ctrl-C interrupts while numpy converts it, after the first one was written."""

        def __array__(self, *a, **k):
            seen.append(_no_tmp(tmp_path))  # writing through a temporary file, now
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_npz(target, {"first": np.arange(1000.0), "second": Interrupting()})
    assert len(seen) == 1 and len(seen[0]) == 1
    assert target.read_text() == "old" and _no_tmp(tmp_path) == []


def test_a_300n_push_that_overshoots_the_joint_limits_is_not_reported_completed():
    from conftest import run_source
    from reactive_lang.sim.scenario import Push

    _, result, summary = run_source("Wait 2s;", Scenario(pushes=(Push(0.3, 0.5, (0.0, -300.0, 0.0)),)),
                                    camera=False)
    assert summary["max_joint_limit_violation"] > 0.05  # measured: 0.10 rad past a limit
    assert result.status != "completed"


def test_run_sweep_refuses_a_negative_seed_instead_of_crashing_every_trial():
    from reactive_lang.runtime.sweep import run_sweep

    with pytest.raises(ValueError, match="non-negative integer, got -5"):
        run_sweep(MOVE, "p.rl", Scenario(), 2, -5, 1, False, None)


def test_sigterm_ends_the_repl_with_143_though_the_repl_survives_ctrl_c(monkeypatch, capsys):
    """The REPL catches KeyboardInterrupt (Ctrl-C keeps it alive); SIGTERM must still end it."""

    class Input:
        def isatty(self):
            return False

        def __iter__(self):
            yield "Wait 10ms;"
            os.kill(os.getpid(), signal.SIGTERM)
            yield "Wait 10ms;"

    monkeypatch.setattr("sys.stdin", Input())
    assert main(["repl", "--no-camera"]) == 143
    out = capsys.readouterr()
    assert out.out.count("Wait: completed") == 1 and "rlang repl: terminated (SIGTERM)" in out.err


def test_checking_the_output_paths_creates_nothing(tmp_path):
    """A run refused for its program leaves no folders behind; a good run creates them."""
    bad = write(tmp_path, "bad.rl", "MoveTo pose(;\n")
    log = tmp_path / "a" / "b" / "l.npz"
    assert main(["run", str(bad), "--no-camera", "--quiet", "--log", str(log),
                 "--summary", str(tmp_path / "c" / "s.json"), "--plot", str(tmp_path / "d")]) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.rl"]
    assert main(_run_argv(tmp_path, "--log", str(log), "--summary", str(tmp_path / "c" / "s.json"))) == 0
    assert log.is_file() and (tmp_path / "c" / "s.json").is_file()
