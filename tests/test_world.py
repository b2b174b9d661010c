"""The simulated world: holding a pose, pushes, torque saturation, rendering, scenario validation."""

import numpy as np
import pytest

from reactive_lang.sim.scenario import Push, Scenario, ScenarioError, load_scenario, parse_scenario
from reactive_lang.sim.world import World, WorldError


def hold(world, robot, seconds, mode=None):
    q0 = world.scenario.start_posture(world.spec.home)
    for _ in range(int(seconds / world.scenario.control_dt)):
        st = world.state()
        g = robot.inverse_dynamics(st.q, np.zeros(7), np.zeros(7))
        world.step(q0, np.zeros(7), np.zeros(7), g, mode=mode)
    return world.state()


def test_hold_pose_10s_position_mode(robot):
    world = World(Scenario())
    start = world.state()
    end = hold(world, robot, 10.0)
    assert end.t == pytest.approx(10.0, abs=1e-9)
    assert np.linalg.norm(end.tcp_pos - start.tcp_pos) < 1e-3
    assert np.max(np.abs(end.q - start.q)) < 1e-3


def test_push_moves_tcp_and_is_reported(robot):
    push = Push(start=0.0, duration=1.0, force=(0.0, -40.0, 0.0))
    world = World(Scenario(pushes=(push,)))
    start = world.state()
    np.testing.assert_allclose(start.f_ext_true[:3], [0, -40, 0])
    q0 = world.scenario.start_posture(world.spec.home)
    for _ in range(100):  # 0.4 s of pure gravity compensation (torque mode: nothing holds the arm)
        st = world.state()
        world.step(q0, np.zeros(7), np.zeros(7), robot.inverse_dynamics(st.q, st.qd * 0, np.zeros(7)),
                   mode="torque")
    end = world.state()
    assert end.tcp_pos[1] < start.tcp_pos[1] - 0.01


def test_torques_saturate_at_limits(robot):
    world = World(Scenario())
    st = world.step(world.scenario.start_posture(world.spec.home), np.zeros(7), np.zeros(7), np.full(7, 1e4), mode="torque")
    assert np.all(st.tau_applied <= world.tau_max + 1e-12)
    np.testing.assert_allclose(st.tau_applied, world.tau_max)


def test_non_finite_command_is_refused():
    world = World(Scenario())
    bad = np.full(7, np.nan)
    with pytest.raises(WorldError):
        world.step(bad, np.zeros(7), np.zeros(7), np.zeros(7))


def test_eye_camera_sees_the_orange_ball():
    world = World(Scenario())
    img = world.render("eye", 320, 240)
    assert img.shape == (240, 320, 3)
    r, g, b = (img[..., i].astype(int) for i in range(3))
    orange = (r > 180) & (g > 60) & (g < 170) & (b < 60)
    assert orange.sum() > 50


def test_scenario_defaults_and_file(tmp_path):
    sc = load_scenario(None)
    assert sc.control_dt == 0.004 and sc.physics_dt == 0.001 and sc.camera_rate_hz == 30.0
    f = tmp_path / "s.toml"
    f.write_text("seed = 3\n[ball]\npos = [0.5, 0.1, 0.05]\n[[push]]\nstart = 1\nduration = 2\nforce = [0, -20, 0]\n")
    sc = load_scenario(f)
    assert sc.seed == 3 and sc.ball_pos == (0.5, 0.1, 0.05)
    assert sc.pushes[0].site == "tcp" and sc.pushes[0].active(1.5) and not sc.pushes[0].active(3.0)


@pytest.mark.parametrize(
    "text, needle",
    [
        ("[ball]\nradius = 'big'\n", "[ball] 'radius' = 'big' is invalid; expected a number"),
        ("[ball]\ncolour = 1\n", "unknown key 'colour' in [ball]; allowed: pos, radius"),
        ("[robot]\naxis_mode = 'velocity'\n", "expected one of 'position', 'torque'"),
        ("[robot]\nq0 = [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]\n", "a list of 1 to 12 numbers"),
        ("[camera]\nrate_hz = -5\n", "'rate_hz' = -5 is invalid"),
        ("[[push]]\nstart = 1\nforce = [0, 0, 1]\n", "missing required key 'duration'"),
        ("[wind]\nspeed = 3\n", "unknown section 'wind'"),
        ("[sim]\nphysics_dt = 0.003\n", "whole multiple"),
        ("seed = [1\n", "not valid TOML"),
    ],
)
def test_scenario_errors_name_file_key_and_allowed(text, needle):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, "bad.toml")
    assert str(info.value).startswith("bad.toml: ")
    assert needle in str(info.value)


