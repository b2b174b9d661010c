"""Issue 27: ``MoveC`` (a circular arc through a via point) and ``\\zone=r`` (fly-by), checked from
the log of the golden programs programs/arc.rl and programs/zones.rl (measured tcp_pos and t),
and the compiler's checks, located."""

from pathlib import Path

import numpy as np
import pytest

from conftest import run_source
from reactive_lang.lang.compiler import compile_source
from reactive_lang.lang.errors import RlangError

ROOT = Path(__file__).resolve().parents[1]


def _run(source: str):
    session, result, summary = run_source(source, camera=False)
    a = session.log.arrays()
    a["planned"] = session.recorder.planned  # (t, the planned positions (samples, 3)), for Fig. 10
    return result, summary, a


@pytest.fixture(scope="module")
def arc_run():
    return _run((ROOT / "programs" / "arc.rl").read_text())


@pytest.fixture(scope="module")
def zone_run():
    return _run((ROOT / "programs" / "zones.rl").read_text())


def circle_deviation(p: np.ndarray, p0, p1, p2) -> np.ndarray:
    """Distance [m] of each point of ``p`` (K, 3) from the circle through p0, p1, p2 (computed
    here: the centre solves |c - p0| = |c - p1| = |c - p2| in their plane)."""
    p0, p1, p2 = (np.asarray(x, float) for x in (p0, p1, p2))
    n = np.cross(p1 - p0, p2 - p0)
    n /= np.linalg.norm(n)
    c = np.linalg.solve(np.array([2 * (p1 - p0), 2 * (p2 - p0), n]),
                        np.array([p1 @ p1 - p0 @ p0, p2 @ p2 - p0 @ p0, n @ p0]))
    r = np.linalg.norm(p0 - c)
    rel = p - c
    h = rel @ n
    return np.sqrt(h ** 2 + (np.linalg.norm(rel - np.outer(h, n), axis=1) - r) ** 2)


def speed(a: dict) -> np.ndarray:
    """|ṗ| of the measured TCP [m/s], central differences over the whole log."""
    return np.linalg.norm(np.gradient(a["tcp_pos"], a["t"], axis=0), axis=1)


#: programs/arc.rl's arcs: (statement index, via, target)
ARCS = [(1, (0.45, 0.08, 0.40), (0.45, 0.0, 0.48)), (2, (0.51, -0.04, 0.44), (0.42, -0.08, 0.40))]


@pytest.mark.parametrize("k, via, target", ARCS, ids=["vertical", "turning"])
def test_movec_follows_the_circle_through_start_via_and_target(arc_run, k, via, target):
    result, summary, a = arc_run
    assert result.status == "completed", result.reason
    assert summary["statements"][k]["kind"] == "MoveC"
    p = a["tcp_pos"][a["statement"] == k]
    assert len(p) > 100
    start = p[0]  # where the TCP was when the statement started
    dev = circle_deviation(p, start, via, target)
    assert dev.max() <= 1e-3, f"{1e3 * dev.max():.2f} mm off the circle"
    assert np.linalg.norm(p - np.asarray(via), axis=1).min() <= 1e-3  # through the via point
    assert np.linalg.norm(p[-1] - np.asarray(target)) <= 2e-3
    # the way round through the via point, not the shorter way back: it passes the via point
    # before coming near the target
    i_via = int(np.argmin(np.linalg.norm(p - np.asarray(via), axis=1)))
    assert np.linalg.norm(p[:i_via] - np.asarray(target), axis=1).min() > 0.02


def test_the_plan_sampled_for_the_plots_is_the_arc(arc_run):
    _, _, a = arc_run
    k, via, target = ARCS[0]
    t = a["t"][a["statement"] == k]
    start = a["tcp_pos"][a["statement"] == k][0]
    plans = [pts for when, pts in a["planned"] if t[0] < when <= t[-1]]
    assert plans
    assert max(circle_deviation(pts, start, via, target).max() for pts in plans) < 1e-3


def test_movec_keeps_the_path_speed(arc_run):
    """The turning arc has \\speed<=0.25: the measured speed reaches it and stays within it."""
    _, _, a = arc_run
    v = speed(a)[a["statement"] == 2]
    assert 0.24 <= v.max() <= 0.25 * 1.01


#: programs/zones.rl's zoned moves: (line, target); each hands over within 2 cm (the MoveC, 1 cm)
ZONED = {9: (0.46, 0.0, 0.40), 6: (0.46, 0.06, 0.40), 12: (0.41, 0.03, 0.40), 13: (0.46, 0.0, 0.40),
         17: (0.44, -0.04, 0.40)}


def test_zones_hand_over_across_calls_and_iterations(zone_run):
    result, summary, _ = zone_run
    assert result.status == "completed", result.reason
    sts = summary["statements"]
    handed = [(s["line"], s["call"]) for s in sts if s["reason"].startswith("zone: handed over")]
    loop = [(6, "corner ← line 11, iteration {} of line 10"), (12, "iteration {} of line 10"),
            (13, "iteration {} of line 10")]
    assert handed == [(9, "")] + [(line, call.format(i)) for i in (1, 2) for line, call in loop] + [(17, "")]
    # the move before the Wait and the program's last move end at rest, on their targets
    assert [s["reason"] for s in sts if s["line"] in (15, 18)] == ["", ""]


