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
from reactive_lang.control.qp import Block
from reactive_lang.jit import njit
from reactive_lang.robot.geometry import sight_capsules
from reactive_lang.robot.spec import default_spec
from reactive_lang.vision.interaction import camera_rotation

#: Clearance beyond the capsule and the sight cone [m].
MARGIN_M = 0.01


#: Rows of the line-of-sight kernels' scratch (``SIGHT_WORK``, 3): each a 3-vector of one capsule's row.
(W_A, W_B, W_TMP, W_D1, W_D2, W_R, W_X, W_Y, W_DIFF, W_N, W_OFF, W_OMEGA, W_CROSS, W_JREL, W_REL, W_ACC) = range(16)
SIGHT_WORK = 16


@njit(cache=True, inline="always")
def _cross_into(a, b, out):
    """out = a × b, (3,) each (``np.cross``'s arithmetic)."""
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit(cache=True)
def _closest(p0, p1, q0, q1, work):
    """Parameters (s, t) in [0, 1] of the closest points of segments p0-p1 and q0-q1 (Ericson,
    Real-Time Collision Detection, 5.1.9); work: (``SIGHT_WORK``, 3) scratch."""
    d1, d2, r = work[W_D1], work[W_D2], work[W_R]
    for i in range(3):
        d1[i], d2[i], r[i] = p1[i] - p0[i], q1[i] - q0[i], p0[i] - q0[i]
    a, e, f = d1 @ d1, d2 @ d2, d2 @ r
    if a <= 1e-12 and e <= 1e-12:
        return 0.0, 0.0
    if a <= 1e-12:
        return 0.0, min(max(f / e, 0.0), 1.0)
    c = d1 @ r
    if e <= 1e-12:
        return min(max(-c / a, 0.0), 1.0), 0.0
    b = d1 @ d2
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
    d̈ = E u + d̈₀.

    Every intermediate 3-vector is a row of ``work``, so that the call, made for every capsule
    in every cycle, allocates nothing; the products are numpy's (``@``, ``np.dot``), the rest
    the same arithmetic element by element, so the rows are those of the array expressions
    X = p₀ + s (p₁ - p₀), ẍ_Y = J̇q̇_v + α×o + ω×(ω×o), ... to the bit.

    Args:
        eye_pos (3,), eye_jac (6, n), eye_jdqd (6,): the camera frame's; point_w: the object's
            estimated centre in the world (3,) [m].
        pos (F, 3), rot (F, 3, 3), jac (F, 6, n), jdqd (F, 6): the snapshot's frame arrays;
            qd (n,).
        body: (K,) int, each capsule's link frame row in the frame arrays.
        a, b: (K, 3) each capsule's axis ends in its link frame [m].
        k: the capsule.
        work: (``SIGHT_WORK``, 3) scratch.
    """
    i = body[k]
    A, B, tmp = work[W_A], work[W_B], work[W_TMP]
    np.dot(rot[i], a[k], tmp)
    for r in range(3):
        A[r] = pos[i, r] + tmp[r]
    np.dot(rot[i], b[k], tmp)
    for r in range(3):
        B[r] = pos[i, r] + tmp[r]
    s, t = _closest(eye_pos, point_w, A, B, work)
    X, Y, diff, nrm, off = work[W_X], work[W_Y], work[W_DIFF], work[W_N], work[W_OFF]
    for r in range(3):
        X[r] = eye_pos[r] + s * (point_w[r] - eye_pos[r])
        Y[r] = A[r] + t * (B[r] - A[r])
        diff[r] = X[r] - Y[r]
    d = math.sqrt(diff @ diff)
    for r in range(3):
        nrm[r] = diff[r] / max(d, 1e-12)
        off[r] = Y[r] - pos[i, r]
    w, cross, acc = work[W_OMEGA], work[W_CROSS], work[W_ACC]
    np.dot(jac[i, 3:], qd, w)
    _cross_into(jdqd[i, 3:], off, tmp)  # α×o
    _cross_into(w, off, cross)  # ω×o
    _cross_into(w, cross, acc)  # ω×(ω×o)
    for r in range(3):  # ẍ_X - ẍ_Y at u = 0
        acc[r] = (1.0 - s) * eye_jdqd[r] - (jdqd[i, r] + tmp[r] + acc[r])
    jrel, rel = work[W_JREL], work[W_REL]  # a column of J_X - J_Y; ẋ_X - ẋ_Y
    rel[:] = 0.0
    for j in range(qd.shape[0]):
        _cross_into(jac[i, 3:, j], off, cross)
        for r in range(3):
            jrel[r] = (1.0 - s) * eye_jac[r, j] - (jac[i, r, j] + cross[r])
        out_e[j] = nrm @ jrel
        for r in range(3):
            rel[r] += jrel[r] * qd[j]
    rate = nrm @ rel
    # d̈ of the two points' distance: the relative acceleration along n, plus the turning of n
    drift = nrm @ acc + (rel @ rel - rate * rate) / max(d, 1e-3)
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
        work: (``SIGHT_WORK``, 3) scratch.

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
        self._work = np.empty((SIGHT_WORK, 3))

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
