"""Issue 16 item 7: after a push the compliant arm returns to its hold pose without overshoot and
within the statement's speed limit."""

import numpy as np
import pytest

from reactive_lang.control.plan import DEFAULT_ACCEL, DEFAULT_SPEED, Compliance
from reactive_lang.sim.scenario import Push, Scenario, load_scenario
from test_motion_helpers import ROOT, rows, run_log

#: The default admittance (eq. 13): M [kg] and D [N·s/m], the same on every axis.
COMPLIANCE_M, COMPLIANCE_D = float(Compliance().mass[1]), float(Compliance().damping[1])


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


#: Issue 23 item 2: a compliant hold pushed (20 N, 1.0-2.5 s) towards a wall along the push.
#: The x-wall case climbed 258 mm (z 0.30 -> 0.558) while it stayed at the wall in x.
WALL_PUSHES = {
    "+x into x<=0.50": ((20.0, 0.0, 0.0), "\\x-wall<=0.50"),
    "+y into y<=0.08": ((0.0, 20.0, 0.0), "\\y-wall<=0.08"),
    "-y into y>=-0.08": ((0.0, -20.0, 0.0), "\\y-wall>=-0.08"),
}


@pytest.mark.parametrize("name", list(WALL_PUSHES))
def test_a_hold_pushed_into_a_wall_yields_along_the_push_and_stays_at_the_wall(name):
    """The arm moves along the push up to the wall, stays there while pushed, moves less than
    1 cm across the push (sideways or upwards), and is back at its hold pose at the end."""
    force, wall = WALL_PUSHES[name]
    push = Push(start=1.0, duration=1.5, force=force)
    result, a = run_log(f"MoveTo pose(0.42, 0, 0.30);\nWait 4s with \\compliant-behaviour {wall};\n",
                        Scenario(pushes=(push,)))
    assert result.status == "completed", result.reason
    m = rows(a, 1)
    t, p = a["t"][m], a["tcp_pos"][m]
    hold = p[0]
    u = np.asarray(force) / np.linalg.norm(force)
    rel = p - hold
    along = rel @ u
    across = np.linalg.norm(rel - np.outer(along, u), axis=1)
    assert along.max() >= 0.075  # up to the wall (80 mm away) ...
    assert along.max() <= 0.080  # ... never through it
    pushed = (t >= 1.5) & (t <= 2.5)
    assert along[pushed].min() >= 0.075  # it stays at the wall while pushed
    assert across.max() <= 0.01, across.max()
    assert np.linalg.norm(p[-1] - hold) <= 1e-3
    # issue 23 item 3: the return off the wall keeps the acceleration limit (y-walls: was 4.75 m/s²)
    acc, ta = filtered_acceleration(t, p)
    assert acc[ta >= push.start + push.duration].max() <= 1.05 * DEFAULT_ACCEL


def filtered_acceleration(t: np.ndarray, p: np.ndarray, window_s: float = 0.02) -> tuple[np.ndarray, np.ndarray]:
    """(|p̈| [m/s²], its times [s]) of positions p (N, 3) at times t (N,): central differences of
    p smoothed by a centred moving average over ``window_s`` (5 cycles at 4 ms), without the
    window's width at either end.

    Why filtered: when a push held against a wall lets go, the axis controllers give back the
    1 mm their PD was deflected by within about 10 ms; unfiltered that reads 4 m/s² for one or two
    cycles although the reference's acceleration stays within the limit then.  A 20 ms average
    takes that spring-back out (it spreads 0.5 mm over the window) and keeps anything the
    reference does for longer, such as the return's acceleration.
    """
    n = max(1, int(round(window_s / float(t[1] - t[0]))))
    kernel = np.ones(n) / n
    smooth = np.column_stack([np.convolve(p[:, i], kernel, mode="same") for i in range(3)])
    inner = slice(n, len(t) - n)  # (the average is biased where the window leaves the data)
    acc = np.gradient(np.gradient(smooth, t, axis=0), t, axis=0)
    return np.linalg.norm(acc[inner], axis=1), t[inner]


def test_the_compliant_return_after_a_push_against_a_wall_keeps_the_acceleration_limit():
    """Issue 23 item 3: -25 N for 1.2 s on a compliant Wait with a y-wall; the return peaked at
    4.70 m/s² against the 2 m/s² default (``DEFAULT_ACCEL``), 4.66 m/s² filtered.  Measured now:
    2.00 m/s² from the push's end on, the return starting off the wall at once (the hand-over at
    a wall that session 10 kept left a 40 ms let-go transient, 0.6 mm off the wall and back)."""
    push = Push(start=0.5, duration=1.2, force=(0.0, -25.0, 0.0))
    result, a = run_log("Wait 4s with \\compliant-behaviour \\y-wall>=-0.08;", Scenario(pushes=(push,)))
    assert result.status == "completed", result.reason
    end = push.start + push.duration
    acc, t = filtered_acceleration(a["t"], a["tcp_pos"])
    assert a["tcp_pos"][:, 1].min() < -0.07  # it was held at the wall
    assert acc[t >= end].max() <= 1.05 * DEFAULT_ACCEL, acc[t >= end].max()
    # off the wall at once, never back towards it
    after = a["t"] >= end
    assert a["tcp_pos"][after, 1].min() >= a["tcp_pos"][np.searchsorted(a["t"], end), 1] - 1e-4
    # and the return does reach the hold pose
    assert np.linalg.norm(a["tcp_pos"][-1] - a["tcp_pos"][0]) <= 1e-3


