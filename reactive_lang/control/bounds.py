"""Robust invariant acceleration bounds (paper Section 5), one closed form for every constraint.

A bounded scalar p (a joint angle, a wall coordinate, an image feature) with state pi = [p, ṗ]
evolves, per control period T_s, as (eq. 20)

    pi(k+1) = A (pi(k) + Delta(k)) + B p̈(k) + nu(k),   A = [[1, T_s], [0, 1]], B = [T_s²/2, T_s]

with measurement error Delta in the box [-dp, dp] x [-dv, dv], modelling error nu in
[-nu_p, nu_p] x [-nu_v, nu_v] and actuation error |delta p̈| <= da.  Each cycle we return the largest
p̈_sup such that *every* admissible next state lies in an invariant set of the upper limit p_max:

* ``variant="paper"``: the set I of eq. (18), {p + [ṗ>0] ṗ²/(2 p̈max) <= p_max}, with the
  actuation error treated as in eq. (23).  Exact for measurement error, which does not accumulate;
  *not* robustly invariant under a persistent modelling error nu.
* ``variant="tightened"`` (default): the set I_r = {p + psi(ṗ) <= p_max}, with
  A_e = p̈max - nu_v/T_s - da, kappa = max(0, nu_p - T_s nu_v/2)/(T_s A_e), s = A_e kappa and
  psi(ṗ) = max(ṗ²/(2 A_e) + kappa ṗ, (ṗ + s)²/(2 A_e) continued below its tangent point
  A_e T_s - s by the tangent) for ṗ > 0, 0 otherwise (``_offset_kernel``): continuous,
  robustly invariant under nu every step (while nu_p + T_s² da/2 <= T_s² p̈max/2).
  Derived in ``docs/robust-bounds.md``; with zero uncertainty both variants coincide with (17)-(18).

phi is continuous and nondecreasing in p and ṗ, so the worst case is the box corner that
increases both; the condition is then one linear inequality (the next position) and the braking
distance (quadratics and a line), solved in closed form.  Lower limits follow by symmetry (p -> -p).

All public functions are vectorised (scalars or arrays, broadcast together).  The closed form is
written once, as the scalar kernel ``upper_kernel`` compiled with numba (the joint-space call for 7
joints must stay well under 10 µs; numpy's per-operation overhead alone made it 135 µs).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from reactive_lang.jit import njit

VARIANTS = ("tightened", "paper")


@dataclass(frozen=True)
class Uncertainty:
    """Uncertainty box of one bounded quantity (all half-widths, >= 0; scalars or arrays).

    Attributes:
        dp: measurement error on p [unit of p].
        dv: measurement error on ṗ [unit/s].
        nu_p: modelling error on p per step [unit].
        nu_v: modelling error on ṗ per step [unit/s].
        da: actuation error on p̈ [unit/s²].
    """

    dp: float | np.ndarray = 0.0
    dv: float | np.ndarray = 0.0
    nu_p: float | np.ndarray = 0.0
    nu_v: float | np.ndarray = 0.0
    da: float | np.ndarray = 0.0

    @classmethod
    def symmetric(cls, pos: float, vel: float, da: float = 0.0) -> "Uncertainty":
        """The paper's choice (Section 6.2.2): the same values for measurement and modelling error."""
        return cls(dp=pos, dv=vel, nu_p=pos, nu_v=vel, da=da)


NOMINAL = Uncertainty()


class Bound(NamedTuple):
    """One acceleration bound per element.

    Attributes:
        value: the bound on p̈ [unit/s²]; never NaN.  For an upper limit, p̈ <= value.
        active: the limit, not the acceleration capability, sets the value.
        inside: the worst-case current state lies in the robust set.
        recoverable: some p̈ >= -p̈max keeps every admissible next state in the set; when False,
            ``value`` is maximum braking (-p̈max) and the constraint may be violated.
    """

    value: np.ndarray
    active: np.ndarray
    inside: np.ndarray
    recoverable: np.ndarray



