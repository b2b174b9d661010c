"""The language's errors: every one has a location, a message and, where possible, a hint.

Rendered as ``file:line:col: message``, the source line, a caret under the column, and the hint.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass

from reactive_lang.errors import ProgramError
from reactive_lang.lang.ast import Span


@dataclass(frozen=True)
class Diagnostic:
    """One error (or, with ``severity="warning"``, a warning) at a span."""

    message: str
    span: Span
    hint: str | None = None
    severity: str = "error"

    def render(self, source: str | None) -> str:
        """The user-facing text: location, message, source line, caret, hint."""
        s = self.span
        out = [f"{s.file}:{s.line}:{s.column}: {self.severity}: {self.message}"]
        lines = source.splitlines() if source is not None else []
        if 1 <= s.line <= len(lines):
            text = lines[s.line - 1]
            width = max(1, (s.end_column - s.column + 1) if s.end_line == s.line else len(text) - s.column + 1)
            out.append(f"  {text}")
            out.append("  " + " " * (s.column - 1) + "^" + "~" * (min(width, 60) - 1))
        if self.hint:
            out.append(f"  hint: {self.hint}")
        return "\n".join(out)


class RlangError(ProgramError):
    """One or more diagnostics for a program (syntax or semantic).  The only error type the
    parser and compiler raise for bad input."""

    def __init__(self, diagnostics: list[Diagnostic], source: str | None = None):
        self.diagnostics = list(diagnostics)
        self.source = source
        super().__init__("\n".join(d.render(source) for d in self.diagnostics))

    def render(self) -> str:
        return "\n".join(d.render(self.source) for d in self.diagnostics)


def did_you_mean(word: str, options, prefix: str = "") -> str | None:
    """'did you mean X?' for the closest option by edit distance, or None."""
    close = difflib.get_close_matches(word.lower(), [o.lower() for o in options], n=1, cutoff=0.6)
    if not close:
        return None
    original = next(o for o in options if o.lower() == close[0])
    return f"did you mean {prefix}{original}?"
