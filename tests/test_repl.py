"""The REPL driven by a script of inputs: statements, persistence, an error and a recovery."""

import io
import json

from reactive_lang.cli.repl import Repl, run_repl
from reactive_lang.runtime.session import RunOptions, Session


def test_scripted_session_with_error_and_recovery(tmp_path):
    repl = Repl(Session(None, RunOptions(camera=False)))
    assert repl.feed(":help").startswith("statements end with ';'")
    assert repl.feed("let a = pose(0.40, 0.05, 0.35);") == ""
    assert repl.feed("always \\z-wall>=0.1;") == ""
    # multi-line input runs when the ';' arrives
    assert repl.feed("MoveTo a") == "" and repl.prompt.startswith("....")
    out = repl.feed("  with \\speed<=0.3;")
    assert "MoveTo: completed" in out
    err = repl.feed("MoveTo a with \\visibilty;")
    assert "error: unknown modifier \\visibilty" in err and "did you mean \\visibility?" in err
    assert "^" in err
    # the session continues, let and always persist
    out = repl.feed("MoveTo a + (0, 0.05, 0);")
    assert "completed" in out
    state = repl.feed(":state")
    assert "TCP [m] = [0.4" in state and "t = " in state
    prog = tmp_path / "p.rl"
    prog.write_text("Wait 100ms;\n")
    assert "Wait: completed" in repl.feed(f":load {prog}")
    assert "wrote" in repl.feed(f":plot {tmp_path / 'figs'}")
    assert repl.feed(":reset") == "reset to the scenario's start" and repl.session.t == 0.0
    assert "unknown name 'a'" in repl.feed("MoveTo a;")  # forgotten after :reset
    repl.feed(":quit")
    assert repl.done


def test_run_repl_reads_a_pipe():
    out = io.StringIO()
    run_repl(Session(None, RunOptions(camera=False)), io.StringIO("Wait 50ms;\n:quit\nWait 1s;\n"), out)
    assert "Wait: completed" in out.getvalue() and out.getvalue().count("completed") == 1


def test_ctrl_c_during_a_motion_brakes_to_rest_and_keeps_the_session():
    """Ctrl-C (SIGINT) in the middle of a MoveTo: the arm brakes to rest, the statement ends as
    interrupted, the rest of the input is not run, and the next statement runs normally."""
    import os
    import signal

    import numpy as np

    repl = Repl(Session(None, RunOptions(camera=False)))
    sent = []

    def ctrl_c(session, command, timings):
        if session.t >= 0.4 and not sent:
            sent.append(session.t)
            os.kill(os.getpid(), signal.SIGINT)

    repl.session.cycle_hooks.append(ctrl_c)
    before = signal.getsignal(signal.SIGINT)  # the default handler, or SIG_IGN in a background CI job
    out = repl.feed("MoveTo pose(0.3, -0.3, 0.5) with \\speed<=0.1; Wait 1s;")
    assert "MoveTo: interrupted" in out and "arm brought to rest" in out
    assert "1 statement(s) of this input not run" in out
    a = repl.session.log.arrays()
    assert np.linalg.norm(a["qd"][a["t"] >= sent[0] - 0.01][0]) > 0.05  # moving when Ctrl-C came
    assert np.linalg.norm(a["qd"][-1]) < 1e-2 and repl.session.t < sent[0] + 2.5  # braked to rest
    assert signal.getsignal(signal.SIGINT) is before  # the REPL's Ctrl-C handler is gone again
    t = repl.session.t
    out = repl.feed("Wait 100ms;")  # the session goes on
    assert "Wait: completed" in out and repl.session.t > t


def test_bad_inputs_do_not_end_the_repl(tmp_path):
    repl = Repl(Session(None, RunOptions(camera=False)))
    err = repl.feed("MoveTo pose(0.4, 0.1, 0.3, 1e309, 0, 0);")
    assert "<repl>:1:28: error: number '1e309' is too large" in err
    latin = tmp_path / "latin.rl"
    latin.write_bytes(b"Wait 1s; # \xe9\n")
    assert f"{latin}:1:12: error: cannot read program: byte 0xe9 is not UTF-8" in repl.feed(f":load {latin}")
    deep = tmp_path / "deep.rl"
    deep.write_text("MoveTo pose(0.4, 0, 0.3)" + " + (0, 0, 0)" * 500 + ";\n")
    assert "500 offsets chained on one target" in repl.feed(f":load {deep}")
    assert repl.feed(":plot /proc/self/nope/figs").startswith("error: :plot /proc/self/nope/figs: cannot write")
    afile = tmp_path / "afile"
    afile.write_text("x")
    assert "is a file, not a folder" in repl.feed(f":plot {afile}")
    assert "error: :load needs a file name" == repl.feed(":load")
    assert "Wait: completed" in repl.feed("Wait 50ms;")  # still alive


