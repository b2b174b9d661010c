"""Virtual walls: half-spaces of a frame's world position (Section 6.1), robust per Section 5.

``\\y-wall>=-0.4`` keeps y >= -0.4 m for the TCP and the elbow: each is one row
J_axis u >= p̈_inf - J̇q̇_axis with p̈_inf from ``bounds.lower_bound``.  A wall in a slanted frame
is the half-space n·p >= d (or <=) of a unit world normal n: its row is nᵀJ u >= p̈_inf - nᵀJ̇q̇,
the same bound on the coordinate n·p.  A statement's walls are one ``Walls`` family (one kernel
call, one block of rows per cycle).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


from reactive_lang.control.bounds import Uncertainty, bound_kernel, effective_variant
from reactive_lang.control.constraints import RowContext
from reactive_lang.control.qp import Block
from reactive_lang.jit import njit

AXIS_INDEX = {"x": 0, "y": 1, "z": 2}

#: Default wall uncertainty (paper, Section 6.2.2): 1 mm and 1 mm/s, as measurement and model error.
WALL_UNCERTAINTY = Uncertainty.symmetric(1e-3, 1e-3)

#: How much farther inside than the robust bound's margin a target behind a wall is planned, and
#: the least margin the compiler accepts for a statement's end point [m].
WALL_TARGET_SLACK = 5e-4


def wall_margin(axis: str, side: str, value: float, points: np.ndarray,
                normal: tuple[float, float, float] | None = None) -> np.ndarray:
    """Signed distance [m] of ``points`` (..., 3) to the wall ``axis side value`` (with a
    ``normal``: the wall ``n·p side value``, n a unit world vector (3,)), >= 0 on the allowed
    side: the one definition for the rows, the compiler, the recorder and the plots."""
    if normal is None:
        x = np.asarray(points)[..., AXIS_INDEX[axis]]
    else:
        x = np.asarray(points) @ np.asarray(normal, float)
    return x - value if side == ">=" else value - x


def worst_corner(side: str, lo: np.ndarray, hi: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """The corner [m] (..., 3) of the boxes [lo, hi] (..., 3) each deepest towards the wall
    ``n·p side value`` of unit normal ``normal`` (3,): the box's worst point for that wall."""
    toward_low = (np.asarray(normal, float) >= 0.0) == (side == ">=")  # lower n·p is worse for >=
    return np.where(toward_low, lo, hi)


