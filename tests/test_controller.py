"""The reactive controller closed on the MuJoCo plant (whose friction the model does not know)."""

import numpy as np
import pytest

from conftest import run_source
from reactive_lang.control.constraints.wall import Wall, Walls
from reactive_lang.control.controller import Controller, Measurement, Status
from reactive_lang.control.plan import CartesianTarget, Plan, cartesian_limits
from reactive_lang.control.redundancy import null_space
from reactive_lang.robot.spec import default_spec

R_DOWN = default_spec().tool_down
from reactive_lang.sim.scenario import Scenario

STARTS = [
    (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785),
    (0.4, -0.3, 0.2, -2.0, 0.1, 1.8, 0.9),
    (-0.5, -0.6, 0.0, -2.2, 0.0, 1.6, 0.285),
]


@pytest.mark.parametrize("q0", STARTS)
@pytest.mark.parametrize("mode", ["position", "torque"])
def test_reaches_pose_and_tracks_the_plan(q0, mode):
    sc = Scenario(q0=q0, axis_mode=mode, friction_scale=1.3)
    session, result, summary = run_source("MoveTo pose(0.45, 0.15, 0.30, 180deg, 0, 20deg);", sc, camera=False)
    assert result.status == "completed", result.reason
    a = session.log.arrays()
    end = session.state.tcp_pos  # the state after the last cycle
    assert np.linalg.norm(end - [0.45, 0.15, 0.30]) <= 1e-3
    # unconstrained: the TCP follows the re-planned Ruckig reference (x_ref(k+1) vs x(k+1))
    err = np.linalg.norm(a["tcp_pos"][1:] - a["tcp_ref"][:-1], axis=1)
    assert np.max(err) <= 1e-3
    assert summary["max_joint_limit_violation"] == 0.0


def test_joint_position_velocity_and_torque_limits_are_never_exceeded(robot):
    lim = robot.limits
    # a fast joint move that ends 0.02 rad from joint 4's upper limit and joint 6's lower limit
    goal = [0.0, 0.3, 0.0, lim.q_max[3] - 0.02, 0.0, lim.q_min[5] + 0.02, 0.0]
    src = "MoveJ [" + ", ".join(f"{g:.4f}" for g in goal) + "];"
    session, result, summary = run_source(src, Scenario(friction_scale=1.5), camera=False)
    a = session.log.arrays()
    assert np.all(a["q"] <= lim.q_max) and np.all(a["q"] >= lim.q_min)
    assert np.all(np.abs(a["qd"]) <= lim.qd_max * (1 + 1e-9))
    assert np.all(np.abs(a["tau_applied"]) <= lim.tau_max + 1e-9)
    assert summary["max_joint_velocity_ratio"] > 0.3  # the move was not trivially slow


def test_wall_blocks_straight_path_arm_slides_and_stops():
    # the target behind the wall is known at run time (a constant one is refused before motion)
    session, result, summary = run_source(
        "MoveTo pose(0.45, -0.05, 0.30);\nMoveTo here + (0, -0.30, 0) with \\y-wall>=-0.15 \\timeout=8s;",
        camera=False)
    a = session.log.arrays()
    assert result.status == "failed" and result.statements[-1].status == "blocked"
    assert "not reachable" in result.reason
    assert np.min(a["tcp_pos"][:, 1]) >= -0.15 and np.min(a["elbow_pos"][:, 1]) >= -0.15
    end = a["tcp_pos"][-1]
    # slid along the wall to the closest reachable point: x, z reached, y at the wall
    assert abs(end[0] - 0.45) < 2e-3 and abs(end[2] - 0.30) < 2e-3 and -0.15 <= end[1] < -0.14
    # no oscillation at the wall: over the last half second the wall coordinate stays within half a
    # millimetre (no bouncing) and the TCP has stopped but for a slow creep of the free axes
    # (Ruckig's time synchronisation stretches them to the blocked one)
    last = a["tcp_pos"][-125:]
    assert np.ptp(last[:, 1]) < 5e-4
    assert np.linalg.norm(last[-1] - last[0]) / 0.5 < 5e-3


