"""Line of sight through the arm's own geometry (the reason named when visibility is lost)."""

import numpy as np

from reactive_lang.robot.sight import LineOfSight
from reactive_lang.sim.scenario import Scenario
from reactive_lang.sim.world import World
from reactive_lang.vision.interaction import to_camera


def test_a_point_behind_the_arm_is_hidden_and_the_world_agrees():
    """Postures where the camera looks back at the arm (as after a long push), the object on the ray
    through a link's joint origin, before and beyond it: the robot's geometry and the simulator's
    own line of sight (the scene, ground truth) agree whether the arm hides it."""
    sight = LineOfSight()
    rng = np.random.default_rng(0)
    cam = sight.model.camera("eye").id
    hidden = seen = 0
    for _ in range(400):
        q = rng.uniform(sight.model.jnt_range[:7, 0], sight.model.jnt_range[:7, 1])
        sight.blocker(q, np.zeros(3))  # poses at q
        eye, rot = sight.data.cam_xpos[cam].copy(), sight.data.cam_xmat[cam].reshape(3, 3).copy()
        for link in ("link2", "link3"):
            center = sight.data.xpos[sight.model.body(link).id].copy()
            p = to_camera(eye, rot, center)
            if p[2] < 0.3 or np.max(np.abs(p[:2] / p[2])) > 0.4:  # in the middle of the view, 30 cm away
                continue
            for k in (0.4, 1.5):
                ball = eye + k * (center - eye)
                world = World(Scenario(q0=tuple(q), ball_pos=tuple(ball)))
                truth = world.state().ball_occluded
                world.close()
                assert (sight.blocker(q, ball, 0.03) is not None) == truth, (q, k)
                hidden += truth
                seen += not truth
    assert hidden >= 3 and seen >= 1
    # straight ahead of the camera at the start posture, 30 cm out: nothing of the arm in between
    q0 = np.array(Scenario().q0)
    sight.blocker(q0, np.zeros(3))
    ahead = sight.data.cam_xpos[cam] + sight.data.cam_xmat[cam].reshape(3, 3) @ np.array([0.0, 0.0, -0.3])
    assert sight.blocker(q0, ahead, 0.03) is None
    assert sight.blocker(q0, sight.data.cam_xpos[cam] - (ahead - sight.data.cam_xpos[cam]), 0.03) is None  # behind
