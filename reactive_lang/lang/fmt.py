"""Source formatting (``rlang fmt``, the language server's formatting): the printer's canonical text
of every statement, with the file's comments and its paragraph breaks kept.

Each statement goes on one line (``printer.format_statement``), a block statement on the
printer's lines.  A comment on the line where a statement ends stays at its end; a comment on a
line of its own stays there, inside the block it was written in; a comment inside a statement
that spans lines (not a block's) moves to the line before it.  One blank line is kept wherever the
source has one or more between two statements or comments.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, is_dataclass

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


def _nested(node) -> list:
    """The statements inside ``node``'s blocks, in source order (pre-order, nested ones too): the
    fields holding a statement (an ``else if``) or a tuple of them."""
    out = []
    if not is_dataclass(node):
        return out
    for f in fields(node):
        value = getattr(node, f.name)
        for child in value if isinstance(value, tuple) else (value,):
            if hasattr(child, "span") and hasattr(child, "format") and is_dataclass(child):
                out.append(child)
                out += _nested(child)
    return out


def _code(line: str) -> str:
    return line.split("#")[0]


def _with_block_comments(st, text: str, lines: list[str], comments: list[tuple[int, str]]) -> str:
    """The canonical ``text`` of the block statement ``st`` with ``comments`` ((source line,
    text)) inside the blocks they were written in: at the end of the line of the statement they
    end, else on a line of their own before the statement that follows them in that block, or
    before the block's closing brace."""
    out = text.splitlines()
    nested = _nested(st)
    starts, at = [], 1  # each nested statement's first line in ``out``
    for node in nested:
        first = node.format().splitlines()[0].strip()
        while at < len(out) and not out[at].strip().endswith(first):
            at += 1
        starts.append(min(at, len(out) - 1))
    depth_before = [0]
    for line in out:
        depth_before.append(depth_before[-1] + line.count("{") - line.count("}"))
    inserts: list[tuple[int, str]] = []  # (line of ``out`` to insert before, the comment line)
    for n, comment in comments:
        ending = [i for i, node in enumerate(nested) if node.span.end_line == n and "\n" not in node.format()
                  and lines[n - 1].index("#") >= node.span.end_column]
        if ending:  # at the end of a statement's line: it stays there
            out[starts[ending[-1]]] += "  " + comment
            continue
        source_depth = sum(_code(lines[k]).count("{") - _code(lines[k]).count("}") for k in range(st.span.line - 1, n - 1))
        following = next((i for i, node in enumerate(nested) if node.span.line > n), None)
        between = "".join(_code(lines[k]) for k in range(n, nested[following].span.line - 1)) if following is not None else ""
        before_next = following is not None and "}" not in between and "}" not in \
            _code(lines[nested[following].span.line - 1])[:nested[following].span.column - 1]
        if before_next:
            row = starts[following]
        else:  # the last thing in its block: before the brace that closes it
            previous = [i for i, node in enumerate(nested) if node.span.end_line < n]
            row = starts[previous[-1]] + 1 if previous else 1
            while row < len(out) and not (out[row].lstrip().startswith("}") and depth_before[row] == source_depth):
                row += 1
        inserts.append((row, "  " * source_depth + comment))
    for row, comment in sorted(inserts, key=lambda x: x[0], reverse=True):
        out.insert(row, comment)
    return "\n".join(out)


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
        text = format_statement(st)
        if "\n" in text:  # a block statement: its comments go into its blocks
            text = _with_block_comments(st, text, lines, [(n, comments.pop(n)[1]) for n in inner])
        else:
            items += [_Item(span.line, span.line, comments.pop(n)[1]) for n in inner]
        text += f"  {trailing}" if trailing else ""
        items.append(_Item(span.line, span.end_line, text))
    items += [_Item(n, n, text) for n, (_, text) in sorted(comments.items())]
    out: list[str] = []
    for prev, item in zip([None] + items[:-1], items):
        if prev is not None and any(not lines[n - 1].strip() for n in range(prev.last + 1, item.first)):
            out.append("")
        out.append(item.text)
    return "".join(line + "\n" for line in out)
