"""Keep every link of the arm clear of the scene's obstacles and of the table, robust per Section 5.

Each link is a set of capsules (``robot/geometry.link_capsules``: its collision geoms, enclosed);
each obstacle a core (a point for a sphere, a vertical segment for a capsule, the box itself) with
a radius, the table the half-space above its surface.  For a capsule k and an obstacle m the
constrained scalar is the distance between their surfaces,

    d = |X - Y| - r_k - r_m,   X on the link's axis, Y on the obstacle's core, closest,

with n = (X - Y)/|X - Y| (the table: n = +z, X the axis end nearer to it).  X moves with its link
frame (offset o = X - p_link): ẋ_X = (J_v - [o]× J_ω) q̇, so

    ḋ = n·ẋ_X,   d̈ = n·ẍ_X + ẋ_Xᵀ H ẋ_X,   ẍ_X = J_X u + J̇q̇_v + α×o + ω×(ω×o),

where H = (P_S - n nᵀ)/|X - Y| is the Hessian of the distance to the core at X (P_S projects on
the core's directions X lies beyond: all three for a point or a segment's end, the two across a
segment's axis, the box's axes X is outside of; 0 for the table).  The sliding of X along the
link's axis is neglected (as the line-of-sight rows do), and so is the change of the terms over
one period: the uncertainty box and the clearance cover them.  The row is

    n·J_X u >= d̈_inf - n·ẍ_X(u=0) - ẋ_XᵀHẋ_X,

with d̈_inf from the one robust closed form (``bounds.bound_kernel``, mirrored as a ``>=`` wall),
so d >= clearance holds for every admissible next state under the declared uncertainty.

Broad phase: only the pairs whose bounding spheres (the table: the capsule's lowest point) come
within ``horizon_m`` of the clearance are measured, and the nearest ``max_rows`` of those get rows;
the family's other rows are free (E = 0), and so is a pair whose distance no joint moves (E = 0).
A link turning about the vertical only (``geometry.level_links``: the first link) has no pair with
the table at all: its height is the robot's build.  The QP's row count is fixed per plan (``QpLayout``), so
``max_rows`` is its budget: the work per cycle is the broad phase (cheap, per pair) plus the rows
of what is near, not of the whole scene.  Each row's current pair is written into
``RunState.labels`` (row label -> ``obstacle:<name>/<link capsule>``), so that a blocked move's
reason and the controller's active set name the obstacle, not a row number.

The family checks itself (``Obstacles.check``): the real parts' distance below the clearance in
the plant's ground truth is a violation, measured by the plant's own geometry where the capsules
at the true poses say a part may have come that near.
"""

from __future__ import annotations

import math

import numpy as np

from reactive_lang.control.bounds import Uncertainty, bound_kernel, effective_variant
from reactive_lang.control.constraints import GroundTruth, RowContext, Violation, first_breach
from reactive_lang.control.constraints.point import point_column, point_drift
from reactive_lang.control.constraints.wall import WALL_UNCERTAINTY
from reactive_lang.control.qp import Block
from reactive_lang.jit import njit
from reactive_lang.robot.geometry import HeldObject, Obstacle, level_links, link_capsules
from reactive_lang.robot.spec import RobotSpec

#: Default clearance between any link and any obstacle or the table [m] (``\clearance``).
DEFAULT_CLEARANCE_M = 0.02
#: A pair gets a row while its bounding spheres are within this of the clearance [m]: beyond the
#: distance the arm can close in a few periods at its speed limits, with room for the nearest
#: ``max_rows`` to be chosen.
HORIZON_M = 0.15
#: Rows a plan reserves for the nearest pairs (the QP's budget; ``Obstacles.max_rows``).
MAX_ROWS = 12
#: How much farther than twice the clearance the check asks the plant's distance (a part
#: farther than that is reported at that distance: well clear) [m].
GAP_REACH_M = 0.01
#: Name of the table in rows, events and reasons.
TABLE = "table"
#: How a row's pair is named (``Obstacles.pair_name``, ``Command.active``): ``obstacle:<obstacle>/<capsule>``.
PAIR_PREFIX = "obstacle:"