def test_lines_are_the_inputs_and_state_lists_what_always_declared(tmp_path):
    """Issue 16 item 12: the REPL reported every statement as "line 3" and :load was off by the
    persistent let/always lines; :state said no constraint was active right after `always`."""
    repl = Repl(Session(None, RunOptions(camera=False)))
    repl.feed("always \\z-wall>=0.1;")
    repl.feed("let a = pose(0.4, 0.05, 0.3);")
    assert "declared (let/always, for every statement): always \\z-wall>=0.1; let a" in repl.feed(":state")
    assert repl.feed("MoveTo a;").startswith("line 1 MoveTo: completed")
    prog = tmp_path / "p.rl"
    prog.write_text("MoveTo a;\nMoveTo a + (0.01, 0, 0);\nMoveTo pose(1.6, 0, 0.3);\n")
    assert f"{prog}:3:8: error: target (1.600, 0.000, 0.300) m is out of reach" in repl.feed(f":load {prog}")


def test_load_runs_nothing_after_stop_and_shows_the_warning(tmp_path):
    """A program :load-ed behaves as under ``rlang run``: the compiler's warning about the
    statement after Stop is shown, and that statement does not run."""
    repl = Repl(Session(None, RunOptions(camera=False)))
    assert "Home" in repl.feed(":help")
    prog = tmp_path / "p.rl"
    prog.write_text("Wait 50ms;\nStop;\nMoveTo pose(0.40, 0.05, 0.35);\n")
    out = repl.feed(f":load {prog}")
    assert "p.rl:3:1: warning: this statement is never executed" in out
    assert "line 2 Stop: completed" in out and "stopped: 1 statement(s) after it not run" in out
    assert "MoveTo" not in out.split("stopped:")[1] and repl.session.state.t < 1.0
    assert "Wait: completed" in repl.feed("Wait 50ms;")  # the session goes on


def test_a_paced_repl_keeps_the_simulation_to_the_wall_clock():
    """On a terminal the REPL runs in real time (``rlang repl --fast``: as fast as it computes).
    Checked with a clock that advances only when the pacer sleeps: over a 0.5 s Wait the sleeps add
    up to the simulated time, and nothing is slept between inputs."""
    from reactive_lang.cli.repl import Pacer

    now = {"t": 100.0}
    slept = []

    def sleep(dt):
        slept.append(dt)
        now["t"] += dt

    repl = Repl(Session(None, RunOptions(camera=False)), Pacer(clock=lambda: now["t"], sleep=sleep))
    assert "Wait: completed" in repl.feed("Wait 0.5s;")
    period = 0.004  # the pacing's grain: one control cycle
    assert abs(sum(slept) - repl.session.t) <= period + Pacer.MIN_SLEEP_S and repl.session.t >= 0.5
    now["t"] += 60.0  # the user thinks for a minute: the next input is not paced against that
    before = sum(slept)
    repl.feed("Wait 0.2s;")
    assert abs(sum(slept) - before - 0.2) <= period + Pacer.MIN_SLEEP_S
    assert all(dt > 0 for dt in slept)