def test_eye_camera_sees_geoms_not_site_markers_and_the_world_knows_when_the_arm_hides_the_ball():
    """Sites (the blue TCP marker between the fingers) are drawn for people, not for the eye-in-hand
    camera: it hid the ball in the last centimetres of a grasp.  The true line of sight is logged."""
    from reactive_lang.mjgl import mujoco

    world = World(Scenario())
    blue = lambda im: int(np.sum((im[..., 2] > 150) & (im[..., 0] < 60) & (im[..., 1] < 60)))
    eye = world.render("eye")
    with_sites = world.render("eye", sites=True)  # MuJoCo's default option
    assert blue(with_sites) > 500 and blue(eye) == 0
    assert not world.state().ball_occluded
    world.close()
    # a state from a Monte Carlo trial: the ball projects inside the image, but the forearm is in
    # the way; the detector finds nothing and the world reports the line of sight blocked
    from reactive_lang.vision.camera import detect_ball
    from reactive_lang.vision.interaction import CameraModel, sphere_extent, to_camera

    world = World(Scenario(ball_pos=(0.4865, -0.1357, 0.05)))
    world.data.qpos[:7] = [0.2276, -0.9489, -2.2822, -0.0705, -0.076, 0.3898, -2.0621]
    mujoco.mj_forward(world.model, world.data)
    ws = world.state()
    lo, hi = sphere_extent(CameraModel(), to_camera(ws.eye_pos, ws.eye_rot, ws.ball_pos), 0.03)
    assert np.all(lo > 0) and hi[0] < 320 and hi[1] < 240
    assert ws.ball_occluded and detect_ball(world.render("eye")) is None
    world.close()


def test_the_axis_controller_damps_the_arms_self_motion_at_every_substep(robot):
    """Joints 1 and 3 aligned (q2 = 0): counter-rotating them moves little inertia, and the PD gains
    (set from the mass matrix's diagonal) once drove a 500 Hz limit cycle there that grew until the
    motors saturated every millisecond.  Kicked in that mode, the velocity must decay smoothly,
    seen at every physics substep, not only at the control instants."""
    from reactive_lang.mjgl import mujoco

    q0 = (0.0, 0.0, 0.0, -1.6, 0.0, 1.6, 0.0)
    world = World(Scenario(q0=q0))
    world.data.qvel[0], world.data.qvel[2] = 0.02, -0.02
    seen = []
    real_step = mujoco.mj_step

    def step(model, data):
        real_step(model, data)
        seen.append((data.qvel[2], data.actuator_force[2]))

    mujoco.mj_step, saved = step, mujoco.mj_step
    try:
        for _ in range(50):  # 0.2 s holding q0
            st = world.state()
            world.step(np.array(q0), np.zeros(7), np.zeros(7), robot.inverse_dynamics(st.q, np.zeros(7), np.zeros(7)))
    finally:
        mujoco.mj_step = saved
    v, tau = np.array(seen).T
    assert np.max(np.abs(v[-20:])) < 1e-3  # the explicit PD: ±0.36 rad/s, alternating every substep
    assert np.max(np.abs(tau)) < 0.5 * world.tau_max[2]  # ... and ±87 N·m


def test_a_guarded_search_stops_on_the_table_and_a_constant_target_under_it_is_refused(tmp_path):
    """The table is in the physics (the robot's geoms collide with it): a guarded search towards a
    point 5 cm under it ends on contact with the fingers on the surface (measured from the log);
    the same target without ``\\until`` is refused before motion, located, exit 2."""
    import reactive_lang as rl
    from reactive_lang.cli.main import main
    from reactive_lang.sim.scenario import table_height

    res = rl.run(rl.compile("MoveTo pose(0.45, 0, 0.06);\n"
                            "MoveTo pose(0.45, 0, -0.05) with \\until force>15N \\speed<=0.05;"), camera=False)
    z = res.log["tcp_pos"][:, 2]
    assert res.status == "completed", res.reason
    assert "contact" in res.statements[-1]["reason"] or any(e["kind"] == "contact" for e in res.summary["events"])
    assert table_height() < z.min() < table_height() + 0.01  # on the table, not through it
    assert np.max(np.abs(res.log["f_ext_est"][:, 2])) > 15.0  # the contact is in the force estimate
    with pytest.raises(rl.ProgramError) as err:
        rl.compile("MoveTo pose(0.45, 0, -0.05) with \\speed<=0.05;")
    (line, col, message, _), = err.value.diagnostics
    assert (line, col) == (1, 8) and "below the table" in message
    program = tmp_path / "under.rl"
    program.write_text("MoveTo pose(0.45, 0, -0.05);\n")
    assert main(["run", str(program), "--no-camera"]) == 2


