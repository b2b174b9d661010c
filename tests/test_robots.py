"""Robot profiles: the built-in robots, a user's own MJCF arm, the engine check and the errors."""

import json
import math
from pathlib import Path

from reactive_lang.mjgl import mujoco
import numpy as np
import pytest

from reactive_lang.robot.loader import TOLERANCES, build_pinocchio, check_engines
from reactive_lang.robot.model import RobotModel
from reactive_lang.robot.profile import PROFILES, builtin_names, load_profile, load_robot
from reactive_lang.robot.spec import ELBOW, EYE, TCP, RobotError, default_spec
from reactive_lang.sim.scenario import Scenario
from reactive_lang.sim.world import World

BUILTINS = ("panda", "ur5", "xarm7")
HERE = Path(__file__).resolve().parent


def _jaco_xml() -> Path:
    dm_control = pytest.importorskip("dm_control")
    return Path(dm_control.__file__).parent / "third_party" / "kinova" / "jaco_arm.xml"


def _profile(tmp_path, text: str, name: str = "robot.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def jaco_profile(tmp_path_factory):
    """tests/robots/jaco.toml pointed at dm_control's installed Jaco (a published MJCF arm)."""
    text = (HERE / "robots" / "jaco.toml").read_text().replace('model = "jaco_arm.xml"', f'model = "{_jaco_xml()}"')
    return _profile(tmp_path_factory.mktemp("jaco"), text, "jaco.toml")


def test_builtin_names():
    names = builtin_names()
    assert names[0] == default_spec().name
    assert set(BUILTINS) <= set(names)
    assert load_robot(None) is default_spec() and load_robot("rlang-arm") is default_spec()


@pytest.mark.parametrize("name", BUILTINS)
def test_builtin_loads_with_uniform_frames(name):
    spec = load_robot(name)
    assert spec.name == name and spec.camera is not None
    mj = spec.mujoco_model()
    fingers = len(spec.gripper.joints) if spec.gripper is not None and spec.gripper.actuated else 0
    assert mj.nq == mj.nv == spec.nq + fingers  # the plant's fingers: not part of the arm's state
    assert mj.site(TCP) and mj.site(ELBOW) and mj.camera(EYE)
    assert spec.tcp == TCP and spec.elbow == ELBOW and spec.camera.name == EYE
    robot = RobotModel(spec)
    assert robot.nq == spec.nq and robot.joint_names == spec.joint_names
    for frame in spec.frames:
        robot.frame_id(frame)
    lim = spec.limits
    assert all(a.shape == (spec.nq,) for a in (lim.q_min, lim.q_max, lim.qd_max, lim.qdd_max, lim.tau_max))
    assert np.all(lim.q_min < spec.home) and np.all(spec.home < lim.q_max)
    # the package's files are read where pip installed them, not from a copy in the repository
    assert "site-packages" in str(spec.model_path) or "dist-packages" in str(spec.model_path)


@pytest.mark.parametrize("name", BUILTINS)
def test_home_holds_the_tool_down_above_the_table(name):
    spec = load_robot(name)
    pos, rot = RobotModel(spec).frame_pose(spec.home, spec.tcp)
    np.testing.assert_allclose(rot, spec.tool_down, atol=2e-3)
    assert 0.2 < pos[2] < 0.6 and 0.2 < pos[0] < 0.6
    # the paper's object (0.5, 0, 0.05) is within reach and the camera looks at it from home
    assert spec.reach_error(np.array([0.5, 0.0, 0.05])) is None
    eye, eye_rot = RobotModel(spec).frame_pose(spec.home, EYE)
    to_ball = np.array([0.5, 0.0, 0.05]) - eye
    cos = float(-eye_rot[:, 2] @ to_ball / np.linalg.norm(to_ball))
    assert cos > math.cos(math.radians(spec.camera.fovy_deg / 2))


@pytest.mark.parametrize("name", BUILTINS)
def test_pinocchio_agrees_with_mujoco(name):
    spec = load_robot(name)
    check = spec.model_check
    assert check.configs >= 4 and check.frames >= spec.nq + 3
    assert check.mass <= TOLERANCES["mass"] and check.pos_m <= TOLERANCES["pos_m"]
    # independently of the check: the snapshot's frames against MuJoCo at a random state
    robot, mj = RobotModel(spec), spec.mujoco_model()
    d = mujoco.MjData(mj)
    rng = np.random.default_rng(7)
    q = rng.uniform(np.maximum(spec.limits.q_min, -3), np.minimum(spec.limits.q_max, 3))
    n = spec.nq
    qd = rng.uniform(-1, 1, n)
    d.qpos[:n], d.qvel[:n] = q, qd
    g = spec.gripper  # an actuated gripper's fingers (MuJoCo's joints after the arm's) at the opening
    for joint, value in zip(g.joints, g.opening) if g is not None and g.actuated else ():
        d.qpos[mj.joint(joint).qposadr[0]] = value
    mujoco.mj_forward(mj, d)
    snap = robot.snapshot(q, qd, spec.frames)
    np.testing.assert_allclose(snap.frame(TCP).pos, d.site_xpos[mj.site(TCP).id], atol=1e-9)
    np.testing.assert_allclose(snap.frame(ELBOW).pos, d.site_xpos[mj.site(ELBOW).id], atol=1e-9)
    np.testing.assert_allclose(snap.frame(EYE).rot, d.cam_xmat[mj.camera(EYE).id].reshape(3, 3), atol=1e-9)
    full = np.zeros((mj.nv, mj.nv))
    mujoco.mj_fullM(mj, d, full)
    np.testing.assert_allclose(snap.mass, full[:n, :n], atol=1e-9)
    np.testing.assert_allclose(snap.bias, d.qfrc_bias[:n], atol=1e-8)
    jp, jr = np.zeros((3, mj.nv)), np.zeros((3, mj.nv))
    mujoco.mj_jacSite(mj, d, jp, jr, mj.site(TCP).id)
    np.testing.assert_allclose(snap.frame(TCP).jac, np.vstack([jp, jr])[:, :n], atol=1e-9)


def test_check_refuses_disagreeing_engines():
    spec = load_robot("xarm7")
    model = build_pinocchio(spec)
    model.armature[2] += 0.3  # pinocchio thinks joint 3 has a heavier rotor than MuJoCo does
    with pytest.raises(RobotError, match="armature by 0.3"):
        check_engines(spec, model)
    model = build_pinocchio(spec)
    inertia = model.inertias[4]  # link 4 1 % heavier in pinocchio than in MuJoCo
    model.inertias[4] = type(inertia)(inertia.mass * 1.01, inertia.lever, inertia.inertia)
    with pytest.raises(RobotError, match=r"mass matrix B\(q\) by"):
        check_engines(spec, model)


@pytest.mark.parametrize("name", BUILTINS)
def test_plant_holds_still_at_home(name):
    """1 s under gravity with the position-mode PD and the model's gravity as feed-forward, from
    home and from 0.02 rad off it: the TCP drifts < 1 mm, and the PD pulls the offset back to
    within the plant's dry-friction deadband (frictionloss / kp per joint) and comes to rest."""
    spec = load_robot(name)
    robot = RobotModel(spec)
    world = World(Scenario(q0=tuple(spec.home)), spec)
    fingers = len(spec.gripper.joints) if spec.gripper is not None and spec.gripper.actuated else 0
    assert world.model.nu == world.model.nq == spec.nq + fingers  # a motor per joint, a servo per finger
    np.testing.assert_allclose(world.tau_max, spec.limits.tau_max)
    state = world.state()
    start = state.tcp_pos.copy()
    zero = np.zeros(spec.nq)
    drift = 0.0
    for _ in range(250):
        snap = robot.snapshot(state.q, state.qd, spec.frames)
        state = world.step(spec.home, zero, zero, snap.bias, "position")
        drift = max(drift, float(np.linalg.norm(state.tcp_pos - start)))
    assert drift < 1e-3
    np.testing.assert_allclose(state.tcp_pos, robot.frame_pose(state.q, TCP)[0], atol=1e-9)
    world.reset(spec.home + 0.02)
    state = world.state()
    for _ in range(250):
        snap = robot.snapshot(state.q, state.qd, spec.frames)
        state = world.step(spec.home, zero, zero, snap.bias, "position")
    deadband = world.model.dof_frictionloss[: spec.nq] / world.kp
    assert np.all(np.abs(state.q - spec.home) < deadband + 1e-3) and np.abs(state.qd).max() < 1e-2
    world.close()


def test_ur5_is_six_dof_and_shapes_follow():
    spec = load_robot("ur5")
    assert spec.nq == 6 and spec.home.shape == (6,)
    robot = RobotModel(spec)
    snap = robot.snapshot(spec.home, np.zeros(6), spec.frames)
    assert snap.mass.shape == (6, 6) and snap.bias.shape == (6,) and snap.jac.shape == (len(spec.frames), 6, 6)
    world = World(Scenario(q0=tuple(spec.home)), spec)
    state = world.state()
    assert state.q.shape == (6,) and state.tau_applied.shape == (6,)
    state = world.step(spec.home, np.zeros(6), np.zeros(6), snap.bias)
    assert state.q.shape == (6,)


def test_plant_scene_parts_and_sensor():
    spec = load_robot("panda")
    world = World(Scenario(q0=tuple(spec.home), ball_pos=(0.45, 0.05, 0.03)), spec)
    m = world.model
    for name in ("ball", "floor"):
        assert m.geom(name)
    assert m.light("sun") and m.camera("scene") and m.sensor("ft_force") and m.sensor("ft_torque")
    np.testing.assert_allclose(world.state().ball_pos, [0.45, 0.05, 0.03])
    # held at rest, the sensor reading less the hand's (and fingers') weight is no external wrench
    robot, state, zero = RobotModel(spec), world.state(), np.zeros(spec.nq)
    for _ in range(50):
        state = world.step(spec.home, zero, zero, robot.snapshot(state.q, state.qd, spec.frames).bias, "position")
    np.testing.assert_allclose(world.sensor_wrench(), 0.0, atol=1e-6)
    # the camera sees the ball from home (the fingers are held open, welded to the hand)
    assert not world.state().ball_occluded


def test_jaco_user_mjcf_profile(jaco_profile):
    """dm_control's Kinova Jaco (a published MJCF arm with mesh inertia and no actuators),
    described only by a profile: both engines load it, agree, and its plant holds still."""
    spec = load_profile(jaco_profile)
    assert spec.nq == 6 and spec.joint_names[0] == "joint_1"
    check = spec.model_check
    assert check.mass <= TOLERANCES["mass"] and check.bias <= 1e-6
    robot = RobotModel(spec)
    pos, rot = robot.frame_pose(spec.home, TCP)
    np.testing.assert_allclose(rot, spec.tool_down, atol=2e-3)
    # armature is the model's (4 and 2 kg m^2) in both engines
    np.testing.assert_allclose(robot.model.armature, spec.mujoco_model().dof_armature)
    world = World(Scenario(q0=tuple(spec.home)), spec)
    np.testing.assert_allclose(world.tau_max, spec.limits.tau_max)
    state, zero, start = world.state(), np.zeros(6), world.state().tcp_pos.copy()
    for _ in range(250):
        state = world.step(spec.home, zero, zero, robot.snapshot(state.q, state.qd, spec.frames).bias, "position")
    assert np.linalg.norm(state.tcp_pos - start) < 1e-3


# ------------------------------------------------------------------ profile errors
GOOD = """name = "xarm-copy"
model = "{model}"
elbow = "link4"
home = [0.0, -0.4969, 0.0, 1.244, 0.0, 1.7409, 0.0]
velocity_limits = [3.14, 3.14, 3.14, 3.14, 3.14, 3.14, 3.14]
[tcp]
frame = "link_eef"
offset = [0.0, 0.0, 0.1]
"""


@pytest.fixture()
def xarm_urdf():
    return load_robot("xarm7").model_path


def test_good_profile_loads(tmp_path, xarm_urdf):
    spec = load_profile(_profile(tmp_path, GOOD.format(model=xarm_urdf)))
    assert spec.nq == 7 and spec.camera is None and spec.frames == (TCP, ELBOW)
    # acceleration limits default from the torque limits and the inertia at home
    assert np.all(spec.limits.qdd_max > 0) and np.all(spec.limits.qdd_max <= 20.0)


@pytest.mark.parametrize("edit, key, line, words", [
    (("frame = \"link_eef\"", "frame = \"link_ef\""), "tcp.frame", 7, "did you mean 'link_eef'"),
    (("elbow = \"link4\"", "elbow = \"lnk4\""), "elbow", 3, "did you mean 'link4'"),
    (("home = [0.0, -0.4969, 0.0, 1.244, 0.0, 1.7409, 0.0]", "home = [0.0, 0.1]"), "home", 4,
     "has 2 values; the model's arm has 7 joints"),
    (("velocity_limits = [3.14, 3.14, 3.14, 3.14, 3.14, 3.14, 3.14]", "velocity_limits = [3.14]"),
     "velocity_limits", 5, "has 1 values"),
    (("[tcp]", "torque_limits = [1, 2, 3]\n[tcp]"), "torque_limits", 6, "has 3 values"),
    (("home = [0.0, -0.4969, 0.0, 1.244, 0.0, 1.7409, 0.0]", "home = [0.0, -3.0, 0.0, 1.244, 0.0, 1.7409, 0.0]"),
     "home", 4, "outside its range"),
    (("elbow = \"link4\"", "elbow = \"link4\"\nspeed = 3"), "speed", 4, "unknown key; allowed"),
    (("[tcp]", "[camera]\nname = \"wrist_cam\"\n[tcp]"), "camera.name", 7, "no camera 'wrist_cam'"),
])
def test_profile_errors_are_located(tmp_path, xarm_urdf, edit, key, line, words):
    path = _profile(tmp_path, GOOD.format(model=xarm_urdf).replace(*edit))
    with pytest.raises(RobotError) as err:
        load_profile(path)
    assert err.value.key == key and err.value.line == line and err.value.file == str(path)
    assert words in str(err.value) and str(path) in str(err.value) and f"'{key}'" in str(err.value)


def test_model_that_will_not_load(tmp_path):
    bad = _profile(tmp_path, "<mujoco><worldbody><body name='a'><joint name='j' type='hinge'/>"
                             "<geom size='0.1' type='bogus'/></body></worldbody></mujoco>", "bad.xml")
    path = _profile(tmp_path, GOOD.format(model=bad.name))
    with pytest.raises(RobotError, match="MuJoCo cannot load") as err:
        load_profile(path)
    assert err.value.key == "model" and err.value.line == 2
    missing = _profile(tmp_path, GOOD.format(model="nowhere.urdf"), "missing.toml")
    with pytest.raises(RobotError, match="does not exist"):
        load_profile(missing)


ARM = """<mujoco>
  <compiler angle="radian"/>
  <worldbody>
    <body name="link0">{free}
    <geom type="cylinder" size="0.05 0.05" mass="2"/>
    <body name="link1" pos="0 0 0.3">
      <joint name="j1" axis="0 0 1" range="-3 3"/>
      <geom type="capsule" size="0.04" fromto="0 0 0 0.3 0 0" mass="1"/>
      <body name="link2" pos="0.3 0 0">
        <joint name="j2" axis="0 1 0" range="-3 3"/>
        <geom type="capsule" size="0.03" fromto="0 0 0 0.3 0 0" mass="0.5"/>
        <site name="tip" pos="0.3 0 0"/>
      </body>
    </body>
    </body>
  </worldbody>{extra}
</mujoco>"""
ARM_PROFILE = """name = "two-link"
model = "arm.xml"
elbow = "link2"
home = [0.1, 0.2]
velocity_limits = [1.0, 1.0]
torque_limits = [10.0, 10.0]
[tcp]
frame = "tip"
"""


def test_two_link_mjcf_loads(tmp_path):
    _profile(tmp_path, ARM.format(free="", extra=""), "arm.xml")
    spec = load_profile(_profile(tmp_path, ARM_PROFILE))
    assert spec.nq == 2 and spec.model_check.bias < 1e-9
    assert spec.reach_m == pytest.approx(0.6)


def test_model_camera_is_renamed_eye_in_both_engines(tmp_path):
    arm = ARM.format(free="", extra="").replace(
        '<site name="tip" pos="0.3 0 0"/>',
        '<site name="tip" pos="0.3 0 0"/><camera name="wrist_cam" pos="0.25 0 0.05" quat="0 1 0 0" fovy="45"/>')
    _profile(tmp_path, arm, "arm.xml")
    spec = load_profile(_profile(tmp_path, ARM_PROFILE + '[camera]\nname = "wrist_cam"\nresolution = [160, 120]\n'))
    assert spec.camera.name == EYE and (spec.camera.width, spec.camera.height) == (160, 120)
    assert spec.camera.fovy_deg == pytest.approx(45.0)
    assert spec.sight_links == ("link0", "link1")
    mj = spec.mujoco_model()
    d = mujoco.MjData(mj)
    d.qpos[:] = [0.4, -0.7]
    mujoco.mj_kinematics(mj, d)
    mujoco.mj_camlight(mj, d)
    pos, rot = RobotModel(spec).frame_pose(d.qpos, EYE)
    np.testing.assert_allclose(pos, d.cam_xpos[mj.camera(EYE).id], atol=1e-12)
    np.testing.assert_allclose(rot, d.cam_xmat[mj.camera(EYE).id].reshape(3, 3), atol=1e-12)


@pytest.mark.parametrize("free, extra, words", [
    ('<freejoint name="float"/>', "", "floating base"),
    ("", '<equality><connect body1="link2" body2="world" anchor="0.3 0 0"/></equality>', "closed chain"),
])
def test_topology_errors(tmp_path, free, extra, words):
    _profile(tmp_path, ARM.format(free=free, extra=extra), "arm.xml")
    with pytest.raises(RobotError, match=words) as err:
        load_profile(_profile(tmp_path, ARM_PROFILE))
    assert err.value.key == "model" and err.value.line == 2


def test_unknown_robot_name():
    with pytest.raises(RobotError, match="did you mean 'panda'"):
        load_robot("pnda")


def test_builtin_profiles_name_their_files():
    for path in PROFILES.glob("*.toml"):
        assert load_robot(path.stem).name == path.stem


def test_rlang_robots_json(capsys):
    from reactive_lang.cli.robots import cmd_robots, robots_parser

    args = robots_parser().parse_args(["--json"])
    assert cmd_robots(args) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)}
    assert set(BUILTINS) | {"rlang-arm"} <= set(rows)
    assert rows["ur5"]["joints"] == 6 and rows["panda"]["gripper"] and not rows["ur5"]["gripper"]
    assert all(r["camera"] for r in rows.values())
    assert rows["panda"]["tau_max"] == [87.0] * 4 + [12.0] * 3


