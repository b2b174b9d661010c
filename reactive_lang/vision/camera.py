"""Eye-in-hand camera: MuJoCo renders ``eye``, OpenCV finds each object in the pixels by its colour.

One pipeline follows one object (its ``ObjectLook``: colour, shape, size): the largest region of
its colour (``HUE_RANGES``) is the object.  A sphere's centre comes from the region's centroid and
area (``sphere_from_blob``).  A box's or an upright cylinder's from its top face, the brightest part
of the region under the scene's overhead light: its pixels are laid back on the plane of the top,
half its height above the centre (``solid_from_blob``), at the height where it rests (where the
scene put it, or let go), unless the face's apparent size against its known size puts it
elsewhere (``seen_top_height``: a box on a box, or lifted, by other means); a box's yaw is the
direction of its top face's long side there (``cv2.minAreaRect``; the same on any horizontal
plane, ``world_yaw``, ``CameraPipeline.yaw``).

Frames are taken at the scenario's rate (30 Hz) and their detections become available after its
latency.  Between frames the features are extrapolated to the control rate, two ways:

* ``kinematic`` (default): each detection is back-projected (centroid + depth from the apparent
  size) through the camera pose *at capture time* into a world point, which is projected through
  the current camera pose every cycle — exact for a static object up to the detection error;
* ``linear`` (one reading of the paper's unspecified "simple extrapolation strategy", Section
  6.2): constant feature velocity from the last two detections, extrapolated from the capture time
  of the latest one (so the latency is bridged too), over at most ``MAX_EXTRAPOLATION_S``.  The
  two-frame difference amplifies the pixel noise by √2·h/Δt (h up to ~90 ms past a 33 ms frame
  pair: σ 1.5 px becomes ~6 px), so its error exceeds a declared Δ of 8 px in most pushed trials
  of the Monte Carlo campaign (docs/reliability.md); the kinematic one stays within it.

The visibility constraint takes the feature rates as ξ̇ = P q̇ from the interaction matrix.
No ground truth reaches the controller: only what the detector measured.
"""

from __future__ import annotations

import math
from collections import deque
from concurrent.futures import Future
from dataclasses import dataclass, field
from typing import Callable, Protocol

import numpy as np

from reactive_lang.jit import njit
from reactive_lang.robot.model import FrameState
from reactive_lang.vision.interaction import CameraModel, camera_rotation, project, sphere_extent

#: HSV range of the orange ball (OpenCV hue 0-180).
ORANGE_LO = np.array([5, 120, 80], np.uint8)
ORANGE_HI = np.array([25, 255, 255], np.uint8)
#: Each object colour's HSV ranges (OpenCV hue 0-180; saturation and value as the ball's), one
#: or two (red wraps around hue 0); the names are ``sim.scenario.COLORS``'.
HUE_RANGES: dict[str, tuple[tuple[int, int], ...]] = {
    "red": ((0, 4), (170, 180)), "orange": ((5, 25),), "yellow": ((26, 36),), "green": ((40, 80),),
    "cyan": ((82, 100),), "blue": ((101, 126),), "purple": ((130, 165),),
}
#: A box's or cylinder's top face: its region's pixels at least this fraction of its brightest
#: value (the sides, lit at grazing incidence, are darker).
TOP_FACE_VALUE = 0.92


class ObjectLook(Protocol):
    """What the camera knows of an object (``sim.scenario.SceneObject`` is one)."""

    name: str
    shape: str  # sphere | box | cylinder
    size: tuple[float, ...]  # radius | half-sizes | (radius, half-height) [m]
    color: str  # a key of HUE_RANGES
    pos: tuple[float, float, float]  # where the scene put it [m] (the height of a box's top)


@dataclass(frozen=True)
class Ball:
    """The default object: the orange sphere ``ball`` of this radius [m]."""

    size: tuple[float, ...] = (0.03,)
    name: str = "ball"
    shape: str = "sphere"
    color: str = "orange"
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
MIN_AREA_PX = 4.0
#: A blob this near the image of what the gripper holds may be cut off by it [px].
OCCLUDER_MARGIN_PX = 2.0
#: Linear extrapolation never reaches further than this past the latest frame [s].
MAX_EXTRAPOLATION_S = 0.2
EXTRAPOLATIONS = ("linear", "kinematic")
#: The HSV threshold drops the antialiased rim of the blob; measured on MuJoCo's renders at
#: 320×240 it is about half a pixel of radius, which biased distances by +3 % before correction.
RIM_PX = 0.5


