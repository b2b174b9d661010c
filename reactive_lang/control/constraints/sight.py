"""Keep the arm's own links out of the camera's line of sight to the object (beyond the paper).

The visibility rows (eq. 33) keep the object inside the image; they do not keep the arm from
coming between the camera and the object, which a long push that turns the hand back towards the
base does (docs/decisions.md).  One row per link capsule
of the robot description (``arm.xml``, links 0-6; the hand's own geoms are the clear view's
business, ``vision/view.py``): the distance d between the sight segment, from the camera to the
object's estimated centre, and the capsule's axis stays above the capsule's radius plus the
sight cone's radius there (the object's radius at the far end) plus a margin.  With X the closest
point on the sight segment (at fraction s from the camera) and Y on the axis, n = (X - Y)/d,
ḋ = n·(ẋ_X - ẋ_Y) with ẋ_X = (1 - s) ṗ_camera (the object is static) and ẋ_Y the link point's
velocity; d̈ ≈ n·(ẍ_X - ẍ_Y) + (|ẋ_X - ẋ_Y|² - ḋ²)/d (the closest points' sliding along the
segments is neglected).  The bound on d̈ is the
one robust bound (``bounds.upper_kernel``), as for the walls.  Active while the visibility rows
are (``Visibility.is_released``).
"""

from __future__ import annotations

import math

import numpy as np

from reactive_lang.control.bounds import Uncertainty, effective_variant, upper_kernel
from reactive_lang.control.constraints import RowContext, free_rows
from reactive_lang.control.constraints.point import point_column, point_drift
from reactive_lang.control.qp import Block
from reactive_lang.jit import njit
from reactive_lang.robot.geometry import sight_capsules
from reactive_lang.robot.spec import default_spec
from reactive_lang.vision.interaction import camera_rotation

#: Clearance beyond the capsule and the sight cone [m].
MARGIN_M = 0.01


@njit(cache=True)
def _closest(p0, p1, q0, q1):
    """Parameters (s, t) in [0, 1] of the closest points of segments p0-p1 and q0-q1 (3,) each
    (Ericson, Real-Time Collision Detection, 5.1.9)."""
    d1x, d1y, d1z = p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]
    d2x, d2y, d2z = q1[0] - q0[0], q1[1] - q0[1], q1[2] - q0[2]
    rx, ry, rz = p0[0] - q0[0], p0[1] - q0[1], p0[2] - q0[2]
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    if a <= 1e-12 and e <= 1e-12:
        return 0.0, 0.0
    if a <= 1e-12:
        return 0.0, min(max(f / e, 0.0), 1.0)
    c = d1x * rx + d1y * ry + d1z * rz
    if e <= 1e-12:
        return min(max(-c / a, 0.0), 1.0), 0.0
    b = d1x * d2x + d1y * d2y + d1z * d2z
    denom = a * e - b * b
    s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > 1e-12 else 0.0
    t = (b * s + f) / e
    if t < 0.0:
        t, s = 0.0, min(max(-c / a, 0.0), 1.0)
    elif t > 1.0:
        t, s = 1.0, min(max((b - c) / a, 0.0), 1.0)
    return s, t


