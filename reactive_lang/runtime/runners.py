"""Statement runners: the policy common to every kind, and the move policy the move kinds share.

Each statement kind (``reactive_lang/statements``) names its runner class; ``Wait`` and ``Stop``
define theirs in their modules, the moves (``MoveTo``, ``MoveJ``, ``Home``) use ``MoveRunner``.

A runner is created when its statement starts, with the statement's plan (by the program
interpreter, ``runtime/program.py``).  After every control cycle it is shown what was measured
(``Tick``) and answers with one value: the ``Drive`` of the next cycle (its plan, admittance and
the constraint families' latches), or the statement's ``Outcome`` once it has ended.  Runners
know nothing of the plant: the simulator's session and the embedded executor drive the same ones.

Common to every kind (``Runner.check``): constraint rows the elastic QP relaxed by more than
``RELAXED_MIN_DU`` are reported once per episode as a ``relaxed`` event naming the rows and the
amounts (a robust set's mere prediction that a constraint cannot be kept, with nothing relaxed, is
only the log's status column); a safe stop on invalid input fails the statement; visibility lost for longer than the
statement allows fails it; an interrupt brakes to rest and ends it; a non-finite state fails it; a
guarded move ends at contact, braked to rest.  Then each kind decides: ``Wait`` when its time is up, ``Stop`` at
rest, a move at its target (``MoveRunner``: with stall detection and one joint-space recovery).
"""

from __future__ import annotations

import math
import sys
from collections import deque
from dataclasses import dataclass, replace
from enum import Enum
from typing import TYPE_CHECKING, Callable, Mapping

import numpy as np

from reactive_lang.control.admittance import Admittance
from reactive_lang.control.constraints import RunState
from reactive_lang.control.constraints.obstacle import PAIR_PREFIX
from reactive_lang.control.constraints.visibility import Visibility
from reactive_lang.control.status import Status
from reactive_lang.control.plan import JOINT_TOLERANCE, POS_TOLERANCE, ROT_TOLERANCE, CartesianTarget, Plan
from reactive_lang.lang.compiler import CompiledStatement
from reactive_lang.lang.lower import brake_plan, hold_plan, joint_plan, object_offset
from reactive_lang.linalg import rotation_angle
from reactive_lang.robot.spec import GripperCommand
from reactive_lang.runtime.hand import GripperReading, Hand

if TYPE_CHECKING:  # what the runners read, not build: the controller's and the model's libraries load at run time
    from reactive_lang.control.controller import Command
    from reactive_lang.robot.model import RobotModel
    from reactive_lang.vision.camera import Features

#: A move that has not come closer to its target for this long, and has (nearly) come to rest, has
#: stalled [s].  Still moving, it has not: after a push carried the arm away it first coasts and
#: turns back, further from the target than before.
STALL_S = 1.0
#: Joint speed below which a move that makes no progress counts as at rest [rad/s].
STALL_QD = 0.05
#: A move that has not come closer for this long has stalled even though it still moves [s].
WANDER_S = 5.0
#: "Closer" means by this much at least (distance + 0.1 m/rad · angle) [m].
PROGRESS_M = 1e-3
#: The joint-space recovery keeps the TCP within the distance from the target at which the move (or
#: the recovery) started: a ``Distance`` row in its plan (``lang.lower.joint_plan``).  As a safety
#: net it is abandoned, braking, should the measured TCP ever be this much farther than that [m]
#: (the row's own robust set allows 1 mm of measurement and 1 mm of modelling error).
RECOVERY_SLACK_M = 2e-3
#: A "relaxed" event is logged again for the same rows only after this long without [s].
UNKEPT_GAP_S = 0.2
#: A relaxation is news only when it changed the command by more than this along a relaxed row's
#: direction (``Relaxation.du``) [rad/s²]: over one 4 ms period, 4e-5 rad/s.
RELAXED_MIN_DU = 1e-2
#: A Cartesian move whose measured TCP leaves the straight line from its start to its target by
#: more than this, with nothing but the joint limits holding it back (no push, no task
#: constraint active), reports a ``path_deviation`` event with the amount [m].
PATH_TOLERANCE_M = 1e-3
#: Rows that are the joints' own limits, not a task constraint (``Command.active`` names).
JOINT_ROWS = ("joint", "torque", "path_progress")
#: Joint speed below which the arm is at rest for Stop and interrupts [rad/s].
REST_QD = 1e-3
#: Joint speed below which a move at its target has arrived [rad/s].
ARRIVED_QD = 0.05
#: An interrupted statement ends after braking for this long even if the arm still moves [s].
BRAKE_S = 2.0
#: ``MoveTo object`` follows the camera's estimate while it is farther than this from the camera (the
#: visibility constraint's default ``near``) [m]; nearer, the blob grows past the fingers' clear view.
REFINE_MIN_DISTANCE_M = 0.12
#: A new estimate moves the target only when it differs by more than this [m].
REFINE_STEP_M = 5e-4


