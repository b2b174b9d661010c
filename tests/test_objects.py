"""Scenes of named objects (issue 25): [[object]] entries from the scenario to the log.

Checked from the log's true positions (``object_pos``), the logged joints and the real renderer,
never from the controller's belief.
"""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import reactive_lang as rl
from reactive_lang.lang.compiler import compile_source
from reactive_lang.robot.model import RobotModel
from reactive_lang.runtime.session import Session
from reactive_lang.sim.scenario import Scenario, ScenarioError, load_scenario, parse_scenario
from reactive_lang.sim.world import World
from reactive_lang.vision.camera import CameraPipeline
from reactive_lang.vision.interaction import sphere_extent, to_camera
from reactive_lang.vision.view import robot_camera

SCENE = Path(__file__).resolve().parents[1] / "programs" / "scenarios" / "two_objects.toml"
BOX, BALL = 0, 1  # their places in the scene's object_names


def run(source: str):
    return rl.run(rl.compile(source, "t.rl", scenario=SCENE), scenario=SCENE)


@pytest.fixture(scope="module")
def to_box():
    return run("MoveTo blue_box;")


def test_move_to_a_named_object_ends_at_it_and_leaves_the_other_in_place(to_box):
    a = to_box.log
    assert to_box.status == "completed", to_box.reason
    assert list(a["object_names"]) == ["blue_box", "red_ball"] and a["object_pos"].shape == (len(a["t"]), 2, 3)
    np.testing.assert_allclose(a["object_pos"][0, BOX], [0.45, -0.10, 0.10])
    assert np.linalg.norm(a["tcp_pos"][-1] - a["object_pos"][-1, BOX]) < 2e-3  # located by the camera
    moved = np.linalg.norm(a["object_pos"][:, BALL] - a["object_pos"][0, BALL], axis=1)
    assert moved.max() < 1e-3  # the free ball rests where it lies (it settles 0.3 mm into the table)
    assert abs(a["object_pos"][-1, BALL, 2] - 0.025) < 1e-3
    assert np.all(np.isnan(a["ball_pos"]))  # this scene has no object named ball
    assert any(e["kind"] == "located" and e["detail"].startswith("blue_box at") for e in to_box.events)


def _worst_margin_px(a, index: int, radius: float) -> float:
    """The object's true image margin [px], recomputed from the logged joints and object_pos."""
    robot = RobotModel()
    cam = robot_camera(robot.spec)
    worst = np.inf
    for k in range(0, len(a["t"]), 5):
        eye = robot.snapshot(a["q"][k], np.zeros(7)).frame("eye")
        box = sphere_extent(cam, to_camera(eye.pos, eye.rot, a["object_pos"][k, index]), radius)
        if box is None:
            return -np.inf
        (lo, hi), (clear_lo, clear_hi) = box, cam.clear
        worst = min(worst, float(min((lo - clear_lo).min(), (clear_hi - hi).min())))
    return worst


def test_visibility_of_keeps_the_named_object_in_the_image():
    """The move would carry the red ball out of the image; \\visibility(of=red_ball) keeps it in
    (the scene's first object, the default, is the blue box: the name is what decides)."""
    move = "MoveTo pose(0.30, -0.20, 0.45) with \\timeout=3s"
    free = run(move + ";")
    kept = run(move + " \\visibility(of=red_ball);")
    assert free.status == "completed"
    assert _worst_margin_px(free.log, BALL, 0.025) < -20
    assert _worst_margin_px(kept.log, BALL, 0.025) > 0
    assert kept.statements[0]["status"] == "blocked" and "visibility" in kept.statements[0]["reason"]


OBJECT = '[[object]]\nname = "{name}"\nshape = "{shape}"\nsize = {size}\npos = {pos}\ncolor = "{color}"\n'


def _entry(**kw) -> str:
    values = dict(name="a", shape="sphere", size="[0.03]", pos="[0.5, 0, 0.03]", color="red") | kw
    return OBJECT.format(**values)