@njit(cache=True)
def sight_kinematics(eye_pos, eye_jac, eye_jdqd, point_w, pos, rot, jac, jdqd, qd, body, a, b, k, out_e, work):
    """Capsule k's row: (d [m], ḋ [m/s], d̈ at u = 0 [m/s²], s) and E (n,) into ``out_e`` with
    d̈ = E u + d̈₀.  Scalar arithmetic throughout (no temporary arrays: the call runs for every
    capsule in every cycle); the link point's motion is ``constraints.point``'s.

    Args:
        eye_pos (3,), eye_jac (6, n), eye_jdqd (6,): the camera frame's; point_w: the object's
            estimated centre in the world (3,) [m].
        pos (F, 3), rot (F, 3, 3), jac (F, 6, n), jdqd (F, 6): the snapshot's frame arrays;
            qd (n,).
        body: (K,) int, each capsule's link frame row in the frame arrays.
        a, b: (K, 3) each capsule's axis ends in its link frame [m].
        k: the capsule.
        work: (2, 3) scratch (the capsule's axis ends in the world).
    """
    i = body[k]
    A, B = work[0], work[1]
    for r in range(3):
        A[r] = pos[i, r] + (rot[i, r, 0] * a[k, 0] + rot[i, r, 1] * a[k, 1] + rot[i, r, 2] * a[k, 2])
        B[r] = pos[i, r] + (rot[i, r, 0] * b[k, 0] + rot[i, r, 1] * b[k, 1] + rot[i, r, 2] * b[k, 2])
    s, t = _closest(eye_pos, point_w, A, B)
    dx, dy, dz = 0.0, 0.0, 0.0
    ox, oy, oz = 0.0, 0.0, 0.0  # the link point Y's offset from its frame's origin
    for r in range(3):
        x = eye_pos[r] + s * (point_w[r] - eye_pos[r])
        y = A[r] + t * (B[r] - A[r])
        if r == 0:
            dx, ox = x - y, y - pos[i, 0]
        elif r == 1:
            dy, oy = x - y, y - pos[i, 1]
        else:
            dz, oz = x - y, y - pos[i, 2]
    d = math.sqrt(dx * dx + dy * dy + dz * dz)
    inv = max(d, 1e-12)
    nx, ny, nz = dx / inv, dy / inv, dz / inv
    wx = wy = wz = 0.0
    for j in range(qd.shape[0]):
        wx += jac[i, 3, j] * qd[j]
        wy += jac[i, 4, j] * qd[j]
        wz += jac[i, 5, j] * qd[j]
    ax, ay, az = point_drift(jdqd, i, wx, wy, wz, ox, oy, oz)  # ẍ_Y at u = 0
    cam = 1.0 - s
    relx = rely = relz = 0.0  # ẋ_X - ẋ_Y
    for j in range(qd.shape[0]):
        cx, cy, cz = point_column(jac, i, j, ox, oy, oz)
        jx, jy, jz = cam * eye_jac[0, j] - cx, cam * eye_jac[1, j] - cy, cam * eye_jac[2, j] - cz
        out_e[j] = nx * jx + ny * jy + nz * jz
        relx += jx * qd[j]
        rely += jy * qd[j]
        relz += jz * qd[j]
    rate = nx * relx + ny * rely + nz * relz
    # d̈ of the two points' distance: the relative acceleration along n, plus the turning of n
    drift = (nx * (cam * eye_jdqd[0] - ax) + ny * (cam * eye_jdqd[1] - ay) + nz * (cam * eye_jdqd[2] - az)
             + (relx * relx + rely * rely + relz * relz - rate * rate) / max(d, 1e-3))
    return d, rate, drift, s


#: Entries of the line-of-sight parameter vector (``Sight``' (SIGHT_PARAMS,) array): the
#: clearance [m], the distance's deceleration [m/s²] and the uncertainty box.
CLEARANCE, A_MAX, DP, DV, NU_P, NU_V, DA = range(7)
SIGHT_PARAMS = 7


@njit(cache=True)
def _sight_rows(eye_pos, eye_jac, eye_jdqd, point_w, ball_radius, pos, rot, jac, jdqd, qd, body, a, b, radius,
                params, paper, T, E, lo, hi, margins, work):
    """All capsules' rows (d ≥ r + s·R + clearance) into E (K, n), lo, hi (K,); each row's margin
    [m] into margins (K,).

    Args:
        eye_pos, eye_jac, eye_jdqd, point_w, pos, rot, jac, jdqd, qd, body, a, b: as
            ``sight_kinematics``; ball_radius: R [m]; radius: (K,) the capsules' radii [m].
        params: (SIGHT_PARAMS,) float, entries ``CLEARANCE`` [m], ``A_MAX`` [m/s²] and the
            uncertainty ``DP`` .. ``DA``.
        paper: bool, the paper's set (eq. 22) instead of the tightened one.
        T: period [s].
        work: (2, 3) scratch.

    Returns:
        (True when every row is robustly recoverable, the least margin [m]).
    """
    ok = True
    least = np.inf
    for k in range(body.shape[0]):
        d, v, drift, s = sight_kinematics(eye_pos, eye_jac, eye_jdqd, point_w, pos, rot, jac, jdqd, qd, body,
                                          a, b, k, E[k], work)
        d_min = radius[k] + s * ball_radius + params[CLEARANCE]
        val, _, _, rec = upper_kernel(-d, -v, -d_min, params[A_MAX], T, params[DP], params[DV], params[NU_P],
                                      params[NU_V], params[DA], paper)
        lo[k], hi[k] = -val - drift, np.inf
        margins[k] = d - d_min
        least = min(least, margins[k])
        ok = ok and rec
    return ok, least


