"""Parsing as the user types: ``parse_collecting`` of a whole file, from the parses of its
statements, each reused while its text is unchanged (the language server's 50 ms budget).

A file is cut after every ``;`` outside comments (and braces, once the grammar has blocks): the
parser's error recovery is per statement (``parser.parse_collecting``), so each piece parses as it
does in the whole file.  A piece is parsed with its line and column (newlines and spaces before it),
so that its spans and messages are the file's; a piece unchanged but moved to another line (a line
added above it) is reused with its spans shifted, or, for the compiler with a memo, as stand-ins
(each statement with its own span at its new place, its parts as they were: shifted only if it is
compiled).  Where the pieces' errors would not be the whole file's (its last statement unfinished:
the end of the file is an error, and then only the syntax errors are reported; a piece whose parse
reaches its end inside a statement; very many errors) the whole file is parsed.  tests/test_lsp.py
checks the results against ``parse_collecting`` over random edits.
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
_LEAVES = frozenset({str, int, float, bool, type(None)})
#: Per class: its ``_shifter`` (None: not a node, returned as it is).
_SHIFTERS: dict[type, Any] = {}


def _moved_span(span: ast.Span, lines: int) -> ast.Span:
    """``span`` ``lines`` lines further down (built without the frozen ``__init__``: 3x faster)."""
    new = object.__new__(ast.Span)
    new.__dict__.update({"file": span.file, "line": span.line + lines, "column": span.column,
                         "end_line": span.end_line + lines, "end_column": span.end_column})
    return new


def _copy(node: Any, lines: int) -> Any:
    """A dataclass node with every span ``lines`` lines further down, field by field."""
    if not hasattr(node, "__dict__"):  # slotted: through its constructor
        return replace(node, **{f.name: _shift(getattr(node, f.name), lines) for f in fields(node) if f.init})
    new = object.__new__(type(node))  # a copy without __init__ (frozen dataclasses set fields slowly)
    new.__dict__.update({k: _shift(v, lines) for k, v in node.__dict__.items()})
    return new


def _shifter(t: type) -> Any:
    """For a dataclass node class ``t`` with a ``__dict__``: a function (node, lines) -> the node
    with its spans ``lines`` lines further down, its fields unrolled (generated once per class: a
    line added at the top of a file moves every statement, and this is most of the parse then);
    ``_copy`` for other dataclasses; None for other classes."""
    if not is_dataclass(t):
        return None
    if "__slots__" in t.__dict__:
        return _copy
    names = [f.name for f in fields(t)]
    code = ["def shift(node, k):", "    d = node.__dict__", f"    if len(d) != {len(names)}:",
            "        return _copy(node, k)"]
    for i, name in enumerate(names):
        code += [f"    v = d[{name!r}]", "    c = v.__class__",
                 f"    v{i} = v if c in _LEAVES else _moved_span(v, k) if c is Span else _shift(v, k)"]
    code += ["    new = _new(T)",
             "    new.__dict__.update({" + ", ".join(f"{n!r}: v{i}" for i, n in enumerate(names)) + "})",
             "    return new"]
    scope = {"_copy": _copy, "_LEAVES": _LEAVES, "_moved_span": _moved_span, "Span": ast.Span, "_shift": _shift,
             "_new": object.__new__, "T": t}
    exec("\n".join(code), scope)  # noqa: S102 (the code is built from the class's field names only)
    return scope["shift"]


def _shift(node: Any, lines: int) -> Any:
    """``node`` with every span ``lines`` lines further down."""
    t = node.__class__
    if t in _LEAVES:
        return node
    if t is ast.Span:
        return _moved_span(node, lines)
    if t is tuple:
        return tuple([_shift(x, lines) for x in node])
    if t not in _SHIFTERS:
        _SHIFTERS[t] = _shifter(t)
    shifter = _SHIFTERS[t]
    return node if shifter is None else shifter(node, lines)


class _Piece:
    """A piece of the file at its place (line, column): its statements and diagnostics.  A piece
    without errors that moved there is built (shifted) only when asked: until then ``origin``
    holds the statements at its earlier line."""

    __slots__ = ("line", "statements", "diagnostics", "origin", "stand_ins")

    def __init__(self, line: int, statements: tuple | None, diagnostics: list,
                 origin: tuple[int, tuple] | None = None) -> None:
        self.line = line
        self.statements = statements  # None: it does not parse (or, with an origin, not built yet)
        self.diagnostics = diagnostics
        self.origin = origin  # (line, statements) it was parsed at, while not built
        self.stand_ins: tuple | None = None

    def built(self) -> tuple:
        """Its statements at its place (shifted from its origin once)."""
        if self.origin is not None:
            line, statements = self.origin
            self.statements, self.origin, self.stand_ins = _shift(statements, self.line - line), None, None
        return self.statements

    def standing_in(self) -> tuple:
        """Its statements where built, else stand-ins: each statement with its own span at this
        place but its parts (targets, modifiers, ...) as at its origin (``parse(stand_ins=True)``)."""
        if self.origin is None:
            return self.statements
        if self.stand_ins is None:
            line, statements = self.origin
            self.stand_ins = tuple([_stand_in(st, self.line - line) for st in statements])
        return self.stand_ins


def _stand_in(node: Any, lines: int) -> Any:
    """A copy of statement ``node`` whose own span is ``lines`` lines further down, its parts not."""
    new = object.__new__(type(node))
    new.__dict__.update(node.__dict__)
    new.__dict__["span"] = _moved_span(node.span, lines)
    return new


class IncrementalParser:
    """``parse`` is ``parser.parse_collecting``, reusing the pieces of the previous call."""

    def __init__(self) -> None:
        self._placed: dict[tuple, _Piece] = {}  # (line, column, text) -> the piece there
        self._moved: dict[tuple, tuple] = {}  # (column, text) -> (line, statements) of a piece without errors
        self._standing: dict[int, tuple] = {}  # id(stand-in) -> (stand-in, its piece, its index there)

    def _piece(self, file: str, line: int, column: int, text: str) -> _Piece:
        placed = self._placed.get((line, column, text))
        if placed is not None:
            return placed
        moved = self._moved.get((column, text))
        if moved is not None:
            return _Piece(line, None, [], moved)
        program, diags = parse_collecting("\n" * (line - 1) + " " * column + text, file)
        return _Piece(line, program.statements if program is not None else None, diags)

    def parse(self, source: str, file: str = "<input>", *,
              stand_ins: bool = False) -> tuple[ast.Program | None, list[Diagnostic]]:
        """As ``parser.parse_collecting(source, file)``.

        Args:
            stand_ins: a statement that moved to another line (a line added above it) may be a
                stand-in: its own ``span`` at its new place, its parts' spans at its old one.
                ``place`` gives the statement itself.  For the compiler with a memo, which reads
                only the span of a statement it reuses (``compiler.diagnose``).
        """
        spans, unfinished = pieces(source)
        if unfinished:
            return parse_collecting(source, file)
        placed, moved, standing = {}, {}, {}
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
            piece = self._piece(file, line, column, text)
            placed[(line, column, text)] = piece
            found = piece.diagnostics
            if piece.origin is not None and stand_ins:
                stmts = piece.standing_in()
                standing.update((id(st), (st, piece, i)) for i, st in enumerate(stmts))
                moved[(column, text)] = piece.origin
            else:
                stmts = piece.built()
            if stmts is None:
                ok = False
            else:
                statements += stmts
                if not found and (column, text) not in moved:
                    moved[(column, text)] = (line, stmts)
            diags += found
            if len(diags) >= _MANY_ERRORS or any(d.message.startswith(_END_OF_FILE) for d in found):
                return parse_collecting(source, file)
        self._placed, self._moved, self._standing = placed, moved, standing
        diags.sort(key=lambda d: (d.span.line, d.span.column))
        return (ast.Program(tuple(statements), file) if ok else None), diags

    def place(self, statement: Any) -> Any:
        """``statement`` of the last ``parse``, itself where it is a stand-in (built once)."""
        found = self._standing.get(id(statement))
        if found is None or found[0] is not statement:
            return statement
        return found[1].built()[found[2]]