if sys.version_info >= (3, 11):
    from enum import StrEnum
else:  # pragma: no cover - Python 3.10
    class StrEnum(str, Enum):
        __str__ = str.__str__
        __format__ = str.__format__


class RunStatus(StrEnum):
    """How a run ended (the summary's ``status``): every statement completed and nothing declared
    was violated; a statement did not complete; or every statement completed but the measured
    plant broke a declared constraint or a joint limit."""

    RUNNING = "running"
    COMPLETED = "completed"
    FAILED = "failed"
    VIOLATED = "violated"


class StatementStatus(StrEnum):
    """How a statement ended (the summary's ``statements[].status``)."""

    COMPLETED = "completed"
    FAILED = "failed"
    TIMEOUT = "timeout"
    BLOCKED = "blocked"
    INTERRUPTED = "interrupted"


@dataclass(frozen=True)
class Outcome:
    """The end of a statement: its status and, for anything but a plain completion, why."""

    status: StatementStatus
    reason: str = ""
    #: a fly-by move ended in its zone (``MoveRunner``): the next statement goes on from its motion
    handover: bool = False


@dataclass(frozen=True)
class Drive:
    """What a running statement asks of the next control cycle (``Runner.check``).

    Attributes:
        plan: the plan to track.
        admittance: the statement's admittance filter, or None.
        run_state: the constraint families' latches of the statement.
        fresh: the statement has just started (the control cycle restarts from the measured state).
        gripper: what the fingers do (the run's ``Hand.command``), None for a robot without an
            actuated gripper.
    """

    plan: Plan
    admittance: Admittance | None
    run_state: RunState
    fresh: bool = False
    gripper: GripperCommand | None = None


@dataclass(frozen=True)
class Tick:
    """What a runner is shown after each cycle: the measured state the command led to.

    Attributes:
        t: time [s].
        q, qd: measured joint positions [rad] and velocities [rad/s], shape (n,).
        tcp_pos, tcp_rot: the TCP's pose from the measured joints [m] (3,), world_R_tcp (3, 3);
            a runner sees the pose of the frame its plan controls (``controlled``: the active
            tool's, where the statement has one).
        force: the estimated external force at the TCP [N], shape (3,).
        features: the camera's latest features of each scene object by name (None while not
            detected), or None without a camera.
        cmd: the cycle's command.
        interrupted: an interrupt (Ctrl-C, SIGTERM) was requested.
        gripper: the gripper's measured opening and force, None without one (or not measured).
    """

    t: float
    q: np.ndarray
    qd: np.ndarray
    tcp_pos: np.ndarray
    tcp_rot: np.ndarray
    force: np.ndarray
    features: Mapping[str, Features | None] | None
    cmd: Command
    interrupted: bool = False
    gripper: GripperReading | None = None


@dataclass(frozen=True)
class RunnerEnv:
    """What runners need of the run besides the tick.

    Attributes:
        robot: the controller's model (inverse kinematics for the recovery, the robot description).
        period: control period [s].
        start_posture: the run's start posture [rad] (n,): the recovery's IK seed.
        event: records an event (kind, detail).
        camera: the run has a camera (visibility can be lost).
        visibility_lost: the reason for a visibility loss at the present state.
        estimate: the camera's latest full detection of the named object: (world position [m]
            (3,), distance from the camera [m], capture time [s]), or None (no camera, none yet).
        variant: the run's robust set (``tightened`` or ``paper``), for the rows a runner adds.
        hand: the run's gripper (``runtime/hand.py``), None for a robot without an actuated one.
        object_yaw: a box's yaw about world z [rad] as the run knows it (the camera's estimate), NaN
            when unknown or for a round object.
    """

    robot: RobotModel
    period: float
    start_posture: np.ndarray
    event: Callable[[str, str], None]
    camera: bool
    visibility_lost: Callable[[], str]
    estimate: Callable[[str], tuple[np.ndarray, float, float] | None] = lambda name: None
    variant: str = "tightened"
    hand: Hand | None = None
    object_yaw: Callable[[str], float] = lambda name: math.nan


