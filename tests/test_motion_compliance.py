"""Issue 16 item 7: after a push the compliant arm returns to its hold pose without overshoot and
within the statement's speed limit."""

import numpy as np

from reactive_lang.control.plan import DEFAULT_SPEED
from reactive_lang.sim.scenario import load_scenario
from test_motion_helpers import ROOT, run_log


def test_compliant_hold_returns_gently_after_a_side_push():
    scenario = load_scenario(ROOT / "programs/scenarios/push_side.toml")
    result, a = run_log("Wait 3s with \\compliant-behaviour \\y-wall>=-0.08;", scenario)
    assert result.status == "completed", result.reason
    t, p = a["t"], a["tcp_pos"]
    hold = p[0]
    push_end = scenario.pushes[0].start + scenario.pushes[0].duration
    assert p[:, 1].min() < hold[1] - 0.05  # it did yield (towards -y, up to the wall)
    assert p[:, 1].min() >= -0.08
    after = t >= push_end
    assert np.max(p[after, 1] - hold[1]) <= 3e-3  # no overshoot past the hold pose (was 11-13 cm)
    v = np.linalg.norm(np.gradient(p, t, axis=0), axis=1)
    assert v[after].max() <= DEFAULT_SPEED * 1.02  # within the statement's speed
    assert np.linalg.norm(p[-1] - hold) <= 1e-3  # back at the hold pose