#: Core kinds (``Obstacles``' kind array).
POINT, SEGMENT, BOX, PLANE = range(4)
#: Entries of the parameter vector: clearance [m], horizon [m], a_max [m/s²], the uncertainty box.
CLEARANCE, HORIZON, A_MAX, DP, DV, NU_P, NU_V, DA = range(8)
PARAMS = 8
#: Rows of the candidate array (CAND_ROWS, pairs): margin, capsule, obstacle.
C_MARGIN, C_CAPSULE, C_OBSTACLE = range(3)
#: Columns of a candidate's closest points (pairs, NEAR_COLS): X (3), Y (3), their distance, the mask.
N_X, N_Y, N_RHO, N_MASK = 0, 3, 6, 7
NEAR_COLS = 8


@njit(cache=True, inline="always")
def _ends(pos, rot, i, a, b, A, B):
    """The axis ends A, B (3,) in the world of a capsule with ends a, b (3,) in frame row i."""
    for r in range(3):
        sa, sb = pos[i, r], pos[i, r]
        for c in range(3):
            sa += rot[i, r, c] * a[c]
            sb += rot[i, r, c] * b[c]
        A[r], B[r] = sa, sb


@njit(cache=True, inline="always")
def _box_gap(x0, x1, x2, c, h):
    """|x - box| [m] for the box centre c, half-sizes h (3,)."""
    s = 0.0
    for i, x in ((0, x0), (1, x1), (2, x2)):
        v = min(max(x, c[i] - h[i]), c[i] + h[i])
        s += (x - v) * (x - v)
    return math.sqrt(s)


@njit(cache=True)
def closest_pair(A, B, kind, c, h, X, Y):
    """Closest points X (on segment A-B) and Y (on an obstacle's core) and the directions of the
    core X lies beyond, for one pair.  Returns (|X - Y| [m], mask) with mask a bit per world axis
    (bit i: the distance's Hessian has that axis, ``P_S``); for a segment's interior, -1: the two
    axes across it (z).

    Args:
        A, B: the link capsule's axis ends in the world [m] (3,).
        kind: ``POINT``, ``SEGMENT`` (vertical, half-length h[2]), ``BOX`` (half-sizes h) or
            ``PLANE`` (z = c[2], the allowed side above).
        c, h: the core's centre and half-extents [m] (3,).
        X, Y: out (3,).
    """
    if kind == PLANE:
        low = A if A[2] <= B[2] else B
        for i in range(3):
            X[i] = low[i]
            Y[i] = low[i]
        Y[2] = c[2]
        return X[2] - c[2], 0
    if kind == POINT or kind == SEGMENT:
        # the closest points of A-B and the vertical segment c ± h[2] ez (Ericson 5.1.9, ``sight._closest``)
        d1x, d1y, d1z = B[0] - A[0], B[1] - A[1], B[2] - A[2]
        hz = h[2]
        rx, ry, rz = A[0] - c[0], A[1] - c[1], A[2] - (c[2] - hz)
        aa = d1x * d1x + d1y * d1y + d1z * d1z
        e = 4.0 * hz * hz
        f = 2.0 * hz * rz
        if aa <= 1e-12 and e <= 1e-12:
            s, t = 0.0, 0.0
        elif aa <= 1e-12:
            s, t = 0.0, min(max(f / e, 0.0), 1.0)
        else:
            cc = d1x * rx + d1y * ry + d1z * rz
            if e <= 1e-12:
                s, t = min(max(-cc / aa, 0.0), 1.0), 0.0
            else:
                bb = 2.0 * hz * d1z
                den = aa * e - bb * bb
                s = min(max((bb * f - cc * e) / den, 0.0), 1.0) if den > 1e-12 else 0.0
                t = (bb * s + f) / e
                if t < 0.0:
                    t, s = 0.0, min(max(-cc / aa, 0.0), 1.0)
                elif t > 1.0:
                    t, s = 1.0, min(max((bb - cc) / aa, 0.0), 1.0)
        X[0], X[1], X[2] = A[0] + s * d1x, A[1] + s * d1y, A[2] + s * d1z
        Y[0], Y[1], Y[2] = c[0], c[1], c[2] - hz + 2.0 * hz * t
        mask = -1 if kind == SEGMENT and 0.0 < t < 1.0 else 7
        dx, dy, dz = X[0] - Y[0], X[1] - Y[1], X[2] - Y[2]
        return math.sqrt(dx * dx + dy * dy + dz * dz), mask
    # a box: the distance to it is convex along the segment, a golden-section search finds its minimum
    lo, hi = 0.0, 1.0
    g = 0.5 * (math.sqrt(5.0) - 1.0)
    m1, m2 = hi - g, g
    f1 = _box_gap(A[0] + m1 * (B[0] - A[0]), A[1] + m1 * (B[1] - A[1]), A[2] + m1 * (B[2] - A[2]), c, h)
    f2 = _box_gap(A[0] + m2 * (B[0] - A[0]), A[1] + m2 * (B[1] - A[1]), A[2] + m2 * (B[2] - A[2]), c, h)
    for _ in range(36):
        if f1 <= f2:
            hi, m2, f2 = m2, m1, f1
            m1 = hi - g * (hi - lo)
            f1 = _box_gap(A[0] + m1 * (B[0] - A[0]), A[1] + m1 * (B[1] - A[1]), A[2] + m1 * (B[2] - A[2]), c, h)
        else:
            lo, m1, f1 = m1, m2, f2
            m2 = lo + g * (hi - lo)
            f2 = _box_gap(A[0] + m2 * (B[0] - A[0]), A[1] + m2 * (B[1] - A[1]), A[2] + m2 * (B[2] - A[2]), c, h)
    s = 0.5 * (lo + hi)
    mask = 0
    d2 = 0.0
    for i in range(3):
        X[i] = A[i] + s * (B[i] - A[i])
        Y[i] = min(max(X[i], c[i] - h[i]), c[i] + h[i])
        if abs(X[i] - Y[i]) > 1e-12:
            mask |= 1 << i
        d2 += (X[i] - Y[i]) * (X[i] - Y[i])
    return math.sqrt(d2), mask


