"""``Grasp object [with modifiers];``: take a scene object in the fingers.

The statement runs as a ``MoveTo`` does, under the statement's constraints and with its
modifiers (``\\speed``, walls, ``\\compliant-behaviour``, ...), in four phases:

1. approach: the TCP to ``APPROACH_M`` above the object (the pre-grasp; the object located by the
   camera, its estimate followed as for ``MoveTo object``) while the fingers open to the object's
   width plus ``OPEN_MARGIN_M``; for a box the hand turns about the vertical, by the least angle,
   so that the fingers close across its narrower side at its yaw (the camera's estimate,
   ``RunnerEnv.object_yaw``);
2. descend: straight down until the object's centre is the gripper's ``grip_depth`` above the TCP (the pads
   hold it near their middle, their tips clear of the table under a resting 60 mm ball);
3. close: the fingers close with ``\\force`` (default ``hand.DEFAULT_FORCE_N`` per finger) until
   they settle;
4. confirm: from what the gripper measures (``Hand.grip``): the fingers stopped at the object's
   width and push with the force.  Then the object is held (the ``holding`` condition; its mass in
   the controller's model) and the statement completes; else it fails with the reason (a miss).

The grasp is by friction in the physics (no weld): an object that later slips out of the fingers is
a ``drop`` event, and the statement running then fails (``runtime/runners.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from reactive_lang.control.plan import CartesianTarget
from reactive_lang.lang import ast
from reactive_lang.lang.compiler import Compiler, GoalStatement, Head
from reactive_lang.lang.kinds import statement_node
from reactive_lang.lang.printer import format_target, format_with
from reactive_lang.runtime.hand import Settle
from reactive_lang.runtime.runners import MoveRunner, Outcome, StatementStatus, Tick
from reactive_lang.statements.fingers import check_force, check_gripper

#: The pre-grasp: this far above the object [m].
APPROACH_M = 0.10
#: The fingers open to the object's width plus this before the descent [m].
OPEN_MARGIN_M = 0.015


@statement_node("grasp")
@dataclass(frozen=True)
class Grasp:
    """The AST node: the object and the statement's own modifiers."""

    target: ast.Target
    modifiers: tuple[ast.Modifier, ...]
    span: ast.Span

    @classmethod
    def from_tree(cls, items: list, span: ast.Span) -> "Grasp":
        return cls(items[0], items[1] if len(items) > 1 else (), span)

    def format(self) -> str:
        return f"Grasp {format_target(self.target)}{format_with(self.modifiers)};"

    def compile(self, c: Compiler, head: Head) -> "GraspStatement | None":
        if not check_gripper(c, "Grasp", self.span) or not check_force(c, head, "Grasp"):
            return None
        target = c.target(self.target)
        if target is None:
            return None
        if target.kind != "object" or np.any(target.offset != 0) or target.frame_offset is not None:
            c.error("Grasp takes a scene object, e.g. 'Grasp ball;'", self.target.span,
                    "the object's name, without an offset: the grasp finds its own approach")
            return None
        return GraspStatement(head.span, head.text, head.modifiers,
                              replace(target, offset=np.array([0.0, 0.0, APPROACH_M])))


class GraspRunner(MoveRunner):
    """The phases of ``Grasp`` (the module's docstring): the approach and the descent are
    ``MoveRunner``'s moves (arrival, stall, recovery, timeout), then the fingers close and the grip
    is judged."""

    def __init__(self, st, plan, env, t0, tcp_vel, final=False, zone=None):
        super().__init__(st, plan, env, t0, tcp_vel, final, zone)
        self.phase = "approach"
        self._settle = Settle(env.period)
        self._refusal: str | None = None
        hand, name = env.hand, st.goal.object_name
        info = hand.objects(name) if hand is not None else None
        if hand is None:
            self._refusal = "this run has no gripper"
        elif hand.held is not None:
            self._refusal = f"the gripper already holds {hand.held} (Release it first)"
        elif info is None:
            self._refusal = f"the gripper knows nothing of {name}'s size"
        elif info.width > hand.spec.max_width:
            self._refusal = (f"{name} is {1e3 * info.width:.0f} mm wide, the fingers open to "
                             f"{1e3 * hand.spec.max_width:.0f} mm")
        else:
            hand.move(min(info.width + OPEN_MARGIN_M, hand.spec.max_width))
            self._turn_to(info.across + env.object_yaw(name))

    def _turn_to(self, angle: float) -> None:
        """Turn the goal's orientation about world z by the least angle that makes the fingers
        close along the world direction ``angle`` [rad] (a box's narrower side: the fingers' axis,
        the TCP's y axis, is the same turned by π); nothing for NaN (a round object)."""
        if not math.isfinite(angle):
            return
        rot = self.goal.target.rot
        axis = rot[:, 1]
        turn = angle - math.atan2(axis[1], axis[0])
        turn -= math.pi * round(turn / math.pi)  # into [-π/2, π/2]
        c, s = math.cos(turn), math.sin(turn)
        rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        following = self.plan is self.goal
        self.goal = replace(self.goal, target=CartesianTarget(self.goal.target.pos, rz @ rot))
        if following:
            self.plan = self.goal

    def done(self, tick: Tick) -> Outcome | None:
        if self._refusal is not None:
            return Outcome(StatementStatus.FAILED, self._refusal)
        if self.phase in ("approach", "descend"):
            outcome = super().done(tick)
            if outcome is None or outcome.status != StatementStatus.COMPLETED:
                return outcome
            if self.phase == "approach":
                if self._settle(tick.gripper):  # at the pre-grasp with the fingers open
                    self._descend(tick)
                return self._timeout(tick)
            self.phase, self._settle = "close", Settle(self.env.period)
            self.env.hand.move(0.0, self.st.settings.grip_force)
            return None
        if self._settle(tick.gripper):
            # held as the grasp put it: its centre the gripper's grip_depth above the TCP (world z)
            centre = tick.tcp_rot.T @ np.array([0.0, 0.0, self.env.hand.spec.grip_depth])
            why = self.env.hand.grip(self.st.goal.object_name, tick.gripper, centre)
            return Outcome(StatementStatus.COMPLETED) if why is None else Outcome(StatementStatus.FAILED, why)
        return self._timeout(tick)

    def _descend(self, tick: Tick) -> None:
        """From the pre-grasp straight down to the grip (the target less its approach offset, less
        the gripper's ``grip_depth``)."""
        self.offset = np.array([0.0, 0.0, -self.env.hand.spec.grip_depth])
        obj = self.goal.target.pos - self.st.goal.offset + self.offset
        self.goal = self.plan = replace(self.goal, target=CartesianTarget(obj, self.goal.target.rot))
        self._best, self._best_t, self._start_distance = math.inf, tick.t, None
        self.phase = "descend"

    def _timeout(self, tick: Tick) -> Outcome | None:
        if tick.t >= self.t0 + self.st.timeout_s - 1e-9:
            return Outcome(StatementStatus.TIMEOUT, f"the grasp did not finish within {self.st.timeout_s:g} s "
                                                    f"(in its {self.phase} phase)")
        return None


@dataclass(frozen=True, eq=False)
class GraspStatement(GoalStatement):
    """``Grasp object``: its goal is the pre-grasp, the object ``APPROACH_M`` below it."""

    flown_into: ClassVar[bool] = False  # it starts at rest: a zone before it ends at rest
    fingers_to_table: ClassVar[bool] = True  # the fingers reach around an object on the table

    kind: ClassVar[str] = "Grasp"
    runner: ClassVar[type] = GraspRunner
