"""The reactive controller (Algorithm 1): ``Controller.step(measurement, plan) -> Command``.

One cycle: task state from the snapshot -> Ruckig re-plans from it (steps 2-3) -> every constraint
family writes its rows (step 4) -> stage-1 QP (8) -> stage-2 QP (12) in the null space of J ->
command (9).  ``step`` has no side effects on the run: all run state (last task acceleration,
admittance filter, estimates) lives in the caller and arrives in the ``Measurement``.  It never
raises for bad data: a NaN in the measurement or a failed/infeasible QP yields a safe stop (maximum
deceleration the joint bounds allow, torques clipped to their limits) with a status and reason.
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Mapping, NamedTuple

import numpy as np
import pinocchio as pin

from reactive_lang.control.active import ACTIVE_FAMILIES, active_masks, row_bits
from reactive_lang.control.bounds import Uncertainty
from reactive_lang.control.constraints import Constraint, RowContext, RunState
from reactive_lang.control.constraints.joint import JointBox, TorqueRows
from reactive_lang.control.constraints.task_limits import TaskAcceleration, TaskVelocity
from reactive_lang.control.constraints.wall import WALL_TARGET_SLACK
from reactive_lang.control.otg import MotionLimits, OtgResult, TrajectoryGenerator
from reactive_lang.control.plan import Plan
from reactive_lang.control.qp import QpError, QpLayout, QpProblem, QpSolution, elastic
from reactive_lang.control.redundancy import Stage2Status, resolve
from reactive_lang.control.solvers import get_solver
from reactive_lang.control.status import Status
from reactive_lang.control.timing import path_time_scale, scaled_limits
from reactive_lang.jit import njit
from reactive_lang.robot.model import RobotModel, Snapshot
from reactive_lang.robot.spec import TCP


#: How many plans' setups (families, QP storage, planned target) a controller keeps, least
#: recently used dropped first.  One controller runs one statement's plan at a time (the session's
#: warm-up plan before the first), so the cache holds the live plan and a few spent ones; a
#: dropped setup is only rebuilt if its plan is stepped again, since what a statement latches
#: lives in its ``RunState``, not here.
SETUP_CACHE_SIZE = 8


@dataclass(frozen=True)
class ControllerConfig:
    """Tuning of the controller.

    Attributes:
        period: T_s [s].
        q_p: weight of the next-step position error (Q_p = q_p I, paper: 0.1).
        q_v: weight of the next-step velocity error (Q_v = rho I).  The cost divided by T² weighs
            the position error by T²q_p/4 and the velocity error by q_v; with q_v = 1e-6 the two are
            of the same order for a 4 ms period (a velocity error e_v accumulates a position error
            T·e_v per step), so neither dominates.  The reference is re-planned from the measured
            state, so both errors stay small; the balance matters when a constraint blocks the
            reference: the velocity term then makes the arm follow the reference's direction
            (sliding along a wall) rather than chase a point it cannot reach.
        damping: Tikhonov term on u relative to the task weight (damped least squares: about 0.01
            in singular value), keeping stage 1 strictly convex at and near singularities.
        joint_unc: uncertainty of the joint-limit bounds: the encoder's 1e-4 rad, and 0.01 rad/s
            for the axis controller's velocity tracking between the measured error's updates
            (its overshoot when the command's acceleration jumps).
        axis_release_gain: position mode: the largest joint velocity error the axis controller
            can build from a position error once the disturbance holding it is released [1/s]
            (a critically damped PD of bandwidth ω: ω/e); the joint velocity bounds keep that much
            room (``JointBox``).  0: no such allowance.
        variant: robust set, ``"tightened"`` or ``"paper"``.
        solver, fallback: QP backends.
    """

    period: float = 0.004
    q_p: float = 0.1
    q_v: float = 1e-6
    damping: float = 1e-4
    joint_unc: Uncertainty = field(default_factory=lambda: Uncertainty.symmetric(1e-4, 1e-2))
    axis_release_gain: float = 0.0
    variant: str = "tightened"
    solver: str = "daqp"
    fallback: str = "clarabel"


@dataclass(slots=True)
class Measurement:
    """What the controller sees at cycle k.

    Attributes:
        snapshot: robot kinematics/dynamics at the measured (q, q̇).
        task_acc: last commanded task acceleration (OTG start state), shape (6,) or (n,).
        admittance: (ẋ_plan, Δx_{k+1}, Δẋ_{k+1}) of the admittance filter (eqs. 13-14), each (3,),
            or None: the OTG starts from the measured position with the plan's own linear velocity
            ẋ_plan; the displacement and velocity offset are added to its reference.
        features: each scene object's camera features by name (``vision.camera.Features``, None
            while not detected), for the visibility constraint; None without a camera.
        tracking: measured minus commanded position of each snapshot frame [m], shape (F, 3)
            (position mode), or None.
        joint_tracking: measured minus commanded joint position [rad] and velocity [rad/s], shape
            (2, n) (position mode), or None.
        tau_ext: estimated external joint torques to compensate [N·m], shape (n,), or None.  In
            torque mode (Fig. 2a) nothing else holds the arm to its reference: the motors add
            -τ_ext (a disturbance observer), so the arm tracks the reference and a compliant
            statement yields exactly as its admittance (M, D) prescribes rather than as the arm's
            own inertia does.
    """

    snapshot: Snapshot
    task_acc: np.ndarray
    admittance: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    features: Mapping[str, object] | None = None
    tracking: np.ndarray | None = None
    tau_ext: np.ndarray | None = None
    joint_tracking: np.ndarray | None = None


class Relaxation(NamedTuple):
    """One row the elastic stage 1 relaxed (``Controller._solve_relaxed``).

    Attributes:
        row: the row's name (``wall_tcp_y>=-0.05``, ``visibility_e+``, ``tcp_vel_y``, ...).
        slack: by how much the command lies beyond the row, in the row's own units: m/s² for a
            wall (an acceleration bound), px/s² for an image edge, m/s (rad/s) for a task
            velocity row (8g, the next velocity), m/s² (rad/s²) for a task acceleration row.
        du: the same as a joint acceleration, slack / |E_j| [rad/s²]: how much the relaxation
            changed the command along the row's direction.
    """

    row: str
    slack: float
    du: float


@dataclass(slots=True)
class Command:
    """Output of one cycle (eq. 9) plus diagnostics.

    Attributes:
        q_next, qd_next: commanded joint state at k+1 [rad, rad/s], shape (n,).
        u: joint acceleration [rad/s²], shape (n,).
        tau: torque tau_k = B u + h + tau_f, clipped to the limits [N·m], shape (n,).
        task_acc: commanded task acceleration J̇q̇ + J u (next cycle's OTG start), shape (6,)/(n,).
        ref_pos, ref_vel: the reference actually tracked (OTG + admittance), task coordinates.
        plan_vel: the OTG's own velocity at k+1 (without admittance), task coordinates.
        task_vel_next: the commanded task velocity at k+1, J q̇ + T (J̇q̇ + J u).
        status: worst ``Status`` of the cycle; reason: human-readable cause ('' when OK).
        unkept: the constraint families not kept this cycle: robustly unrecoverable from the
            state, or relaxed because the constraints were in conflict (empty when all held).
        active: names of the active constraints: those binding at the QP's solution (with
            ``path_progress`` when stage 1 was solved again to keep the path, ``_keep_path``), and
            the walls the plan's target lies behind (``planned_position``: they hold the arm from
            its target).
        active_rows: ``active`` as one bit mask per ``ACTIVE_FAMILIES`` column (``active_masks``),
            shape (len(ACTIVE_FAMILIES),): bit j of a column is the family's j-th row (the joint
            box's and the torque rows' bit j is joint j + 1; a walls family's rows are its walls in
            order).  All zero in a safe stop.
        margins: margins the families reported at k (e.g. ``image`` [px] while visibility is on).
        qp_size: (variables, constraints) of stage 1.
        timings_us: per stage: otg, rows, qp1, qp2, total.
        plan_duration: Ruckig's time to target from this cycle [s] (NaN on fallback).
        relaxed: the rows the elastic stage 1 relaxed this cycle, with the amounts
            (``Relaxation``); empty when the constraints were not in conflict.  A robust set that
            merely predicts a constraint cannot be kept (``unkept``) relaxes nothing.
        stage2: how stage 2 ended (``redundancy.Stage2Status``; a failure also sets status
            ``SOLVER_FALLBACK`` and says so in ``reason``; ``NO_NULL_SPACE``: skipped, the arm
            has no more joints than the task has coordinates, e.g. a 6-DOF arm).
    """

    q_next: np.ndarray
    qd_next: np.ndarray
    u: np.ndarray
    tau: np.ndarray
    task_acc: np.ndarray
    ref_pos: np.ndarray
    ref_vel: np.ndarray
    plan_vel: np.ndarray
    task_vel_next: np.ndarray
    status: Status
    reason: str
    active: tuple[str, ...]
    unkept: tuple[str, ...]
    margins: dict[str, float]
    qp_size: tuple[int, int]
    timings_us: dict[str, float]
    plan_duration: float
    stage2: Stage2Status = Stage2Status.OK
    relaxed: tuple[Relaxation, ...] = ()
    active_rows: np.ndarray = field(default_factory=lambda: np.zeros(len(ACTIVE_FAMILIES), dtype=np.int64))


@dataclass(slots=True)
class TaskState:
    """Tracked coordinates: x (m,), ẋ (m,), J (m, n), J̇q̇ (m,), target (m,)."""

    x: np.ndarray
    xd: np.ndarray
    jac: np.ndarray
    jdot_qdot: np.ndarray
    target: np.ndarray


def cartesian_task(snapshot: Snapshot, target: np.ndarray, target_rot: np.ndarray, frame: str = "tcp") -> TaskState:
    """TCP position and orientation error as planned coordinates.

    Orientation is planned on θ = log(R Rtrgᵀ), the rotation vector (world frame) from the target to
    the current orientation, re-expressed every cycle: minimal, singularity-free for |θ| < π, no
    wrapping (unlike Euler angles); its target is 0.  Its rate is taken as the angular velocity ω
    (exact at θ = 0; the re-planning from the measured θ every cycle absorbs the difference).

    Args:
        snapshot: this cycle's kinematics.
        target: planned target (target position [m], 0, 0, 0), shape (6,).
        target_rot: target orientation world_R_target, shape (3, 3).
        frame: the tracked frame.
    """
    k = snapshot.index(frame)
    x, xd = np.empty(6), np.empty(6)
    if not _task_kernel(k, snapshot.pos, snapshot.rot, target_rot, snapshot.jac, snapshot.qd, x, xd):
        x[3:] = pin.log3(snapshot.rot[k] @ target_rot.T)  # |θ| near π: pinocchio's careful branch
    return TaskState(x, xd, snapshot.jac[k], snapshot.jdot_qdot[k], target)


@njit(cache=True)
def _task_kernel(k, pos, rot, target_rot, jac, qd, x, xd):
    """Frame k's task coordinates x = (p, log(R Rtrgᵀ)) and ẋ = J q̇, each (6,), out of the
    snapshot's stacked pos (F, 3), rot (F, 3, 3) and jac (F, 6, n); False (orientation left
    unset) when |θ| > 3 rad, where θ/sin θ loses accuracy and pinocchio's log3 takes over."""
    R = rot[k] @ target_rot.T
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    for i in range(3):
        x[i] = pos[k, i]
    for r in range(6):
        acc = 0.0
        for j in range(qd.shape[0]):
            acc += jac[k, r, j] * qd[j]
        xd[r] = acc
    if c < -0.98:
        return False
    theta = math.acos(min(c, 1.0))
    scale = 1.0 + theta * theta / 6.0 if theta < 1e-4 else theta / math.sin(theta)  # θ / sin θ
    x[3] = 0.5 * scale * (R[2, 1] - R[1, 2])
    x[4] = 0.5 * scale * (R[0, 2] - R[2, 0])
    x[5] = 0.5 * scale * (R[1, 0] - R[0, 1])
    return True


