"""The program interpreter: the one place that runs a compiled program, for every driver.

The simulated ``Session``, the embedded ``rl.Executor`` and the REPL all step one
``Interpreter``: it decides the next statement, lowers it (``lang/lower.py``) and starts its
runner (``runtime/runners.py``), records its end, evaluates conditions against the latest
measurement, and keeps the call stack and the loops' iterations.  It knows nothing of the plant:
a driver runs the control cycle with the ``Drive`` it gets, and shows the interpreter what was
measured (``check(tick)``).

Block statements (``repeat``, ``while``, ``if``, calls) run their children on demand, as lark's
``Interpreter`` visits a tree: each compiled statement's ``execute(it)`` is a generator that
``yield from``s this interpreter's ``block`` (its children) or ``leaf`` (itself, a statement
that moves the arm); a leaf yields the statement up to here, and gets its ``Outcome`` back when
its runner has ended.
"""

from __future__ import annotations

import inspect
from contextlib import contextmanager
from dataclasses import dataclass, replace
from typing import Callable, ClassVar, Iterator, Protocol, Sequence

import numpy as np

from reactive_lang.control.plan import Plan
from reactive_lang.lang.compiler import CompiledStatement, TargetSpec, first_motion
from reactive_lang.lang.errors import LoweringError
from reactive_lang.lang.lower import (LoweringContext, RunSettings, lower, object_frame, place_walls,
                                      without_measured_walls)
from reactive_lang.robot.spec import RobotSpec
from reactive_lang.runtime.flow import Flow
from reactive_lang.runtime.recorder import RunResult, StatementResult, run_outcome
from reactive_lang.runtime.runners import (
    REST_QD, Drive, Outcome, Runner, RunnerEnv, RunStatus, StatementStatus, Tick, goal_point, runner_for,
    statement_event,
)
from reactive_lang.vision.interaction import CameraModel
from reactive_lang.vision.view import robot_camera


@dataclass(frozen=True)
class Setup:
    """What the interpreter needs of the run, the same for every statement.

    Attributes:
        run: what lowering needs of the run (``lang.lower.RunSettings``).
        env: what runners need of the run (events, the camera's estimate, ...).
        deadline: the run ends at this time [s] (braking to rest), None: no limit.
        over_time: the reason a statement gets when the deadline ends it.
    """

    run: RunSettings
    env: RunnerEnv
    deadline: float | None = None
    over_time: str = ""


@dataclass(frozen=True)
class StartPose:
    """The measured state a statement is lowered at.

    Attributes:
        tcp_pos, tcp_rot: the TCP's pose [m] (3,), world_R_tcp (3, 3).
        elbow_pos: the elbow frame's position [m] (3,).
        tcp_vel: the TCP's linear velocity [m/s] (3,).
        locate: where the named object is now [m] (3,), or None if it cannot be found.
        time_scale: a Cartesian plan's time-scaling from the joints now
            (``LoweringContext.time_scale``), or None.
        object_yaw: the yaw of the named object's measured frame now [rad]
            (``LoweringContext.object_yaw``), or None: world-aligned.
    """

    tcp_pos: np.ndarray
    tcp_rot: np.ndarray
    elbow_pos: np.ndarray
    tcp_vel: np.ndarray
    locate: Callable[[str], np.ndarray | None]
    time_scale: Callable[[Plan], float] | None = None
    object_yaw: Callable[[str], float] | None = None


class Plant(Protocol):
    """What a driver (the simulated session, the executor) gives the interpreter."""

    #: the declared constraints the measured plant broke so far (the run is then ``violated``)
    violations: list

    def start_pose(self, st: CompiledStatement) -> StartPose:
        """The measured state now, for lowering ``st``."""

    def object_position(self, name: str) -> np.ndarray | None:
        """Where the named object is believed to be now [m] (3,), None if unknown (conditions)."""

    def object_visible(self, name: str) -> bool:
        """The camera's latest frame saw the whole of the named object (conditions)."""

    def frame_yaw(self, name: str) -> float:
        """The yaw about world z [rad] of the named object's measured frame now (a target given
        in it, ``LoweringContext.object_yaw``)."""

    def statement_started(self, st: CompiledStatement) -> None:
        """A statement starts (the log's ``statement`` index moves on)."""

    def statement_ended(self, st: CompiledStatement, result: StatementResult) -> None:
        """A statement ended (its violations are checked)."""


