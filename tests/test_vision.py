"""Eye-in-hand vision: projection model against rendered images, interaction matrix, visibility."""

import numpy as np

from reactive_lang.robot.spec import default_spec

from conftest import run_source
from reactive_lang.sim.scenario import Occlusion, Scenario
from reactive_lang.sim.world import World
from reactive_lang.vision.camera import CameraPipeline, Detection, detect_ball
from reactive_lang.vision.interaction import CameraModel, camera_rotation, feature_kinematics, project, sphere_extent, to_camera

CAM = CameraModel()
BALL = np.array([0.45, 0.05, 0.05])


def random_states(robot, n, seed):
    rng = np.random.default_rng(seed)
    base = np.array([0, -0.785, 0, -2.356, 0, 1.571, 0.785])
    for _ in range(n):
        yield base + rng.normal(0, 0.12, 7), rng.normal(0, 0.5, 7)


def test_feature_jacobian_P_its_rate_and_the_depth_against_finite_differences(robot):
    h = 1e-6
    for q, qd in random_states(robot, 10, 0):
        eye = robot.snapshot(q, qd).frame("eye")
        p_c = camera_rotation(eye).T @ (BALL - eye.pos)
        fk = feature_kinematics(CAM, eye, qd, p_c)
        f = lambda qq: project(CAM, robot.snapshot(qq, qd).frame("eye"), BALL)[0]
        P_fd = np.array([(f(q + h * e) - f(q - h * e)) / (2 * h) for e in np.eye(7)]).T
        np.testing.assert_allclose(fk.P, P_fd, atol=1e-5 * max(1.0, np.abs(P_fd).max()))
        np.testing.assert_allclose(fk.rate, P_fd @ qd, atol=1e-4)
        # Ṗq̇: second derivative of the projection along q(t) = q + t q̇
        h2 = 1e-4
        acc = (f(q + h2 * qd) - 2 * f(q) + f(q - h2 * qd)) / h2**2
        np.testing.assert_allclose(fk.pdot_qdot, acc, rtol=1e-4, atol=1e-2)
        # the point's depth: Pz, ż and z̈ at q̈ = 0 (the visibility rows use them for the growing radius)
        z = lambda qq: project(CAM, robot.snapshot(qq, qd).frame("eye"), BALL)[1]
        Pz_fd = np.array([(z(q + h * e) - z(q - h * e)) / (2 * h) for e in np.eye(7)])
        np.testing.assert_allclose(fk.Pz, Pz_fd, atol=1e-7)
        assert abs(fk.depth_rate - Pz_fd @ qd) < 1e-6
        zacc = (z(q + h2 * qd) - 2 * z(q) + z(q - h2 * qd)) / h2**2
        assert abs(fk.depth_acc - zacc) < 1e-4 * max(1.0, abs(zacc))


def test_projection_matches_the_opencv_centroid_on_rendered_images(robot):
    errors, extent_errors = [], []
    for i, (q, _) in enumerate(random_states(robot, 25, 1)):
        world = World(Scenario(q0=tuple(q), ball_pos=tuple(BALL)))
        det = detect_ball(world.render("eye", CAM.width, CAM.height))
        eye = robot.snapshot(q, np.zeros(7)).frame("eye")
        xi, depth = project(CAM, eye, BALL)
        world.close()
        if det is None or det.touches_border or depth <= 0:
            continue
        errors.append(np.linalg.norm(det.center - xi))
        # the exact silhouette box (the ground truth of the image margin) against the blob's
        lo, hi = sphere_extent(CAM, to_camera(eye.pos, eye.rot, BALL), Scenario().ball_radius)
        extent_errors.append(np.max(np.abs(np.concatenate([lo - det.lo, hi - det.hi]))))
    assert len(errors) >= 15
    assert np.median(errors) <= 1.5
    assert np.median(extent_errors) <= 2.0


def test_object_is_located_from_one_picture(robot):
    q = np.array([0, -0.785, 0, -2.356, 0, 1.571, 0.785])
    world = World(Scenario(ball_pos=tuple(BALL)))
    pipe = CameraPipeline(lambda: world.render("eye"), CAM, 0.03, 30, 0.0, 0.0, np.random.default_rng(0))
    est = pipe.snapshot_now(0.0, robot.snapshot(q, np.zeros(7)).frame("eye"))
    assert np.linalg.norm(est - BALL) < 0.015