@dataclass(slots=True)
class Detection:
    """The ball in one image.

    Attributes:
        center: blob centroid (e, f) [px]; radius: enclosing-circle radius [px].
        area: blob area [px²] (for the depth estimate).
        touches_border: the blob reaches the image border (not fully visible).
        lo, hi: the blob's bounding box (pixel edges, continuous image coordinates) [px], each (2,).
        top: a box's or cylinder's top face: its centroid (e, f) [px] (NaN for a sphere).
        top_px: a box's or cylinder's top face: its pixels' centres (e, f) [px], shape (N, 2)
            (empty for a sphere).
    """

    center: np.ndarray
    radius: float
    area: float
    touches_border: bool
    lo: np.ndarray
    hi: np.ndarray
    top: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    top_px: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))


def detect_ball(image_rgb: np.ndarray, rim_index: np.ndarray | None = None,
                look: ObjectLook | None = None) -> Detection | None:
    """Largest connected region of the object's colour: centroid, size and whether it may be cut
    off (and a box's or cylinder's top face, a box's side direction).

    Args:
        image_rgb: (H, W, 3) uint8, rows top to bottom.
        rim_index: flat indices of the pixels where a blob may be cut off (``CameraModel.rim_index``:
            the border and the edge of what the hand hides); None: the image border.
        look: the object; None: the orange ball.

    Returns:
        The detection, or None when no region of its colour of at least ``MIN_AREA_PX`` pixels exists.
    """
    if image_rgb is None or image_rgb.ndim != 3 or image_rgb.size == 0:
        return None
    import cv2  # OpenCV only where an image is read: compiling a program does not load it

    return _detect(cv2.cvtColor(image_rgb, cv2.COLOR_RGB2HSV), rim_index, look)


def _detect(hsv: np.ndarray, rim_index: np.ndarray | None, look: ObjectLook | None) -> Detection | None:
    """``detect_ball`` on the image already in HSV (H, W, 3) uint8 (one conversion serves every
    object of a frame).

    The regions are labelled in the box that bounds the colour's pixels only (the rest of the image
    has none): the same regions, numbered in the same order (the box starts at even pixel
    coordinates, so OpenCV's 2×2 block scan meets them in the same order as in the whole image),
    with the same statistics once shifted back; each centroid is recomputed from its exact integer
    sum, as OpenCV computes it in the whole image, so the detection is the same to the bit.
    """
    import cv2

    color = "orange" if look is None else look.color
    mask = None
    for h_lo, h_hi in HUE_RANGES[color]:
        part = cv2.inRange(hsv, np.array([h_lo, ORANGE_LO[1], ORANGE_LO[2]], np.uint8),
                           np.array([h_hi, ORANGE_HI[1], ORANGE_HI[2]], np.uint8))
        mask = part if mask is None else mask | part
    bx, by, bw, bh = cv2.boundingRect(mask)
    if bw == 0:
        return None
    x0, y0 = bx - bx % 2, by - by % 2
    x1, y1 = bx + bw, by + bh
    n, labels, stats, centroids = cv2.connectedComponentsWithStats(mask[y0:y1, x0:x1], connectivity=8)
    if n < 2:
        return None
    k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    area = float(stats[k, cv2.CC_STAT_AREA])
    if area < MIN_AREA_PX:
        return None
    x, y, w, h = (int(stats[k, c]) for c in (cv2.CC_STAT_LEFT, cv2.CC_STAT_TOP, cv2.CC_STAT_WIDTH,
                                               cv2.CC_STAT_HEIGHT))
    x, y = x + x0, y + y0
    H, W = mask.shape
    if rim_index is None:
        touches = x <= 0 or y <= 0 or x + w >= W or y + h >= H
    else:  # the rim's pixels in the labelled box (outside it no region reaches)
        rows, cols = np.divmod(rim_index, W)
        inside = (rows >= y0) & (rows < y1) & (cols >= x0) & (cols < x1)
        touches = bool(np.any(labels[rows[inside] - y0, cols[inside] - x0] == k))
    # the centroid as OpenCV's in the whole image: its exact integer pixel sums over the area;
    # pixel centres sit at +0.5 in the continuous image coordinates of the projection model
    sums = np.rint(centroids[k] * area) + np.array([x0, y0]) * area
    center = sums / area + 0.5
    det = Detection(center, 0.5 * max(w, h), area, bool(touches), np.array([x, y], float),
                    np.array([x + w, y + h], float))
    if look is not None and look.shape != "sphere":
        _top_face(det, labels == k, hsv[y0:y1, x0:x1, 2], look, (x0, y0))
    return det


