"""``MoveTo target [with modifiers];``: a Cartesian move of the TCP, in a straight line."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from reactive_lang.lang import ast
from reactive_lang.lang.compiler import Compiler, GoalStatement, Head
from reactive_lang.lang.kinds import statement_node
from reactive_lang.lang.printer import format_target, format_with
from reactive_lang.runtime.runners import MoveRunner


@statement_node("move_to")
@dataclass(frozen=True)
class MoveTo:
    """The AST node: the target and the statement's own modifiers."""

    target: ast.Target
    modifiers: tuple[ast.Modifier, ...]
    span: ast.Span

    @classmethod
    def from_tree(cls, items: list, span: ast.Span) -> "MoveTo":
        return cls(items[0], items[1] if len(items) > 1 else (), span)

    def format(self) -> str:
        return f"MoveTo {format_target(self.target)}{format_with(self.modifiers)};"

    def compile(self, c: Compiler, head: Head) -> "MoveToStatement | None":
        target = c.target(self.target)
        if target is None:
            return None
        if target.kind == "pose":  # a constant target: reach and its own walls, before motion
            c.check_pose(target.pos + target.offset, head.settings.walls, self.target.span, head.settings.nominal,
                         head.settings.tool, target.rot)
        return MoveToStatement(head.span, head.text, head.modifiers, target)


@dataclass(frozen=True, eq=False)
class MoveToStatement(GoalStatement):
    """``MoveTo target``: a Cartesian move of the TCP."""

    kind: ClassVar[str] = "MoveTo"
    runner: ClassVar[type] = MoveRunner

    @property
    def fingers_to_table(self) -> bool:  # type: ignore[override]
        """A move to an object itself (``MoveTo red_ball``, the paper's ``MoveTo object``) brings
        the TCP to the object's centre, and an object rests on or above the table: the fingers
        reach around it as in a ``Grasp`` and get no table rows (every other link keeps its
        clearance).  A target offset from the object, or in its frame, keeps them all."""
        t = self.goal
        return t is not None and t.kind == "object" and t.frame_offset is None and not t.offset.any()