def test_visibility_keeps_the_ball_in_the_image():
    """Moving 35 cm sideways would carry the ball out of the image: with \\visibility it stays."""
    move = "MoveTo pose(0.30, -0.35, 0.45) with \\timeout=8s"
    free, free_res, _ = run_source(move + ";")
    kept, kept_res, kept_sum = run_source(move + " \\visibility;")
    assert free_res.status == "completed"
    free_margin = free.log.column("image_margin_true_px")
    assert np.min(free_margin) < 0  # without the constraint the ball leaves the image
    margin = kept.log.column("image_margin_true_px")
    assert np.all(margin > 0)  # with it, the whole ball stays in view all along ...
    # ... at the price of the target: held at the image border (the re-planned straight approach
    # runs into it and slides off, back and forth) until declared blocked after 5 s without progress
    assert kept_res.statements[0].status == "blocked"
    det = kept.log.column("features")
    assert np.all(np.isfinite(det[-50:]))


def test_occlusion_ends_the_run_with_visibility_lost():
    sc = Scenario(occlusions=(Occlusion(start=0.3, duration=1.0),))
    session, result, summary = run_source("MoveTo pose(0.40, 0.05, 0.35) with \\visibility \\speed<=0.1;", sc)
    assert result.status == "failed" and result.reason.endswith("visibility lost")
    kinds = [e["kind"] for e in summary["events"]]
    assert "occlusion" in kinds
    assert 0.3 + 0.1 <= session.t <= 0.3 + 0.1 + 0.2  # lost for longer than 0.1 s, then failed


def test_dropped_and_corrupt_frames_are_logged_not_fatal(robot):
    world = World(Scenario(ball_pos=tuple(BALL)))
    frames = iter([world.render("eye"), np.zeros((0, 0, 3), np.uint8), None, world.render("eye")])
    pipe = CameraPipeline(lambda: next(frames), CAM, 0.03, 250, 0.0, 0.0, np.random.default_rng(0))
    eye = robot.snapshot(world.scenario.start_posture(world.spec.home), np.zeros(7)).frame("eye")
    outs = [pipe.update(k * 0.004, eye) for k in range(4)]
    assert outs[0] is not None and outs[0].fully_visible
    assert outs[1] is not None and not outs[1].fully_visible  # the last estimate is extrapolated
    assert pipe.dropped == 2 and [e[1] for e in pipe.events] == ["frame_dropped", "frame_dropped"]
    assert outs[3].fully_visible


def test_detector_rejects_images_without_the_ball():
    assert detect_ball(np.full((240, 320, 3), 128, np.uint8)) is None
    assert detect_ball(np.zeros((0, 0, 3), np.uint8)) is None
    img = np.full((240, 320, 3), 128, np.uint8)
    img[100:120, 0:15] = (255, 110, 0)  # an orange blob cut by the left border
    det = detect_ball(img)
    assert isinstance(det, Detection) and det.touches_border


def test_async_frames_show_the_capture_instant_and_match_synchronous_ones():
    """The render thread rasterises the state at submission even when the physics has moved on,
    and a pipeline fed with futures (latency 50 ms) measures exactly what a synchronous one does."""
    from reactive_lang.mjgl import mujoco

    from reactive_lang.vision.camera import examine

    world = World(Scenario(ball_pos=tuple(BALL)))
    before = world.render("eye")
    future = world.render_async("eye")
    world.data.qpos[0] += 0.2  # the arm turns before the thread gets to the frame
    mujoco.mj_forward(world.model, world.data)
    np.testing.assert_array_equal(future.result(), before)
    assert not np.array_equal(world.render("eye"), before)

    def run(render):
        w = World(Scenario(ball_pos=tuple(BALL), pixel_noise_px=1.0))
        pipe = CameraPipeline(lambda: render(w), CAM, 0.03, 30, 0.05, 1.0, np.random.default_rng(3))
        from reactive_lang.robot.model import RobotModel

        robot = RobotModel()
        out = []
        for k in range(120):  # the arm swings; 0.48 s of frames, each delivered 50 ms late
            w.data.qpos[0] = 0.3 * np.sin(2.0 * k * 0.004)
            mujoco.mj_forward(w.model, w.data)
            feats = pipe.update(k * 0.004, robot.snapshot(w.data.qpos[:7].copy(), np.zeros(7)).frame("eye"))
            out.append(np.full(2, np.nan) if feats is None else feats.xi)
        w.close()
        return np.array(out), pipe.frames

    sync, frames = run(lambda w: w.render("eye"))
    asynchronous, _ = run(lambda w: w.render_async("eye", then=examine))
    assert frames >= 14 and np.isfinite(sync[-1]).all()
    np.testing.assert_array_equal(asynchronous, sync)
    world.close()


