"""Issue 23 item 4: every program ends at rest.  The program's last statement completes only with
the arm at rest (joint speed below ``runners.REST_QD``), so ``final_tcp_pos`` is a resting pose.
Measured from the log's last cycles; before, the arm still moved 13-44 mm/s there."""

import numpy as np
import pytest

from conftest import run_source
from reactive_lang.runtime.runners import REST_QD

PROGRAMS = {
    "fast line": "MoveTo pose(0.60, -0.30, 0.35);\nMoveTo pose(0.30, 0.30, 0.25) with \\speed<=1.5 \\accel<=6;",
    "one move": "MoveTo pose(0.50, 0.10, 0.30);",
    "joint move": "MoveJ [0, -0.5, 0, -2.2, 0, 1.8, 0.8];",
    "wait after a move": "MoveTo pose(0.45, -0.10, 0.35) with \\speed<=1;\nWait 0s;",
}


@pytest.mark.parametrize("name", list(PROGRAMS))
def test_a_program_ends_at_rest(name):
    session, result, summary = run_source(PROGRAMS[name] + "\n", camera=False)
    assert result.status == "completed", result.reason
    a = session.log.arrays()
    t, p = a["t"], a["tcp_pos"]
    tcp_speed = np.linalg.norm(p[-1] - p[-2]) / (t[-1] - t[-2])
    assert tcp_speed <= 1e-3, tcp_speed  # [m/s]
    assert np.linalg.norm(a["qd"][-1]) < 5 * REST_QD  # (the last row is logged one cycle before the state at rest)
    assert np.allclose(summary["final_tcp_pos"], p[-1], atol=1e-4)
