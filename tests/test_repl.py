"""The REPL driven by a script of inputs: statements, persistence, an error and a recovery."""

import io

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
