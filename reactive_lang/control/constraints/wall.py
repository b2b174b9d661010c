"""Virtual walls: half-spaces of a frame's world position (Section 6.1), robust per Section 5.

``\\y-wall>=-0.4`` keeps y >= -0.4 m for the TCP and the elbow: each is one row
J_axis u >= p̈_inf - J̇q̇_axis with p̈_inf from ``bounds.lower_bound``.  A wall in a slanted frame
is the half-space n·p >= d (or <=) of a unit world normal n: its row is nᵀJ u >= p̈_inf - nᵀJ̇q̇,
the same bound on the coordinate n·p.  A statement's walls are one ``Walls`` family (one kernel
call, one block of rows per cycle).

While the gripper holds an object, each wall also keeps the object's sphere (``HeldObject``: its
centre X fixed in the TCP frame, at offset o from the TCP, radius r) inside: a row of the same
closed form on the coordinate n·X against the plane moved in by r, with X's Jacobian J_v + J_ω×o
and drift J̇q̇_v + α×o + ω×(ω×o), as the obstacle rows move a capsule's point
(``obstacle.pair_row``).  The family checks itself (``Walls.check``): each frame's true positions
and, where the simulator stepped it, its boxes over the physics steps; a held object's true
centre while it was held.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


from reactive_lang.control.bounds import Uncertainty, bound_kernel, effective_variant
from reactive_lang.control.constraints import GroundTruth, RowContext, Violation, first_breach
from reactive_lang.control.constraints.point import point_column, point_drift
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


def stepped_margin(margin, side: str, normal, pos: np.ndarray,
                   boxes: tuple[np.ndarray, np.ndarray] | None) -> np.ndarray:
    """Worst margin [m] (K,) of a frame to a wall in each row: at the row's position ``pos``
    (K, 3) and, with ``boxes`` (the frame's lowest and highest coordinates over the row's physics
    steps, (K, 3) each; NaN where a cycle was not stepped), at the boxes' worst point (a corner:
    the min or max corner for a wall across a world axis, ``worst_corner`` for a slanted one).

    Args:
        margin: the wall's signed distance of points (..., 3) -> (...) [m], >= 0 inside.
        side, normal: the wall's side and unit normal (None: across a world axis).
    """
    m = margin(pos)
    if boxes is None:
        return m
    lo, hi = boxes
    if normal is not None:
        return np.fmin(m, margin(worst_corner(side, lo, hi, normal)))
    return np.fmin(np.fmin(m, margin(lo)), margin(hi))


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
    #: the frame as checks name it (``tcp``, ``elbow``, ``tool``: the log's ``*_pos`` columns);
    #: "": ``frame``
    link: str = ""
    #: the constraint in words for a violation (``wall y >= -0.4 (line 3)``); "": ``name``
    label: str = ""
    #: a held object's name (``HeldObject.name``): the row keeps its sphere, centre ``offset`` [m]
    #: (3,) in ``frame`` (the TCP) and ``radius`` [m], inside the wall; None: the frame's origin
    held: str | None = None
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "variant", effective_variant(self.a_max, self.period, self.unc, self.variant))

    @property
    def name(self) -> str:
        who = self.frame if self.held is None else f"held({self.held})"
        if self.normal is not None:
            return f"wall_{who}_n({','.join(f'{c:.3g}' for c in self.normal)}){self.side}{self.value:g}"
        return f"wall_{who}_{self.axis}{self.side}{self.value:g}"

    @property
    def checked_as(self) -> str:
        """What a violation of this row names: the frame (``link``), or ``held(<object>)``."""
        return f"held({self.held})" if self.held is not None else (self.link or self.frame)

    def margin(self, pos: np.ndarray) -> float:
        """Signed distance to the wall [m], >= 0 on the allowed side."""
        return float(wall_margin(self.axis, self.side, self.value, pos, self.normal))

    def margins(self, points: np.ndarray) -> np.ndarray:
        """``margin`` of points (..., 3) [m] -> (...)."""
        return wall_margin(self.axis, self.side, self.value, points, self.normal)

    def check(self, truth: GroundTruth) -> Violation | None:
        """This row's breach over ``truth``'s rows, None if it held: the frame's true position
        and physics-step boxes (``stepped_margin``); a held object's surface from its true centre,
        over the rows it was held."""
        if self.held is None:
            link = self.link or self.frame
            m = stepped_margin(self.margins, self.side, self.normal, truth.positions(link), truth.boxes(link))
        else:
            centre = truth.object_pos(self.held)
            if centre is None:
                return None
            m = np.where(truth.held(self.held), self.margins(centre) - self.radius, np.nan)
        return first_breach(self.label or self.name, self.checked_as, m, truth.t)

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
#: (``NX``..``NZ``: a slanted wall's normal; ``OX``..``OZ``, ``RADIUS``: a held object's sphere,
#: its centre in the frame and its radius).
SIGN, VALUE, A_MAX, DP, DV, NU_P, NU_V, DA, NX, NY, NZ, OX, OY, OZ, RADIUS = range(15)
WALL_PARAMS = 15
#: Rows of the wall index array (3, walls): the snapshot frame row, the world axis (-1: the
#: wall has a normal, ``NX``..``NZ``) and whether the row keeps a sphere on the frame (1) or the
#: frame's origin (0).
FRAME, AXIS, SPHERE = 0, 1, 2


@njit(cache=True)
def _sphere_point(pos, rot, jac, jdqd, qd, k, params, i, X, JX, AX):
    """The world position X (3,), the Jacobian JX (3, n) and the drift AX (3,) (ẍ = JX u + AX)
    of wall ``i``'s sphere centre, at ``params[OX:OZ + 1, i]`` in frame row k: X = p + R o,
    JX = J_v + J_ω × o_w, AX = J̇q̇_v + α × o_w + ω × (ω × o_w) with o_w = R o
    (``constraints.point``, as the obstacle rows' ``pair_row``)."""
    ox = oy = oz = 0.0
    for c, r in ((0, OX), (1, OY), (2, OZ)):
        o = params[r, i]
        ox += rot[k, 0, c] * o
        oy += rot[k, 1, c] * o
        oz += rot[k, 2, c] * o
    X[0], X[1], X[2] = pos[k, 0] + ox, pos[k, 1] + oy, pos[k, 2] + oz
    wx = wy = wz = 0.0
    for j in range(qd.shape[0]):
        JX[0, j], JX[1, j], JX[2, j] = point_column(jac, k, j, ox, oy, oz)
        wx += jac[k, 3, j] * qd[j]
        wy += jac[k, 4, j] * qd[j]
        wz += jac[k, 5, j] * qd[j]
    AX[0], AX[1], AX[2] = point_drift(jdqd, k, wx, wy, wz, ox, oy, oz)


@njit(cache=True)
def _wall_rows(pos, rot, jac, jdqd, qd, track, index, params, paper, v_return, T, E, lo, hi, X, JX, AX):
    """One row per wall into E (walls, n), lo, hi (walls,).

    Args:
        pos, rot, jac, jdqd, qd: the snapshot's frame positions (F, 3), rotations (F, 3, 3),
            Jacobians (F, 6, n), J̇q̇ (F, 6) and the joint velocity (n,).
        track: measured minus commanded frame positions (F, 3) [m] (a sphere's row takes its
            frame's).
        index: (3, walls) int: rows ``FRAME`` (snapshot frame), ``AXIS`` (0, 1, 2; -1: the
            wall's coordinate is n·p, n its normal) and ``SPHERE`` (1: a held object's sphere).
        params: (WALL_PARAMS, walls) float: rows ``SIGN`` (+1 for ``<=``, -1 for ``>=``),
            ``VALUE`` [m], ``A_MAX`` [m/s²], the uncertainty ``DP``, ``DV``, ``NU_P``,
            ``NU_V``, ``DA``, a slanted wall's unit normal ``NX``, ``NY``, ``NZ`` and a sphere's
            centre in the frame ``OX``, ``OY``, ``OZ`` [m] and ``RADIUS`` [m].
        paper: (walls,) bool: the paper's set (eq. 22) instead of the tightened one.
        v_return: the statement's speed [m/s]: a frame beyond its wall is brought back along the
            wall's normal at sqrt(v_return² - (its speed along the wall)²), so that the return
            does not add to its motion along the wall beyond the limit, and at no less than
            ``RETURN_MIN_SHARE`` of v_return.
        X, JX, AX: scratch (3,), (3, n), (3,) for a sphere's centre (``_sphere_point``).

    Returns:
        True when every wall is robustly recoverable.
    """
    ok = True
    for i in range(index.shape[1]):
        k, a, sg = index[FRAME, i], index[AXIS, i], params[SIGN, i]
        limit = params[VALUE, i]
        if index[SPHERE, i]:  # the sphere's centre, against the plane moved in by its radius
            _sphere_point(pos, rot, jac, jdqd, qd, k, params, i, X, JX, AX)
            p_, J_, A_ = X, JX, AX
            limit -= sg * params[RADIUS, i]
        else:
            p_, J_, A_ = pos[k], jac[k], jdqd[k]
        v = 0.0
        speed2 = 0.0  # the point's squared linear speed
        for c in range(3):
            vc = 0.0
            for j in range(qd.shape[0]):
                vc += J_[c, j] * qd[j]
            speed2 += vc * vc
            if c == a:
                v = vc
            elif a < 0:
                v += params[NX + c, i] * vc
        if a >= 0:  # across a world axis: that coordinate
            for j in range(qd.shape[0]):
                E[i, j] = J_[a, j]
            x, drift, off = p_[a], A_[a], track[k, a]
        else:  # slanted: the coordinate n·p, its row nᵀJ
            x, drift, off = 0.0, 0.0, 0.0
            for j in range(qd.shape[0]):
                E[i, j] = 0.0
            for c in range(3):
                nc = params[NX + c, i]
                x += nc * p_[c]
                drift += nc * A_[c]
                off += nc * track[k, c]
                for j in range(qd.shape[0]):
                    E[i, j] += nc * J_[c, j]
        # a frame beyond its wall comes back at the statement's speed counting the speed it has
        # along the wall: the return adds no more than the speed limit allows
        along2 = max(speed2 - v * v, 0.0)
        back = v_return
        if v_return < np.inf:  # (and never less than a share of it: a frame beyond always comes back)
            back = max(np.sqrt(max(v_return * v_return - along2, 0.0)), RETURN_MIN_SHARE * v_return)
        limit -= off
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
    """All walls of a plan as one constraint family: one row per wall (and per wall, while an
    object is held, one for its sphere: ``Wall.held``).

    ``>=`` walls are ``upper_bound`` mirrored (sign -1), as ``bounds.lower_bound`` does; one kernel
    call writes every row.

    In position mode the controller plans on the commanded state and the real frame sits off it by
    the axis controller's tracking error (a push deflects the arm by a millimetre or more, beyond
    the paper's 1 mm bound).  That error is measured (``RowContext.tracking``), so each wall is
    moved by it for this cycle: the commanded frame keeps the real one on the allowed side; the
    error's change over one period is left to the uncertainty box.

    Attributes:
        needs: the frames the rows read (``Checked``).
    """

    name = "walls"
    soft_weight = 1e4

    def __init__(self, walls: list[Wall] | tuple[Wall, ...]):
        self.walls = tuple(walls)
        self.names = tuple(w.name for w in self.walls)
        self.needs = tuple(dict.fromkeys(w.frame for w in self.walls))  # distinct, in order
        self._axis = np.array([-1 if w.normal is not None else AXIS_INDEX[w.axis] for w in self.walls],
                              dtype=np.int64)
        self._sphere = np.array([w.held is not None for w in self.walls], dtype=np.int64)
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
            for c, row in enumerate((OX, OY, OZ)):
                params[row] = [float(w.offset[c]) for w in self.walls]
            params[RADIUS] = [float(w.radius) for w in self.walls]
            self._params[nominal] = params
        self._paper = np.array([w.variant == "paper" for w in self.walls], dtype=np.bool_)
        self._index: dict[tuple[str, ...], np.ndarray] = {}
        self._no_tracking: dict[int, np.ndarray] = {}  # zero tracking error per frame count
        self._scratch: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # a sphere's X, JX, AX

    def check(self, truth: GroundTruth) -> list[Violation]:
        """Each row's breach over ``truth``'s rows (``Wall.check``), in row order."""
        return [v for v in (w.check(truth) for w in self.walls) if v is not None]

    def fill(self, ctx: RowContext, block: Block) -> bool:
        snap = ctx.snapshot
        index = self._index.get(snap.frame_names)
        if index is None:  # where this snapshot stacks each wall's frame
            frame = [snap.index(w.frame) for w in self.walls]
            index = self._index[snap.frame_names] = np.array([frame, self._axis, self._sphere],
                                                             dtype=np.int64).reshape(3, -1)  # FRAME, AXIS, SPHERE
        track = ctx.tracking
        if track is None:
            track = self._no_tracking.get(len(snap.frame_names))
            if track is None:
                track = self._no_tracking[len(snap.frame_names)] = np.zeros((len(snap.frame_names), 3))
        n = snap.qd.shape[0]
        if self._scratch is None or self._scratch[1].shape[1] != n:
            self._scratch = (np.empty(3), np.empty((3, n)), np.empty(3))
        return _wall_rows(snap.pos, snap.rot, snap.jac, snap.jdot_qdot, snap.qd, track, index,
                          self._params[ctx.nominal], self._paper, ctx.return_speed, ctx.period, block.E, block.lo,
                          block.hi, *self._scratch)
