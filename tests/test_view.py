"""The clear view: what the eye camera's own hand hides, against the renderer; the clear rectangle;
blobs cut by a finger are partial."""

import itertools

from reactive_lang.mjgl import mujoco
import numpy as np
import pytest

from reactive_lang.paths import SCENE_XML
from reactive_lang.robot.spec import default_spec
from reactive_lang.sim.scenario import Scenario
from reactive_lang.sim.world import World
from reactive_lang.vision.camera import detect_ball
from reactive_lang.vision.interaction import R_MJ_C
from reactive_lang.vision.view import ClearView, largest_clear_rectangle, robot_camera

CAM = robot_camera()


@pytest.mark.parametrize("width", [None, 0.08, 0.03])
def test_hidden_pixels_are_exactly_the_hand_the_renderer_draws(width):
    """The ray-cast mask against MuJoCo's segmentation render of the same camera, pixel for pixel,
    with the fingers at the start opening and at two others (the mask follows the opening)."""
    model = mujoco.MjModel.from_xml_path(str(SCENE_XML))
    data = mujoco.MjData(model)
    gripper = default_spec().gripper
    for name, start in zip(gripper.joints, gripper.opening):
        data.qpos[model.joint(name).qposadr[0]] = start if width is None else width / 2
    mujoco.mj_forward(model, data)
    with mujoco.Renderer(model, CAM.height, CAM.width) as renderer:
        renderer.enable_segmentation_rendering()
        renderer.update_scene(data, "eye")
        seg = renderer.render()
    hand = model.body("hand").id
    hand_geoms = [g for g in range(model.ngeom) if hand in (model.geom_bodyid[g], model.body_parentid[model.geom_bodyid[g]])]
    drawn = np.isin(seg[..., 0], hand_geoms) & (seg[..., 1] == mujoco.mjtObj.mjOBJ_GEOM)
    assert drawn.sum() > 500  # the fingers are in view (wide open, mostly out of it)
    cam = robot_camera(width=width)
    if width is None:
        np.testing.assert_array_equal(cam.view.hidden, drawn)
    else:  # other openings: equal but for single pixels on the silhouette's edges (rasterisation)
        edge = np.zeros_like(drawn)
        edge[1:] |= drawn[1:] != drawn[:-1]
        edge[:-1] |= drawn[1:] != drawn[:-1]
        edge[:, 1:] |= drawn[:, 1:] != drawn[:, :-1]
        edge[:, :-1] |= drawn[:, 1:] != drawn[:, :-1]
        differ = cam.view.hidden != drawn
        assert not (differ & ~edge).any() and differ.sum() < 0.05 * drawn.sum()
        assert (robot_camera(width=width - 0.02).view.hidden != cam.view.hidden).sum() > 100  # it follows
    assert cam is robot_camera(width=width)  # cached per opening


def test_clear_rectangle_is_the_largest_free_one():
    """Against brute force over every rectangle of small random masks."""
    rng = np.random.default_rng(0)
    for _ in range(30):
        hidden = rng.random((7, 9)) < 0.15
        lo, hi = largest_clear_rectangle(hidden)
        (e0, f0), (e1, f1) = lo.astype(int), hi.astype(int)
        assert not hidden[f0:f1, e0:e1].any()
        best = max((r1 - r0) * (c1 - c0)
                   for r0, r1 in itertools.combinations(range(8), 2) for c0, c1 in itertools.combinations(range(10), 2)
                   if not hidden[r0:r1, c0:c1].any())
        assert (f1 - f0) * (e1 - e0) == best
    # the eye camera: the fingers take the left strip, the rest of the image is clear
    assert CAM.clear[0][0] > 30 and CAM.clear[1][0] == CAM.width
    assert not CAM.view.hidden[:, int(CAM.clear[0][0]):].any()
    full = ClearView.unobstructed(320, 240)
    np.testing.assert_array_equal(full.lo, [0, 0])
    np.testing.assert_array_equal(full.hi, [320, 240])


def _ball_at_pixel(e, f, depth=0.3):
    """A world at the scenario's start posture with the ball where the eye sees it at (e, f)."""
    world = World(Scenario())
    ws = world.state()
    world.close()
    p_c = np.array([-(e - CAM.center[0]) / CAM.focal, -(f - CAM.center[1]) / CAM.focal, 1.0]) * depth
    return World(Scenario(ball_pos=tuple(ws.eye_pos + ws.eye_rot @ R_MJ_C @ p_c)))


def test_a_ball_cut_by_a_finger_is_partial_one_beside_it_is_whole():
    e_edge = CAM.clear[0][0]
    cases = {(e_edge, 30.0): True,  # behind the top finger's edge: cut off
             (e_edge - 15.0, 120.0): False,  # between the fingers, left of the clear rectangle: whole
             (160.0, 120.0): False}
    for (e, f), partial in cases.items():
        world = _ball_at_pixel(e, f)
        image = world.render("eye", CAM.width, CAM.height)
        world.close()
        det = detect_ball(image, CAM.rim_index)
        assert det is not None and det.touches_border == partial, (e, f)
        # without the hand's silhouette the cut blob would pass for a whole ball
        if partial:
            assert not detect_ball(image).touches_border
