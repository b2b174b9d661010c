"""The embedded executor: the reactive controller alone, stepped by a loop the caller owns.

The caller's plant (their own MuJoCo model, another simulator, a real robot's 250 Hz interface)
measures the joint state and calls ``Executor.step`` every period; the executor runs the same
lowering, statement runners (completion, stall, recovery), sensing, control cycle and violation
checks as the simulator's session, and returns the command.  Nothing here imports the simulator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial
from typing import Any, Mapping, NamedTuple, Sequence

import numpy as np

from reactive_lang.control.controller import Controller, ControllerConfig
from reactive_lang.errors import ProgramError
from reactive_lang.lang.compiler import CompiledStatement, tools_in
from reactive_lang.lang.errors import Diagnostic
from reactive_lang.lang.lower import RunSettings
from reactive_lang.robot.geometry import link_capsules
from reactive_lang.robot.model import RobotModel
from reactive_lang.robot.spec import GripperCommand, RobotSpec
from reactive_lang.runtime.hand import GripperReading, Hand, ObjectInfo
from reactive_lang.runtime.cycle import ControlCycle
from reactive_lang.runtime.program import Interpreter, Setup, StartPose
from reactive_lang.runtime.recorder import FamiliesRun, LogTruth, RunResult, Violation, statement_violations
from reactive_lang.runtime.runners import REST_QD, Outcome, RunnerEnv, RunStatus, StatementStatus, Tick
from reactive_lang.runtime.sensing import RESYNC_RAD, Sensing
from reactive_lang.vision.camera import Features
from reactive_lang.vision.interaction import camera_rotation
from reactive_lang.vision.view import robot_camera

#: The object's radius the visibility constraint assumes when the caller does not say [m].
DEFAULT_OBJECT_RADIUS = 0.03
#: A safe stop brakes and holds for at most this long [s] before the executor is done, at rest
#: or not (an event then says how far the arm is from the stop's posture).
SAFE_STOP_MAX_S = 2.0
#: The bandwidth [rad/s] of the joint impedance a safe stop's torque holds its reference with
#: (computed torque at the measured state: B(q) (u + ω²(q_ref - q) + 2ω(q̇_ref - q̇)) + h): a loop
#: that applies ``tau`` but holds no position itself (a PD whose reference restarts from the
#: measurement) is held by it.  5 Hz: ω·dt = 0.13 at 4 ms, well inside what a torque held over the
#: period keeps stable.
SAFE_STOP_BANDWIDTH = 2 * math.pi * 5.0
#: The start check of the force estimate (``Executor._implausible_start``): a compliant statement
#: running in the first START_CHECK_S [s] of the program with the estimate above START_FORCE_N [N]
#: ends in a safe stop.  A wrong ``tau_applied`` (zeros, the torque's sign or twice it) reads
#: 17-66 N within 20 ms, before a person could push, and a compliant statement would yield to it
#: faithfully (a hold drifted 26 cm with nothing pushing); the correct input reads 0 N there.
START_CHECK_S = 0.1
START_FORCE_N = 15.0
#: A safe stop ends once the arm is at rest within this of the stop's posture [rad] (each joint):
#: at rest farther off, something still pushes it, and the stop holds on.
SAFE_STOP_HOLD_RAD = 5e-3


class CameraFeatures(NamedTuple):
    """What the caller's camera measured of the object at one cycle (``\\visibility``, ``object``).

    Attributes:
        xi: the object centre's image point (e, f) [px], shape (2,), in the robot's camera.
        depth: its distance along the optical axis [m] (> 0).
        fully_visible: the whole object is in the image.
        age: time since the frame was taken [s] (the camera's latency).
    """

    xi: Sequence[float]
    depth: float
    fully_visible: bool = True
    age: float = 0.0


class _ForEveryObject(Mapping):
    """The caller's features, as every object's: an embedded executor is given one object's
    measurement, of whichever object the running statement names (``RowContext.features``)."""

    def __init__(self, features: Features | None):
        self._features = features

    def __getitem__(self, name: str) -> Features | None:
        return self._features

    def __iter__(self):  # one entry, under the alias of a scene's first object
        return iter(() if self._features is None else ("object",))

    def __len__(self) -> int:
        return 0 if self._features is None else 1

    def get(self, name, default=None):
        return self._features


class ExecutorCommand(NamedTuple):
    """What the caller's plant should do for the next period (eq. 9).

    Attributes:
        q_next: joint positions at the end of the period [rad], shape (n,).
        qd_next: joint velocities at the end of the period [rad/s], shape (n,).
        tau: joint torques for the period, B u + h + τ_f within the limits [N·m], shape (n,).
        u: joint accelerations over the period [rad/s²], shape (n,).
        statement: index of the statement it serves (into ``Executor.statements``, the executed
            statements), -1 when done.
        status: the cycle's status name (``OK``, ``SAFE_STOP``, ..., ``DONE`` once the program ended).
        gripper: what the fingers should do (opening [m], force per finger [N], speed [m/s]), None
            for a robot without an actuated gripper or once the program ended.
    """

    q_next: np.ndarray
    qd_next: np.ndarray
    tau: np.ndarray
    u: np.ndarray
    statement: int
    status: str
    gripper: GripperCommand | None = None


@dataclass(frozen=True)
class _Rows:
    """One statement's measured rows, for its violation check."""

    t: list
    q: list
    qd: list
    tcp: list
    elbow: list
    tool: list  # the active tool's point (the TCP's without one)

    def arrays(self) -> dict[str, np.ndarray]:
        return {"t": np.array(self.t), "q": np.array(self.q), "qd": np.array(self.qd),
                "tcp_pos": np.array(self.tcp).reshape(-1, 3), "elbow_pos": np.array(self.elbow).reshape(-1, 3),
                "tool_pos": np.array(self.tool).reshape(-1, 3)}


class Executor:
    """The reactive controller alone: the caller owns the plant and the clock.

    ```python
    ex = rl.Executor(prog, dt=0.004)
    while not ex.done:
        cmd = ex.step(q, qd)              # the measured state
        q, qd = my_plant(cmd.q_next, cmd.qd_next, cmd.tau)
    print(ex.status, ex.reason, ex.events)
    ```

    A measured motion that leaves the command beyond the controller's bounds (position mode: a
    joint more than ``sensing.RESYNC_RAD`` from the commanded position; either mode: a joint
    faster than its speed limit) ends the statement in a safe stop: a ``safe_stop`` event, the
    statement and the program fail, and the executor commands a stop at the joint acceleration
    limits and holds the posture it stops at, its ``tau`` a joint impedance to it
    (``SAFE_STOP_BANDWIDTH``), until the arm is at rest there (``SAFE_STOP_HOLD_RAD``; while a
    push holds it off, the stop holds on), or ``SAFE_STOP_MAX_S``, then is done.  Where the arm
    is pushed more than ``RESYNC_RAD`` off the stop's posture all the same (the loop applies
    neither ``q_next`` nor ``tau``), the stop starts again from the measured motion, and a
    ``safe_stop`` event says that the loop does not hold the posture.

    Sensing the caller does not supply:

    - ``t`` omitted: the executor's clock, ``k * dt``.
    - ``tau_ext`` omitted: the sensorless momentum observer estimates the external torque from
      ``q``, ``qd`` and the commanded ``tau`` (compliance works as in `run`).
    - ``features`` omitted while a ``\\visibility`` statement or a ``MoveTo object`` starts or runs:
      a `ProgramError` located at the statement; the executor is then done (failed).

    Args:
        statements: the compiled statements (``Program.statements``).
        spec: the robot description they were compiled for.
        dt: the control period [s], 0.001 to 0.05.
        source: the program's text (for located errors).
        axis_mode: ``position`` (the caller's axis controllers track ``q_next``/``qd_next``; the
            controller plans from its own command within the tracking error, as the session's
            position mode) or ``torque`` (the caller applies ``tau``; the controller plans from the
            measured state).
        object_radius: the object's radius for ``\\visibility`` [m] (and its width, twice that,
            for ``Grasp``).
        object_mass: the object's mass for ``Grasp`` [kg] (the payload while it is held).
        obstacles: the world's obstacles (``robot.geometry.Obstacle``) every link keeps clear of.
        table_z: the table's surface height [m], kept clear of the same way; None: no table.

    Attributes:
        done: True once the program ended; `step` then raises.
        status: ``running``, then ``completed``, ``failed`` or ``violated`` (as the summary's).
        reason: why it did not complete, ``""`` otherwise.
        events: ``{"t", "kind", "detail"}`` dicts, as the summary's ``events``.
        statements: one dict per finished statement (kind, line, text, status, reason, duration_s).
        violations: every violation found (the log's measured state broke a declared wall, a joint
            position or velocity limit).
    """

    def __init__(self, statements: Sequence[CompiledStatement], spec: RobotSpec, dt: float = 0.004,
                 source: str | None = None, axis_mode: str = "position",
                 object_radius: float = DEFAULT_OBJECT_RADIUS, *, object_mass: float = 0.05, nominal: bool = False,
                 variant: str = "tightened", time_budget_s: float | None = None, obstacles: Sequence = (),
                 table_z: float | None = None) -> None:
        if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not 1e-3 <= dt <= 0.05:
            raise ValueError(f"dt must be a period in [0.001, 0.05] s, not {dt!r}")
        if axis_mode not in ("position", "torque"):
            raise ValueError(f"axis_mode must be 'position' or 'torque', not {axis_mode!r}")
        if variant not in ("tightened", "paper"):
            raise ValueError(f"variant must be 'tightened' or 'paper', not {variant!r}")
        if time_budget_s is not None and not (isinstance(time_budget_s, (int, float)) and time_budget_s > 0):
            raise ValueError(f"time_budget_s must be a positive time [s] or None, not {time_budget_s!r}")
        self.dt, self.spec, self.source = float(dt), spec, source
        self.robot = RobotModel(spec)
        self.n = self.robot.nq
        release = spec.axis_bandwidth / math.e if axis_mode == "position" else 0.0
        self.controller = Controller(self.robot, ControllerConfig(period=self.dt, variant=variant,
                                                                  axis_release_gain=release))
        self.cycle = ControlCycle(self.controller, self.n)
        self.cam = robot_camera(spec) if spec.camera is not None else None
        self.object_radius = float(object_radius)
        g, r = spec.gripper, self.object_radius
        #: the gripper's command and what it holds (None for a robot without an actuated gripper)
        self.hand = (Hand(g, self.robot, lambda name: ObjectInfo(2 * r, float(object_mass), r))
                     if g is not None and g.actuated else None)
        self._statements = tuple(statements)
        self._axis_mode = axis_mode
        self._nominal, self._variant, self._budget = bool(nominal), variant, time_budget_s
        self._it: Interpreter | None = None
        self._measured = None  # the last step's kinematics snapshot (lowering, the object's position)
        self.status, self.reason = RunStatus.RUNNING, ""
        self.events: list[dict[str, Any]] = []
        self.statements: list[dict[str, Any]] = []
        self.violations: list[Violation] = []
        self._k, self._t_last, self._now = 0, None, 0.0
        self._index = -1
        self._sensing: Sensing | None = None
        self._last_cmd = None
        self._last_tau = np.zeros(self.n)
        self._rows: _Rows | None = None
        self._families = FamiliesRun()  # the constraint families the running statement ran
        self._features: Features | None = None
        self._frames = spec.frames if spec.camera is not None else spec.arm_frames
        self._obstacles, self._table_z = tuple(obstacles), table_z
        if self._obstacles or table_z is not None:  # the links the obstacle rows keep clear
            self._frames += tuple(f for f in link_capsules(spec).links if f not in self._frames)
        self._braking_since: float | None = None  # the safe stop's start [s] while braking
        self._brake_state: tuple[np.ndarray, np.ndarray] | None = None  # its commanded (q, q̇)
        self._pushed_off = False
        self._t_first: float | None = None  # the first step's time [s]  # the safe stop's posture was not held once (its event was given)

    # ------------------------------------------------------------------ public
    @property
    def done(self) -> bool:
        """True once the program ended (after a safe stop: once the arm is braked to rest); read
        `status` and `reason`."""
        return self.status != RunStatus.RUNNING and self._braking_since is None

    def step(self, q: Sequence[float], qd: Sequence[float], t: float | None = None,
             tau_ext: Sequence[float] | None = None,
             features: CameraFeatures | Mapping[str, Any] | None = None,
             tau_applied: Sequence[float] | None = None,
             gripper: Sequence[float] | None = None) -> ExecutorCommand:
        """One control cycle from the measured state.

        Args:
            q: measured joint positions [rad], shape (n,).
            qd: measured joint velocities [rad/s], shape (n,).
            t: the measurement's time [s], increasing; None: ``k * dt``.
            tau_ext: measured external joint torques [N·m], shape (n,); None: the observer's estimate.
            features: the camera's measurement of the object (`CameraFeatures`, or a mapping with its
                fields), None when there is none: of the object the running statement names
                (its target, ``\\visibility(of=)``, ``visible()``); the executor is given one
                object's measurement at a time, whatever its name.
            tau_applied: the torque the motors applied over the last period [N·m], the
                observer's input: shape (S, n), the motors' torque at each of the period's S
                physics steps (e.g. MuJoCo's ``data.qfrc_actuator`` after every ``mj_step``),
                averaged here; or shape (n,), their mean over the period.  Not one instantaneous
                reading: under a position loop the torque varies within the period, and the
                difference reads as an external force.  None: the last command's ``tau`` (then
                the position loop's own resistance to a push is mistaken for part of the push's
                balance and the force is underestimated).
            gripper: the gripper's measured (opening [m], force per finger [N]), needed by the
                gripper statements (``Grasp`` judges its grip from it); None: not measured.

        Returns:
            The command for the next period; once the program has ended (``done``), a command that
            holds the measured position at rest.

        Raises:
            ValueError: a wrong shape, a non-finite value, a time not after the last one, or a call
                after the program ended.
            ProgramError: a statement needs camera features the caller does not supply, located at
                the statement; the executor is then done (failed).
        """
        if self.done:
            raise ValueError(f"the program has ended ({self.status}); create a new Executor to run it again")
        q_, qd_ = self._vector("q", q), self._vector("qd", qd)
        tau_ = self._vector("tau_ext", tau_ext) if tau_ext is not None else None
        applied = self._torque(tau_applied) if tau_applied is not None else self._last_tau
        now = self._k * self.dt if t is None else float(t)
        if not math.isfinite(now) or (self._t_last is not None and now <= self._t_last):
            raise ValueError(f"t must be finite and increasing: {now!r} after {self._t_last!r}")
        self._t_last, self._k = now, self._k + 1
        if self._braking_since is not None:
            return self._brake(q_, qd_, now)
        departed = self._departure(q_, qd_) if self._it is not None and self._it.running else ""
        if departed:  # checked before sensing, which would re-plan from the measurement
            return self._safe_stop(q_, qd_, now, departed)
        if self._t_first is None:
            self._t_first = now
        if self._sensing is None:
            self._sensing = Sensing(self.robot, self._frames, self._axis_mode, "observer", None, lambda t: False,
                                    lambda: np.zeros(6), self._event_now, q_, qd_, self.dt)
            for tool in tools_in(self._statements):  # (the snapshot is taken before the statement's plan is known)
                self._sensing.use_tool(tool)
        self._now = now
        self._features = self._to_features(features)
        by_name = _ForEveryObject(self._features) if self._features is not None else None
        sensed = self._sensing.sense(now, q_, qd_, applied, tau_, by_name)
        measured = sensed.measured
        tcp = measured.frame(self.spec.tcp)
        self._measured, self._qd = measured, qd_
        grip = None if gripper is None else GripperReading(*(float(x) for x in gripper))
        tick = Tick(now, q_, qd_, tcp.pos, tcp.rot, sensed.force, by_name, self._last_cmd, False, grip)
        if self._it is None:
            self._it = Interpreter(self._statements, self._setup(now), self)
            step = self._it.start(tick)
        else:
            step = self._it.check(tick)
        if isinstance(step, RunResult):
            self.status, self.reason = step.status, step.reason
            return self._hold(q_)
        implausible = self._implausible_start(step.plan, sensed.force, now) if tau_ is None else ""
        if implausible:
            return self._safe_stop(q_, qd_, now, implausible)
        if step.fresh:
            self.cycle.restart(step.plan)
        sensed = self._sensing.carried(sensed, step.plan.constraints)  # (the frames its families read)
        cmd = self.cycle.step(sensed, step.plan, step.admittance, step.run_state)
        self._families.saw(step.plan.constraints)
        self._sensing.commanded(cmd.q_next, cmd.qd_next)
        self._last_cmd, self._last_tau = cmd, cmd.tau
        rows = self._rows
        rows.t.append(now), rows.q.append(q_), rows.qd.append(qd_), rows.tcp.append(tcp.pos.copy())
        rows.elbow.append(measured.frame(self.spec.elbow).pos.copy())
        rows.tool.append(step.plan.controlled(tcp.pos, tcp.rot)[0].copy())
        return ExecutorCommand(cmd.q_next, cmd.qd_next, cmd.tau, cmd.u, self._index, cmd.status.name, step.gripper)

    # ------------------------------------------------------------------ the interpreter's plant
    def _setup(self, now: float) -> Setup:
        env = RunnerEnv(self.robot, self.dt, np.array(self.spec.home), self._event_now, self.cam is not None,
                        lambda: "visibility lost", variant=self._variant, hand=self.hand)
        run = RunSettings(self.spec, self.dt, self._variant, self._nominal, self.cam, self._radius, self._obstacles,
                          self._table_z)
        if self._budget is None:
            return Setup(run, env)
        over = (f"the executor's time budget was reached (time_budget_s = {self._budget:g} s); "
                "the arm was braked to rest")
        return Setup(run, env, now + self._budget, over)

    def _radius(self, name: str) -> float:
        """Every object the program names has the radius the executor was given [m]."""
        return self.object_radius

    def start_pose(self, st: CompiledStatement) -> StartPose:
        snap = self._measured
        tcp = snap.frame(self.spec.tcp)
        return StartPose(tcp.pos, tcp.rot, snap.frame(self.spec.elbow).pos, tcp.jac[:3] @ self._qd,
                         partial(self._locate, st, snap), partial(self.controller.time_scale, q=snap.q.copy()),
                         self.frame_yaw)

    def object_position(self, name: str) -> np.ndarray | None:
        if self._features is None or self.cam is None:
            return None
        eye = self._measured.frame(self.spec.camera.name)
        return eye.pos + camera_rotation(eye) @ self._features.point_c

    def frame_yaw(self, name: str) -> float:
        """0: the caller's features give the object's position only (its frame world-aligned)."""
        return 0.0

    def object_visible(self, name: str) -> bool:
        """The caller's features (of the object the program names) saw the whole object."""
        f = self._features
        return f is not None and f.valid and f.fully_visible

    def statement_started(self, st: CompiledStatement) -> None:
        self._index += 1
        self._rows = _Rows([], [], [], [], [], [])
        self._families = FamiliesRun()
        if self._features is None and st.visibility is not None:
            self._fail_missing(st, "camera features (\\visibility keeps the object in the image)", self._now)

    def statement_ended(self, st: CompiledStatement, result) -> None:
        truth = LogTruth(self._rows.arrays().get, self.spec.joint_names, kinematics=self._frame_poses)
        found = statement_violations(truth, self._families.families, self.controller.joint_box)
        for v in found:
            self._event(v.t, "violation", v.text())
        self.violations += found
        self.statements.append({"kind": result.kind, "line": result.line, "text": result.text,
                                "status": str(result.status), "reason": result.reason,
                                "duration_s": round(result.duration_s, 4), "call": result.call})

    def _frame_poses(self, q: np.ndarray, frames: tuple[str, ...], width=None) -> tuple[np.ndarray, np.ndarray]:
        """The world poses of frames of the robot's model at each measured joint row q (K, n):
        positions [m] (K, F, 3) and rotations (K, F, 3, 3), what a family checks of a frame the
        rows have no column of (the fingers at the model's opening: the caller's rows have none)."""
        zero = np.zeros(self.n)
        snaps = [self.robot.snapshot(row, zero, tuple(frames)) for row in q]
        F = len(frames)
        return (np.array([s.pos for s in snaps]).reshape(-1, F, 3),
                np.array([s.rot for s in snaps]).reshape(-1, F, 3, 3))

    def _locate(self, st: CompiledStatement, snap, name: str) -> np.ndarray | None:
        """The object's world position from the caller's features at the statement's start."""
        if self._features is None:
            self._fail_missing(st, f"camera features to locate '{name}'", self._now)
        eye = snap.frame(self.spec.camera.name)
        pos = eye.pos + camera_rotation(eye) @ self._features.point_c
        self._event_now("located", f"{name} at ({pos[0]:.3f}, {pos[1]:.3f}, {pos[2]:.3f}) m")
        return pos

    def _fail_missing(self, st: CompiledStatement, what: str, now: float) -> None:
        reason = f"needs {what}, and step() was given none"
        self.statements.append({"kind": st.kind, "line": st.span.line, "text": st.text, "status": "failed",
                                "reason": reason, "duration_s": 0.0})
        self.status, self.reason = RunStatus.FAILED, f"line {st.span.line}: {st.kind}: {reason}"
        self._event(now, "statement", f"line {st.span.line} {st.kind}: failed ({reason})")
        raise ProgramError([Diagnostic(f"{st.kind} {reason}", st.span,
                                       "pass features= to Executor.step (CameraFeatures), or drop \\visibility "
                                       "and 'object' targets")], self.source)

    # ------------------------------------------------------------------ safe stop
    def _departure(self, q: np.ndarray, qd: np.ndarray) -> str:
        """How the measured motion (q, qd) [rad, rad/s] (n,) left the last command beyond the
        controller's bounds, in words; ``""`` when it did not."""
        lim = self.spec.limits
        over = np.abs(qd) / lim.qd_max
        j = int(np.argmax(over))
        if over[j] > 1.0:
            return (f"{self.spec.joint_names[j]} measured at {abs(qd[j]):.2f} rad/s, beyond its speed limit "
                    f"{lim.qd_max[j]:.3g} rad/s")
        if self._axis_mode == "position":
            off = np.abs(q - self._sensing.qc)
            j = int(np.argmax(off))
            if off[j] > RESYNC_RAD:
                return f"{self.spec.joint_names[j]} {off[j]:.3f} rad from its command (bound {RESYNC_RAD:g} rad)"
        return ""

    def _safe_stop(self, q: np.ndarray, qd: np.ndarray, now: float, why: str) -> ExecutorCommand:
        """End the running statement and the program in a safe stop (``why``: its cause, in
        words) and return the stop's first command."""
        self._now = now
        self._event(now, "safe_stop", why)
        result = self._it.abort(Outcome(StatementStatus.FAILED, f"safe stop: {why}"), now)
        self.status, self.reason = result.status, result.reason
        self._braking_since = now
        return self._brake(q, qd, now)

    def _implausible_start(self, plan, force: np.ndarray, now: float) -> str:
        """Why the observer's force estimate [N] (3,) cannot be trusted at the program's start,
        in words, or ``""``: a compliant plan in the first ``START_CHECK_S`` with more than
        ``START_FORCE_N``.  At the start the caller's arm is at rest where the program found
        it, so such a force is either a push already on it or a ``tau_applied`` that is not what
        the motors applied; a compliant statement would follow it faithfully either way."""
        f = float(np.linalg.norm(force))
        if plan.compliance is None or now - self._t_first > START_CHECK_S or f <= START_FORCE_N:
            return ""
        return (f"the force estimate reads {f:.0f} N {now - self._t_first:.3f} s after the start: something "
                "pushes the arm, or tau_applied is not the torque the motors applied over the period "
                "(pass data.qfrc_actuator at each physics step, or their mean)")

    def _brake(self, q: np.ndarray, qd: np.ndarray, now: float) -> ExecutorCommand:
        """A safe stop's command: a stop at the joint acceleration limits from the motion measured
        when it began, then the posture it stops at held; ``tau`` tracks that reference by
        computed torque at the measured state with a joint impedance of ``SAFE_STOP_BANDWIDTH``,
        so a loop that applies ``tau`` holds it against a push even if its own PD holds no
        position.  Where the measured arm is pushed more than ``RESYNC_RAD`` off the reference
        all the same, the stop starts again from the measured motion (an event says the loop
        does not hold the posture, once).  Once the arm is at rest within ``SAFE_STOP_HOLD_RAD``
        of the reference (or after ``SAFE_STOP_MAX_S``, with an event naming how far off it
        is) the executor is done and holds."""
        lim, T = self.spec.limits, self.dt
        if self._brake_state is None:
            self._brake_state = (q.copy(), qd.copy())
        elif float(np.max(np.abs(q - self._brake_state[0]))) > RESYNC_RAD:
            off = np.abs(q - self._brake_state[0])
            j = int(np.argmax(off))
            if not self._pushed_off:
                self._event(now, "safe_stop", f"the arm does not hold the stop's posture ({self.spec.joint_names[j]} "
                                              f"{off[j]:.3f} rad off): the loop must track q_next or apply tau; "
                                              "braking again from the measured motion")
                self._pushed_off = True
            self._brake_state = (q.copy(), qd.copy())
        qb, qdb = self._brake_state
        off = float(np.max(np.abs(q - qb)))
        resting = float(np.linalg.norm(qd)) < REST_QD and float(np.linalg.norm(qdb)) < REST_QD
        if (resting and off < SAFE_STOP_HOLD_RAD) or now - self._braking_since >= SAFE_STOP_MAX_S:
            if not (resting and off < SAFE_STOP_HOLD_RAD):
                self._event(now, "safe_stop", f"the stop ended after {SAFE_STOP_MAX_S:g} s with the arm "
                                              f"{'at rest' if resting else 'moving'} {off:.3f} rad from its posture")
            self._braking_since = self._brake_state = None
            return self._hold(q)
        u = np.clip(-qdb / T, -lim.qdd_max, lim.qdd_max)
        qb += T * qdb + 0.5 * T * T * u
        qdb += T * u
        w = SAFE_STOP_BANDWIDTH
        tau = np.clip(self.robot.inverse_dynamics(q, qd, u + w * w * (qb - q) + 2.0 * w * (qdb - qd)),
                      -lim.tau_max, lim.tau_max)
        return ExecutorCommand(qb.copy(), qdb.copy(), tau, u, -1, "SAFE_STOP")

    # ------------------------------------------------------------------ helpers
    def _hold(self, q: np.ndarray) -> ExecutorCommand:
        """At rest where the arm is, gravity compensated: the command once the program has ended."""
        zero = np.zeros(self.n)
        tau = np.clip(self.robot.inverse_dynamics(q, zero, zero), -self.spec.limits.tau_max, self.spec.limits.tau_max)
        return ExecutorCommand(q.copy(), zero, tau, zero, -1, "DONE")

    def _event(self, t: float, kind: str, detail: str) -> None:
        self.events.append({"t": round(t, 4), "kind": kind, "detail": detail})

    def _event_now(self, kind: str, detail: str) -> None:
        self._event(self._now, kind, detail)

    def _vector(self, name: str, value) -> np.ndarray:
        a = np.asarray(value, dtype=float)
        if a.shape != (self.n,):
            raise ValueError(f"{name} must have shape ({self.n},), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name} must be finite, got {a.tolist()}")
        return a

    def _torque(self, value) -> np.ndarray:
        """``tau_applied`` as the period's mean [N·m] (n,): (n,) as it is, (S, n) averaged."""
        a = np.asarray(value, dtype=float)
        if a.ndim == 2 and a.shape[1] == self.n and len(a):
            a = a.mean(axis=0)
        return self._vector("tau_applied", a)

    def _to_features(self, value) -> Features | None:
        if value is None:
            return None
        f = CameraFeatures(**value) if isinstance(value, Mapping) else value
        if not isinstance(f, CameraFeatures):
            raise TypeError(f"features must be CameraFeatures or a mapping of its fields, not {type(value).__name__}")
        if self.cam is None:
            raise ValueError(f"features given, but the robot {self.spec.name!r} has no camera")
        xi = np.asarray(f.xi, dtype=float)
        if xi.shape != (2,) or not np.all(np.isfinite(xi)):
            raise ValueError("features.xi must be 2 finite pixel coordinates")
        if not (math.isfinite(f.depth) and f.depth > 0) or not (math.isfinite(f.age) and f.age >= 0):
            raise ValueError("features.depth must be > 0 m and features.age >= 0 s")
        ray = np.array([-(xi[0] - self.cam.center[0]) / self.cam.focal, -(xi[1] - self.cam.center[1]) / self.cam.focal,
                        1.0])
        return Features(xi, float(f.depth), ray * float(f.depth), bool(f.fully_visible), float(f.age), True)
