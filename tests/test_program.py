"""Programs with structure: procedures, loops and branches on what is sensed, run by the one
program interpreter (runtime/program.py) under ``rl.run`` and under ``rl.Executor`` stepped in a
plain MuJoCo loop; the static checks before motion; the printer and the REPL on blocks."""

import math
import os

from reactive_lang.mjgl import mujoco
import numpy as np
import pytest

import reactive_lang as rl
from reactive_lang.cli.main import main
from reactive_lang.cli.repl import Repl
from reactive_lang.lang.ast import Span, to_json
from reactive_lang.lang.parser import parse
from reactive_lang.lang.printer import format_program
from reactive_lang.runtime.session import RunOptions, Session

HOME = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])

#: a procedure, a loop and an if/else on force: the else branch runs (nothing pushes the arm)
STRUCTURED = """\
def visit(p, v) {
  MoveTo p with \\speed<=v;
  Wait 0.1s;
}
let a = pose(0.45, 0.10, 0.30);
repeat 2 {
  visit(a, 20cm/s);
  MoveTo here + (0, 0, 3cm);
}
if force > 15N { MoveTo here + (0, 0, 5cm); } else { MoveTo here + (0, -5cm, 0); }
"""
EXPECTED = [("MoveTo", 2, "visit ← line 7, iteration 1 of line 6"), ("Wait", 3, "visit ← line 7, iteration 1 of line 6"),
            ("MoveTo", 8, "iteration 1 of line 6"),
            ("MoveTo", 2, "visit ← line 7, iteration 2 of line 6"), ("Wait", 3, "visit ← line 7, iteration 2 of line 6"),
            ("MoveTo", 8, "iteration 2 of line 6"),
            ("MoveTo", 10, "")]
#: a + (0, 0, 3cm) after the loop, then the else branch's (0, -5cm, 0)
END = np.array([0.45, 0.05, 0.33])


def _mujoco_loop(ex: rl.Executor, dt: float = 0.004) -> np.ndarray:
    """Step ``ex`` with a plain MuJoCo model of the default arm (joint PD, 1 ms physics) until it
    is done; returns MuJoCo's own TCP position at the end."""
    model = mujoco.MjModel.from_xml_path(str(rl.ARM_MJCF))
    model.opt.timestep = dt / 4
    data = mujoco.MjData(model)
    data.qpos[:7] = HOME  # the arm's joints; the fingers (7, 8) held at the start opening
    data.qpos[7:9] = data.ctrl[7:9] = 0.022
    mujoco.mj_forward(model, data)
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    w = 2 * math.pi * 10.0
    kp, kd = np.diag(mass)[:7] * w * w, np.diag(mass)[:7] * 2 * w
    limit = model.actuator_ctrlrange[:7, 1]
    while not ex.done:
        cmd = ex.step(data.qpos[:7].copy(), data.qvel[:7].copy(), t=data.time)
        for _ in range(4):
            data.ctrl[:7] = np.clip(cmd.tau + kp * (cmd.q_next - data.qpos[:7]) + kd * (cmd.qd_next - data.qvel[:7]),
                                    -limit, limit)
            mujoco.mj_step(model, data)
    return data.site_xpos[model.site("tcp").id].copy()


def _sequence(statements):
    return [(s["kind"], s["line"], s["call"]) for s in statements]


def test_a_procedure_a_loop_and_a_branch_on_force_run_the_same_statements_in_run_and_in_the_executor():
    prog = rl.compile(STRUCTURED)
    res = rl.run(prog, camera=False, seed=0)
    assert res.status == "completed", res.reason
    assert _sequence(res.statements) == EXPECTED
    assert all(s["status"] == "completed" for s in res.statements)
    np.testing.assert_allclose(res.summary["final_tcp_pos"], END, atol=2e-3)
    # the log's statement column indexes the summary's statements, in order
    col = res.log["statement"]
    assert col[0] == 0 and col[-1] == len(EXPECTED) - 1 and np.all(np.diff(col) >= 0)
    events = [e["detail"] for e in res.events if e["kind"] == "statement"]
    assert events[0] == "line 2 MoveTo: completed [visit ← line 7, iteration 1 of line 6]"

    ex = rl.Executor(prog, dt=0.004)
    tcp = _mujoco_loop(ex)
    assert ex.status == "completed", ex.reason
    assert _sequence(ex.statements) == EXPECTED
    np.testing.assert_allclose(tcp, END, atol=3e-3)  # MuJoCo's own tcp site