def test_silhouette_edges_and_their_derivatives_against_finite_differences():
    """The visibility rows' edges: values equal sphere_extent's, gradients and Hessians equal
    central differences, and the row kinematics s̈ = ∇s·(M u + p̈₀) + ṗᵀ∇²s ṗ match the edge's
    second derivative along a joint trajectory (u = 0) of the real arm."""
    from reactive_lang.vision.interaction import silhouette_edges

    R, lam = 0.03, CAM.focal
    out, o1, o2 = np.empty((2, 6)), np.empty((2, 6)), np.empty((2, 6))
    h = 1e-6
    for a, Z in [(0.0, 0.3), (0.12, 0.25), (-0.2, 0.15), (0.05, 0.08)]:
        silhouette_edges(a, Z, R, lam, out)
        lo, hi = sphere_extent(CAM, np.array([a, 0.0, Z]), R)
        assert abs(out[0, 0] + CAM.center[0] - lo[0]) < 1e-9 and abs(out[1, 0] + CAM.center[0] - hi[0]) < 1e-9
        for k in range(2):
            f = lambda aa, zz: (silhouette_edges(aa, zz, R, lam, o1), o1[k, 0])[1]
            g = lambda aa, zz: (silhouette_edges(aa, zz, R, lam, o2), o2[k, 1:3].copy())[1]
            grad = [(f(a + h, Z) - f(a - h, Z)) / (2 * h), (f(a, Z + h) - f(a, Z - h)) / (2 * h)]
            np.testing.assert_allclose(out[k, 1:3], grad, rtol=1e-6, atol=1e-3)
            ga = (g(a + h, Z) - g(a - h, Z)) / (2 * h)
            gz = (g(a, Z + h) - g(a, Z - h)) / (2 * h)
            np.testing.assert_allclose(out[k, 3:6], [ga[0], ga[1], gz[1]], rtol=1e-5, atol=1.0)
    # the rows' kinematics on the real arm: along q(t) = q + t q̇ (u = 0) the edges' rates and
    # accelerations are E q̇ and s̈₀
    from reactive_lang.control.constraints.visibility import edge_kinematics
    from reactive_lang.robot.model import RobotModel

    robot = RobotModel()
    checked = 0
    for q, qd in random_states(robot, 12, 7):
        eye = robot.snapshot(q, qd).frame("eye")
        p_c = camera_rotation(eye).T @ (BALL - eye.pos)
        if p_c[2] < 0.1:
            continue

        def edges(qq):
            e = robot.snapshot(qq, qd).frame("eye")
            lo, hi = sphere_extent(CAM, camera_rotation(e).T @ (BALL - e.pos), R)
            return np.array([lo[0], hi[0], lo[1], hi[1]])

        E, s, sd, s0 = np.empty((4, 7)), np.empty(4), np.empty(4), np.empty(4)
        edge_kinematics(eye.rot, eye.jac, eye.jdot_qdot, qd, p_c, R, CAM.focal, CAM.width, CAM.height, E, s, sd, s0)
        h2 = 1e-4
        ep, e0, em = edges(q + h2 * qd), edges(q), edges(q - h2 * qd)
        np.testing.assert_allclose(s, e0, atol=1e-9)
        np.testing.assert_allclose(sd, (ep - em) / (2 * h2), rtol=1e-5, atol=1e-3)
        np.testing.assert_allclose(E @ qd, sd, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(s0, (ep - 2 * e0 + em) / h2**2, rtol=1e-3, atol=0.5)
        checked += 1
    assert checked >= 5


def test_the_spheres_centre_is_found_where_the_blobs_centroid_is_off():
    """Off-axis and near, a sphere's image is an ellipse whose centroid lies outwards of the
    centre's projection (6 px at 12 cm): sphere_from_blob solves the exact model for the centre.
    Rendered images at the start posture, the ball placed where the eye sees it at (e, f)."""
    from reactive_lang.vision.camera import sphere_from_blob
    from reactive_lang.vision.interaction import R_MJ_C
    from reactive_lang.vision.view import robot_camera

    cam = robot_camera()
    w0 = World(Scenario())
    ws = w0.state()
    w0.close()
    for depth, e, f in ((0.12, 250, 120), (0.2, 250, 120), (0.2, 160, 60), (0.4, 160, 120)):
        p = np.array([-(e - cam.center[0]) / cam.focal, -(f - cam.center[1]) / cam.focal, 1.0]) * depth
        world = World(Scenario(ball_pos=tuple(ws.eye_pos + ws.eye_rot @ R_MJ_C @ p)))
        det = detect_ball(world.render("eye", cam.width, cam.height), cam.rim_index)
        world.close()
        assert det is not None and not det.touches_border
        est = sphere_from_blob(cam, det, 0.03)
        xi = cam.center - cam.focal * est[:2] / est[2]
        centroid_err, err = np.linalg.norm(det.center - (e, f)), np.linalg.norm(xi - (e, f))
        # measured: centroid 6.3 / 2.8 / 2.3 / 0.25 px off, the centre's estimate 0.4 / 0.7 / 1.1 / 0.24
        # (what remains is the shading: the threshold loses more of the ball's dark side)
        assert err <= 1.5 and (centroid_err < 1.0 or err <= 0.5 * centroid_err), (depth, e, f, err, centroid_err)
        assert abs(np.linalg.norm(est) - depth * np.linalg.norm(p / depth)) < 0.01  # distance [m]


def test_visibility_is_released_for_good_once_the_object_is_near(robot):
    """At the end of a grasp the depth estimate hovers around ``near``: rows switched back on after
    the arm moved unconstrained would find the ball past the border (unrecoverable).  Once nearer
    than ``near`` the rows stay free for the statement; a fresh statement's constraint starts held."""
    from reactive_lang.control.constraints import RowContext, RunState
    from reactive_lang.control.constraints.visibility import Visibility
    from reactive_lang.control.qp import Block
    from reactive_lang.vision.camera import Features

    snap = robot.snapshot(Scenario().start_posture(default_spec().home), np.zeros(7))
    vis = Visibility(CAM, near_m=0.12)
    block = Block(np.zeros((4, 7)), np.zeros(4), np.zeros(4))

    def rows_at(depth, run):
        p_c = np.array([0.0, 0.0, depth])
        feats = Features(CAM.center.copy(), depth, p_c, True, 0.0, True)
        vis.fill(RowContext(snap, 0.004, np.zeros(7), features={"ball": feats}, run=run), block)
        return np.isfinite(block.lo).any() or np.isfinite(block.hi).any()

    statement = RunState()  # the statement's latches (the runner passes them every cycle)
    assert rows_at(0.30, statement)  # held
    assert not rows_at(0.11, statement)  # near: released
    assert not rows_at(0.13, statement) and not rows_at(0.30, statement)  # and stays released
    assert rows_at(0.13, RunState())  # the next statement's constraint starts held


def _whole_image_detection(img, rim_index):
    """The detector's figures from a labelling of the whole image (the reference the detector's
    labelling of its colour's box only must equal): centroid, box, area, cut off."""
    import cv2

    hsv = cv2.cvtColor(img, cv2.COLOR_RGB2HSV)
    mask = cv2.inRange(hsv, np.array([5, 120, 80], np.uint8), np.array([25, 255, 255], np.uint8))
    n, labels, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if n < 2:
        return None
    k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    x, y, w, h, area = (int(v) for v in stats[k])
    return centroids[k] + 0.5, (x, y, x + w, y + h), area, bool(np.any(labels.ravel()[rim_index] == k))


def test_the_detector_labels_its_colours_box_only_and_finds_what_a_whole_image_labelling_does():
    """The regions are labelled in the box bounding the colour's pixels (performance): several
    blobs at odd offsets, two of the same area, some on the rim, give the whole image's answer to
    the bit."""
    import cv2

    rng = np.random.default_rng(3)
    found = 0
    for _ in range(60):
        img = np.full((240, 320, 3), 90, np.uint8)
        for _ in range(rng.integers(1, 5)):  # triangles: centroids that are not half pixels
            corner = rng.integers([-5, -5], [320, 240])
            cv2.fillPoly(img, [(corner + rng.integers(-15, 15, (3, 2))).astype(np.int32)], (255, 110, 0))
        if rng.random() < 0.3:  # two blobs of one area, the later one in raster order larger in x
            img[201:211, 11:21] = img[21:31, 291:301] = (255, 110, 0)
        rim = np.flatnonzero(rng.random(240 * 320) < 0.05)
        det, ref = detect_ball(img, rim), _whole_image_detection(img, rim)
        if ref is None or ref[2] < 4:
            assert det is None
            continue
        found += 1
        center, box, area, touches = ref
        assert np.array_equal(det.center, center) and det.area == area and det.touches_border == touches
        assert np.array_equal(np.concatenate([det.lo, det.hi]), np.array(box, float))
    assert found > 40
