"""The one interpreter behind ``rlang run``, the REPL and the benchmarks.

A ``Session`` owns the run state: the simulated world, the camera pipeline, the force observer,
the admittance filter, the last task acceleration and the log.  It loads programs (parse +
compile against the world's start pose), executes statements cycle by cycle through the
controller, and writes the log and summary (DESIGN.md contracts) — also when a run fails or is
interrupted.
"""

from __future__ import annotations

import math
import time
import traceback
from collections import deque
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Callable

import numpy as np

from reactive_lang.control.admittance import Admittance
from reactive_lang.control.constraints.sight import LINK_FRAMES, Sight
from reactive_lang.control.constraints.visibility import Visibility
from reactive_lang.control.constraints.wall import Wall, Walls
from reactive_lang.control.controller import Command, Controller, ControllerConfig, Measurement, Status
from reactive_lang.control.plan import (
    DEFAULT_ACCEL, DEFAULT_SPEED, JOINT_TOLERANCE, POS_TOLERANCE, ROT_TOLERANCE, CartesianTarget, JointTarget, Plan, cartesian_limits,
    joint_motion_limits,
)
from reactive_lang.lang.compiler import CompiledProgram, CompiledStatement, StartState, compile_program
from reactive_lang.lang.parser import parse
from reactive_lang.linalg import rotation_angle
from reactive_lang.robot.friction import FrictionModel
from reactive_lang.robot.model import DEFAULT_FRAMES, RobotModel
from reactive_lang.robot.observer import MomentumObserver
from reactive_lang.robot.sight import LineOfSight
from reactive_lang.runtime.log import RunLog, stats, write_json, write_npz
from reactive_lang.sim.scenario import Scenario
from reactive_lang.sim.world import World, WorldError
from reactive_lang.vision.camera import CameraPipeline, examine
from reactive_lang.vision.interaction import sphere_extent, to_camera
from reactive_lang.vision.view import robot_camera

#: Reach of the arm from its shoulder (joint 2) [m]: targets beyond are refused before motion.
REACH_M = 0.855 + 0.107 + 0.1034
SHOULDER = np.array([0.0, 0.0, 0.333])
#: A move that has not come closer to its target for this long, and has (nearly) come to rest, has
#: stalled [s].  Still moving, it has not: after a push carried the arm away it first coasts and
#: turns back, further from the target than before (the soak's "blocked" moves were mostly that).
STALL_S = 1.0
#: Joint speed below which a move that makes no progress counts as at rest [rad/s].
STALL_QD = 0.05
#: A move that has not come closer for this long has stalled even though it still moves [s].
WANDER_S = 5.0
#: "Closer" means by this much at least (distance + 0.1 m/rad · angle) [m]: a move creeping by
#: tenths of millimetres after a push is not making progress (the soak's moves crept for 27 s and
#: left the joint-space recovery no time before their timeout).
PROGRESS_M = 1e-3
#: An "unrecoverable" event is logged again for the same reason only after this long kept [s].
UNKEPT_GAP_S = 0.2
#: Position mode: command-to-measurement deviation that triggers a re-synchronisation [rad].
RESYNC_RAD = 0.05
#: The arm's frames (TCP, elbow), the leading ones of ``DEFAULT_FRAMES``: the snapshot carries
#: them alone when there is no camera, and the measured-state snapshot (position mode) always.
ARM_FRAMES = DEFAULT_FRAMES[:2]
#: Every this many cycles the planned Ruckig trajectory is sampled for Fig. 10.
PLAN_SAMPLE_CYCLES = 50


@dataclass(frozen=True)
class RunOptions:
    """How a program runs.

    Attributes:
        nominal: every uncertainty bound zero (the paper's experiment 1).
        camera: render and process the eye camera (off: no vision, \\visibility unavailable).
        solver: QP backend.
        variant: robust set, ``tightened`` or ``paper``.
        friction: the controller's friction model (e.g. identified), None for the default.
        force: ``observer`` (sensorless momentum observer, the paper's setting) or ``ideal``
            (the MuJoCo force/torque sensor at the wrist, for comparison).
    """

    nominal: bool = False
    camera: bool = True
    solver: str = "daqp"
    variant: str = "tightened"
    friction: FrictionModel | None = None
    force: str = "observer"


