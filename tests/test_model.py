"""Pinocchio (controller model) against MuJoCo (plant) on the same MJCF, and J̇q̇ against FD."""

from reactive_lang.mjgl import mujoco
import numpy as np
import pytest

from reactive_lang.paths import ARM_XML, SCENE_XML
from reactive_lang.robot.model import DEFAULT_FRAMES

TOL = 1e-9


@pytest.fixture(scope="module")
def mj():
    m = mujoco.MjModel.from_xml_path(str(SCENE_XML))
    return m, fingers_at_opening(m, mujoco.MjData(m))


def fingers_at_opening(m, d):
    """The plant's fingers where the controller's model locks them (``RobotSpec.gripper``)."""
    from reactive_lang.robot.spec import default_spec

    g = default_spec().gripper
    for name, value in zip(g.joints, g.opening):
        d.qpos[m.joint(name).qposadr[0]] = value
    return d


def random_states(robot, n=25, seed=0):
    rng = np.random.default_rng(seed)
    lim = robot.limits
    for _ in range(n):
        yield rng.uniform(lim.q_min, lim.q_max), rng.uniform(-lim.qd_max, lim.qd_max)


def mj_frame(m, d, name):
    """(pos, rot, jacp, jacr) of a site or camera in MuJoCo."""
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    try:
        sid = m.site(name).id
        mujoco.mj_jacSite(m, d, jp, jr, sid)
        return d.site_xpos[sid], d.site_xmat[sid].reshape(3, 3), jp, jr
    except KeyError:
        cid = m.camera(name).id
        pos = d.cam_xpos[cid]
        mujoco.mj_jac(m, d, jp, jr, pos, m.cam_bodyid[cid])
        return pos, d.cam_xmat[cid].reshape(3, 3), jp, jr


def test_arm_contract(robot):
    assert robot.joint_names == tuple(f"joint{i}" for i in range(1, 8))
    m = mujoco.MjModel.from_xml_path(str(ARM_XML))
    assert m.site("tcp") and m.site("elbow") and m.camera("eye")
    lim = robot.limits
    np.testing.assert_allclose(lim.qd_max, [2.175] * 4 + [2.61] * 3)
    np.testing.assert_allclose(lim.tau_max, [87] * 4 + [12] * 3)
    assert np.all(lim.q_min < lim.q_max)


def test_frames_and_jacobians_match_mujoco(robot, mj):
    m, d = mj
    for q, qd in random_states(robot):
        d.qpos[:7], d.qvel[:7] = q, qd
        mujoco.mj_forward(m, d)
        snap = robot.snapshot(q, qd)
        for name in DEFAULT_FRAMES:
            pos, rot, jp, jr = mj_frame(m, d, name)
            fs = snap.frame(name)
            np.testing.assert_allclose(fs.pos, pos, atol=TOL)
            np.testing.assert_allclose(fs.rot, rot, atol=TOL)
            np.testing.assert_allclose(fs.jac[:3], jp[:, :7], atol=TOL)
            np.testing.assert_allclose(fs.jac[3:], jr[:, :7], atol=TOL)


def test_frame_jacobians_are_pinocchios_to_the_bit(robot):
    """The snapshot's frame Jacobians, made from the joints' (``model._finish``), are those of
    pinocchio's ``getFrameJacobian`` exactly, for every link and frame the obstacle rows carry."""
    import pinocchio as pin

    frames = DEFAULT_FRAMES + tuple(f"link{i}" for i in range(8)) + ("hand", "finger_left", "finger_right")
    m, d = robot.model, robot.data
    for q, qd in random_states(robot, n=10, seed=3):
        snap = robot.snapshot(q, qd, frames)
        for k, name in enumerate(frames):
            ref = pin.getFrameJacobian(m, d, robot.frame_id(name), pin.LOCAL_WORLD_ALIGNED)
            assert np.array_equal(snap.jac[k], ref), name


