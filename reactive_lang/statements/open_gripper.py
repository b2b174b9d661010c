"""``Open [with \\width=… \\speed=…];``: open the fingers (fully, or to ``\\width``), the arm held
where it is.  Opening lets go of nothing: a held object stays held only by ``Grasp``'s grip, so
``Release`` is the statement that lets it go and retreats."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from reactive_lang.lang import ast
from reactive_lang.lang.compiler import CompiledStatement, Compiler, Head, TargetSpec
from reactive_lang.lang.kinds import statement_node
from reactive_lang.lang.printer import format_with
from reactive_lang.robot.spec import GripperSpec
from reactive_lang.statements.fingers import FingerRunner, check_gripper, check_width, own_speed


@statement_node("gripper_open")
@dataclass(frozen=True)
class Open:
    """The AST node: the statement's own modifiers."""

    modifiers: tuple[ast.Modifier, ...]
    span: ast.Span

    @classmethod
    def from_tree(cls, items: list, span: ast.Span) -> "Open":
        return cls(items[0] if items else (), span)

    def format(self) -> str:
        return f"Open{format_with(self.modifiers)};"

    def compile(self, c: Compiler, head: Head) -> "OpenStatement | None":
        if not check_gripper(c, "Open", self.span) or not check_width(c, head, "Open"):
            return None
        return OpenStatement(head.span, head.text, head.modifiers, own_speed(head, self.span))


@dataclass(frozen=True, eq=False)
class OpenStatement(CompiledStatement):
    """``Open``: the fingers to ``\\width`` (default: fully open) at ``finger_speed`` [m/s]."""

    kind: ClassVar[str] = "Open"
    runner: ClassVar[type] = FingerRunner
    default_timeout_s: ClassVar[float] = 5.0
    #: it fails if the fingers stop short of the opening
    must_reach: ClassVar[bool] = True
    finger_speed: float | None = None

    @property
    def target(self) -> TargetSpec:
        return TargetSpec("hold")

    @property
    def force_n(self) -> float | None:
        return None

    def width_m(self, gripper: GripperSpec) -> float:
        """The opening to go to [m]."""
        w = self.settings.grip_width
        return gripper.max_width if w is None else w
