"""``MoveC via, target [with modifiers];``: a circular move of the TCP, RAPID's ``MoveC``.

The controlled point (the TCP, or the active tool's point with ``\\tool``) follows the arc of the circle through its start, the via point and the target, from the
start through the via point to the target, at the path speed (``control/path.py``: the
controller plans the progress along the arc, ``Controller._arc_reference``); the orientation
turns from the start's to the target's at a constant rate.  It takes the modifiers a ``MoveTo``
takes (limits, walls, visibility, compliance, ``\\zone``), and every constraint holds as on a
straight move.  Both points are constant poses (a literal, a ``let`` name, an offset of one).
Before motion the compiler refuses a via point that coincides with the target, and three
collinear points where the start is the previous move's constant target; lowering refuses them
from the measured start (``LoweringError``: the statement fails, nothing moves).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from reactive_lang.control.path import COLLINEAR_M, collinear_error
from reactive_lang.lang import ast
from reactive_lang.lang.compiler import Compiler, GoalStatement, Head
from reactive_lang.lang.kinds import statement_node
from reactive_lang.lang.printer import format_target, format_with
from reactive_lang.runtime.runners import MoveRunner


@statement_node("move_c")
@dataclass(frozen=True)
class MoveC:
    """The AST node: the via point, the target and the statement's own modifiers."""

    via: ast.Target
    target: ast.Target
    modifiers: tuple[ast.Modifier, ...]
    span: ast.Span
    #: it takes the modifiers of this kind
    modifiers_as: ClassVar[str] = "MoveTo"

    @classmethod
    def from_tree(cls, items: list, span: ast.Span) -> "MoveC":
        return cls(items[0], items[1], items[2] if len(items) > 2 else (), span)

    def format(self) -> str:
        return f"MoveC {format_target(self.via)}, {format_target(self.target)}{format_with(self.modifiers)};"

    def compile(self, c: Compiler, head: Head) -> "MoveCStatement | None":
        via, target = c.target(self.via), c.target(self.target)
        if via is None or target is None:
            return None
        for spec, node, what in ((via, self.via, "via point"), (target, self.target, "target")):
            if spec.kind != "pose":
                got = "an object" if spec.kind == "object" else f"'{spec.kind}'"
                c.error(f"a MoveC's {what} is a constant pose, got {got}", node.span,
                        "use pose(x, y, z) or a let name; go to an object with MoveTo")
                return None
        via_pos, end = via.pos + via.offset, target.pos + target.offset
        tool = head.settings.tool
        c.check_pose(via_pos, head.settings.walls, self.via.span, head.settings.nominal, tool, via.rot)
        c.check_pose(end, head.settings.walls, self.target.span, head.settings.nominal, tool, target.rot)
        start = c.last_pose if c.last_tool is tool else None  # (the previous target of the same point)
        if start is not None:
            why = collinear_error(start, via_pos, end)
            if why is not None:
                c.error(f"no arc from the previous target ({', '.join(f'{x:g}' for x in start)}) m: {why}", self.span,
                        "three points that span a circle: all apart, the via point off the line from the start "
                        "to the target")
                return None
        elif float(np.linalg.norm(end - via_pos)) < COLLINEAR_M:  # whatever the start, no circle
            c.error(f"no arc: the via point and the target coincide ({1e3 * np.linalg.norm(end - via_pos):.1f} mm "
                    "apart)", self.via.span, "the via point lies between the start and the target, away from both")
            return None
        return MoveCStatement(head.span, head.text, head.modifiers, replace(target, via=via_pos))


@dataclass(frozen=True, eq=False)
class MoveCStatement(GoalStatement):
    """``MoveC via, target``: a circular move of the controlled point (the TCP or the active tool's;
    ``goal.via`` the via point [m] (3,))."""

    kind: ClassVar[str] = "MoveC"
    runner: ClassVar[type] = MoveRunner