@dataclass(frozen=True)
class Wall:
    """Keep ``frame``'s ``axis`` coordinate on one side of ``value``.

    Attributes:
        frame: ``tcp`` or ``elbow`` (any snapshot frame).
        axis: ``x``, ``y`` or ``z`` (world); unused with a ``normal``.
        side: ``">="`` or ``"<="``.
        value: the wall position [m] (along the axis, or along the normal).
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
    #: a slanted wall's unit world normal (3,): the half-space ``n·p side value``; None: across ``axis``
    normal: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "variant", effective_variant(self.a_max, self.period, self.unc, self.variant))

    @property
    def name(self) -> str:
        if self.normal is not None:
            return f"wall_{self.frame}_n({','.join(f'{c:.3g}' for c in self.normal)}){self.side}{self.value:g}"
        return f"wall_{self.frame}_{self.axis}{self.side}{self.value:g}"

    def margin(self, pos: np.ndarray) -> float:
        """Signed distance to the wall [m], >= 0 on the allowed side."""
        return float(wall_margin(self.axis, self.side, self.value, pos, self.normal))

    def onto(self, pos: np.ndarray, inset: float) -> np.ndarray:
        """``pos`` [m] (3,) moved onto the wall, ``inset`` [m] inside its allowed side (along its
        normal; across a world axis, that coordinate alone)."""
        out = np.array(pos, float)
        if self.normal is None:
            out[AXIS_INDEX[self.axis]] = self.value + (inset if self.side == ">=" else -inset)
            return out
        n = np.asarray(self.normal, float)
        return out + (inset - self.margin(out)) * (n if self.side == ">=" else -n)


#: A frame beyond its wall comes back at least at this share of the statement's speed, however fast
#: it moves along the wall (the elbow's speed is not bounded by the TCP's limit).
RETURN_MIN_SHARE = 0.1

#: Rows of the wall parameters (``Walls``' (WALL_PARAMS, walls) array), one column per wall
#: (``NX``..``NZ``: a slanted wall's normal).
SIGN, VALUE, A_MAX, DP, DV, NU_P, NU_V, DA, NX, NY, NZ = range(11)
WALL_PARAMS = 11
#: Rows of the wall index array (2, walls): the snapshot frame row and the world axis (-1: the
#: wall has a normal, ``NX``..``NZ``).
FRAME, AXIS = 0, 1


@njit(cache=True)
def _wall_rows(pos, jac, jdqd, qd, track, index, params, paper, v_return, T, E, lo, hi):
    """One row per wall into E (walls, n), lo, hi (walls,).

    Args:
        pos, jac, jdqd, qd: the snapshot's frame positions (F, 3), Jacobians (F, 6, n), J̇q̇
            (F, 6) and the joint velocity (n,).
        track: measured minus commanded frame positions (F, 3) [m].
        index: (2, walls) int: rows ``FRAME`` (snapshot frame) and ``AXIS`` (0, 1, 2; -1: the
            wall's coordinate is n·p, n its normal).
        params: (WALL_PARAMS, walls) float: rows ``SIGN`` (+1 for ``<=``, -1 for ``>=``),
            ``VALUE`` [m], ``A_MAX`` [m/s²], the uncertainty ``DP``, ``DV``, ``NU_P``,
            ``NU_V``, ``DA`` and a slanted wall's unit normal ``NX``, ``NY``, ``NZ``.
        paper: (walls,) bool: the paper's set (eq. 22) instead of the tightened one.
        v_return: the statement's speed [m/s]: a frame beyond its wall is brought back along the
            wall's normal at sqrt(v_return² - (its speed along the wall)²), so that the return
            does not add to its motion along the wall beyond the limit, and at no less than
            ``RETURN_MIN_SHARE`` of v_return.

    Returns:
        True when every wall is robustly recoverable.
    """
    ok = True
    for i in range(index.shape[1]):
        k, a, sg = index[FRAME, i], index[AXIS, i], params[SIGN, i]
        v = 0.0
        speed2 = 0.0  # the frame's squared linear speed
        for c in range(3):
            vc = 0.0
            for j in range(qd.shape[0]):
                vc += jac[k, c, j] * qd[j]
            speed2 += vc * vc
            if c == a:
                v = vc
            elif a < 0:
                v += params[NX + c, i] * vc
        if a >= 0:  # across a world axis: that coordinate
            for j in range(qd.shape[0]):
                E[i, j] = jac[k, a, j]
            x, drift, off = pos[k, a], jdqd[k, a], track[k, a]
        else:  # slanted: the coordinate n·p, its row nᵀJ
            x, drift, off = 0.0, 0.0, 0.0
            for j in range(qd.shape[0]):
                E[i, j] = 0.0
            for c in range(3):
                nc = params[NX + c, i]
                x += nc * pos[k, c]
                drift += nc * jdqd[k, c]
                off += nc * track[k, c]
                for j in range(qd.shape[0]):
                    E[i, j] += nc * jac[k, c, j]
        # a frame beyond its wall comes back at the statement's speed counting the speed it has
        # along the wall: the return adds no more than the speed limit allows
        along2 = max(speed2 - v * v, 0.0)
        back = v_return
        if v_return < np.inf:  # (and never less than a share of it: a frame beyond always comes back)
            back = max(np.sqrt(max(v_return * v_return - along2, 0.0)), RETURN_MIN_SHARE * v_return)
        limit = params[VALUE, i] - off
        val, _, _, rec = bound_kernel(sg * x, sg * v, sg * limit, params[A_MAX, i], T, params[DP, i],
                                      params[DV, i], params[NU_P, i], params[NU_V, i], params[DA, i], paper[i],
                                      False, back)
        bound = sg * val - drift
        if sg < 0:
            lo[i], hi[i] = bound, np.inf
        else:
            lo[i], hi[i] = -np.inf, bound
        ok = ok and rec
    return ok


class Walls:
    """All walls of a plan as one constraint family: one row per wall.

    ``>=`` walls are ``upper_bound`` mirrored (sign -1), as ``bounds.lower_bound`` does; one kernel
    call writes every row.

    In position mode the controller plans on the commanded state and the real frame sits off it by
    the axis controller's tracking error (a push deflects the arm by a millimetre or more, beyond
    the paper's 1 mm bound).  That error is measured (``RowContext.tracking``), so each wall is
    moved by it for this cycle: the commanded frame keeps the real one on the allowed side; the
    error's change over one period is left to the uncertainty box.
    """

    name = "walls"
    soft_weight = 1e4

    def __init__(self, walls: list[Wall] | tuple[Wall, ...]):
        self.walls = tuple(walls)
        self.names = tuple(w.name for w in self.walls)
        self._frames = tuple(dict.fromkeys(w.frame for w in self.walls))  # distinct, in order
        self._axis = np.array([-1 if w.normal is not None else AXIS_INDEX[w.axis] for w in self.walls],
                              dtype=np.int64)
        self._params = {}
        for nominal in (False, True):
            params = np.empty((WALL_PARAMS, len(self.walls)))
            params[SIGN] = [-1.0 if w.side == ">=" else 1.0 for w in self.walls]
            params[VALUE] = [w.value for w in self.walls]
            params[A_MAX] = [w.a_max for w in self.walls]
            for row, key in ((DP, "dp"), (DV, "dv"), (NU_P, "nu_p"), (NU_V, "nu_v"), (DA, "da")):
                params[row] = [0.0 if nominal else getattr(w.unc, key) for w in self.walls]
            for c, row in enumerate((NX, NY, NZ)):
                params[row] = [0.0 if w.normal is None else float(w.normal[c]) for w in self.walls]
            self._params[nominal] = params
        self._paper = np.array([w.variant == "paper" for w in self.walls], dtype=np.bool_)
        self._index: dict[tuple[str, ...], np.ndarray] = {}
        self._no_tracking: dict[int, np.ndarray] = {}  # zero tracking error per frame count

    def fill(self, ctx: RowContext, block: Block) -> bool:
        snap = ctx.snapshot
        index = self._index.get(snap.frame_names)
        if index is None:  # where this snapshot stacks each wall's frame
            frame = [snap.index(w.frame) for w in self.walls]
            index = self._index[snap.frame_names] = np.array([frame, self._axis], dtype=np.int64).reshape(2, -1)  # FRAME, AXIS
        track = ctx.tracking
        if track is None:
            track = self._no_tracking.get(len(snap.frame_names))
            if track is None:
                track = self._no_tracking[len(snap.frame_names)] = np.zeros((len(snap.frame_names), 3))
        return _wall_rows(snap.pos, snap.jac, snap.jdot_qdot, snap.qd, track, index, self._params[ctx.nominal],
                          self._paper, ctx.return_speed, ctx.period, block.E, block.lo, block.hi)

