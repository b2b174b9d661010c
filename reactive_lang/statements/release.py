"""``Release [with modifiers];``: let go of the held object and retreat clear of it.

The arm holds its pose while the fingers open (fully, or as far as they go within ``STUCK_S``),
then the TCP moves ``RETREAT_M`` straight
up, as a ``MoveTo`` under the statement's constraints and modifiers.  The object is let go when the
statement starts: its mass leaves the controller's model, ``holding`` is false, and the opening is
no drop.  Without anything held it opens and retreats all the same.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from reactive_lang.lang import ast
from reactive_lang.lang.compiler import Compiler, GoalStatement, Head, TargetSpec
from reactive_lang.lang.kinds import statement_node
from reactive_lang.lang.lower import hold_plan
from reactive_lang.lang.printer import format_with
from reactive_lang.runtime.hand import Settle
from reactive_lang.runtime.runners import MoveRunner, Outcome, StatementStatus, Tick
from reactive_lang.statements.fingers import WIDTH_TOLERANCE_M, check_gripper

#: The retreat after opening: this far straight up [m] (the fingers' pads, 54 mm long, clear a
#: 60 mm ball gripped at its centre).
RETREAT_M = 0.08
#: Fingers that stopped short of fully open (something in the way) retreat after this long [s].
STUCK_S = 1.0


@statement_node("release")
@dataclass(frozen=True)
class Release:
    """The AST node: the statement's own modifiers."""

    modifiers: tuple[ast.Modifier, ...]
    span: ast.Span

    @classmethod
    def from_tree(cls, items: list, span: ast.Span) -> "Release":
        return cls(items[0] if items else (), span)

    def format(self) -> str:
        return f"Release{format_with(self.modifiers)};"

    def compile(self, c: Compiler, head: Head) -> "ReleaseStatement | None":
        if not check_gripper(c, "Release", self.span):
            return None
        return ReleaseStatement(head.span, head.text, head.modifiers,
                                TargetSpec("here", offset=np.array([0.0, 0.0, RETREAT_M])))


class ReleaseRunner(MoveRunner):
    """Holds the pose while the fingers open, then retreats as a move (``MoveRunner``)."""

    def __init__(self, st, plan, env, t0, tcp_vel, final=False, zone=None):
        super().__init__(st, plan, env, t0, tcp_vel, final, zone)
        self._opening = env.hand is not None
        if self._opening:
            env.hand.let_go()
            env.hand.move(env.hand.spec.max_width)
            self.plan = hold_plan(plan, plan.target.pos - st.goal.offset, plan.target.rot)
        self._settle = Settle(env.period)

    def done(self, tick: Tick) -> Outcome | None:
        if self.env.hand is None:
            return Outcome(StatementStatus.FAILED, "Release: this run has no gripper")
        if self._opening:
            reading, goal = tick.gripper, self.env.hand.command.width
            opened = reading is None or reading.width >= goal - WIDTH_TOLERANCE_M
            if self._settle(reading) and (opened or tick.t - self.t0 >= STUCK_S):
                self._opening, self.plan = False, self.goal
                self._best, self._best_t = math.inf, tick.t
            elif tick.t >= self.t0 + self.st.timeout_s - 1e-9:
                return Outcome(StatementStatus.TIMEOUT, f"the fingers did not open within {self.st.timeout_s:g} s")
            return None
        return super().done(tick)


@dataclass(frozen=True, eq=False)
class ReleaseStatement(GoalStatement):
    """``Release``: its goal is the retreat, ``RETREAT_M`` above the TCP's pose at the start."""

    flown_into: ClassVar[bool] = False  # it starts at rest: a zone before it ends at rest
    fingers_to_table: ClassVar[bool] = True  # the fingers reach around an object on the table

    kind: ClassVar[str] = "Release"
    runner: ClassVar[type] = ReleaseRunner