RUNAWAY = "while force < 30N { MoveTo here + (0, 0, -1cm) with \\speed<=5cm/s; }\n"


def test_a_runaway_while_ends_at_the_maximum_time_braked_with_an_event_naming_the_loop():
    scenario = rl.parse_scenario("[sim]\nmax_time_s = 1.5\n")
    res = rl.run(rl.compile(RUNAWAY), scenario=scenario, camera=False, seed=0)
    assert res.status == "failed" and "maximum time" in res.reason
    last = res.statements[-1]
    assert last["status"] == "timeout" and last["call"].startswith("iteration ")
    assert len(res.statements) > 3  # it went round: one move of 1 cm each time
    loop = [e["detail"] for e in res.events if e["kind"] == "loop"]
    assert len(loop) == 1 and loop[0].startswith("the while loop at line 1 ended in iteration")
    assert np.linalg.norm(res.log["qd"][-1]) < 1e-2  # braked to rest
    assert res.summary["sim_time_s"] < 1.5 + 1.0


def test_the_executor_bounds_a_runaway_loop_by_its_time_budget_and_a_loop_by_its_timeout():
    ex = rl.Executor(rl.compile(RUNAWAY), time_budget_s=1.0)
    _mujoco_loop(ex)
    assert ex.status == "failed" and "time budget" in ex.reason
    assert any(e["kind"] == "loop" for e in ex.events)
    ex = rl.Executor(rl.compile("repeat 1000 with \\timeout=0.8s { Wait 0.1s; }\n"))
    _mujoco_loop(ex)
    assert ex.status == "failed" and "the repeat loop at line 1 reached its \\timeout=0.8s" in ex.reason
    assert 6 <= len(ex.statements) <= 10


def test_break_return_else_if_and_scopes_at_run_time():
    src = """\
def down(n) {
  repeat n {
    MoveTo here + (0, 0, -1cm);
    if distance(here, pose(0.3, 0, 0.46)) < 5mm { return; }
  }
  Wait 1s;
}
let top = pose(0.3, 0, 0.49);
MoveTo top;
down(10);
while not holding { break; }
if force > 100N { Stop; } else if force < 100N and not (force > 200N) { Wait 0.05s; } else { Stop; }
"""
    res = rl.run(rl.compile(src), camera=False, seed=0)
    assert res.status == "completed", res.reason
    kinds = [(s["kind"], s["line"]) for s in res.statements]
    # 0.49 -> 0.46 in three moves of 1 cm: return before the Wait; break leaves the while at once
    assert kinds == [("MoveTo", 9)] + [("MoveTo", 3)] * 3 + [("Wait", 12)]
    assert res.statements[1]["call"] == "iteration 1 of line 2, down ← line 10"
    assert abs(res.summary["final_tcp_pos"][2] - 0.46) < 2e-3


def _check(tmp_path, capsys, src, *args):
    path = tmp_path / "p.rl"
    path.write_text(src)
    code = main(["check", str(path), *args])
    return code, capsys.readouterr().err


def test_wrong_arity_and_a_non_number_repeat_count_are_both_reported_located_in_one_check(tmp_path, capsys):
    src = "def visit(p, v) {\n  MoveTo p with \\speed<=v;\n}\nvisit(pose(0.4, 0, 0.3));\nrepeat three { Wait 1s; }\n"
    code, err = _check(tmp_path, capsys, src)
    assert code == 2
    assert "p.rl:4:1: error: visit() takes 2 arguments, got 1" in err
    assert "hint: def visit(p, v) at line 1" in err
    assert "p.rl:5:8: error: a repeat count must be a positive whole number, got 'three'" in err
    assert "  ^~~~~" in err and "2 errors" in err