def test_sight_capsules_default_arm_are_its_capsules_and_cylinder():
    """The default arm's line-of-sight geometry, read independently from arm.xml: the base
    cylinder and one capsule per link 1-6, each the geom's axis (±half-length along its z) and radius."""
    from reactive_lang.mjgl import mujoco

    from reactive_lang.robot.geometry import sight_capsules

    spec = default_spec()
    names, body, a, b, r = sight_capsules(spec)
    m = mujoco.MjModel.from_xml_path(str(spec.model_path))
    geoms = [g for g in range(m.ngeom) if m.body(int(m.geom_bodyid[g])).name in spec.sight_links
             and int(m.geom_type[g]) in (int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_CYLINDER))]
    assert len(names) == len(geoms) == 10
    for k, g in enumerate(geoms):
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, m.geom_quat[g])
        half = R.reshape(3, 3)[:, 2] * m.geom_size[g, 1]
        assert np.allclose(a[k], m.geom_pos[g] - half) and np.allclose(b[k], m.geom_pos[g] + half)
        assert r[k] == m.geom_size[g, 0] and spec.sight_links[body[k]] == m.body(int(m.geom_bodyid[g])).name


@pytest.mark.parametrize("name", BUILTINS)
def test_sight_capsules_fitted_to_meshes(name):
    from reactive_lang.robot.geometry import sight_capsules

    spec = load_robot(name)
    names, body, a, b, r = sight_capsules(spec)
    # every moving sight link has its mesh as a capsule (the base may be a flat mesh too)
    assert set(body.tolist()) == set(range(len(spec.sight_links)))
    assert np.all(r > 0.01) and np.all(r < 0.2) and a.shape == b.shape == (len(names), 3)
    # a capsule sits on its link: its axis within 0.5 m of the link's origin
    assert np.all(np.linalg.norm(a, axis=1) < 0.5) and np.all(np.linalg.norm(b, axis=1) < 0.5)


