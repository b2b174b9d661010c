"""Keep a frame within a distance of a point: ``|p - c| <= radius``, robust per Section 5.

The constrained scalar is the distance r = |p - c| itself, with n = (p - c)/r:

    ṙ = n·ṗ,   r̈ = n·p̈ + (|ṗ|² - ṙ²)/r,   p̈ = J u + J̇q̇,

so the row is n·J u <= r̈_sup - n·J̇q̇ - (|ṗ|² - ṙ²)/r with r̈_sup from the one robust closed form
(``bounds.bound_kernel``, as walls and joints), the curvature term taken at the present state (its
change over one period is left to the uncertainty box).  A sphere is a wall whose normal turns with
the frame.

The runtime uses it to keep the joint-space recovery of a stalled move from taking the TCP farther
from the target than the move started: ``lang.lower.joint_plan`` (why: docs/decisions.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from reactive_lang.control.bounds import Uncertainty, bound_kernel, effective_variant
from reactive_lang.control.constraints import RowContext, free_rows
from reactive_lang.control.constraints.wall import WALL_UNCERTAINTY
from reactive_lang.control.qp import Block

#: Below this distance from the centre the normal is undefined and the row is free [m] (the
#: frame is then ``radius`` away from the limit: nothing to keep).
MIN_DISTANCE_M = 1e-6


@dataclass(frozen=True, eq=False)
class Distance:
    """The frame ``frame`` stays within ``radius`` [m] of ``center`` [m] (3,).

    Attributes:
        frame: a snapshot frame (``tcp``).
        center: the point [m], world frame, shape (3,).
        radius: the largest allowed distance [m].
        a_max: deceleration the invariant set assumes available along the normal [m/s²].
        unc: uncertainty box of the distance (default: the walls', 1 mm and 1 mm/s).
        variant: ``"tightened"`` or ``"paper"`` (``bounds.effective_variant`` decides which applies).
        period: control period [s].
    """

    frame: str
    center: np.ndarray
    radius: float
    a_max: float = 1.0
    unc: Uncertainty = WALL_UNCERTAINTY
    variant: str = "tightened"
    period: float = 0.004
    soft_weight: float = field(default=1e4, init=False)  # as a wall: it outranks the task limits

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", np.array(self.center, dtype=float))
        object.__setattr__(self, "variant", effective_variant(self.a_max, self.period, self.unc, self.variant))

    @property
    def name(self) -> str:
        return f"distance_{self.frame}<={self.radius:.3g}"

    @property
    def names(self) -> tuple[str, ...]:
        return (self.name,)

    def margin(self, pos: np.ndarray) -> float:
        """radius - |pos - center| [m], >= 0 inside."""
        return self.radius - float(np.linalg.norm(np.asarray(pos) - self.center))

    def fill(self, ctx: RowContext, block: Block) -> bool:
        """Write the row into ``block`` (E (1, n), lo, hi (1,)) and the margin into
        ``ctx.margins``; returns whether the bound is robustly recoverable from the state."""
        snap = ctx.snapshot
        k = snap.index(self.frame)
        center = self.center if ctx.tracking is None else self.center - ctx.tracking[k]
        d = snap.pos[k] - center
        r = float(np.sqrt(d @ d))
        ctx.margins[self.name] = self.radius - r
        if r < MIN_DISTANCE_M:
            free_rows(block)
            return True
        n = d / r
        jac = snap.jac[k, :3]
        vel = jac @ snap.qd
        rdot = float(n @ vel)
        curvature = max(float(vel @ vel) - rdot * rdot, 0.0) / r
        u = Uncertainty() if ctx.nominal else self.unc
        value, _, _, recoverable = bound_kernel(r, rdot, self.radius, self.a_max, ctx.period, u.dp, u.dv, u.nu_p,
                                                u.nu_v, u.da, self.variant == "paper", False, ctx.return_speed)
        block.E[0] = n @ jac
        block.lo[0] = -np.inf
        block.hi[0] = value - float(n @ snap.jdot_qdot[k, :3]) - curvature
        return bool(recoverable)
