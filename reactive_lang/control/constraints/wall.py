"""Virtual walls on a frame's world coordinate (Section 6.1), robust per Section 5.

``\\y-wall>=-0.4`` keeps y >= -0.4 m for the TCP and the elbow: each is one row
J_axis u >= p̈_inf - J̇q̇_axis with p̈_inf from ``bounds.lower_bound``.  A statement's walls are
one ``Walls`` family (one call, one block of rows per cycle).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reactive_lang.control.bounds import Uncertainty, bound_many, effective_variant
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
        self._index = np.array([AXIS_INDEX[w.axis] for w in self.walls])
        self._frames = tuple(dict.fromkeys(w.frame for w in self.walls))  # distinct, in order
        self._frame_of = np.array([self._frames.index(w.frame) for w in self.walls])
        self._sign = np.array([-1.0 if w.side == ">=" else 1.0 for w in self.walls])
        self._value = np.array([w.value for w in self.walls])
        self._a_max = np.array([w.a_max for w in self.walls])
        self._paper = np.array([w.variant == "paper" for w in self.walls])
        self._unc = tuple(np.array([getattr(w.unc, k) for w in self.walls], float)
                          for k in ("dp", "dv", "nu_p", "nu_v", "da"))
        self._zero = tuple(np.zeros(len(self.walls)) for _ in range(5))

    def margins(self, positions: dict[str, np.ndarray]) -> dict[str, float]:
        """Signed distance of each wall's frame to it [m] (>= 0 on the allowed side)."""
        return {w.name: w.margin(positions[w.frame]) for w in self.walls}

    def rows(self, ctx: RowContext) -> Rows:
        snap = ctx.snapshot
        frames = [snap.frame(f) for f in self._frames]
        pos = np.array([f.pos for f in frames])[self._frame_of, self._index]
        jac = np.array([f.jac for f in frames])[self._frame_of, self._index]  # (n, dofs)
        jdqd = np.array([f.jdot_qdot for f in frames])[self._frame_of, self._index]
        limit = self._value
        if ctx.tracking is not None:
            track = np.array([ctx.tracking[f] for f in self._frames])[self._frame_of, self._index]
            limit = limit - track
        value, flags = bound_many(pos, jac @ snap.qd, limit, self._a_max, ctx.period,
                                  *(self._zero if ctx.nominal else self._unc), self._paper, self._sign)
        bound = value - jdqd
        lower = self._sign < 0
        lo = np.where(lower, bound, -np.inf)
        hi = np.where(lower, np.inf, bound)
        margin = -self._sign * (pos - self._value)
        return Rows(jac, lo, hi, self._names, dict(zip(self._names, margin.tolist())),
                    bool(np.all(flags[2])))
