"""Issue 16 item 2: with no constraint active a Cartesian move stays within 1 mm of the segment
from its start to its target (measured TCP, from the log)."""

import functools

import numpy as np
import pytest

from conftest import run_source
from test_motion_helpers import START, chord_deviation, rows, run_log

MOVES = {
    "diagonal": ("MoveTo pose(0.60, 0.20, 0.20);", (0.60, 0.20, 0.20)),
    "long": ("MoveTo pose(0.30, -0.40, 0.15);", (0.30, -0.40, 0.15)),
    "short": ("MoveTo pose(0.42, 0.02, 0.39);", (0.42, 0.02, 0.39)),
    "with rotation": ("MoveTo pose(0.50, -0.15, 0.30, 180deg, 0, 60deg);", (0.50, -0.15, 0.30)),
    "slow diagonal": ("MoveTo pose(0.55, 0.15, 0.30) with \\speed<=0.1;", (0.55, 0.15, 0.30)),
}


@pytest.mark.parametrize("name", list(MOVES))
def test_cartesian_move_is_a_straight_line(name):
    move, target = MOVES[name]
    result, a = run_log(START + move + "\n")
    assert result.status == "completed", result.reason
    start = a["tcp_pos"][rows(a, 1)][0]
    assert chord_deviation(a, 1, start, target) <= 1e-3
    assert np.linalg.norm(a["tcp_pos"][-1] - target) <= 1e-3


#: Issue 23 item 1: lines the joints cannot follow at the asked speed (the first three bowed
#: 45, 1.9 and 3.9 mm at up to 1.10 m/s; the fourth is a line of the same kind not in the issue).
FAST = {
    "1.5 m/s, 6 m/s²": ("MoveTo pose(0.60, -0.30, 0.35);", "MoveTo pose(0.30, 0.30, 0.25) with \\speed<=1.5 \\accel<=6;"),
    "1 m/s": ("MoveTo pose(0.60, -0.30, 0.35);", "MoveTo pose(0.30, 0.30, 0.25) with \\speed<=1;"),
    "1.5 m/s, 4 m/s²": ("MoveTo pose(0.60, -0.30, 0.35);", "MoveTo pose(0.30, 0.30, 0.25) with \\speed<=1.5 \\accel<=4;"),
    "unseen": ("MoveTo pose(0.30, -0.40, 0.20);", "MoveTo pose(0.55, 0.35, 0.45) with \\speed<=1.5 \\accel<=6;"),
}


def off_line(a: dict, statement: int, start: np.ndarray, target: np.ndarray) -> float:
    """Largest distance of the measured TCP from the line through start and target, across it [m]."""
    rel = a["tcp_pos"][rows(a, statement)] - start
    u = (np.asarray(target, float) - start) / np.linalg.norm(np.asarray(target, float) - start)
    return float(np.max(np.linalg.norm(rel - np.outer(rel @ u, u), axis=1)))


@functools.cache
def _fast_line(name):
    """(result, summary, log arrays, target) of a fast line's run, once per name for the module;
    ``_scale_calls[name]`` has its ``timing.path_time_scale`` calls."""
    return _run_fast_line(name, _scale_calls.setdefault(name, []))


def _run_fast_line(name, calls):
    """``_fast_line`` run now, its time-scaling calls appended to ``calls``."""
    from reactive_lang.control import controller as ctl

    first, fast = FAST[name]
    inside = [False]
    scale, step = ctl.path_time_scale, ctl.Controller.step

    def counted_scale(robot, q, frame, pos, rot, limits):
        start, _ = robot.frame_pose(q, robot.spec.tcp)
        calls.append((inside[0], float(np.linalg.norm(np.asarray(pos) - start))))
        return scale(robot, q, frame, pos, rot, limits)

    def flagged_step(self, *args, **kwargs):
        inside[0] = True
        try:
            return step(self, *args, **kwargs)
        finally:
            inside[0] = False

    ctl.path_time_scale, ctl.Controller.step = counted_scale, flagged_step
    try:
        session, result, summary = run_source(first + "\n" + fast + "\n", camera=False)
    finally:
        ctl.path_time_scale, ctl.Controller.step = scale, step
    a = session.log.arrays()
    target = np.array([float(x) for x in fast.split("(")[1].split(")")[0].split(",")])
    return result, summary, a, target


