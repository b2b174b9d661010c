"""Keep the object fully in the eye-in-hand image (Section 6.1, eqs. 30-33), robust per Section 5.

The constrained quantities are the four edges of the ball's image, its exact silhouette
(``vision/interaction.py: silhouette_edges``), each kept within the camera's clear rectangle
(the image less what the hand's fingers hide, ``vision/view.py``) by a margin, so the whole ball
stays in view, with each edge's rate within ±ξ̇max (a velocity-dependent constraint,
eq. 27).  The edges are functions s(a, Z) of the ball centre p = (X, Y, Z) in the camera frame C
(a = X for e, Y for f); with ṗ = M q̇ and p̈ = M u + p̈₀ (a static point seen by a moving
camera), ṡ = ∇s·ṗ and s̈ = ∇s·(M u + p̈₀) + ṗᵀ∇²s ṗ: one row ∇s·M u in [s̈_inf - s̈₀, s̈_sup - s̈₀]
per edge (eq. 33).  Where the position and rate intervals cannot both hold, the position one wins.

The rows are inactive (free) while no detection exists yet, and released for the rest of the
statement once the object has come nearer than ``near_m`` (the last part of a grasp, which takes
it between the fingers where the camera cannot see it whole); the latch is the statement's
``RunState`` (docs/decisions.md, "control").
"""

from __future__ import annotations

import numpy as np


from reactive_lang.control.bounds import Uncertainty, bound_kernel, effective_variant, velocity_kernel
from reactive_lang.control.constraints import GroundTruth, RowContext, Violation, first_breach, free_rows
from reactive_lang.control.qp import Block
from reactive_lang.jit import njit
from reactive_lang.vision.interaction import CameraModel, feature_kernel, silhouette_edges


@njit(cache=True)
def edge_kinematics(rot, jac, jdqd, qd, point_c, ball_radius, lam, width, height, E, s, sd, s0):
    """The four silhouette edges e-, e+, f-, f+ as rows: their image coordinates s [px], rates
    ṡ [px/s], accelerations at u = 0 s̈₀ [px/s²] (each (4,)) and E (4, n) with s̈ = E u + s̈₀."""
    n = qd.shape[0]
    P, Pz, M = np.empty((2, n)), np.empty(n), np.empty((3, n))
    pdq, rate, depth, pd, pdd = np.empty(2), np.empty(2), np.empty(2), np.empty(3), np.empty(3)
    feature_kernel(rot, jac, jdqd, qd, point_c, lam, P, pdq, rate, Pz, depth, M, pd, pdd)
    sil = np.empty((2, 6))
    for i in range(2):
        silhouette_edges(point_c[i], point_c[2], ball_radius, lam, sil)
        for side in range(2):
            row = 2 * i + side
            g_a, g_z = sil[side, 1], sil[side, 2]
            s[row] = 0.5 * (width if i == 0 else height) + sil[side, 0]
            sd[row] = g_a * pd[i] + g_z * pd[2]
            s0[row] = g_a * pdd[i] + g_z * pdd[2] + (sil[side, 3] * pd[i] * pd[i]
                                                     + 2.0 * sil[side, 4] * pd[i] * pd[2] + sil[side, 5] * pd[2] * pd[2])
            for j in range(n):
                E[row, j] = g_a * M[i, j] + g_z * M[2, j]


#: Entries of the visibility parameter vector (``Visibility``' (VIS_PARAMS,) array).
(MARGIN, ACCEL, MAX_RATE, DP, DV, NU_P, NU_V, DA, WIDTH, HEIGHT, FOCAL,
 CLEAR_E_LO, CLEAR_E_HI, CLEAR_F_LO, CLEAR_F_HI) = range(15)
VIS_PARAMS = 15
#: The rows in order: e-, e+, f-, f+ (lower and upper edge in e, then in f); each row's border.
ROW_BORDER = (CLEAR_E_LO, CLEAR_E_HI, CLEAR_F_LO, CLEAR_F_HI)


@njit(cache=True)
def _visibility_rows(rot, jac, jdqd, qd, point_c, ball_radius, params, paper, T, E, lo, hi, edges):
    """Rows e-, e+, f-, f+ (the silhouette's edges) into E (4, n), lo, hi (4,); each edge's
    distance to its border [px] into edges (4,).

    Args:
        rot, jac, jdqd, qd: the eye frame's rotation (3, 3), Jacobian (6, n), J̇q̇ (6,) and q̇ (n,).
        point_c: the ball centre in the camera frame [m] (3,); ball_radius [m].
        params: (VIS_PARAMS,) float, entries ``MARGIN`` [px], ``ACCEL`` [px/s²], ``MAX_RATE``
            [px/s], the uncertainty ``DP`` .. ``DA``, the image ``WIDTH``, ``HEIGHT`` [px] and
            ``FOCAL`` length [px], and the clear rectangle ``CLEAR_E_LO``, ``CLEAR_E_HI``,
            ``CLEAR_F_LO``, ``CLEAR_F_HI`` [px] (row r's border is ``ROW_BORDER[r]``).
        paper: the paper's set (eq. 22) instead of the tightened one.
        T: period [s].

    Returns:
        (True when every position bound is robustly recoverable, the least of ``edges`` [px]).
    """
    s, sd, s0 = np.empty(4), np.empty(4), np.empty(4)
    edge_kinematics(rot, jac, jdqd, qd, point_c, ball_radius, params[FOCAL], params[WIDTH], params[HEIGHT], E, s,
                    sd, s0)
    margin, accel, max_rate = params[MARGIN], params[ACCEL], params[MAX_RATE]
    dp, dv, nu_p, nu_v, da = params[DP], params[DV], params[NU_P], params[NU_V], params[DA]
    ok = True
    for row in range(4):
        border = params[ROW_BORDER[row]]
        vl, vh, _, _ = velocity_kernel(sd[row], max_rate, accel, T, dv, nu_v, da)
        if row % 2 == 0:  # lower edge >= border + margin
            m, _, _, rec = bound_kernel(-s[row], -sd[row], -(border + margin), accel, T, dp, dv, nu_p, nu_v, da,
                                        paper, True, np.inf)
            l, h = max(-m, vl), vh
            if l > h:  # the position interval wins
                l, h = -m, np.inf
            edges[row] = s[row] - border
        else:  # upper edge <= border - margin
            m, _, _, rec = bound_kernel(s[row], sd[row], border - margin, accel, T, dp, dv, nu_p, nu_v, da, paper,
                                        True, np.inf)
            l, h = vl, min(m, vh)
            if l > h:
                l, h = -np.inf, m
            edges[row] = border - s[row]
        lo[row], hi[row] = l - s0[row], h - s0[row]
        ok = ok and rec
    return ok, min(min(edges[0], edges[1]), min(edges[2], edges[3]))