def test_a_zone_passes_its_target_within_the_radius_without_slowing_below_5cm_s(zone_run):
    _, summary, a = zone_run
    v = speed(a)
    for k, st in enumerate(summary["statements"]):
        if not st["reason"].startswith("zone"):
            continue
        target = np.asarray(ZONED[st["line"]])
        r = 0.01 if st["kind"] == "MoveC" else 0.02
        rows = (a["statement"] == k) | (a["statement"] == k + 1)  # it and the move it hands over to
        d = np.linalg.norm(a["tcp_pos"][rows] - target, axis=1)
        assert d.min() <= r, f"line {st['line']}: passed {1e3 * d.min():.1f} mm from its target"
        near = d <= r + 0.01
        assert v[rows][near].min() >= 0.05, f"line {st['line']}: {v[rows][near].min():.3f} m/s near its target"


def test_without_the_zone_the_same_corner_stops(zone_run):
    """The first corner of programs/zones.rl without its \\zone: the TCP comes to rest there."""
    first = "\n".join((ROOT / "programs" / "zones.rl").read_text().splitlines()[7:9])
    source = first.replace(" \\zone=2cm", "") + "\nMoveTo pose(0.46, 0.06, 0.40);\n"
    result, summary, a = _run(source)
    assert result.status == "completed", result.reason
    d = np.linalg.norm(a["tcp_pos"] - np.array(ZONED[9]), axis=1)
    assert d.min() <= 1e-3
    assert speed(a)[d <= 0.03].min() < 0.01
    # and with it, in programs/zones.rl, the same corner keeps moving (the test above)
    _, _, z = zone_run
    dz = np.linalg.norm(z["tcp_pos"][z["statement"] <= 2] - np.array(ZONED[9]), axis=1)
    assert speed(z)[z["statement"] <= 2][dz <= 0.03].min() > 0.05


def _errors(source: str) -> list[str]:
    with pytest.raises(RlangError) as exc:
        compile_source(source, "t.rl")
    return [f"{d.span.line}:{d.span.column} {d.message}" for d in exc.value.diagnostics]


def test_compiler_refuses_arcs_that_span_no_circle():
    errs = _errors("MoveTo pose(0.45, 0.0, 0.30);\n"
                   "MoveC pose(0.45, 0.0, 0.40), pose(0.45, 0.0, 0.50);\n"  # collinear with the start
                   "MoveTo here + (0, 0, 1cm);\n"
                   "MoveC pose(0.45, 0.1, 0.40), pose(0.45, 0.1, 0.40);\n")  # via = target
    assert len(errs) == 2
    assert errs[0].startswith("2:1 ") and "collinear" in errs[0]
    assert errs[1].startswith("4:7 ") and "coincide" in errs[1]
    errs = _errors("MoveC object, pose(0.45, 0.1, 0.40);\n")
    assert errs[0].startswith("1:7 ") and "constant pose" in errs[0]


def test_compiler_checks_zones():
    errs = _errors("MoveTo pose(0.40, 0.0, 0.40) with \\zone=6cm;\n"
                   "MoveTo pose(0.50, 0.0, 0.40);\n"
                   "MoveTo pose(0.50, 0.0, 0.30) with \\zone=2cm \\until force>5N;\n")
    assert errs[0] == "1:35 \\zone=60mm is larger than half the distance to the next target (line 2): 50.0 mm"
    assert errs[1].startswith("3:1 ") and "cannot fly by" in errs[1]
    prog = compile_source("MoveTo pose(0.40, 0.0, 0.40) with \\zone=2cm;\nWait 1s;\n"
                          "MoveTo pose(0.50, 0.0, 0.40) with \\zone=1cm;\n", "t.rl")
    assert [(w.span.line, w.span.column) for w in prog.warnings] == [(1, 35), (3, 35)]
    assert "'Wait' (line 2)" in prog.warnings[0].message and "program's end" in prog.warnings[1].message


def test_a_movec_that_spans_no_circle_from_its_measured_start_fails_before_moving():
    """The start is known only at run time (after ``here + ...``): lowering refuses it."""
    result, summary, a = _run("MoveTo pose(0.45, 0.0, 0.30);\nMoveTo here + (0, 0, 2cm);\n"
                              "MoveC pose(0.45, 0.0, 0.40), pose(0.45, 0.0, 0.50);\n")
    assert result.status == "failed"
    st = summary["statements"][2]
    assert st["kind"] == "MoveC" and st["status"] == "failed" and "collinear" in st["reason"]
    assert np.linalg.norm(a["tcp_pos"][-1] - np.array([0.45, 0.0, 0.32])) <= 2e-3