def test_target_outside_the_workspace_is_refused_before_motion():
    session, result, _ = run_source("MoveTo here + (1.2, 0, 0);", camera=False)  # known at run time
    assert result.status == "failed" and "out of reach" in result.reason
    assert session.log.rows == 0


def test_singular_target_slows_gracefully():
    """Straight up over the base: the arm stretches towards the elbow singularity."""
    session, result, summary = run_source("MoveTo pose(0.0, 0.0, 1.25) with \\timeout=6s;", camera=False)
    a = session.log.arrays()
    assert result.status == "failed"  # cannot be reached exactly, reported, no exception
    assert summary["max_joint_limit_violation"] == 0.0
    assert np.all(np.isfinite(a["u"]))
    assert np.max(np.abs(np.diff(a["qd"], axis=0))) / 0.004 <= 20.0 + 1e-6  # within acceleration capability


def test_conflicting_constraints_are_relaxed_by_priority_not_an_exception(robot):
    ctl = Controller(robot)
    q0 = default_spec().home.copy()
    snap = robot.snapshot(q0, np.zeros(7))
    # two walls on the elbow that cannot both hold: y >= 0.1 and y <= -0.1 (bypassing the compiler);
    # each asks for the elbow's return at the statement's speed, in opposite directions (on the
    # TCP, whose return the trajectory generator plans, they would only ask it not to go farther)
    walls = Walls([Wall("elbow", "y", ">=", 0.1), Wall("elbow", "y", "<=", -0.1)])
    plan = Plan(CartesianTarget(snap.frame("tcp").pos, R_DOWN), cartesian_limits(), constraints=(walls,))
    cmd = ctl.step(Measurement(snap, np.zeros(6)), plan)
    assert cmd.status == Status.UNRECOVERABLE and "relaxed" in cmd.reason and "wall_elbow" in cmd.reason
    assert cmd.relaxed and {r.row for r in cmd.relaxed} <= set(walls.names)
    assert all(r.slack > 0 and r.du > 0 for r in cmd.relaxed)
    assert np.all(np.abs(cmd.tau) <= robot.limits.tau_max)
    box = ctl.problem(Measurement(snap, np.zeros(6)), plan)
    assert np.all(cmd.u >= box.lb - 1e-9) and np.all(cmd.u <= box.ub + 1e-9)  # joint bounds stay hard


def test_elastic_rows_give_way_in_order_of_weight():
    from reactive_lang.control.qp import QpProblem, elastic
    from reactive_lang.control.solvers import get_solver

    # u in [-1, 1] (hard); rows: u0 >= 2 (w 1e4), u0 <= -0.5 (w 1), u1 <= 0.2 (hard)
    p = QpProblem.from_parts(np.eye(2) * 1e-3, np.zeros(2), np.full(2, -1.0), np.full(2, 1.0),
                             np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0]]), np.array([2.0, -np.inf, -np.inf]),
                             np.array([np.inf, -0.5, 0.2]), ("u0", "u1", "high", "low", "hard"))
    for name in ("daqp", "clarabel"):
        sub, soft = elastic(p, np.array([1e4, 1.0, 0.0]))
        assert list(soft) == [0, 1]
        sol = get_solver(name)(sub)
        u, slack = sol.u[:2], sol.u[2:]
        assert abs(u[0] - 1.0) < 1e-6  # as far towards the heavier row as the hard bound allows
        assert u[1] <= 0.2 + 1e-6 and slack[0] > 0.9 and abs(slack[1]) > 1.4


def test_infeasible_hard_limits_give_a_safe_stop_not_an_exception():
    from dataclasses import replace

    from reactive_lang.robot.model import RobotModel

    weak = RobotModel()
    weak.limits = replace(weak.limits, tau_max=weak.limits.tau_max * 0.01)  # cannot even hold gravity
    ctl = Controller(weak)
    snap = weak.snapshot(default_spec().home.copy(), np.zeros(7))
    plan = Plan(CartesianTarget(snap.frame("tcp").pos, R_DOWN), cartesian_limits())
    cmd = ctl.step(Measurement(snap, np.zeros(6)), plan)
    assert cmd.status == Status.SAFE_STOP and "QP failed" in cmd.reason
    assert np.all(np.abs(cmd.tau) <= weak.limits.tau_max)
    np.testing.assert_allclose(cmd.u, 0.0, atol=1e-12)  # at rest, the safe stop holds