def _top_face(det: Detection, region: np.ndarray, value: np.ndarray, look: ObjectLook,
              offset: tuple[int, int] = (0, 0)) -> None:
    """Fill a box's or cylinder's ``det.top`` (and a box's ``det.top_px``) from its region (h, w)
    bool and the image's HSV value (h, w) there, the part of the image whose top left pixel is at
    ``offset`` (e, f) [px]."""
    v = value[region]
    f, e = np.nonzero(region & (value >= TOP_FACE_VALUE * float(v.max())))
    if len(e) < 3:
        return
    det.top_px = np.stack([e + offset[0], f + offset[1]], 1) + 0.5
    det.top = det.top_px.mean(0)


def sphere_from_blob(cam: CameraModel, det: Detection, ball_radius: float) -> np.ndarray:
    """The sphere's centre in the camera frame C [m], shape (3,), from the blob's centroid and area.

    A sphere seen under half-angle α (sin α = R/d), its centre off-axis by θ, projects (on the
    normalised plane z = 1) to an ellipse centred radially at r = sin θ cos θ / (cos²θ - sin²α),
    with semi-axes a = sin α cos α / (cos²θ - sin²α) (radial) and b = sin α / √(cos²θ - sin²α),
    so its area is π sin²α cos α / (cos²θ - sin²α)^1.5.  The centroid is thus not the centre's
    projection (tan θ): off-axis and near, it lies outwards by the factor cos²θ / (cos²θ - sin²α)
    (6 px at 17 cm near the image border), so both equations are solved for (θ, α), alternating
    (each in closed form or by bisection; a few rounds converge to < 1e-9).  The area gets back the
    rim the threshold drops (``RIM_PX``).
    """
    u = (det.center - cam.center) / cam.focal  # normalised centroid offset (image axes)
    r_m = float(math.hypot(u[0], u[1]))
    area = math.pi * ((math.sqrt(det.area / math.pi) + RIM_PX) / cam.focal) ** 2
    t, s2 = _sphere_angles(r_m, area)
    dist = ball_radius / math.sqrt(max(s2, 1e-18))
    direction = np.array([0.0, 0.0, 1.0])
    if r_m > 0.0:
        # paper frame C: x_C = -(e - e0)/λ z, y_C = -(f - f0)/λ z
        direction = np.array([-u[0] / r_m * t, -u[1] / r_m * t, 1.0])
    return direction / np.linalg.norm(direction) * dist


def solid_from_blob(cam: CameraModel, det: Detection, look: ObjectLook, R: np.ndarray,
                    o: np.ndarray, center_z: float | None = None) -> np.ndarray | None:
    """A box's or upright cylinder's centre in the world [m] (3,): its top face's pixels laid back
    on the plane of its top, and the centre of the smallest rectangle (box) or circle (cylinder)
    around them there is half its height above the centre (the image centroid of a face seen at a
    slant is not its centre's image: 2 mm off at 17 cm); None when the face was not seen or a ray
    does not go down to it.

    The plane is the top's where the object rests, ``center_z`` + its half-height, unless the
    face's apparent size puts it elsewhere (``seen_top_height``: a box stacked on another, or
    lifted, by other means than this pipeline knows of).

    Args:
        cam: the camera's intrinsics; det: the detection (``det.top``).
        look: the object; R, o: the camera's pose at capture, world_R_C (3, 3) and position [m] (3,).
        center_z: the height of the object's centre [m] where it rests (None: ``look.pos[2]``,
            where the scene put it).
    """
    import cv2

    if len(det.top_px) < 3:
        return None
    z = look.pos[2] if center_z is None else center_z
    half = _half_height(look)
    pts = _on_plane(cam, det.top_px, R, o, z + half)
    if pts is None:
        return None
    top = seen_top_height(cam, det, look, R, o, z + half, pts)
    if top is not None:
        z, pts = top - half, _on_plane(cam, det.top_px, R, o, top)
        if pts is None:
            return None
    xy = pts[:, :2].astype(np.float32)
    center = cv2.minAreaRect(xy)[0] if look.shape == "box" else cv2.minEnclosingCircle(xy)[0]
    return np.array([center[0], center[1], z])