def test_an_accidental_contact_with_the_table_shows_in_the_force_estimate():
    """A move whose TCP target is 2 mm above the table: the fingertips (3.6 mm beyond the TCP)
    press on it, and the momentum observer sees the table's reaction (f_ext_est in the log), as
    the simulator's contact forces have it (f_ext_true: 86.5 N at rest, the estimate 84.7 N).  A
    guarded move with a threshold it never reaches: any other move keeps its links 2 cm off the
    table (the obstacle rows, tests/test_obstacles.py)."""
    import reactive_lang as rl

    res = rl.run(rl.compile("MoveTo pose(0.45, 0, 0.06);\n"
                            "MoveTo pose(0.45, 0, 0.002) with \\until force>400N \\timeout=4s;"), camera=False)
    last = res.log["statement"] == 1
    assert res.log["tcp_pos"][last, 2].min() > 0.0
    assert np.max(res.log["f_ext_est"][last, 2]) > 8.0, np.max(res.log["f_ext_est"][last, 2])
    true, est = res.log["f_ext_true"][-1, :3], res.log["f_ext_est"][-1, :3]
    assert true[2] > 8.0 and np.linalg.norm(est - true) < 0.1 * np.linalg.norm(true), (true, est)


def test_a_wall_crossed_between_two_control_cycles_is_found_at_the_physics_steps():
    """control_dt = 50 ms and a 2 ms, 200 N push: the TCP goes 0.6 mm past the wall and is back
    before the next control cycle samples it, so the log's rows never show it; the physics steps
    (``tcp_pos_steps_min``, ``wall_margin_steps_m``) do, and the run is ``violated``."""
    import reactive_lang as rl

    scenario = rl.parse_scenario("[sim]\ncontrol_dt = 0.05\n[[push]]\nstart = 1.002\nduration = 0.002\n"
                                 "force = [0.0, -200.0, 0.0]\n", "short_push.toml")
    res = rl.run(rl.compile("Wait 1.5s with \\y-wall>=-0.0003;"), scenario, camera=False)
    a = res.log
    assert a["tcp_pos"][:, 1].min() > -0.0003  # at the control rate the crossing is invisible
    deepest = -0.0003 - np.nanmin(a["tcp_pos_steps_min"][:, 1])
    assert deepest > 4e-4  # ... the physics steps show it, 0.6 mm
    assert np.nanmin(a["wall_margin_steps_m"]) == pytest.approx(-deepest)
    assert res.status == "violated" and "wall y >= -0.0003" in res.reason, res.reason
    assert res.summary["min_wall_margin_m"] == pytest.approx(-deepest)


def test_joint_limits_are_checked_at_the_physics_steps_between_the_rows():
    """A joint beyond its position limit, and one beyond its speed limit, only between two rows
    (the log's ``q_steps_max``, ``qd_steps_absmax``): both are violations, timed at their cycle."""
    from reactive_lang.control.bounds import Uncertainty
    from reactive_lang.control.constraints.joint import JointBox
    from reactive_lang.robot.spec import default_spec
    from reactive_lang.runtime.recorder import LogTruth, limit_ratios, statement_violations

    spec = default_spec()
    lim = spec.limits
    q = np.tile(np.array(spec.home), (3, 1))
    a = {"t": np.array([0.0, 0.05, 0.1]), "q": q, "qd": np.zeros((3, 7)), "tau_applied": np.zeros((3, 7)),
         "q_steps_min": q.copy(), "q_steps_max": q.copy(), "qd_steps_absmax": np.zeros((3, 7))}
    a["q_steps_max"][1, 3] = lim.q_max[3] + 0.01
    a["qd_steps_absmax"][2, 0] = 1.1 * lim.qd_max[0]
    found = {(v.constraint, v.link): v for v in statement_violations(LogTruth(a.get, spec.joint_names), (),
                                                                                 JointBox(lim, 0.004, Uncertainty.symmetric(0.0, 0.0)))}
    assert found[("joint position limit", "joint4")].amount == pytest.approx(0.01)
    assert found[("joint position limit", "joint4")].t == 0.05
    assert found[("joint velocity limit", "joint1")].amount == pytest.approx(10.0)
    ratios = limit_ratios(a, lim)
    assert ratios["joint_limit_violation"] == pytest.approx(0.01) and ratios["joint_velocity_ratio"] == pytest.approx(1.1)