def statement_event(st: CompiledStatement, outcome: Outcome) -> str:
    """The ``statement`` event's detail: ``line 3 MoveTo: blocked (why)``."""
    return f"line {st.span.line} {st.kind}: {outcome.status}" + (f" ({outcome.reason})" if outcome.reason else "")


def controlled(tick: Tick, plan: Plan) -> Tick:
    """``tick`` with the pose of the frame ``plan`` controls in place of the TCP's (itself when the
    plan has no tool): a runner compares that pose with the plan's target."""
    if plan.tool is None:
        return tick
    pos, rot = plan.tool.point(tick.tcp_pos, tick.tcp_rot)
    return replace(tick, tcp_pos=pos, tcp_rot=rot)


def goal_point(plan: Plan, robot: RobotModel) -> np.ndarray:
    """Where the plan's controlled point (the TCP, or its tool's point) ends [m] (3,): a
    Cartesian target's position, or, at a joint goal, that point in the goal posture (forward
    kinematics of ``robot``): what a fly-by zone is measured from."""
    if plan.is_cartesian:
        return plan.target.pos
    pos, rot = robot.frame_pose(plan.target.q, robot.spec.tcp)
    return plan.controlled(pos, rot)[0]


def target_error(plan: Plan, tick: Tick) -> tuple[bool, float]:
    """(reached, distance) of the measured state to ``plan``'s target; the distance is
    position + 0.1 m/rad · angle [m] for a Cartesian target, the largest joint error [rad] else."""
    if plan.is_cartesian:
        e = tick.tcp_pos - plan.target.pos
        d = math.sqrt(e @ e)
        rot = rotation_angle(tick.tcp_rot, plan.target.rot)
        return d <= POS_TOLERANCE and rot <= ROT_TOLERANCE, d + 0.1 * rot
    d = float(np.max(np.abs(tick.q - plan.target.q)))
    return d <= JOINT_TOLERANCE, d


def distance_text(plan: Plan, tick: Tick) -> str:
    """How far the measured state is from ``plan``'s target, in words."""
    if plan.is_cartesian:
        e = tick.tcp_pos - plan.target.pos
        angle = math.degrees(rotation_angle(tick.tcp_rot, plan.target.rot))
        return f"{1e3 * math.sqrt(e @ e):.1f} mm and {angle:.1f}° from the target"
    return f"{float(np.linalg.norm(tick.q - plan.target.q)):.3f} rad from the target"


def _row_unit(row: str) -> str:
    """The unit of a constraint row's value (``Relaxation.slack``), from its name."""
    if row.startswith(("visibility", "sight")):
        return "px/s²" if row.startswith("visibility") else "m/s²"
    if "_vel_" in row:  # (``tcp_vel_x``, a tool's ``tool:probe_vel_rx``)
        return "rad/s" if row.rpartition("_vel_")[2].startswith("r") else "m/s"
    if "_acc_" in row:
        return "rad/s²" if row.rpartition("_acc_")[2].startswith("r") else "m/s²"
    if row.startswith(("wall", "distance")):
        return "m/s²"
    return "(row units)"