@dataclass(slots=True)
class _Setup:
    """What a plan needs every cycle, built on its first cycle: its families and QP storage."""

    plan: Plan  # held, so its id cannot be reused by another plan while cached
    limits: MotionLimits  # the plan's limits, time-scaled to what the joints can follow (``timing``)
    families: tuple[Constraint, ...]
    layout: QpLayout
    target: np.ndarray  # planned target coordinates, read-only (the OTG keys its inputs on it)
    jerk_step: np.ndarray  # j_max T: how far the next start acceleration may move in one period
    acc_cap: np.ndarray  # 0.999 a_max: start accelerations stay just inside the OTG's limit
    soft_weights: np.ndarray  # per general row: 0 hard, > 0 its weight when conflicts are relaxed
    no_offset: np.ndarray  # zeros: no admittance acceleration (read-only)
    target_walls: tuple[str, ...]  # the walls the planned target was moved onto (``planned_position``)
    demand: np.ndarray  # the cost's g of this cycle (``_cost_kernel``), (m,)
    row_bits: dict[str, tuple[int, int]]  # row label -> its ``active_rows`` column and bit (``row_bits``)
    arc_limits: MotionLimits | None = None  # a MoveC's: its progress's limits, time-scaled (``path.Arc``)
    arc_end: np.ndarray | None = None  # a MoveC's: its length [m] (1,), read-only (the progress's target)


