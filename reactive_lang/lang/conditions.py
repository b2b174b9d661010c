"""Compiled conditions (``if``, ``while``): what they compare, evaluated when the interpreter
reaches them, on what the controller measures then.

The compiler builds these from the AST (``Compiler.condition``), checked: units agree, a boolean
is not compared, what is measured exists in the run (``visible`` needs the camera).  Evaluation
takes a ``Reading``, the latest measurement, which the interpreter (``runtime/program.py``) makes.
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Protocol, Union

import numpy as np

if TYPE_CHECKING:
    from reactive_lang.lang.compiler import TargetSpec

#: The comparisons a condition may use.
COMPARISONS: dict[str, Callable[[float, float], bool]] = {
    "<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge, "==": operator.eq,
}
#: ``==`` on measured quantities holds within this share of the larger magnitude (a measured value
#: is never exactly a constant).
EQUAL_RTOL = 1e-6


class Reading(Protocol):
    """The latest measurement, as conditions read it."""

    force_n: float  #: the norm of the estimated TCP force [N]
    holding: bool  #: the gripper holds an object (a confirmed ``Grasp`` not yet released or dropped)

    def visible(self, name: str) -> bool:
        """The camera sees the whole object ``name`` now."""

    def position(self, spec: TargetSpec, tool=None) -> np.ndarray | None:
        """Where ``spec`` (``here``, a pose, an object) is now [m] (3,); None if not known;
        ``here`` is the point of ``tool`` (a ``robot.tool.Tool``) where one is active."""


@dataclass(frozen=True)
class Number:
    """A constant [SI]."""

    value: float

    def evaluate(self, r: Reading) -> float:
        return self.value


@dataclass(frozen=True)
class Force:
    """``force``: the norm of the estimated TCP force [N]."""

    def evaluate(self, r: Reading) -> float:
        return r.force_n


@dataclass(frozen=True)
class Distance:
    """``distance(a, b)`` [m]; infinite while either is unknown (an object not seen)."""

    a: TargetSpec
    b: TargetSpec
    tool: object | None = None  # the tool active where it is written (``always \\tool=``): ``here`` is its point

    def evaluate(self, r: Reading) -> float:
        pa, pb = r.position(self.a, self.tool), r.position(self.b, self.tool)
        return math.inf if pa is None or pb is None else float(np.linalg.norm(pa - pb))


@dataclass(frozen=True)
class Visible:
    """``visible(obj)``."""

    name: str

    def evaluate(self, r: Reading) -> bool:
        return r.visible(self.name)


@dataclass(frozen=True)
class Holding:
    """``holding``: the gripper holds an object (``runtime/hand.py``; false for a robot without a gripper)."""

    def evaluate(self, r: Reading) -> bool:
        return r.holding


@dataclass(frozen=True)
class Compare:
    """``left op right`` on quantities of one dimension."""

    left: Union[Number, Force, Distance]
    op: str
    right: Union[Number, Force, Distance]

    def evaluate(self, r: Reading) -> bool:
        a, b = self.left.evaluate(r), self.right.evaluate(r)
        if self.op == "==":
            return math.isclose(a, b, rel_tol=EQUAL_RTOL, abs_tol=1e-9)
        return COMPARISONS[self.op](a, b)


@dataclass(frozen=True)
class Both:
    """``left and right`` (``any_=False``) or ``left or right`` (``any_=True``), short-circuit."""

    left: "Condition"
    right: "Condition"
    any_: bool

    def evaluate(self, r: Reading) -> bool:
        first = self.left.evaluate(r)
        if first == self.any_:
            return first
        return self.right.evaluate(r)


@dataclass(frozen=True)
class Negation:
    """``not operand``."""

    operand: "Condition"

    def evaluate(self, r: Reading) -> bool:
        return not self.operand.evaluate(r)


Condition = Union[Compare, Both, Negation, Visible, Holding]
