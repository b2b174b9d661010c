"""``repeat N [with \\timeout=t] { ... }``: run a block N times.

A block kind: its node holds the statements of its body, its compiled form runs them with the
interpreter (``execute``), one iteration after the other; ``break`` ends the loop.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from reactive_lang.lang import ast
from reactive_lang.lang.compiler import CompiledStatement, Compiler, Head
from reactive_lang.lang.kinds import statement_node
from reactive_lang.lang.printer import format_block, format_value, format_with
from reactive_lang.runtime.flow import Flow


@statement_node("repeat")
@dataclass(frozen=True)
class Repeat:
    """The AST node: the count, the loop's own modifiers (``\\timeout``) and the body."""

    count: ast.Value
    modifiers: tuple[ast.Modifier, ...]
    body: tuple
    span: ast.Span
    is_block: ClassVar[bool] = True

    @classmethod
    def from_tree(cls, items: list, span: ast.Span) -> "Repeat":
        return cls(items[0], items[1] if len(items) == 3 else (), items[-1], span)

    def format(self) -> str:
        return f"repeat {format_value(self.count)}{format_with(self.modifiers)} " + format_block(self.body)

    def compile(self, c: Compiler, head: Head) -> "RepeatStatement | None":
        n = c.count(self.count)
        body = c.block(self.body, loop=True)
        return None if n is None else RepeatStatement(head.span, head.text, head.modifiers, n, body)


@dataclass(frozen=True, eq=False)
class RepeatStatement(CompiledStatement):
    """``repeat``: ``body`` run ``count`` times."""

    kind: ClassVar[str] = "repeat"
    count: int = 1
    body: tuple = ()

    def execute(self, it):
        with it.loop(self) as frame:
            for i in range(1, self.count + 1):
                frame.iteration, frame.more = i, i < self.count
                flow = yield from it.block(self.body)
                if flow is Flow.BREAK:
                    break
                if flow is not None:
                    return flow
        return None

    def entered(self) -> tuple:
        return self.body

    def resumed(self, more: bool) -> tuple:
        return self.body if more else ()
