"""What the eye-in-hand camera can see past its own hand: the clear view.

The camera sits on the hand, and the gripper's fingers are in its field of view (two dark blocks at
the left of the image, top and bottom).  A ball behind a finger is not "in the image" although its
projection is: the campaign of docs/reliability.md lost visibility that way in every robust trial
that lost it.  The fingers are rigid with the camera, so what they hide is a fixed set of pixels,
computed here once from the robot description by casting each pixel's ray against the geoms welded
to the camera's body (their bounding boxes, clipped at the renderer's near plane, as the renderer
draws them).  The visibility constraint keeps the ball inside the largest clear rectangle of the
image; the detector calls a blob that touches the hand's silhouette partial, like one at the border.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from reactive_lang.mjgl import mujoco
import numpy as np

from reactive_lang.robot.spec import RobotSpec, default_spec
from reactive_lang.vision.interaction import R_MJ_C, CameraModel


@dataclass(frozen=True)
class ClearView:
    """The pixels the camera's own hand hides, and the clear rectangle that avoids them.

    Attributes:
        hidden: (H, W) bool, True where a pixel's ray meets the hand (row 0 at the top).
        lo, hi: the clear rectangle's corners (e, f) [px] in continuous image coordinates (pixel
            edges), each (2,): the largest axis-aligned rectangle of the image free of hidden pixels.
        rim: (H, W) bool, the pixels next to a hidden one or on the image border: a blob reaching
            them may be cut off.
    """

    hidden: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    rim: np.ndarray

    @staticmethod
    def unobstructed(width: int, height: int) -> "ClearView":
        """The whole image clear (a camera that sees nothing of its mount)."""
        return _view(np.zeros((height, width), bool))


def _view(hidden: np.ndarray) -> ClearView:
    if hidden.any():
        lo, hi = largest_clear_rectangle(hidden)
    else:  # the whole image (without the ~0.1 s search)
        lo, hi = np.zeros(2), np.array([float(hidden.shape[1]), float(hidden.shape[0])])
    rim = hidden.copy()
    rim[1:, :] |= hidden[:-1, :]
    rim[:-1, :] |= hidden[1:, :]
    rim[:, 1:] |= hidden[:, :-1]
    rim[:, :-1] |= hidden[:, 1:]
    rim[[0, -1], :] = True
    rim[:, [0, -1]] = True
    for a in (lo, hi, hidden, rim):
        a.flags.writeable = False
    return ClearView(hidden, lo, hi, rim)


def largest_clear_rectangle(hidden: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The largest-area axis-aligned rectangle of False pixels (the maximal-rectangle algorithm:
    per row, the largest rectangle under the histogram of clear run heights, with a stack).

    Args:
        hidden: (H, W) bool.

    Returns:
        (lo, hi): the rectangle's pixel-edge corners (e, f) [px], each (2,) float.

    Raises:
        ValueError: every pixel is hidden.
    """
    H, W = hidden.shape
    heights = np.zeros(W, int)
    best, box = 0, None
    for row in range(H):
        heights = np.where(hidden[row], 0, heights + 1)
        stack: list[int] = []
        for col in range(W + 1):
            h = heights[col] if col < W else 0
            while stack and heights[stack[-1]] >= h:
                top = stack.pop()
                left = stack[-1] + 1 if stack else 0
                area = int(heights[top]) * (col - left)
                if area > best:
                    best, box = area, (left, row + 1 - int(heights[top]), col, row + 1)
            stack.append(col)
    if box is None:
        raise ValueError("the camera's view is entirely hidden by the hand")
    return np.array(box[:2], float), np.array(box[2:], float)


