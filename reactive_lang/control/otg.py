"""Online trajectory generation inside the feedback loop (Algorithm 1, steps 2-3) with Ruckig.

Every cycle a jerk-limited, time-synchronised trajectory is planned from the *measured* task state
(x_k, ẋ_k and the last commanded task acceleration) to the target, and sampled one period ahead:
that is the reference (x_ref(k+1), ẋ_ref(k+1)) the QP tracks.  We use Ruckig's offline
``calculate`` rather than its streaming ``update``: ``update`` continues its previous trajectory when
the input repeats, which would silently decouple the reference from the measured state.

Norm limits.  Limits given for a group of three coordinates (``MotionLimits.norm_groups``: the
TCP's position, its orientation as a rotation vector) bound the norm of the group's velocity and
acceleration, not each coordinate on its own, and the group moves on a straight line.  The group
is planned in its *path frame*: the unit vector u towards its target and two directions across
it.  Along u the group travels the whole distance; across it the target is 0, the straight line,
so any state across it (a velocity left from the previous statement, a push, tracking error) is
undone time-optimally, on its own (no synchronisation), while the along-path coordinates of all
groups are time-synchronised (position and orientation arrive together).

The group's velocity and acceleration limits are shared: each coordinate across the path gets the
share w_i of the limit that undoing its state within ``CORRECTION_TIME`` needs (between a floor
and ``SHARE_CAP``), the coordinate along it the rest, so Σ w_i² = 1 and every per-coordinate
limit being kept keeps the norm; a collinear move gets almost all of each limit along the path.
The jerk is not a promised norm and is not shared: every coordinate gets the group's.  The speed
is a promise and the jerk is not, so a start acceleration that speeds a coordinate up (the state
after a push, or a constraint's floor) is cut to what the jerk can take back before the
coordinate's speed limit, and a speed across the path beyond its share is braked and counts in
the norm until it is.  Neither applies to a compliant statement, whose start state is the plan's
own while the admittance carries the push (``plan(keep_speed=False)``): there they slowed the
approach after a push threefold and shook the camera (docs/decisions.md).

The direction u is re-aimed at the target every cycle while the target is ``AIM_MIN`` or more away
(so a motion deflected by a constraint or a push goes on straight from where it is), then kept: a
frame turning ever faster near the target let a velocity across it grow into an orbit
(docs/decisions.md, "control").  A plan that starts at its target (a hold) takes its direction
from the first displacement of at least ``DIRECTION_MIN``.

Any failure of the calculation (``RuckigError`` on numerical corner cases; Ruckig 0.19's Python
binding raising ``ValueError`` for a result code its enum lacks, such as -101; a non-finite
sample) falls back to a braking reference: the velocity is reduced at the acceleration limit (a
norm group's within its norm), the position follows it.  ``OtgResult.ok`` reports it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from reactive_lang.jit import njit

if TYPE_CHECKING:
    from ruckig import ControlInterface, InputParameter, Result, Ruckig, Synchronization, Trajectory

#: Norm groups: the time in which the state across the path is to be undone [s]; it sets the
#: shares of the velocity and acceleration limits the coordinates across the path get.
CORRECTION_TIME = 0.05
#: The smallest share of the velocity limit, of the acceleration limit, and the largest share of
#: either, a coordinate across the path gets.
VEL_FLOOR = 0.01
ACC_FLOOR = 0.05
SHARE_CAP = 0.6
#: A norm group's direction is aimed at the target every cycle while the target is at least
#: AIM_MIN away, then kept; a plan that starts nearer (a hold) sets it at the first cycle with
#: the target DIRECTION_MIN away (until then: a world axis) [unit of the group: m, rad].
AIM_MIN = 5e-3
DIRECTION_MIN = 1e-3


@dataclass(frozen=True)
class MotionLimits:
    """Per-DOF limits for the trajectory generator, each shape (dofs,).

    Attributes:
        v_max: velocity [unit/s]; a_max: acceleration [unit/s²]; j_max: jerk [unit/s³].
        norm_groups: groups of coordinate indices whose limits bound the norm of the group's
            vector (see the module docstring); the coordinates of a group carry the same limits.
            Empty: each coordinate is limited on its own.
    """

    v_max: np.ndarray
    a_max: np.ndarray
    j_max: np.ndarray
    norm_groups: tuple[tuple[int, ...], ...] = ()

    def __post_init__(self) -> None:
        for group in self.norm_groups:
            if len(group) != 3:
                raise ValueError(f"a norm group has three coordinates, got {group}")
            for lim in (self.v_max, self.a_max, self.j_max):
                if not np.all(lim[list(group)] == lim[group[0]]):
                    raise ValueError(f"norm group {group} has different limits per coordinate")
        object.__setattr__(self, "_groups", np.array(self.norm_groups, dtype=np.int64).reshape(-1, 3))
        object.__setattr__(self, "_table", np.array([self.v_max, self.a_max, self.j_max], dtype=float))

    @property
    def table(self) -> np.ndarray:
        """v_max, a_max, j_max stacked, shape (3, dofs)."""
        return self._table

    @property
    def groups(self) -> np.ndarray:
        """The norm groups as an array, shape (G, 3) int."""
        return self._groups


#: The calculation's results that give a trajectory (set with Ruckig's names, `_import_ruckig`).
_SUCCESS: tuple = ()
#: What this module takes from Ruckig, imported on first use (`_import_ruckig`).
_RUCKIG = ("ControlInterface", "InputParameter", "Result", "Ruckig", "Synchronization", "Trajectory")


def _import_ruckig() -> None:
    """Ruckig's names as this module's globals, on first use: the language layer imports this
    module (`MotionLimits`) and generates no trajectory.  A name set already (a test's stand-in
    for ``Ruckig``) is kept."""
    global _SUCCESS
    if _SUCCESS:
        return
    import ruckig

    for name in _RUCKIG:
        globals().setdefault(name, getattr(ruckig, name))
    _SUCCESS = (ruckig.Result.Working, ruckig.Result.Finished)


def __getattr__(name: str):
    """Ruckig's names as attributes of the module before first use (``monkeypatch.setattr``)."""
    if name in _RUCKIG:
        _import_ruckig()
        return globals()[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

#: Rows of the path-frame work array (5, dofs).
XS, VS, AS, VLIM, ALIM = range(5)


@njit(cache=True)
def _to_path_frame(x, v, a, target, groups, table, last_u, basis, work, keep_speed):
    """The planner's input in path-frame coordinates (module docstring), relative to the target.

    Args:
        x, v, a, target: the state and target, shape (dofs,).
        groups: (G, 3) int, the coordinates of each norm group.
        table: (3, dofs) the velocity, acceleration and jerk limits (``MotionLimits.table``).
        last_u: (G, 3) in/out: each group's path direction, all zero while it is not set (the
            first cycle with the target at least ``DIRECTION_MIN`` away sets it; until then the
            direction is the world's x axis).
        basis: (G, 3, 3) out: columns u, e1, e2 of each group's frame.
        work: (5, dofs) out: rows ``XS``, ``VS``, ``AS`` (x - target, v, a in path-frame
            coordinates; ungrouped coordinates as they are) and this cycle's ``VLIM``, ``ALIM``.
        keep_speed: a speed across the path beyond its share counts in the norm, and a start
            acceleration that would carry a coordinate past its speed limit is capped
            (``TrajectoryGenerator.plan``).
    """
    v_max, a_max = table[0], table[1]
    xs, vs, acs, vlim, alim = work[XS], work[VS], work[AS], work[VLIM], work[ALIM]
    n = x.shape[0]
    for i in range(n):
        xs[i] = x[i] - target[i]
        vs[i] = v[i]
        acs[i] = a[i]
        vlim[i], alim[i] = v_max[i], a_max[i]
    for g in range(groups.shape[0]):
        i0, i1, i2 = groups[g, 0], groups[g, 1], groups[g, 2]
        d0, d1, d2 = target[i0] - x[i0], target[i1] - x[i1], target[i2] - x[i2]
        norm = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        is_set = last_u[g, 0] != 0.0 or last_u[g, 1] != 0.0 or last_u[g, 2] != 0.0
        if norm >= AIM_MIN or (not is_set and norm >= DIRECTION_MIN):
            last_u[g, 0], last_u[g, 1], last_u[g, 2] = d0 / norm, d1 / norm, d2 / norm
            is_set = True
        if is_set:
            u0, u1, u2 = last_u[g, 0], last_u[g, 1], last_u[g, 2]
        else:
            u0, u1, u2 = 1.0, 0.0, 0.0
        # the world axis least aligned with u, less its part along u, starts the first direction across
        a0, a1, a2 = abs(u0), abs(u1), abs(u2)
        if a0 <= a1 and a0 <= a2:
            e0, e1, e2 = 1.0 - u0 * u0, -u0 * u1, -u0 * u2
        elif a1 <= a2:
            e0, e1, e2 = -u1 * u0, 1.0 - u1 * u1, -u1 * u2
        else:
            e0, e1, e2 = -u2 * u0, -u2 * u1, 1.0 - u2 * u2
        en = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
        e0, e1, e2 = e0 / en, e1 / en, e2 / en
        basis[g, 0, 0], basis[g, 1, 0], basis[g, 2, 0] = u0, u1, u2
        basis[g, 0, 1], basis[g, 1, 1], basis[g, 2, 1] = e0, e1, e2
        basis[g, 0, 2], basis[g, 1, 2], basis[g, 2, 2] = u1 * e2 - u2 * e1, u2 * e0 - u0 * e2, u0 * e1 - u1 * e0
        idx = groups[g]
        for r in range(3):
            px = pv = pa = 0.0
            for c in range(3):
                px += basis[g, c, r] * (x[idx[c]] - target[idx[c]])
                pv += basis[g, c, r] * v[idx[c]]
                pa += basis[g, c, r] * a[idx[c]]
            xs[idx[r]], vs[idx[r]], acs[idx[r]] = px, pv, pa
        # the shares across the path: what undoing the state across it within CORRECTION_TIME needs
        tau = CORRECTION_TIME
        sum_v = sum_a = 0.0
        for r in range(1, 3):
            i = idx[r]
            ex, ev, ea = abs(xs[i]), abs(vs[i]), abs(acs[i])
            wv = min(max((ev + ex / tau) / v_max[i], VEL_FLOOR), SHARE_CAP)
            wa = min(max((ea + ev / tau + ex / (tau * tau)) / a_max[i], ACC_FLOOR), SHARE_CAP)
            vlim[i], alim[i] = wv * v_max[i], wa * a_max[i]
            # a speed across the path beyond its share (a push) is braked, not cut: until it is,
            # it takes that much more of the norm
            held = max(wv, ev / v_max[i]) if keep_speed else wv
            sum_v += held * held
            sum_a += wa * wa
        i = idx[0]  # along the path: the rest of each norm (the jerk is not shared)
        vlim[i] = math.sqrt(max(1.0 - sum_v, VEL_FLOOR * VEL_FLOOR)) * v_max[i]
        alim[i] = math.sqrt(1.0 - sum_a) * a_max[i]
        # an acceleration that speeds a coordinate up (a push, a constraint's floor) is planned
        # from no more than the jerk can take back before the speed limit: the speed is a promise,
        # the jerk is not (Ruckig would keep the jerk and overshoot the speed by a²/2j)
        for r in range(3 if keep_speed else 0):
            i = idx[r]
            if vs[i] * acs[i] > 0.0:
                room = vlim[i] - abs(vs[i])
                cap = math.sqrt(2.0 * table[2, i] * room) if room > 0.0 else 0.0
                if abs(acs[i]) > cap:
                    acs[i] = math.copysign(cap, acs[i])


@njit(cache=True)
def _from_path_frame(sample, target, groups, basis):
    """A path-frame sample (``_to_path_frame``) turned into world coordinates, in place.

    Args:
        sample: (3, dofs) in/out: positions (relative to the target), velocities, accelerations;
            out: positions, velocities, accelerations in the world.
        target, groups, basis: as ``_to_path_frame`` was given and left them.

    Returns:
        Whether all of ``sample`` is finite.
    """
    n = sample.shape[1]
    for g in range(groups.shape[0]):
        idx = groups[g]
        for k in range(3):  # world = basis @ path frame, for positions, velocities, accelerations
            s0, s1, s2 = sample[k, idx[0]], sample[k, idx[1]], sample[k, idx[2]]
            for c in range(3):  # (a sum from 0.0, as a running sum: a zero is +0.0)
                sample[k, idx[c]] = 0.0 + basis[g, c, 0] * s0 + basis[g, c, 1] * s1 + basis[g, c, 2] * s2
    total = 0.0
    for i in range(n):
        sample[0, i] += target[i]
        total += sample[0, i] + sample[1, i] + sample[2, i]
    return math.isfinite(total)


@dataclass(slots=True)
class OtgResult:
    """The reference one period ahead.

    Attributes:
        pos, vel, acc: x_ref(k+1), ẋ_ref(k+1), ẍ_ref(k+1), shape (dofs,).
        duration: time to reach the target along the current plan [s] (NaN on fallback).
        ok: False when Ruckig failed and the braking fallback was used.
    """

    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    duration: float
    ok: bool


class TrajectoryGenerator:
    """Re-plans from the measured state every cycle.

    Args:
        dofs: number of planned coordinates.
        period: control period T_s [s].
    """

    def __init__(self, dofs: int, period: float) -> None:
        _import_ruckig()
        self.dofs = dofs
        self.period = period
        self._otg = Ruckig(dofs)  # this module's name, looked up here (tests replace it to inject failures)
        self._inp = InputParameter(dofs)
        self._traj = Trajectory(dofs)
        self._have_plan = False
        # the plan's inputs, keyed by identity (``plan``), held so that their ids cannot be reused
        self._limits: MotionLimits | None = None
        self._target: np.ndarray | None = None
        self._target_vel: np.ndarray | None = None
        # path-frame work arrays (norm groups): state and limits, basis and the last directions
        self._work = np.empty((5, dofs))
        self._basis = np.zeros((0, 3, 3))
        self._last_u = np.zeros((0, 3))
        self._grouped = False  # the plan has norm groups: it is planned in their path frames
        self._groups, self._table = np.zeros((0, 3), dtype=np.int64), np.zeros((3, dofs))  # the plan's limits
        self._framed = False  # the last plan's sample is in path-frame coordinates (``_basis``)

    def plan(self, x: np.ndarray, v: np.ndarray, a: np.ndarray, target: np.ndarray, limits: MotionLimits,
             target_vel: np.ndarray | None = None, keep_speed: bool = True) -> OtgResult:
        """Plan from (x, v, a) to (target, target_vel) and sample at t = T_s.

        Args:
            x, v, a: measured position, velocity and last commanded acceleration, shape (dofs,);
                Ruckig accepts |a| beyond a_max (it brakes back), but the controller keeps it
                just inside.
            target: target position, shape (dofs,); target_vel: its velocity (default: at rest).
                Both are keyed by identity (they change per statement, not per cycle), so pass
                read-only arrays or new ones, never an array modified in place.
            limits: velocity/acceleration/jerk limits.
            keep_speed: a norm group's speed across the path beyond its share counts in the norm,
                and a start acceleration that would carry it past its speed limit is cut to what
                the jerk can take back (module docstring).  False where the start state is the
                plan's own and a push is the admittance's (a compliant statement): there both
                slow the approach after a push (the paper's run took 11.9 s instead of 3.9 s)
                and the cut's jerk shakes the camera.
        """
        inp = self._inp
        if limits is not self._limits or target is not self._target or target_vel is not self._target_vel:
            self._start(target, limits, target_vel)
        # Ruckig converts Python lists about ten times faster than numpy arrays
        grouped = self._grouped
        if grouped:
            work = self._work
            _to_path_frame(x, v, a, target, self._groups, self._table, self._last_u, self._basis, work, keep_speed)
            rows = work.tolist()
            inp.current_position, inp.current_velocity, inp.current_acceleration = rows[XS], rows[VS], rows[AS]
            inp.max_velocity, inp.max_acceleration = rows[VLIM], rows[ALIM]
        else:
            inp.current_position = x.tolist()
            inp.current_velocity = v.tolist()
            inp.current_acceleration = a.tolist()
        try:
            result = self._otg.calculate(inp, self._traj)
            if result in _SUCCESS:
                sample = self._traj.at_time(self.period)
                self._framed = grouped  # the basis stays as it is until the next plan: sampling uses it
                out = np.array(sample)
                if grouped:
                    finite = _from_path_frame(out, target, self._groups, self._basis)
                else:
                    finite = math.isfinite(out.sum())
                if finite:
                    self._have_plan = True
                    return OtgResult(out[0], out[1], out[2], self._traj.duration, True)
        except Exception:  # noqa: BLE001 - any failure of the generator is one (module docstring)
            pass
        self._have_plan = False
        return self._brake(x, v, limits)

    def _start(self, target: np.ndarray, limits: MotionLimits, target_vel: np.ndarray | None) -> None:
        """A new plan: the planner's targets and fixed limits; a norm group's direction is set anew."""
        groups = limits.norm_groups
        if groups and target_vel is not None:
            raise ValueError("norm groups plan to rest: target_vel must be None")
        inp = self._inp
        self._limits, self._target, self._target_vel = limits, target, target_vel
        self._grouped = bool(groups)
        self._groups, self._table = limits.groups, limits.table
        if groups:  # planned relative to the target: the target is 0 in the path frame
            inp.target_position = [0.0] * self.dofs
            sync = [Synchronization.Time] * self.dofs
            for group in groups:
                sync[group[1]] = sync[group[2]] = Synchronization.No  # across the path
            inp.per_dof_synchronization = sync
        else:
            inp.target_position = target.tolist()
            inp.per_dof_synchronization = None
            inp.max_velocity = limits.v_max.tolist()
            inp.max_acceleration = limits.a_max.tolist()
        inp.max_jerk = limits.j_max.tolist()  # not shared in a norm group (module docstring)
        inp.target_velocity = [0.0] * self.dofs if target_vel is None else target_vel.tolist()
        inp.target_acceleration = [0.0] * self.dofs
        self._basis = np.zeros((len(groups), 3, 3))
        self._last_u = np.zeros((len(groups), 3))  # not set

    def sample_last_plan(self, samples: int = 50) -> np.ndarray | None:
        """Positions along the most recent plan, shape (samples, dofs), or None (for Fig. 10)."""
        if not self._have_plan:
            return None
        ts = np.linspace(0.0, self._traj.duration, samples)
        pts = np.array([self._traj.at_time(t)[0] for t in ts])
        if self._framed:
            sample = np.zeros((3, self.dofs))
            for k in range(len(pts)):
                sample[0] = pts[k]
                _from_path_frame(sample, self._target, self._groups, self._basis)
                pts[k] = sample[0]
        return pts

    def _brake(self, x: np.ndarray, v: np.ndarray, limits: MotionLimits) -> OtgResult:
        T = self.period
        acc = np.clip(-v / T, -limits.a_max, limits.a_max)
        for group in limits.norm_groups:  # a norm group brakes within its norm
            g = list(group)
            norm = float(np.linalg.norm(acc[g]))
            if norm > limits.a_max[g[0]]:
                acc[g] *= limits.a_max[g[0]] / norm
        return OtgResult(x + T * v + 0.5 * T * T * acc, v + T * acc, acc, float("nan"), False)


def stopping_distance(v: np.ndarray, a: np.ndarray, a_max: np.ndarray, j_max: np.ndarray) -> np.ndarray:
    """Where a time-optimal, jerk-limited stop from velocity ``v`` and acceleration ``a`` ends,
    each coordinate on its own (Ruckig's velocity interface to rest), relative to the start.

    The start acceleration is taken within ``±a_max`` (a reference cannot start from more), and a
    stop never ends behind its start: a coordinate already braking hard would overshoot zero
    velocity and come back, and a brake is not to drive it back.

    Args:
        v, a: velocity [unit/s] and acceleration [unit/s²], shape (k,).
        a_max, j_max: the stop's acceleration [unit/s²] and jerk [unit/s³] limits, shape (k,).

    Returns:
        The displacement of each coordinate until it is at rest [unit], shape (k,), with the sign
        of ``v`` (0 where ``v`` is 0).  Should Ruckig fail: the stop from the velocity the
        acceleration leads to once ramped to zero, v' = v + a·|a|/2j, as v'²/2a + |v'|·a/2j.
    """
    v = np.asarray(v, float)
    a_max, j_max = np.broadcast_to(a_max, v.shape).astype(float), np.broadcast_to(j_max, v.shape).astype(float)
    a = np.clip(np.asarray(a, float), -a_max, a_max)
    k = v.shape[0]
    out = None
    _import_ruckig()
    inp = InputParameter(k)
    inp.control_interface = ControlInterface.Velocity
    inp.synchronization = Synchronization.No
    inp.current_position = [0.0] * k
    inp.current_velocity, inp.current_acceleration = v.tolist(), a.tolist()
    inp.target_velocity = inp.target_acceleration = [0.0] * k
    inp.max_velocity = [math.inf] * k
    inp.max_acceleration, inp.max_jerk = a_max.tolist(), j_max.tolist()
    traj = Trajectory(k)
    try:
        if Ruckig(k).calculate(inp, traj) in _SUCCESS:
            out = np.array(traj.at_time(traj.duration)[0])
    except Exception:  # noqa: BLE001 - the estimate below serves whatever went wrong
        out = None
    if out is None or not np.all(np.isfinite(out)):
        w = v + a * np.abs(a) / (2.0 * j_max)
        out = np.sign(w) * (w * w / (2.0 * a_max) + np.abs(w) * a_max / (2.0 * j_max))
    return np.where(out * v > 0.0, out, 0.0)