@pytest.mark.parametrize("name", BUILTINS)
def test_reach_is_never_exceeded(name):
    """No posture within the limits puts the TCP farther from the shoulder than ``reach_m`` (so a
    reachable target is never refused)."""
    spec = load_robot(name)
    robot = RobotModel(spec)
    rng = np.random.default_rng(3)
    lo, hi = np.maximum(spec.limits.q_min, -math.pi), np.minimum(spec.limits.q_max, math.pi)
    far = max(float(np.linalg.norm(robot.frame_pose(rng.uniform(lo, hi), TCP)[0] - spec.shoulder))
              for _ in range(1000))
    assert far <= spec.reach_m


URDF = """<robot name="r">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><mesh filename="{mesh}"/></geometry></collision></link>
  <link name="l2"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="{kind}"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
</robot>"""
URDF_PROFILE = """name = "urdf-two"
model = "r.urdf"
elbow = "l2"
home = [0.1, 0.2]
[tcp]
frame = "l2"
"""


@pytest.mark.parametrize("mesh, kind, words", [
    ("package://no_such_package_xyz/meshes/l1.stl", "revolute", "package 'no_such_package_xyz' not found"),
    ("l1.dae", "revolute", "MuJoCo reads STL and OBJ meshes, not .dae"),
    ("l1.stl", "floating", "floating base"),
    ("l1.stl", "continuous", "continuous"),
])
def test_urdf_errors(tmp_path, mesh, kind, words):
    stl = load_robot("ur5").model_path.parent.parent / "meshes" / "ur5" / "collision" / "base.stl"
    (tmp_path / "l1.stl").write_bytes(stl.read_bytes())
    (tmp_path / "l1.dae").write_text("<COLLADA/>")
    _profile(tmp_path, URDF.format(mesh=mesh, kind=kind), "r.urdf")
    with pytest.raises(RobotError, match=words) as err:
        load_profile(_profile(tmp_path, URDF_PROFILE))
    assert err.value.file.endswith("robot.toml") or err.value.file.endswith("r.urdf")