@dataclass
class Frame:
    """One entry of the call stack: a procedure's call or a loop, with its iteration."""

    st: CompiledStatement
    iteration: int = 0
    deadline: float | None = None  # a loop's \timeout ends at this time [s]
    more: bool = False  # a loop that may run its body again after this iteration

    @property
    def is_call(self) -> bool:
        return self.st.kind == "call"


class _Reading:
    """The latest measurement, as conditions read it (``lang.conditions.Reading``)."""

    def __init__(self, tick: Tick, plant: Plant, hand=None):
        self.tick, self.plant = tick, plant
        self.force_n = float(np.linalg.norm(tick.force))
        #: the gripper holds an object (``runtime/hand.py``; False without a gripper)
        self.holding = hand is not None and hand.held is not None

    def visible(self, name: str) -> bool:
        return self.plant.object_visible(name)

    def position(self, spec: TargetSpec, tool=None) -> np.ndarray | None:
        if spec.kind == "here":
            pos, rot = self.tick.tcp_pos, self.tick.tcp_rot
            if tool is not None:
                pos, rot = tool.point(pos, rot)
            base = pos + rot @ spec.tool_offset
        elif spec.kind == "object":
            base = self.plant.object_position(spec.object_name)
            if base is not None and spec.frame_offset is not None:  # given in its measured frame
                base = base + object_frame(self.plant.frame_yaw(spec.object_name)) @ spec.frame_offset
        else:
            base = spec.pos
        return None if base is None else base + spec.offset


class _HoldRunner(Runner):
    """Ends after one cycle."""

    def done(self, tick: Tick) -> Outcome:
        return Outcome(StatementStatus.COMPLETED)


class _BrakingRunner(Runner):
    """Brakes the arm to rest, then ends the statement with ``outcome``: a statement that cannot
    start after a fly-by hand-over, while the arm still moves (``Interpreter._begin``)."""

    def __init__(self, st, plan, env, t0, tcp_vel, outcome: Outcome):
        super().__init__(st, plan, env, t0, tcp_vel)
        self._ending = outcome

    def done(self, tick: Tick) -> Outcome:  # (never reached: ``_ending`` brakes first)
        return self._ending


@dataclass(frozen=True, eq=False)
class HoldStatement(CompiledStatement):
    """One control cycle at rest where the arm is (a ``while`` iteration that moved nothing):
    not a statement of the program, so not in the summary's ``statements``."""

    kind: ClassVar[str] = "while"
    runner: ClassVar[type] = _HoldRunner

    @property
    def target(self) -> TargetSpec:
        return TargetSpec("hold")