@pytest.mark.parametrize("text, expected", [
    (_entry(shape="box"), "x.toml: line 4: [[object]] #1 'size' = [0.03] is invalid; a box takes 3 values"),
    (_entry(name="object"), "x.toml: line 2: [[object]] #1 'name' = 'object' is invalid"),
    (_entry(name="2x"), "x.toml: line 2: [[object]] #1 'name' = '2x' is invalid"),
    (_entry(name="MoveTo"), "x.toml: line 2: [[object]] #1 'name' = 'MoveTo' is a keyword of the language"),
    (_entry() + _entry(color="blue"), "x.toml: line 8: [[object]] #2 'name' = 'a' is taken (by [[object]] #1)"),
    (_entry() + _entry(name="b"), "x.toml: line 12: [[object]] #2 'color' = 'red' is taken by 'a'"),
    ("[ball]\n" + _entry(color="orange"), "'color' = 'orange' is taken by 'ball'"),
    (_entry(pos="[0.5, 0, 0.01]"), "x.toml: line 5: [[object]] #1 'pos' puts the free object 'a' 20 mm into the table"),
    (_entry(shape="cone"), "x.toml: line 3: [[object]] #1 'shape' = 'cone' is invalid; expected one of 'sphere'"),
    (_entry(color="pink"), "'color' = 'pink' is invalid; expected one of 'red', 'orange'"),
    (_entry() + "mass = 0\n", "x.toml: line 7: [[object]] #1 'mass' = 0 is invalid; expected a number in (0.0, 20.0]"),
    (_entry() + "fixed = 1\n", "'fixed' = 1 is invalid; expected true or false"),
    ('[[object]]\nname = "a"\n', "x.toml: line 1: [[object]] #1 is missing required key 'shape'"),
])
def test_scenario_objects_are_validated_with_located_messages(text, expected):
    with pytest.raises(ScenarioError) as err:
        parse_scenario(text, "x.toml")
    assert expected in str(err.value)


def test_scene_objects_the_ball_and_the_alias():
    default = Scenario()
    assert default.object_names == ("ball",) and default.scene_object("object").name == "ball"
    sc = parse_scenario("[ball]\npos = [0.4, 0, 0.05]\n" + _entry(shape="cylinder", size="[0.02, 0.03]"), "x.toml")
    assert sc.object_names == ("ball", "a") and sc.scene_object("object").pos == (0.4, 0.0, 0.05)
    a = sc.scene_object("a")
    assert a.fixed is False and a.mass == 0.1 and a.radius == pytest.approx(np.hypot(0.02, 0.03))
    assert parse_scenario(_entry(pos="[0.5, 0, 0.01]") + "fixed = true\n", "x.toml").objects[0].fixed


def test_an_unknown_object_name_is_a_located_error_with_a_hint():
    with pytest.raises(rl.ProgramError) as err:
        rl.compile("MoveTo above red_bal by 5cm;\nif visible(blue_bx) { Wait 1s; }\n"
                   "MoveTo here with \\visibility(of=red_boll);", "t.rl", scenario=SCENE)
    found = [(d.line, d.col, d.message, d.hint) for d in err.value.diagnostics]
    assert found[0][:3] == (1, 14, "unknown name 'red_bal'") and found[0][3] == "did you mean red_ball?"
    assert (found[1][:2], found[1][3]) == ((2, 12), "did you mean blue_box?") and "visible()" in found[1][2]
    assert found[2][0] == 3 and found[2][3] == "did you mean red_ball?" and "of" in found[2][2]
    # the alias names the scene's first object; a default-scene program knows no boxes
    assert rl.compile("MoveTo above object by 5cm;", scenario=SCENE).statements[0].target.object_name == "blue_box"
    with pytest.raises(rl.ProgramError, match="unknown name 'blue_box'"):
        rl.compile("MoveTo blue_box;")
    with pytest.raises(rl.ProgramError) as err:  # a scene of no objects has nothing for the alias
        rl.compile("MoveTo object;", scenario=parse_scenario("object = []\n", "empty.toml"))
    assert "the scene has no objects" in err.value.diagnostics[0].hint


def test_a_program_compiled_for_another_scene_fails_at_run_time_naming_the_scene_objects():
    session = Session(Scenario())
    try:
        prog = compile_source("MoveTo red_ball;", "t.rl", objects=("red_ball",))
        result = session.run_program(prog)
    finally:
        session.close()
    assert result.status == "failed"
    assert "the scene has no object 'red_ball'" in result.reason and "its objects: ball" in result.reason
    assert session.log.rows <= 2  # nothing moved