def hand_mask(model: mujoco.MjModel, camera: str, width: int, height: int, focal: float) -> np.ndarray:
    """Pixels whose ray meets a visible geom welded to the camera's body.

    Each geom counts as its bounding box (MuJoCo's ``geom_aabb``: exact for boxes, conservative for
    other shapes); a hit counts only beyond the renderer's near plane (``znear · extent``), which
    clips what is nearer.  Pixel centres sit at +0.5 (``vision/interaction.py`` convention).

    Args:
        model: the MuJoCo model holding the camera (the scene).
        camera: the camera's name; width, height [px]; focal: λ [px].

    Returns:
        (H, W) bool.
    """
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    mujoco.mj_camlight(model, data)
    cam = model.camera(camera).id
    weld = model.body_weldid[model.cam_bodyid[cam]]
    R_c = data.cam_xmat[cam].reshape(3, 3) @ R_MJ_C  # world_R_C, paper's camera frame
    o_c = data.cam_xpos[cam]
    e = np.arange(width) + 0.5
    f = np.arange(height) + 0.5
    E, F = np.meshgrid(e, f)
    # rays with unit depth (z_C = 1): the ray parameter is the depth
    rays_c = np.stack([-(E - 0.5 * width) / focal, -(F - 0.5 * height) / focal, np.ones_like(E)], -1)
    znear = float(model.vis.map.znear * model.stat.extent)
    hidden = np.zeros((height, width), bool)
    for g in range(model.ngeom):
        if model.body_weldid[model.geom_bodyid[g]] != weld or model.geom_rgba[g, 3] <= 0 or model.geom_group[g] > 2:
            continue
        R_g = data.geom_xmat[g].reshape(3, 3)
        center, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
        # rays in the geom's frame: origin o, direction d
        o = R_g.T @ (o_c - data.geom_xpos[g]) - center
        d = rays_c @ (R_g.T @ R_c).T
        with np.errstate(divide="ignore", invalid="ignore"):
            t1 = (-half - o) / d
            t2 = (half - o) / d
        inside = np.abs(o) <= half  # a ray parallel to a slab: inside it or never
        t1 = np.where(d == 0, np.where(inside, -np.inf, np.inf), t1)
        t2 = np.where(d == 0, np.where(inside, np.inf, -np.inf), t2)
        t_in = np.maximum(np.minimum(t1, t2).max(-1), znear)
        t_out = np.maximum(t1, t2).min(-1)
        hidden |= t_in <= t_out
    return hidden


def _camera(model: mujoco.MjModel, camera: str) -> CameraModel:
    k = model.camera(camera).id
    width, height = (int(x) for x in model.cam_resolution[k])
    cam = CameraModel(width, height, float(model.cam_fovy[k]), camera)
    return replace(cam, view=_view(hand_mask(model, camera, width, height, cam.focal)))


#: Finger openings closer than this share one clear view (``robot_camera``'s cache) [m].
OPENING_STEP_M = 1e-3


def robot_camera(spec: RobotSpec | None = None, width: float | None = None) -> CameraModel:
    """The robot's eye-in-hand camera: its resolution and field of view, and the clear view past
    the hand with the fingers at an opening (from the robot's own model with the fingers welded
    there, ``robot.loader.fingers_welded``; computed once per spec and opening, ~0.1 s each).

    Args:
        spec: the robot (default: the project's own arm).
        width: the opening between the pads [m] (None: the start opening, ``gripper.opening``),
            shared equally by the fingers, rounded to ``OPENING_STEP_M``; ignored for a gripper the
            plant holds welded.

    Raises:
        ValueError: the robot has no camera.
    """
    from reactive_lang.robot.loader import fingers_welded

    spec = spec or default_spec()
    if spec.camera is None:
        raise ValueError(f"robot '{spec.name}' has no camera")
    g = spec.gripper
    if width is None or g is None or not g.actuated:
        key, opening = "camera_model", None
    else:
        steps = int(round(width / OPENING_STEP_M))
        key = f"camera_model@{steps}"
        k = len(g.joints)
        opening = tuple(min(max(steps * OPENING_STEP_M / k, lo), hi) for lo, hi in zip(g.lower, g.upper))
    cam = spec.cached(key)
    if cam is None:
        cam = spec.keep(key, _camera(fingers_welded(spec, opening), spec.camera.name))
    return cam