#: A joint goal that folds the hand down through the table (its TCP 84.7 mm under it), and one
#: a little less folded whose TCP stays 228 mm above it.
UNDER_TABLE_GOAL = "[0, 1.7, 0, -0.3, 0, 2.0, 0.8]"
ABOVE_TABLE_GOAL = "[0, 1.2, 0, -0.5, 0, 2.0, 0.8]"


def _mujoco_tcp_z(goal: str) -> float:
    """The TCP site's height [m] at a joint goal, by MuJoCo's kinematics of the scene (not the
    compiler's pinocchio model)."""
    from reactive_lang.mjgl import mujoco

    from reactive_lang.paths import SCENE_XML

    m = mujoco.MjModel.from_xml_path(str(SCENE_XML))
    d = mujoco.MjData(m)
    q = [float(v) for v in goal.strip("[]").split(",")]
    d.qpos[:len(q)] = q
    mujoco.mj_kinematics(m, d)
    return float(d.site("tcp").xpos[2])


def test_a_joint_goal_under_the_table_is_refused_located_and_table_z_is_a_parameter():
    """MoveJ and Home goals are checked against the table as a MoveTo target is: a goal posture
    whose TCP MuJoCo puts under the table is refused before motion, located, unless the move is a
    guarded search; ``rl.compile(table_z=...)`` moves the table (an Executor user's own cell),
    None removes it, and the default is the simulator's table."""
    import reactive_lang as rl
    from reactive_lang.sim.scenario import table_height

    from reactive_lang.api import SCENE_TABLE_Z

    assert SCENE_TABLE_Z == table_height()
    assert _mujoco_tcp_z(UNDER_TABLE_GOAL) < table_height() - 0.05 < table_height() + 0.2 < _mujoco_tcp_z(ABOVE_TABLE_GOAL)
    with pytest.raises(rl.ProgramError) as err:
        rl.compile(f"MoveTo pose(0.45, 0, 0.3);\nMoveJ {UNDER_TABLE_GOAL};")
    (line, col, message, _), = err.value.diagnostics
    assert (line, col) == (2, 1) and "below the table" in message and "tcp" in message
    rl.compile(f"MoveJ {UNDER_TABLE_GOAL} with \\until force>10N;")  # a guarded search may go there
    rl.compile(f"MoveJ {ABOVE_TABLE_GOAL};")
    rl.compile(f"MoveJ {UNDER_TABLE_GOAL};", table_z=None)  # no table
    with pytest.raises(rl.ProgramError, match="below the table"):
        rl.compile(f"MoveJ {ABOVE_TABLE_GOAL};", table_z=0.25)  # a higher bench
    with pytest.raises(rl.ProgramError, match="below the table"):
        rl.compile("MoveTo pose(0.45, 0, 0.1);", table_z=0.12)
    rl.compile("MoveTo pose(0.45, 0, -0.05);", table_z=-0.1)
    with pytest.raises(TypeError):
        rl.compile("Home;", table_z="0")


def test_the_geoms_out_of_the_eye_cameras_view_are_left_out_and_the_image_is_the_same():
    """``cull_unseen`` (performance) drops the arm's links behind the eye camera before the frame
    is rasterised, and keeps the forearm that hides the ball in a Monte Carlo trial's state; the
    world's renderer, its framebuffer the image's size, draws the same image as one in the model's."""
    from reactive_lang.mjgl import mujoco
    from reactive_lang.sim.render import _OFF, cull_unseen

    world = World(Scenario(ball_pos=(0.4865, -0.1357, 0.05)))
    renderer = mujoco.Renderer(world.model, 240, 320)
    for flag in _OFF:
        renderer.scene.flags[flag] = 0
    left_out = []
    for q in (None, [0.2276, -0.9489, -2.2822, -0.0705, -0.076, 0.3898, -2.0621]):
        if q is not None:
            world.data.qpos[:7] = q
            mujoco.mj_forward(world.model, world.data)
        renderer.update_scene(world.data, camera="eye", scene_option=world._eye_option)
        whole = renderer.render()
        renderer.update_scene(world.data, camera="eye", scene_option=world._eye_option)
        left_out.append(cull_unseen(renderer.scene, 320 / 240))
        assert np.array_equal(renderer.render(), whole)
        assert np.array_equal(world.render("eye"), whole)
    renderer.close()
    world.close()
    assert left_out[0] >= 5 and 0 < left_out[1] < left_out[0], left_out