def _half_height(look: ObjectLook) -> float:
    """A box's or upright cylinder's half-height [m]."""
    return float(look.size[2] if look.shape == "box" else look.size[1])


#: The top face is laid back on its resting height unless its apparent size puts it further from
#: that plane than ``height_tolerance`` of the camera's height above it (``seen_top_height``).
#: Measured on the renderer from 0.5 to 0.85 m, the size's scale is within 0.6 % for boxes and
#: 2.1 % for cylinders (whose top face's rim is shaded darker and partly missed) of the truth, with
#: 68 to 560 pixels on the face; the pixel-count term follows the boundary's quantisation (its
#: pixels' random half-pixel errors: 0.27 N^-0.75 of the scale, three of them), so that a face that
#: rests where it is believed to keeps the plane's estimate, bit for bit.
HEIGHT_SCALE_TOLERANCE = 0.02
HEIGHT_SCALE_PER_PX = 0.8


def height_tolerance(n_px: int) -> float:
    """The fraction of the camera's height above the resting plane that a top face of ``n_px``
    pixels must be seen off it to be laid back elsewhere (with 2/√N more, how far a box's sides'
    ratio may be off its own before one side counts as cut short)."""
    return HEIGHT_SCALE_TOLERANCE + HEIGHT_SCALE_PER_PX * n_px ** -0.75


def seen_top_height(cam: CameraModel, det: Detection, look: ObjectLook, R: np.ndarray, o: np.ndarray,
                    rest_top: float, pts: np.ndarray | None = None) -> float | None:
    """The height of a box's or cylinder's top face from its apparent size [m], when that differs
    from ``rest_top`` (where the face would be, resting) by more than ``height_tolerance``; None
    when it does not, or when the face looks partly hidden: the convex hull of its pixels' centres
    covers more than the pixels themselves (a hole or a notch: an object on the face, or in front
    of it), or a box's smallest rectangle about them has not its sides' ratio (a side cut short).

    Laid back on a horizontal plane of height z, the face's pixels scale about the camera's foot
    with the camera's height above it, o_z - z: a face of known area A whose laid-back area on
    the resting plane is a is at o_z - z = s (o_z - rest_top) with s = √(A / a).  The area is the
    sum of the pixels' footprints there (each pixel's parallelogram, by central differences), which
    is unbiased to a fraction of a percent on MuJoCo's renders (the smallest rectangle, resting on
    the extreme pixels, was off by up to 9 % for a small face).

    Args:
        cam: the camera's intrinsics; det: the detection (``det.top_px``).
        look: the object (its ``size``: the face's known dimensions).
        R, o: the camera's pose at capture, world_R_C (3, 3) and position [m] (3,).
        rest_top: the height of its top face where it rests [m].
        pts: the face's pixels laid back on that plane (N, 3) [m] (None: computed here).
    """
    import cv2

    if pts is None:
        pts = _on_plane(cam, det.top_px, R, o, rest_top)
    if pts is None or len(det.top_px) < 3:
        return None
    area = _footprint_area(cam, det.top_px, R, o, rest_top)
    if area is None or area <= 0:
        return None
    tolerance = height_tolerance(len(det.top_px))
    xy = pts[:, :2].astype(np.float32)
    # a whole face is convex, and the convex hull of its pixels' centres lies inside their squares
    # (by 2-21 % of their area measured, from 560 to 49 pixels): a hull larger than the squares
    # is a hole or a notch in the face, something on it or in front of it
    if cv2.contourArea(cv2.convexHull(xy)) > area:
        return None
    if look.shape == "box":
        known = 4.0 * look.size[0] * look.size[1]
        (_, _), (w, h), _ = cv2.minAreaRect(xy)
        sides = max(look.size[0], look.size[1]) / min(look.size[0], look.size[1])
        # its sides rest on their extreme pixels: about one pixel of the √N across each uncertain
        loose = tolerance + 2.0 / math.sqrt(len(det.top_px))
        if min(w, h) <= 0 or abs(max(w, h) / min(w, h) / sides - 1.0) > loose:
            return None  # a side cut short
    else:
        known = math.pi * look.size[0] ** 2
    scale = math.sqrt(known / area)
    if abs(scale - 1.0) <= tolerance:
        return None
    return float(o[2] - scale * (o[2] - rest_top))


