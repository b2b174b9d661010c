"""How a statement that ends early stops the arm (a timeout, a contact), checked from the log:
it brakes to rest where the stop ends and then stays there (found by a user trial)."""

import numpy as np
import pytest

from conftest import run_source
from reactive_lang.control.plan import DEFAULT_ACCEL, DEFAULT_JERK
from reactive_lang.sim.scenario import Push, Scenario


def turned_deg(q1: np.ndarray, q2: np.ndarray) -> float:
    """Angle between two unit quaternions [deg]."""
    return float(np.degrees(2 * np.arccos(min(1.0, abs(float(q1 @ q2))))))


def test_a_timed_out_joint_move_brakes_in_joint_space_and_stays_at_rest():
    """Before, the brake held the TCP pose of the timeout instant: the arm came to rest, then the
    tool turned back ~40° at up to 1.1 rad/s in the joints."""
    session, result, summary = run_source("MoveJ [0.6, -0.3, 0.4, -1.6, 0.3, 2.0, 0.2];\n"
                                          "MoveJ [0, -0.785, 0, -2.356, 0, 1.571, 0.785] with \\timeout=300ms;",
                                          camera=False)
    assert [s["status"] for s in summary["statements"]] == ["completed", "timeout"]
    a = session.log.arrays()
    rows = np.flatnonzero(a["statement"] == 1)
    t, qd, quat = a["t"][rows], a["qd"][rows], a["tcp_quat"][rows]
    timeout = t[0] + 0.3
    assert np.abs(qd[np.searchsorted(t, timeout)]).max() > 0.5  # it was moving fast at the timeout
    rest = np.flatnonzero((t > timeout) & (np.abs(qd).max(axis=1) < 0.03))
    assert len(rest), "never came to rest"
    first = rest[0]
    assert np.abs(qd[first:]).max() < 0.03  # and stayed at rest
    assert turned_deg(quat[first], quat[-1]) < 1.0
    assert t[-1] - timeout < 1.0  # the brake itself is short (it took 1.66 s with the turn back)


def test_a_timed_out_cartesian_move_does_not_turn_the_tool_back():
    session, result, summary = run_source("MoveTo pose(0.40, 0.20, 0.35, 180deg, 0, 90deg) with \\timeout=250ms;",
                                          camera=False)
    assert summary["statements"][0]["status"] == "timeout"
    a = session.log.arrays()
    t, qd, quat = a["t"], a["qd"], a["tcp_quat"]
    rest = np.flatnonzero((t > 0.25) & (np.abs(qd).max(axis=1) < 0.03))
    assert len(rest) and np.abs(qd[rest[0]:]).max() < 0.03
    assert turned_deg(quat[rest[0]], quat[-1]) < 1.0


def test_a_guarded_move_that_ends_the_program_on_contact_leaves_the_arm_at_rest():
    """Before, the run completed with the arm still moving at 0.29 m/s (0.88 rad/s in the joints)."""
    push = Push(start=1.5, duration=3.0, force=(0.0, 0.0, 15.0))
    session, result, summary = run_source("MoveTo pose(0.45, 0.0, 0.35);\n"
                                          "MoveTo here - (0, 0, 0.3) with \\until force>8N \\speed<=0.3;",
                                          Scenario(pushes=(push,)), camera=False)
    assert result.status == "completed", result.reason
    assert summary["statements"][1]["status"] == "completed"
    contact = [e for e in summary["events"] if e["kind"] == "contact"]
    assert len(contact) == 1
    a = session.log.arrays()
    speed = np.linalg.norm(np.gradient(a["tcp_pos"], a["t"], axis=0), axis=1)
    at_contact = np.searchsorted(a["t"], contact[0]["t"])
    assert speed[at_contact] > 0.1  # it was moving when it touched
    assert np.abs(a["qd"][-1]).max() < 1e-2 and speed[-1] < 1e-2
    # it stopped within one braking distance at the statement's limits (a stop from zero
    # acceleration: v²/2a + v·a/2j), plus 2 mm of tracking
    v = speed[at_contact]
    travel = np.linalg.norm(a["tcp_pos"][-1] - a["tcp_pos"][at_contact])
    assert travel < v * v / (2 * DEFAULT_ACCEL) + v * DEFAULT_ACCEL / (2 * DEFAULT_JERK) + 2e-3, (travel, v)


def test_stopping_distance_is_the_jerk_limited_stop_and_never_behind():
    from reactive_lang.control.otg import stopping_distance

    a_max, j_max = 2.0, 20.0
    # from zero acceleration at or above v = a²/j the stop is v²/2a + v·a/2j exactly
    for v in (0.2, 0.3, 0.5):
        d = stopping_distance(np.array([v, -v]), np.zeros(2), a_max, j_max)
        closed = v * v / (2 * a_max) + v * a_max / (2 * j_max)
        assert d == pytest.approx([closed, -closed], rel=1e-9)
    # still accelerating: farther (0.177 m at 0.5 m/s and 2 m/s², against 0.0875 m)
    assert stopping_distance(np.array([0.5]), np.array([2.0]), a_max, j_max)[0] == pytest.approx(0.17667, rel=1e-4)
    # an acceleration beyond the limit is taken at the limit: the reference cannot start from more
    assert stopping_distance(np.array([0.5]), np.array([4.0]), a_max, j_max)[0] == pytest.approx(
        stopping_distance(np.array([0.5]), np.array([2.0]), a_max, j_max)[0])
    # braking hard at low speed would come back past the start: the stop ends where it is
    assert stopping_distance(np.array([0.02, -0.02]), np.array([-2.0, 2.0]), a_max, j_max) == pytest.approx([0, 0])
    assert stopping_distance(np.zeros(1), np.array([2.0]), a_max, j_max)[0] == 0.0


def test_brake_plans_aim_ahead_of_the_motion_and_within_the_joint_limits():
    from reactive_lang.control.plan import JointTarget, Plan, cartesian_limits, joint_motion_limits
    from reactive_lang.control.plan import CartesianTarget
    from reactive_lang.lang.lower import brake_plan
    from reactive_lang.robot.spec import default_spec

    spec = default_spec()
    lim = spec.limits
    rot = spec.tool_down
    cart = Plan(CartesianTarget(np.array([0.5, 0.0, 0.3]), rot), cartesian_limits())
    pos, q = np.array([0.4, 0.0, 0.3]), np.array(spec.home)
    for speed, acc in ((0.02, -2.0), (0.5, 4.0), (0.3, 0.0)):
        twist = np.array([speed, 0, 0, 0, 0, 0.0])
        b = brake_plan(cart, pos, rot, twist, q, np.zeros(7), np.array([acc, 0, 0, 0, 0, 0.0]))
        ahead = b.target.pos[0] - pos[0]
        assert 0.0 <= ahead <= 0.18, (speed, acc, ahead)  # never behind, never a move (<= 0.177 m)
    joint = Plan(JointTarget(np.array(spec.home)), joint_motion_limits(lim.qd_max, lim.qdd_max))
    q_edge = np.array(spec.home)
    q_edge[3] = lim.q_max[3] - 1e-3
    qd = np.zeros(7)
    qd[3] = 1.0
    b = brake_plan(joint, pos, rot, np.zeros(6), q_edge, qd, np.zeros(7), (lim.q_min, lim.q_max))
    assert b.target.q[3] == lim.q_max[3] and b.target.q[0] == q_edge[0]