@njit(cache=True)
def _tightening_kernel(a_max, T, nu_p, nu_v, da):
    """(A_e, s, valid) of I_r for scalars; the actuation error is folded into the modelling error."""
    nu_v = nu_v + T * da
    nu_p = nu_p + 0.5 * T * T * da
    a_e = a_max - nu_v / T
    valid = a_e > 0 and nu_p <= 0.5 * T * T * a_max
    return max(a_e, 1e-9 * a_max), max(0.0, nu_p - 0.5 * T * nu_v) / T, valid


@njit(cache=True)
def _offset_kernel(v, a_dec, s, T):
    """psi(v) [unit]: the robust set is {p + psi(ṗ) <= p_max}; continuous, nondecreasing, 0 for v <= 0.

    psi = max(psi_q, h): psi_q = v²/(2A) + kappa v (kappa = s/A) and h the square (v + s)²/(2A)
    continued below its tangent point v_m = A T - s by its tangent line (slope T).  With s = 0 it
    is the paper's v²/(2 p̈max).  docs/robust-bounds.md derives it.
    """
    if v <= 0.0:
        return 0.0
    q = v * (0.5 * v + s) / a_dec
    if s <= 0.0:
        return q
    v_m = a_dec * T - s
    h = (v + s) * (v + s) / (2.0 * a_dec) if v >= v_m else 0.5 * a_dec * T * T + T * (v - v_m)
    return max(q, h)


def tightening(a_max, T, unc: Uncertainty = NOMINAL):
    """Parameters (A_e, s, valid) of the tightened set I_r (vectorised).

    Args:
        a_max: deceleration capability p̈max [unit/s²].
        T: control period [s].
        unc: the uncertainty box.

    Returns:
        A_e: effective deceleration p̈max - nu_v/T - da [unit/s²]; s: velocity offset A_e·kappa
        [unit/s]; valid: whether I_r is robustly invariant for these bounds (A_e > 0 and
        nu_p + T²da/2 <= T² p̈max/2).
    """
    out = np.vectorize(lambda a, p, v, d: _tightening_kernel(a, T, p, v, d))(a_max, unc.nu_p, unc.nu_v, unc.da)
    return tuple(o[()] if np.ndim(o) == 0 else o for o in out)


def effective_variant(a_max, T, unc: Uncertainty, variant: str = "tightened") -> str:
    """The variant a constraint can honour: ``"paper"`` when the tightened set is invalid.

    I_r needs nu_p + T²da/2 <= T²p̈max/2: braking must outrun one step of modelling error.  The
    paper's own numbers (1 mm / 1 mm/s on walls, 8 px / 4 px/s on features, the same for nu) are
    far beyond that when read as an error repeated every step (1 mm per 4 ms is a 0.25 m/s drift),
    so they can only mean the one-step margin of eq. (22); for them this returns ``"paper"``.
    """
    if variant == "paper":
        return variant
    return "tightened" if bool(np.all(tightening(a_max, T, unc)[2])) else "paper"


@njit(cache=True, fastmath=False)
def upper_kernel(p, v, p_max, a_max, T, dp, dv, nu_p, nu_v, da, paper):
    """Scalar closed form of the robust upper bound: (value, active, inside, recoverable).

    The bound of a quantity whose input is limited by ``a_max`` itself (a joint: p̈max is the
    motor's capability): ``bound_kernel`` with the value capped at the capability and, from an
    unrecoverable state, maximum braking.  See the module docstring and docs/robust-bounds.md.
    """
    return bound_kernel(p, v, p_max, a_max, T, dp, dv, nu_p, nu_v, da, paper, True, np.inf)