def _footprint_area(cam: CameraModel, px: np.ndarray, R: np.ndarray, o: np.ndarray, z: float) -> float | None:
    """The area [m²] the pixels px (N, 2) [px] cover on the plane of height z [m]: the sum of each
    pixel's parallelogram there, its sides by central differences; None when a ray does not go
    down to the plane (camera pose as ``_on_plane``'s)."""
    corners = [_on_plane(cam, px + step, R, o, z) for step in ((0.5, 0.0), (-0.5, 0.0), (0.0, 0.5), (0.0, -0.5))]
    if any(c is None for c in corners):
        return None
    a, b = corners[0] - corners[1], corners[2] - corners[3]
    return float(np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]).sum())


def _on_plane(cam: CameraModel, px: np.ndarray, R: np.ndarray, o: np.ndarray, z: float) -> np.ndarray | None:
    """Where the rays through pixels px (N, 2) [px] meet the plane of height z [m]: (N, 3) [m], or
    None when a ray does not go down to it (camera pose world_R_C R (3, 3), position o [m] (3,))."""
    rays = np.stack([-(px[:, 0] - cam.center[0]) / cam.focal, -(px[:, 1] - cam.center[1]) / cam.focal,
                     np.ones(len(px))], 1) @ R.T
    if np.any(rays[:, 2] >= -1e-9) or (z - o[2]) / rays[0, 2] <= 0:
        return None
    return o + ((z - o[2]) / rays[:, 2])[:, None] * rays


def world_yaw(cam: CameraModel, det: Detection, look: ObjectLook, R: np.ndarray, o: np.ndarray,
              center_z: float | None = None) -> float:
    """A box's yaw about world z [rad] in (-π/2, π/2] (a box looks the same turned by π): its top
    face's pixels laid back on the plane of its top (as ``solid_from_blob``, ``center_z`` too), and the long side of
    the smallest rectangle around them there (``cv2.minAreaRect``), the box's x axis when its x
    half-size is the larger.  NaN without a top face (a sphere, a cylinder, a face not seen)."""
    import cv2

    if len(det.top_px) < 3:
        return math.nan
    z = look.pos[2] if center_z is None else center_z
    pts = _on_plane(cam, det.top_px, R, o, z + look.size[2])
    if pts is None:
        return math.nan
    (_, _), (w, h), deg = cv2.minAreaRect(pts[:, :2].astype(np.float32))
    yaw = math.radians(deg) + (0.0 if w >= h else 0.5 * math.pi)  # the rectangle's long side
    yaw -= 0.0 if look.size[0] >= look.size[1] else 0.5 * math.pi
    yaw = math.atan2(math.sin(yaw), math.cos(yaw))
    return yaw - math.pi if yaw > 0.5 * math.pi else yaw + math.pi if yaw <= -0.5 * math.pi else yaw


@njit(cache=True)
def _sphere_angles(r_m, area):
    """(tan θ, sin²α) of a sphere whose image has its centroid at r_m and the given area (both on
    the normalised plane), alternating the two equations of ``sphere_from_blob``: sin²α by
    bisection (π sin²α cos α / (c² - sin²α)^1.5 grows monotonically in sin²α), tan θ from the
    quadratic r_m s² t² + t - r_m (1 - s²) = 0."""
    t, s2 = r_m, 0.0
    for _ in range(8):
        c2 = 1.0 / (1.0 + t * t)
        lo, hi = 0.0, c2 * (1.0 - 1e-12)
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if math.pi * mid * math.sqrt(1.0 - mid) / (c2 - mid) ** 1.5 < area:
                lo = mid
            else:
                hi = mid
        s2 = 0.5 * (lo + hi)
        t = r_m if r_m * s2 < 1e-12 else (-1.0 + math.sqrt(1.0 + 4.0 * r_m * r_m * s2 * (1.0 - s2))) / (2.0 * r_m * s2)
    return t, s2


def _usable(image_rgb: np.ndarray | None) -> bool:
    """Whether a camera frame can be examined: not empty, and finite (an integer image always is)."""
    return (image_rgb is not None and image_rgb.size > 0
            and (image_rgb.dtype.kind in "biu" or bool(np.all(np.isfinite(image_rgb)))))


def examine(image_rgb: np.ndarray | None, rim_index: np.ndarray | None = None,
            look: ObjectLook | None = None) -> tuple[bool, Detection | None]:
    """(the frame is usable, the object's detection or None) for one camera frame; an empty or
    non-finite image is not usable.  ``rim_index``, ``look``: as for ``detect_ball``."""
    if not _usable(image_rgb):
        return False, None
    return True, detect_ball(image_rgb, rim_index, look)