@njit(cache=True)
def pair_row(pos, rot, jac, jdqd, qd, link, a, b, r_cap, kind, c, h, r_obs, E, work):
    """One pair's distance and row: (d [m], ḋ [m/s], drift [m/s²]) with d̈ = E·u + drift, E (n,)
    written in place.  pos (F, 3), rot (F, 3, 3), jac (F, 6, n), jdqd (F, 6), qd (n,): the
    snapshot's; link: the capsule's frame row; a, b (3,): its axis ends in that frame; r_cap,
    r_obs: the radii [m]; kind, c, h: the obstacle's core (``closest_pair``); work: (4, 3)
    scratch."""
    A, B, X, Y = work[0], work[1], work[2], work[3]
    _ends(pos, rot, link, a, b, A, B)
    rho, mask = closest_pair(A, B, kind, c, h, X, Y)
    return _row_at(pos, jac, jdqd, qd, link, X, Y, rho, mask, r_cap, kind, c, r_obs, E)


@njit(cache=True)
def _row_at(pos, jac, jdqd, qd, link, X, Y, rho, mask, r_cap, kind, c, r_obs, E):
    """``pair_row`` from the pair's closest points X, Y (3,), their distance rho [m] and the
    Hessian's mask (``closest_pair``'s results)."""
    if kind == PLANE:
        nx, ny, nz = 0.0, 0.0, 1.0
    elif rho < 1e-9:  # X on the core itself: away from the core's centre
        nx, ny, nz = X[0] - c[0], X[1] - c[1], X[2] - c[2]
        nd = math.sqrt(nx * nx + ny * ny + nz * nz)
        if nd < 1e-9:
            nx, ny, nz, nd = 0.0, 0.0, 1.0, 1.0
        nx, ny, nz = nx / nd, ny / nd, nz / nd
    else:
        nx, ny, nz = (X[0] - Y[0]) / rho, (X[1] - Y[1]) / rho, (X[2] - Y[2]) / rho
    d = rho - r_cap - r_obs
    ox, oy, oz = X[0] - pos[link, 0], X[1] - pos[link, 1], X[2] - pos[link, 2]
    wx = wy = wz = 0.0
    vx = vy = vz = 0.0
    for j in range(qd.shape[0]):
        cx, cy, cz = point_column(jac, link, j, ox, oy, oz)  # J_X = J_v + J_ω × o
        E[j] = nx * cx + ny * cy + nz * cz
        vx += cx * qd[j]
        vy += cy * qd[j]
        vz += cz * qd[j]
        wx += jac[link, 3, j] * qd[j]
        wy += jac[link, 4, j] * qd[j]
        wz += jac[link, 5, j] * qd[j]
    accx, accy, accz = point_drift(jdqd, link, wx, wy, wz, ox, oy, oz)  # ẍ_X at u = 0
    rate = nx * vx + ny * vy + nz * vz
    curv = 0.0
    if kind != PLANE and rho > 1e-6:
        if mask == -1:  # across a vertical segment
            curv = vx * vx + vy * vy
        else:
            curv = ((vx * vx if mask & 1 else 0.0) + (vy * vy if mask & 2 else 0.0)
                    + (vz * vz if mask & 4 else 0.0))
        curv = max(curv - rate * rate, 0.0) / rho
    return d, rate, nx * accx + ny * accy + nz * accz + curv


