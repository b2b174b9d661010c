"""Issue 16 item 4 for pushes / issue 17: an arm pushed across a declared wall returns to the
allowed side under the statement's speed limit, without lunging past its hold pose, and is at rest
at the end.  Checked from the log (tcp_pos, t), not from the controller's belief.

Not yet met (strict xfail, so that the fix is noticed): the 80 N push below turns the tool by up to
179° and brings joints 4-5 to their limits; the return then runs at 0.79 m/s beyond the wall (the
wall's return floor asks for the full 0.5 m/s along y while the generator's path also moves z),
and while the orientation comes back at 1 rad/s the position drifts to y = +0.09 (see the report of
branch hc-2 and docs/decisions.md)."""

import numpy as np
import pytest

from reactive_lang.control.plan import DEFAULT_SPEED
from reactive_lang.sim.scenario import Push, Scenario
from test_motion_helpers import run_log

PUSH = Push(start=0.2, duration=0.3, force=(0.0, -80.0, 0.0))


def release_metrics(a: dict, push: Push, hold: np.ndarray) -> tuple[float, float, float]:
    """(peak TCP speed after the release once it has first come down to the speed limit [m/s],
    overshoot past the hold pose in the push's opposite direction [m], final TCP speed [m/s])."""
    t, p = a["t"], a["tcp_pos"]
    v = np.linalg.norm(np.gradient(p, t, axis=0), axis=1)
    after = t >= push.start + push.duration
    slowed = np.flatnonzero(after & (v <= DEFAULT_SPEED))
    peak = float(v[slowed[0]:].max()) if len(slowed) else float("inf")
    direction = -np.asarray(push.force, float) / np.linalg.norm(push.force)
    overshoot = float(np.max((p[after] - hold) @ direction))
    return peak, overshoot, float(v[-10:].max())


@pytest.mark.xfail(strict=True, reason="issue 16 item 4 / 17: the return after a push across a wall is not yet "
                                       "bounded (0.79 m/s, 9 cm past the hold pose, still moving)")
def test_a_hold_pushed_across_a_wall_returns_at_the_statements_speed_without_overshoot():
    result, a = run_log("Wait 3s with \\y-wall>=-0.05;", Scenario(pushes=(PUSH,)))
    hold = a["tcp_pos"][0]
    assert a["tcp_pos"][:, 1].min() < -0.05  # it really was pushed across the wall
    peak, overshoot, final = release_metrics(a, PUSH, hold)
    assert peak <= 1.05 * DEFAULT_SPEED, peak
    assert overshoot <= 3e-3, overshoot
    assert final <= 1e-2 and result.statements[-1].status == "completed", result.reason