#: Issue 23 item 3, the unseen cases: pushes that no wall holds (the arm yields at F/D less the
#: plan's return speed), a push into a wall then a pull away from it, and a 5 ms spike.  Measured
#: from 40 ms after the push's end, before the hand-over covered every decay: 3.95 (5.34 with no
#: hand-over), 5.82 and 2.82 m/s², the damper's stop and the return together.
#: Each case: (program, pushes, whether the plan opposes the yield when the push ends).  After
#: the pull away from the wall the plan itself heads the pull's way (it was returning from the
#: wall), so the arm goes on by the plan's own braking distance too, within its limits.  After the
#: push downwards the arm goes on 31 mm, where the damper alone would coast 13 mm: while it stops,
#: the tracking's catch-up is taken for the plan's (the generator's start acceleration and the
#: anti-windup), so the plan's return speed is spent (docs/compliance.md).
FREE_PUSHES = {
    "-15 N for 1 s, no wall": ("Wait 4s with \\compliant-behaviour;", (Push(0.5, 1.0, (0.0, -15.0, 0.0)),), True),
    "push into a wall, then a pull": ("Wait 4s with \\compliant-behaviour \\y-wall>=-0.08;",
                                      (Push(0.5, 0.8, (0.0, -25.0, 0.0)), Push(1.3, 0.5, (0.0, 25.0, 0.0))), False),
    "200 N for 5 ms": ("Wait 3s with \\compliant-behaviour;", (Push(0.5, 0.005, (0.0, -200.0, 0.0)),), True),
    "-20 N released in 4 N steps": ("Wait 3s with \\compliant-behaviour;",
                                    tuple(Push(0.5 + 0.1 * i, 0.1, (0.0, -20.0 + 4.0 * i, 0.0)) for i in range(5)), True),
    "20 N downwards": ("Wait 3s with \\compliant-behaviour;", (Push(0.5, 0.8, (0.0, 0.0, -20.0)),), False),
}

#: The hand's let-go [s]: when a push ends, the axis controllers give back the deflection its last
#: force caused (a stiff hold deflects 1.3 mm under 25 N) within about 20 ms, and the force
#: estimate lags the push's end by the observer's 1/K_O = 17 ms.  After a slowly released push the
#: return is under way when the hand leaves, and that give-back adds to its acceleration then
#: (measured: 2.42 m/s² through the 20 ms filter at the release of the last 4 N, 1.99 after).
LET_GO_S = 0.04


@pytest.mark.parametrize("name", list(FREE_PUSHES))
def test_after_any_push_the_damper_stops_the_arm_and_the_return_keeps_the_acceleration_limit(name):
    """Once the admittance's push is over (the force estimate under 1 N for good; the observer
    lags a push's end by 1/K_O = 17 ms, a 200 N spike's estimate takes 40 ms to fall), the yield
    stops as the damper prescribes, within the distance v M/D it would coast at the yield speed v
    then (where the plan opposes the yield), and the return from where it stopped keeps the 2 m/s²
    default, a half filter window after the stop and after the hand's let-go (measured: 2.04,
    2.05, 0.97, 1.99 and 2.00 m/s²).  The code before kept the return's acceleration but not the
    stop: the free push, the spike and the stepped release coasted 31.7, 20.5 and 31.5 mm."""
    source, pushes, opposed = FREE_PUSHES[name]
    result, a = run_log(source, Scenario(pushes=pushes))
    assert result.status == "completed", result.reason
    t, p = a["t"], a["tcp_pos"]
    u = np.asarray(pushes[-1].force) / np.linalg.norm(pushes[-1].force)
    end = pushes[-1].start + pushes[-1].duration
    pushed = np.linalg.norm(a["f_ext_est"][:, :3], axis=1) >= 1.0
    over = t[pushed].max()  # the estimate's push is over (before the end: the last 4 N step, see LET_GO_S)
    assert over <= end + 0.06
    along = p @ u
    v = np.gradient(along, t)
    k = np.searchsorted(t, over)
    assert np.ptp(along) > 0.005  # it yielded
    stops = np.flatnonzero((t >= over) & (v <= 0.0))
    stop = stops[0] if len(stops) else k  # (a slowly released push: already returning)
    coast = COMPLIANCE_M / COMPLIANCE_D * max(v[k], 0.0)  # (a slowly released push: none)
    if opposed:
        assert along[k:].max() - along[k] <= 1.1 * coast + 1e-3, (along[k:].max() - along[k], coast)
    acc, ta = filtered_acceleration(t, p)
    since = max(t[stop] + 0.01, end + LET_GO_S)
    assert acc[ta >= since].max() <= 1.05 * DEFAULT_ACCEL, acc[ta >= since].max()
