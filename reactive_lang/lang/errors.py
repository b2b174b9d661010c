"""The language's errors: every one has a location, a message and, where possible, a hint.

Rendered as ``file:line:col: message``, the source line, a caret under the column, and the hint.
"""

from __future__ import annotations

import unicodedata
from dataclasses import dataclass

from reactive_lang.errors import ProgramError
from reactive_lang.lang.ast import Span


#: A source line longer than this is shown as a window: this many characters before the column ...
SHOWN_BEFORE = 60
#: ... and this many from it.
SHOWN_AFTER = 100


def shorten(text: str, limit: int = 40) -> str:
    """``text`` for a message, cut to ``limit`` characters with an ellipsis."""
    return text if len(text) <= limit else text[: limit - 1] + "…"


def describe_character(ch: str) -> str:
    """A character as a message names it: ``U+200B ZERO WIDTH SPACE``."""
    return f"U+{ord(ch):04X} {unicodedata.name(ch, '(unnamed)')}"


@dataclass(frozen=True)
class Diagnostic:
    """One error (or, with ``severity="warning"``, a warning) at a span.

    Like the public ``reactive_lang.Diagnostic`` it has ``line``, ``col``, ``message``, ``hint``
    and ``span``, and unpacks as ``(line, col, message, hint)`` (``rl.Program.warnings`` are these).
    """

    message: str
    span: Span
    hint: str | None = None
    severity: str = "error"

    @property
    def line(self) -> int | None:
        """1-based line of the first character, or None without a location."""
        return None if self.span is None else self.span.line

    @property
    def col(self) -> int | None:
        """1-based column of the first character, or None without a location."""
        return None if self.span is None else self.span.column

    def __iter__(self):
        return iter((self.line, self.col, self.message, self.hint))

    def render(self, source: str | None, lines: list[str] | None = None) -> str:
        """The user-facing text: location, message, source line, caret, hint.

        Args:
            source: the program's text (None: no source line is shown).
            lines: ``source.splitlines()`` when the caller already has it: rendering many
                diagnostics of one source then splits it once (linear), not once per diagnostic.
        """
        s = self.span
        out = [f"{s.file}:{s.line}:{s.column}: {self.severity}: {self.message}"]
        if lines is None:
            lines = source.splitlines() if source is not None else []
        if 1 <= s.line <= len(lines):
            text = lines[s.line - 1]
            width = max(1, (s.end_column - s.column + 1) if s.end_line == s.line else len(text) - s.column + 1)
            # a very long line is shown as a window around the column (the caret stays under it)
            start = max(0, s.column - 1 - SHOWN_BEFORE)
            shown = text[start:s.column - 1 + SHOWN_AFTER]
            prefix = "…" if start > 0 else ""
            suffix = "…" if len(text) > s.column - 1 + SHOWN_AFTER else ""
            out.append(f"  {prefix}{shown}{suffix}")
            out.append("  " + " " * (len(prefix) + s.column - 1 - start) + "^" + "~" * (min(width, 60) - 1))
        if self.hint:
            out.append(f"  hint: {self.hint}")
        return "\n".join(out)


class RlangError(ProgramError):
    """One or more diagnostics for a program (syntax or semantic).  The only error type the
    parser and compiler raise for bad input."""

    def __init__(self, diagnostics: list[Diagnostic], source: str | None = None):
        self.diagnostics = list(diagnostics)
        self.source = source
        super().__init__(self.diagnostics[0].message if self.diagnostics else "")

    def __str__(self) -> str:
        return self.render()


class LoweringError(Exception):
    """A statement cannot run in the present state of the world (the message says why): raised
    when it starts, before it moves (``lang/lower.py``)."""


def did_you_mean(word: str, options, prefix: str = "") -> str | None:
    """'did you mean X?' for the closest option by edit distance, or None."""
    import difflib  # here: only a misspelling needs it

    close = difflib.get_close_matches(word.lower(), [o.lower() for o in options], n=1, cutoff=0.6)
    if not close:
        return None
    original = next(o for o in options if o.lower() == close[0])
    return f"did you mean {prefix}{original}?"
