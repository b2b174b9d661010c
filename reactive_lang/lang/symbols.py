"""The names a program defines and where it uses them, for the language server.

A definition is a statement node whose class is in ``DEFINITIONS`` (``let`` today; a procedure,
``def name(a, b) { … }``, once the AST has one: its node then needs only a ``name`` and a ``span``,
and ``params`` for signature help).  A use is an ``ast.Name`` in a target, or a node whose class is
in ``USES`` (a procedure call) naming it.  The AST is walked generically, so definitions and uses
nested in a procedure's body are found too.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, fields, is_dataclass
from typing import Any, Iterator

from reactive_lang.lang import ast

#: Node class name -> what it defines (an LSP symbol kind's name).
DEFINITIONS = {"Let": "pose", "Def": "procedure", "FrameDef": "frame", "ToolDef": "tool"}
#: Node class names that use a definition by their ``name`` (a procedure call).
USES = ("Call",)


@dataclass(frozen=True)
class Symbol:
    """A definition.

    Attributes:
        name: what it defines.
        kind: ``pose`` (``let``), ``procedure`` (``def``), ``frame`` or ``tool``.
        span: the name where it is defined.
        statement: the whole defining statement.
        params: a procedure's parameter names (``()`` for a pose).
    """

    name: str
    kind: str
    span: ast.Span
    statement: ast.Span
    params: tuple[str, ...] = ()


def walk(node: Any) -> Iterator[Any]:
    """Every AST node under ``node`` (itself included), depth first in source order; the inside of
    modifiers is skipped (their values such as ``links=tcp`` are not uses of names)."""
    stack = [node]
    while stack:
        n = stack.pop()
        if isinstance(n, (tuple, list)):
            stack.extend(reversed(n))
            continue
        if not is_dataclass(n) or isinstance(n, (ast.Span, ast.Modifier)):
            continue
        yield n
        stack.extend(reversed([getattr(n, f.name) for f in fields(n)]))


def name_span(source_lines: list[str], statement: ast.Span, name: str) -> ast.Span:
    """Where ``name`` is first written as a whole word within ``statement`` (the name of a
    ``let``/``def``, the callee of a call); the statement's start if it cannot be found."""
    word = re.compile(rf"(?<![\w-]){re.escape(name)}(?![\w-])")
    for line in range(statement.line, min(statement.end_line, len(source_lines)) + 1):
        text = source_lines[line - 1]
        start = statement.column - 1 if line == statement.line else 0
        m = word.search(text, start)
        if m is not None:
            return ast.Span(statement.file, line, m.start() + 1, line, m.end())
    return statement


def _param_names(node: Any) -> tuple[str, ...]:
    return tuple(p if isinstance(p, str) else p.id for p in getattr(node, "params", ()))


def definitions(program: ast.Program, source_lines: list[str]) -> list[Symbol]:
    """Every definition of the program, in source order."""
    out = []
    for node in walk(program.statements):
        kind = DEFINITIONS.get(type(node).__name__)
        if kind is not None:
            name = node.name if isinstance(node.name, str) else node.name.id  # (a frame's, a tool's: an ast.Name)
            out.append(Symbol(name, kind, name_span(source_lines, node.span, name), node.span,
                              _param_names(node)))
    return out


def uses(program: ast.Program, source_lines: list[str]) -> list[tuple[str, ast.Span]]:
    """Every use of a name (a target's name, a call's callee): (the name, where), in source order."""
    out = []
    for node in walk(program.statements):
        if isinstance(node, ast.Name):
            out.append((node.id, node.span))
        elif type(node).__name__ in USES:
            out.append((node.name, name_span(source_lines, node.span, node.name)))
    return out


def _contains(span: ast.Span, line: int, column: int) -> bool:
    return (span.line, span.column) <= (line, column) <= (span.end_line, span.end_column)


def _before(a: ast.Span, b: ast.Span) -> bool:
    return (a.line, a.column) < (b.line, b.column)


def _end(span: ast.Span) -> ast.Span:
    return ast.Span(span.file, span.end_line, span.end_column, span.end_line, span.end_column)


def resolve(defs: list[Symbol], name: str, at: ast.Span) -> Symbol | None:
    """The definition a use of ``name`` at ``at`` refers to: the last one ended before it (a later
    ``let`` of the same name takes over from there on, as the compiler has it), else the first
    (a procedure may be called before its ``def``); None for a name the program does not define."""
    candidates = [d for d in defs if d.name == name]
    earlier = [d for d in candidates if _before(_end(d.statement), at)]  # (`let a = a + …` uses the earlier a)
    return earlier[-1] if earlier else (candidates[0] if candidates else None)


def symbol_at(program: ast.Program, source_lines: list[str], line: int, column: int) -> Symbol | None:
    """The definition named at 1-based ``line``/``column``: at a definition's name or at a use."""
    defs = definitions(program, source_lines)
    for d in defs:
        if _contains(d.span, line, column):
            return d
    for name, span in uses(program, source_lines):
        if _contains(span, line, column):
            return resolve(defs, name, span)
    return None


def references(program: ast.Program, source_lines: list[str], symbol: Symbol,
               include_definition: bool = True) -> list[ast.Span]:
    """Every use that resolves to ``symbol`` (and its definition first, if asked)."""
    defs = definitions(program, source_lines)
    found = [span for name, span in uses(program, source_lines)
             if name == symbol.name and resolve(defs, name, span) == symbol]
    return ([symbol.span] if include_definition else []) + found
