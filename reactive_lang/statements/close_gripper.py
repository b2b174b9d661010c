"""``Close [with \\width=… \\force=… \\speed=…];``: close the fingers (fully, or to ``\\width``)
pushing with at most ``\\force`` per finger, the arm held where it is; complete once the fingers
have settled, at the opening or against what is between them.  (``Grasp`` is the statement that
takes an object and confirms it holds.)"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from reactive_lang.lang import ast
from reactive_lang.lang.compiler import CompiledStatement, Compiler, Head, TargetSpec
from reactive_lang.lang.kinds import statement_node
from reactive_lang.lang.printer import format_with
from reactive_lang.robot.spec import GripperSpec
from reactive_lang.statements.fingers import FingerRunner, check_force, check_gripper, check_width, own_speed


@statement_node("gripper_close")
@dataclass(frozen=True)
class Close:
    """The AST node: the statement's own modifiers."""

    modifiers: tuple[ast.Modifier, ...]
    span: ast.Span

    @classmethod
    def from_tree(cls, items: list, span: ast.Span) -> "Close":
        return cls(items[0] if items else (), span)

    def format(self) -> str:
        return f"Close{format_with(self.modifiers)};"

    def compile(self, c: Compiler, head: Head) -> "CloseStatement | None":
        if not (check_gripper(c, "Close", self.span) and check_width(c, head, "Close") and check_force(c, head, "Close")):
            return None
        return CloseStatement(head.span, head.text, head.modifiers, own_speed(head, self.span))


@dataclass(frozen=True, eq=False)
class CloseStatement(CompiledStatement):
    """``Close``: the fingers to ``\\width`` (default: closed) with ``\\force`` at ``finger_speed``
    [m/s]."""

    kind: ClassVar[str] = "Close"
    runner: ClassVar[type] = FingerRunner
    default_timeout_s: ClassVar[float] = 5.0
    #: an object between the fingers stops them: that completes the statement
    must_reach: ClassVar[bool] = False
    finger_speed: float | None = None

    @property
    def target(self) -> TargetSpec:
        return TargetSpec("hold")

    @property
    def force_n(self) -> float | None:
        return self.settings.grip_force

    def width_m(self, gripper: GripperSpec) -> float:
        """The opening to go to [m]."""
        w = self.settings.grip_width
        return float(sum(gripper.lower)) if w is None else w