def examine_each(image_rgb: np.ndarray | None, rim_index: np.ndarray | None,
                 looks: tuple[ObjectLook, ...]) -> dict[str, tuple[bool, Detection | None]]:
    """``examine`` of one frame for each object, by name: one render and one HSV conversion serve
    every object's pipeline (``FramePart``)."""
    if not _usable(image_rgb):
        return {look.name: (False, None) for look in looks}
    if image_rgb.ndim != 3 or not looks:
        return {look.name: (True, None) for look in looks}
    import cv2

    hsv = cv2.cvtColor(image_rgb, cv2.COLOR_RGB2HSV)
    return {look.name: (True, _detect(hsv, rim_index, look)) for look in looks}


class FramePart(Future):
    """One object's part of a frame examined for several (a future of ``examine_each``): its
    ``result()`` is that object's ``examine`` result.

    Args:
        whole: the future of ``examine_each``'s dict; name: the object's name.
    """

    def __init__(self, whole: Future, name: str) -> None:
        super().__init__()
        self._whole, self._name = whole, name

    def result(self, timeout: float | None = None):
        return self._whole.result(timeout)[self._name]


#: What a camera's ``render`` returns: the image (None when no frame came), or a future of
#: ``examine(image)`` when the frame is rendered and examined on another thread.
Frame = np.ndarray | None | Future


def examined(frame: Frame, rim_index: np.ndarray | None, look: ObjectLook | None = None
             ) -> tuple[bool, Detection | None]:
    """``examine``'s result for a camera's frame: the future's result when the frame was examined
    on another thread, else ``examine(frame, rim_index, look)`` here.  ``CameraPipeline`` looks this
    name up at every frame it delivers (tests replace it to inject a failure in the loop)."""
    return frame.result() if isinstance(frame, Future) else examine(frame, rim_index, look)


@dataclass(slots=True)
class Features:
    """What the controller gets from the camera at one cycle.

    Attributes:
        xi: feature (e, f) [px].
        depth: z_C of the point [m].
        point_c: the estimated point in C [m] (for the interaction matrix).
        fully_visible: the last detection saw the whole ball; age: time since that frame [s].
        valid: a detection exists at all.
    """

    xi: np.ndarray
    depth: float
    point_c: np.ndarray
    fully_visible: bool
    age: float
    valid: bool