def test_urdf_two_link_loads(tmp_path):
    stl = load_robot("ur5").model_path.parent.parent / "meshes" / "ur5" / "collision" / "base.stl"
    (tmp_path / "l1.stl").write_bytes(stl.read_bytes())
    _profile(tmp_path, URDF.format(mesh="l1.stl", kind="revolute"), "r.urdf")
    spec = load_profile(_profile(tmp_path, URDF_PROFILE))
    # velocity and torque limits from the URDF's <limit>
    np.testing.assert_allclose(spec.limits.qd_max, [1.0, 1.0])
    np.testing.assert_allclose(spec.limits.tau_max, [10.0, 10.0])


def test_controller_friction_follows_the_robot():
    from reactive_lang.robot.friction import FrictionModel
    from reactive_lang.robot.model import plant_friction

    ur5, xarm = load_robot("ur5"), load_robot("xarm7")
    assert RobotModel(ur5).friction_model.viscous.shape == (6,)
    fm = plant_friction(xarm)  # the URDF's <dynamics damping friction>
    np.testing.assert_allclose(fm.viscous, [10, 10, 5, 5, 5, 2, 2])
    np.testing.assert_allclose(fm.coulomb, [1.0] * 7)
    # the band covers the plant's dry friction at rest, scaled up by the sweep's 20 %
    assert np.all(fm.band_const >= 1.2 * fm.coulomb)
    snap = RobotModel(xarm).snapshot(xarm.home, np.zeros(7), xarm.frames)
    assert np.all(snap.friction_max - snap.friction_min >= 2 * 1.2 * fm.coulomb)
    with pytest.raises(ValueError, match="friction model for 7 joints"):
        RobotModel(ur5, FrictionModel())