def test_a_zone_too_large_for_the_next_target_known_at_run_time_is_reduced():
    """The next target comes after the loop (the compiler checks only a sequence): the zone is
    reduced to half the distance when the move starts, with an event, and hands over within it."""
    result, summary, a = _run("MoveTo pose(0.45, 0.0, 0.40);\n"
                              "repeat 1 { MoveTo pose(0.45, 0.06, 0.40) with \\zone=2cm; }\n"
                              "MoveTo pose(0.45, 0.08, 0.40);\n")
    assert result.status == "completed", result.reason
    zone = [e for e in summary["events"] if e["kind"] == "zone"]
    assert len(zone) == 1 and "reduced to 10.0 mm, half the distance to the next target (line 3)" in zone[0]["detail"]
    assert summary["statements"][1]["reason"].startswith("zone: handed over")
    p = a["tcp_pos"][a["statement"] == 2][0]  # where it handed over: the next move starts there
    assert np.linalg.norm(p - np.array([0.45, 0.06, 0.40])) <= 0.010


def test_a_move_that_cannot_start_after_a_hand_over_brakes_the_arm_to_rest():
    """The zone hands over ~2 cm before (0.45, 0, 0.40), and from there the MoveC's three points
    are collinear (from the target, which the compiler sees, they are not): the MoveC fails, and
    the arm, still moving, is braked to rest."""
    result, summary, a = _run("MoveTo pose(0.45, 0.0, 0.30);\n"
                              "MoveTo pose(0.45, 0.0, 0.40) with \\zone=2cm;\n"
                              "MoveC pose(0.45, 0.02, 0.40), pose(0.45, 0.04, 0.42);\n")
    assert result.status == "failed"
    st = summary["statements"][2]
    assert st["kind"] == "MoveC" and st["status"] == "failed" and "collinear" in st["reason"]
    v = speed(a)
    assert v[a["statement"] == 2][0] > 0.1 and v[-3:].max() < 0.01  # moving when it failed, at rest at the end
    assert np.linalg.norm(a["qd"][-1]) < 1e-2


def test_movec_keeps_a_wall_its_arc_crosses():
    """The arc through (0.45, 0.04, 0.33) bulges to y = 0.08 m, beyond the TCP wall y <= 0.05:
    the measured TCP never crosses it, and the move ends blocked, naming the wall (it does not
    slide along it: docs/language.md)."""
    result, summary, a = _run("MoveTo pose(0.45, 0.0, 0.32);\n"
                              "MoveC pose(0.45, 0.04, 0.33), pose(0.45, 0.0, 0.48) with \\y-wall(links=tcp)<=0.05;\n")
    st = summary["statements"][1]
    assert st["status"] == "blocked" and "wall_tcp_y<=0.05" in st["reason"]
    p = a["tcp_pos"][a["statement"] == 1]
    assert p[:, 1].max() <= 0.05 and p[:, 1].max() > 0.045  # up to the wall, not beyond


#: a joint-space tour with fly-by zones: MoveJ into MoveJ (a corner), MoveJ into MoveTo
JOINT_ZONES = ("MoveJ [0, -30deg, 0, -130deg, 0, 100deg, 45deg] with \\zone=3cm;\n"
               "MoveJ [20deg, -10deg, 0, -110deg, 0, 100deg, 45deg] with \\zone=3cm;\n"
               "MoveTo pose(0.55, 0.14, 0.40);\n")


@pytest.fixture(scope="module")
def joint_zone_run():
    return _run(JOINT_ZONES)


def test_a_joint_move_s_zone_passes_its_goal_posture_s_tcp_within_the_radius_without_slowing(joint_zone_run):
    """\\zone on MoveJ (RAPID's MoveJ ... z30): measured from where the goal posture puts the TCP
    (forward kinematics here, of the logged model), handed over without a stop to the next
    MoveJ and to a MoveTo; the last target reached."""
    from reactive_lang.robot.model import RobotModel

    result, summary, a = joint_zone_run
    assert result.status == "completed", result.reason
    robot = RobotModel()
    v = speed(a)
    for k, q in ((0, [0, -30, 0, -130, 0, 100, 45]), (1, [20, -10, 0, -110, 0, 100, 45])):
        assert summary["statements"][k]["reason"].startswith("zone: handed over")
        via = robot.frame_pose(np.radians(q), robot.spec.tcp)[0]
        d = np.linalg.norm(a["tcp_pos"] - via, axis=1)
        assert d.min() <= 0.03
        assert v[d <= 0.03].min() >= 0.05, (k, v[d <= 0.03].min())
    assert np.linalg.norm(a["tcp_pos"][-1] - [0.55, 0.14, 0.40]) <= 2e-3


def test_compiler_checks_a_joint_move_s_zone_from_its_goal_posture():
    errs = _errors("Home with \\zone=30cm;\nMoveTo pose(0.40, 0.0, 0.40);\n")
    assert errs and errs[0].startswith("1:11 \\zone=300mm is larger than half the distance to the next target (line 2)")