#: When joint or torque bounds keep the arm from its reference, stage 1 is solved again with the
#: tracking error along the reference's direction of motion weighted this much of the error
#: across it (``Controller._keep_path``): the path is kept and its progress given up.
PATH_PROGRESS_WEIGHT = 1e-3
#: Below this reference speed (6D norm, m/s and rad/s) there is no direction of motion to keep.
PATH_SPEED_MIN = 1e-4


def planned_position(plan: Plan, frame: str = "tcp") -> tuple[np.ndarray, tuple[str, ...]]:
    """The position the trajectory generator plans a Cartesian move to [m], shape (3,): the
    target, moved onto every wall of the plan on ``frame`` that it lies behind; and the names of
    those walls (they keep the arm from its target: the command reports them active).

    A wall is a half-space, so the straight line from a start on its allowed side to a target on
    it never touches it; a target behind it is planned to the wall instead, the closest point the
    move may reach (it ends there, ``blocked``), as far inside as the robust bound keeps the frame
    (its position uncertainty dp + nu_p, none for a nominal plan) plus ``WALL_TARGET_SLACK``.
    Planned to the real target, the straight line would stop where it meets the wall, not where
    the target is nearest (docs/decisions.md).
    """
    pos = np.array(plan.target.pos, float)
    moved = []
    for family in plan.constraints:
        for wall in getattr(family, "walls", ()):
            if wall.frame == frame and wall.margin(pos) < 0.0:
                inset = WALL_TARGET_SLACK + (0.0 if plan.nominal else float(wall.unc.dp + wall.unc.nu_p))
                pos = wall.onto(pos, inset)
                moved.append(wall.name)
    return pos, tuple(moved)


def _labelled(active: tuple[str, ...], labels: dict[str, str]) -> tuple[str, ...]:
    """The active rows by what they stand for this cycle (``RunState.labels``: the obstacle rows'
    pairs), the others by their own label."""
    if not labels:
        return active
    return tuple([labels.get(a, a) for a in active])


def _bias(meas: Measurement) -> np.ndarray:
    """The torque the motors add to B u + τ_f: h(q, q̇), less the external torque the controller
    compensates (torque mode), shape (n,)."""
    return meas.snapshot.bias if meas.tau_ext is None else meas.snapshot.bias - meas.tau_ext


