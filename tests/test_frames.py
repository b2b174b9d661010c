"""Work-object frames and tools (#27): the syntax round-trips, the compiler's located errors, and
the golden programs ``programs/frames.rl`` and ``programs/tool.rl`` checked from their logs (one
run each, shared by the module)."""

from pathlib import Path

import numpy as np
import pytest

from reactive_lang.lang.compiler import compile_source
from reactive_lang.lang.errors import RlangError
from reactive_lang.lang.parser import parse
from reactive_lang.lang.printer import format_program
from tests.conftest import run_source

ROOT = Path(__file__).resolve().parents[1]


# ----------------------------------------------------------------------------- independent geometry
def rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def quat_matrix(q: np.ndarray) -> np.ndarray:
    """The rotation of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def rows_of(a: dict, k: int) -> np.ndarray:
    return np.flatnonzero(a["statement"] == k)


# ----------------------------------------------------------------------------- syntax
SYNTAX = """frame fixture = pose(0.40, 0.00, 0.10, 0, 0, 90deg);
frame slot = pose(0.05, 0, 0) in fixture;
tool probe = pose(0, 0, 0.05);
always \\tool=probe;
MoveTo pose(0.05, 0.00, 0.20) in fixture;
MoveTo pose(0.45, 0.00, 0.25) with \\tool=probe \\z-wall>=0.05 in fixture;
MoveTo here + tool(0, 0, -5cm) + (0, 0, 1cm);
MoveTo pose(0, 0, 0.1) + (0, 0, 1cm) in ball - tool(0, 0, 1mm);
let p = pose(0, 0, 0.1) in slot;
"""


def test_the_new_syntax_prints_back_to_itself():
    program = parse(SYNTAX, "s.rl")
    assert format_program(program) == SYNTAX
    assert format_program(parse(format_program(program))) == SYNTAX


def test_a_target_in_a_frame_compiles_to_the_frame_definition_in_the_world():
    c = compile_source("frame f = pose(0.40, -0.10, 0.10, 0, 0, 90deg);\n"
                       "frame g = pose(0.05, -0.05, 0, 0, 0, -90deg) in f;\n"
                       "MoveTo pose(0.05, 0.00, 0.20) + (0, 0, 1cm) in f;\nMoveTo pose(0, 0, 0.15) in g;\n", "f.rl")
    first, second = (st.target for st in c.statements)
    R, p = rot_z(np.pi / 2), np.array([0.40, -0.10, 0.10])
    down = np.diag([1.0, -1.0, -1.0])
    np.testing.assert_allclose(first.pos + first.offset, R @ [0.05, 0.0, 0.21] + p, atol=1e-12)
    np.testing.assert_allclose(first.rot, R @ down, atol=1e-12)
    np.testing.assert_allclose(second.pos + second.offset, R @ [0.05, -0.05, 0.0] + p + [0, 0, 0.15], atol=1e-12)
    np.testing.assert_allclose(second.rot, down, atol=1e-12)  # g turned back: the world's axes


def test_a_wall_in_a_turned_frame_is_the_world_wall_it_lies_on():
    c = compile_source("frame f = pose(0.40, -0.10, 0.10, 0, 0, 90deg);\n"
                       "MoveTo pose(0.40, 0.0, 0.30) with \\x-wall>=0.05 in f \\z-wall<=0.30 in f;\n", "w.rl")
    x, z = c.statements[0].walls
    # f's x axis is the world's +y: x_f >= 0.05 is y >= -0.10 + 0.05; its z is the world's z
    assert (x.axis, x.side, round(x.value, 12)) == ("y", ">=", -0.05)
    assert (z.axis, z.side, round(z.value, 12)) == ("z", "<=", 0.40)
    c = compile_source("frame f = pose(0, 0.3, 0, 0, 0, -90deg);\nMoveTo pose(0.40, 0.0, 0.30) with \\x-wall>=0.1 in f;\n",
                       "w.rl")
    (w,) = c.statements[0].walls  # f's x is the world's -y: x_f >= 0.1 is y <= 0.3 - 0.1
    assert (w.axis, w.side, round(w.value, 12)) == ("y", "<=", 0.2)


def test_a_wall_in_a_slanted_frame_is_the_half_space_across_its_axis():
    c = compile_source("frame f = pose(0.40, 0.0, 0.10, 0, 30deg, 0);\n"
                       "MoveTo pose(0.40, 0.0, 0.30) with \\z-wall>=0.05 in f \\x-wall<=0.1 in f;\n", "w.rl")
    z, x = c.statements[0].walls
    R, o = rot_y(np.radians(30)), np.array([0.40, 0.0, 0.10])
    for w, axis, side, value in ((z, 2, ">=", 0.05), (x, 0, "<=", 0.1)):
        np.testing.assert_allclose(w.normal, R[:, axis], atol=1e-12)
        assert w.side == side and abs(w.value - (value + R[:, axis] @ o)) < 1e-12
    probe = np.array([[0.5, 0.1, 0.2], [0.3, -0.1, 0.15]])
    np.testing.assert_allclose(z.margin(probe), (probe - o) @ R[:, 2] - 0.05, atol=1e-12)
    np.testing.assert_allclose(x.margin(probe), 0.1 - (probe - o) @ R[:, 0], atol=1e-12)


def test_a_slanted_wall_s_row_is_the_normal_through_the_jacobian(robot):
    """The controller's row of the half-space n·p >= d is nᵀJ u >= p̈_inf(n·p, n·ṗ) - nᵀJ̇q̇
    (the one robust bound, ``bounds.bound_kernel``); along a world axis it is the axis wall's row,
    bit for bit."""
    from reactive_lang.control.bounds import bound_kernel
    from reactive_lang.control.constraints.wall import WALL_UNCERTAINTY, Wall, Walls
    from reactive_lang.control.controller import Controller, Measurement
    from reactive_lang.control.plan import CartesianTarget, Plan, cartesian_limits
    from reactive_lang.robot.spec import default_spec

    q = default_spec().home.copy()
    qd = np.linspace(-0.2, 0.3, 7)
    snap = robot.snapshot(q, qd)
    tcp = snap.frame("tcp")
    n = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    d = float(n @ tcp.pos) - 0.03
    y = float(tcp.pos[1]) - 0.03
    walls = Walls([Wall("tcp", "y", ">=", y), Wall("tcp", "x", ">=", y, normal=(0.0, 1.0, 0.0)),
                   Wall("tcp", "x", ">=", d, normal=tuple(n))])
    plan = Plan(CartesianTarget(tcp.pos, tcp.rot), cartesian_limits(), constraints=(walls,), time_scale=1.0)
    problem = Controller(robot).problem(Measurement(snap, np.zeros(6)), plan)
    rows = [problem.names.index(w.name) - problem.n for w in walls.walls]  # (names: the box's first)
    A, lo = problem.A, problem.lower[problem.n:]
    np.testing.assert_array_equal(A[rows[1]], A[rows[0]])
    assert lo[rows[1]] == lo[rows[0]]
    np.testing.assert_allclose(A[rows[2]], n @ tcp.jac[:3], atol=1e-12)
    v = float(n @ (tcp.jac[:3] @ qd))
    u = WALL_UNCERTAINTY  # (the wall's bound: uncapped, the frame coming back at the plan's speed)
    bound = -bound_kernel(-float(n @ tcp.pos), -v, -d, 1.0, 0.004, u.dp, u.dv, u.nu_p, u.nu_v, u.da,
                          walls.walls[2].variant == "paper", False, plan.return_speed)[0]
    assert abs(lo[rows[2]] - (bound - n @ snap.jdot_qdot[snap.index("tcp")][:3])) < 1e-9


ERRORS = {
    "unknown frame": ("frame fixture = pose(0.4, 0, 0.1);\nMoveTo pose(0, 0, 0.2) in fixtur;\n",
                      2, 27, "unknown frame 'fixtur'", "did you mean fixture"),
    "unknown tool": ("tool probe = pose(0, 0, 0.05);\nMoveTo pose(0.4, 0, 0.3) with \\tool=prob;\n",
                     2, 37, "unknown tool 'prob'", "did you mean probe"),
    "circular frames": ("frame a = pose(0, 0, 0.1) in b;\nframe b = pose(0.1, 0, 0) in a;\nMoveTo pose(0, 0, 0.2) in a;\n",
                        2, 30, "circular frame definition: a in b in a", None),
    "a frame in itself": ("frame a = pose(0, 0, 0.1) in a;\n", 1, 30, "circular frame definition: a in a", None),
    "redefined frame": ("frame f = pose(0.4, 0, 0.1);\nrepeat 2 { frame f = pose(0.3, 0, 0.1); }\n",
                        2, 18, "'f' is already defined (line 1)", None),
    "a tool named like a frame": ("frame f = pose(0.4, 0, 0.1);\ntool f = pose(0, 0, 0.05);\n",
                                  2, 6, "'f' is already defined (line 1)", None),
    "a frame named like the ball": ("frame ball = pose(0.4, 0, 0.1);\n", 1, 7, "'ball' is a built-in name", None),
    "a world target in a frame": ("frame f = pose(0.4, 0, 0.1);\nMoveTo here in f;\n",
                                  2, 8, "only a pose(...) is given in a frame", None),
    "a tool as a frame": ("tool t = pose(0, 0, 0.05);\nMoveTo pose(0, 0, 0.2) in t;\n", 2, 27, "'t' is a tool, not a frame", None),
    "a target beyond a slanted wall": ("frame f = pose(0.4, 0, 0.1, 0, 30deg, 0);\n"
                                       "MoveTo pose(0.3, 0, 0.1) with \\z-wall>=0 in f;\n",
                                       2, 8, "lies beyond its own wall z >= 0 in f", None),
    "a speed in a frame": ("frame f = pose(0.4, 0, 0.1);\nMoveTo pose(0.4, 0, 0.3) with \\speed<=0.1 in f;\n",
                           2, 46, "only a wall is given in a frame", None),
    "a frame out of scope": ("repeat 1 { frame f = pose(0.4, 0, 0.1); }\nMoveTo pose(0, 0, 0.2) in f;\n",
                             2, 27, "unknown frame 'f'", None),
}


@pytest.mark.parametrize("name", list(ERRORS))
def test_each_frame_and_tool_error_is_located_before_motion(name):
    source, line, col, message, hint = ERRORS[name]
    with pytest.raises(RlangError) as exc:
        compile_source(source, "e.rl")
    found = [(d.span.line, d.span.column, d.message, d.hint) for d in exc.value.diagnostics]
    assert any((ln, c) == (line, col) and message in m and (hint is None or hint in (h or ""))
               for ln, c, m, h in found), found


def test_frames_are_in_scope_for_their_whole_block_and_inner_blocks():
    compile_source("MoveTo pose(0, 0, 0.2) in f;\nframe f = pose(0.4, 0, 0.1);\n"
                   "repeat 2 { MoveTo pose(0, 0, 0.25) in f with \\tool=t; }\ntool t = pose(0, 0, 0.05);\n", "s.rl")


# ----------------------------------------------------------------------------- frames.rl, from the log
@pytest.fixture(scope="module")
def frames_run():
    session, result, summary = run_source((ROOT / "programs" / "frames.rl").read_text(), camera=False)
    return session.arrays(), summary


def test_targets_in_a_turned_and_moved_frame_are_reached_within_2mm(frames_run):
    a, summary = frames_run
    assert summary["status"] == "completed", summary["reason"]
    R, p = rot_z(np.pi / 2), np.array([0.30, -0.05, 0.30])  # fixture
    R2, p2 = R @ rot_z(-np.pi / 2), R @ [0.05, -0.05, 0.0] + p  # slot, defined in the fixture
    for k, target, rot in ((0, R @ [0.05, 0.0, 0.12] + p, R @ np.diag([1.0, -1.0, -1.0])),
                           (1, R2 @ [0.0, 0.0, 0.10] + p2, R2 @ np.diag([1.0, -1.0, -1.0]))):
        end = rows_of(a, k)[-1]
        assert np.linalg.norm(a["tcp_pos"][end] - target) < 2e-3, (k, a["tcp_pos"][end], target)
        turn = quat_matrix(a["tcp_quat"][end]).T @ rot
        assert np.arccos(np.clip((np.trace(turn) - 1) / 2, -1, 1)) < 0.02  # the frame's orientation too
    # the wall in the fixture (z_f >= 0.05: world z >= 0.35) held the TCP over the whole statement
    assert a["tcp_pos"][rows_of(a, 1), 2].min() >= 0.35


def test_a_target_in_the_ball_frame_is_the_ball_plus_the_offset(frames_run):
    a, _ = frames_run
    end = rows_of(a, 2)[-1]
    assert np.linalg.norm(a["tcp_pos"][end] - (a["ball_pos"][end] + [0, 0, 0.25])) < 2e-3


# ----------------------------------------------------------------------------- tool.rl, from the log
PROBE = np.array([0.02, 0.0, 0.05])


@pytest.fixture(scope="module")
def tool_run():
    session, result, summary = run_source((ROOT / "programs" / "tool.rl").read_text(), camera=False)
    return session.arrays(), summary


def test_with_a_tool_its_point_reaches_the_target_and_the_tcp_is_offset_by_it(tool_run):
    a, summary = tool_run
    assert summary["status"] == "completed", summary["reason"]
    end = rows_of(a, 0)[-1]
    target, rot = np.array([0.45, 0.0, 0.25]), rot_x(np.pi) @ rot_z(np.radians(30))
    assert np.linalg.norm(a["tool_pos"][end] - target) < 2e-3
    logged = quat_matrix(a["tcp_quat"][end])
    np.testing.assert_allclose(a["tcp_pos"][end], a["tool_pos"][end] - logged @ PROBE, atol=1e-6)
    assert np.linalg.norm(a["tcp_pos"][end] - (target - rot @ PROBE)) < 2e-3
    assert np.linalg.norm(a["tcp_pos"][end] - target) > 0.05  # (the TCP itself is not at the target)


def test_a_wall_on_the_tcp_holds_the_tools_point(tool_run):
    a, _ = tool_run
    rows = rows_of(a, 1)
    assert a["tool_pos"][rows, 2].max() <= 0.26
    assert a["tcp_pos"][rows, 2].min() > 0.26  # the TCP was beyond it all along: the wall is on the tool
    assert np.linalg.norm(a["tool_pos"][rows[-1]] - [0.45, 0.10, 0.22]) < 2e-3


def test_here_plus_tool_moves_5cm_along_the_tools_own_z_axis(tool_run):
    a, _ = tool_run
    rows = rows_of(a, 2)
    start, end = rows[0], rows[-1]
    z_axis = quat_matrix(a["tcp_quat"][start])[:, 2]  # the probe's axes are the TCP's
    np.testing.assert_allclose(a["tool_pos"][end] - a["tool_pos"][start], -0.05 * z_axis, atol=2e-3)


# ----------------------------------------------------------------------------- a box's measured frame, from the log
BOX_YAW = np.radians(30)


@pytest.fixture(scope="module")
def box_frame_run():
    """A target in a frame defined in a box's measured frame, the box turned 30 deg about z (the
    camera estimates its yaw: the run has one)."""
    from dataclasses import replace

    from reactive_lang.sim.scenario import load_scenario

    scene = load_scenario(ROOT / "programs" / "scenarios" / "two_objects.toml")
    box, ball = scene.objects
    scene = scene.with_(objects=(replace(box, yaw=float(BOX_YAW)), ball))
    session, result, summary = run_source("frame grip = pose(0.04, 0, 0.12, 0, 0, 20deg) in blue_box;\n"
                                          "MoveTo pose(0, 0.03, 0) in grip;\n"
                                          "MoveTo here + (0.12, 0.08, 0) with \\x-wall<=0.07 in blue_box \\timeout=0.8s;\n",
                                          scenario=scene)
    return session.arrays(), summary


def test_a_target_in_a_box_s_frame_turns_with_the_box_s_yaw(box_frame_run):
    a, summary = box_frame_run
    assert summary["statements"][0]["status"] == "completed", summary["statements"][0]["reason"]
    end = rows_of(a, 0)[-1]
    box_rot, box_pos = quat_matrix(a["object_quat"][end, 0]), a["object_pos"][end, 0]  # the true pose
    assert abs(np.arctan2(box_rot[1, 0], box_rot[0, 0]) - BOX_YAW) < 1e-6
    grip_rot, grip_pos = box_rot @ rot_z(np.radians(20)), box_rot @ [0.04, 0.0, 0.12] + box_pos
    target, rot = grip_rot @ [0.0, 0.03, 0.0] + grip_pos, grip_rot @ np.diag([1.0, -1.0, -1.0])
    assert np.linalg.norm(a["tcp_pos"][end] - target) < 2e-3, (a["tcp_pos"][end], target)
    turn = quat_matrix(a["tcp_quat"][end]).T @ rot
    assert np.arccos(np.clip((np.trace(turn) - 1) / 2, -1, 1)) < 0.02  # turned with the box, 50 deg in all


def test_a_wall_in_a_box_s_frame_is_placed_by_its_measured_pose(box_frame_run):
    """``\\x-wall<=0.07 in blue_box``: the plane across the box's own x axis (turned 30 deg), 7 cm
    from its centre, placed where the camera measured the box; the move's target lies beyond it."""
    a, summary = box_frame_run
    rows = rows_of(a, 1)
    box_rot, box_pos = quat_matrix(a["object_quat"][rows[0], 0]), a["object_pos"][rows[0], 0]  # the true pose
    normal = box_rot[:, 0]
    margin = 0.07 - (a["tcp_pos"][rows] - box_pos) @ normal
    assert margin.min() >= 0.0
    assert margin[-1] < 4e-3  # held at the wall (its robust margin: 2.5 mm), short of the target
    target = a["tcp_pos"][rows[0]] + [0.12, 0.08, 0.0]
    assert 0.07 - (target - box_pos) @ normal < -0.05
    assert summary["statements"][1]["status"] == "timeout"  # (a blocked move would take a second at rest to say so)
    (placed,) = [w for w in summary["walls"] if 1 in w["statements"]]  # the camera's estimate of the yaw
    assert np.degrees(np.arccos(np.clip(np.dot(placed["normal"], normal), -1, 1))) < 1.5