def test_nan_measurement_gives_a_safe_stop(robot):
    ctl = Controller(robot)
    q = default_spec().home.copy()
    snap = robot.snapshot(q, np.zeros(7))
    bad = robot.snapshot(q, np.array([np.nan] + [0.0] * 6))
    plan = Plan(CartesianTarget(snap.frame("tcp").pos, R_DOWN), cartesian_limits())
    cmd = ctl.step(Measurement(bad, np.zeros(6)), plan)
    assert cmd.status == Status.INVALID_INPUT
    assert np.all(np.isfinite(cmd.q_next)) and np.all(np.isfinite(cmd.tau))


def test_stage2_preserves_task_acceleration_and_lowers_joint_velocity(robot):
    ctl = Controller(robot)
    rng = np.random.default_rng(0)
    q = default_spec().home.copy() + rng.normal(0, 0.1, 7)
    qd = rng.normal(0, 0.4, 7)
    snap = robot.snapshot(q, qd)
    f = snap.frame("tcp")
    plan = Plan(CartesianTarget(f.pos + [0.1, 0.1, -0.1], R_DOWN), cartesian_limits())
    meas = Measurement(snap, np.zeros(6))
    cmd = ctl.step(meas, plan)
    # stage 1 alone: the same cycle's problem, solved without stage 2
    prob = ctl.problem(meas, plan)
    u0 = ctl.stage1(prob).u
    np.testing.assert_allclose(f.jac @ cmd.u, f.jac @ u0, atol=1e-9)
    assert prob.violation(cmd.u) <= 1e-9
    assert np.linalg.norm(qd + 0.004 * cmd.u) < np.linalg.norm(qd + 0.004 * u0)
    assert null_space(f.jac).shape == (7, 1)


def test_null_space_fast_path_matches_svd_and_singular_case_falls_back(robot):
    rng = np.random.default_rng(3)
    for _ in range(200):
        q = rng.uniform(robot.limits.q_min, robot.limits.q_max)
        J = robot.snapshot(q, np.zeros(7)).frame("tcp").jac
        N = null_space(J)
        _, s, vt = np.linalg.svd(J)
        assert N.shape == (7, 1)
        np.testing.assert_allclose(J @ N, 0.0, atol=1e-12)
        assert abs(abs(N[:, 0] @ vt[-1]) - 1.0) < 1e-9  # the same direction as the SVD's
    # a rank-5 Jacobian (two equal rows): the cofactors vanish, the SVD finds two directions
    J = robot.snapshot(rng.uniform(robot.limits.q_min, robot.limits.q_max), np.zeros(7)).frame("tcp").jac.copy()
    J[5] = J[4]
    N = null_space(J)
    assert N.shape == (7, 2)
    np.testing.assert_allclose(J @ N, 0.0, atol=1e-12)
    np.testing.assert_allclose(N.T @ N, np.eye(2), atol=1e-12)


def test_orientation_coordinate_matches_pinocchio_log3(robot):
    """The task kernel's rotation vector against pin.log3, small to near-π errors."""
    import pinocchio as pin

    from reactive_lang.control.controller import cartesian_task

    rng = np.random.default_rng(5)
    snap = robot.snapshot(default_spec().home.copy(), rng.normal(0, 0.3, 7))
    R = snap.frame("tcp").rot
    for angle in [0.0, 1e-6, 1e-3, 0.5, 2.0, 2.9, 3.0, 3.1, np.pi - 1e-6]:
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        target = pin.exp3(-angle * axis) @ R  # R Rtrgᵀ = exp(angle·axis)
        task = cartesian_task(snap, np.zeros(6), target)
        np.testing.assert_allclose(task.x[3:], pin.log3(R @ target.T), atol=1e-9)
        np.testing.assert_allclose(task.xd, snap.frame("tcp").jac @ snap.qd, atol=1e-12)