@pytest.mark.parametrize("src, message", [
    ("vist(pose(0.4, 0, 0.3));\ndef visit(p) { MoveTo p; }\n", "1:1: error: unknown procedure 'vist'"),
    ("def visit(p) { MoveTo p; }\nvisit(20cm/s);\n", "2:7: error: a pose is wanted here, got the number '20cm/s'"),
    ("def go(v) { MoveTo pose(0.4, 0, 0.3) with \\speed<=v; }\ngo(pose(0.4, 0, 0.3));\n",
     "2:4: error: \\speed expects a number, got a pose"),
    ("repeat 2.5 { Wait 1s; }\n", "1:8: error: a repeat count must be a positive whole number, got '2.5'"),
    ("repeat 0 { Wait 1s; }\n", "got '0'"),
    ("repeat 3s { Wait 1s; }\n", "got '3s'"),
    ("Wait 1s;\nbreak;\n", "2:1: error: break outside a loop"),
    ("return;\n", "1:1: error: return outside a procedure"),
    ("def f() { break; }\nrepeat 2 { f(); }\n", "1:11: error: break outside a loop"),
    ("if force > 2s { Stop; }\n", "1:12: error: wrong unit for a comparison with a force: '2s' is a time"),
    ("if distance(here, object) > 2N { Stop; }\n", "is a force, expected a length"),
    ("while force { Stop; }\n", "1:7: error: 'force' is a force, not true or false"),
    ("if visible(object) > 1 { Stop; }\n", "'visible' is true or false: it cannot be compared"),
    ("if forse > 1N { Stop; }\n", "unknown measurement 'forse'"),
    ("if force = 1N { Stop; }\n", "'=' in a condition: compare with '=='"),
    ("def f() { Wait 1s; }\ndef f() { Stop; }\nf();\n", "2:5: error: the procedure 'f' is defined twice"),
    ("def f() { f(); }\nf();\n", "error: procedure calls nest deeper than 16"),
    ("repeat 2 { def g() { Stop; } }\n", "error: a procedure is defined only at the top level"),
    # today's static checks inside a procedure called with constant arguments
    ("def go(p) { MoveTo p; }\ngo(pose(1.6, 0, 0.3));\n", "2:4: error: target (1.600, 0.000, 0.300) m is out of reach"),
    ("def go(p) { MoveTo p with \\x-wall<=0.4; }\ngo(pose(0.5, 0, 0.3));\n", "lies beyond its own wall x <= 0.4"),
    ("def j(a) { MoveJ [a, 0, 0, -2, 0, 1.5, 0]; }\nj(3.5);\n", "joint1 = 3.500 rad is outside its limits"),
])
def test_static_checks_before_motion(tmp_path, capsys, src, message):
    code, err = _check(tmp_path, capsys, src)
    assert code == 2 and message in err, err
    assert "^" in err and "Traceback" not in err


def test_a_condition_on_something_never_measured(tmp_path, capsys):
    code, err = _check(tmp_path, capsys, "while visible(object) { Wait 0.1s; }\n")
    assert code == 0, err
    with pytest.raises(rl.ProgramError) as exc:
        Session(None, RunOptions(camera=False)).load("while visible(object) { Wait 0.1s; }\n")
    (d,) = exc.value.diagnostics
    assert "visible(object) is never measured: this run has no camera" in d.message and d.span.column == 7


def test_recursion_under_a_condition_compiles_and_fails_only_when_too_deep():
    prog = rl.compile("def f() { if force < 1000N { Wait 0.004s; f(); } }\nf();\n")
    res = rl.run(prog, camera=False, seed=0)
    assert res.status == "failed" and "procedure calls nest deeper than 16" in res.reason
    assert [s["kind"] for s in res.statements] == ["Wait"] * 16 + ["call"]


def _strip(node):
    """The AST as JSON without spans."""
    if isinstance(node, dict):
        return {k: _strip(v) for k, v in node.items() if k != "span"}
    if isinstance(node, list):
        return [_strip(x) for x in node]
    return node


def test_the_printer_writes_the_new_statements_back():
    src = STRUCTURED + RUNAWAY + ("while (force > 1N or holding) and not visible(object) with \\timeout=5s "
                                  "{ break; }\nif not (force > 1N and force < 2N) { return; } else if "
                                  "distance(here, a + (0, 0, 1cm)) == 2cm { Stop; }\n")
    program = parse(src, "p.rl")
    text = format_program(program)
    assert "def visit(p, v) {\n  MoveTo p with \\speed<=v;\n  Wait 0.1s;\n}\n" in text
    assert "if force > 15N {\n  MoveTo here + (0, 0, 5cm);\n} else {\n" in text
    again = parse(text, "p.rl")
    assert _strip(to_json(again)) == _strip(to_json(program))
    assert format_program(again) == text


