"""``if cond { ... } [else { ... }]`` (and ``else if``): run one block or the other.

The condition is evaluated when the interpreter reaches the statement, on what the controller
measures then.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from reactive_lang.lang import ast
from reactive_lang.lang.compiler import CompiledStatement, Compiler, Head
from reactive_lang.lang.kinds import statement_node
from reactive_lang.lang.printer import format_block, format_condition


@statement_node("if_else")
@dataclass(frozen=True)
class If:
    """The AST node: the condition, the block run when it holds, and the ``else`` part (a block,
    a nested ``If`` for ``else if``, or None)."""

    condition: ast.Cond
    then: tuple
    orelse: "tuple | If | None"
    span: ast.Span
    is_block: ClassVar[bool] = True

    @classmethod
    def from_tree(cls, items: list, span: ast.Span) -> "If":
        return cls(items[0], items[1], items[2] if len(items) > 2 else None, span)

    def format(self) -> str:
        out = f"if {format_condition(self.condition)} " + format_block(self.then)
        if isinstance(self.orelse, If):
            out += " else " + self.orelse.format()
        elif self.orelse is not None:
            out += " else " + format_block(self.orelse)
        return out

    def compile(self, c: Compiler, head: Head) -> "IfStatement | None":
        cond = c.test(self.condition)
        then = c.block(self.then, conditional=True)
        if isinstance(self.orelse, If):
            orelse = c.block((self.orelse,), conditional=True)
        else:
            orelse = c.block(self.orelse or (), conditional=True)
        return None if cond is None else IfStatement(head.span, head.text, (), cond, then, orelse)


@dataclass(frozen=True, eq=False)
class IfStatement(CompiledStatement):
    """``if``: ``then`` when ``condition`` holds, ``orelse`` otherwise."""

    kind: ClassVar[str] = "if"
    condition: object = None
    then: tuple = ()
    orelse: tuple = ()

    def execute(self, it):
        return (yield from it.block(self.then if it.holds(self.condition) else self.orelse))

    def resumed(self, more: bool) -> tuple:
        return ()
