"""Statement kinds as modules (issue 15): the registry, and ``Home``, the kind added by following
docs/architecture.md's recipe (its grammar rule plus ``reactive_lang/statements/home.py``)."""

import numpy as np
import pytest

import reactive_lang as rl
from conftest import run_source
from reactive_lang.lang import ast
from reactive_lang.lang.errors import RlangError
from reactive_lang.lang.kinds import statement_node, statement_nodes
from reactive_lang.lang.parser import KEYWORDS, STATEMENT_KEYWORDS, parse
from reactive_lang.lang.printer import format_program
from reactive_lang.control.plan import JOINT_TOLERANCE
from reactive_lang.robot.spec import default_spec


def test_every_statement_rule_of_the_grammar_builds_a_registered_node():
    from reactive_lang.paths import grammar_path

    nodes = statement_nodes()
    rule = grammar_path().read_text().split("?statement:", 1)[1].split("\n\n", 1)[0]  # (over its lines)
    rules = {r.strip() for r in rule.split("|")} - {"let", "always", "frame_def", "tool_def"}  # the declarations
    assert set(nodes) == rules == {"move_to", "move_c", "move_j", "home", "wait", "stop", "procedure", "call", "repeat",
                                   "while_loop", "if_else", "return_stmt", "break_stmt",
                                   "grasp", "release", "gripper_open", "gripper_close"}
    assert all(cls.rule == rule for rule, cls in nodes.items())
    assert ast.Home is nodes["home"] and ast.MoveTo is nodes["move_to"]  # ast.<Kind> reaches them
    with pytest.raises(AttributeError):
        ast.NoSuchKind  # noqa: B018
    with pytest.raises(ValueError, match="already builds Home"):
        statement_node("home")(type("Other", (), {}))


def test_home_is_a_keyword_of_the_grammar_and_round_trips():
    assert "Home" in KEYWORDS and "Home" in STATEMENT_KEYWORDS
    program = parse("home;\nHOME with \\joint-speed<=0.3 \\timeout=5s;\n", "h.rl")
    assert [type(s).__name__ for s in program.statements] == ["Home", "Home"]
    assert program.statements[1].span.line == 2
    text = format_program(program)
    assert text == "Home;\nHome with \\joint-speed<=0.3 \\timeout=5s;\n"
    assert format_program(parse(text)) == text


def test_home_compiles_to_a_joint_move_to_the_robots_home_and_takes_movej_modifiers():
    prog = rl.compile("Home with \\joint-speed<=0.3;")
    (st,) = prog.statements
    assert st.kind == "Home" and st.target.kind == "joints"
    assert np.array_equal(st.target.q, default_spec().home)
    assert st.settings.joint_speed == pytest.approx(0.3)
    ur5 = rl.compile("Home;", robot="ur5")
    assert len(ur5.statements[0].target.q) == 6


def test_home_refuses_a_modifier_only_moves_to_poses_take():
    with pytest.raises(RlangError) as info:
        rl.compile("Home with \\speed<=0.2;", file="h.rl")
    (d,) = info.value.diagnostics
    assert "\\speed does not apply to Home (only to MoveTo, Grasp, Release, Open, Close, MoveC, always)" in d.message
    assert (d.span.line, d.span.column) == (1, 11)


def test_a_missing_semicolon_before_home_gets_the_hint():
    with pytest.raises(RlangError) as info:
        parse("Wait 1s\nHome;", "h.rl")
    assert "is a ';' missing" in info.value.render()


def test_home_brings_the_arm_back_to_its_home_posture_from_the_log():
    session, result, summary = run_source("MoveTo pose(0.40, 0.15, 0.35);\nHome with \\joint-speed<=0.4;",
                                          camera=False)
    assert result.status == "completed", result.reason
    assert [s["kind"] for s in summary["statements"]] == ["MoveTo", "Home"]
    a = session.log.arrays()
    home = default_spec().home
    moved = a["statement"] == 0
    assert np.max(np.abs(a["q"][moved][-1] - home)) > 0.2  # the first move really went away
    assert np.max(np.abs(a["q"][-1] - home)) <= JOINT_TOLERANCE
    back = a["statement"] == 1
    qd_max = session.robot.spec.limits.qd_max
    assert np.max(np.abs(a["qd"][back]) / qd_max) <= 0.4 * 1.05  # \joint-speed: a share of each joint's limit


def test_a_pose_named_home_still_works_beside_the_home_statement():
    """docs/language.md's own example names a pose ``home``: the keyword does not take the name
    (the contextual lexer reads it as a name where a name is expected)."""
    prog = rl.compile("let home = pose(0.3, 0, 0.49);\nMoveTo home;\nHome;")
    assert [s.kind for s in prog.statements] == ["MoveTo", "Home"]
    assert np.allclose(prog.statements[0].target.pos, [0.3, 0.0, 0.49])


@pytest.mark.parametrize("source, frames", [
    ("MoveTo pose(0.45, 0.10, 0.35);\nHome with \\z-wall(links=tcp)<=0.42;", ["tcp"]),
    ("MoveTo pose(0.45, 0.10, 0.35);\nHome with \\z-wall<=0.42;", ["tcp", "elbow"]),
    ("MoveJ [0, -0.785, 0, -2.356, 0, 1.571, 0.785] with \\z-wall(links=tcp)<=0.42;", ["tcp"]),
])
def test_a_joint_goal_behind_its_own_wall_is_refused_before_motion(source, frames):
    """A constant joint goal whose posture puts a walled frame beyond the wall could never end:
    refused like a constant Cartesian target (the default arm's home TCP is at z = 0.487 m, its
    elbow higher)."""
    with pytest.raises(RlangError) as info:
        rl.compile(source, file="j.rl")
    found = [d for d in info.value.diagnostics if "beyond its own wall z <= 0.42" in d.message]
    assert [f for f in ("tcp", "elbow") if any(f"posture's {f}" in d.message for d in found)] == frames
    assert all(d.line == source.count("\n") + 1 for d in found)
    rl.compile(source.replace("0.42", "0.9"))  # a wall the posture keeps is fine


def test_a_let_named_like_a_statement_is_warned_about():
    prog = rl.compile("let home = pose(0.4, 0.1, 0.35);\nMoveTo home;\nHome;")
    (w,) = prog.warnings
    assert "'home' is also the statement Home" in w.message and w.severity == "warning"
    line, col, message, hint = w  # as an error's Diagnostic unpacks
    assert (line, col) == (w.line, w.col) == (1, 1) and message == w.message
    assert message.startswith("'home' is also the statement Home: 'MoveTo home' goes to this pose")
    assert hint == "choose another name to avoid the confusion"


def test_the_modifier_placement_error_names_every_kind_that_takes_it():
    with pytest.raises(RlangError) as info:
        rl.compile("MoveTo pose(0.4, 0, 0.4) with \\joint-speed<=0.3;")
    assert "(only to MoveJ, Home, always)" in info.value.diagnostics[0].message
    with pytest.raises(RlangError) as info:
        rl.compile("Home with \\joint-speed<=30deg/s;")
    assert "is an angular velocity, expected a bare number" in info.value.diagnostics[0].message