class Runner:
    """Runs one statement (the policy common to every kind; subclasses add their completion).

    Args:
        st: the compiled statement.
        plan: its plan, lowered at the statement's start.
        env: the run.
        t0: start time [s].
        tcp_vel: the TCP's linear velocity at the start [m/s] (3,): the admittance's initial state.
        final: the program's last statement: it completes only with the arm at rest (joint
            speed below ``REST_QD``), so the program ends at rest (docs/language.md).
        zone: the fly-by radius [m]: a move hands over to the next one once its TCP is this near
            its target (``MoveRunner``); None: it ends at rest.
    """

    def __init__(self, st: CompiledStatement, plan: Plan, env: RunnerEnv, t0: float, tcp_vel: np.ndarray,
                 final: bool = False, zone: float | None = None):
        self.st, self.env, self.t0 = st, env, t0
        self.final = final
        self.zone = zone
        self.plan = plan
        self.goal = plan
        self.admittance = self._admittance(plan, tcp_vel)
        #: the constraint families' latches for this statement (passed to every cycle)
        self.run_state = RunState()
        self._vis = next((c for c in plan.constraints if isinstance(c, Visibility)), None)
        self._lost_for = 0.0
        self._stop_t: float | None = None  # when braking began
        self._ending: Outcome | None = None  # the outcome once braked to rest (interrupt, timeout)
        self._settle_t: float | None = None  # when the final statement first completed, still moving
        self._unkept_t, self._unkept = -math.inf, frozenset()

    def _admittance(self, plan: Plan, tcp_vel: np.ndarray) -> Admittance | None:
        """The statement's admittance filter: a compliant Cartesian plan's (a joint-space move,
        e.g. after ``always \\compliant-behaviour``, has none: the controller drops it)."""
        if plan.compliance is None or not plan.is_cartesian:
            return None
        return Admittance(plan.compliance, self.env.period, tcp_vel, plan.limits.v_max[:3])

    def check(self, tick: Tick) -> "Drive | Outcome":
        """After a cycle: what the next cycle runs (``Drive``), or the statement's outcome."""
        outcome = self._check(controlled(tick, self.goal))
        return self.drive() if outcome is None else outcome

    def drive(self, fresh: bool = False) -> "Drive":
        """What the next cycle runs: the plan, the admittance and the latches as they are now."""
        hand = self.env.hand
        return Drive(self.plan, self.admittance, self.run_state, fresh, hand.command if hand is not None else None)

    def _check(self, tick: Tick) -> Outcome | None:
        """The policy common to every kind, then the kind's ``done``: the outcome, or None."""
        cmd = tick.cmd
        relaxed = [r for r in cmd.relaxed if r.du > RELAXED_MIN_DU]
        if relaxed:
            # which rows the conflict relaxed, and by how much: once per episode (relaxations no
            # more than 0.2 s apart), each row once, not once per cycle
            if tick.t - self._unkept_t > UNKEPT_GAP_S:
                self._unkept = frozenset()  # a new episode
            new = sorted(r for r in relaxed if r.row not in self._unkept)
            if new:
                self.env.event("relaxed", "constraints in conflict: relaxed " + ", ".join(
                    f"{r.row} by {r.slack:.3g} {_row_unit(r.row)}" for r in new))
                self._unkept = self._unkept | {r.row for r in new}
            self._unkept_t = tick.t
        if cmd.status >= Status.SAFE_STOP:
            self.env.event("safe_stop", cmd.reason)
            if cmd.status == Status.INVALID_INPUT:
                return Outcome(StatementStatus.FAILED, cmd.reason)
        if self._vis is not None and self.env.camera:
            f = tick.features.get(self._vis.of) if tick.features else None
            seen = f is not None and f.fully_visible
            released = self.run_state.is_released(self._vis.name)
            self._lost_for = 0.0 if (seen or released) else self._lost_for + self.env.period
            if self._lost_for > self.st.visibility.lost_s:
                return Outcome(StatementStatus.FAILED, self.env.visibility_lost())
        if tick.interrupted and self._ending is None:
            self._ending = Outcome(StatementStatus.INTERRUPTED, "interrupted: arm brought to rest")
        if self._ending is not None:
            return self._brake(tick)
        if not np.all(np.isfinite(tick.q)):
            return Outcome(StatementStatus.FAILED, "non-finite robot state")
        hand = self.env.hand
        dropped = hand.slipped(tick.gripper) if hand is not None else None
        if dropped is not None:  # the held object slipped out: the statement cannot go on
            self.env.event("drop", dropped)
            hand.let_go()
            return Outcome(StatementStatus.FAILED, dropped)
        limit = self.st.until_force_n
        if limit is not None and float(np.linalg.norm(tick.force)) > limit:
            f = float(np.linalg.norm(tick.force))
            self.env.event("contact", f"estimated force {f:.1f} N")
            # a guarded move stops on contact (RAPID SearchL's stop): braked to rest, then completed
            self._ending = Outcome(StatementStatus.COMPLETED, f"contact: {f:.1f} N")
            return self._brake(tick)
        outcome = self.done(tick)
        moving = float(np.linalg.norm(tick.qd)) >= REST_QD
        if outcome is not None and outcome.status == StatementStatus.TIMEOUT and moving:
            self._ending = outcome  # a timeout ends the statement with the arm braked to rest
            return self._brake(tick)
        if outcome is not None and outcome.status == StatementStatus.COMPLETED and self.final and moving:
            # the program's last statement goes on holding its goal until the arm is at rest (for
            # BRAKE_S at most)
            if self._settle_t is None:
                self._settle_t = tick.t
            if tick.t - self._settle_t <= BRAKE_S:
                return None
        return outcome

    def _brake(self, tick: Tick) -> Outcome | None:
        """Brake to rest where the stop ends (never back to where it was asked for), compliant if
        the statement is, then end with ``_ending``; after ``BRAKE_S`` it ends even if the arm
        still moves."""
        if self._stop_t is None:
            self._stop_t = tick.t
            spec, frame = self.env.robot.spec, self.goal.frame
            twist = self.env.robot.snapshot(tick.q, tick.qd, (frame,)).frame(frame).jac @ tick.qd
            self.plan = brake_plan(self.plan, tick.tcp_pos, tick.tcp_rot, twist, tick.q, tick.qd, tick.cmd.task_acc,
                                   (spec.limits.q_min, spec.limits.q_max))
            # (the admittance stays: a compliant statement yields to a push while it stops)
        if float(np.linalg.norm(tick.qd)) < REST_QD or tick.t - self._stop_t > BRAKE_S:
            return self._ending
        return None

    def done(self, tick: Tick) -> Outcome | None:
        """The kind's own completion policy."""
        raise NotImplementedError