def _rlang(*args, stdin=None):
    """``rlang ARGS`` in a real process: (exit code, stdout, stderr)."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "reactive_lang.cli.main", *map(str, args)], capture_output=True,
                         text=True, input=stdin, timeout=900)
    return out.returncode, out.stdout, out.stderr


def test_the_repl_reports_a_broken_wall_as_rlang_run_does_and_lists_events(tmp_path):
    """Issue 23 item 10: a statement whose measured motion broke its wall was ``completed`` at the
    REPL where ``rlang run`` says ``violated``; the REPL had no way to show events.  The same
    program in the same scenario: the REPL names the same outcome and reason, ``:events`` lists
    the violation, and the piped REPL exits 1 as the run does."""
    from pathlib import Path

    scenario = tmp_path / "push.toml"  # the paper's push, five times as strong: through the wall
    scenario.write_text((Path(__file__).parents[1] / "programs" / "scenarios" / "paper_push.toml").read_text()
                        .replace("force = [0.0, -30.0, 0.0]", "force = [0.0, -150.0, 0.0]"))
    source = "MoveTo object with \\compliant-behaviour \\y-wall>=-0.4;"
    prog, summ = tmp_path / "p.rl", tmp_path / "s.json"
    prog.write_text(source + "\n")
    rc_run, _, _ = _rlang("run", prog, "--scenario", scenario, "--no-camera", "--quiet", "--summary", summ)
    s = json.loads(summ.read_text())
    assert rc_run == 1 and s["status"] == "violated"
    rc, out, err = _rlang("repl", "--scenario", scenario, "--no-camera", "--fast", stdin=source + "\n:events\n")
    assert rc == 1 and "Traceback" not in err, (out, err)
    lines = out.splitlines()
    assert lines[0].startswith("line 1 MoveTo: violated in ") and lines[0].endswith(f" — {s['reason']}"), lines[0]
    listed = [line for line in lines[1:] if "violation: tcp broke the wall y >= -0.4 (line 1)" in line]
    detail = next(e["detail"] for e in s["events"] if e["kind"] == "violation" and e["detail"].startswith("tcp"))
    assert len(listed) == 1 and listed[0].endswith(detail), lines


def test_a_piped_repl_exits_as_rlang_run_would(tmp_path):
    """Issue 23 item 18: a piped REPL with errors exited 0.  A refused input: 2 (the inputs after
    it still run); every statement completed: 0."""
    rc, out, _ = _rlang("repl", "--no-camera", "--fast", stdin="Wait 10ms;\nMoveTo pose(;\nWait 10ms;\n")
    assert rc == 2 and out.count("Wait: completed") == 2 and "error: unexpected ';'" in out, out
    rc, out, _ = _rlang("repl", "--no-camera", "--fast", stdin="Wait 10ms;\n:nonsense\n")
    assert rc == 2 and "unknown command :nonsense" in out
    rc, out, _ = _rlang("repl", "--no-camera", "--fast", stdin="Wait 10ms;\n:events 1\n")
    assert rc == 0 and out.splitlines()[1].endswith("statement: line 1 Wait: completed"), out


def test_an_else_on_the_line_after_the_ifs_brace_continues_the_if():
    """An ``if`` whose block has closed waits for the next line: an ``else`` there joins it; any
    other line runs the ``if`` first and is then an input of its own; the end of a piped input
    runs a waiting ``if``."""
    repl = Repl(Session(None, RunOptions(camera=False)))
    assert repl.feed("if force > 1000N {") == "" and repl.feed("  Wait 10ms;") == ""
    assert repl.feed("}") == "" and repl.prompt.startswith("....")  # an else may follow
    assert repl.feed("else {") == "" and repl.feed("  Wait 20ms;") == ""
    out = repl.feed("}")
    assert "error" not in out and out.splitlines() == [line for line in out.splitlines() if "line 5 Wait: completed" in line]
    assert repl.feed("if force > 1000N { Wait 10ms; }") == ""
    out = repl.feed("Wait 30ms;")  # not an else: the if runs (its condition false: nothing), then the Wait
    assert "error" not in out and "Wait: completed" in out and repl.prompt == "rlang> "
    out = io.StringIO()
    run_repl(Session(None, RunOptions(camera=False)), io.StringIO("if force < 1000N { Wait 10ms; }\n"), out)
    assert "line 1 Wait: completed" in out.getvalue()


def test_an_else_typed_on_the_next_line_at_a_terminal_joins_the_if(tmp_path):
    """The same at a real terminal (tmux): prompt_toolkit's prompt, a line at a time."""
    import os
    import shutil
    import subprocess
    import sys
    import time
    from pathlib import Path

    import pytest

    if shutil.which("tmux") is None:
        pytest.skip("no tmux to drive a terminal (Debian: apt-get install tmux)")
    sock, root = f"rlang-repl-{os.getpid()}", Path(__file__).resolve().parents[1]
    tmux = ["tmux", "-L", sock]
    env = {**os.environ, "HOME": str(tmp_path), "TERM": "xterm"}  # the REPL's history file goes to tmp_path
    subprocess.run([*tmux, "new-session", "-d", "-s", "t", "-x", "160", "-y", "50", "-c", str(root),
                    f"{sys.executable} -m reactive_lang.cli.main repl --no-camera --fast; sleep 600"],
                   env=env, check=True)

    def screen() -> str:
        return subprocess.run([*tmux, "capture-pane", "-p", "-t", "t", "-S", "-200"], capture_output=True,
                              text=True).stdout

    def prompts_shown() -> int:
        return sum(line.startswith(("rlang>", "......")) for line in screen().splitlines())

    def wait_for(*texts: str, timeout_s: float = 300) -> str:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            shown = screen()
            if any(text in shown for text in texts):
                return shown
            time.sleep(0.3)
        raise AssertionError(f"the terminal never showed {texts!r}:\n{screen()}")

    try:
        wait_for("rlang>")  # (the pane's lines come without their trailing blanks)
        for line in ("if force > 1000N {", "  MoveTo here + (0, 0, 0.02);", "}", "else {",
                     "  MoveTo here + (0, 0, -0.03);", "}"):
            prompts = prompts_shown()
            # (tmux reads an argument's trailing ';' as its command separator: escaped)
            subprocess.run([*tmux, "send-keys", "-t", "t", "-l", line[:-1] + "\\;" if line.endswith(";") else line],
                           check=True)
            wait_for(line.strip(), timeout_s=60)
            subprocess.run([*tmux, "send-keys", "-t", "t", "Enter"], check=True)
            end = time.monotonic() + 120
            while prompts_shown() <= prompts and time.monotonic() < end:  # the next prompt: typed at it
                time.sleep(0.2)
        shown = wait_for("MoveTo: ", "error")
        assert "line 5 MoveTo: completed" in shown and "error" not in shown, shown
    finally:
        subprocess.run([*tmux, "kill-server"], capture_output=True)