class Controller:
    """Algorithm 1 for one robot.

    Args:
        robot: the controller's model (limits, dimensions).
        config: tuning; defaults after the paper.
    """

    def __init__(self, robot: RobotModel, config: ControllerConfig | None = None) -> None:
        self.robot = robot
        self.config = cfg = config or ControllerConfig()
        self.n = robot.nq
        self.joint_box = JointBox(robot.limits, cfg.period, cfg.joint_unc, cfg.variant, cfg.axis_release_gain)
        self.torque = TorqueRows(robot.limits.tau_max)
        self._primary = get_solver(cfg.solver)
        self._fallback = get_solver(cfg.fallback) if cfg.fallback and cfg.fallback != cfg.solver else None
        self.otg_cartesian = TrajectoryGenerator(6, cfg.period)
        self.otg_joint = TrajectoryGenerator(self.n, cfg.period)
        self.otg_arc = TrajectoryGenerator(1, cfg.period)  # a MoveC's progress along its arc
        self._eye = np.eye(self.n)
        self._zero = np.zeros(self.n)
        self._setups: OrderedDict[int, _Setup] = OrderedDict()  # id(plan) -> setup, LRU (``_setup``)
        self._limit_rows = frozenset(self.joint_box.names + self.torque.names)
        self._scale_key: tuple[MotionLimits, np.ndarray, float, str] | None = None  # (``_time_scale``)

    # ------------------------------------------------------------------ public
    def step(self, meas: Measurement, plan: Plan, run: RunState | None = None) -> Command:
        """One control cycle; never raises for bad data (see module docstring).

        Args:
            meas: this cycle's measurement.
            plan: the statement's plan.
            run: the statement's run state (the constraint families' latches), kept by the caller
                for the statement and passed every cycle (the runtime's runners do).  None: a fresh
                one, so nothing is latched from one call to the next (step has no side effects).
        """
        t0 = time.perf_counter()
        snap = meas.snapshot
        bias = _bias(meas)
        # bias is h less the compensated external torque: it is non-finite whenever h is
        if not _all_finite(snap.q, snap.qd, snap.mass, bias, meas.task_acc):
            return self._safe_stop(snap, None, Status.INVALID_INPUT, "non-finite measurement", t0,
                                   dofs=len(meas.task_acc))
        cfg, T = self.config, self.config.period
        status, reasons = Status.OK, []

        # steps 1-3: task state and re-planned reference
        setup = self._setup(plan, snap.q)
        task, ref, ref_pos, ref_vel, offset_acc = self._reference(meas, setup)
        if not ref.ok:
            status, reasons = Status.OTG_FALLBACK, ["trajectory generation failed; braking reference"]
        t1 = time.perf_counter()

        # step 4: every family writes its rows into the plan's problem
        problem, ctx, unrecoverable = self._build(meas, setup, task, ref_pos, ref_vel, bias, run)
        if unrecoverable:
            status = max(status, Status.UNRECOVERABLE)
            reasons.append("cannot robustly keep " + ", ".join(unrecoverable))
        t2 = time.perf_counter()

        # step 5: stage 1; constraints in conflict are relaxed by priority, else a safe stop
        relaxed: list[Relaxation] = []
        try:
            sol, fell_back = self._solve(problem)
        except QpError as exc:
            try:
                sol, relaxed, fell_back = self._solve_relaxed(problem, setup)
            except QpError:
                return self._safe_stop(snap, problem, Status.SAFE_STOP, f"QP failed: {exc}", t0, ctx.margins,
                                       dofs=len(task.x), bias=bias)
            status = max(status, Status.UNRECOVERABLE)
            rows = {r.row for r in relaxed}
            reasons.append("constraints in conflict; relaxed " + (", ".join(r.row for r in relaxed) or "nothing"))
            unrecoverable = unrecoverable + [f.name for f in setup.families
                                             if f.name not in unrecoverable and set(f.names) & rows]
        if not relaxed and plan.is_cartesian and self._limits_bind(sol.active):
            sol, path_fell_back = self._keep_path(problem, sol, setup, task, ref_vel)
            fell_back = fell_back or path_fell_back
        if fell_back:
            status = max(status, Status.SOLVER_FALLBACK)
            reasons.append(f"{cfg.solver} failed; solved by {cfg.fallback}")
        t3 = time.perf_counter()

        # stage 2: redundancy in the null space of J (not on a relaxed solution: it keeps the rows)
        u, stage2 = sol.u, Stage2Status.OK
        if plan.is_cartesian and not relaxed:
            res = resolve(problem, sol.u, task.jac, snap.qd, self.robot.limits.qd_max, T, self._primary)
            u, stage2 = res.u, res.status
            if stage2 == Stage2Status.FAILED:
                status = max(status, Status.SOLVER_FALLBACK)
                reasons.append(res.reason)
        t4 = time.perf_counter()

        q_next, qd_next, tau, start_acc, task_vel_next = _command_kernel(
            snap.q, snap.qd, u, snap.mass, bias, snap.friction, self.robot.limits.tau_max, task.jac,
            task.jdot_qdot, task.xd, ref.acc, offset_acc, setup.jerk_step, setup.acc_cap, ref.ok, T)
        timings = {"otg": (t1 - t0) * 1e6, "rows": (t2 - t1) * 1e6, "qp1": (t3 - t2) * 1e6,
                   "qp2": (t4 - t3) * 1e6, "total": (time.perf_counter() - t0) * 1e6}
        active = sol.active + setup.target_walls if setup.target_walls else sol.active
        return Command(
            q_next=q_next,
            qd_next=qd_next,
            u=u,
            tau=tau,
            task_acc=start_acc,
            ref_pos=ref_pos,
            ref_vel=ref_vel,
            plan_vel=ref.vel,
            task_vel_next=task_vel_next,
            status=status,
            reason="; ".join(reasons),
            active=_labelled(sol.active, ctx.run.labels) + setup.target_walls,
            unkept=tuple(unrecoverable),
            margins=ctx.margins,
            qp_size=problem.size,
            timings_us=timings,
            plan_duration=ref.duration,
            stage2=stage2,
            relaxed=tuple(relaxed),
            active_rows=active_masks(active, setup.row_bits),
        )

    def problem(self, meas: Measurement, plan: Plan, run: RunState | None = None) -> QpProblem:
        """The stage-1 QP of this cycle (a copy), as ``step`` builds it; for inspection and tests."""
        setup = self._setup(plan, meas.snapshot.q)
        task, _, ref_pos, ref_vel, _ = self._reference(meas, setup)
        bias = _bias(meas)
        return self._build(meas, setup, task, ref_pos, ref_vel, bias, run)[0].copy()

    def planned_positions(self, plan: Plan, samples: int = 50) -> np.ndarray | None:
        """Positions along the latest reference plan of the Cartesian ``plan`` [m], shape
        (samples, 3): the trajectory generator's straight plan, or a ``MoveC``'s planned progress
        along its arc; None before there is one (for Fig. 10)."""
        if plan.path is None:
            pts = self.otg_cartesian.sample_last_plan(samples)
            return None if pts is None else pts[:, :3]
        progress = self.otg_arc.sample_last_plan(samples)
        return None if progress is None else np.array([plan.path.point(float(s)) for s in progress[:, 0]])

    def stage1(self, problem: QpProblem) -> QpSolution:
        """Stage 1 (8) alone on ``problem`` (e.g. ``problem(meas, plan)``), as ``step`` solves it
        before stage 2: the configured solver's solution, or the fallback backend's when that
        one fails; no relaxation, no null-space stage.  For inspection and tests.

        Raises:
            QpError: both backends failed (``step`` then relaxes the soft rows or stops).
        """
        return self._solve(problem)[0]

    # ------------------------------------------------------------------ pieces
    def _reference(self, meas: Measurement, setup: _Setup):
        """Task state, OTG result, the tracked reference (OTG + admittance offsets) and the
        admittance's own acceleration over this period (zero without admittance), which the
        next cycle's OTG start acceleration must not count as the plan's."""
        snap, plan = meas.snapshot, setup.plan
        if plan.is_cartesian:
            task = cartesian_task(snap, setup.target, plan.target.rot, plan.frame)
            otg = self.otg_cartesian
        else:
            task = TaskState(snap.q, snap.qd, self._eye, self._zero, setup.target)
            otg = self.otg_joint
        adm = meas.admittance if plan.is_cartesian else None
        start_vel = task.xd
        offset_acc = setup.no_offset
        if adm is not None:
            start_vel = task.xd.copy()
            start_vel[:3] = adm[0]
            # the velocity is ẋ_plan + Δẋ (the anti-windup keeps it so): Δẋ_k = ẋ_k - ẋ_plan
            offset_acc = np.zeros(len(task.x))
            offset_acc[:3] = (adm[2] - (task.xd[:3] - adm[0])) / self.config.period
        if setup.arc_limits is not None:
            ref = self._arc_reference(task, start_vel, meas.task_acc, setup)
        else:
            ref = otg.plan(task.x, start_vel, meas.task_acc, task.target, setup.limits, keep_speed=adm is None)
        ref_pos, ref_vel = ref.pos, ref.vel
        if adm is not None:
            ref_pos = ref_pos.copy()
            ref_vel = ref_vel.copy()
            ref_pos[:3] += adm[1]
            ref_vel[:3] += adm[2]
        return task, ref, ref_pos, ref_vel, offset_acc

    def _arc_reference(self, task: TaskState, vel: np.ndarray, acc: np.ndarray, setup: _Setup) -> OtgResult:
        """A ``MoveC``'s reference one period ahead: its progress s along the arc (``path.Arc``)
        re-planned from the measured state, the arc length of the TCP's nearest point of the arc
        and the rates along its tangent there, to the arc's end at rest, with the progress's
        limits (``Arc.progress_limits``, time-scaled); then the arc's point and orientation at
        the planned progress, with their velocity and acceleration (centripetal included), in
        the task's coordinates (6,).

        Args:
            task: this cycle's task state; vel, acc: the start velocity and acceleration (6,).
            setup: the plan's setup (its arc, the progress's limits and target).
        """
        arc = setup.plan.path
        s = arc.project(task.x[:3])
        t = arc.tangent(s)
        prog = self.otg_arc.plan(np.array([s]), np.array([float(t @ vel[:3])]), np.array([float(t @ acc[:3])]),
                                 setup.arc_end, setup.arc_limits)
        s1, v1, a1 = float(prog.pos[0]), float(prog.vel[0]), float(prog.acc[0])
        pos, ref_vel, ref_acc = np.empty(6), np.empty(6), np.empty(6)
        pos[:3] = arc.point(s1)
        tangent = arc.tangent(s1)
        ref_vel[:3] = tangent * v1
        ref_acc[:3] = tangent * a1 + (arc.center - pos[:3]) * (v1 * v1 / arc.radius ** 2)
        rate = arc.turn / arc.length  # world angular velocity per unit of progress [rad/m]
        pos[3:] = pin.log3(arc.rot(s1) @ setup.plan.target.rot.T)
        ref_vel[3:] = rate * v1
        ref_acc[3:] = rate * a1
        return OtgResult(pos, ref_vel, ref_acc, prog.duration, prog.ok)

    def _build(self, meas: Measurement, setup: _Setup, task: TaskState, ref_pos: np.ndarray,
               ref_vel: np.ndarray, bias: np.ndarray, run: RunState | None) -> tuple[QpProblem, RowContext, list[str]]:
        """Write the cost and every family's rows into the plan's problem (no allocation)."""
        layout = setup.layout
        if run is None:
            run = RunState()  # nothing latched across calls
        ctx = RowContext(meas.snapshot, self.config.period, bias, setup.plan.nominal, meas.features,
                         meas.tracking, meas.joint_tracking, return_speed=setup.plan.return_speed, run=run)
        unrecoverable = [] if self.joint_box.fill(ctx, layout.box) else [self.joint_box.name]
        for family, block in zip(setup.families, layout.blocks):
            if not family.fill(ctx, block):
                unrecoverable.append(family.name)
        cfg, problem = self.config, layout.problem
        _cost_kernel(task.x, task.xd, task.jdot_qdot, ref_pos, ref_vel, task.jac, cfg.period, cfg.q_p, cfg.q_v,
                     cfg.damping, problem.H, problem.f, setup.demand)
        return problem, ctx, unrecoverable

    def _setup(self, plan: Plan, q: np.ndarray) -> _Setup:
        """The plan's families, QP storage and planned target, built on its first cycle (at the
        joints ``q`` [rad] (n,)); a Cartesian move's limits are time-scaled there to what the
        joints can follow along its line (``timing.path_time_scale``; ``Plan.time_scale`` when
        the plan was made with it, ``time_scale``).  The last
        ``SETUP_CACHE_SIZE`` plans' setups are kept (each holds its plan, so no live id is reused)."""
        setup = self._setups.get(id(plan))
        if setup is not None:
            self._setups.move_to_end(id(plan))
        else:
            frame = plan.frame if plan.is_cartesian else TCP
            families = (self.torque, TaskVelocity(plan.xd_max, plan.xdd_max, frame),
                        TaskAcceleration(plan.xdd_max, frame), *plan.constraints)
            layout = QpLayout(self.n, self.joint_box.names, [f.names for f in families])
            target_walls: tuple[str, ...] = ()
            limits = plan.limits
            arc_limits = arc_end = None
            if plan.path is not None:  # a MoveC: its progress along the arc is planned
                target = np.concatenate([plan.target.pos, np.zeros(3)])
                k = plan.time_scale if plan.time_scale is not None else self.time_scale(plan, q)
                limits = scaled_limits(limits, k)
                arc_limits = scaled_limits(plan.path.progress_limits(plan.limits), k)
                arc_end = np.array([plan.path.length])
                arc_end.flags.writeable = False
            elif plan.is_cartesian:
                pos, target_walls = planned_position(plan, plan.frame)
                target = np.concatenate([pos, np.zeros(3)])
                k = plan.time_scale if plan.time_scale is not None else self._time_scale(plan, pos, q)
                limits = scaled_limits(limits, k)
            else:
                target = np.array(plan.target.q, float)
            target.flags.writeable = False
            weights = np.concatenate([np.full(len(f.names), float(f.soft_weight)) for f in families])
            no_offset = np.zeros(len(target))
            no_offset.flags.writeable = False
            setup = self._setups[id(plan)] = _Setup(plan, limits, families, layout, target,
                                                    limits.j_max * self.config.period, 0.999 * limits.a_max,
                                                    weights, no_offset, target_walls, np.zeros(len(target)),
                                                    row_bits(self.joint_box.names, families), arc_limits, arc_end)
            if len(self._setups) > SETUP_CACHE_SIZE:
                self._setups.popitem(last=False)
        return setup

    def time_scale(self, plan: Plan, q: np.ndarray) -> float:
        """``timing.path_time_scale`` of a Cartesian plan from the joints ``q`` [rad] (n,), to the
        position the trajectory generator plans it to (``planned_position``).  Where a statement is
        lowered, so that its plan carries it (``Plan.time_scale``) and the first control cycle of
        the move does not compute it (about 1.5 ms, ``rlang bench``'s ``max_us``).  A ``MoveC``'s
        is sampled along its arc."""
        if plan.path is not None:
            return path_time_scale(self.robot, q, plan.frame, plan.target.pos, plan.target.rot, plan.limits,
                                   arc=plan.path)
        return self._time_scale(plan, planned_position(plan)[0], q)

    def _time_scale(self, plan: Plan, pos: np.ndarray, q: np.ndarray) -> float:
        """``timing.path_time_scale`` of a Cartesian plan to ``pos`` [m] (3,) from the joints ``q``,
        computed once per motion: a plan with the same limits and target orientation as the last
        (``MoveTo object``'s target following the camera) keeps the last one's scale."""
        key = self._scale_key
        if key is not None and key[0] is plan.limits and key[1] is plan.target.rot and key[3] == plan.frame:
            return key[2]
        k = path_time_scale(self.robot, q, plan.frame, pos, plan.target.rot, plan.limits)
        self._scale_key = (plan.limits, plan.target.rot, k, plan.frame)
        return k

    def _limits_bind(self, active: tuple[str, ...]) -> bool:
        """Whether a joint or torque bound is active at a stage-1 solution."""
        return any(name in self._limit_rows for name in active)

    def _keep_path(self, problem: QpProblem, sol: QpSolution, setup: _Setup, task: TaskState,
                   ref_vel: np.ndarray) -> tuple[QpSolution, bool]:
        """Stage 1 again, the path kept and its progress slowed, when joint or torque bounds
        bind: (the solution, whether the fallback backend solved it).

        Stage 1 weighs the tracking error equally in every task direction, so a bound that keeps
        the arm from its reference spreads the shortfall over all of them: a fast line bows, a
        pushed hold climbs.  This is the time-scaling of the reference with its path-parameter
        eliminated: along the reference's direction of motion t = ẋ_ref / |ẋ_ref| (6,) the arm
        may realise less than the reference asks, J u = -g + σ t with σ <= 0 (a row
        ``path_progress``: tᵀJ u <= -tᵀg), at a cost w/(1 - w) σ² with w = ``PATH_PROGRESS_WEIGHT``;
        minimised over σ that leaves the cost ½ (J u + g)ᵀ W (J u + g), W = I - (1 - w) t tᵀ.
        The other rows are the same as the first solve's.  The arm falls behind along its path,
        never off it, and the trajectory generator re-plans the rest of the path from where it
        is.  Unchanged when the reference is at rest (|ẋ_ref| below ``PATH_SPEED_MIN``) or the
        second solve fails.
        """
        speed = float(np.sqrt(ref_vel @ ref_vel))
        if speed < PATH_SPEED_MIN:
            return sol, False
        t = ref_vel / speed
        _path_cost_kernel(problem.H, problem.f, task.jac, t, setup.demand, PATH_PROGRESS_WEIGHT)
        row = t @ task.jac
        scaled = QpProblem(problem.H, problem.f, np.vstack([problem.A, row]),
                           np.append(problem.lower, -np.inf), np.append(problem.upper, -(t @ setup.demand)),
                           problem.names + ("path_progress",))
        try:
            return self._solve(scaled)
        except QpError:
            return sol, False

    def _solve_relaxed(self, problem: QpProblem, setup: _Setup) -> tuple[QpSolution, list[Relaxation], bool]:
        """Stage 1 with the soft rows elastic (``qp.elastic``): (solution, the rows it violates
        with the amounts, whether the fallback backend solved it).  Raises QpError when even the
        hard part (joint and torque limits) is infeasible."""
        sub, soft = elastic(problem, setup.soft_weights)
        sol, fell_back = self._solve(sub)
        n = problem.n
        violated = [Relaxation(problem.names[n + j], float(abs(s)),
                               float(abs(s) / max(np.linalg.norm(problem.A[j]), 1e-12)))
                    for j, s in zip(soft, sol.u[n:]) if abs(s) > 1e-9]
        active = tuple(a for a in sol.active if not a.startswith("slack:"))
        return QpSolution(sol.u[:n].copy(), active, sol.solver, sol.iterations), violated, fell_back

    def _solve(self, problem: QpProblem):
        try:
            return self._primary(problem), False
        except QpError:
            if self._fallback is None:
                raise
        sol = self._fallback(problem)
        if problem.violation(sol.u) > 1e-6:
            raise QpError("fallback solution violates the constraints", problem, self.config.fallback)
        return sol, True

    def _safe_stop(self, snap: Snapshot, problem: QpProblem | None, status: Status, reason: str, t0: float,
                   margins: dict | None = None, dofs: int = 6, bias: np.ndarray | None = None) -> Command:
        """Maximum deceleration the joint bounds allow (the problem's box, when built); torques
        within limits (with ``bias`` in place of h when given, e.g. compensating a push)."""
        T, lim = self.config.period, self.robot.limits
        q = np.nan_to_num(snap.q)
        qd = np.nan_to_num(snap.qd)
        lo, hi = (problem.lb, problem.ub) if problem is not None else (-lim.qdd_max, lim.qdd_max)
        u = np.minimum(np.maximum(-qd / T, np.maximum(lo, -lim.qdd_max)), np.minimum(hi, lim.qdd_max))
        if _all_finite(snap.q, snap.qd, snap.mass, snap.bias if bias is None else bias, snap.friction):
            tau = snap.mass @ u + (snap.bias if bias is None else bias) + snap.friction
        else:
            tau = np.zeros(self.n)
        tau = np.clip(np.nan_to_num(tau), -lim.tau_max, lim.tau_max)
        total = (time.perf_counter() - t0) * 1e6
        nan = np.full(dofs, np.nan)
        return Command(q + T * qd + 0.5 * T * T * u, qd + T * u, u, tau, np.zeros(dofs), nan, nan,
                       np.zeros(dofs), np.full(dofs, np.nan), status, reason, (), (), margins or {},
                       problem.size if problem is not None else (self.n, 0),
                       {"otg": 0.0, "rows": 0.0, "qp1": 0.0, "qp2": 0.0, "total": total}, float("nan"))