class MoveRunner(Runner):
    """Moves (``MoveTo``, ``MoveJ``, ``Home``): complete at the target, at rest.

    A move that makes no progress (``PROGRESS_M`` within ``STALL_S`` at rest, or ``WANDER_S``
    moving) is blocked, naming the constraints that were active.  RECOVERY: a Cartesian move
    stalled against a joint limit (a push flipped the wrist, the elbow stretched) cannot unwind by
    itself: the controller is local.  The target's inverse kinematics seeded at the run's start
    posture gives a configuration in the usual posture family; a joint-space move there (same
    constraints) and the Cartesian move again finish the statement.  Tried once per statement.
    """

    def __init__(self, st, plan, env, t0, tcp_vel, final=False, zone=None):
        super().__init__(st, plan, env, t0, tcp_vel, final, zone)
        self._best, self._best_t = math.inf, t0
        self._recent: deque = deque(maxlen=int(STALL_S / env.period))  # active sets, last second
        self._recovering = self._recovered = False
        self._start_distance: float | None = None  # TCP to target at the statement's start [m]
        self._center: np.ndarray | None = None  # the target the recovery keeps the TCP near [m] (3,)
        self._abandoned: str | None = None  # the recovery was abandoned: braking, then blocked
        self._refined_t = -math.inf  # capture time of the estimate the object target last followed
        # the straight line the move keeps: whether it is followed (not for a target that follows
        # the camera, nor once a push, a task constraint or the recovery has deflected it), its
        # start [m] (3,) (the first tick's TCP) and the farthest the TCP was across it [m]
        self._line_start: np.ndarray | None = None
        self._line_kept = plan.is_cartesian and st.target.kind != "object"
        self._line_deviation = 0.0
        self._zone_point: np.ndarray | None = None  # where the zone is measured from (``goal_point``) [m] (3,)
        #: what the target is offset from the object it follows [m] (3,) (``MoveTo object``)
        self.offset = object_offset(st.target, plan.target.rot) if st.target.kind == "object" else st.target.offset

    def done(self, tick: Tick) -> Outcome | None:
        outcome = self._done(tick)
        if outcome is not None and self._line_kept:
            self._line_kept = False  # reported once (a final statement may complete on several cycles)
            if self._line_deviation > PATH_TOLERANCE_M:
                path = "straight line" if self.goal.path is None else "arc"
                self.env.event("path_deviation", f"line {self.st.span.line} {self.st.kind}: the TCP left its "
                               f"{path} by {1e3 * self._line_deviation:.1f} mm (the joint limits held it back)")
        return outcome

    def _follow_line(self, tick: Tick) -> None:
        """The TCP's largest distance across the straight line from its start to the target (a
        ``MoveC``'s: from its arc), while only the joint limits act on the move (a push, a task
        constraint or the recovery end it)."""
        deflected = (self.plan is not self.goal or float(np.linalg.norm(tick.force)) > 0.0
                     or any(not a.startswith(JOINT_ROWS) for a in tick.cmd.active))
        if deflected:
            self._line_kept = False
            return
        if self.goal.path is not None:
            self._line_deviation = max(self._line_deviation, self.goal.path.distance(tick.tcp_pos))
            return
        if self._line_start is None:
            self._line_start = tick.tcp_pos.copy()
            return
        d = self.goal.target.pos - self._line_start
        length = float(np.linalg.norm(d))
        if length == 0.0:
            return
        rel = tick.tcp_pos - self._line_start
        off = rel - (float(rel @ d) / (length * length)) * d  # across the line
        self._line_deviation = max(self._line_deviation, float(np.linalg.norm(off)))

    def _done(self, tick: Tick) -> Outcome | None:
        self._recent.append(tick.cmd.active)
        if self.st.target.kind == "object":
            self._refine()
        if self._line_kept:
            self._follow_line(tick)
        speed = float(np.linalg.norm(tick.qd))
        if self.goal.is_cartesian and self._start_distance is None:
            self._start_distance = float(np.linalg.norm(tick.tcp_pos - self.goal.target.pos))
        if self._recovering:
            # from the target as it was when the recovery started (MoveTo object's estimate may
            # move the target meanwhile: that is not the recovery taking the TCP away)
            to_goal = float(np.linalg.norm(tick.tcp_pos - self._center))
            if to_goal > self._start_distance + RECOVERY_SLACK_M:
                # the joint-space recovery must never take the TCP farther from the target than it started
                self._abandoned = (f"the joint-space recovery was abandoned {1e3 * to_goal:.1f} mm from the target "
                                   f"(it started {1e3 * self._start_distance:.1f} mm away)")
                self.plan, self._recovering = hold_plan(self.goal, tick.tcp_pos, tick.tcp_rot), False
        if self._abandoned is not None:
            if speed < ARRIVED_QD:
                return Outcome(StatementStatus.BLOCKED, f"target not reachable under the joint limits: "
                                                        f"{self._abandoned}")
            return None
        if self.zone is not None and self.plan is self.goal:
            path = self.goal.path  # an arc's: along it (its start may lie near its target)
            if path is None:  # (a joint move's: from the point's place in the goal posture)
                if self._zone_point is None:
                    self._zone_point = goal_point(self.goal, self.env.robot)
                d = float(np.linalg.norm(tick.tcp_pos - self._zone_point))
            else:
                d = path.remaining(tick.tcp_pos)
            if d <= self.zone:  # fly by: the next move takes over from here
                return Outcome(StatementStatus.COMPLETED, f"zone: handed over {1e3 * d:.1f} mm from the target",
                               handover=True)
        reached, err = target_error(self.plan, tick)
        if self.plan is self.goal and self.goal.path is not None:
            err = self.goal.path.remaining(tick.tcp_pos)  # progress along the arc
        if reached and speed < ARRIVED_QD:
            if not self._recovering:
                if self.st.until_force_n is not None:  # a guarded move that touched nothing (RAPID SearchL)
                    return Outcome(StatementStatus.FAILED, f"no contact: the target was reached without a force "
                                                           f"above {self.st.until_force_n:g} N")
                return Outcome(StatementStatus.COMPLETED)
            # at the recovery posture: the Cartesian move again, from rest
            self.plan, self._recovering = self.goal, False
            self.admittance = self._admittance(self.goal, np.zeros(3))
            self._best, self._best_t = math.inf, tick.t
            return None
        if err < self._best - PROGRESS_M or (self.admittance is not None and np.linalg.norm(tick.force) > 0):
            self._best, self._best_t = err, tick.t  # progress, or yielding to a push
        elif (tick.t - self._best_t > STALL_S and speed < STALL_QD) or tick.t - self._best_t > WANDER_S:
            return self._stalled(tick, err)
        if tick.t >= self.t0 + self.st.timeout_s - 1e-9:
            during = "during the joint-space recovery, " if self._recovering else ""
            return Outcome(StatementStatus.TIMEOUT,
                           f"not reached after {self.st.timeout_s:g} s ({during}{distance_text(self.goal, tick)})")
        return None

    def _refine(self) -> None:
        """``MoveTo object``: the target follows the camera's estimate as the camera approaches
        (nearer estimates are better: the bias of a blob near the image border shrinks), until the
        object is nearer than ``REFINE_MIN_DISTANCE_M``."""
        est = self.env.estimate(self.st.target.object_name)
        if est is None or est[2] <= self._refined_t or est[1] < REFINE_MIN_DISTANCE_M:
            return
        self._refined_t = est[2]
        target = est[0] + self.offset
        if np.linalg.norm(target - self.goal.target.pos) <= REFINE_STEP_M:
            return
        following = self.plan is self.goal
        self.goal = replace(self.goal, target=CartesianTarget(target, self.goal.target.rot))
        if following:
            self.plan = self.goal

    def _stalled(self, tick: Tick, err: float) -> Outcome | None:
        names = sorted({a for act in self._recent for a in act})
        joints = [a for a in names if a.startswith("joint")]
        if not self._recovered and self.goal.is_cartesian and joints:
            self._recovered = True
            # the recovery may not take the TCP farther from the target than the move, or the
            # recovery itself, started (a push may have carried it beyond the first)
            self._start_distance = max(self._start_distance, float(np.linalg.norm(tick.tcp_pos - self.goal.target.pos)))
            posture = self._recovery_posture()
            if posture is not None:
                self._center = self.goal.target.pos.copy()
                self.env.event("recovery", "stalled at a joint limit (" + ", ".join(joints) + "): joint-space "
                               "move to an inverse-kinematics solution of the target from the start posture, "
                               f"the TCP kept within {1e3 * self._start_distance:.1f} mm of the target "
                               f"({self._center[0]:.4f}, {self._center[1]:.4f}, {self._center[2]:.4f}) m")
                self.plan = joint_plan(self.goal, posture, self.env.robot.spec, within=self._start_distance,
                                       period=self.env.period, variant=self.env.variant)
                self._recovering, self.admittance = True, None
                self._best, self._best_t = math.inf, tick.t
                self._recent.clear()
                return None
        if not names:
            # nothing held the arm back (e.g. it was pushed and is still coming back): not blocked;
            # the move goes on, and its timeout says how far it got
            self._best, self._best_t = err, tick.t
            return None
        task = [a for a in names if not a.startswith(JOINT_ROWS)]
        why = ", ".join(task or names)
        held = sorted({a.split("/", 1)[0][len(PAIR_PREFIX):] for a in task if a.startswith(PAIR_PREFIX)})
        if held:  # the obstacle rows held the move back: which obstacles (the table among them)
            self.env.event("obstacle", f"line {self.st.span.line} {self.st.kind}: blocked by "
                           + ", ".join(held) + f" ({distance_text(self.goal, tick)})")
        if self._recovering:
            return Outcome(StatementStatus.BLOCKED, f"target not reachable under the constraints: the joint-space "
                           f"recovery stalled too, {err:.3f} rad from its posture (active: {why})")
        return Outcome(StatementStatus.BLOCKED, f"target not reachable under the constraints: stopped "
                       f"{distance_text(self.goal, tick)} (active: {why})")


    def _recovery_posture(self) -> np.ndarray | None:
        """The target's IK posture from the start posture (None, with an event, if there is none
        within the joint limits)."""
        g = self.goal.target
        posture = self.env.robot.inverse_kinematics(g.pos, g.rot, self.env.start_posture, frame=self.goal.frame)
        if posture is None:
            self.env.event("recovery", "no joint-space recovery: the target has no inverse-kinematics solution "
                                       "within the joint limits from the start posture")
        return posture


def runner_for(st: CompiledStatement, plan: Plan, env: RunnerEnv, t0: float, tcp_vel: np.ndarray,
               final: bool = False, zone: float | None = None) -> Runner:
    """The runner of ``st``'s kind (its class's ``runner``); ``final``: the program's last
    statement, ``zone``: its fly-by radius [m] (``Runner``)."""
    return type(st).runner(st, plan, env, t0, tcp_vel, final, zone)