def test_profile_friction_table(tmp_path, xarm_urdf):
    table = "[friction]\ndamping = [0.6, 0.6, 0.5, 0.5, 0.3, 0.3, 0.2]\nfrictionloss = [0.4, 0.4, 0.3, 0.3, 0.2, 0.2, 0.15]\n"
    spec = load_profile(_profile(tmp_path, GOOD.format(model=xarm_urdf) + table))
    world = World(Scenario(q0=tuple(spec.home)), spec)
    np.testing.assert_allclose(world.model.dof_damping, [0.6, 0.6, 0.5, 0.5, 0.3, 0.3, 0.2])
    np.testing.assert_allclose(world.model.dof_frictionloss, [0.4, 0.4, 0.3, 0.3, 0.2, 0.2, 0.15])
    np.testing.assert_allclose(RobotModel(spec).friction_model.coulomb, [0.4, 0.4, 0.3, 0.3, 0.2, 0.2, 0.15])
    bad = GOOD.format(model=xarm_urdf) + "[friction]\ndamping = [0.6, 0.6]\n"
    with pytest.raises(RobotError, match="has 2 values") as err:
        load_profile(_profile(tmp_path, bad, "bad.toml"))
    assert err.value.key == "friction.damping" and err.value.line == 10


def test_profile_armature_in_both_engines(tmp_path, xarm_urdf):
    arm = [0.2, 0.2, 0.1, 0.1, 0.05, 0.05, 0.02]
    spec = load_profile(_profile(tmp_path, GOOD.format(model=xarm_urdf).replace("[tcp]", f"armature = {arm}\n[tcp]")))
    np.testing.assert_allclose(spec.mujoco_model().dof_armature, arm)
    np.testing.assert_allclose(RobotModel(spec).model.armature, arm)
    assert spec.model_check.armature == 0.0
    # the plant's mass matrix carries it: the PD's gains follow
    world = World(Scenario(q0=tuple(spec.home)), spec)
    bare = World(Scenario(q0=tuple(spec.home)), load_profile(_profile(tmp_path, GOOD.format(model=xarm_urdf), "bare.toml")))
    np.testing.assert_allclose(world.kp - bare.kp, np.array(arm) * spec.axis_bandwidth ** 2, rtol=1e-9)


