"""Parsing as the user types: ``parse_collecting`` of a whole file, from the parses of its
statements, each reused while its text is unchanged (the language server's 50 ms budget).

A file is cut after every ``;`` outside comments (and braces, once the grammar has blocks): the parser's error recovery is per
statement (``parser.parse_collecting``), so each piece parses as it does in the whole file.  A
piece is parsed with its line and column (newlines and spaces before it), so that its spans and
messages are the file's; a piece unchanged but moved to another line (a line added above it) is
reused with its spans shifted.  Where the pieces' errors would not be the whole file's (its last
statement unfinished: the end of the file is an error, and then only the syntax errors are
reported; a piece whose parse reaches its end inside a statement; very many errors) the whole file
is parsed.  tests/test_lsp.py checks the results against
``parse_collecting`` over random edits.
"""

from __future__ import annotations

import re
from dataclasses import fields, is_dataclass, replace
from typing import Any

from reactive_lang.lang import ast
from reactive_lang.lang.errors import Diagnostic
from reactive_lang.lang.parser import parse_collecting
from reactive_lang.paths import grammar_path

#: With this many errors or more, the whole file is parsed (the parser stops after 200 syntax errors).
_MANY_ERRORS = 100
#: A piece whose parse reaches its end inside a statement (a ``;`` commented out inside brackets): in the
#: whole file the parser's recovery goes on into the next statements, so the whole file is parsed.
_END_OF_FILE = "unexpected end of file"
#: The grammar has blocks (``{ … }``): a ``;`` inside one does not end a piece.
_BLOCKS = '"{"' in grammar_path().read_text()
_COMMENT = re.compile(r"#[^\n]*")
#: What cuts a file into pieces: a ``;``, a comment (skipped whole) and, with blocks, the braces.
_MARKS = re.compile(r"#[^\n]*|[;{}]" if _BLOCKS else r"#[^\n]*|;")


def pieces(source: str) -> tuple[list[tuple[int, int]], bool]:
    """The pieces of ``source`` as (start, end) offsets, each ending after a ``;`` outside comments
    and blocks (the last one: at the end of the file), and whether that last piece holds more than
    blanks and comments (an unfinished statement)."""
    out, start, depth = [], 0, 0
    for m in _MARKS.finditer(source):
        c = m.group(0)
        if c == ";" and depth == 0:
            out.append((start, m.end()))
            start = m.end()
        elif c == "{":
            depth += 1
        elif c == "}":
            depth = max(depth - 1, 0)
    out.append((start, len(source)))
    unfinished = bool(_COMMENT.sub("", source[start:]).strip(" \t\r\n\f\ufeff"))
    return out, unfinished


#: Values that hold no span: returned as they are, without a look inside.
_LEAVES = (str, int, float, bool, type(None))
#: Per node class: None (not a node: returned as it is) or whether its instances are slotted.
_KINDS: dict[type, bool | None] = {}


def _kind(t: type) -> bool | None:
    """Whether ``t``'s instances are slotted dataclasses (True), dataclasses with a ``__dict__``
    (False) or not dataclasses at all (None); computed once per class."""
    if t not in _KINDS:
        _KINDS[t] = (not hasattr(t, "__dictoffset__") or t.__dictoffset__ == 0) if is_dataclass(t) else None
    return _KINDS[t]


def _shift(node: Any, lines: int) -> Any:
    """``node`` with every span ``lines`` lines further down."""
    t = type(node)
    if t in _LEAVES:
        return node
    if t is ast.Span:
        return ast.Span(node.file, node.line + lines, node.column, node.end_line + lines, node.end_column)
    if t is tuple:
        return tuple([_shift(x, lines) for x in node])
    slotted = _kind(t)
    if slotted is None:
        return node
    if slotted:  # through its constructor
        return replace(node, **{f.name: _shift(getattr(node, f.name), lines) for f in fields(node) if f.init})
    new = object.__new__(t)  # a copy without __init__: 3x faster than replace()
    new.__dict__.update({k: v if type(v) in _LEAVES else _shift(v, lines) for k, v in node.__dict__.items()})
    return new


class IncrementalParser:
    """``parse`` is ``parser.parse_collecting``, reusing the pieces of the previous call."""

    def __init__(self) -> None:
        self._placed: dict[tuple, tuple] = {}  # (line, column, text) -> (statements or None, diagnostics)
        self._moved: dict[tuple, tuple] = {}  # (column, text) -> (line, statements) of a piece without errors

    def _piece(self, file: str, line: int, column: int, text: str) -> tuple:
        placed = self._placed.get((line, column, text))
        if placed is not None:
            return placed
        moved = self._moved.get((column, text))
        if moved is not None:
            return _shift(moved[1], line - moved[0]), []
        program, diags = parse_collecting("\n" * (line - 1) + " " * column + text, file)
        return (program.statements if program is not None else None), diags

    def parse(self, source: str, file: str = "<input>") -> tuple[ast.Program | None, list[Diagnostic]]:
        """As ``parser.parse_collecting(source, file)``."""
        spans, unfinished = pieces(source)
        if unfinished:
            return parse_collecting(source, file)
        placed, moved = {}, {}
        statements: list = []
        diags: list[Diagnostic] = []
        ok = True
        line, column, last = 1, 0, 0  # where the piece starting at offset `last` is
        for start, end in spans:
            nl = source.count("\n", last, start)
            line += nl
            column = (start - source.rfind("\n", 0, start) - 1) if nl else column + (start - last)
            last = start
            text = source[start:end]
            stmts, found = self._piece(file, line, column, text)
            placed[(line, column, text)] = (stmts, found)
            if stmts is None:
                ok = False
            else:
                statements += stmts
                if not found:
                    moved[(column, text)] = (line, stmts)
            diags += found
            if len(diags) >= _MANY_ERRORS or any(d.message.startswith(_END_OF_FILE) for d in found):
                return parse_collecting(source, file)
        self._placed, self._moved = placed, moved
        diags.sort(key=lambda d: (d.span.line, d.span.column))
        return (ast.Program(tuple(statements), file) if ok else None), diags
