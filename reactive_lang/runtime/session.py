"""The session: one run of programs on the simulated arm.  It wires the stages, nothing else.

Per statement: lower it into a plan (``lang/lower.py``) and start its runner
(``runtime/runners.py``).  Per cycle: sense (``runtime/sensing.py``), admittance, the controller's
step, record (``runtime/recorder.py``), the world's step, and show the runner the measured result.
The CLI, the REPL, the benchmarks and the Python API all drive this one class; what they read of
a running session is ``Session.state``.
"""

from __future__ import annotations

import math
import time
import traceback
from concurrent.futures import Future
from dataclasses import dataclass, replace
from functools import partial
from typing import Callable

import numpy as np

from reactive_lang import jit
from reactive_lang.control.constraints.obstacle import PAIR_PREFIX, Obstacles
from reactive_lang.control.constraints.wall import Wall, Walls
from reactive_lang.control.controller import Command, Controller, ControllerConfig, Measurement
from reactive_lang.control.plan import CartesianTarget, Plan, cartesian_limits
from reactive_lang.lang.compiler import CompiledProgram, CompiledStatement, StartState, compile_source
from reactive_lang.lang.errors import LoweringError, did_you_mean
from reactive_lang.lang.lower import RunSettings
from reactive_lang.robot.friction import FrictionModel
from reactive_lang.robot.geometry import link_capsules
from reactive_lang.robot.model import RobotModel
from reactive_lang.robot.profile import load_robot
from reactive_lang.robot.sight import LineOfSight
from reactive_lang.robot.spec import RobotSpec
from reactive_lang.runtime.cycle import ControlCycle
from reactive_lang.runtime.hand import GripperReading, Hand, ObjectInfo
from reactive_lang.runtime.recorder import PLAN_SAMPLE_CYCLES, Recorder, RunResult, StatementResult
from reactive_lang.runtime.program import Interpreter, Setup, StartPose
from reactive_lang.runtime.runners import RunnerEnv, RunStatus, Tick
from reactive_lang.runtime.sensing import Sensing
from reactive_lang.sim.render import RenderError
from reactive_lang.sim.scenario import Scenario, ScenarioError, check_against_limits, obstacle_entry, table_height
from reactive_lang.sim.world import World, WorldError
from reactive_lang.vision.camera import CameraPipeline, FramePart, examine_each
from reactive_lang.vision.view import robot_camera