# ----------------------------------------------------------------------------- a slanted wall, from the log
#: a plane tilted 45 deg about y, its allowed side up and towards -x; the arc from its start below
#: the circle's centre (0.45, 0.05, 0.40) through (0.53, 0.05, 0.40) would cut 1 cm into it
SLOPE = np.array([0.4995, 0.05, 0.3505]), rot_y(np.radians(-45))[:, 2]
SLANTED = """frame slope = pose(0.4995, 0.05, 0.3505, 0, -45deg, 0);
MoveTo pose(0.45, 0.05, 0.32);
MoveC pose(0.53, 0.05, 0.40), pose(0.45, 0.05, 0.48) with \\z-wall>=0 in slope \\speed<=0.3;
"""


@pytest.fixture(scope="module")
def slanted_run():
    session, result, summary = run_source(SLANTED, camera=False)
    return session.arrays(), summary


def test_a_slanted_wall_holds_the_tcp_on_its_side_of_the_plane(slanted_run):
    a, summary = slanted_run
    origin, normal = SLOPE
    rows = rows_of(a, 1)
    margin = (a["tcp_pos"][rows] - origin) @ normal  # the plane, from the log alone
    worst = np.minimum.reduce([(a[f"tcp_pos_steps_{m}"][rows] - origin) @ normal for m in ("min", "max")])
    assert margin.min() >= 0.0 and np.nanmin(worst) >= -1e-4  # (a box's corners: within its size)
    assert margin.min() < 5e-3  # it came to the wall: the arc itself cuts 1 cm into the plane
    phi = np.radians(np.linspace(-90, 0, 200))
    arc = np.array([0.45, 0.05, 0.40]) + 0.08 * np.stack([np.cos(phi), np.zeros_like(phi), np.sin(phi)], axis=1)
    assert ((arc - origin) @ normal).min() < -9e-3
    # an arc does not slide along a wall: it ends blocked there, naming the slanted wall
    assert summary["status"] == "failed" and "active: wall_tcp_n(-0.707,0,0.707)" in summary["reason"]
    assert summary["walls"][0]["normal"] == pytest.approx(list(normal))