@njit(cache=True)
def _broad(pos, rot, link, a, b, r_cap, kind, c, bound_r, horizon, clearance, table_ok, cand, work):
    """Pairs whose bounding volumes are within ``horizon`` of the clearance, into ``cand``
    (3, pairs): rows ``C_MARGIN`` (a lower bound of the margin), ``C_CAPSULE``, ``C_OBSTACLE``;
    returns their count.  table_ok: (k,) whether capsule k has a pair with the table; work: (4, 3)
    scratch."""
    count = 0
    A, B = work[0], work[1]
    for k in range(link.shape[0]):
        _ends(pos, rot, link[k], a[k], b[k], A, B)
        mx, my, mz = 0.5 * (A[0] + B[0]), 0.5 * (A[1] + B[1]), 0.5 * (A[2] + B[2])
        lx, ly, lz = B[0] - A[0], B[1] - A[1], B[2] - A[2]
        half = 0.5 * math.sqrt(lx * lx + ly * ly + lz * lz)
        for m in range(kind.shape[0]):
            if kind[m] == PLANE:
                if not table_ok[k]:
                    continue
                gap = min(A[2], B[2]) - c[m, 2] - r_cap[k]
            else:
                dx, dy, dz = mx - c[m, 0], my - c[m, 1], mz - c[m, 2]
                gap = (math.sqrt(dx * dx + dy * dy + dz * dz)
                       - half - r_cap[k] - bound_r[m])
            if gap - clearance <= horizon:
                cand[C_MARGIN, count] = gap - clearance
                cand[C_CAPSULE, count] = k
                cand[C_OBSTACLE, count] = m
                count += 1
    return count