__all__ = ["RunOptions", "RunResult", "Session", "SessionState", "StatementResult"]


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
        robot: the robot description (None: the scenario's ``[robot]``, else the project's own arm).
    """

    nominal: bool = False
    camera: bool = True
    solver: str = "daqp"
    variant: str = "tightened"
    friction: FrictionModel | None = None
    force: str = "observer"
    robot: RobotSpec | None = None


@dataclass(frozen=True)
class SessionState:
    """What the front ends may read of a running session (a copy; changing it changes nothing).

    Attributes:
        t: simulated time [s].
        statement_index: index of the running (or last) statement in the run, -1 before the first.
        q, qd: measured joint state [rad, rad/s] (n,).
        q_command: the joint position the controller commanded last [rad] (n,).
        tcp_pos, tcp_rot: the TCP's pose [m] (3,), world_R_tcp (3, 3).
        force: the estimated external force at the TCP [N] (3,).
        status: the controller's last status name ("" before the first cycle).
        active: the constraints active in the last cycle.
        constraints: the constraint families of the running statement's plan.
        statement: the running (or last) statement, ``line 3 MoveTo`` ("" before the first).
    """

    t: float
    statement_index: int
    q: np.ndarray
    qd: np.ndarray
    q_command: np.ndarray
    tcp_pos: np.ndarray
    tcp_rot: np.ndarray
    force: np.ndarray
    status: str
    active: tuple[str, ...]
    constraints: tuple[str, ...]
    statement: str = ""


class Session:
    """A live simulated arm that executes rlang statements.

    Args:
        scenario: the world (default: built-in).
        options: run options.
    """

    def __init__(self, scenario: Scenario | None = None, options: RunOptions | None = None):
        jit.start_early()  # a cold numba cache: the background compiler sets up while the world is built
        self.scenario = scenario or Scenario()
        self.options = options or RunOptions()
        spec = self.options.robot
        if spec is None and self.scenario.robot is not None:  # the scenario's robot; RunOptions.robot wins
            spec = load_robot(self.scenario.robot)
        self.robot = RobotModel(spec, friction=self.options.friction)
        self.spec = self.robot.spec
        check_against_limits(self.scenario, self.spec.limits.q_min, self.spec.limits.q_max, self.spec.joint_names)
        # position mode: the axis PD (critically damped) turns a held position error e into up to
        # ω e / e velocity when the push holding it lets go
        release = self.spec.axis_bandwidth / np.e if self.scenario.axis_mode == "position" else 0.0
        self.config = ControllerConfig(period=self.scenario.control_dt, solver=self.options.solver,
                                       variant=self.options.variant, axis_release_gain=release)
        self.controller = Controller(self.robot, self.config)
        if self.spec.camera is None:  # a robot without a camera runs without vision (docs/robots.md)
            self.options = replace(self.options, camera=False)
        #: the eye's intrinsics and what its hand leaves clear; None for a robot without a camera
        self.cam = robot_camera(self.spec) if self.spec.camera is not None else None
        #: the snapshot's frames: the camera's only when there is one
        self._frames = self.spec.frames if self.options.camera else self.spec.arm_frames
        # and the links the obstacle rows keep clear of the table and the obstacles
        self._frames += tuple(f for f in link_capsules(self.spec).links if f not in self._frames)
        self._check_start_clear()
        self._interrupt = False
        self._sight: LineOfSight | None = None  # built on the first visibility loss
        #: called after every cycle with (session, command, timings_us); used by ``rlang bench``
        self.cycle_hooks: list[Callable[["Session", Command, dict], None]] = []
        #: called with (session) when a ``run_statements`` ends, however it ends (the live page's
        #: last redraw: its cycle hook redraws at most 10 times a second)
        self.end_hooks: list[Callable[["Session"], None]] = []
        self.reset()
        self._warm_up()

    def _check_start_clear(self) -> None:
        """Refuse a scene where an obstacle overlaps the arm at its start posture: the obstacle
        rows could only push the arm out, and no statement could run as written.

        Raises:
            ScenarioError: naming the obstacle's entry, the link and the overlap.
        """
        if not self.scenario.obstacles:
            return
        q = self.scenario.start_posture(self.spec.home)
        snap = self.robot.snapshot(q, np.zeros_like(q), self._frames)
        gap, pair = Obstacles(self.scenario.obstacles, self.spec).gaps(snap)[0]
        if gap < 0:
            obstacle, link = pair.removeprefix(PAIR_PREFIX).split("/", 1)
            raise ScenarioError(f"{obstacle_entry(self.scenario, obstacle)}: the arm's {link} starts "
                                f"{1e3 * -gap:.0f} mm inside obstacle '{obstacle}' (at the start posture); "
                                "move the obstacle or the start ([robot] q0)")

    def _warm_up(self) -> None:
        """Load the compiled kernels (numba's cache, ~0.5 s) before the first cycle, not in it."""
        from reactive_lang.control.bounds import Uncertainty, effective_variant

        effective_variant(1.0, self.config.period, Uncertainty.symmetric(1e-3, 1e-3))
        snap = self.robot.snapshot(self._ws.q, self._ws.qd, self._frames)
        tcp = snap.frame(self.spec.tcp)
        plan = Plan(CartesianTarget(tcp.pos.copy(), tcp.rot.copy()), cartesian_limits(),
                    constraints=(Walls([Wall(self.spec.tcp, "z", ">=", -10.0)]),))
        self.controller.step(Measurement(snap, np.zeros(6)), plan)

    # ------------------------------------------------------------------ lifecycle
    def reset(self) -> None:
        """Back to the scenario's start: world, estimators, log, events (and no interrupt pending)."""
        self._interrupt = False
        if getattr(self, "world", None) is not None:
            self.world.close()
        self.world = World(self.scenario, self.spec)
        self.rng = np.random.default_rng(self.scenario.seed)
        #: one camera pipeline per scene object, by name (none without a camera); ``camera`` is
        #: the first object's (the default of ``\visibility``)
        self.cameras: dict[str, CameraPipeline] = {}
        self._frame: tuple[tuple, Future] | None = None  # the eye's latest frame (``_eye_frame``)
        if self.options.camera:
            for obj in self.scenario.scene_objects:
                self.cameras[obj.name] = CameraPipeline(
                    partial(self._eye_frame, obj.name),
                    self.cam, obj, self.scenario.camera_rate_hz, self.scenario.camera_latency_s,
                    self.scenario.pixel_noise_px, self.rng, self.scenario.extrapolation,
                    occluder=partial(self._held_sphere, obj.name))
        self.camera = next(iter(self.cameras.values()), None)
        self.recorder = Recorder(self.cam, tuple(o.radius for o in self.scenario.scene_objects) or self.scenario.ball_radius,
                                 self.spec.limits, self.scenario.object_names, self.world.frame_poses,
                                 self.spec.joint_names, self.world.geom_gaps)
        self._seen: str | None = None  # the object the running statement keeps in view
        self._ws = self.world.state()
        self.sensing = Sensing(self.robot, self._frames, self.scenario.axis_mode, self.options.force, self.cameras or None,
                               self._occluded, self.world.sensor_wrench, self.event, self._ws.q, self._ws.qd,
                               self.config.period)
        self.cycle = ControlCycle(self.controller, self.robot.nq)
        self._last_cmd: Command | None = None
        self._statement_index = -1
        self._statement_label = ""
        self._plan: Plan | None = None
        self._gripper_cmd = None  # the fingers' command the world has
        gripper = self.spec.gripper
        self.robot.set_payload(0.0)  # nothing held at the start
        #: the run's gripper, None for a robot without an actuated one
        self.hand = Hand(gripper, self.robot, self._object_info) if gripper is not None and gripper.actuated else None
        self._held: str | None = None  # what the camera pipelines know the hand holds
        self._runner_env = RunnerEnv(self.robot, self.config.period, self.scenario.start_posture(self.spec.home),
                                     self.event,
                                     self.camera is not None, self._visibility_lost,
                                     lambda name: self._pipeline(name).estimate() if self.cameras else None,
                                     self.options.variant, self.hand, self.object_yaw)

    def close(self) -> None:
        """Release the offscreen renderers now, on this thread (a GL context collected later from
        another thread fails its cleanup with EGL_BAD_ACCESS)."""
        self.world.close()

    def interrupt(self) -> None:
        """Ask the running statement to brake to a stop and end (Ctrl-C, SIGTERM)."""
        self._interrupt = True

    def clear_interrupt(self) -> None:
        """Let statements run again after an interrupt (the REPL after Ctrl-C)."""
        self._interrupt = False

    def event(self, kind: str, detail: str) -> None:
        self.recorder.event(self.world.t, kind, detail)

    # ------------------------------------------------------------------ read-only views
    @property
    def t(self) -> float:
        return self.world.t

    @property
    def log(self):
        return self.recorder.log

    def arrays(self) -> dict[str, np.ndarray]:
        """The log as arrays, with the run's constants (``image_size``, ``object_names``)."""
        return self.recorder.arrays()

    @property
    def events(self) -> list[dict]:
        return self.recorder.events

    @property
    def results(self) -> list[StatementResult]:
        return self.recorder.results

    @property
    def walls_seen(self) -> list:
        return self.recorder.walls_seen

    @property
    def planned(self) -> list:
        return self.recorder.planned

    @property
    def state(self) -> SessionState:
        """The session now, for front ends."""
        ws, cmd = self._ws, self._last_cmd
        names = tuple(getattr(c, "name", type(c).__name__) for c in self._plan.constraints) if self._plan else ()
        return SessionState(ws.t, self._statement_index, ws.q.copy(), ws.qd.copy(), self.sensing.qc.copy(),
                            ws.tcp_pos.copy(), ws.tcp_rot.copy(), self.sensing.force.copy(),
                            cmd.status.name if cmd is not None else "", tuple(cmd.active) if cmd is not None else (),
                            names, self._statement_label)

    # ------------------------------------------------------------------ loading
    def start_state(self) -> StartState:
        s = self.robot.snapshot(self._ws.q, self._ws.qd, self.spec.arm_frames)
        return StartState(self.spec.frame_positions(s), table_height())

    def load(self, source: str, file: str = "<input>") -> CompiledProgram:
        """Parse and compile against the current pose; raises ``RlangError``."""
        return compile_source(source, file, self.start_state(), objects=self.scenario.object_names,
                              robot=self.spec, camera=self.options.camera)

    # ------------------------------------------------------------------ execution
    def run(self, program: CompiledProgram, progress: Callable[["Session", StatementResult | None], None] | None = None
            ) -> RunResult:
        """Execute the program (``runtime/program.py``); it stops at the first statement that
        does not complete.  The whole run is bounded by the scenario's ``[sim] max_time_s`` of
        simulated time."""
        return self.run_statements(program.statements, progress)

    def run_statements(self, statements, progress=None) -> RunResult:
        """Run compiled statements (a program's, or the REPL's input) with the interpreter: this
        drives its control cycles, bounded by ``[sim] max_time_s`` from now.

        Args:
            statements: compiled top-level statements.
            progress: called with (session, the result) when a statement ends, and with
                (session, None) every 10 cycles.
        """
        try:
            return self._interpret(statements, progress)
        finally:
            for hook in self.end_hooks:
                hook(self)

    def _interpret(self, statements, progress) -> RunResult:
        it = Interpreter(statements, self._setup(self.t + self.scenario.max_time_s), self)
        step = it.start(self._tick(None))
        done = 0
        while not isinstance(step, RunResult):
            if step.fresh:
                self.cycle.restart(step.plan)
            plan = step.plan
            if step.gripper is not None and step.gripper != self._gripper_cmd:
                self.world.command_gripper(step.gripper)
                self._gripper_cmd = step.gripper
            cmd = self._cycle(plan, step.admittance, step.run_state)
            if self.log.rows % PLAN_SAMPLE_CYCLES == 0 and plan.is_cartesian:
                self.recorder.sample_plan(self.t, self.controller.planned_positions(plan, 40))
            if progress and self.log.rows % 10 == 0:
                progress(self, None)
            step = it.check(self._tick(cmd))
            if progress:
                for res in it.results[done:]:
                    progress(self, res)
            done = len(it.results)
        return step

    def execute(self, st: CompiledStatement, progress=None) -> StatementResult:
        """Run one statement to its end (a block with everything in it); its last result is also
        in ``self.results``."""
        n = len(self.results)
        self.run_statements((st,), progress)
        return self.results[-1] if len(self.results) > n else None

    def _setup(self, deadline: float) -> Setup:
        run = RunSettings(self.spec, self.config.period, self.options.variant, self.options.nominal,
                          self.cam if self.camera is not None else None, self._radius, self.scenario.obstacles,
                          table_height())
        return Setup(run, self._runner_env, deadline, self._over_time())

    def _tick(self, cmd: Command | None) -> Tick:
        ws = self._ws
        grip = GripperReading(ws.gripper_width, ws.gripper_force) if self.hand is not None else None
        return Tick(ws.t, ws.q, ws.qd, ws.tcp_pos, ws.tcp_rot, self.sensing.force, self.sensing.object_features, cmd,
                    self._interrupt, grip)

    # the interpreter's plant (``runtime.program.Plant``)
    @property
    def violations(self) -> list:
        return self.recorder.violations

    def start_pose(self, st: CompiledStatement) -> StartPose:
        ws = self._ws
        snap = self.robot.snapshot(ws.q, ws.qd, self._frames)
        tcp = snap.frame(self.spec.tcp)
        return StartPose(tcp.pos, tcp.rot, snap.frame(self.spec.elbow).pos, tcp.jac[:3] @ ws.qd,
                         partial(self._locate, snap), partial(self._time_scale, q=ws.q.copy()), self.frame_yaw)

    def _time_scale(self, plan: Plan, q: np.ndarray) -> float:
        """The controller's ``time_scale`` of a plan being lowered, its tool's frame in the model
        first (the plan's cycles carry it from then on)."""
        self.sensing.use_tool(plan.tool)
        return self.controller.time_scale(plan, q)

    def object_position(self, name: str) -> np.ndarray | None:
        if self.camera is None:
            return self._true_position(name)
        return self._pipeline(name).locate()

    def object_yaw(self, name: str) -> float:
        """A box's yaw about world z [rad] in (-π/2, π/2], for a grasp to turn the hand to it: the
        camera's latest estimate (``CameraPipeline.yaw``; NaN before one, or for a sphere or
        cylinder), or without a camera the scene's true yaw."""
        if self.camera is None:
            w, x, y, z = self.world.state().object_quat[self._index(name)]
            yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
            return yaw - math.pi if yaw > 0.5 * math.pi else yaw + math.pi if yaw <= -0.5 * math.pi else yaw
        return self._pipeline(name).yaw()

    def frame_yaw(self, name: str) -> float:
        """The yaw about world z [rad] of the named object's measured frame (``pose(...) in
        red_box``): a box's ``object_yaw``, 0 while it has none; 0 for a sphere or a cylinder
        (the camera sees no turn of one about its axis)."""
        if self.scenario.scene_objects[self._index(name)].shape != "box":
            return 0.0
        yaw = self.object_yaw(name)
        return 0.0 if math.isnan(yaw) else yaw

    def object_visible(self, name: str) -> bool:
        if self.camera is None:
            return False
        f = self.sensing.object_features.get(self.scenario.object_names[self._index(name)])
        return f is not None and f.valid and f.fully_visible

    def _first_radius(self) -> float:
        """The radius [m] of the scene's first object (what ``\visibility`` keeps in the image)."""
        objects = self.scenario.scene_objects
        return objects[0].radius if objects else self.scenario.ball_radius

    def _radius(self, name: str) -> float:
        """The radius [m] of the sphere about the named object's centre that holds it."""
        return self.scenario.scene_objects[self._index(name)].radius

    def _index(self, name: str) -> int:
        """The index of the object called ``name`` in the scene.  Raises ``LoweringError`` (the
        statement fails) naming the scene's objects for a name it does not have (a program
        compiled for another scene)."""
        names = self.scenario.object_names
        if name in names:
            return names.index(name)
        hint = did_you_mean(name, list(names))
        raise LoweringError(f"the scene has no object '{name}'" + (f"; {hint}" if hint else "")
                            + f" (its objects: {', '.join(names) or 'none'})")

    def _true_position(self, name: str) -> np.ndarray:
        return np.asarray(self.world.state().object_pos[self._index(name)], float)

    def _pipeline(self, name: str) -> CameraPipeline:
        return self.cameras[self.scenario.object_names[self._index(name)]]

    def _object_info(self, name: str) -> ObjectInfo | None:
        """What the run knows of a scene object the gripper may take: its extent across the
        fingers (a sphere's or cylinder's diameter, a box's narrower side), mass and radius; None
        for a name the scene lacks."""
        try:
            o = self.scenario.scene_object(name)
        except KeyError:
            return None
        width = 2 * (min(o.size[0], o.size[1]) if o.shape == "box" else o.size[0])
        across = (0.0 if o.size[0] <= o.size[1] else 0.5 * math.pi) if o.shape == "box" else math.nan
        return ObjectInfo(width, o.mass, o.radius, across)

    def statement_started(self, st: CompiledStatement) -> None:
        self._statement_index += 1
        self._statement_label = f"line {st.span.line} {st.kind}"
        self._seen = st.visibility.of if st.visibility is not None else None
        self.recorder.statement_started(st.walls, self._seen)

    def statement_ended(self, st: CompiledStatement, result: StatementResult) -> None:
        self.recorder.statement_ended(self.controller.joint_box)
        self.results.append(result)

    def _over_time(self) -> str:
        return (f"the run's maximum time was reached ([sim] max_time_s = {self.scenario.max_time_s:g} s of "
                "simulated time); the arm was braked to rest")

    def _locate(self, snap, name: str) -> np.ndarray | None:
        """Where the named object is: from the camera, or the scene's known pose without one."""
        if self.camera is None:
            pos = self._true_position(name)
            self.event("located", f"{name} at ({pos[0]:.3f}, {pos[1]:.3f}, {pos[2]:.3f}) m: the scene's true "
                                  "position (no camera)")
            return pos
        pos = self._pipeline(name).snapshot_now(self.t, snap.frame(self.spec.camera.name))
        if pos is not None:
            self.event("located", f"{name} at ({pos[0]:.3f}, {pos[1]:.3f}, {pos[2]:.3f}) m")
        return pos

    def _visibility_lost(self) -> str:
        """The reason for a visibility loss: which of the arm's links hides the object, when the
        robot's geometry at the measured joints says one does (``robot/sight.py``)."""
        point = self.camera.locate()
        if point is not None:
            if self._sight is None:
                self._sight = LineOfSight(self.spec)
            link = self._sight.blocker(self._ws.q, point, self._first_radius())
            if link is not None:
                return f"visibility lost: the arm's own {link} hides the object"
        return "visibility lost"

    # ------------------------------------------------------------------ one cycle
    def _occluded(self, t: float) -> bool:
        return any(o.start <= t < o.start + o.duration for o in self.scenario.occlusions)

    def _eye_frame(self, name: str) -> FramePart:
        """The eye camera's frame of the world as it is now, examined for the named object: one
        render per state of the world, examined for every object on the render thread
        (``examine_each``), whichever pipeline asks first."""
        key = (self.world.data.time, self.world.data.qpos.tobytes())
        if self._frame is None or self._frame[0] != key:
            examine_all = partial(examine_each, rim_index=self.cam.rim_index, looks=self.scenario.scene_objects)
            self._frame = key, self.world.render_async(self.spec.camera.name, self.cam.width, self.cam.height,
                                                       then=examine_all)
        return FramePart(self._frame[1], name)

    def _held_sphere(self, name: str) -> tuple[np.ndarray, float] | None:
        """The sphere about what the gripper holds, if it is not ``name`` (its estimated centre
        [m] (3,), radius [m]): what may hide ``name`` from the eye camera; None when nothing else
        is held."""
        held = self._held
        if held is None or held == name:
            return None
        pos = self.cameras[held].locate()
        return None if pos is None else (pos, self._radius(held))

    def _follow_hand(self) -> None:
        """Tell the camera pipelines what the gripper took or let go of since the last cycle."""
        held = self.hand.held if self.hand is not None else None
        if held == self._held:
            return
        if self._held in self.cameras:
            self.cameras[self._held].let_go()
        if held in self.cameras:
            self.cameras[held].hold()
        self._held = held

    def _estimates(self) -> np.ndarray:
        """Each scene object's camera estimate [m] (n, 3) (NaN before its first detection, or
        without a camera)."""
        est = np.full((len(self.scenario.object_names), 3), np.nan)
        for i, name in enumerate(self.scenario.object_names):
            pos = self.cameras[name].locate() if name in self.cameras else None
            if pos is not None:
                est[i] = pos
        return est

    def _cycle(self, plan: Plan, adm, run=None) -> Command:
        c0 = time.perf_counter()
        self._plan = plan
        self._follow_hand()
        ws = self._ws
        self.sensing.use_tool(plan.tool)  # (the frame its plan controls)
        self.sensing.carry(plan.constraints)  # (the frames its families read)
        self.recorder.plan_ran(plan.constraints)
        sensed = self.sensing.sense(ws.t, ws.q, ws.qd, ws.tau_applied)
        cmd = self.cycle.step(sensed, plan, adm, run)
        snap = sensed.snapshot
        cycle_us = (time.perf_counter() - c0) * 1e6
        self._last_cmd = cmd
        tool_pos = ws.tcp_pos if plan.tool is None else plan.tool.point(ws.tcp_pos, ws.tcp_rot)[0]
        seen = sensed.object_features.get(self._seen, sensed.features) if self._seen else sensed.features
        self.recorder.record(ws, cmd, seen, sensed.force,
                             cmd.ref_pos[:3] if plan.is_cartesian else snap.frame(plan.frame).pos,
                             self._statement_index, cycle_us, tool_pos, self._estimates(), self._held)
        for hook in self.cycle_hooks:
            hook(self, cmd, {"snapshot": sensed.snapshot_us, **cmd.timings_us})
        self.sensing.commanded(cmd.q_next, cmd.qd_next)
        try:
            self._ws = self.world.step(cmd.q_next, cmd.qd_next, cmd.u, cmd.tau)
            self.recorder.physics_steps(self.world.step_bounds)
        except WorldError as exc:
            self.event("world_error", str(exc))
            self._ws = self.world.state()
            raise
        return cmd

    # ------------------------------------------------------------------ reporting
    def summary(self, result: RunResult) -> dict:
        """The run summary (DESIGN.md keys)."""
        return self.recorder.summary(result, self.t, self._ws.tcp_pos,
                                     [{"t": round(t, 4), "kind": k, "detail": d}
                                      for cam in self.cameras.values() for t, k, d in cam.events],
                                     scenario=self.scenario.source, nominal=self.options.nominal,
                                     robot=str(self.spec.profile_path or self.spec.name))

    def run_program(self, program: CompiledProgram, progress=None) -> RunResult:
        """``run`` plus bookkeeping for the summary; never raises for a failing run."""
        try:
            return self.run(program, progress)
        except WorldError as exc:
            return RunResult(RunStatus.FAILED, f"simulation error: {exc}", self.results)
        except RenderError as exc:
            return RunResult(RunStatus.FAILED, str(exc), self.results)
        except KeyboardInterrupt:
            return RunResult(RunStatus.FAILED, "interrupted", self.results)
        except Exception as exc:  # a defect of ours (or of a library) must not lose the run's data
            self.event("internal_error", traceback.format_exc(limit=6))
            return RunResult(RunStatus.FAILED, f"internal error: {type(exc).__name__}: {exc}", self.results)

    def write(self, result: RunResult, log_path=None, summary_path=None) -> dict:
        """Write log and summary (atomically) and return the summary."""
        summary = self.summary(result)
        self.recorder.write(summary, log_path, summary_path)
        return summary