def test_xarm7_wrist_has_no_friction_deadband_to_speak_of():
    """The xArm7 profile's rotor inertia keeps the URDF's 1 N·m dry friction from leaving the
    position-mode PD a deadband of more than 2 mrad on any joint (0.45 rad on joint 7 without)."""
    spec = load_robot("xarm7")
    world = World(Scenario(q0=tuple(spec.home)), spec)
    assert np.all(world.model.dof_frictionloss / world.kp < 2e-3)


def test_default_arm_through_a_profile_is_the_same_robot():
    """arm.xml loaded by the profile loader (frames already in the model, explicit inertials,
    motors, custom numerics) gives default_spec()'s robot: same joints, limits, frames, sight
    links, camera, and the same snapshot to the last bit."""
    spec, ref = load_profile(HERE / "robots" / "rlang_arm.toml"), default_spec()
    assert spec.joint_names == ref.joint_names and spec.sight_links == ref.sight_links
    assert spec.camera == ref.camera
    for key in ("q_min", "q_max", "qd_max", "qdd_max", "tau_max"):
        np.testing.assert_array_equal(getattr(spec.limits, key), getattr(ref.limits, key))
    np.testing.assert_array_equal(spec.shoulder, ref.shoulder)
    assert spec.reach_m <= ref.reach_m  # the datasheet's figure is generous
    rng = np.random.default_rng(5)
    a, b = RobotModel(spec), RobotModel(ref)
    a.friction_model = b.friction_model
    for _ in range(3):
        q, qd = rng.uniform(ref.limits.q_min, ref.limits.q_max), rng.uniform(-1, 1, 7)
        sa, sb = a.snapshot(q, qd, ref.frames), b.snapshot(q, qd, ref.frames)
        for key in ("pos", "rot", "jac", "jdot_qdot", "mass", "bias"):
            np.testing.assert_array_equal(getattr(sa, key), getattr(sb, key))
    mj, mj_ref = spec.mujoco_model(), ref.mujoco_model()
    # the profile's fingers are actuated as the default arm's: the same joints, servos and grip
    assert (mj.nbody, mj.ngeom, mj.nsite, mj.ncam, mj.nu, mj.njnt) == (mj_ref.nbody, mj_ref.ngeom, mj_ref.nsite,
                                                                      mj_ref.ncam, mj_ref.nu, mj_ref.njnt)
    assert spec.gripper == ref.gripper


def test_plant_built_from_a_spec_simulates_like_scene_xml():
    """World's plant for the profile-loaded default arm (robot + scene parts + motors + sensors)
    against scene.xml's: the same trajectory under the same commands, pushes included."""
    from reactive_lang.sim.scenario import Push

    spec, ref = load_profile(HERE / "robots" / "rlang_arm.toml"), default_spec()
    scenario = Scenario(pushes=(Push(0.1, 0.2, (0.0, 15.0, -5.0)),), ball_pos=(0.4, 0.1, 0.05))
    worlds = [World(scenario, spec), World(scenario, ref)]
    robot = RobotModel(ref)
    q_goal = ref.home + np.array([0.2, -0.1, 0.1, 0.2, -0.2, 0.1, 0.3])
    states = [w.state() for w in worlds]
    for k in range(150):
        cmds = [robot.snapshot(s.q, s.qd, ref.frames).bias for s in states]
        states = [w.step(q_goal, np.zeros(7), np.zeros(7), c, "position" if k < 100 else "torque")
                  for w, c in zip(worlds, cmds)]
    a, b = states
    # both plants servo the fingers (scene.xml: arm.xml's own servos; the profile's: the plant's, built
    # from [gripper] with the same gains and force): the same to the last bit (1e-7 rad apart when the
    # profile's fingers were welded)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tcp_pos, b.tcp_pos)
    np.testing.assert_array_equal(a.eye_pos, b.eye_pos)
    np.testing.assert_array_equal(a.ball_pos, b.ball_pos)
    np.testing.assert_array_equal(worlds[0].sensor_wrench(), worlds[1].sensor_wrench())
    assert np.abs(a.q - ref.home).max() > 0.05  # it moved


