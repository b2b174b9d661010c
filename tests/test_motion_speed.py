"""Issue 16 item 1: \\speed and \\accel bound the norm of the TCP's velocity and acceleration, in
the reference and in the measured motion; the plan side of the orientation and MoveJ speeds."""

import numpy as np
import pytest

from reactive_lang.control.otg import TrajectoryGenerator
from reactive_lang.control.plan import DEFAULT_ANG_SPEED, DEFAULT_SPEED, cartesian_limits, joint_motion_limits
from test_motion_helpers import START, accelerations, run_log, speeds

DIAGONAL = "MoveTo pose(0.60, 0.20, 0.20){mods};\n"  # 0.35 m, all three axes


@pytest.mark.parametrize("speed", [0.2, None])
def test_diagonal_move_runs_at_the_speed_limit_as_a_norm(speed):
    mods = f" with \\speed<={speed}" if speed else ""
    limit = speed or DEFAULT_SPEED
    result, a = run_log(START + DIAGONAL.format(mods=mods))
    assert result.status == "completed", result.reason
    measured, ref = speeds(a, 1).max(), speeds(a, 1, "tcp_ref").max()
    assert ref <= limit * 1.005  # the reference: the norm, not each axis (per axis: 0.35 at 0.2)
    assert measured <= limit * 1.02  # the arm: within its tracking error
    assert measured >= limit * 0.97  # and it does run at the limit


def test_acceleration_limit_is_a_norm():
    result, a = run_log(START + DIAGONAL.format(mods=" with \\accel<=1"))
    assert result.status == "completed", result.reason
    ref = accelerations(a, 1, "tcp_ref")
    assert np.percentile(ref, 99.5) <= 1.0 * 1.02
    assert np.percentile(accelerations(a, 1), 99.5) <= 1.0 * 1.05  # measured, tracking error
    assert np.percentile(ref, 99.5) >= 0.95


def test_orientation_speed_is_bounded_by_its_norm_in_the_plan():
    """A pure rotation about a diagonal axis, planned from rest: |ω| of the reference stays within
    ang_speed, and reaches it."""
    lim = cartesian_limits(ang_speed=0.5)
    assert np.allclose(lim.v_max[3:], 0.5) and DEFAULT_ANG_SPEED == cartesian_limits().v_max[3]
    otg = TrajectoryGenerator(6, 0.004)
    x = np.array([0.0, 0.0, 0.0, 0.6, -0.6, 0.6])  # rotation vector from the target [rad]
    v, acc = np.zeros(6), np.zeros(6)
    target = np.zeros(6)
    peak = 0.0
    for _ in range(2000):
        ref = otg.plan(x, v, acc, target, lim)
        assert ref.ok
        x, v, acc = ref.pos, ref.vel, ref.acc
        peak = max(peak, float(np.linalg.norm(v[3:])))
        assert np.linalg.norm(acc[3:]) <= lim.a_max[3] * (1 + 1e-6)
    assert 0.5 * 0.99 <= peak <= 0.5 * (1 + 1e-6)
    assert np.allclose(x, 0.0, atol=1e-6) and np.allclose(x[:3], 0.0)


def test_joint_speed_override_scales_the_joint_limits(robot):
    lim = robot.limits
    slow = joint_motion_limits(lim.qd_max, lim.qdd_max, fraction=0.2)
    assert np.allclose(slow.v_max, 0.2 * lim.qd_max) and np.allclose(slow.a_max, 0.2 * lim.qdd_max)
    own = joint_motion_limits(lim.qd_max, lim.qdd_max, fraction=0.2, accel_fraction=0.8)
    assert np.allclose(own.a_max, 0.8 * lim.qdd_max)
    for bad in (0.0, -0.1, 1.5, float("nan")):
        with pytest.raises(ValueError):
            joint_motion_limits(lim.qd_max, lim.qdd_max, fraction=bad)
    with pytest.raises(ValueError):
        cartesian_limits(speed=0.0)
