"""The public exceptions of reactive_lang.

Every error the library raises for bad input is a `ReactiveLangError`:

- `ProgramError`: a program (or scenario) that cannot run.  Its `diagnostics` lists *every* problem
  found, each a `Diagnostic` that unpacks as ``(line, col, message, hint)``; ``str(err)`` renders them
  as ``rlang check`` does (``file:line:col: error: message``, the source line, a caret, the hint).
- `ScenarioError` (a `ProgramError`): a scenario file that is unreadable or invalid.
- `RobotError`: a robot name or profile that cannot be used.

A run that merely fails (a move blocked by a wall, a timeout) is not an exception: it is the
``status`` of the run's result.

This module imports nothing else of the package, so that every layer may subclass its classes.
"""

from __future__ import annotations

from typing import Any, Iterable, NamedTuple

__all__ = ["ReactiveLangError", "ProgramError", "ScenarioError", "RobotError", "Diagnostic"]


class _DiagnosticFields(NamedTuple):
    line: int | None
    col: int | None
    message: str
    hint: str | None


class Diagnostic(_DiagnosticFields):
    """One problem of a program or scenario; a tuple ``(line, col, message, hint)``.

    ``line, col, message, hint = d`` unpacks it; the fields are also attributes.

    Attributes:
        line: 1-based line of the problem's first character, or None when it has no location
            (e.g. a scenario file that cannot be read).
        col: 1-based column of that character, or None.
        message: what is wrong, one line.
        hint: how to fix it (e.g. ``"did you mean \\\\visibility?"``), or None.
        span: the full source location (``file``, ``line``, ``column``, ``end_line``,
            ``end_column``) when known, else None.
    """

    span: Any

    def __new__(cls, line: int | None, col: int | None, message: str, hint: str | None = None,
                span: Any = None) -> "Diagnostic":
        d = super().__new__(cls, line, col, message, hint)
        d.span = span
        return d

    def __reduce__(self):
        return (type(self), (self.line, self.col, self.message, self.hint, self.span))

    @classmethod
    def of(cls, item: Any) -> "Diagnostic":
        """A `Diagnostic` from another one, from a located compiler diagnostic (with ``message``,
        ``span`` and ``hint``), or from a ``(line, col, message, hint)`` tuple."""
        if isinstance(item, Diagnostic):
            return item
        span = getattr(item, "span", None)
        if span is not None and hasattr(item, "message"):
            return cls(span.line, span.column, item.message, getattr(item, "hint", None), span)
        line, col, message, *rest = item
        return cls(line, col, message, rest[0] if rest else None)

    @property
    def file(self) -> str | None:
        """The file the problem is in, when known."""
        return getattr(self.span, "file", None)

    def render(self, source: str | None = None, lines: list[str] | None = None) -> str:
        """The text a user sees: as ``rlang check`` prints it.

        Args:
            source: the program's text, for the offending line and the caret (None: without them).
            lines: ``source.splitlines()``, when the caller renders many diagnostics of one source.
        """
        if self.span is not None:
            from reactive_lang.lang.errors import Diagnostic as _Located

            return _Located(self.message, self.span, self.hint).render(source, lines)
        where = f"{self.line}:{self.col}: " if self.line is not None else ""
        return f"{where}{self.message}" + (f"\n  hint: {self.hint}" if self.hint else "")


class ReactiveLangError(Exception):
    """Base class of every error reactive_lang raises for bad input."""


class ProgramError(ReactiveLangError):
    """A program or scenario that cannot run, with every problem found (raised before any motion).

    Args:
        diagnostics: the problems: `Diagnostic` values, ``(line, col, message, hint)`` tuples or
            located compiler diagnostics; a plain string is one problem without a location.
        source: the program's text (for rendering the offending lines), or None.

    Attributes:
        diagnostics: list of `Diagnostic`, ``(line, col, message, hint)`` each, in source order.
        source: the program's text, or None.
    """

    def __init__(self, diagnostics: str | Iterable[Any] = (), source: str | None = None) -> None:
        if not isinstance(diagnostics, str):
            self.diagnostics = diagnostics
        elif "_diagnostics" not in self.__dict__:  # a subclass may have set its own already
            self.diagnostics = [Diagnostic(None, None, diagnostics)]
        if source is not None or "source" not in self.__dict__:
            self.source = source
        super().__init__(diagnostics if isinstance(diagnostics, str) else self.render())

    @property
    def diagnostics(self) -> list[Diagnostic]:
        """Every problem, ``(line, col, message, hint)`` each."""
        return self._diagnostics

    @diagnostics.setter
    def diagnostics(self, items: Iterable[Any]) -> None:
        self._diagnostics = [Diagnostic.of(d) for d in items]

    def render(self) -> str:
        """Every diagnostic rendered as ``rlang check`` prints it, one after the other (the source
        is split once: linear in the number of diagnostics)."""
        lines = self.source.splitlines() if self.source is not None else None
        return "\n".join(d.render(self.source, lines) for d in self.diagnostics)

    def __str__(self) -> str:
        return self.render()

    def __reduce__(self):
        return (type(self), (list(self.diagnostics), self.source))


class ScenarioError(ProgramError):
    """A scenario that is unreadable or invalid; the message names the file, the key and what is
    allowed."""


class RobotError(ReactiveLangError):
    """A robot name or profile that cannot be used (unknown name, invalid profile)."""
