"""Keep the object fully in the eye-in-hand image (Section 6.1, eqs. 30-33), robust per Section 5.

For each feature coordinate ξ_i (e, f) the robust bounds keep it within
[r + margin, size - r - margin] (r: the ball's apparent radius, so the *whole* ball stays in view),
and |ξ̇_i| <= ξ̇max (a velocity-dependent constraint, eq. 27).  Both become one row
P_i u in [ξ̈_inf - Ṗq̇, ξ̈_sup - Ṗq̇] (eq. 33); where the two intervals cannot both hold, the position
interval wins.  Inactive (free rows) when the object is nearer than ``near_m`` (it is then between
the fingers and the camera cannot see it whole) or when no detection exists yet.
"""

from __future__ import annotations

import numpy as np

from reactive_lang.control.bounds import NOMINAL, Uncertainty, bound_many, effective_variant, velocity_bounds
from reactive_lang.control.constraints import RowContext, free_rows
from reactive_lang.control.qp import Block
from reactive_lang.vision.interaction import CameraModel, feature_kinematics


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
        self._signs = np.array([-1.0, -1.0, 1.0, 1.0])
        self.names = ("visibility_e", "visibility_f")

    def fill(self, ctx: RowContext, block: Block) -> bool:
        feats = ctx.features
        if feats is None or not feats.valid or feats.depth < self.near_m:
            free_rows(block)
            return True
        snap, T = ctx.snapshot, ctx.period
        fk = feature_kinematics(self.cam, snap.frame("eye"), snap.qd, feats.point_c)
        unc = NOMINAL if ctx.nominal else self.unc
        edge = feats.radius_px + self.margin_px
        vlo, vhi = velocity_bounds(fk.rate, self.max_rate_px, self.accel_px, T, unc)
        # four position bounds in one call: e >= edge, f >= edge, e <= W - edge, f <= H - edge
        p4 = np.concatenate([feats.xi, feats.xi])
        v4 = np.concatenate([fk.rate, fk.rate])
        limit = np.concatenate([np.full(2, edge), self._size - edge])
        u = [np.full(4, float(x)) for x in (unc.dp, unc.dv, unc.nu_p, unc.nu_v, unc.da)]
        value, flags = bound_many(p4, v4, limit, np.full(4, self.accel_px), T, *u, np.full(4, self.paper),
                                  self._signs)
        l, h = value[:2], value[2:]
        a, b = np.maximum(l, vlo), np.minimum(h, vhi)
        ok = a <= b  # where position and rate intervals cannot both hold, the position one wins
        block.E[:] = fk.P
        np.subtract(np.where(ok, a, l), fk.pdot_qdot, out=block.lo)
        np.subtract(np.where(ok, b, h), fk.pdot_qdot, out=block.hi)
        ctx.margins["image"] = float(np.min(np.concatenate([feats.xi, self._size - feats.xi])) - feats.radius_px)
        return bool(np.all(flags[2]))
