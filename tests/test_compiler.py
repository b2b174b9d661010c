"""Compiler: modifiers to constraints, always-merging, located semantic errors (golden messages)."""

from pathlib import Path

import numpy as np
import pytest

from reactive_lang.cli.main import main
from reactive_lang.lang.compiler import StartState, compile_program
from reactive_lang.robot.spec import default_spec

R_DOWN = default_spec().tool_down
from reactive_lang.lang.errors import RlangError
from reactive_lang.lang.parser import parse

BAD = Path(__file__).parent / "golden" / "bad"


def compile_src(src, start=None):
    return compile_program(parse(src, "t.rl"), src, start)


def test_paper_program_compiles_to_constraints():
    (st,) = compile_src("MoveTo object with \\compliant-behaviour \\visibility \\y-wall>=-0.4;").statements
    assert st.kind == "MoveTo" and st.target.kind == "object"
    np.testing.assert_array_equal(st.target.rot, R_DOWN)
    (wall,) = st.walls
    assert (wall.axis, wall.side, wall.value, wall.frames) == ("y", ">=", -0.4, ("tcp", "elbow"))
    assert wall.unc.dp == 1e-3 and wall.unc.dv == 1e-3  # the paper's wall uncertainty
    v = st.visibility
    assert (v.unc_px, v.rate_unc_px) == (8.0, 4.0)  # the paper's feature uncertainty
    np.testing.assert_array_equal(st.compliance.damping, [20.0] * 3)
    np.testing.assert_array_equal(st.compliance.mass, [1.0] * 3)


def test_always_applies_to_following_statements_only():
    prog = compile_src("MoveTo object; always \\z-wall>=0.1 \\speed<=0.2; MoveTo object with \\y-wall<=0.3; Wait 1s;")
    first, second, wait = prog.statements
    assert first.walls == () and first.speed is None
    assert [w.axis for w in second.walls] == ["z", "y"] and second.speed == 0.2
    assert [w.axis for w in wait.walls] == ["z"]


def test_targets_and_offsets():
    prog = compile_src("let a = pose(0.4, 0, 0.3); MoveTo a + (0, 0, 10cm); MoveTo above object by 5cm;"
                       "MoveTo pose(0.4, 0, 0.3, 180deg, 0, 0);")
    a, b, c = prog.statements
    np.testing.assert_allclose(a.target.pos + a.target.offset, [0.4, 0, 0.4])
    np.testing.assert_allclose(b.target.offset, [0, 0, 0.05])
    np.testing.assert_allclose(c.target.rot, np.diag([1.0, -1.0, -1.0]), atol=1e-12)


def test_guarded_move_and_timeout():
    (st,) = compile_src("MoveTo object with \\until force>20N \\timeout=5s;").statements
    assert st.until_force_n == 20.0 and st.timeout_s == 5.0


def test_start_pose_violating_a_wall_is_an_error_before_motion():
    start = StartState({"tcp": np.array([0.3, 0.0, 0.5]), "elbow": np.array([-0.16, 0.0, 0.6])})
    with pytest.raises(RlangError) as info:
        compile_src("MoveTo object with \\y-wall>=0.1;", start)
    d = info.value.diagnostics[0]
    assert d.span.column == 20 and "start already violates this wall" in d.message


@pytest.mark.parametrize("path", sorted(BAD.glob("*.rl")), ids=lambda p: p.stem)
def test_bad_program_message_golden(path, capsys, update_goldens):
    """`rlang check` on each bad program: exit 2 and exactly the expected message."""
    import os

    cwd = os.getcwd()
    os.chdir(BAD)  # messages carry the path as given: keep it short and stable
    try:
        code = main(["check", path.name])
    finally:
        os.chdir(cwd)
    err = capsys.readouterr().err
    golden = path.with_suffix(".err")
    if update_goldens:
        golden.write_text(err)
    assert code == 2
    assert "Traceback" not in err
    assert err == golden.read_text()
