"""Issue 16 item 4 for pushes / issue 17: an arm pushed across a declared wall returns to the
allowed side under the statement's speed limit, without lunging past its hold pose, and is at rest
at the end.  Checked from the log (tcp_pos, t), not from the controller's belief.

The wall's return floor (``wall._wall_rows``) counts the speed the frame already has along the
wall, so that it no longer adds to the generator's path: the 100 N return went from 1.06 m/s to
0.52 m/s under the 0.5 limit.  Not yet met (strict xfails, so that a fix is noticed): after the
80 N push the straight-line generator itself runs at 0.60 m/s, its speed along the path reaching
the limit while the push's speed across it is still braking; and the push turns the tool by up to
179° (after the resync the generator brakes the push's 5 rad/s at the statement's 4 rad/s²) and
brings joints 4-5 to their limits; while the orientation comes back at 1 rad/s the position
drifts to y = +0.09 and the arm still moves 1 s after the Wait (the same without the wall)."""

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


@pytest.mark.parametrize("source, push", [
    pytest.param("Wait 3s with \\y-wall>=-0.05;", PUSH, marks=pytest.mark.xfail(
        strict=True, reason="the straight-line generator lets the speed along its path reach the limit while the "
                            "push's speed across it is still braking: 0.60 m/s under 0.5")),
    ("always \\y-wall>=-0.06; Wait 1.5s;", Push(start=0.2, duration=0.5, force=(0.0, -100.0, 0.0))),  # test_faults'
])
def test_a_hold_pushed_across_a_wall_returns_within_the_statements_speed(source, push):
    _, a = run_log(source, Scenario(pushes=(push,)))
    assert a["tcp_pos"][:, 1].min() < -0.3  # it really was carried far across the wall
    peak, _, _ = release_metrics(a, push, a["tcp_pos"][0])
    assert peak <= 1.05 * DEFAULT_SPEED, peak


@pytest.mark.xfail(strict=True, reason="issue 16 item 4 / 17: after an 80 N push the tool is turned 179 deg and "
                                       "the hold drifts 9 cm past its pose while the orientation returns")
def test_a_hold_pushed_across_a_wall_ends_at_rest_at_its_pose_without_overshoot():
    result, a = run_log("Wait 3s with \\y-wall>=-0.05;", Scenario(pushes=(PUSH,)))
    _, overshoot, final = release_metrics(a, PUSH, a["tcp_pos"][0])
    assert overshoot <= 3e-3, overshoot
    assert final <= 1e-2 and result.statements[-1].status == "completed", result.reason
