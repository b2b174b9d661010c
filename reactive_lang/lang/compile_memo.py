"""Compiling as the user types: a top-level statement is compiled again only where its text or
what it reads of the statements before it changed (the language server's 50 ms budget).

A ``StatementMemo`` remembers, across compiles of one document, each top-level statement that
compiled without a diagnostic, keyed by

- its source text (not its place: a statement that moved to another line, a line added above it,
  is the same statement);
- the environment the statements before it left: the ``let`` poses, the ``always`` modifiers, the
  frames and tools, the scene, the start and the robot (an id that stands for their values, spans
  left out: a ``let`` that moved but still gives the same pose leaves the same environment);
- whether the arm has moved before it (the start checks are the first motion's) and the pose the
  last move left the TCP at (a ``MoveC`` starts there).

A ``let`` is reused the same way (the pose it gives, and the environment it leaves).  Only a
statement that compiled without any diagnostic is reused, so that no message or span of an earlier
place is ever reported: positions decide nothing else in the compiler (they only order spans,
which a line added or removed above both keeps).  ``always``, blocks, procedure definitions and
calls, and any statement next to a fly-by zone (``\\zone`` is checked against the neighbouring
move, with both lines in the message) are compiled every time.  A reused statement's compiled form
keeps the span of the place it was compiled at, which is why the memo serves only diagnostics
(``compiler.diagnose``), never a program to run.

tests/test_lsp.py checks ``diagnose`` with a memo against ``rl.compile`` over random edits.
"""

from __future__ import annotations

from dataclasses import fields, is_dataclass
from typing import Any

import numpy as np

from reactive_lang.lang import ast

#: Leaves of a value: themselves.
_PLAIN = (str, int, float, bool, type(None))


class Unkeyable(Exception):
    """A value of the environment has no comparable form (the memo then reuses nothing for the
    rest of that compile)."""


def canon(value: Any) -> Any:
    """A hashable form of ``value`` with its spans left out: equal for two values that differ only
    in where their source is (arrays by shape and elements, dataclasses by type and fields).

    Raises:
        Unkeyable: a value of another kind that is not hashable.
    """
    t = type(value)
    if t in _PLAIN:
        return value
    if t is ast.Span:
        return None
    if t is tuple or t is list:
        return tuple([canon(v) for v in value])
    if t is dict:
        return ("dict", tuple([(k, canon(v)) for k, v in value.items()]))
    if t is np.ndarray:
        return ("array", value.shape, tuple(value.ravel().tolist()))
    if is_dataclass(value):
        return (t, tuple([canon(getattr(value, f.name)) for f in fields(value)]))
    try:
        hash(value)
    except TypeError:
        raise Unkeyable(t.__name__) from None
    return value