def test_rlang_ast_prints_the_new_nodes(tmp_path, capsys):
    path = tmp_path / "p.rl"
    path.write_text(STRUCTURED)
    assert main(["ast", str(path)]) == 0
    out = capsys.readouterr().out
    for node in ('"Def"', '"Repeat"', '"Call"', '"If"', '"Compare"', '"Measure"'):
        assert node in out


def test_the_repl_takes_blocks_over_several_lines_and_keeps_a_def_for_the_session():
    repl = Repl(Session(None, RunOptions(camera=False)))
    z0 = repl.session.state.tcp_pos[2]
    assert repl.feed("def nudge(d) {") == "" and repl.prompt.startswith("....")
    assert repl.feed("  MoveTo here + (0, 0, d);") == ""
    # complete (the braces balance), and quiet: no "never called", a def lasts to be called later
    assert repl.feed("}") == "" and not repl.buffer
    assert repl.feed("repeat 2 {") == ""
    out = repl.feed("  nudge(1cm); }")
    assert out.count("MoveTo: completed") == 2 and "[nudge ← line 2, iteration 2 of line 1]" in out
    assert abs(repl.session.state.tcp_pos[2] - (z0 + 0.02)) < 2e-3
    out = repl.feed("nudge(-2cm);")  # the def of an earlier input lasts
    assert "MoveTo: completed" in out and "[nudge ← line 1]" in out
    assert abs(repl.session.state.tcp_pos[2] - z0) < 2e-3


def test_the_examples_of_the_structure_section_of_the_language_reference_compile():
    from pathlib import Path
    import re

    text = (Path(__file__).resolve().parents[1] / "docs" / "language.md").read_text()
    section = text.split("## Structure: procedures, loops, conditions")[1].split("\n## ")[0]
    blocks = re.findall(r"^```\n(.*?)^```", section, flags=re.S | re.M)
    assert len(blocks) == 2
    for block in blocks:
        prog = rl.compile(block)  # (raises rl.ProgramError on any error)
        assert prog.statements and not prog.warnings


def test_ctrl_c_inside_a_loop_at_the_repl_stops_the_loop_and_brakes():
    import signal

    repl = Repl(Session(None, RunOptions(camera=False)))
    sent = []

    def ctrl_c(session, command, timings):
        if session.t >= 0.5 and not sent:
            sent.append(session.t)
            os.kill(os.getpid(), signal.SIGINT)

    repl.session.cycle_hooks.append(ctrl_c)
    out = repl.feed("repeat 50 { MoveTo here + (0, 0, 2cm) with \\speed<=5cm/s; MoveTo here + (0, 0, -2cm); }\nWait 1s;")
    assert "MoveTo: interrupted" in out and "interrupted: 1 statement(s) of this input not run" in out
    assert len(repl.session.results) <= 2  # the loop did not go on
    a = repl.session.log.arrays()
    assert np.linalg.norm(a["qd"][-1]) < 1e-2 and repl.session.t < sent[0] + 2.5
    assert "Wait: completed" in repl.feed("Wait 50ms;")  # the session goes on


def test_a_program_that_ends_in_a_while_ends_at_rest(tmp_path):
    """The last motion of a ``while`` body cannot know it is the program's last (the loop may run
    again); when the loop ends the program, the arm is held until at rest, as after a last
    statement, and the summary's statements are only the program's (the hold is the last one's)."""
    from reactive_lang.runtime.runners import REST_QD

    src = ("MoveTo pose(0.45, 0.0, 0.30);\n"
           "while distance(here, pose(0.45, 0.12, 0.30)) > 3cm { MoveTo here + (0, 0.04, 0) with \\speed<=0.5; }\n")
    res = rl.run(rl.compile(src, file="w.rl"), camera=False, log_path=tmp_path / "log.npz",
                 summary_path=tmp_path / "s.json")
    a = np.load(tmp_path / "log.npz")
    assert res.status == "completed" and [s["kind"] for s in res.statements] == ["MoveTo"] * 4
    speed = float(np.linalg.norm(a["qd"][-1]))
    assert speed < 5 * REST_QD, f"the run ended with the joints at {speed:.3g} rad/s"
    assert np.all(a["statement"][-20:] == 3)