@dataclass
class StatementResult:
    """Outcome of one statement: ``completed`` or a failure (``failed``, ``timeout``, ``blocked``,
    ``interrupted``)."""

    kind: str
    text: str
    line: int
    status: str
    reason: str
    start_s: float
    duration_s: float


@dataclass
class RunResult:
    status: str
    reason: str
    statements: list[StatementResult] = field(default_factory=list)


class Session:
    """A live simulated arm that executes rlang statements.

    Args:
        scenario: the world (default: built-in).
        options: run options.
    """

    def __init__(self, scenario: Scenario | None = None, options: RunOptions | None = None):
        self.scenario = scenario or Scenario()
        self.options = options or RunOptions()
        self.robot = RobotModel(friction=self.options.friction)
        # position mode: the axis PD (critically damped) turns a held position error e into up to
        # ω e / e velocity when the push holding it lets go
        release = self.robot.spec.axis_bandwidth / math.e if self.scenario.axis_mode == "position" else 0.0
        self.config = ControllerConfig(period=self.scenario.control_dt, solver=self.options.solver,
                                       variant=self.options.variant, axis_release_gain=release)
        self.controller = Controller(self.robot, self.config)
        self.cam = robot_camera()  # the eye's intrinsics and what its hand leaves clear
        #: the snapshot's frames: the camera's only when there is one
        self._frames = DEFAULT_FRAMES + LINK_FRAMES if self.options.camera else ARM_FRAMES
        self._interrupt = False
        self._sight: LineOfSight | None = None  # built on the first visibility loss
        #: called after every cycle with (session, command, timings_us); used by ``rlang bench``
        self.cycle_hooks: list[Callable[["Session", Command, dict], None]] = []
        self.reset()
        self._warm_up()

    def _warm_up(self) -> None:
        """Load the compiled kernels (numba's cache, ~0.5 s) before the first cycle, not in it."""
        from reactive_lang.control.bounds import Uncertainty, effective_variant

        effective_variant(1.0, self.config.period, Uncertainty.symmetric(1e-3, 1e-3))
        snap = self.robot.snapshot(self._ws.q, self._ws.qd)
        plan = Plan(CartesianTarget(snap.frame("tcp").pos.copy(), snap.frame("tcp").rot.copy()), cartesian_limits(),
                    constraints=(Walls([Wall("tcp", "z", ">=", -10.0)]),))
        self.controller.step(Measurement(snap, np.zeros(6)), plan)

    # ------------------------------------------------------------------ lifecycle
    def reset(self) -> None:
        """Back to the scenario's start: world, estimators, log, events."""
        if getattr(self, "world", None) is not None:
            self.world.close()
        self.world = World(self.scenario)
        self.rng = np.random.default_rng(self.scenario.seed)
        self.camera = None
        if self.options.camera:
            examine_frame = partial(examine, rim_index=self.cam.rim_index)
            self.camera = CameraPipeline(lambda: self.world.render_async("eye", self.cam.width, self.cam.height,
                                                                         then=examine_frame),
                                         self.cam, self.scenario.ball_radius, self.scenario.camera_rate_hz,
                                         self.scenario.camera_latency_s, self.scenario.pixel_noise_px, self.rng,
                                         self.scenario.extrapolation)
        self.observer = MomentumObserver(self.robot)
        self.log = RunLog()
        self.events: list[dict] = []
        self.results: list[StatementResult] = []
        self.walls_seen: list = []  # the walls of every statement executed (for summary and plots)
        self._task_acc: np.ndarray | None = None
        self._last_cmd: Command | None = None
        self._features = None
        self._f_est = np.zeros(3)
        self._statement_index = -1
        self._qp_size = (0, 0)
        self._ws = self.world.state()
        self._qc, self._qdc = self._ws.q.copy(), self._ws.qd.copy()
        self._occluded_event = False
        self.planned: list[tuple[float, np.ndarray]] = []  # (t, (samples, 3)) for Fig. 10

    def close(self) -> None:
        """Release the offscreen renderers now, on this thread (a GL context collected later from
        another thread fails its cleanup with EGL_BAD_ACCESS)."""
        self.world.close()

    def interrupt(self) -> None:
        """Ask the running statement to brake to a stop and end (Ctrl-C, SIGTERM)."""
        self._interrupt = True

    def event(self, kind: str, detail: str) -> None:
        self.events.append({"t": round(self.world.t, 4), "kind": kind, "detail": detail})

    @property
    def t(self) -> float:
        return self.world.t

    # ------------------------------------------------------------------ loading
    def start_state(self) -> StartState:
        s = self.robot.snapshot(self._ws.q, self._ws.qd)
        return StartState({name: s.frame(name).pos for name in ("tcp", "elbow")})

    def load(self, source: str, file: str = "<input>") -> CompiledProgram:
        """Parse and compile against the current pose; raises ``RlangError``."""
        return compile_program(parse(source, file), source, self.start_state())

    # ------------------------------------------------------------------ execution
    def run(self, program: CompiledProgram, progress: Callable[["Session", StatementResult | None], None] | None = None
            ) -> RunResult:
        """Execute every statement in order; stop at the first failure."""
        for st in program.statements:
            res = self.execute(st, progress)
            if res.status != "completed":
                return RunResult("failed", f"line {res.line}: {res.kind}: {res.reason}", self.results)
            if st.kind == "Stop":
                break
        return RunResult("completed", "", self.results)

    def execute(self, st: CompiledStatement, progress=None) -> StatementResult:
        """Run one statement to its end; the result is also appended to ``self.results``."""
        self._statement_index += 1
        self.walls_seen.extend(w for w in st.walls if w not in self.walls_seen)
        t0 = self.t
        status, reason = self._execute(st, progress)
        res = StatementResult(st.kind, st.text, st.span.line, status, reason, t0, self.t - t0)
        self.results.append(res)
        self.event("statement", f"line {st.span.line} {st.kind}: {status}" + (f" ({reason})" if reason else ""))
        if progress:
            progress(self, res)
        return res

    def _execute(self, st: CompiledStatement, progress) -> tuple[str, str]:
        if self._interrupt:
            return "interrupted", "interrupted before start"
        snap = self.robot.snapshot(self._ws.q, self._ws.qd)
        plan_or_error = self._plan(st, snap)
        if isinstance(plan_or_error, str):
            return "failed", plan_or_error
        plan = plan_or_error
        self._task_acc = np.zeros(6 if plan.is_cartesian else self.robot.nq)
        adm = None
        if plan.compliance is not None:
            adm = Admittance(plan.compliance, self.config.period, snap.frame("tcp").jac[:3] @ self._ws.qd,
                             plan.limits.v_max[:3])
        vis = next((c for c in plan.constraints if isinstance(c, Visibility)), None)
        lost_for = 0.0
        best, best_t = math.inf, self.t
        recent: deque = deque(maxlen=int(STALL_S / self.config.period))  # active sets, last second
        deadline = self.t + (st.duration_s if st.kind == "Wait" else st.timeout_s)
        hard_deadline = self.t + st.timeout_s
        stop_t = None
        unkept_t, unkept = -math.inf, frozenset()
        goal, recovering, recovered = plan, False, False  # joint-space recovery (see RECOVERY below)
        while True:
            cmd = self._cycle(plan, adm)
            recent.append(cmd.active)
            if cmd.unkept:
                # which constraints could not be kept, and when: once per episode (another set of
                # families, or the same after 0.2 s of being kept), not once per cycle
                families = frozenset(cmd.unkept)
                if families != unkept or self.t - unkept_t > UNKEPT_GAP_S:
                    self.event("unrecoverable", f"cannot keep {', '.join(sorted(families))} ({cmd.reason})")
                    unkept = families
                unkept_t = self.t
            if self.log.rows % PLAN_SAMPLE_CYCLES == 0:
                self._sample_plan(plan)
            if progress and self.log.rows % 10 == 0:
                progress(self, None)
            if cmd.status >= Status.SAFE_STOP:
                self.event("safe_stop", cmd.reason)
                if cmd.status == Status.INVALID_INPUT:
                    return "failed", cmd.reason
            # visibility lost: the object not fully seen for longer than the allowed time
            if vis is not None and self.camera is not None:
                seen = self._features is not None and self._features.fully_visible
                lost_for = 0.0 if (seen or vis.released) else lost_for + self.config.period
                if lost_for > st.visibility.lost_s:
                    return "failed", self._visibility_lost()
            if self._interrupt:
                if stop_t is None:
                    stop_t = self.t
                    plan = self._hold_plan(plan)
                if float(np.linalg.norm(self._ws.qd)) < 1e-3 or self.t - stop_t > 2.0:
                    return "interrupted", "interrupted: arm brought to rest"
                continue
            if not np.all(np.isfinite(self._ws.q)):
                return "failed", "non-finite robot state"
            err = self._target_error(plan)
            if st.until_force_n is not None and float(np.linalg.norm(self._f_est)) > st.until_force_n:
                self.event("contact", f"estimated force {np.linalg.norm(self._f_est):.1f} N")
                return "completed", f"contact: {np.linalg.norm(self._f_est):.1f} N"
            if st.kind == "Wait":
                if self.t >= deadline - 1e-9:
                    return "completed", ""
                continue
            if st.kind == "Stop":
                if float(np.linalg.norm(self._ws.qd)) < 1e-3:
                    return "completed", ""
                if self.t >= hard_deadline:
                    return "failed", "could not come to rest"
                continue
            if err[0] and float(np.linalg.norm(self._ws.qd)) < 0.05:
                if not recovering:
                    return "completed", ""
                plan, recovering = goal, False  # at the recovery posture: the Cartesian move again
                self._task_acc = np.zeros(6)
                if goal.compliance is not None:
                    adm = Admittance(goal.compliance, self.config.period, np.zeros(3), goal.limits.v_max[:3])  # at rest
                best, best_t = math.inf, self.t
                continue
            if err[1] < best - PROGRESS_M or (adm is not None and np.linalg.norm(self._f_est) > 0):
                best, best_t = err[1], self.t  # progress, or yielding to a push
            elif (self.t - best_t > STALL_S and float(np.linalg.norm(self._ws.qd)) < STALL_QD) \
                    or self.t - best_t > WANDER_S:
                names = sorted({a for act in recent for a in act})
                if not recovered and goal.is_cartesian and st.kind == "MoveTo" and any(
                        a.startswith("joint") for a in names):
                    recovered = True
                    posture = self._recovery_posture(goal)
                    if posture is not None:
                        self.event("recovery", "stalled at a joint limit (" + ", ".join(
                            a for a in names if a.startswith("joint")) + "): joint-space move to an "
                            "inverse-kinematics solution of the target from the start posture")
                        plan, recovering, adm = self._joint_plan(goal, posture), True, None
                        self._task_acc = np.zeros(self.robot.nq)
                        best, best_t = math.inf, self.t
                        recent.clear()
                        continue
                task = [a for a in names if not a.startswith(("joint", "torque"))]
                why = ", ".join(task or names) or "none: the reference itself stalled"
                if recovering:
                    return "blocked", f"target not reachable under the constraints: the joint-space recovery " \
                                      f"stalled too, {err[1]:.3f} rad from its posture (active: {why})"
                return "blocked", f"target not reachable under the constraints: stopped {1e3 * err[1]:.1f} mm " \
                                  f"from it (active: {why})"
            if self.t >= deadline - 1e-9:
                during = "during the joint-space recovery, " if recovering else ""
                return "timeout", f"not reached after {st.timeout_s:g} s ({during}{self._distance_text(goal)})"

    def _recovery_posture(self, goal: Plan) -> np.ndarray | None:
        """RECOVERY: a Cartesian move stalled against a joint limit (a push flipped the wrist, the
        elbow stretched) cannot unwind by itself: the controller is local.  The target's inverse
        kinematics seeded at the scenario's start posture gives a configuration in the usual
        posture family; a joint-space move there (same constraints) and the Cartesian move again
        finish the statement.  Tried once per statement; None when no solution exists."""
        return self.robot.inverse_kinematics(goal.target.pos, goal.target.rot, np.array(self.scenario.q0))

    def _joint_plan(self, goal: Plan, posture: np.ndarray) -> Plan:
        lim = self.robot.limits
        return Plan(JointTarget(posture), joint_motion_limits(lim.qd_max, lim.qdd_max), constraints=goal.constraints,
                    nominal=goal.nominal)

    def _sample_plan(self, plan: Plan) -> None:
        if plan.is_cartesian:
            pts = self.controller.otg_cartesian.sample_last_plan(40)
            if pts is not None:
                self.planned.append((self.t, pts[:, :3].copy()))

    def _distance_text(self, plan: Plan) -> str:
        """How far the arm is from the plan's target, in words (position and orientation apart)."""
        if plan.is_cartesian:
            e = self._ws.tcp_pos - plan.target.pos
            angle = math.degrees(rotation_angle(self._ws.tcp_rot, plan.target.rot))
            return f"{1e3 * math.sqrt(e @ e):.1f} mm and {angle:.1f}° from the target"
        return f"{float(np.linalg.norm(self._ws.q - plan.target.q)):.3f} rad from the target"

    def _target_error(self, plan: Plan) -> tuple[bool, float]:
        """(reached, distance) for the plan's target, from the encoders' direct kinematics (the same
        MJCF as the controller's model, so MuJoCo's site pose is exactly that)."""
        if plan.is_cartesian:
            ws = self._ws
            e = ws.tcp_pos - plan.target.pos
            d = math.sqrt(e @ e)
            rot = rotation_angle(ws.tcp_rot, plan.target.rot)
            return d <= POS_TOLERANCE and rot <= ROT_TOLERANCE, d + 0.1 * rot
        d = float(np.max(np.abs(self._ws.q - plan.target.q)))
        return d <= JOINT_TOLERANCE, d

    # ------------------------------------------------------------------ planning
    def _hold_plan(self, plan: Plan) -> Plan:
        snap = self.robot.snapshot(self._ws.q, self._ws.qd, frames=("tcp",))
        f = snap.frame("tcp")
        return Plan(CartesianTarget(f.pos.copy(), f.rot.copy()), plan.limits if plan.is_cartesian
                    else cartesian_limits(), constraints=plan.constraints, nominal=plan.nominal)

    def _plan(self, st: CompiledStatement, snap) -> Plan | str:
        """The runtime plan for a statement, or the reason it cannot run."""
        nominal = self.options.nominal or st.nominal
        constraints: list = []
        walls = [Wall(frame, w.axis, w.side, w.value, unc=w.unc, variant=self.options.variant,
                      period=self.config.period) for w in st.walls for frame in w.frames]
        if walls:
            constraints.append(Walls(walls))
        if st.visibility is not None:
            if self.camera is None:
                return "\\visibility needs the camera (run without --no-camera)"
            v = st.visibility
            vis = Visibility(self.cam, v.margin_px, v.unc_px, v.rate_unc_px, v.max_rate_px, v.near_m,
                             period=self.config.period, variant=self.options.variant,
                             ball_radius=self.scenario.ball_radius)
            constraints += [vis, Sight(vis, self.scenario.ball_radius, period=self.config.period,
                                       variant=self.options.variant)]
        common = dict(constraints=tuple(constraints), nominal=nominal, compliance=st.compliance)
        spec = st.target
        if st.kind in ("Wait", "Stop"):
            f = snap.frame("tcp")
            return Plan(CartesianTarget(f.pos.copy(), f.rot.copy()), cartesian_limits(), **common)
        if spec.kind == "joints":
            lim = self.robot.limits
            bad = [i + 1 for i in range(self.robot.nq) if not lim.q_min[i] <= spec.q[i] <= lim.q_max[i]]
            if bad:
                return f"joint goal outside the joint limits (joint {', '.join(map(str, bad))})"
            return Plan(JointTarget(spec.q.copy()), joint_motion_limits(lim.qd_max, lim.qdd_max), **common)
        if spec.kind == "object":
            pos = self._locate(snap)
            if pos is None:
                return f"'{spec.object_name}' is not visible: the camera found no object to go to"
            self.event("located", f"{spec.object_name} at ({pos[0]:.3f}, {pos[1]:.3f}, {pos[2]:.3f}) m")
        else:
            pos = spec.pos
        target = pos + spec.offset
        if not np.all(np.isfinite(target)):
            return "target position is not finite"
        if np.linalg.norm(target - SHOULDER) > REACH_M:
            return f"target ({target[0]:.3f}, {target[1]:.3f}, {target[2]:.3f}) m is out of reach " \
                   f"({np.linalg.norm(target - SHOULDER):.2f} m from the shoulder, reach {REACH_M:.2f} m)"
        limits = cartesian_limits(st.speed or DEFAULT_SPEED, st.accel or DEFAULT_ACCEL)
        xd_max = np.array([max(1.0, 2 * (st.speed or DEFAULT_SPEED))] * 3 + [2.0] * 3)
        return Plan(CartesianTarget(target, spec.rot.copy()), limits, xd_max=xd_max, **common)

    def _locate(self, snap) -> np.ndarray | None:
        if self.camera is None:
            return np.asarray(self.world.state().ball_pos)  # no camera: the scene's known object pose
        return self.camera.snapshot_now(self.t, snap.frame("eye"))

    def _visibility_lost(self) -> str:
        """The reason for a visibility loss: which of the arm's links hides the object, when the
        robot's geometry at the measured joints says one does (``robot/sight.py``)."""
        point = self.camera.locate()
        if point is not None:
            if self._sight is None:
                self._sight = LineOfSight()
            link = self._sight.blocker(self._ws.q, point, self.scenario.ball_radius)
            if link is not None:
                return f"visibility lost: the arm's own {link} hides the object"
        return "visibility lost"

    # ------------------------------------------------------------------ one cycle
    def _occluded(self, t: float) -> bool:
        return any(o.start <= t < o.start + o.duration for o in self.scenario.occlusions)

    def _control_state(self, ws) -> tuple[np.ndarray, np.ndarray]:
        """The joint state Algorithm 1 runs on.

        In ``position`` mode (Fig. 2b) it is the commanded state integrated by eq. (9): the axis
        controller keeps the arm on it within its tracking error, which the robust bounds cover
        (the paper's 1 mm / 1 mm/s on walls "due to the discrete time implementation").  Planning
        from the encoder reading instead would leave the axis PD nothing to hold: a 25 N push then
        drove joint 5 to twice its velocity limit.  If the arm is nevertheless displaced far from
        the command (a collision), the state is re-synchronised to the measurement and an event
        logged.  In ``torque`` mode (Fig. 2a) there is no inner loop: the measured state is used.
        """
        if self.scenario.axis_mode == "torque":
            return ws.q, ws.qd
        if float(np.max(np.abs(ws.q - self._qc))) > RESYNC_RAD:
            self.event("resync", f"arm {np.max(np.abs(ws.q - self._qc)):.3f} rad off its command; "
                                 "re-planning from the measured state")
            self._qc, self._qdc = ws.q.copy(), ws.qd.copy()
        return self._qc, self._qdc

    def _cycle(self, plan: Plan, adm: Admittance | None) -> Command:
        c0 = time.perf_counter()
        ws = self._ws
        T = self.config.period
        q, qd = self._control_state(ws)
        s0 = time.perf_counter()
        snap = self.robot.snapshot(q, qd, self._frames)
        snapshot_us = (time.perf_counter() - s0) * 1e6
        if self.camera is not None:
            hidden = self._occluded(ws.t)
            if hidden != self._occluded_event:
                self._occluded_event = hidden
                self.event("occlusion", "object hidden" if hidden else "object visible again")
            self._features = self.camera.update(ws.t, snap.frame("eye"), hidden)
        # sensorless force estimate from the measured state and the applied motor torques (from the
        # first period with a command: before it no torque was applied)
        measured = snap
        tracking = joint_tracking = None
        if self.scenario.axis_mode == "position":
            measured = self.robot.snapshot(ws.q, ws.qd, frames=ARM_FRAMES)
            tracking = np.zeros_like(snap.pos)  # the camera's error is left to the feature bounds
            tracking[: len(ARM_FRAMES)] = measured.pos - snap.pos[: len(ARM_FRAMES)]
            joint_tracking = np.stack([ws.q - q, ws.qd - qd])
        tau_ext = None
        if self.options.force == "ideal":
            wrench = self.world.sensor_wrench()
            self._f_est = wrench[:3]
            tau_ext = measured.frame("tcp").jac.T @ wrench
        elif self._last_cmd is not None:
            tau_ext = self.observer.update(ws.q, ws.qd, ws.tau_applied, measured.mass, measured.friction, T)
            self._f_est = self.observer.wrench(measured.frame("tcp").jac)
        if self.scenario.axis_mode != "torque":
            tau_ext = None  # position mode: the axis PD holds the arm; the estimate only feeds admittance
        admittance = None
        if adm is not None:
            plan_vel = adm.plan_vel.copy()
            dx, dv_next = adm.step(self._f_est)
            admittance = (plan_vel, dx, dv_next)
        acc = self._task_acc
        if acc is None or len(acc) != (6 if plan.is_cartesian else self.robot.nq):
            acc = np.zeros(6 if plan.is_cartesian else self.robot.nq)
        cmd = self.controller.step(Measurement(snap, acc, admittance, self._features, tracking, tau_ext,
                                               joint_tracking), plan)
        if adm is not None and plan.is_cartesian:
            adm.reconcile(cmd.plan_vel[:3], cmd.task_vel_next[:3])
        cycle_us = (time.perf_counter() - c0) * 1e6
        self._task_acc = cmd.task_acc
        self._last_cmd = cmd
        if cmd.qp_size[1] > self._qp_size[1]:
            self._qp_size = cmd.qp_size  # the largest stage-1 problem of the run
        true_xi, true_margin, true_box = self._true_projection(ws)
        valid = self._features is not None and self._features.valid
        feats = self._features.xi if valid else np.full(2, np.nan)
        box = sphere_extent(self.cam, self._features.point_c, self.scenario.ball_radius) if valid else None
        self.log.append(t=ws.t, q=ws.q, qd=ws.qd, u=cmd.u, tau=cmd.tau, tau_applied=ws.tau_applied,
                        tcp_pos=ws.tcp_pos, elbow_pos=ws.elbow_pos, tcp_ref=cmd.ref_pos[:3] if plan.is_cartesian
                        else snap.frame("tcp").pos, features=feats,
                        features_true=true_xi,
                        f_ext_est=np.concatenate([self._f_est, np.zeros(3)]), f_ext_true=ws.f_ext_true,
                        qp_time_us=cmd.timings_us["qp1"], cycle_time_us=cycle_us, status=int(cmd.status),
                        ball_pos=ws.ball_pos, statement=self._statement_index,
                        image_margin_true_px=true_margin, visibility_active=int("image" in cmd.margins),
                        ball_occluded_true=int(ws.ball_occluded),
                        silhouette=np.concatenate(box) if box is not None else np.full(4, np.nan),
                        silhouette_true=true_box)
        for hook in self.cycle_hooks:
            hook(self, cmd, {"snapshot": snapshot_us, **cmd.timings_us})
        self._qc, self._qdc = cmd.q_next, cmd.qd_next
        try:
            self._ws = self.world.step(cmd.q_next, cmd.qd_next, cmd.u, cmd.tau)
        except WorldError as exc:
            self.event("world_error", str(exc))
            self._ws = self.world.state()
            raise
        return cmd

    def _true_projection(self, ws) -> tuple[np.ndarray, float, np.ndarray]:
        """Ground truth from the simulator's camera pose, for the log only: the ball centre's exact
        projection [px], the true image margin [px] of the whole ball (its exact silhouette's
        distance to the nearest border of the clear view: the image less what the hand hides),
        and that silhouette's box (e_lo, f_lo, e_hi, f_hi) [px] (NaN when behind the camera)."""
        p = to_camera(ws.eye_pos, ws.eye_rot, ws.ball_pos)
        box = sphere_extent(self.cam, p, self.scenario.ball_radius)
        if box is None:
            return np.full(2, np.nan), -math.inf, np.full(4, np.nan)
        lo, hi = box
        clear_lo, clear_hi = self.cam.clear
        return (self.cam.center - self.cam.focal * p[:2] / p[2], float(min((lo - clear_lo).min(), (clear_hi - hi).min())),
                np.concatenate(box))

    # ------------------------------------------------------------------ reporting
    def summary(self, result: RunResult) -> dict:
        """The run summary (DESIGN.md keys)."""
        a = self.log.arrays()
        lim = self.robot.limits
        walls_margin = math.inf
        for st in self.walls_seen:
            for frame in st.frames:
                pos = a["tcp_pos"] if frame == "tcp" else a["elbow_pos"]
                if len(pos):
                    i = "xyz".index(st.axis)
                    m = (pos[:, i] - st.value) if st.side == ">=" else (st.value - pos[:, i])
                    walls_margin = min(walls_margin, float(np.min(m)))
        q = a["q"]
        viol = 0.0
        if len(q):
            viol = float(max(np.max(lim.q_min - q), np.max(q - lim.q_max), 0.0))
        tau_ratio = float(np.max(np.abs(a["tau_applied"]) / lim.tau_max)) if len(q) else 0.0
        img = a["image_margin_true_px"]
        vis_rows = a["visibility_active"] == 1  # the constraint held rows (object beyond the near distance)
        img_margin = float(np.min(img[vis_rows])) if np.any(vis_rows) else None
        return {
            "status": result.status,
            "reason": result.reason,
            "sim_time_s": round(self.t, 6),
            "cycles": self.log.rows,
            "statements": [{"kind": r.kind, "line": r.line, "text": r.text, "status": r.status,
                            "reason": r.reason, "duration_s": round(r.duration_s, 4)} for r in result.statements],
            "cycle_time_us": stats(a["cycle_time_us"]),
            "qp_time_us": stats(a["qp_time_us"]),
            "qp_size": {"variables": self._qp_size[0], "constraints": self._qp_size[1]},
            "min_wall_margin_m": walls_margin if math.isfinite(walls_margin) else None,
            "min_image_margin_px": img_margin,
            "max_joint_limit_violation": viol,
            "max_torque_ratio": tau_ratio,
            "max_joint_velocity_ratio": float(np.max(np.abs(a["qd"]) / lim.qd_max)) if len(q) else 0.0,
            "final_tcp_pos": [round(float(x), 4) for x in self._ws.tcp_pos],
            "scenario": self.scenario.source,
            "nominal": self.options.nominal,
            "events": self.events + [{"t": round(t, 4), "kind": k, "detail": d}
                                     for t, k, d in (self.camera.events if self.camera else [])],
        }


    def run_program(self, program: CompiledProgram, progress=None) -> RunResult:
        """``run`` plus bookkeeping for the summary; never raises for a failing run."""
        try:
            return self.run(program, progress)
        except WorldError as exc:
            return RunResult("failed", f"simulation error: {exc}", self.results)
        except KeyboardInterrupt:
            return RunResult("failed", "interrupted", self.results)
        except Exception as exc:  # a defect of ours (or of a library) must not lose the run's data
            self.event("internal_error", traceback.format_exc(limit=6))
            return RunResult("failed", f"internal error: {type(exc).__name__}: {exc}", self.results)

    def write(self, result: RunResult, log_path: str | Path | None, summary_path: str | Path | None) -> dict:
        """Write log and summary (atomically) and return the summary."""
        summary = self.summary(result)
        if log_path:
            arrays = self.log.arrays()
            arrays["image_size"] = np.array([self.cam.width, self.cam.height])
            write_npz(log_path, arrays)
        if summary_path:
            write_json(summary_path, summary)
        return summary