@njit(cache=True, fastmath=False)
def bound_kernel(p, v, p_max, a_max, T, dp, dv, nu_p, nu_v, da, paper, capped, v_return):
    """Scalar closed form of the robust upper bound: (value, active, inside, recoverable).

    The one implementation of the bound: the array functions here and the joint, wall and
    feature kernels all call it (it is callable from other numba kernels).  See the module
    docstring and docs/robust-bounds.md for the derivation.

    Args:
        p, v: measured position [unit] and velocity [unit/s].
        p_max: the limit [unit] (``np.inf`` for none).
        a_max: deceleration p̈max the invariant set assumes [unit/s²].
        T: period [s]; dp, dv, nu_p, nu_v, da: the uncertainty box; paper: eq. (22) set.
        capped: the value never exceeds a_max (a_max - da for the paper set): the input itself
            is limited by a_max (joints).  False for a task-space quantity (walls, features),
            whose a_max is only what the set assumes available for braking: away from its limit
            it does not limit the motion at all (the task's own acceleration bounds do).
        v_return: from an unrecoverable state (a* < -a_max: beyond the limit, or too fast to
            stop), the value is maximum braking -a_max only until the quantity comes back at
            v_back = min(v_return, sqrt(2 a (p - p_max))) [unit/s], the speed from which it
            stops at the limit; then it is (-v_back - v)/T, which lets the return keep that speed
            instead of accelerating it without end.  ``np.inf``: maximum braking always.
    """
    # the commanded input stays in [-a_max, cap]; the actual one deviates by up to da
    if paper:  # eq. (23): the worst actual input a + da must stay within the capability
        a_dec, s, shift, cap = a_max, 0.0, da, a_max - da
    else:
        a_dec, s, _ = _tightening_kernel(a_max, T, nu_p, nu_v, da)
        nu_v = nu_v + T * da  # actuation error folded into the modelling error
        nu_p = nu_p + 0.5 * T * T * da
        shift, cap = 0.0, a_max
    if not capped:
        cap = np.inf
    if p_max == np.inf:
        return cap, False, True, True
    T2 = T * T
    # worst corner of the next state without the input: p+ = P0 + T²/2 a', v+ = V0 + T a'
    vw = v + dv
    P0 = p + dp + T * vw + nu_p
    V0 = vw + nu_v
    # with w = v+ the condition is T w/2 + psi(w) <= Q (psi = 0 for w <= 0), psi continuous and
    # increasing: one root, no jump at v+ = 0 (docs/decisions.md, "The tightened set is continuous")
    Q = p_max - P0 + 0.5 * T * V0
    a0 = -V0 / T  # the input that gives v+ = 0
    if Q < 0.0:  # even stopping the velocity leaves p+ outside: the position row binds
        a_star = 2.0 * (p_max - P0) / T2
    else:
        R = Q + 0.5 * T * s  # the square: (w + s)²/(2A) + T w/2 = Q, for u = w + s: u²/(2A) + T u/2 = R
        w = 2.0 * a_dec * R / (0.5 * a_dec * T + np.sqrt(0.25 * a_dec * a_dec * T2 + 2.0 * a_dec * R)) - s
        if s > 0.0:  # below its tangent point the square is its tangent line; above psi_q (no offset)
            v_m = a_dec * T - s
            if 0.5 * T * v_m + 0.5 * a_dec * T2 > Q:  # the tangent line: T w/2 + A T²/2 + T (w - v_m) = Q
                w = (Q - 0.5 * a_dec * T2 + T * v_m) / (1.5 * T)
            b = 0.5 * a_dec * T + s  # psi_q: w²/(2A) + (kappa + T/2) w = Q, times A
            w = min(w, 2.0 * a_dec * Q / (b + np.sqrt(b * b + 2.0 * a_dec * Q)))
            w = max(w, 0.0)  # (only for an invalid set, whose psi(0+) > 0)
        a_star = max((w - V0) / T, a0)
    a_star -= shift
    floor = -a_max
    if a_star < floor and v_return < np.inf:  # unrecoverable: come back, no faster than needed
        v_back = min(v_return, np.sqrt(2.0 * a_dec * max(p - p_max, 0.0)))  # stopping at the limit
        floor = max(floor, (-v_back - v) / T)
    value = min(max(a_star, floor), cap)
    inside = p + dp + _offset_kernel(v + dv, a_dec, s, T) <= p_max
    return value, a_star < cap, inside, a_star >= -a_max


