"""``Wait duration [with modifiers];``: hold the pose at the statement's start for a time."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from reactive_lang.lang import ast
from reactive_lang.lang.compiler import CompiledStatement, Compiler, Head, TargetSpec
from reactive_lang.lang.kinds import statement_node
from reactive_lang.lang.printer import format_value, format_with
from reactive_lang.runtime.runners import ARRIVED_QD, Outcome, Runner, StatementStatus, Tick


@statement_node("wait")
@dataclass(frozen=True)
class Wait:
    """The AST node: the duration and the statement's own modifiers."""

    duration: ast.Quantity
    modifiers: tuple[ast.Modifier, ...]
    span: ast.Span

    @classmethod
    def from_tree(cls, items: list, span: ast.Span) -> "Wait":
        return cls(items[0], items[1] if len(items) > 1 else (), span)

    def format(self) -> str:
        return f"Wait {format_value(self.duration)}{format_with(self.modifiers)};"

    def compile(self, c: Compiler, head: Head) -> "WaitStatement | None":
        d = c.quantity(self.duration, "time", "Wait")
        if d is None:
            return None
        if d < 0:
            c.error("Wait needs a non-negative duration", self.duration.span)
            return None
        return WaitStatement(head.span, head.text, head.modifiers, d)


class WaitRunner(Runner):
    """Holds the start pose; completes when its time is up and the arm is at rest (a push may
    still be carrying it); fails if it is not at rest a second later."""

    def done(self, tick: Tick) -> Outcome | None:
        if tick.t < self.t0 + self.st.duration_s - 1e-9:
            return None
        speed = float(np.linalg.norm(tick.qd))
        if speed < ARRIVED_QD:
            return Outcome(StatementStatus.COMPLETED)
        if tick.t >= self.t0 + self.st.timeout_s - 1e-9:
            return Outcome(StatementStatus.FAILED, f"the arm still moves ({speed:.2f} rad/s) "
                                                   f"{self.st.timeout_s - self.st.duration_s:g} s after the wait")
        return None


@dataclass(frozen=True, eq=False)
class WaitStatement(CompiledStatement):
    """``Wait duration``: hold the pose at the statement's start for ``wait_s`` [s]."""

    kind: ClassVar[str] = "Wait"
    runner: ClassVar[type] = WaitRunner
    wait_s: float = 0.0

    @property
    def target(self) -> TargetSpec:
        return TargetSpec("hold")

    @property
    def duration_s(self) -> float:
        return self.wait_s

    @property
    def timeout_s(self) -> float:
        return self.wait_s + 1.0
