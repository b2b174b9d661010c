"""Issue 16 item 2: with no constraint active a Cartesian move stays within 1 mm of the segment
from its start to its target (measured TCP, from the log)."""

import numpy as np
import pytest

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