def test_robot_without_camera_snapshots_and_steps(tmp_path, xarm_urdf):
    spec = load_profile(_profile(tmp_path, GOOD.format(model=xarm_urdf)))
    snap = RobotModel(spec).snapshot(spec.home, np.zeros(7))
    assert snap.frame_names == (TCP, ELBOW)
    world = World(Scenario(q0=tuple(spec.home)), spec)
    state = world.step(spec.home, np.zeros(7), np.zeros(7), snap.bias)
    assert np.all(np.isnan(state.eye_pos)) and not state.ball_occluded
    with pytest.raises(ValueError, match="has no camera"):
        from reactive_lang.vision.view import robot_camera

        robot_camera(spec)


def test_rlang_robots_with_a_bad_profile_exits_2(tmp_path, capsys, xarm_urdf):
    from reactive_lang.cli.robots import cmd_robots, robots_parser

    bad = _profile(tmp_path, GOOD.format(model=xarm_urdf).replace('"link4"', '"link44"'))
    assert cmd_robots(robots_parser().parse_args([str(bad)])) == 2
    err = capsys.readouterr().err
    assert f"{bad}:3" in err and "'elbow'" in err and "Traceback" not in err
    good = _profile(tmp_path, GOOD.format(model=xarm_urdf), "good.toml")
    assert cmd_robots(robots_parser().parse_args([str(good), "--json"])) == 0
    assert "xarm-copy" in {r["name"] for r in json.loads(capsys.readouterr().out)}


def test_spec_pickles_without_its_models():
    """A spec travels to sweep workers (pickle) without its MuJoCo/pinocchio models, which the
    worker rebuilds (and checks) on first use."""
    import pickle

    spec = load_robot("ur5")
    RobotModel(spec)
    copy = pickle.loads(pickle.dumps(spec))
    assert "pinocchio" in spec.built and copy.built == () and copy.joint_names == spec.joint_names
    np.testing.assert_array_equal(copy.home, spec.home)
    a, b = RobotModel(copy), RobotModel(spec)
    np.testing.assert_array_equal(a.snapshot(spec.home, np.ones(6), spec.frames).mass,
                                  b.snapshot(spec.home, np.ones(6), spec.frames).mass)
    assert copy.model_check.mass < 1e-12
    assert pickle.loads(pickle.dumps(default_spec())).model_path == default_spec().model_path


def test_a_profile_whose_engines_disagree_is_refused_by_the_loader(tmp_path):
    """The loader itself checks pinocchio against MuJoCo (not only check_engines called directly):
    a model whose MJCF sets its own gravity (MuJoCo's bias forces then differ from pinocchio's,
    which has standard gravity) is refused through load_profile, naming the bias forces."""
    _profile(tmp_path, ARM.format(free="", extra='\n  <option gravity="0 0 -5"/>'), "arm.xml")
    with pytest.raises(RobotError, match=r"bias") as err:
        load_profile(_profile(tmp_path, ARM_PROFILE))
    assert err.value.key == "model"


