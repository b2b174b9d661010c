"""``Home [with modifiers];``: a joint-space move to the robot's home posture.

The home posture is the robot description's (``RobotSpec.home``: a profile's ``home``, the
built-in arms' published ready pose).  The statement takes the modifiers a ``MoveJ`` takes
(``\\joint-speed``, ``\\timeout``, walls, ...) and runs as one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from reactive_lang.lang import ast
from reactive_lang.lang.compiler import Compiler, GoalStatement, Head
from reactive_lang.lang.kinds import statement_node
from reactive_lang.lang.printer import format_with
from reactive_lang.runtime.runners import MoveRunner


@statement_node("home")
@dataclass(frozen=True)
class Home:
    """The AST node: the statement's own modifiers."""

    modifiers: tuple[ast.Modifier, ...]
    span: ast.Span
    #: it takes the modifiers of this kind
    modifiers_as: ClassVar[str] = "MoveJ"

    @classmethod
    def from_tree(cls, items: list, span: ast.Span) -> "Home":
        return cls(items[0] if items else (), span)

    def format(self) -> str:
        return f"Home{format_with(self.modifiers)};"

    def compile(self, c: Compiler, head: Head) -> "HomeStatement":
        return HomeStatement(head.span, head.text, head.modifiers, c.joint_goal(c.robot.home, head, self.span))


@dataclass(frozen=True, eq=False)
class HomeStatement(GoalStatement):
    """``Home``: a joint-space move to the home posture ``goal.q`` [rad] (n,)."""

    kind: ClassVar[str] = "Home"
    runner: ClassVar[type] = MoveRunner