def test_mass_matrix_and_bias_match_mujoco(robot, mj):
    m, d = mj
    for q, qd in random_states(robot, seed=1):
        d.qpos[:7], d.qvel[:7] = q, qd
        mujoco.mj_forward(m, d)
        full = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, full)
        snap = robot.snapshot(q, qd)
        np.testing.assert_allclose(snap.mass, full[:7, :7], atol=TOL)
        np.testing.assert_allclose(snap.bias, d.qfrc_bias[:7], atol=TOL)


def test_rnea_matches_mj_inverse(robot, mj):
    m0, _ = mj
    m = mujoco.MjModel.from_xml_path(str(SCENE_XML))
    m.dof_damping[:] = 0.0  # mj_inverse includes passive forces; pinocchio's RNEA has none
    m.dof_frictionloss[:] = 0.0
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT  # random states reach under the table
    d = fingers_at_opening(m, mujoco.MjData(m))
    rng = np.random.default_rng(2)
    for q, qd in random_states(robot, seed=2):
        qdd = rng.normal(0, 3, 7)
        d.qpos[:7], d.qvel[:7], d.qacc[:7] = q, qd, qdd
        mujoco.mj_inverse(m, d)
        np.testing.assert_allclose(robot.inverse_dynamics(q, qd, qdd), d.qfrc_inverse[:7], atol=TOL)


def test_jdot_qdot_against_finite_differences(robot):
    """J̇q̇ = d/dt (J(q(t)) q̇) along q(t) = q + t q̇; central differences, h = 1e-6."""
    h = 1e-6
    for q, qd in random_states(robot, n=10, seed=3):
        snap = robot.snapshot(q, qd)
        plus = robot.snapshot(q + h * qd, qd)
        minus = robot.snapshot(q - h * qd, qd)
        for name in DEFAULT_FRAMES:
            fd = (plus.frame(name).jac @ qd - minus.frame(name).jac @ qd) / (2 * h)
            # central differences: truncation O(h^2 |q̇|^3) ~ 1e-11, round-off ~ 1e-16 / h = 1e-10
            np.testing.assert_allclose(snap.frame(name).jdot_qdot, fd, atol=2e-7)


def test_friction_band_covers_the_plants_friction_up_to_30_percent_above_nominal(robot):
    """Eq. (28)'s band is what the torque bounds rely on: the plant's friction (MuJoCo's joint
    damping and dry friction in arm.xml, scaled as the scenarios do) must lie inside it at every
    speed up to the velocity limits, for friction_scale in [0.8, 1.3] (the shipped scenarios use
    1.3).  The band does not cover arbitrary scales: at 1.6 it fails (checked too)."""
    from reactive_lang.mjgl import mujoco

    plant = mujoco.MjModel.from_xml_path(str(robot.spec.model_path))
    qd = np.linspace(-1.0, 1.0, 401)[:, None] * robot.limits.qd_max
    _, lo, hi = robot.friction_model.bounds(qd)

    def inside(scale):
        tau = scale * (plant.dof_damping[:7] * qd + plant.dof_frictionloss[:7] * np.sign(qd))  # the arm's joints
        return bool(np.all((tau >= lo) & (tau <= hi)))

    assert all(inside(s) for s in (0.8, 1.0, 1.15, 1.3))
    assert not inside(1.6)


def test_inverse_kinematics_reaches_the_pose_within_the_limits(robot):
    """The recovery's IK: from the start posture to poses reached by random configurations."""
    import pinocchio as pin

    rng = np.random.default_rng(3)
    seed = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    solved = 0
    for _ in range(10):
        q_true = seed + rng.normal(0, 0.3, 7)
        pos, rot = robot.frame_pose(q_true, "tcp")
        q = robot.inverse_kinematics(pos, rot, seed)
        if q is None:
            continue
        solved += 1
        p2, r2 = robot.frame_pose(q, "tcp")
        assert np.linalg.norm(p2 - pos) < 1e-4 and np.linalg.norm(pin.log3(r2 @ rot.T)) < 1e-3
        assert np.all(q >= robot.limits.q_min + 0.05 - 1e-12) and np.all(q <= robot.limits.q_max - 0.05 + 1e-12)
    assert solved >= 8
    assert robot.inverse_kinematics(np.array([2.0, 0.0, 0.3]), np.eye(3), seed) is None  # out of reach
