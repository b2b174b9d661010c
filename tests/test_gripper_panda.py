"""Issue 25: the Panda profile's own hand grasps.  A profile's ``[gripper]`` names the finger joints;
the plant moves them (a force-limited position servo per finger, the URDF's mimic coupling kept),
the controller's model holds them at the start opening.  One run of ``programs/pick_place.rl`` on
the Panda, then ``Close`` and ``Open`` (no camera, ~7 s simulated; ``tests/test_robot_runs.py``
leaves that pair to this file) is checked from the log's true ``object_pos`` and
``gripper_width``; the profile's errors and the refusal on an arm without fingers cost no motion.
"""

from pathlib import Path

import numpy as np
import pytest

import reactive_lang as rl
from reactive_lang.errors import ProgramError
from reactive_lang.mjgl import mujoco
from reactive_lang.robot.model import RobotModel
from reactive_lang.robot.profile import PROFILES, load_profile, load_robot
from reactive_lang.robot.spec import RobotError
from reactive_lang.runtime.session import RunOptions, Session
from reactive_lang.sim.scenario import load_scenario, table_height

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = load_scenario(ROOT / "programs" / "scenarios" / "pick_place.toml")
PLACE = np.array([0.50, -0.10])  # where pick_place.rl puts the ball: 15 cm sideways of (0.50, 0.05)
#: After the golden program, the fingers on their own (the hand 8 cm above the ball put down).
AFTER = "Close with \\width=2cm \\force=30N;\nOpen with \\width=5cm \\speed=0.2;\n"
PANDA = (PROFILES / "panda.toml").read_text()
GRIPPER = PANDA[PANDA.index("[gripper]"):]


@pytest.fixture(scope="module")
def pick_place():
    """pick_place.rl on the Panda, with every payload the hand puts into the controller's model
    recorded ((simulated time [s], mass [kg], the plant's finger joints then [m] (2,)))."""
    session = Session(SCENARIO, RunOptions(camera=False, robot=load_robot("panda")))
    payloads, set_payload = [], session.robot.set_payload
    world = session.world
    fingers = [world.model.joint(j).qposadr[0] for j in session.spec.gripper.joints]

    def recorded(mass, *args, **kwargs):
        payloads.append((world.t, mass, world.data.qpos[fingers].copy()))
        set_payload(mass, *args, **kwargs)

    session.robot.set_payload = recorded
    source = (ROOT / "programs" / "pick_place.rl").read_text() + AFTER
    result = session.run_program(session.load(source, "pick_place.rl"))
    return session, session.summary(result), session.arrays(), payloads


def test_the_panda_picks_the_ball_by_friction_lifts_it_and_places_it(pick_place):
    session, summary, log, _ = pick_place
    assert summary["status"] == "completed", summary["reason"]
    assert [s["kind"] for s in summary["statements"]] == ["Grasp", "MoveTo", "MoveTo", "MoveTo", "Release",
                                                           "Close", "Open"]
    ball, tcp, k = log["object_pos"][:, 0], log["tcp_pos"], log["statement"]
    start = ball[0]
    assert ball[:, 2].max() - start[2] > 0.09  # it rose with the hand (10 cm) ...
    carried = np.flatnonzero((k >= 1) & (k <= 3))
    offset = ball[carried] - tcp[carried]
    # ... held in the fingers, up, across and down: it creeps down by 5 mm in 2.6 s under MuJoCo's soft
    # friction (the default arm's grip: 4 mm), and the table stops it as the hand comes down
    assert np.linalg.norm(offset, axis=1).max() < 0.01
    assert np.linalg.norm(offset[0]) < 0.01  # between the pads (the TCP)
    assert np.linalg.norm(ball[-1, :2] - PLACE) < 0.02  # put down at the place, resting on the table
    assert abs(ball[-1, 2] - (table_height() + SCENARIO.ball_radius)) < 2e-3
    # no weld: the plant's only equality is the fingers' coupling (the URDF's mimic), a joint one
    model = session.world.model
    assert model.neq == 1 and model.eq_type[0] == mujoco.mjtEq.mjEQ_JOINT
    assert {model.joint(model.eq_obj1id[0]).name, model.joint(model.eq_obj2id[0]).name} == \
        set(session.spec.gripper.joints)


def test_the_held_ball_is_in_the_controllers_dynamics_while_held(pick_place):
    _, _, log, payloads = pick_place
    k, t = log["statement"], log["t"]
    (t_grip, mass, _), (t_release, zero, _) = payloads[-2:]
    assert mass == pytest.approx(SCENARIO.ball_mass) and zero == 0.0
    assert t[k == 0][-1] - 0.02 <= t_grip <= t[k == 1][0] + 0.02  # at the end of the Grasp ...
    assert t[k == 4][0] <= t_release <= t[k == 4][-1]  # ... to the Release