#: Rows of ``bound_many``'s flags (3, n), in ``Bound``'s order after its value.
ACTIVE, INSIDE, RECOVERABLE = range(3)


@njit(cache=True)
def bound_many(p, v, limit, a_max, T, dp, dv, nu_p, nu_v, da, paper, sign):
    """The kernel over 1-D arrays of equal length (one call for many constraints).

    ``sign[i]`` = 1 bounds p̈ from above for p <= limit, -1 from below for p >= limit (mirrored);
    ``paper[i]`` (bool) selects eq. (22) instead of the tightened set.  Returns (value (n,),
    flags (3, n) bool: rows ``ACTIVE``, ``INSIDE``, ``RECOVERABLE``).
    """
    n = p.shape[0]
    value = np.empty(n)
    flags = np.empty((3, n), dtype=np.bool_)
    for i in range(n):
        sg = sign[i]
        val, act, ins, rec = upper_kernel(sg * p[i], sg * v[i], sg * limit[i], a_max[i], T,
                                           dp[i], dv[i], nu_p[i], nu_v[i], da[i], paper[i])
        value[i] = sg * val
        flags[ACTIVE, i], flags[INSIDE, i], flags[RECOVERABLE, i] = act, ins, rec
    return value, flags


def _call(sign, p, v, limit, a_max, T, unc: Uncertainty, variant: str) -> Bound:
    if variant not in VARIANTS:
        raise ValueError(f"unknown variant {variant!r}; choose one of {VARIANTS}")
    arrays = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in
                                   (p, v, limit, a_max, unc.dp, unc.dv, unc.nu_p, unc.nu_v, unc.da)))
    shape = arrays[0].shape
    flat = [np.ascontiguousarray(a).ravel() for a in arrays]
    n = flat[0].shape[0]
    value, flags = bound_many(flat[0], flat[1], flat[2], flat[3], float(T), *flat[4:],
                              np.full(n, variant == "paper"), np.full(n, float(sign)))
    out = (value.reshape(shape), *(flags[row].reshape(shape) for row in (ACTIVE, INSIDE, RECOVERABLE)))
    return Bound(*(o[()] if shape == () else o for o in out))


def upper_bound(p, v, p_max, a_max, T, unc: Uncertainty = NOMINAL, variant: str = "tightened") -> Bound:
    """Robust bound p̈ <= value keeping p <= p_max (eqs. 17-23).

    Args:
        p, v: measured position [unit] and velocity [unit/s].
        p_max: the limit [unit] (``np.inf`` for none).
        a_max: deceleration capability p̈max [unit/s²] (> 0).
        T: control period [s].
        unc: uncertainty box.
        variant: ``"tightened"`` (default) or ``"paper"``.
    """
    return _call(1.0, p, v, p_max, a_max, T, unc, variant)


def lower_bound(p, v, p_min, a_max, T, unc: Uncertainty = NOMINAL, variant: str = "tightened") -> Bound:
    """Robust bound p̈ >= value keeping p >= p_min: ``upper_bound`` mirrored (p -> -p)."""
    return _call(-1.0, p, v, p_min, a_max, T, unc, variant)


def position_bounds(p, v, p_min, p_max, a_max, T, unc: Uncertainty = NOMINAL,
                    variant: str = "tightened") -> tuple[Bound, Bound]:
    """(lower, upper) robust bounds keeping p_min <= p <= p_max; ``±np.inf`` for one side."""
    return lower_bound(p, v, p_min, a_max, T, unc, variant), upper_bound(p, v, p_max, a_max, T, unc, variant)