class CameraPipeline:
    """Frame timing, latency, detection, extrapolation.

    Args:
        render: takes the current ``eye`` frame: returns the image (H, W, 3) uint8, or a future of
            ``examine(image, cam.rim_index)`` (``World.render_async(..., then=...)``): it is
            resolved only when the frame's latency has passed, so rendering and detection overlap
            the loop.
        cam: intrinsics and clear view (a blob reaching the hand's silhouette is partial).
        look: the object it follows (``ObjectLook``), or a radius [m]: the orange ball's
            (depth from apparent size).
        rate_hz, latency_s: frame rate and detection latency.
        pixel_noise_px: std of Gaussian noise added to the centroid [px].
        rng: random generator (seeded by the scenario).
        extrapolation: ``linear`` or ``kinematic`` (module docstring).
        occluder: what the gripper holds in front of the camera, as the sphere about it (its world
            centre [m] (3,), radius [m]), or None; asked at each capture (None: nothing held).  A
            blob whose box meets that sphere's image (``OCCLUDER_MARGIN_PX`` wider) may be cut off
            by it, and is treated as partial.

    A held object (``hold``) is not looked for: it is where the hand carries it, its centre fixed
    in the camera frame at the offset of its estimate when it was taken.  Let go (``let_go``), it
    rests near the height where it was released (on the table, or on another object), and its
    top face is laid back on that height from then on (``rest_z``).
    """

    def __init__(self, render: Callable[[], Frame], cam: CameraModel, look: ObjectLook | float, rate_hz: float, latency_s: float,
                 pixel_noise_px: float, rng: np.random.Generator, extrapolation: str = "kinematic",
                 occluder: Callable[[], tuple[np.ndarray, float] | None] | None = None):
        if extrapolation not in EXTRAPOLATIONS:
            raise ValueError(f"unknown extrapolation {extrapolation!r}; choose one of {EXTRAPOLATIONS}")
        self.extrapolation = extrapolation
        self._tracks: deque = deque(maxlen=2)  # (t_capture, center (2,), distance)
        #: the latest track, its feature rate [px/s] (2,) and distance rate [m/s] (``_linear``)
        self._rates: tuple | None = None
        self.render = render
        self.cam = cam
        self.look = Ball((float(look),)) if isinstance(look, (int, float)) else look
        self._yaw = math.nan
        #: the height of the object's centre where it rests [m] (where the scene put it, until a
        #: release puts it elsewhere): a box's or cylinder's top face is laid back on it
        self.rest_z = float(self.look.pos[2])
        self.occluder = occluder
        #: while held: its centre in the camera frame [m] (3,); NaN: held, taken at the next update
        self._held_c: np.ndarray | None = None
        self._carried_t = 0.0
        self.period = 1.0 / rate_hz
        self.latency = latency_s
        self.noise = pixel_noise_px
        self.rng = rng
        self._next_frame = 0.0
        self._pending: deque = deque()  # (t_available, t_capture, Frame, hidden, R_C, o_C)
        self._point_w: np.ndarray | None = None
        self._visible = False
        self._last_capture = -math.inf
        self.frames = 0
        self.dropped = 0
        self.events: list[tuple[float, str, str]] = []

    def _capture(self, t: float, eye: FrameState, hidden: bool) -> None:
        # the noise is drawn at capture, whatever the detection: the random sequence does not
        # depend on when (or on which thread) the frame is examined
        shift = self.rng.normal(0.0, self.noise, 2) if self.noise > 0 else None
        occluder = self.occluder() if self.occluder is not None else None
        self._pending.append((t + self.latency, t, self.render(), hidden, shift, camera_rotation(eye).copy(),
                              eye.pos.copy(), occluder))
        self.frames += 1

    def _measure(self, t_cap: float, frame: Frame, hidden: bool, shift: np.ndarray | None) -> Detection | None:
        """The frame's detection as the controller receives it (pixel noise ``shift`` added), or None."""
        ok, det = examined(frame, self.cam.rim_index, self.look)
        if not ok:
            self.dropped += 1
            self.events.append((t_cap, "frame_dropped", "empty or corrupt camera frame"))
        if det is None or hidden:
            return None
        if shift is not None:
            det = Detection(det.center + shift, det.radius, det.area, det.touches_border, det.lo + shift,
                            det.hi + shift, det.top + shift, det.top_px + shift)
        return det

    def _deliver(self, t: float) -> None:
        while self._pending and self._pending[0][0] <= t + 1e-9:
            _, t_cap, frame, hidden, shift, R, o, occluder = self._pending.popleft()
            det = self._measure(t_cap, frame, hidden, shift)
            self._last_capture = t_cap
            if self._held_c is not None:
                continue  # held: where the hand carries it (``update``), not looked for
            if det is None or det.touches_border or self._occluded(det, occluder, R, o):
                # a partial blob has a biased centroid and area: keep the last full estimate
                self._visible = False
                continue
            if self.look.shape == "sphere":
                p_c = sphere_from_blob(self.cam, det, self.look.size[0])
                self._point_w = R @ p_c + o
            else:
                point = solid_from_blob(self.cam, det, self.look, R, o, self.rest_z)
                if point is None:
                    self._visible = False
                    continue
                self._point_w, p_c = point, R.T @ (point - o)
                self._yaw = world_yaw(self.cam, det, self.look, R, o, self.rest_z)
            self._visible = True
            # the centre's projection, not the blob's centroid (sphere_from_blob)
            self._tracks.append((t_cap, self.cam.center - self.cam.focal * p_c[:2] / p_c[2],
                                 float(np.linalg.norm(p_c))))

    def _occluded(self, det: Detection, occluder: tuple[np.ndarray, float] | None, R: np.ndarray,
                  o: np.ndarray) -> bool:
        """Whether the blob's box meets the image of the held object's sphere (``occluder``, seen
        from the camera pose R, o at capture), ``OCCLUDER_MARGIN_PX`` wider; a sphere the camera
        is inside of, or not wholly in front of, hides the whole image."""
        if occluder is None:
            return False
        box = sphere_extent(self.cam, R.T @ (occluder[0] - o), occluder[1])
        if box is None:
            return True
        lo, hi = box[0] - OCCLUDER_MARGIN_PX, box[1] + OCCLUDER_MARGIN_PX
        return bool(np.all(det.lo <= hi) and np.all(lo <= det.hi))

    def hold(self) -> None:
        """The gripper holds the object from now on: it is carried at its estimate's offset in the
        camera frame, taken at the next ``update`` (nothing if it was never located)."""
        if self._point_w is not None:
            self._held_c = np.full(3, np.nan)

    def let_go(self) -> None:
        """The gripper let go of the object (released, or dropped): it rests near where it was
        carried, at that height (``rest_z``), until a detection says where."""
        if self._held_c is not None and self._point_w is not None:
            self.rest_z = float(self._point_w[2])
        self._held_c = None

    def update(self, t: float, eye: FrameState, hidden: bool = False) -> Features | None:
        """Advance to time t: take a frame when due, deliver detections past their latency, and
        return the extrapolated features (None before the first detection).  A held object's
        estimate is carried with the camera."""
        if t + 1e-9 >= self._next_frame:
            self._capture(t, eye, hidden)
            self._next_frame += self.period
            if self._next_frame <= t:
                self._next_frame = t + self.period
        self._deliver(t)
        if self._point_w is None:
            return None
        if self._held_c is not None:
            R = camera_rotation(eye)
            if np.isnan(self._held_c[0]):
                self._held_c = R.T @ (self._point_w - eye.pos)
            self._point_w = R @ self._held_c + eye.pos
            self._carried_t = t
            return self.features_of(self._point_w, eye, t)
        if self.extrapolation == "linear":
            return self._linear(t)
        return self.features_of(self._point_w, eye, t)

    def _linear(self, t: float) -> Features:
        last = self._tracks[-1]
        if self._rates is None or self._rates[0] is not last:  # a new detection: its rates, once
            t1, c1, d1 = last
            rate, drate = np.zeros(2), 0.0
            if len(self._tracks) == 2:
                t0, c0, d0 = self._tracks[0]
                if t1 - t0 > 1e-6:
                    rate, drate = (c1 - c0) / (t1 - t0), (d1 - d0) / (t1 - t0)
            self._rates = last, rate, drate
        (t1, c1, d1), rate, drate = self._rates
        h = min(t - t1, MAX_EXTRAPOLATION_S)
        xi = c1 + rate * h
        dist = max(d1 + drate * h, 1e-3)
        ray = np.array([-(xi[0] - self.cam.center[0]) / self.cam.focal,
                        -(xi[1] - self.cam.center[1]) / self.cam.focal, 1.0])
        p_c = ray / np.linalg.norm(ray) * dist
        return self._features(xi, p_c, t)

    def _features(self, xi: np.ndarray, p_c: np.ndarray, t: float) -> Features:
        return Features(xi, float(p_c[2]), p_c, self._visible, t - self._last_capture, True)

    def features_of(self, point_w: np.ndarray, eye: FrameState, t: float) -> Features:
        """Kinematic extrapolation: the world point projected through the current camera pose."""
        xi, _ = project(self.cam, eye, point_w)
        return self._features(xi, camera_rotation(eye).T @ (point_w - eye.pos), t)

    def locate(self) -> np.ndarray | None:
        """World position of the object from the latest delivered detection [m], or None."""
        return None if self._point_w is None else self._point_w.copy()

    def yaw(self) -> float:
        """A box's yaw about world z from the latest delivered detection [rad] in (-π/2, π/2];
        NaN for a sphere or cylinder, or before the first detection."""
        return self._yaw

    def estimate(self) -> tuple[np.ndarray, float, float] | None:
        """The latest full detection: (world position [m] (3,), its distance from the camera [m],
        capture time [s]), or None before the first; while held, where it is carried (its distance
        from the camera, the time of the last update)."""
        if self._point_w is None:
            return None
        if self._held_c is not None and not np.isnan(self._held_c[0]):
            return self._point_w.copy(), float(np.linalg.norm(self._held_c)), self._carried_t
        t_cap, _, dist = self._tracks[-1]
        return self._point_w.copy(), dist, t_cap

    def snapshot_now(self, t: float, eye: FrameState) -> np.ndarray | None:
        """Take a picture now (no latency) and return the object's world position, or None."""
        frame = Future()
        frame.set_result(examined(self.render(), self.cam.rim_index, self.look))
        if self._held_c is not None:
            return self.locate()
        if frame.result()[1] is None:
            return None
        occluder = self.occluder() if self.occluder is not None else None
        self._pending.append((t, t, frame, False, None, camera_rotation(eye).copy(), eye.pos.copy(), occluder))
        self._deliver(t)
        return self.locate()
