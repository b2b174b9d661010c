"""Line of sight through the arm's own geometry (the reason named when visibility is lost)."""

from pathlib import Path

import numpy as np

from reactive_lang.robot.spec import default_spec

from reactive_lang.robot.sight import LineOfSight
from reactive_lang.sim.scenario import Scenario
from reactive_lang.sim.world import World
from reactive_lang.vision.interaction import to_camera

ROOT = Path(__file__).resolve().parents[1]  # the checkout: tests run from any directory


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
    q0 = Scenario().start_posture(default_spec().home)
    sight.blocker(q0, np.zeros(3))
    ahead = sight.data.cam_xpos[cam] + sight.data.cam_xmat[cam].reshape(3, 3) @ np.array([0.0, 0.0, -0.3])
    assert sight.blocker(q0, ahead, 0.03) is None
    assert sight.blocker(q0, sight.data.cam_xpos[cam] - (ahead - sight.data.cam_xpos[cam]), 0.03) is None  # behind


def test_closest_points_of_segments_against_brute_force():
    """The sight segment's distance to a capsule axis (``sight_kinematics``'s d, from the closest
    points' parameters) against a brute-force minimum over both segments."""
    from reactive_lang.control.constraints.sight import SIGHT_WORK, sight_kinematics

    rng = np.random.default_rng(1)
    grid = np.linspace(0.0, 1.0, 401)
    n = 1
    pos, rot = np.zeros((1, 3)), np.eye(3)[None].copy()
    jac, jdqd, qd = np.zeros((1, 6, n)), np.zeros((1, 6)), np.zeros(n)
    body, out_e = np.zeros(1, np.int64), np.empty(n)
    for _ in range(200):
        p0, p1, q0, q1 = rng.normal(0, 0.3, (4, 3))
        if rng.random() < 0.2:
            q1 = q0 + 0.5 * (p1 - p0)  # parallel
        d, _, _, s = sight_kinematics(p0, np.zeros((6, n)), np.zeros(6), p1, pos, rot, jac, jdqd, qd, body,
                                      q0[None], q1[None], 0, out_e, np.empty((SIGHT_WORK, 3)))
        assert 0.0 <= s <= 1.0
        X = p0 + grid[:, None] * (p1 - p0)
        Y = q0 + grid[:, None] * (q1 - q0)
        brute = np.min(np.linalg.norm(X[:, None] - Y[None], axis=2))
        assert d <= brute + 1e-9 and d >= brute - 2e-3 * np.linalg.norm(p1 - p0 + q1 - q0)


def test_sight_row_rates_against_finite_differences(robot):
    """ḋ = E q̇ for every link capsule's distance to the sight segment, at random states, and d̈ at
    u = 0 close to the second difference (the closest points' sliding is neglected)."""
    from reactive_lang.control.constraints.sight import SIGHT_WORK, sight_kinematics
    from reactive_lang.robot.geometry import sight_capsules
    from reactive_lang.robot.model import DEFAULT_FRAMES

    LINK_FRAMES = default_spec().sight_links
    frames = DEFAULT_FRAMES + LINK_FRAMES
    names, body, a, b, _ = sight_capsules(default_spec())
    assert len(names) == 10  # base cylinder and the capsules of links 1-6
    ball = np.array([0.3, -0.6, 0.2])
    rng = np.random.default_rng(0)

    def row(q, qd, k):
        s = robot.snapshot(q, qd, frames)
        e, rows = s.index("eye"), [s.index(f) for f in LINK_FRAMES]
        E = np.empty(7)
        out = sight_kinematics(s.pos[e], s.jac[e], s.jdot_qdot[e], ball, s.pos[rows], s.rot[rows], s.jac[rows],
                               s.jdot_qdot[rows], s.qd, body, a, b, k, E, np.empty((SIGHT_WORK, 3)))
        return out, E

    errors = []
    for _ in range(10):
        q = rng.uniform(robot.limits.q_min + 0.2, robot.limits.q_max - 0.2)
        qd = rng.normal(0, 0.5, 7)
        for k in range(len(names)):
            (d, _, drift, _), E = row(q, qd, k)
            h = 1e-6
            fd = (row(q + h * qd, qd, k)[0][0] - row(q - h * qd, qd, k)[0][0]) / (2 * h)
            assert abs(E @ qd - fd) < 1e-6  # the QP row itself
            h2 = 1e-4
            acc = (row(q + h2 * qd, qd, k)[0][0] - 2 * d + row(q - h2 * qd, qd, k)[0][0]) / h2**2
            errors.append(abs(drift - acc))
    assert np.median(errors) < 0.05  # m/s² (measured 0.03; q̇ ~ 0.5 rad/s)


def test_the_arm_no_longer_comes_between_camera_and_ball():
    """The campaign trial (kinematic extrapolation, seed 94) in which a push turned the hand back
    and link4 hid the ball, with the line-of-sight rows: completed, the true line of sight never
    blocked while visibility was held."""

    from reactive_lang.runtime.sweep import TrialSpec, run_trial
    from reactive_lang.sim.scenario import load_scenario

    source = (ROOT / "programs/paper_grasp.rl").read_text()
    row = run_trial(TrialSpec(source, "paper_grasp.rl", load_scenario(ROOT / "programs/scenarios/paper_push_kinematic.toml"),
                              94, False))
    assert row["status"] == "completed", row["reason"]
    assert row["occluded_s"] == 0.0 and row["image_px"] > 0


def test_release_latch_lives_in_the_run_state_and_fill_order_does_not_matter(robot):
    """Issue 15 item 3: the families hold no run state.  The line-of-sight rows follow the
    visibility release whether they are filled before or after the visibility rows; the latch is
    the statement's ``RunState``: a fresh one starts held, the families unchanged."""
    from reactive_lang.control.constraints import RowContext, RunState
    from reactive_lang.control.constraints.sight import Sight
    from reactive_lang.control.constraints.visibility import Visibility
    from reactive_lang.control.qp import Block
    LINK_FRAMES = default_spec().sight_links
    from reactive_lang.robot.model import DEFAULT_FRAMES
    from reactive_lang.vision.camera import Features
    from reactive_lang.vision.interaction import CameraModel

    cam = CameraModel()
    snap = robot.snapshot(Scenario().start_posture(default_spec().home), np.zeros(7), DEFAULT_FRAMES + LINK_FRAMES)
    vis = Visibility(cam, near_m=0.12)
    sight = Sight(vis, 0.03)
    vis_block = Block(np.zeros((4, 7)), np.zeros(4), np.zeros(4))
    sight_block = Block(np.zeros((len(sight.names), 7)), np.zeros(len(sight.names)), np.zeros(len(sight.names)))

    def active(block):
        return bool(np.isfinite(block.lo).any() or np.isfinite(block.hi).any())

    def fill(run, depth, sight_first):
        feats = Features(cam.center.copy(), depth, np.array([0.0, 0.0, depth]), True, 0.0, True)
        ctx = RowContext(snap, 0.004, np.zeros(7), features={"ball": feats}, run=run)
        order = (sight, vis) if sight_first else (vis, sight)
        for family in order:
            family.fill(ctx, sight_block if family is sight else vis_block)
        return active(vis_block), active(sight_block)

    for sight_first in (False, True):
        run = RunState()
        assert fill(run, 0.30, sight_first) == (True, True)  # held
        assert fill(run, 0.11, sight_first) == (False, False)  # near: both released, in either order
        assert fill(run, 0.30, sight_first) == (False, False)  # and stay released for the statement
        assert run.is_released("visibility")
        assert fill(RunState(), 0.30, sight_first) == (True, True)  # the next statement: held again