@njit(cache=True)
def velocity_kernel(v, v_max, a_max, T, dv, nu_v, da):
    """(lo, hi, lo_ok, hi_ok) keeping |v+| <= v_max for the worst v+ = v ± (dv + nu_v) + T(a ± da)."""
    margin = dv + nu_v
    up = (v_max - v - margin) / T - da
    down = (-v_max - v + margin) / T + da
    return max(down, -a_max), min(up, a_max), down <= a_max, up >= -a_max


def velocity_bounds(v, v_max, a_max, T, unc: Uncertainty = NOMINAL) -> tuple[np.ndarray, np.ndarray]:
    """Robust acceleration interval (lo, hi) keeping |ṗ| <= v_max (eqs. 25-27).

    {|v| <= v_max} is itself robustly invariant while nu_v + T da <= T a_max.  The interval may be
    empty (lo > hi) only when the state is already beyond the limit by more than maximum braking
    can undo in one step; ``JointLimitBounds`` resolves that by priority (position first).

    Args:
        v: measured velocity [unit/s]; v_max: limit [unit/s]; a_max: capability [unit/s²];
        T: period [s]; unc: uses dv, nu_v, da.
    """
    arrays = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (v, v_max, a_max, unc.dv, unc.nu_v, unc.da)))
    flat = [np.ascontiguousarray(a).ravel() for a in arrays]
    lo, hi = _velocity_many(flat[0], flat[1], flat[2], float(T), *flat[3:])
    shape = arrays[0].shape
    return (lo.reshape(shape)[()], hi.reshape(shape)[()]) if shape == () else (lo.reshape(shape), hi.reshape(shape))


@njit(cache=True)
def _velocity_many(v, v_max, a_max, T, dv, nu_v, da):
    n = v.shape[0]
    lo, hi = np.empty(n), np.empty(n)
    for i in range(n):
        lo[i], hi[i], _, _ = velocity_kernel(v[i], v_max[i], a_max[i], T, dv[i], nu_v[i], da[i])
    return lo, hi


def torque_bounds(tau_max, tau_f_min, tau_f_max) -> tuple[np.ndarray, np.ndarray]:
    """Bounds on B u + h that keep |tau| <= tau_max for any friction in [tau_f_min, tau_f_max].

    With tau = B u + h + tau_f (eq. 1) the worst cases are tau_f,max for the upper and tau_f,min
    for the lower limit:  -tau_max - tau_f,min <= B u + h <= tau_max - tau_f,max.  The paper's
    eq. (29) writes the lower bound as -tau_max + tau_f,min, a sign slip (with a certain friction
    tau_f it would give the asymmetric [-tau_max + tau_f, tau_max - tau_f]); we use the derivation.

    Returns:
        (tau_inf, tau_sup) [N·m].
    """
    tau_max = np.asarray(tau_max, float)
    lo, hi = np.empty(len(tau_max)), np.empty(len(tau_max))
    torque_bounds_into(tau_max, np.asarray(tau_f_min, float), np.asarray(tau_f_max, float), np.zeros(len(tau_max)),
                       lo, hi)
    return lo, hi


@njit(cache=True)
def torque_bounds_into(tau_max, tau_f_min, tau_f_max, bias, lo, hi):
    """``torque_bounds`` less a bias torque (the rows' h), into lo, hi: lo = -tau_max - tau_f,min
    - bias, hi = tau_max - tau_f,max - bias; every array (n,) [N·m]."""
    for i in range(tau_max.shape[0]):
        lo[i] = -tau_max[i] - tau_f_min[i] - bias[i]
        hi[i] = tau_max[i] - tau_f_max[i] - bias[i]


class JointBounds(NamedTuple):
    """Joint acceleration bounds u_inf <= u <= u_sup (eq. 3), each shape (n,).

    Attributes:
        lo, hi: the bounds [rad/s²]; lo <= hi always.
        position_ok: both position constraints robustly recoverable (per joint).
        velocity_ok: the velocity interval intersects the position one (per joint).
    """

    lo: np.ndarray
    hi: np.ndarray
    position_ok: np.ndarray
    velocity_ok: np.ndarray