@njit(cache=True)
def _all_finite(q, qd, mass, torque, other):
    """Whether every entry of the five arrays (any shapes) is finite: a sum is finite only if
    every term is."""
    return bool(np.isfinite(q.sum() + qd.sum() + mass.sum() + torque.sum() + other.sum()))


@njit(cache=True)
def _cost_kernel(x, xd, jdqd, ref_pos, ref_vel, J, T, wp, wv, damping, H, f, g):
    """H (n, n), f (n,) of the cost (10) on the next-step errors (8b)-(8c), divided by T² and
    normalised, and g (m,), written in place; x, xd, jdqd (J̇q̇), ref_pos, ref_vel (m,), J (m, n).

    e_p = c_p + T²/2 J u, e_v = c_v + T J u with c_p = x + T ẋ + T²/2 J̇q̇ - x_ref,
    c_v = ẋ + T J̇q̇ - ẋ_ref; H = JᵀJ + damping I, f = Jᵀ g with
    g = (wp c_p / 2 + wv c_v / T) / (T² wp / 4 + wv).
    """
    m, n = J.shape
    scale = 0.25 * T * T * wp + wv
    for r in range(m):
        c_p = x[r] + T * xd[r] + 0.5 * T * T * jdqd[r] - ref_pos[r]
        c_v = xd[r] + T * jdqd[r] - ref_vel[r]
        g[r] = (0.5 * wp * c_p + wv * c_v / T) / scale
    for i in range(n):
        acc = 0.0
        for r in range(m):
            acc += J[r, i] * g[r]
        f[i] = acc
        for j in range(i, n):
            acc = 0.0
            for r in range(m):
                acc += J[r, i] * J[r, j]
            H[i, j] = acc
            H[j, i] = acc
        H[i, i] += damping