@njit(cache=True)
def _obstacle_rows(pos, rot, jac, jdqd, qd, e_q, link, a, b, r_cap, kind, c, h, r_obs, bound_r, table_ok, params,
                   paper, v_return, T, cand, near, chosen, E, lo, hi, margins, work):
    """The rows of the nearest pairs into E (R, n), lo, hi (R,), the rest free; ``chosen`` (2, R)
    gets each row's (capsule, obstacle), -1 for a free row, ``margins`` (R,) its margin d -
    clearance [m].  e_q: measured minus commanded joints (n,) [rad] (position mode; zeros
    otherwise): the real link is E·e_q farther.  table_ok: (k,) capsule k has a pair with the
    table.  near: (pairs, NEAR_COLS) scratch, each candidate's closest points (``closest_pair``,
    measured once for the ordering and the row).  work: (4, 3) scratch.  Returns (every row
    recoverable, pairs measured)."""
    count = _broad(pos, rot, link, a, b, r_cap, kind, c, bound_r, params[HORIZON], params[CLEARANCE], table_ok,
                   cand, work)
    R = E.shape[0]
    # narrow phase over the candidates: the true margin
    for p in range(count):
        k, m = int(cand[C_CAPSULE, p]), int(cand[C_OBSTACLE, p])
        _ends(pos, rot, link[k], a[k], b[k], work[0], work[1])
        rho, mask = closest_pair(work[0], work[1], kind[m], c[m], h[m], near[p, N_X:N_X + 3], near[p, N_Y:N_Y + 3])
        near[p, N_RHO], near[p, N_MASK] = rho, mask
        cand[C_MARGIN, p] = rho - r_cap[k] - r_obs[m] - params[CLEARANCE]
    order = np.argsort(cand[C_MARGIN, :count], kind="mergesort")  # stable: ties keep the pair order
    ok = True
    row = 0
    for p in order:
        if row >= R:
            break
        k, m = int(cand[C_CAPSULE, p]), int(cand[C_OBSTACLE, p])
        d, v, drift = _row_at(pos, jac, jdqd, qd, link[k], near[p, N_X:N_X + 3], near[p, N_Y:N_Y + 3],
                              near[p, N_RHO], int(near[p, N_MASK]), r_cap[k], kind[m], c[m], r_obs[m], E[row])
        shift = 0.0
        norm2 = 0.0
        for j in range(E.shape[1]):
            shift += E[row, j] * e_q[j]
            norm2 += E[row, j] * E[row, j]
        if norm2 < 1e-12:  # no joint moves this distance here (a base link over the table): nothing to keep
            continue
        chosen[0, row], chosen[1, row] = k, m
        # d >= clearance is an upper bound on -d (a ``>=`` wall, mirrored), the real link's distance d + shift
        val, _, _, rec = bound_kernel(-d, -v, -(params[CLEARANCE] - shift), params[A_MAX], T, params[DP],
                                      params[DV], params[NU_P], params[NU_V], params[DA], paper, False, v_return)
        lo[row], hi[row] = -val - drift, np.inf
        margins[row] = d + shift - params[CLEARANCE]
        ok = ok and rec
        row += 1
    for rest in range(row, R):
        chosen[0, rest], chosen[1, rest] = -1, -1
        for j in range(E.shape[1]):
            E[rest, j] = 0.0
        lo[rest], hi[rest] = -np.inf, np.inf
        margins[rest] = np.inf
    return ok, count


@njit(cache=True)
def _true_gaps(pos, rot, frame, a, b, r_cap, kind, c, h, r_obs, bound_r, table_ok, reach, out, work):
    """Each pair's distance between surfaces [m] in each row, into ``out`` (K, k, m): capsule k's
    axis ends a[k], b[k] (3,) in its frame ``frame[k]`` of the rows' poses pos (K, F, 3), rot
    (K, F, 3, 3); +inf for a pair whose bounding volumes stay farther than ``reach`` [m] (it did
    not come near: not measured) and for a capsule's table pair it has none of (``table_ok``);
    NaN where its frame's pose is NaN (a held object in a row it was not held).  kind, c, h,
    r_obs, bound_r: the obstacles' cores, radii and bounding radii (``_broad``); work: (4, 3)."""
    A, B, X, Y = work[0], work[1], work[2], work[3]
    for t in range(pos.shape[0]):
        for k in range(a.shape[0]):
            _ends(pos[t], rot[t], frame[k], a[k], b[k], A, B)
            if not (math.isfinite(A[0]) and math.isfinite(B[0])):
                for m in range(kind.shape[0]):
                    out[t, k, m] = np.nan
                continue
            mx, my, mz = 0.5 * (A[0] + B[0]), 0.5 * (A[1] + B[1]), 0.5 * (A[2] + B[2])
            lx, ly, lz = B[0] - A[0], B[1] - A[1], B[2] - A[2]
            half = 0.5 * math.sqrt(lx * lx + ly * ly + lz * lz)
            for m in range(kind.shape[0]):
                if kind[m] == PLANE:
                    near = table_ok[k] and min(A[2], B[2]) - c[m, 2] - r_cap[k] <= reach
                else:
                    dx, dy, dz = mx - c[m, 0], my - c[m, 1], mz - c[m, 2]
                    near = math.sqrt(dx * dx + dy * dy + dz * dz) - half - r_cap[k] - bound_r[m] <= reach
                if near:
                    rho, _ = closest_pair(A, B, kind[m], c[m], h[m], X, Y)
                    out[t, k, m] = rho - r_cap[k] - r_obs[m]
                else:
                    out[t, k, m] = np.inf