def test_the_fingers_width_is_logged_open_then_on_the_ball(pick_place):
    session, _, log, _ = pick_place
    width, k = log["gripper_width"], log["statement"]
    assert np.all(np.isfinite(width))
    assert width[0] == pytest.approx(0.08, abs=1e-4)  # the profile's opening: 2 x 4 cm
    diameter = 2 * SCENARIO.ball_radius
    held = width[(k >= 1) & (k <= 3)]
    assert np.all((held > diameter - 4e-3) & (held < diameter))  # squeezing the 60 mm ball
    assert width[k == 4][-1] > diameter + 0.01  # let go
    # Close and Open on their own: to 2 cm, then to 5 cm, the hand far above the ball (which rolls
    # on by 2 mm from its put-down, on the table)
    assert abs(width[k == 5][-1] - 0.02) < 2e-3 and abs(width[-1] - 0.05) < 2e-3
    ball, tcp = log["object_pos"][k >= 5, 0], log["tcp_pos"][k >= 5]
    assert np.ptp(ball[:, 2]) < 1e-4 and np.all(tcp[:, 2] - ball[:, 2] > 0.07)
    # the logged width is the plant's two finger joints, moved together (the coupling): at the grip
    t_grip, _, q = pick_place[3][-2]
    assert q.sum() == pytest.approx(width[np.searchsorted(log["t"], t_grip)], abs=5e-4)
    assert abs(q[0] - q[1]) < 5e-4 and 0.027 < q[0] < 0.03


def test_the_finger_joints_are_not_arm_joints_and_the_engines_agree():
    spec = load_robot("panda")
    assert spec.nq == 7 and spec.gripper.actuated and spec.gripper.force_max == 70.0
    assert spec.mujoco_model().nq == 9  # the plant's fingers ...
    assert RobotModel(spec).nq == 7  # ... not the controller's
    check = spec.model_check
    assert check.mass < 1e-9 and check.bias < 1e-9 and check.pos_m < 1e-9


def _profile(tmp_path, gripper: str) -> Path:
    path = tmp_path / "panda.toml"
    path.write_text(PANDA.replace(GRIPPER, gripper))
    return path


@pytest.mark.parametrize("gripper,key,message", [
    ('[gripper]\njoints = ["panda_finger_joint1", "panda_fingerjoint2"]\nrange = [0.0, 0.04]\n',
     "gripper.joints", "the model has no joint 'panda_fingerjoint2'; did you mean 'panda_finger_joint2'"),
    ('[gripper]\njoints = ["panda_finger_joint1", "panda_finger_joint2", "panda_joint7"]\nrange = [0.0, 0.04]\n',
     "gripper.joints", "finger joint 'panda_joint7' is a hinge joint"),
    ('[gripper]\njoints = ["panda_finger_joint1"]\nrange = [0.0, 0.04]\n', "gripper.joints",
     "joints 'panda_finger_joint1' and 'panda_finger_joint2' are coupled (a joint equality, or a URDF <mimic>)"),
    ('[gripper]\njoints = ["panda_finger_joint1", "panda_finger_joint2"]\nrange = [0.0, 0.05]\n',
     "gripper.range", "outside finger joint 'panda_finger_joint1''s range in the model [0, 0.04]"),
    ('[gripper]\njoints = ["panda_finger_joint1", "panda_finger_joint1"]\nrange = [0.0, 0.04]\n',
     "gripper.joints", "named twice"),
    ('[gripper]\njoints = ["panda_finger_joint1", "panda_finger_joint2"]\nrange = [0.0, 0.04]\nheld = true\n'
     'force = 50\n', "gripper.force", "held = true"),
])
def test_a_bad_gripper_table_is_a_located_error(tmp_path, gripper, key, message):
    path = _profile(tmp_path, gripper)
    with pytest.raises(RobotError) as err:
        load_profile(path)
    lines = path.read_text().splitlines()
    line = 1 + next(i for i, text in enumerate(lines) if text.startswith(key.split(".")[1] + " ="))
    assert err.value.key == key and err.value.file == str(path) and err.value.line == line, str(err.value)
    assert message in str(err.value)


def test_gripper_statements_are_refused_without_fingers_to_move(tmp_path):
    """On the UR5 (no [gripper]) and on a Panda whose hand is held, before motion, at the statement."""
    with pytest.raises(ProgramError) as err:
        rl.compile("MoveTo here + (0, 0, 0.01);\n  Close with \\width=2cm;", "prog.rl", robot="ur5")
    assert str(err.value).startswith("prog.rl:2:3: error: Close needs a gripper, and the robot 'ur5' has no "
                                     "gripper (its profile has no [gripper] table)")
    held = _profile(tmp_path, '[gripper]\njoints = ["panda_finger_joint1", "panda_finger_joint2"]\n'
                              'range = [0.0, 0.04]\nheld = true\n')
    spec = load_profile(held)
    assert not spec.gripper.actuated and spec.mujoco_model().nq == 7  # welded at the opening
    with pytest.raises(ProgramError, match=r"prog.rl:1:1: error: Grasp needs a gripper, .* held = true"):
        rl.compile("Grasp ball;", "prog.rl", robot=held, scenario=SCENARIO)