#: Rows of the joint limit array (4, n) and of the joint uncertainty array (8, n): the position
#: constraints' box, then the velocity constraints'.
Q_MIN, Q_MAX, QD_MAX, QDD_MAX = range(4)
P_DP, P_DV, P_NU_P, P_NU_V, P_DA, V_DV, V_NU_V, V_DA = range(8)


@njit(cache=True)
def _joint_kernel(q, qd, limits, unc, T, paper, lo, hi, pos_ok, vel_ok):
    """Fill lo, hi, pos_ok, vel_ok (n,) at (q, qd); limits: (4, n), rows ``Q_MIN`` .. ``QDD_MAX``;
    unc: (8, n), rows ``P_DP`` .. ``P_DA`` (position) and ``V_DV`` .. ``V_DA`` (velocity)."""
    for i in range(q.shape[0]):
        a_max = limits[QDD_MAX, i]
        h, _, _, hrec = upper_kernel(q[i], qd[i], limits[Q_MAX, i], a_max, T, unc[P_DP, i], unc[P_DV, i],
                                      unc[P_NU_P, i], unc[P_NU_V, i], unc[P_DA, i], paper)
        m, _, _, lrec = upper_kernel(-q[i], -qd[i], -limits[Q_MIN, i], a_max, T, unc[P_DP, i], unc[P_DV, i],
                                      unc[P_NU_P, i], unc[P_NU_V, i], unc[P_DA, i], paper)
        l = -m
        if l > h:  # both sides unrecoverable at once (cannot happen with q_min < q_max)
            l = h
        vl, vh, _, _ = velocity_kernel(qd[i], limits[QD_MAX, i], a_max, T, unc[V_DV, i], unc[V_NU_V, i],
                                       unc[V_DA, i])
        a, b = max(l, vl), min(h, vh)
        if a <= b:  # priority: position over velocity when they cannot both hold
            l, h = a, b
            vel_ok[i] = True
        else:
            vel_ok[i] = False
        lo[i], hi[i], pos_ok[i] = l, h, hrec and lrec


#: Rows of ``_joint_kernel_tracked``'s scratch array (TRACKED_ROWS, n): the real state's position
#: and its velocity raised and lowered by the release allowance; the bounds (lo, hi) at the raised
#: velocity and at the lowered one.
REAL_Q, REAL_QD_UP, REAL_QD_DOWN, UP_LO, UP_HI, DOWN_LO, DOWN_HI = range(7)
TRACKED_ROWS = 7


@njit(cache=True)
def _joint_kernel_tracked(q, qd, tracking, gain, limits, unc, T, paper, lo, hi, pos_ok, vel_ok, work):
    """``_joint_kernel`` at the commanded state (q, qd) intersected with the real joint's: the
    commanded state plus the tracking error (tracking (2, n): position, velocity), its upper bound
    taken at a velocity gain·|e_q| higher and its lower bound at one as much lower (a released
    push).  Where the intervals do not meet, the real state's wins.  work: (TRACKED_ROWS, n)
    scratch, rows ``REAL_Q`` .. ``DOWN_HI``.  Returns True when every position constraint is
    robustly recoverable at all three."""
    n = q.shape[0]
    _joint_kernel(q, qd, limits, unc, T, paper, lo, hi, pos_ok, vel_ok)
    ok = True
    for i in range(n):
        ok = ok and pos_ok[i]
        extra = gain * abs(tracking[0, i])
        work[REAL_Q, i] = q[i] + tracking[0, i]
        work[REAL_QD_UP, i] = qd[i] + tracking[1, i] + extra
        work[REAL_QD_DOWN, i] = qd[i] + tracking[1, i] - extra
    _joint_kernel(work[REAL_Q], work[REAL_QD_UP], limits, unc, T, paper, work[UP_LO], work[UP_HI], pos_ok, vel_ok)
    for i in range(n):
        ok = ok and pos_ok[i]
    _joint_kernel(work[REAL_Q], work[REAL_QD_DOWN], limits, unc, T, paper, work[DOWN_LO], work[DOWN_HI], pos_ok,
                  vel_ok)
    for i in range(n):
        ok = ok and pos_ok[i]
        a, b = max(lo[i], work[DOWN_LO, i]), min(hi[i], work[UP_HI, i])
        if a <= b:
            lo[i], hi[i] = a, b
        else:
            lo[i], hi[i] = work[DOWN_LO, i], work[UP_HI, i]
    return ok