class StatementMemo:
    """The compiled top-level statements of a document's last compile, reused by the next one
    (``compiler.diagnose(..., memo=)``).  ``reused``/``compiled``: how many statements the last
    compile took from the memo and compiled."""

    def __init__(self) -> None:
        self._ids: dict[Any, int] = {}  # an environment's form (the id before it, what, values) -> its id
        self._next = 0  # the next id (never one given before: a forgotten form's id is not given again)
        self._last: dict[tuple, Any] = {}  # key -> compiled statement, of the last compile
        self._now: dict[tuple, Any] = {}  # the same, of this compile
        self._robot: Any = None
        self.env: int | None = None  # the environment's id now; None: not keyable
        self.reused = self.compiled = 0

    def _id(self, form: Any) -> int:
        i = self._ids.get(form)
        if i is None:
            i = self._ids[form] = self._next
            self._next += 1
        return i

    def begin(self, c) -> None:
        """Compiler ``c`` starts its top level, its frames and tools declared."""
        if c.robot is not self._robot:  # (robots are compared by identity: a new one, a new memo)
            self._ids.clear()
            self._last.clear()
            self._robot = c.robot
        self._now = {}
        self.reused = self.compiled = 0
        self.env = None
        self.env = self._form("begin", lambda: (c.start, c.objects, c.camera, c.frames, c.tools,
                                                   tuple(c.declared), c.always, c.names))

    def _form(self, what: str, value) -> int | None:
        """The id of the environment ``what`` (``value()``'s values) makes of the present one."""
        try:
            return self._id((self.env, what, canon(value())))
        except Unkeyable:
            return None

    @staticmethod
    def snapshot(c) -> tuple:
        """What ``after`` compares with: the compiler's ``always``, (copies of) its names, frames
        and tools, and how many diagnostics it has found."""
        return c.always, dict(c.names), dict(c.frames), dict(c.tools), c.diags_and_warnings()

    def after(self, c, st, before: tuple) -> None:
        """Top-level statement ``st`` was compiled, one that is not a move (a ``let`` the memo did
        not keep, ``always``, a block, a definition); ``before``: the ``snapshot`` before it."""
        if self.env is None:
            return
        if isinstance(st, ast.Let):  # it sets one name (or leaves it as it was)
            key = self._key(c, st, None, False)
            self.compiled += 1
            self.env = self._form("let", lambda: (st.name, c.names.get(st.name)))
            if key is not None and self.env is not None and c.diags_and_warnings() == before[4]:
                self._now[key] = (c.names[st.name], self.env)
            return
        if c.always is not before[0]:
            self.env = self._form("always", lambda: c.always)
        for was, now in zip(before[1:4], (c.names, c.frames, c.tools)):
            if len(was) != len(now) or any(now.get(k) is not v for k, v in was.items()):
                # (blocks restore them as they were: no statement kind does this today)
                self.env = self._form("scope", lambda: (c.names, c.frames, c.tools))
                return

    def step(self, c, st: ast.Let):
        """What ``let`` statement ``st`` sets in compiler ``c`` (a ``TargetSpec``) where the memo
        keeps it (it was compiled in the same environment without a diagnostic), the memo's
        environment then the one it leaves; else None."""
        hit = self.get(self._key(c, st, None, False))
        if hit is None:
            return None
        self.env = hit[1]
        return hit[0]

    def key(self, c, st, previous) -> tuple | None:
        """The memo's key of top-level statement ``st`` in compiler ``c`` after the compiled
        ``previous`` (None: the first), or None where it is compiled anyway."""
        return self._key(c, st, previous, True)

    def _key(self, c, st, previous, motion: bool) -> tuple | None:
        """``key``; ``motion``: with where the arm is (a ``let`` reads nothing of it)."""
        if self.env is None or (previous is not None and previous.settings.zone is not None):
            return None
        s = st.span
        lines = c.lines[s.line - 1:s.end_line]
        if not lines:
            return None
        lines[-1] = lines[-1][:s.end_column]
        lines[0] = lines[0][s.column - 1:]
        if not motion:
            return "\n".join(lines), self.env
        pose = c.last_pose
        return "\n".join(lines), self.env, c.moved, None if pose is None else tuple(pose.tolist())

    def get(self, key: tuple | None):
        """The compiled statement of ``key`` in the last or this compile, or None."""
        if key is None:
            return None
        hit = self._now.get(key)
        if hit is None:
            hit = self._last.get(key)
        if hit is not None:
            self._now[key] = hit
            self.reused += 1
        return hit

    def put(self, key: tuple | None, compiled, clean: bool) -> None:
        """Statement ``compiled`` of ``key`` was compiled; ``clean``: without a diagnostic."""
        self.compiled += 1
        if key is not None and clean and compiled is not None and compiled.settings.zone is None:
            self._now[key] = compiled

    def finish(self) -> None:
        """The compile ended: what it used is what the next one may reuse."""
        self._last, self._now = self._now, {}
        if len(self._ids) > 2 * len(self._last) + 64:  # forget the environments no kept statement needs
            forms = {i: f for f, i in self._ids.items()}
            keep: set[int] = set()
            todo = [k[1] for k in self._last]
            while todo:  # an id's form holds the id before it: keep each chain whole
                i = todo.pop()
                if i is not None and i not in keep:
                    keep.add(i)
                    todo.append(forms[i][0])
            self._ids = {f: i for f, i in self._ids.items() if i in keep}