class Obstacles:
    """Every link capsule against every obstacle and the table: one family, ``max_rows`` rows for
    the nearest pairs (module docstring).

    Args:
        obstacles: the scene's obstacles (``robot.geometry.Obstacle``).
        robot: the robot whose links keep clear (its ``link_capsules``).
        table_z: the table's surface height [m] (world z), or None for no table.
        clearance: the least distance kept between any link and any obstacle [m].
        a_max: deceleration of a distance the invariant set assumes [m/s²].
        unc: uncertainty of distances and their rates (default the walls', 1 mm and 1 mm/s).
        period: control period [s]; variant: robust set.
        max_rows: the rows reserved (the QP's budget for what is near).
        horizon: the broad phase's reach beyond the clearance [m].
        held: the objects the gripper holds (``robot.geometry.HeldObject``): each a sphere on
            the TCP frame, kept clear of the obstacles as a link is, with no row with the table
            (a held object is put down on it); () for none.
        table_spared: link frames whose capsules get no row with the table (the fingers of a
            ``Grasp``, which reach around an object resting on it).
    """

    name = "obstacles"
    soft_weight = 1e4  # as a wall

    def __init__(self, obstacles: tuple[Obstacle, ...], robot: RobotSpec, table_z: float | None = None,
                 clearance: float = DEFAULT_CLEARANCE_M, a_max: float = 1.0, unc: Uncertainty = WALL_UNCERTAINTY,
                 period: float = 0.004, variant: str = "tightened", max_rows: int = MAX_ROWS,
                 horizon: float = HORIZON_M, held: tuple[HeldObject, ...] = (),
                 table_spared: tuple[str, ...] = ()):
        caps = link_capsules(robot)
        self.obstacles = tuple(obstacles)
        self.held = tuple(held)
        self.clearance = float(clearance)
        self.links = caps.links + ((robot.tcp,) if held and robot.tcp not in caps.links else ())
        #: the frames the rows read: the links with capsules (and the TCP, with a held object)
        self.needs = self.links
        self.capsule_names = caps.names + tuple(f"held/{h.name}" for h in held)
        self._body = np.concatenate([caps.body, np.full(len(held), self.links.index(robot.tcp) if held else 0, np.int64)])
        centres = [np.asarray(h.centre, float).reshape(1, 3) for h in held]
        self._a = np.vstack([caps.a] + centres)  # a sphere: a capsule of zero length
        self._b = np.vstack([caps.b] + centres)
        self._r = np.concatenate([caps.radius, np.array([float(h.radius) for h in held])])
        self.obstacle_names = tuple(o.name for o in self.obstacles) + ((TABLE,) if table_z is not None else ())
        kinds = [{"sphere": POINT, "capsule": SEGMENT, "box": BOX}[o.shape] for o in self.obstacles]
        centres = [np.asarray(o.pos, float) for o in self.obstacles]
        halves = [o.half_extent for o in self.obstacles]
        radii = [o.radius for o in self.obstacles]
        bound = [o.bounding_radius for o in self.obstacles]
        if table_z is not None:
            kinds.append(PLANE)
            centres.append(np.array([0.0, 0.0, float(table_z)]))
            halves.append(np.zeros(3))
            radii.append(0.0)
            bound.append(0.0)
        self._kind = np.array(kinds, np.int64)
        self._c = np.array(centres, float).reshape(-1, 3)
        self._h = np.array(halves, float).reshape(-1, 3)
        self._ro = np.array(radii, float)
        self._bound = np.array(bound, float)
        self.max_rows = int(max_rows)
        self.names = tuple(f"obstacle_{i}" for i in range(self.max_rows))
        self.paper = effective_variant(a_max, period, unc, variant) == "paper"
        self._params = {}
        for nominal in (False, True):
            p = np.empty(PARAMS)
            p[CLEARANCE], p[HORIZON], p[A_MAX] = self.clearance, horizon, a_max
            p[DP], p[DV], p[NU_P], p[NU_V], p[DA] = (0.0,) * 5 if nominal else (unc.dp, unc.dv, unc.nu_p, unc.nu_v,
                                                                                 unc.da)
            self._params[nominal] = p
        spared = set(table_spared) | set(level_links(robot))  # (a level link: no joint moves its height)
        self._table_ok = np.array([self.links[j] not in spared for j in caps.body] + [False] * len(held), np.bool_)
        pairs = len(self._r) * len(self._kind)
        self._cand = np.empty((3, max(pairs, 1)))
        self._near = np.empty((max(pairs, 1), NEAR_COLS))
        self._chosen = np.full((2, self.max_rows), -1, np.int64)
        self._margins = np.empty(self.max_rows)
        self._rows: dict[tuple[str, ...], np.ndarray] = {}
        self._zero: np.ndarray | None = None
        self._work = np.empty((4, 3))
        self._pair_names = [[self.pair_name(k, m) for m in range(len(self._kind))] for k in range(len(self._r))]
        #: the labels last written (``RunState.labels``) and the rows' pairs they were written for
        self._labelled: tuple[dict[str, str] | None, bytes] = (None, b"")

    def pair_name(self, capsule: int, obstacle: int) -> str:
        """``obstacle:<name>/<link capsule>`` of a pair (indices into ``capsule_names`` and
        ``obstacle_names``)."""
        return f"{PAIR_PREFIX}{self.obstacle_names[obstacle]}/{self.capsule_names[capsule]}"

    def gaps(self, snapshot) -> list[tuple[float, str]]:
        """Every pair's gap at the snapshot's state, surface to surface [m] (negative: they
        overlap by that much), with the pair's name (``pair_name``), the nearest first; the table's
        pairs where a capsule has a row with it.  For checks, not the control cycle.

        Args:
            snapshot: the kinematics (``robot.model.Snapshot``) with the link frames.
        """
        rows = self.link_rows(snapshot.frame_names)
        ends, X, Y = np.empty((2, 3)), np.empty(3), np.empty(3)
        out = []
        for k, row in enumerate(rows.tolist()):
            _ends(snapshot.pos, snapshot.rot, row, self._a[k], self._b[k], ends[0], ends[1])
            for m, kind in enumerate(self._kind.tolist()):
                if kind == PLANE and not self._table_ok[k]:
                    continue
                d, _ = closest_pair(ends[0], ends[1], kind, self._c[m], self._h[m], X, Y)
                out.append((float(d - self._r[k] - self._ro[m]), self.pair_name(k, m)))
        return sorted(out)

    def clearance_label(self, obstacle: int) -> str:
        """The constraint in words for a violation of obstacle ``obstacle`` (an index into
        ``obstacle_names``): ``clearance >= 2 cm from post``, ``... from the table``."""
        name = "the table" if obstacle == len(self.obstacles) else self.obstacle_names[obstacle]
        return f"clearance >= {1e2 * self.clearance:g} cm from {name}"

    def check(self, truth: GroundTruth) -> list[Violation]:
        """What the plant broke of the clearance over ``truth``'s rows: for each obstacle (the
        table too) and each link (and each held object, ``held(<name>)``, over the rows it was
        held), the breach of distance >= clearance: the first breach's time and the worst depth
        (``first_breach``), the earliest first.

        The distance is the plant's: between the surfaces of the link's own geoms (a held
        object's own geom) and the obstacle's (``GroundTruth.gaps``: MuJoCo's ``mj_geomDistance``
        in a simulated run), so that a breach is of the real part, as a wall's is of the real
        frame at the wall's declared value, whatever margin the rows kept inside it; a contact
        (distance < 0) is one, by the clearance and the depth.  It is measured only where the
        family's own capsules, at the true poses (the plant's kinematics of each link at each
        row's true joints and finger opening, ``GroundTruth.poses``; a held object's sphere about
        its true centre, ``GroundTruth.object_pos``), came inside the clearance: they enclose
        the geoms, so nowhere else can the part have (the fingers' boxes are up to 13 mm inside
        their capsules at the tips).  Where the truth has no geometry (``rl.Executor``) the
        capsules' distance stands, on the safe side.  Only the pairs whose bounding volumes came
        within the clearance are measured (the rows' broad phase: the others cannot have);
        checked per row (cycle), not per physics step.
        """
        t, held = truth.t, len(self.held)
        body = self._body[: len(self._body) - held]
        links = tuple(dict.fromkeys(self.links[j] for j in body))
        pos, rot = truth.poses(links)
        frame = np.array([links.index(self.links[j]) for j in body] + [len(links) + i for i in range(held)], np.int64)
        a, b = self._a.copy(), self._b.copy()
        if held:  # a held object: its sphere about its true centre, where it was held (NaN elsewhere)
            extra = np.full((len(t), held, 3), np.nan)
            for i, h in enumerate(self.held):
                centre = truth.object_pos(h.name)
                if centre is not None:
                    extra[:, i] = np.where(truth.held(h.name)[:, None], centre, np.nan)
            pos = np.concatenate([pos, extra], axis=1)
            rot = np.concatenate([rot, np.broadcast_to(np.eye(3), (len(t), held, 3, 3))], axis=1)
            a[len(body):] = b[len(body):] = 0.0  # its centre is its frame's origin
        gaps = np.empty((len(t), len(a), len(self._kind)))
        _true_gaps(np.ascontiguousarray(pos), np.ascontiguousarray(rot), frame, a, b, self._r, self._kind, self._c,
                   self._h, self._ro, self._bound, self._table_ok, self.clearance, gaps, np.empty((4, 3)))
        who = list(links) + [f"held({h.name})" for h in self.held]
        found = []
        for m in range(len(self._kind)):
            for w, name in enumerate(who):
                margin = np.fmin.reduce(gaps[:, frame == w, m], axis=1) - self.clearance  # (NaN: not held)
                inside = np.flatnonzero(margin < 0)
                if not len(inside):
                    continue
                # the capsules enclose the geoms: only where they came inside does the plant's own
                # geometry have to say how near the real part came
                real = truth.gaps(name, self.obstacle_names[m], inside, 2.0 * self.clearance + GAP_REACH_M)
                if real is not None:
                    margin[inside] = real - self.clearance
                v = first_breach(self.clearance_label(m), name, margin, t)
                if v is not None:
                    found.append(v)
        return sorted(found, key=lambda v: v.t)

    def link_rows(self, snapshot_frames: tuple[str, ...]) -> np.ndarray:
        """Each capsule's row in a snapshot with ``snapshot_frames`` (k,) int (``KeyError``: a link
        frame the snapshot lacks)."""
        rows = self._rows.get(snapshot_frames)
        if rows is None:
            index = {f: i for i, f in enumerate(snapshot_frames)}
            missing = [f for f in self.links if f not in index]
            if missing:
                raise KeyError(f"the snapshot lacks the link frames {missing} the obstacle rows need")
            rows = self._rows[snapshot_frames] = np.array([index[f] for f in self.links], np.int64)[self._body]
        return rows

    def _label(self, labels: dict[str, str]) -> None:
        """Each row's pair into ``labels`` (``RunState.labels``), the free rows' labels removed."""
        names, pairs = self.names, self._pair_names
        for row, (k, m) in enumerate(self._chosen.T.tolist()):
            if k < 0:
                for rest in names[row:]:
                    labels.pop(rest, None)
                break
            labels[names[row]] = pairs[k][m]

    def fill(self, ctx: RowContext, block: Block) -> bool:
        snap = ctx.snapshot
        rows = self.link_rows(snap.frame_names)
        if ctx.joint_tracking is not None:
            e_q = ctx.joint_tracking[0]
        else:
            if self._zero is None or self._zero.shape[0] != snap.q.shape[0]:
                self._zero = np.zeros(snap.q.shape[0])
            e_q = self._zero
        ok, _ = _obstacle_rows(snap.pos, snap.rot, snap.jac, snap.jdot_qdot, snap.qd, e_q, rows, self._a, self._b,
                               self._r, self._kind, self._c, self._h, self._ro, self._bound, self._table_ok,
                               self._params[ctx.nominal], self.paper, ctx.return_speed, ctx.period, self._cand,
                               self._near, self._chosen, block.E, block.lo, block.hi, self._margins, self._work)
        labels, chosen = ctx.run.labels, self._chosen.tobytes()
        if labels is not self._labelled[0] or chosen != self._labelled[1]:  # (else the labels are this cycle's)
            self._label(labels)
            self._labelled = (labels, chosen)
        if self.max_rows and self._chosen[0, 0] >= 0:
            ctx.margins["obstacles"] = float(self._margins[0])
        return bool(ok)