@njit(cache=True)
def _path_cost_kernel(H, f, J, t, g, w):
    """The cost ½ (J u + g)ᵀ W (J u + g), W = I - (1 - w) t tᵀ, from ``_cost_kernel``'s
    (W = I), in place: H -= (1 - w) Jᵀt tᵀJ, f -= (1 - w) Jᵀt (t·g).  H (n, n), f (n,), J (m, n),
    the unit direction t (m,), g (m,), the weight along t, w in (0, 1]."""
    m, n = J.shape
    jt = np.zeros(n)
    tg = 0.0
    for r in range(m):
        tg += t[r] * g[r]
        for i in range(n):
            jt[i] += J[r, i] * t[r]
    c = 1.0 - w
    for i in range(n):
        f[i] -= c * jt[i] * tg
        for j in range(n):
            H[i, j] -= c * jt[i] * jt[j]


@njit(cache=True)
def _command_kernel(q, qd, u, mass, bias, friction, tau_max, jac, jdqd, xd, ref_acc, offset_acc, jerk_step, acc_cap,
                    ref_ok, T):
    """The command (9) and what the next cycle starts from, in one pass.

    Joint arrays q, qd, u, bias, friction, tau_max are (n,), mass (n, n), jac (m, n); task arrays
    jdqd, xd, ref_acc, offset_acc, jerk_step, acc_cap are (m,); ref_ok: bool.

    Returns q(k+1), q̇(k+1), τ_k = B u + h + τ_f clipped to ±τ_max (each (n,)), the next OTG start
    acceleration and the commanded task velocity at k+1, ẋ + T (J̇q̇ + J u) (each (m,)).

    The start acceleration: the QP realises a constant acceleration over the period, the average of
    the jerk-limited profile's, so it lags the plan by about j T/2, and re-planning from that
    lagged value makes the time-optimal profile brake late.  We start from the plan's own
    acceleration at k+1, limited to within one period of jerk of what was achieved, so a blocked
    motion (a wall, a limit) still re-plans from what happened; after an OTG failure, from what was
    achieved.  Either way it stays within ±acc_cap.  What was achieved is counted without
    ``offset_acc``, the admittance's own acceleration (the decay of Δẋ when a push ends is not the
    plan's).  docs/decisions.md, "control", has the history.
    """
    n, m = q.shape[0], jac.shape[0]
    q_next, qd_next, tau = np.empty(n), np.empty(n), np.empty(n)
    for i in range(n):
        q_next[i] = q[i] + T * qd[i] + 0.5 * T * T * u[i]
        qd_next[i] = qd[i] + T * u[i]
        t = bias[i] + friction[i]
        for j in range(n):
            t += mass[i, j] * u[j]
        tau[i] = min(max(t, -tau_max[i]), tau_max[i])
    start_acc, vel_next = np.empty(m), np.empty(m)
    for r in range(m):
        achieved = jdqd[r]
        for j in range(n):
            achieved += jac[r, j] * u[j]
        vel_next[r] = xd[r] + T * achieved
        achieved -= offset_acc[r]
        a = min(max(ref_acc[r], achieved - jerk_step[r]), achieved + jerk_step[r]) if ref_ok else achieved
        start_acc[r] = min(max(a, -acc_cap[r]), acc_cap[r])
    return q_next, qd_next, tau, start_acc, vel_next
