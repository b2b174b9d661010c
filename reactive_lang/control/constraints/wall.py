"""Virtual walls on a frame's world coordinate (Section 6.1), robust per Section 5.

``\\y-wall>=-0.4`` keeps y >= -0.4 m for the TCP and the elbow: each is one row
J_axis u >= p̈_inf - J̇q̇_axis with p̈_inf from ``bounds.lower_bound``.  A statement's walls are
one ``Walls`` family (one call, one block of rows per cycle).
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


class Walls:
    """All walls of a plan as one constraint family: one row per wall, one ``Rows`` per cycle.

    In position mode the controller plans on the commanded state and the real frame sits off it by
    the axis controller's tracking error (a push deflects the arm by a millimetre or more, beyond
    the paper's 1 mm bound).  That error is measured (``RowContext.tracking``), so each wall is
    moved by it for this cycle: the commanded frame keeps the real one on the allowed side; the
    error's change over one period is left to the uncertainty box.
    """

    name = "walls"

    def __init__(self, walls: list[Wall] | tuple[Wall, ...]):
        self.walls = tuple(walls)
        self._names = tuple(w.name for w in self.walls)
        self._index = [AXIS_INDEX[w.axis] for w in self.walls]
        self._sign = [-1.0 if w.side == ">=" else 1.0 for w in self.walls]

    def margins(self, positions: dict[str, np.ndarray]) -> dict[str, float]:
        """Signed distance of each wall's frame to it [m] (>= 0 on the allowed side)."""
        return {w.name: w.margin(positions[w.frame]) for w in self.walls}

    def rows(self, ctx: RowContext) -> Rows:
        snap, T = ctx.snapshot, ctx.period
        n = len(self.walls)
        E = np.empty((n, snap.q.shape[0]))
        lo = np.full(n, -np.inf)
        hi = np.full(n, np.inf)
        margins = {}
        recoverable = True
        tracking = ctx.tracking
        for k, (w, i, sign) in enumerate(zip(self.walls, self._index, self._sign)):
            f = snap.frame(w.frame)
            E[k] = f.jac[i]
            unc = NOMINAL if ctx.nominal else w.unc
            limit = w.value - (float(tracking[w.frame][i]) if tracking is not None else 0.0)
            value, _, _, rec = scalar_bound(sign, float(f.pos[i]), float(f.jac[i] @ snap.qd), limit, w.a_max,
                                            T, unc, w.variant == "paper")
            if sign < 0:
                lo[k] = value - f.jdot_qdot[i]
            else:
                hi[k] = value - f.jdot_qdot[i]
            margins[w.name] = w.margin(f.pos)
            recoverable &= rec
        return Rows(E, lo, hi, self._names, margins, bool(recoverable))
