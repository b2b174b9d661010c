"""Keep the object fully in the eye-in-hand image (Section 6.1, eqs. 30-33), robust per Section 5.

The constrained quantities are the ball's image *edges*, ξ_i - r and ξ_i + r (ξ = (e, f) the
centre, r the apparent radius), each kept within [margin, size - margin] so the whole ball stays in
view, and each edge's rate within ±ξ̇max (a velocity-dependent constraint, eq. 27).  The radius is
not a constant: approaching the ball it grows as r = c/z_C (c = r z_C from the measurement), so
ṙ = -(r/z) ż and r̈ = -(r/z) z̈ + 2 (r/z²) ż², with ż = Pz q̇ from the camera Jacobian.  (With r
held constant the edge ran out of the image while the centre stayed inside: seen in the Monte Carlo
campaign in the last 10 cm of the approach, the bound moving faster than the invariance allows.)
Each edge becomes one row (P_i ∓ (r/z) Pz) u in [s̈_inf - ṡ₀, s̈_sup - ṡ₀] (eq. 33, s̈ at u = 0 as
ṡ₀); where the position and rate intervals cannot both hold, the position one wins.  Inactive
(free rows) when the object is nearer than ``near_m`` (it is then between the fingers and the
camera cannot see it whole) or when no detection exists yet.
"""

from __future__ import annotations

import numpy as np

from numba import njit

from reactive_lang.control.bounds import Uncertainty, effective_variant, upper_kernel, velocity_kernel
from reactive_lang.control.constraints import RowContext, free_rows
from reactive_lang.control.qp import Block
from reactive_lang.vision.interaction import CameraModel, feature_kernel


@njit(cache=True)
def _visibility_rows(rot, jac, jdqd, qd, point_c, xi, radius, params, T, E, lo, hi):
    """Rows e-, e+, f-, f+ (the ball's edges); params: margin, accel, max rate, dp, dv, nu_p,
    nu_v, da, paper, width, height, focal.  Returns True when every position bound is robustly
    recoverable."""
    n = qd.shape[0]
    P, Pz = np.empty((2, n)), np.empty(n)
    pdq, rate, depth = np.empty(2), np.empty(2), np.empty(2)
    feature_kernel(rot, jac, jdqd, qd, point_c, params[11], P, pdq, rate, Pz, depth)
    z, zd, zdd = point_c[2], depth[0], depth[1]
    k = radius / z
    rd, rdd = -k * zd, -k * zdd + 2.0 * k * zd * zd / z  # ṙ, r̈ at u = 0
    margin, accel, max_rate, paper = params[0], params[1], params[2], params[8] > 0.5
    dp, dv, nu_p, nu_v, da = params[3], params[4], params[5], params[6], params[7]
    ok = True
    for i in range(2):
        for side in range(2):  # 0: lower edge ξ - r >= margin; 1: upper edge ξ + r <= size - margin
            sign = -1.0 if side == 0 else 1.0
            row = 2 * i + side
            for j in range(n):
                E[row, j] = P[i, j] - sign * k * Pz[j]
            s, sd, s0 = xi[i] + sign * radius, rate[i] + sign * rd, pdq[i] + sign * rdd
            vl, vh, _, _ = velocity_kernel(sd, max_rate, accel, T, dv, nu_v, da)
            if side == 0:
                m, _, _, rec = upper_kernel(-s, -sd, -margin, accel, T, dp, dv, nu_p, nu_v, da, paper)
                l, h = max(-m, vl), vh
                if l > h:  # the position interval wins
                    l, h = -m, np.inf
            else:
                m, _, _, rec = upper_kernel(s, sd, params[9 + i] - margin, accel, T, dp, dv, nu_p, nu_v, da,
                                            paper)
                l, h = vl, min(m, vh)
                if l > h:
                    l, h = -np.inf, m
            lo[row], hi[row] = l - s0, h - s0
            ok = ok and rec
    return ok


class Visibility:
    """The visibility rows.

    Args:
        cam: camera intrinsics.
        margin_px: margin beyond the apparent radius [px].
        unc_px, rate_unc_px: Δ and ν on features [px] and rates [px/s] (paper: 8, 4).
        max_rate_px: |ξ̇| bound [px/s].
        near_m: below this depth the constraint is inactive [m].
        accel_px: feature deceleration the invariant set assumes [px/s²].
        period: control period [s].
        variant: robust set (``effective_variant`` decides what the uncertainty allows).
    """

    name = "visibility"
    soft_weight = 1e2

    def __init__(self, cam: CameraModel, margin_px: float = 5.0, unc_px: float = 8.0,
                 rate_unc_px: float = 4.0, max_rate_px: float = 150.0, near_m: float = 0.12,
                 accel_px: float = 1000.0, period: float = 0.004, variant: str = "tightened"):
        self.cam = cam
        self.margin_px = margin_px
        self.unc = Uncertainty.symmetric(unc_px, rate_unc_px)
        self.max_rate_px = max_rate_px
        self.near_m = near_m
        self.accel_px = accel_px
        self.period = period
        self.paper = effective_variant(accel_px, period, self.unc, variant) == "paper"
        self._size = np.array([cam.width, cam.height], float)
        self.names = ("visibility_e-", "visibility_e+", "visibility_f-", "visibility_f+")
        self._params = {}
        for nominal in (False, True):
            u = (0.0,) * 5 if nominal else (self.unc.dp, self.unc.dv, self.unc.nu_p, self.unc.nu_v, self.unc.da)
            self._params[nominal] = np.array([margin_px, accel_px, max_rate_px, *u, float(self.paper),
                                              cam.width, cam.height, cam.focal], dtype=float)

    def fill(self, ctx: RowContext, block: Block) -> bool:
        feats = ctx.features
        if feats is None or not feats.valid or feats.depth < self.near_m:
            free_rows(block)
            return True
        snap = ctx.snapshot
        k = snap.index("eye")
        ok = _visibility_rows(snap.rot[k], snap.jac[k], snap.jdot_qdot[k], snap.qd, feats.point_c, feats.xi,
                              float(feats.radius_px), self._params[ctx.nominal], ctx.period, block.E, block.lo,
                              block.hi)
        xi = feats.xi
        ctx.margins["image"] = float(min(xi[0], xi[1], self._size[0] - xi[0], self._size[1] - xi[1])
                                     - feats.radius_px)
        return ok
