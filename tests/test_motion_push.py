"""Issue 16 item 4 for pushes / issue 17: an arm pushed across a declared wall returns to the
allowed side under the statement's speed limit, without lunging past its hold pose, and is at rest
at the end.  Checked from the log (tcp_pos, t), not from the controller's belief.

Two causes made the return too fast, both fixed: the wall's return floor added the statement's
speed along its normal to the generator's path (``wall._wall_rows`` now counts the speed the frame
has along the wall), and the straight-line generator was re-planned from a start acceleration it
could not take back before the speed limit, so that it overshot the speed by a²/2j
(``otg._to_path_frame`` now caps that acceleration; the speed is a promise, the jerk is not).  The
returns peaked at 0.79 and 1.06 m/s; now at 0.501 m/s.  Not yet met (strict xfail): the 80 N push
turns the tool by 180° and brings joints 5 and 7 to their limits; while the orientation comes back
at 1 rad/s the arm reconfigures (joint 1 from 0 to −2.9 rad) and it still moves 1 s after the
Wait.  The position no longer overshoots the hold pose (−5 mm: it stops short of it)."""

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
    ("Wait 3s with \\y-wall>=-0.05;", PUSH),
    ("always \\y-wall>=-0.06; Wait 1.5s;", Push(start=0.2, duration=0.5, force=(0.0, -100.0, 0.0))),  # test_faults'
])
def test_a_hold_pushed_across_a_wall_returns_within_the_statements_speed(source, push):
    _, a = run_log(source, Scenario(pushes=(push,)))
    assert a["tcp_pos"][:, 1].min() < -0.3  # it really was carried far across the wall
    peak, _, _ = release_metrics(a, push, a["tcp_pos"][0])
    assert peak <= 1.05 * DEFAULT_SPEED, peak


@pytest.mark.xfail(strict=True, reason="issue 16 item 4 / 17: an 80 N push turns the tool by 180 deg; while the "
                                       "orientation comes back through the joint limits the arm still moves 1 s "
                                       "after the Wait")
def test_a_hold_pushed_across_a_wall_ends_at_rest_at_its_pose_without_overshoot():
    result, a = run_log("Wait 3s with \\y-wall>=-0.05;", Scenario(pushes=(PUSH,)))
    _, overshoot, final = release_metrics(a, PUSH, a["tcp_pos"][0])
    assert overshoot <= 3e-3, overshoot
    assert final <= 1e-2 and result.statements[-1].status == "completed", result.reason


def test_a_frame_beyond_its_wall_always_comes_back_however_fast_it_moves_along_it():
    """The return floor counts the speed along the wall, but never drops to nothing: a point 30 cm
    beyond ``y >= 0`` moving along the wall at 0.6 m/s (above the 0.5 m/s limit, as an elbow may)
    is still required to come back, and one moving along it at 0.3 m/s comes back at 0.4 m/s."""
    from reactive_lang.control.constraints import RowContext
    from reactive_lang.control.constraints.wall import RETURN_MIN_SHARE, Wall, Walls
    from reactive_lang.control.qp import Block

    class Snap:  # a point whose Jacobian is the identity
        frame_names = ("p",)

        def __init__(self, p, v):
            self.pos, self.qd = np.array([p], float), np.array(v, float)
            self.rot = np.eye(3)[None, :, :]  # (frames, 3, 3), as a Snapshot's
            self.jac = np.concatenate([np.eye(3), np.zeros((3, 3))])[None, :, :]
            self.jdot_qdot = np.zeros((1, 6))

        def index(self, name):
            return 0

    T = 0.004
    walls = Walls([Wall("p", "y", ">=", 0.0, period=T)])
    for along, back in ((0.6, RETURN_MIN_SHARE * 0.5), (0.3, 0.4)):
        block = Block(np.zeros((1, 3)), np.zeros(1), np.zeros(1))
        coming = back - 1e-3  # coming back 1 mm/s slower than the return speed
        walls.fill(RowContext(Snap([0.4, -0.3, 0.3], [along, coming, 0.0]), T, np.zeros(3), nominal=True,
                              return_speed=0.5), block)
        # the row asks ÿ >= lo: the 1 mm/s still missing, within one period
        assert block.lo[0] == pytest.approx(1e-3 / T, rel=1e-6), (along, block.lo[0])