#: Per fast line: (inside ``Controller.step``, the line's length [m]) of each time-scaling call.
_scale_calls: dict[str, list[tuple[bool, float]]] = {}


@pytest.mark.parametrize("name", list(FAST))
def test_a_fast_line_the_joints_cannot_follow_is_slowed_along_it_not_bowed(name):
    """The move is time-scaled to what the joints can follow (``control/timing.py``): the
    measured TCP stays within 1 mm of its line and nothing reports a deviation.  (The distance
    is taken across the line: the 1 m/s move's generator overshoots its target by 1.7 mm along
    it at the end, with no joint limit active, which is not this defect.)"""
    result, summary, a, target = _fast_line(name)
    assert result.status == "completed", result.reason
    start = a["tcp_pos"][rows(a, 1)][0]
    assert off_line(a, 1, start, target) <= 1e-3
    assert np.linalg.norm(a["tcp_pos"][-1] - target) <= 1e-3
    assert not [e for e in summary["events"] if e["kind"] == "path_deviation"]


def test_a_line_that_is_not_kept_says_so_with_the_amount(monkeypatch):
    """Without the time-scaling the same line bows; the statement reports the deviation the log
    shows (``path_deviation``), rather than a silent ``completed``."""
    import reactive_lang.control.controller as controller

    monkeypatch.setattr(controller, "path_time_scale", lambda *args, **kw: 1.0)
    _, summary, a, target = _run_fast_line("1.5 m/s, 6 m/s²", [])
    start = a["tcp_pos"][rows(a, 1)][0]
    measured = off_line(a, 1, start, target)
    assert measured > 2e-3
    events = [e for e in summary["events"] if e["kind"] == "path_deviation"]
    assert len(events) == 1 and "line 2 MoveTo" in events[0]["detail"]
    reported = float(events[0]["detail"].split(" by ")[1].split(" mm")[0]) * 1e-3
    assert abs(reported - measured) <= 0.1e-3 + 0.05 * measured
    # the log's active rows (``active_rows``): stage 1 was solved again to keep the path
    # (``path_progress``) in some cycles, and only in cycles where a joint or torque bound was active
    # at the first solution's place (the second solve keeps them: ``Controller._keep_path``)
    from reactive_lang.control.active import ACTIVE_FAMILIES

    masks = a["active_rows"]
    col = {f: masks[:, i] for i, f in enumerate(ACTIVE_FAMILIES)}
    kept = col["path_progress"] != 0
    assert masks.min() >= 0 and kept.sum() >= 5, f"path_progress active in {kept.sum()} cycles"
    assert np.all((col["joint"][kept] != 0) | (col["torque"][kept] != 0))


def test_a_lines_time_scaling_is_computed_where_it_is_lowered_not_in_its_first_control_cycle():
    """Issue 23 (a side effect of item 1): ``timing.path_time_scale`` took about 4 ms under load
    in the first control cycle of every Cartesian move, a missed deadline per statement.  It is
    now computed where the statement is lowered (``Plan.time_scale``): no call inside
    ``Controller.step`` is for a line (only the warm-up's and the final rest's holds, of no
    length), and the line still stays within 1 mm of itself (measured from the log)."""
    result, _, a, target = _fast_line("1.5 m/s, 6 m/s²")
    assert result.status == "completed", result.reason
    calls = _scale_calls["1.5 m/s, 6 m/s²"]
    lines = [within for within, length in calls if length > 1e-3]
    assert len(lines) == 2 and not any(lines), calls
    start = a["tcp_pos"][rows(a, 1)][0]
    assert off_line(a, 1, start, target) <= 1e-3