def test_the_plots_draw_a_slanted_wall_where_the_view_looks_along_its_plane(slanted_run):
    from reactive_lang.runtime.plots import _plt, margins_figure, paths_figure

    a, _ = slanted_run
    walls = compile_source(SLANTED, "s.rl").statements[1].walls
    plt = _plt()
    fig = paths_figure(plt, a, walls)
    labels = [[ln.get_label() for ln in ax.get_lines()] for ax in fig.axes]
    assert "wall z >= 0 in slope" not in labels[0] and "wall z >= 0 in slope" in labels[1]  # x-y view, x-z view
    plt.close(fig)
    fig = margins_figure(plt, a, walls)
    (curve,) = [ln for ln in fig.axes[0].get_lines() if ln.get_label() == "TCP to wall z >= 0 in slope"]
    rows = np.isfinite(curve.get_ydata())
    np.testing.assert_allclose(curve.get_ydata()[rows], 1e3 * ((a["tcp_pos"] - SLOPE[0]) @ SLOPE[1])[rows], atol=1e-9)
    plt.close(fig)


# ----------------------------------------------------------------------------- MoveC with a tool, from the log
ARC_TOOL = """tool probe = pose(0.02, 0, 0.05);
MoveTo pose(0.45, 0.00, 0.30) with \\tool=probe;
always \\tool=probe;
MoveC pose(0.50, -0.04, 0.38), pose(0.42, -0.06, 0.34, 180deg, 0, 30deg) with \\speed<=0.3;
"""


