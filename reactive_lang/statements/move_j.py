"""``MoveJ [q1, ..., qn] [with modifiers];``: a joint-space move to the given angles."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from reactive_lang.lang import ast
from reactive_lang.lang.compiler import Compiler, GoalStatement, Head
from reactive_lang.lang.kinds import statement_node
from reactive_lang.lang.printer import format_value, format_with
from reactive_lang.runtime.runners import MoveRunner


@statement_node("move_j")
@dataclass(frozen=True)
class MoveJ:
    """The AST node: one angle per joint and the statement's own modifiers."""

    joints: tuple[ast.Value, ...]  # numbers, or names of a procedure's parameters
    modifiers: tuple[ast.Modifier, ...]
    span: ast.Span

    @classmethod
    def from_tree(cls, items: list, span: ast.Span) -> "MoveJ":
        return cls(items[0], items[1] if len(items) > 1 else (), span)

    def format(self) -> str:
        return "MoveJ [" + ", ".join(format_value(j) for j in self.joints) + "]" + format_with(self.modifiers) + ";"

    def compile(self, c: Compiler, head: Head) -> "MoveJStatement | None":
        robot = c.robot
        if len(self.joints) != robot.nq:
            c.error(f"MoveJ takes {robot.nq} joint angles, got {len(self.joints)}", self.span,
                    f"the robot {robot.name} has {robot.nq} joints: {', '.join(robot.joint_names)}")
            return None
        q = [c.quantity(j, "angle", "a joint angle") for j in self.joints]
        if any(v is None for v in q):
            return None
        lim = robot.limits
        bad = [i for i in range(robot.nq) if not lim.q_min[i] <= q[i] <= lim.q_max[i]]
        for i in bad:  # the caret under each angle outside its joint's range
            c.error(f"{robot.joint_names[i]} = {q[i]:.3f} rad is outside its limits "
                    f"[{lim.q_min[i]:.3f}, {lim.q_max[i]:.3f}] rad", self.joints[i].span)
        if bad:
            return None
        return MoveJStatement(head.span, head.text, head.modifiers, c.joint_goal(q, head, self.span))


@dataclass(frozen=True, eq=False)
class MoveJStatement(GoalStatement):
    """``MoveJ [q1, ..., qn]``: a joint-space move."""

    kind: ClassVar[str] = "MoveJ"
    runner: ClassVar[type] = MoveRunner
