"""Procedures: ``def name(a, b) { ... }``, calls ``name(x, y);`` and ``return;``.

A call's compiled form holds the procedure's body compiled with its parameters bound to the
call's arguments (poses, quantities with units, objects), so every check before motion applies
to each call.  Calls nest up to ``lang.compiler.MAX_CALL_DEPTH``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from reactive_lang.lang import ast
from reactive_lang.lang.compiler import MAX_CALL_DEPTH, CompiledStatement, Compiler, Head
from reactive_lang.lang.kinds import statement_node
from reactive_lang.lang.printer import format_block, format_target, format_value
from reactive_lang.runtime.flow import Flow


@statement_node("procedure")
@dataclass(frozen=True)
class Def:
    """The AST node of ``def name(params) { body }``."""

    name: ast.Name
    params: tuple[ast.Name, ...]
    body: tuple
    span: ast.Span
    is_block: ClassVar[bool] = True
    #: it defines a procedure (the compiler collects it; it runs nothing itself)
    defines: ClassVar[bool] = True

    @classmethod
    def from_tree(cls, items: list, span: ast.Span) -> "Def":
        return cls(items[0], tuple(items[1:-1]), items[-1], span)

    def format(self) -> str:
        return f"def {self.name.id}({', '.join(p.id for p in self.params)}) " + format_block(self.body)


@statement_node("call")
@dataclass(frozen=True)
class Call:
    """The AST node of ``name(args);``: each argument a target or a quantity."""

    name: ast.Name
    args: tuple
    span: ast.Span
    is_block: ClassVar[bool] = True

    @classmethod
    def from_tree(cls, items: list, span: ast.Span) -> "Call":
        return cls(items[0], tuple(items[1:]), span)

    def format(self) -> str:
        args = (format_value(a) if isinstance(a, ast.Quantity) else format_target(a) for a in self.args)
        return f"{self.name.id}({', '.join(args)});"

    def compile(self, c: Compiler, head: Head) -> "CallStatement | None":
        expanded = c.call(self, head)
        if expanded is None:
            return None
        name, body = expanded
        return CallStatement(head.span, head.text, (), name, body)


@dataclass(frozen=True, eq=False)
class CallStatement(CompiledStatement):
    """A call: ``body`` run in a new frame of the call stack; ``body`` None for a call nested
    deeper than ``MAX_CALL_DEPTH`` (it fails when reached)."""

    kind: ClassVar[str] = "call"
    name: str = ""
    body: tuple | None = ()

    def execute(self, it):
        if self.body is None:
            return it.refuse(self, f"{self.name}(): procedure calls nest deeper than {MAX_CALL_DEPTH}")
        with it.call(self):
            flow = yield from it.block(self.body)
        return None if flow is Flow.RETURN else flow

    def entered(self) -> tuple | None:
        return self.body

    def resumed(self, more: bool) -> tuple:
        return ()


@statement_node("return_stmt")
@dataclass(frozen=True)
class Return:
    """The AST node of ``return;``."""

    span: ast.Span
    is_block: ClassVar[bool] = True

    @classmethod
    def from_tree(cls, items: list, span: ast.Span) -> "Return":
        return cls(span)

    def format(self) -> str:
        return "return;"

    def compile(self, c: Compiler, head: Head) -> "ReturnStatement | None":
        return ReturnStatement(head.span, head.text) if c.flow(self, "procedure") else None


@dataclass(frozen=True, eq=False)
class ReturnStatement(CompiledStatement):
    """``return``: ends the procedure it is in."""

    kind: ClassVar[str] = "return"

    def execute(self, it) -> Flow:
        return Flow.RETURN


@statement_node("break_stmt")
@dataclass(frozen=True)
class Break:
    """The AST node of ``break;``."""

    span: ast.Span
    is_block: ClassVar[bool] = True

    @classmethod
    def from_tree(cls, items: list, span: ast.Span) -> "Break":
        return cls(span)

    def format(self) -> str:
        return "break;"

    def compile(self, c: Compiler, head: Head) -> "BreakStatement | None":
        return BreakStatement(head.span, head.text) if c.flow(self, "loop") else None


@dataclass(frozen=True, eq=False)
class BreakStatement(CompiledStatement):
    """``break``: ends the innermost loop."""

    kind: ClassVar[str] = "break"

    def execute(self, it) -> Flow:
        return Flow.BREAK