def _rlang(*args, stdin=None):
    """``rlang ARGS`` in a real process: (exit code, stdout, stderr)."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "reactive_lang.cli.main", *map(str, args)], capture_output=True,
                         text=True, input=stdin, timeout=900)
    return out.returncode, out.stdout, out.stderr


NO_CAMERA = HERE / "robots" / "rlang_arm_no_camera.toml"


def test_a_robot_without_camera_runs_everywhere(tmp_path):
    """Issue 23 item 11: a profile without ``[camera]`` (optional, docs/robots.md) crashed
    ``rlang run --no-camera``, ``rl.run(camera=False)`` and ``rlang repl`` with "ValueError:
    robot ... has no camera", exit 1.  It runs without vision; ``\\visibility`` is refused before
    motion, naming the robot."""
    import reactive_lang as rl

    prog = tmp_path / "p.rl"
    prog.write_text("MoveTo pose(0.40, 0.10, 0.30);\n")
    summ, log, plots = tmp_path / "s.json", tmp_path / "l.npz", tmp_path / "plots"
    rc, _, err = _rlang("run", prog, "--robot", NO_CAMERA, "--no-camera", "--quiet", "--summary", summ,
                        "--log", log, "--plot", plots)
    s = json.loads(summ.read_text())
    assert rc == 0 and s["status"] == "completed" and "Traceback" not in err, err
    a = np.load(log)
    assert np.abs(a["tcp_pos"][-1] - [0.40, 0.10, 0.30]).max() < 2e-3 and list(a["image_size"]) == [0, 0]
    assert (plots / "fig6_birdseye.png").is_file() and not (plots / "fig7_image.png").exists()
    rc, _, err = _rlang("run", prog, "--robot", NO_CAMERA, "--quiet")  # the camera on: the robot has none
    assert rc == 0 and "Traceback" not in err, err
    prog.write_text("MoveTo pose(0.40, 0.10, 0.30) with \\visibility;\n")
    rc, _, err = _rlang("run", prog, "--robot", NO_CAMERA, "--quiet", "--summary", summ)
    assert rc == 2 and err.startswith(f"{prog}:1:36: error: \\visibility needs the camera, and the robot "
                                      "'rlang-arm-no-camera' has none (its profile has no [camera])"), err
    res = rl.run(rl.compile("Wait 50ms;", robot=NO_CAMERA), camera=False)
    assert res.status == "completed" and res.summary["statements"][0]["status"] == "completed"
    rc, out, err = _rlang("repl", "--robot", NO_CAMERA, "--fast", stdin="Wait 50ms;\n:state\n")
    assert rc == 0 and "line 1 Wait: completed" in out and "robot: rlang-arm-no-camera" in out, (out, err)


def test_a_profile_that_is_not_utf8_is_a_located_error(tmp_path):
    """Issue 23 item 15: a profile with a byte that is not UTF-8 gave a UnicodeDecodeError
    traceback (``read_text``); now exit 2 and one line at its line and column."""
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b'name = "caf\xe9"\n' + NO_CAMERA.read_bytes().split(b"\n", 1)[1])
    prog = tmp_path / "p.rl"
    prog.write_text("Wait 10ms;\n")
    rc, _, err = _rlang("check", prog, "--robot", bad)
    assert rc == 2 and "Traceback" not in err, err
    line = err.strip()  # one line, located at the bad byte's line (and column), after the command's prefix
    assert len(line.splitlines()) == 1 and f"{bad}:1" in line and "byte 0xe9 is not UTF-8" in line, err


def test_a_zero_range_says_what_mujoco_means(tmp_path):
    """Issue 23 item 18: ``range="0 0"`` silently gave ±2π: to MuJoCo it is no range (an
    unlimited joint), which the profile now refuses, saying so."""
    _profile(tmp_path, ARM.format(free="", extra="").replace('name="j2" axis="0 1 0" range="-3 3"',
                                                            'name="j2" axis="0 1 0" range="0 0"'), "arm.xml")
    path = _profile(tmp_path, ARM_PROFILE)
    rc, _, err = _rlang("robots", path)
    assert rc == 2 and "Traceback" not in err, err
    assert (f"{path}:2: 'model': joint 'j2' has range=\"0 0\": to MuJoCo that is no range at all (an unlimited "
            "joint, as limited=\"false\"), not a joint held at 0") in err, err


def test_a_site_of_the_model_elsewhere_says_where(tmp_path):
    """Issue 23 item 18: "tcp.frame must be that frame" was shown also when tcp.frame was that
    frame (the model's site ``tcp`` and the profile's offset disagree)."""
    arm = ARM.format(free="", extra="").replace('<site name="tip" pos="0.3 0 0"/>',
                                                '<site name="tip" pos="0.3 0 0"/><site name="tcp" pos="0.2 0 0"/>')
    _profile(tmp_path, arm, "arm.xml")
    same = _profile(tmp_path, ARM_PROFILE.replace('frame = "tip"', 'frame = "tcp"\noffset = [0.0, 0.0, 0.05]'))
    with pytest.raises(RobotError) as err:
        load_profile(same)
    assert err.value.key == "tcp.frame" and "must be that frame" not in str(err.value)
    assert "a site 'tcp' on 'link2' 50 mm and 0 deg from where the profile's tcp.frame puts it" in str(err.value)
    other = _profile(tmp_path, ARM_PROFILE.replace('frame = "tip"', 'frame = "link1"'), "other.toml")
    with pytest.raises(RobotError, match="a site 'tcp' on 'link2', not on the profile's tcp.frame 'link1'"):
        load_profile(other)


def test_docs_gripper_column_is_what_rlang_robots_shows():
    """Issue 23 (newcomers): docs/robots.md said "fixed fingers" for the default arm where
    ``rlang robots`` shows none (its fingers are geoms of the hand, no joints)."""
    rc, out, _ = _rlang("robots", "--json")
    shown = {r["name"]: r["gripper"] for r in json.loads(out)}
    table = (HERE.parent / "docs" / "robots.md").read_text().split("| name ", 1)[1].split("\n\n", 1)[0]
    rows = [[c.strip() for c in line.strip("|").split("|")] for line in table.splitlines()[2:]]
    assert rc == 0 and {r[0].strip("`") for r in rows} == set(shown)
    for name, *_, gripper in rows:
        joints = shown[name.strip("`")]
        assert gripper.startswith("—" if joints is None else f"{len(joints['joints'])} fingers"), (name, gripper)
