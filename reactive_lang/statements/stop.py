"""``Stop;``: brake to rest and end the program."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from reactive_lang.lang import ast
from reactive_lang.lang.compiler import CompiledStatement, Compiler, Head
from reactive_lang.lang.kinds import statement_node
from reactive_lang.runtime.runners import REST_QD, Outcome, Runner, StatementStatus, Tick


@statement_node("stop")
@dataclass(frozen=True)
class Stop:
    """The AST node (no modifiers: a Stop is the same under any)."""

    span: ast.Span

    @classmethod
    def from_tree(cls, items: list, span: ast.Span) -> "Stop":
        return cls(span)

    def format(self) -> str:
        return "Stop;"

    def compile(self, c: Compiler, head: Head) -> "StopStatement":
        return StopStatement(head.span, head.text)


class StopRunner(Runner):
    """Brakes; completes at rest, fails if the arm cannot come to rest in time."""

    def done(self, tick: Tick) -> Outcome | None:
        if float(np.linalg.norm(tick.qd)) < REST_QD:
            return Outcome(StatementStatus.COMPLETED)
        if tick.t >= self.t0 + self.st.timeout_s:
            return Outcome(StatementStatus.FAILED, "could not come to rest")
        return None


@dataclass(frozen=True, eq=False)
class StopStatement(CompiledStatement):
    """``Stop``: brake to rest and end the program."""

    kind: ClassVar[str] = "Stop"
    runner: ClassVar[type] = StopRunner
    ends_program: ClassVar[bool] = True