@pytest.fixture(scope="module")
def arc_tool_run():
    session, result, summary = run_source(ARC_TOOL, camera=False)
    return session.arrays(), summary


def test_movec_with_a_tool_moves_the_tools_point_on_the_arc(arc_tool_run):
    """The probe's point on the circle through its start, the via point and the target, the
    tool turning 30 deg on the way."""
    from tests.test_arcs_zones import circle_deviation

    a, summary = arc_tool_run
    assert summary["status"] == "completed", summary["reason"]
    via, target = (0.50, -0.04, 0.38), (0.42, -0.06, 0.34)
    rows = rows_of(a, 1)
    p, tcp = a["tool_pos"][rows], a["tcp_pos"][rows]
    assert circle_deviation(p, p[0], via, target).max() <= 1e-3  # the probe's point on its circle
    assert np.linalg.norm(p - np.asarray(via), axis=1).min() <= 1e-3
    assert np.linalg.norm(p[-1] - np.asarray(target)) <= 2e-3
    assert circle_deviation(tcp, tcp[0], via, target).max() > 0.02  # (the TCP is not on it: it is 5 cm off)


# ----------------------------------------------------------------------------- docs/language.md
def test_every_rapid_and_urscript_example_compiles():
    """docs/language.md's table for RAPID and URScript programmers: one row per instruction the
    issue names, each example compiled (the prelude its text gives)."""
    text = (ROOT / "docs" / "language.md").read_text()
    table = text.split("<!-- rapid examples -->", 1)[1].split("<!-- end rapid examples -->", 1)[0]
    rows = [r for r in table.strip().splitlines()[2:]]
    assert [r.split("|")[1].split()[0].strip("`,").split("(")[0] for r in rows] == [
        "MoveL", "MoveJ", "MoveC", "SearchL", "WaitTime", "wobjdata", "tooldata", "zonedata", "RelTool", "Offs",
        "VelSet"]
    prelude = ("frame fixture = pose(0.40, 0.00, 0.10, 0, 0, 90deg);\ntool probe = pose(0, 0, 0.05);\n"
               "let park = pose(0.30, 0.00, 0.45);\n")
    for row in rows:
        example = row.rsplit("|", 2)[1].strip().strip("`")
        compile_source(prelude + example + "\n", "example.rl")


def test_here_in_a_condition_is_the_active_tools_point():
    from types import SimpleNamespace

    from reactive_lang.runtime.program import _Reading

    c = compile_source("tool probe = pose(0.02, 0, 0.05);\nalways \\tool=probe;\n"
                       "if distance(here + tool(0, 0, 1cm), pose(0.4, 0, 0.3)) < 1mm { Wait 0.1s; }\n", "c.rl")
    condition = c.statements[0].condition
    tcp_rot = rot_x(np.pi)  # the TCP pointing down: the probe's point is 5 cm below it, 2 cm along x
    tick = SimpleNamespace(tcp_pos=np.array([0.38, 0.0, 0.36]), tcp_rot=tcp_rot, force=np.zeros(3))
    distance = condition.left.evaluate(_Reading(tick, None))
    np.testing.assert_allclose(distance, 0.0, atol=1e-12)  # 0.38 + 0.02, 0.36 - 0.05 - 0.01