class Sight:
    """The line-of-sight rows, one per link capsule; active while ``visibility``'s rows are.

    Args:
        visibility: the statement's visibility constraint (``Visibility.is_released`` says when
            these rows are released with it).
        ball_radius: the object's radius [m].
        a_max: deceleration of the distance the invariant set assumes [m/s²].
        unc: uncertainty of distances and their rates (the walls' 1 mm, 1 mm/s).
        period: control period [s]; variant: robust set.
        robot: the robot (a ``RobotSpec``) whose links and eye-in-hand camera the rows use: its
            capsules (``robot/geometry.sight_capsules``), its ``sight_links`` and ``camera.name``;
            None: the project's own arm.

    Raises:
        ValueError: the robot has no camera.
    """

    name = "sight"
    soft_weight = 1e2

    def __init__(self, visibility, ball_radius: float, a_max: float = 1.0,
                 unc: Uncertainty = Uncertainty.symmetric(1e-3, 1e-3), period: float = 0.004,
                 variant: str = "tightened", robot=None):
        self.visibility = visibility
        self.ball_radius = float(ball_radius)
        robot = robot or default_spec()
        self.names, self._body, self._a, self._b, self._r = sight_capsules(robot)
        self._links = tuple(robot.sight_links)
        if robot.camera is None:
            raise ValueError(f"robot '{robot.name}' has no camera: no line-of-sight rows")
        self._eye = robot.camera.name
        #: the frames the rows read: the camera and the sight links
        self.needs = (self._eye,) + self._links
        self.paper = effective_variant(a_max, period, unc, variant) == "paper"
        self._params = {}
        for nominal in (False, True):
            params = np.empty(SIGHT_PARAMS)
            params[CLEARANCE], params[A_MAX] = MARGIN_M, a_max
            params[DP], params[DV], params[NU_P], params[NU_V], params[DA] = (
                (0.0,) * 5 if nominal else (unc.dp, unc.dv, unc.nu_p, unc.nu_v, unc.da))
            self._params[nominal] = params
        self._rows: dict[tuple[str, ...], np.ndarray] = {}
        self._margins = np.empty(len(self.names))
        self._work = np.empty((2, 3))

    @property
    def links(self) -> tuple[str, ...]:
        """The link frames whose capsules the rows keep out of the line of sight (the robot's
        ``sight_links``)."""
        return self._links

    @property
    def eye(self) -> str:
        """The camera frame the line of sight starts from."""
        return self._eye

    @property
    def capsule_links(self) -> np.ndarray:
        """For each row (``names``), the index of its capsule's link in ``links``, shape (k,) int
        (a read-only view)."""
        view = self._body.view()
        view.flags.writeable = False
        return view

    def fill(self, ctx: RowContext, block: Block) -> bool:
        feats, snap = self.visibility.features(ctx), ctx.snapshot
        if self.visibility.is_released(ctx) or feats is None or not feats.valid:
            free_rows(block)
            return True
        rows = self._rows.get(snap.frame_names)
        if rows is None:  # the snapshot row of each capsule's link frame
            links = np.array([snap.index(f) for f in self._links], np.int64)
            rows = self._rows[snap.frame_names] = links[self._body]
        eye = snap.frame(self._eye)
        point_w = eye.pos + camera_rotation(eye) @ feats.point_c
        ok, least = _sight_rows(eye.pos, eye.jac, eye.jdot_qdot, point_w, self.ball_radius, snap.pos, snap.rot,
                                snap.jac, snap.jdot_qdot, snap.qd, rows, self._a, self._b, self._r,
                                self._params[ctx.nominal], self.paper, ctx.period, block.E, block.lo, block.hi,
                                self._margins, self._work)
        ctx.margins["sight"] = least
        return ok
