"""Issue 16 items 3 and 4 (controller part): a wall far from the path does not change where a
move ends; an arm beyond a wall returns to its side under the statement's limits, no lunge."""

import numpy as np
import pytest

from reactive_lang.control.plan import DEFAULT_ACCEL, DEFAULT_SPEED
from test_motion_helpers import accelerations, overshoot, rows, run_log, speeds

CASES = {  # walls far from the path, moves towards and away from them
    "away from a floor": ("always \\z-wall>=0.05;\nMoveTo pose(0.40,0,0.30);\nMoveTo pose(0.40,0,0.40);", (0.40, 0, 0.40)),
    "towards a floor": ("always \\z-wall>=0.05;\nMoveTo pose(0.40,0,0.40);\nMoveTo pose(0.40,0,0.30);", (0.40, 0, 0.30)),
    "along a side wall": ("always \\y-wall<=0.3 \\x-wall(links=tcp)>=0.1;\nMoveTo pose(0.40,0,0.30);\nMoveTo pose(0.40,0.15,0.35);",
                          (0.40, 0.15, 0.35)),
}


@pytest.mark.parametrize("name", list(CASES))
def test_a_far_wall_does_not_change_where_a_move_ends(name):
    src, target = CASES[name]
    result, a = run_log(src)
    assert result.status == "completed", result.reason
    start = a["tcp_pos"][rows(a, 1)][0]
    assert overshoot(a, 1, start, target) <= 0.5e-3  # measured: no overshoot (was 15-23 mm)
    ref = a["tcp_ref"][rows(a, 1)]
    u = (np.asarray(target) - start) / np.linalg.norm(np.asarray(target) - start)
    assert np.max((ref - start) @ u) - np.linalg.norm(np.asarray(target) - start) <= 0.5e-3  # nor the reference


@pytest.mark.parametrize("speed", [None, 0.3])
def test_elbow_beyond_a_wall_returns_without_a_lunge(speed):
    """The issue's example: the elbow starts 109 mm beyond x >= 0.  It comes back to the allowed
    side while the TCP moves on its straight line, within the statement's speed and acceleration
    and without passing its target (it lunged 158 mm past it at 0.62 m/s)."""
    mods = f" \\speed<={speed}" if speed else ""
    result, a = run_log(f"MoveTo pose(0.35,0,0.30);\nMoveTo pose(0.55,0,0.30) with \\x-wall>=0.0{mods};")
    m = rows(a, 1)
    assert a["elbow_pos"][m][0, 0] < -0.1  # it did start beyond the wall
    start = a["tcp_pos"][m][0]
    assert overshoot(a, 1, start, (0.55, 0, 0.30)) <= 1e-3
    assert speeds(a, 1).max() <= (speed or DEFAULT_SPEED) * 1.05
    assert np.percentile(accelerations(a, 1), 99.5) <= DEFAULT_ACCEL * 1.05
    assert a["elbow_pos"][m][-1, 0] >= 0.0  # back on the allowed side
    assert np.linalg.norm(a["tcp_pos"][-1] - (0.55, 0, 0.30)) <= 1e-3