class Visibility:
    """The visibility rows.

    Args:
        cam: camera intrinsics and clear view (the rows keep the ball inside its clear rectangle),
            and its frame in the snapshot (``cam.frame``).
        margin_px: margin between the ball's image and the clear rectangle's border [px].
        unc_px, rate_unc_px: Δ and ν on features [px] and rates [px/s] (paper: 8, 4).
        max_rate_px: bound on each edge's rate [px/s].
        near_m: once the object is nearer than this (depth) the constraint is released [m].
        accel_px: feature deceleration the invariant set assumes [px/s²].
        period: control period [s].
        variant: robust set (``effective_variant`` decides what the uncertainty allows).
        ball_radius: the object's known radius [m] (its silhouette from the estimated centre).
        of: the name of the object kept in view (its features in ``RowContext.features``).
    """

    name = "visibility"
    soft_weight = 1e2

    def __init__(self, cam: CameraModel, margin_px: float = 5.0, unc_px: float = 8.0,
                 rate_unc_px: float = 4.0, max_rate_px: float = 150.0, near_m: float = 0.12,
                 accel_px: float = 1000.0, period: float = 0.004, variant: str = "tightened",
                 ball_radius: float = 0.03, of: str = "ball"):
        self.cam = cam
        self.of = of
        self.ball_radius = float(ball_radius)
        self._edges = np.empty(4)
        self.margin_px = margin_px
        self.unc = Uncertainty.symmetric(unc_px, rate_unc_px)
        self.max_rate_px = max_rate_px
        self.near_m = near_m
        self.accel_px = accel_px
        self.period = period
        self.paper = effective_variant(accel_px, period, self.unc, variant) == "paper"
        self.names = ("visibility_e-", "visibility_e+", "visibility_f-", "visibility_f+")
        self.needs = (cam.frame,)
        self._params = {}
        for nominal in (False, True):
            params = np.empty(VIS_PARAMS)
            params[MARGIN], params[ACCEL], params[MAX_RATE] = margin_px, accel_px, max_rate_px
            params[DP], params[DV], params[NU_P], params[NU_V], params[DA] = (
                (0.0,) * 5 if nominal else (self.unc.dp, self.unc.dv, self.unc.nu_p, self.unc.nu_v, self.unc.da))
            params[WIDTH], params[HEIGHT], params[FOCAL] = cam.width, cam.height, cam.focal
            (params[CLEAR_E_LO], params[CLEAR_F_LO]), (params[CLEAR_E_HI], params[CLEAR_F_HI]) = cam.clear
            self._params[nominal] = params

    def check(self, truth: GroundTruth) -> list[Violation]:
        """The image border broken: the object's true silhouette outside the clear view
        (``image_margin_true_px`` < 0) in a row where the rows held (``visibility_active``)."""
        active, margin = truth.column("visibility_active"), truth.column("image_margin_true_px")
        if active is None or margin is None:
            return []
        found = first_breach("image border", "camera", np.where(active == 1, margin, np.nan), truth.t, 1.0, "px")
        return [found] if found is not None else []

    def features(self, ctx: RowContext):
        """The features of the object kept in view this cycle (``vision.camera.Features``), or
        None (no camera, not detected yet)."""
        return ctx.features.get(self.of) if ctx.features else None

    def is_released(self, ctx: RowContext) -> bool:
        """Whether the rows are released this cycle: latched in the context's run state, or latched
        now (the object nearer than ``near_m``).  Idempotent, so the line-of-sight rows may ask it
        in any order."""
        feats = self.features(ctx)
        if feats is not None and feats.valid and feats.depth < self.near_m:
            ctx.run.release(self.name)
        return ctx.run.is_released(self.name)

    def fill(self, ctx: RowContext, block: Block) -> bool:
        feats = self.features(ctx)
        if self.is_released(ctx) or feats is None or not feats.valid:
            free_rows(block)
            return True
        snap = ctx.snapshot
        k = snap.index(self.cam.frame)
        ok, least = _visibility_rows(snap.rot[k], snap.jac[k], snap.jdot_qdot[k], snap.qd, feats.point_c,
                                     self.ball_radius, self._params[ctx.nominal], self.paper, ctx.period, block.E,
                                     block.lo, block.hi, self._edges)
        ctx.margins["image"] = least  # distance of the nearest edge to its border
        return ok
