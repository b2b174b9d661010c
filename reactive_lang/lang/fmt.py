"""Source formatting (``rlang fmt``, the language server's formatting): the printer's canonical text
of every statement, with the file's comments and its paragraph breaks kept.

Each statement goes on one line (``printer.format_statement``).  A comment on the line where a
statement ends stays at its end; a comment on a line of its own stays there; a comment inside a
statement that spans lines moves to the line before it.  One blank line is kept wherever the
source has one or more between two statements or comments.
"""

from __future__ import annotations

from dataclasses import dataclass

from reactive_lang.lang.parser import parse
from reactive_lang.lang.printer import format_statement


@dataclass(frozen=True)
class _Item:
    first: int  # the source lines it came from (1-based), for the blank lines around it
    last: int
    text: str


def _comments(lines: list[str]) -> dict[int, tuple[int, str]]:
    """Line -> (0-based column, text) of its comment (``#`` to the end of the line: the language has
    no strings, so the first ``#`` starts it)."""
    return {i + 1: (line.index("#"), line[line.index("#"):].rstrip()) for i, line in enumerate(lines) if "#" in line}


def format_source(source: str, file: str = "<input>") -> str:
    """The canonical text of ``source``.

    Raises:
        RlangError: it does not parse (every syntax error, bad unit, non-finite number).
    """
    program = parse(source, file)
    lines = (" " + source[1:] if source.startswith("\ufeff") else source).splitlines()
    comments = _comments(lines)
    items: list[_Item] = []
    for st in program.statements:
        span = st.span
        for line in [n for n in comments if n < span.line]:  # comments on lines of their own, before it
            items.append(_Item(line, line, comments.pop(line)[1]))
        inner = [n for n in comments if span.line <= n <= span.end_line]
        trailing = None
        if span.end_line in inner and comments[span.end_line][0] >= span.end_column:
            inner.remove(span.end_line)
            trailing = comments.pop(span.end_line)[1]
        items += [_Item(span.line, span.line, comments.pop(n)[1]) for n in inner]
        text = format_statement(st) + (f"  {trailing}" if trailing else "")
        items.append(_Item(span.line, span.end_line, text))
    items += [_Item(n, n, text) for n, (_, text) in sorted(comments.items())]
    out: list[str] = []
    for prev, item in zip([None] + items[:-1], items):
        if prev is not None and any(not lines[n - 1].strip() for n in range(prev.last + 1, item.first)):
            out.append("")
        out.append(item.text)
    return "".join(line + "\n" for line in out)