class JointLimitBounds:
    """Joint-space bounds (eq. 3) with the limits and uncertainty prepared once for the hot path.

    Correct in discrete time: the position part is the invariant-set bound above for a
    zero-order-hold acceleration over the period (exact kinematics, no continuous-time
    approximation, cf. Del Prete, RA-L 2018).  Priority when the intervals cannot all hold:
    position over velocity (the velocity limit is dropped for that joint and flagged).

    Args:
        q_min, q_max, qd_max, qdd_max: limits [rad], [rad/s], [rad/s²], shape (n,).
        T: period [s].
        unc: uncertainty of the position constraints; vel_unc: of the velocity constraints
            (default: ``unc``).
        variant: ``"tightened"`` (default) or ``"paper"``.
    """

    def __init__(self, q_min, q_max, qd_max, qdd_max, T, unc: Uncertainty = NOMINAL,
                 vel_unc: Uncertainty | None = None, variant: str = "tightened") -> None:
        if variant not in VARIANTS:
            raise ValueError(f"unknown variant {variant!r}; choose one of {VARIANTS}")
        vel_unc = vel_unc or unc
        n = len(q_min)
        self._limits = np.array([np.broadcast_to(np.asarray(x, float), (n,)) for x in (q_min, q_max, qd_max, qdd_max)])
        self._unc = np.array([np.broadcast_to(np.asarray(x, float), (n,))
                              for x in (unc.dp, unc.dv, unc.nu_p, unc.nu_v, unc.da,
                                        vel_unc.dv, vel_unc.nu_v, vel_unc.da)])
        self._T = float(T)
        self._paper = variant == "paper"
        self._pos_ok, self._vel_ok = np.empty(n, dtype=bool), np.empty(n, dtype=bool)
        self._work: np.ndarray | None = None  # scratch of into_tracked

    def __call__(self, q: np.ndarray, qd: np.ndarray) -> JointBounds:
        """Bounds at the measured state (q [rad], qd [rad/s], shape (n,))."""
        n = self._limits.shape[1]
        out = JointBounds(np.empty(n), np.empty(n), np.empty(n, dtype=bool), np.empty(n, dtype=bool))
        _joint_kernel(np.asarray(q, float), np.asarray(qd, float), self._limits, self._unc, self._T,
                      self._paper, *out)
        return out

    def into(self, q: np.ndarray, qd: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
        """Write the bounds into ``lo``, ``hi`` (shape (n,)); True when every position constraint is
        robustly recoverable (the hot path: no allocation)."""
        _joint_kernel(q, qd, self._limits, self._unc, self._T, self._paper, lo, hi, self._pos_ok, self._vel_ok)
        return bool(self._pos_ok.all())

    def into_tracked(self, q: np.ndarray, qd: np.ndarray, tracking: np.ndarray, release_gain: float,
                     lo: np.ndarray, hi: np.ndarray) -> bool:
        """``into`` at the commanded state (q, qd) and at the real one, commanded + ``tracking``
        (2, n: position [rad], velocity [rad/s] errors), with ``release_gain``·|e_q| [rad/s] of
        velocity room either way; the intersection (``_joint_kernel_tracked``)."""
        if self._work is None:
            self._work = np.empty((TRACKED_ROWS, len(q)))
        return bool(_joint_kernel_tracked(q, qd, tracking, release_gain, self._limits, self._unc, self._T,
                                          self._paper, lo, hi, self._pos_ok, self._vel_ok, self._work))