class Interpreter:
    """Runs one compiled program (its top-level statements) for a driver.

    ```python
    it = Interpreter(statements, setup, plant)
    step = it.start(tick)                 # the measured state before the first cycle
    while not isinstance(step, RunResult):
        cmd = control_cycle(step.plan, step.admittance, step.run_state)   # the driver's cycle
        step = it.check(tick_after(cmd))  # what the cycle led to
    ```

    Args:
        statements: the compiled program's top-level statements (``CompiledProgram.statements``).
        setup: the run.
        plant: the driver.

    Attributes:
        results: the executed statements (one ``StatementResult`` each, with its call stack).
        leaves: how many statements have started.
        reached: how many of the top-level statements have been reached.
    """

    def __init__(self, statements: Sequence[CompiledStatement], setup: Setup, plant: Plant):
        self.setup, self.plant = setup, plant
        self.results: list[StatementResult] = []
        self.leaves = 0
        self.stack: list[Frame] = []
        self.tick: Tick | None = None
        self._top = tuple(statements)
        self.reached = 0  # top-level statements reached
        self._blocks: list[list] = []  # per block being run: [its statements, the running one's index]
        self._handover = False  # the last statement ended in its zone: the next one blends on from its motion
        self._last_plan = None  # the plan the last statement ended with (a failed start after a hand-over brakes it)
        self._gen = self.block(self._top)
        self._runner: Runner | None = None
        self._current: CompiledStatement | None = None
        self._t0 = 0.0
        self._failure: tuple[CompiledStatement, Outcome] | None = None
        #: the last motion started was the program's last (``_final``); the end's settle has run
        self._last_final, self._settled = False, False
        #: the runners' environment: their events name the statement's line and the call stack
        self._env = replace(setup.env, event=self._runner_event)

    # ------------------------------------------------------------------ the driver's side
    def start(self, tick: Tick) -> Drive | RunResult:
        """Begin at the measured state ``tick`` (its ``cmd`` may be None): the first cycle's
        ``Drive``, or the run's result when nothing moves."""
        self.tick = tick
        return self._advance(None)

    def check(self, tick: Tick) -> Drive | RunResult:
        """After a cycle: the next cycle's ``Drive``, or the run's result once it has ended.

        The run's deadline (and a loop's ``\\timeout``) brakes the running statement to rest as
        an interrupt does, and ends it with ``timeout``.
        """
        self.tick = tick
        over = self._over(tick.t)
        shown = replace(tick, interrupted=True) if over is not None and not tick.interrupted else tick
        step = self._runner.check(shown)
        if isinstance(step, Drive):
            return step
        if over is not None and step.status == StatementStatus.INTERRUPTED and not tick.interrupted:
            step = Outcome(StatementStatus.TIMEOUT, over)
            self._loop_ended(over)
        self._handover, self._last_plan = step.handover, self._runner.plan
        self._end(step)
        return self._advance(step)

    @property
    def running(self) -> bool:
        """A statement is running (its runner drives the cycles)."""
        return self._runner is not None

    def abort(self, outcome: Outcome, t: float) -> RunResult:
        """End the running statement at time ``t`` [s] with ``outcome`` decided by the driver (the
        executor's safe stop), and the program with it: the run's result."""
        self.tick = replace(self.tick, t=t)
        self._end(outcome)
        self._gen.close()
        return self._result()

    @property
    def call_text(self) -> str:
        """The call stack as text, innermost first: ``visit ← line 9, iteration 2``."""
        parts, line = [], None
        for f in reversed(self.stack):
            if f.is_call:
                parts.append(f"{f.st.name} ← line {f.st.span.line}")
            else:
                parts.append(f"iteration {f.iteration}" + ("" if f.st.span.line == line else f" of line {f.st.span.line}"))
            line = f.st.span.line
        return ", ".join(parts)

    # ------------------------------------------------------------------ the statements' side
    def block(self, body: Sequence[CompiledStatement]) -> Iterator:
        """Run ``body`` in order (a generator); returns the ``Flow`` that ended it, or None."""
        self._blocks.append([body, -1])
        try:
            for i, st in enumerate(body):
                self._blocks[-1][1] = i
                if body is self._top:
                    self.reached += 1
                run = st.execute(self)
                flow = (yield from run) if inspect.isgenerator(run) else run
                if flow is not None:
                    return flow
            return None
        finally:
            self._blocks.pop()

    def leaf(self, st: CompiledStatement) -> Iterator:
        """Run one statement that moves the arm: lowered and started by the interpreter, ended by
        its runner (a generator)."""
        outcome = yield st
        if outcome.status != StatementStatus.COMPLETED:
            return Flow.FAIL
        return Flow.END if st.ends_program else None

    def hold(self, loop: CompiledStatement) -> Iterator:
        """One control cycle at rest (a ``while`` iteration that moved nothing), a generator."""
        outcome = yield HoldStatement(loop.span, loop.text)
        return None if outcome.status == StatementStatus.COMPLETED else Flow.FAIL

    def holds(self, condition) -> bool:
        """``condition`` (``lang.conditions``) on the latest measurement."""
        return bool(condition.evaluate(_Reading(self.tick, self.plant, self.setup.env.hand)))

    @contextmanager
    def loop(self, st: CompiledStatement) -> Iterator[Frame]:
        """A loop's frame on the stack while it runs (its ``\\timeout`` from now)."""
        timeout = st.settings.timeout_s
        frame = Frame(st, 0, None if timeout is None else self.tick.t + timeout)
        self.stack.append(frame)
        try:
            yield frame
        finally:
            self.stack.pop()

    @contextmanager
    def call(self, st: CompiledStatement) -> Iterator[Frame]:
        """A procedure call's frame on the stack while its body runs."""
        frame = Frame(st)
        self.stack.append(frame)
        try:
            yield frame
        finally:
            self.stack.pop()

    def refuse(self, st: CompiledStatement, reason: str) -> Flow:
        """``st`` fails when reached, without moving (a call nested too deep)."""
        self._begin_record(st)
        self._end(Outcome(StatementStatus.FAILED, reason))
        return Flow.FAIL

    # ------------------------------------------------------------------ inside
    def _advance(self, outcome: Outcome | None) -> Drive | RunResult:
        """Resume the program with the last statement's outcome until the next statement has
        started: its first ``Drive``; or the run's result when the program has ended."""
        while True:
            try:
                st = self._gen.send(outcome)
            except StopIteration:
                if self._settle():
                    return self._runner.drive(fresh=True)
                return self._result()
            outcome = self._begin(st)
            if outcome is None:
                # a fly-by goes on from the motion it hands over (the cycle keeps its acceleration)
                return self._runner.drive(fresh=not self._handover)
            self._handover = False
            self._end(outcome)

    def _settle(self) -> bool:
        """At the program's end, when its last motion could not know it was the last (inside a
        ``while``, which may always run again) and the arm still moves: hold where it is until it
        is at rest, as a last statement does (``Runner``'s ``final``), its cycles the last
        statement's; whether that hold has started."""
        if self._settled or self._last_final or self._failure is not None or self._current is None:
            return False
        self._settled = True
        if float(np.linalg.norm(self.tick.qd)) < REST_QD:
            return False
        return self._begin(HoldStatement(self._current.span, self._current.text), final=True) is None

    def _begin_record(self, st: CompiledStatement) -> None:
        self._current, self._t0 = st, self.tick.t
        if not isinstance(st, HoldStatement):
            self.leaves += 1
            self.plant.statement_started(st)

    def _placed(self, st: CompiledStatement) -> tuple[CompiledStatement, str | None]:
        """``st`` with its walls in measured frames placed in the world from the measured state
        now (``lower.place_walls``: the recorder checks the placed walls), and None; or, where an
        object cannot be found, ``st`` without them and the reason (the statement then fails)."""
        if not any(w.base is not None for w in st.walls):
            return st, None
        pose = self.plant.start_pose(st)
        try:
            return place_walls(st, pose.locate, pose.object_yaw), None
        except LoweringError as exc:
            return without_measured_walls(st), str(exc)

    def _begin(self, st: CompiledStatement, final: bool = False) -> Outcome | None:
        """Lower ``st`` at the measured state and start its runner (``final``: it completes at rest
        whether or not it is the program's last, ``_final``): None, or the outcome of a statement
        that cannot start (nothing moves)."""
        st, unplaced = self._placed(st)
        self._begin_record(st)
        if self.tick.interrupted:
            return Outcome(StatementStatus.INTERRUPTED, "interrupted before start")
        over = self._over(self.tick.t)
        if over is not None:
            self._loop_ended(over)
            return Outcome(StatementStatus.TIMEOUT, over)
        run, pose, hand = self.setup.run, self.plant.start_pose(st), self.setup.env.hand
        if run.camera is not None and hand is not None:  # the clear view past the fingers as they are now
            grip = self.tick.gripper
            run = replace(run, camera=robot_camera(run.robot, grip.width if grip is not None else hand.command.width))
        ctx = LoweringContext(run, pose.tcp_pos, pose.tcp_rot, pose.elbow_pos, pose.locate, pose.time_scale,
                              held=hand.held_object if hand is not None else None, object_yaw=pose.object_yaw)
        try:
            if unplaced is not None:
                raise LoweringError(unplaced)
            plan = lower(st, ctx)
        except LoweringError as exc:
            failed = Outcome(StatementStatus.FAILED, str(exc))
            if not self._handover:
                return failed
            # handed over by a fly-by zone, the arm still moves: it is braked to rest first
            self._runner = _BrakingRunner(st, self._last_plan, self._env, self.tick.t, pose.tcp_vel, failed)
            return None
        final = final or self._final(st)
        if not isinstance(st, HoldStatement):
            self._last_final = final
        self._runner = runner_for(st, plan, self._env, self.tick.t, pose.tcp_vel, final,
                                  self._zone(st, plan, pose.tcp_pos))
        return None

    def _end(self, outcome: Outcome) -> None:
        """Record the end of the running statement."""
        st, self._runner = self._current, None
        if outcome.status != StatementStatus.COMPLETED and self._failure is None:
            self._failure = (st, outcome)
        if isinstance(st, HoldStatement):
            return
        call = self.call_text
        res = StatementResult(st.kind, st.text, st.span.line, outcome.status, outcome.reason, self._t0,
                              self.tick.t - self._t0, call)
        self.results.append(res)
        self.plant.statement_ended(st, res)
        self.setup.env.event("statement", statement_event(st, outcome) + (f" [{call}]" if call else ""))

    def _final(self, st: CompiledStatement) -> bool:
        """``st`` is the program's last statement (it completes at rest, ``Runner``): the last of
        every block around it, in no loop that may run again (a ``while`` always may), or ``Stop``."""
        return st.ends_program or (all(i == len(body) - 1 for body, i in self._blocks)
                                   and not any(f.more for f in self.stack))

    def next_motion(self) -> CompiledStatement | None:
        """The move the program runs after the running statement, with nothing between that
        ends a move at rest: the one a fly-by zone hands over to.  Looked for after it in its
        block (into the ``repeat`` s and calls there, ``lang.compiler.first_motion``), then in
        the blocks around it: a ``repeat``'s next iteration, the statements after a call or an
        ``if``.  None where a ``Wait``, a condition (``if``, ``while``), ``Stop``, ``break``,
        ``return`` or the program's end comes first (the move ends at rest, RAPID's ``fine``)."""
        for level in range(len(self._blocks) - 1, -1, -1):
            body, i = self._blocks[level]
            move, through = first_motion(body[i + 1:])
            if not through:
                return move
            if level == 0:
                return None
            outer, j = self._blocks[level - 1]
            owner = outer[j]  # the block statement running this body
            frame = next((f for f in reversed(self.stack) if f.st is owner), None)
            again = owner.resumed(frame is not None and frame.more)
            if again is None:
                return None
            move, through = first_motion(again)
            if not through:
                return move
        return None

    def _zone(self, st: CompiledStatement, plan, start: np.ndarray) -> float | None:
        """The fly-by radius of ``st`` [m] (``\\zone``), or None where it ends at rest: it has no
        zone, or no move follows it (``next_motion``).  A zone larger
        than half the distance from its target to the next move's (known only now: the next
        iteration, after a call), or than half its own path from ``start`` [m] (3,), is reduced
        to that, with a ``zone`` event."""
        r = st.settings.zone
        if r is None:
            return None
        nxt = self.next_motion()
        if nxt is None:
            return None
        end = goal_point(plan, self._env.robot)  # (a joint move's: the TCP in its goal posture)
        own = plan.path.length if plan.path is not None else float(np.linalg.norm(end - start))
        limits = [(0.5 * own, "half its own path")]
        goal = nxt.target
        if goal is not None and goal.kind == "pose":
            limits.append((0.5 * float(np.linalg.norm(goal.pos + goal.offset - end)),
                           f"half the distance to the next target (line {nxt.span.line})"))
        for half, what in limits:
            if half < r:
                self._runner_event("zone", f"line {st.span.line} {st.kind}: \\zone={1e3 * r:g}mm reduced to "
                                           f"{1e3 * half:.1f} mm, {what}")
                r = half
        return r

    def _runner_event(self, kind: str, detail: str) -> None:
        """A runner's event; within a procedure or a loop, with the statement's line and the stack."""
        if self.stack:
            detail += f" [line {self._current.span.line}, {self.call_text}]"
        self.setup.env.event(kind, detail)

    def _over(self, t: float) -> str | None:
        """Why the running statement must end now (the run's deadline, a loop's ``\\timeout``)."""
        s = self.setup
        if s.deadline is not None and t >= s.deadline:
            return s.over_time
        for f in self.stack:
            if f.deadline is not None and t >= f.deadline:
                return (f"the {f.st.kind} loop at line {f.st.span.line} reached its \\timeout="
                        f"{f.st.settings.timeout_s:g}s; the arm was braked to rest")
        return None

    def _loop_ended(self, why: str) -> None:
        """A deadline ends the innermost loop: an event naming it and its iteration."""
        loops = [f for f in self.stack if not f.is_call]
        if loops:
            f = loops[-1]
            self.setup.env.event("loop", f"the {f.st.kind} loop at line {f.st.span.line} ended in iteration "
                                         f"{f.iteration}: {why}")

    def _result(self) -> RunResult:
        """The run's outcome: ``rlang run``'s rule (``recorder.run_outcome``) over the executed
        statements, or the failure of a ``while``'s one-cycle hold (not a statement)."""
        if self._failure is not None and isinstance(self._failure[0], HoldStatement):
            st, o = self._failure
            return RunResult(RunStatus.FAILED, f"line {st.span.line}: {st.kind}: {o.reason}", self.results,
                             self.reached)
        status, reason = run_outcome(self.results, self.plant.violations)
        return RunResult(RunStatus(status), reason, self.results, self.reached)