def test_rotation_angle_matches_log3_norm():
    """The statement-completion angle (linalg.rotation_angle) is |log(a bᵀ)| from 0 to π."""
    import pinocchio as pin

    from reactive_lang.linalg import rotation_angle

    rng = np.random.default_rng(11)
    for angle in [0.0, 1e-9, 1e-4, 0.3, 1.5, 3.0, np.pi - 1e-7]:
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        b = pin.exp3(rng.normal(size=3))
        a = pin.exp3(angle * axis) @ b
        assert abs(rotation_angle(a, b) - angle) < 1e-9
        assert abs(rotation_angle(a, b) - np.linalg.norm(pin.log3(a @ b.T))) < 1e-6


def test_stage2_failure_is_a_typed_status_not_swallowed():
    """Issue 15 item 6: a failing stage-2 solve returns u⁰ with status FAILED and the reason,
    and a working one returns OK with J u = J u⁰."""
    from reactive_lang.control.qp import QpError, QpProblem
    from reactive_lang.control.redundancy import Stage2Status, resolve

    rng = np.random.default_rng(1)
    n = 7
    J = rng.normal(size=(5, n))  # a two-dimensional null space: the QP path
    u0 = rng.normal(size=n)
    problem = QpProblem.from_parts(np.eye(n), np.zeros(n), np.full(n, -50.0), np.full(n, 50.0), np.zeros((0, n)),
                                   np.zeros(0), np.zeros(0), tuple(f"u{i}" for i in range(n)))

    def failing(sub):
        raise QpError("synthetic failure", sub, "test")

    res = resolve(problem, u0, J, np.zeros(n), np.ones(n), 0.004, failing)
    assert res.status == Stage2Status.FAILED and "synthetic failure" in res.reason
    np.testing.assert_array_equal(res.u, u0)
    from reactive_lang.control.solvers import get_solver
    ok = resolve(problem, u0, J, rng.normal(size=n), np.ones(n), 0.004, get_solver("daqp"))
    assert ok.status == Stage2Status.OK and ok.reason == ""
    np.testing.assert_allclose(J @ ok.u, J @ u0, atol=1e-9)
    assert not np.allclose(ok.u, u0)  # it did use the null space


def test_a_six_dof_arm_has_no_null_space_and_skips_stage_2(robot):
    """Issue 18: on the UR5 (6 joints, a 6-D Cartesian task) stage 2 is skipped with a typed status
    and the command is stage 1's; on the default 7-DOF arm stage 2 runs (OK) on the same kind of plan."""
    from reactive_lang.control.redundancy import Stage2Status
    from reactive_lang.robot.model import RobotModel
    from reactive_lang.robot.profile import load_robot

    spec = load_robot("ur5")
    for model, expected in ((RobotModel(spec), Stage2Status.NO_NULL_SPACE), (robot, Stage2Status.OK)):
        ctl = Controller(model)
        q = np.asarray(model.spec.home, float)
        qd = np.full(model.nq, 0.05)
        snap = model.snapshot(q, qd, model.spec.arm_frames)
        tcp = snap.frame(model.spec.tcp)
        plan = Plan(CartesianTarget(tcp.pos + [0.05, 0.02, -0.03], tcp.rot.copy()), cartesian_limits())
        meas = Measurement(snap, np.zeros(6))
        cmd = ctl.step(meas, plan)
        assert cmd.status == Status.OK, cmd.reason
        assert cmd.stage2 == expected and "stage 2" not in cmd.reason
        if expected == Stage2Status.NO_NULL_SPACE:
            assert model.nq == 6
            # stage 1's solution unchanged: the command's u solves the stage-1 QP of this cycle
            from reactive_lang.control.solvers import get_solver
            u0 = get_solver("daqp")(ctl.problem(meas, plan)).u
            np.testing.assert_allclose(cmd.u, u0, atol=1e-9)