def test_the_camera_finds_each_object_by_colour_and_a_box_s_yaw():
    """From the start pose, the real renderer's image: the red ball (depth from its apparent size)
    and two boxes, one turned so that its long side is its y axis, against the scene's truth."""
    sc = load_scenario(SCENE)
    box, ball = sc.objects
    other = replace(box, name="green_box", color="green", size=(0.02, 0.035, 0.02), yaw=-0.9, pos=(0.40, 0.05, 0.02))
    sc = sc.with_(objects=(box, ball, other))
    world = World(sc)
    robot = RobotModel()
    cam = robot_camera(robot.spec)
    eye = robot.snapshot(world.state().q, np.zeros(7)).frame("eye")
    image = world.render("eye", cam.width, cam.height)
    world.close()
    found = {}
    for obj in sc.objects:
        pipe = CameraPipeline(lambda: image, cam, obj, 30, 0.0, 0.0, np.random.default_rng(0))
        found[obj.name] = (pipe.snapshot_now(0.0, eye), pipe.yaw())
    assert np.linalg.norm(found["red_ball"][0] - ball.pos) < 0.015 and np.isnan(found["red_ball"][1])
    for obj in (box, other):
        pos, yaw = found[obj.name]
        assert np.linalg.norm(pos - obj.pos) < 2e-3, obj.name
        assert abs(yaw - obj.yaw) < np.radians(1.5), (obj.name, yaw)


def test_the_session_gives_a_box_s_yaw_from_the_camera():
    session = Session(load_scenario(SCENE))
    try:  # a picture of the box, as a statement's start takes
        session._locate(session.robot.snapshot(session._ws.q, session._ws.qd, session._frames), "blue_box")
        assert abs(session.object_yaw("blue_box") - 0.4) < np.radians(1.5)
        assert np.isnan(session.object_yaw("red_ball"))  # a sphere
    finally:
        session.close()


#: A green box let fall 3 cm onto a blue one: the scene put it in the air, so the height the camera
#: would lay its top face back on is 3 cm too high (the box stacked by other means than the program).
DROPPED = """
seed = 3
[[object]]
name = "blue_box"
shape = "box"
size = [0.04, 0.04, 0.02]
pos = [0.50, -0.07, 0.02]
color = "blue"
mass = 0.3
[[object]]
name = "green_box"
shape = "box"
size = [0.025, 0.02, 0.025]
pos = [0.50, -0.07, 0.095]
color = "green"
yaw = 0.5
mass = 0.05
[sim]
max_time_s = 0.45
"""


def test_a_box_on_a_box_is_located_at_its_height_from_its_apparent_size():
    """The green box, fallen onto the blue one, is located within 5 mm of the log's true position
    from the image alone (its top face's apparent size gives its height: 31.6 mm off before, laid
    back on the height the scene gave it); the blue box under it, resting where the scene put it
    and its top face mostly covered, keeps its resting height's estimate (within 2 mm)."""
    from reactive_lang.sim.scenario import table_height

    scene = parse_scenario(DROPPED, "dropped.toml")
    session = Session(scene)
    try:
        result = session.run_program(session.load("Wait 300ms;\nMoveTo above green_box by 12cm;\n", "drop.rl"))
        log = session.arrays()
    finally:
        session.close()
    assert "maximum time" in result.reason  # (the run stops 0.15 s into the move)
    blue, green = scene.objects
    located = (log["statement"] == 1) & np.isfinite(log["object_pos_est"][:, 1, 0])
    assert located.sum() > 20
    true, est = log["object_pos"][located], log["object_pos_est"][located]
    # the premise: it lies on the blue box, 3 cm under where the scene put it
    np.testing.assert_allclose(true[:, 1, 2], table_height() + 2 * blue.size[2] + green.size[2], atol=1e-3)
    assert green.pos[2] - true[0, 1, 2] > 0.029
    assert np.linalg.norm(est[:, 1] - true[:, 1], axis=1).max() < 5e-3
    assert np.linalg.norm(est[:, 0] - true[:, 0], axis=1).max() < 2e-3
