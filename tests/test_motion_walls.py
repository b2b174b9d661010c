"""Issue 16 items 3 and 4 (controller part): a wall far from the path does not change where a
move ends (an arm that starts beyond its wall is refused before motion: tests/test_semantics.py)."""

import numpy as np
import pytest

from test_motion_helpers import overshoot, rows, run_log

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


