"""Virtual walls on a frame's world coordinate (Section 6.1), robust per Section 5.

``\\y-wall>=-0.4`` keeps y >= -0.4 m for the TCP and the elbow: each is one row
J_axis u >= p̈_inf - J̇q̇_axis with p̈_inf from ``bounds.lower_bound``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reactive_lang.control.bounds import NOMINAL, Uncertainty, effective_variant, scalar_bound
from reactive_lang.control.constraints import RowContext, Rows

AXIS_INDEX = {"x": 0, "y": 1, "z": 2}

#: Default wall uncertainty (paper, Section 6.2.2): 1 mm and 1 mm/s, as measurement and model error.
WALL_UNCERTAINTY = Uncertainty.symmetric(1e-3, 1e-3)


@dataclass(frozen=True)
class Wall:
    """Keep ``frame``'s ``axis`` coordinate on one side of ``value``.

    Attributes:
        frame: ``tcp`` or ``elbow`` (any snapshot frame).
        axis: ``x``, ``y`` or ``z`` (world).
        side: ``">="`` or ``"<="``.
        value: the wall position [m].
        a_max: deceleration the invariant set assumes available towards the wall [m/s²].
        unc: uncertainty box (default 1 mm, 1 mm/s).
        period: control period [s] the bound is computed for.
        variant: ``"tightened"`` or ``"paper"``; the tightened set is used only where the
            modelling error allows it (``bounds.effective_variant``).
    """

    frame: str
    axis: str
    side: str
    value: float
    a_max: float = 1.0
    unc: Uncertainty = WALL_UNCERTAINTY
    variant: str = "tightened"
    period: float = 0.004

    def __post_init__(self) -> None:
        object.__setattr__(self, "variant", effective_variant(self.a_max, self.period, self.unc, self.variant))

    @property
    def name(self) -> str:
        return f"wall_{self.frame}_{self.axis}{self.side}{self.value:g}"

    def margin(self, pos: np.ndarray) -> float:
        """Signed distance to the wall [m], >= 0 on the allowed side."""
        p = pos[AXIS_INDEX[self.axis]]
        return float(p - self.value if self.side == ">=" else self.value - p)

    def rows(self, ctx: RowContext) -> Rows:
        f, i = ctx.snapshot.frame(self.frame), AXIS_INDEX[self.axis]
        p, v = f.pos[i], float(f.jac[i] @ ctx.snapshot.qd)
        unc = NOMINAL if ctx.nominal else self.unc
        lower = self.side == ">="
        value, _, _, recoverable = scalar_bound(-1.0 if lower else 1.0, float(p), v, self.value, self.a_max,
                                                ctx.period, unc, self.variant == "paper")
        bound = value - f.jdot_qdot[i]
        lo, hi = (bound, np.inf) if lower else (-np.inf, bound)
        return Rows(f.jac[i : i + 1], np.array([lo]), np.array([hi]), (self.name,),
                    {self.name: self.margin(f.pos)}, bool(recoverable))
