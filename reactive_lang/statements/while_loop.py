"""``while cond [with \\timeout=t] { ... }``: run a block while a condition holds.

The condition is evaluated before each iteration, on what the controller measures then.  A loop
runs at most until the run's maximum time (``[sim] max_time_s``, the executor's time budget) or
its own ``\\timeout``: then its statement brakes to rest and the run fails, an event naming the
loop.  An iteration that moves nothing holds the arm for one control cycle, so that the
condition is evaluated on a new measurement.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from reactive_lang.lang import ast
from reactive_lang.lang.compiler import CompiledStatement, Compiler, Head
from reactive_lang.lang.kinds import statement_node
from reactive_lang.lang.printer import format_block, format_condition, format_with
from reactive_lang.runtime.flow import Flow


@statement_node("while_loop")
@dataclass(frozen=True)
class While:
    """The AST node: the condition, the loop's own modifiers (``\\timeout``) and the body."""

    condition: ast.Cond
    modifiers: tuple[ast.Modifier, ...]
    body: tuple
    span: ast.Span
    is_block: ClassVar[bool] = True

    @classmethod
    def from_tree(cls, items: list, span: ast.Span) -> "While":
        return cls(items[0], items[1] if len(items) == 3 else (), items[-1], span)

    def format(self) -> str:
        return f"while {format_condition(self.condition)}{format_with(self.modifiers)} " + format_block(self.body)

    def compile(self, c: Compiler, head: Head) -> "WhileStatement | None":
        cond = c.test(self.condition)
        body = c.block(self.body, loop=True, conditional=True)
        return None if cond is None else WhileStatement(head.span, head.text, head.modifiers, cond, body)


@dataclass(frozen=True, eq=False)
class WhileStatement(CompiledStatement):
    """``while``: ``body`` run while ``condition`` holds."""

    kind: ClassVar[str] = "while"
    condition: object = None
    body: tuple = ()

    def execute(self, it):
        with it.loop(self) as frame:
            frame.more = True  # (its condition decides only after the iteration)
            while it.holds(self.condition):
                frame.iteration += 1
                ran = it.leaves
                flow = yield from it.block(self.body)
                if flow is Flow.BREAK:
                    break
                if flow is not None:
                    return flow
                if it.leaves == ran:  # nothing moved: one cycle at rest before measuring again
                    flow = yield from it.hold(self)
                    if flow is not None:
                        return flow
        return None
