"""The typed AST of rlang programs: frozen dataclasses, each node carrying its source ``Span``.

Here are the parts every statement shares (quantities, names, targets, modifiers), the two
declarations ``let`` and ``always``, and the conditions of ``if`` and ``while`` (``Compare``,
``BoolOp``, ``Not``, ``Measure``); each statement kind's own node, blocks included, is in its
module of ``reactive_lang/statements``.

Quantities are converted to SI at parse time (``units.py``); ``Quantity.dimension`` says what the
unit was (``None`` for a bare number, whose meaning the compiler takes from the context).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, is_dataclass, replace
from typing import Any, Union


@dataclass(frozen=True)
class Span:
    """Source location: 1-based line/column of the first and last character."""

    file: str
    line: int
    column: int
    end_line: int
    end_column: int


#: The ``dimension`` of a number the parser refused (an unknown unit, a non-finite value): it is
#: reported once, by the parser; the compiler passes over it.
INVALID = "invalid"


@dataclass(frozen=True)
class Quantity:
    """A number with its unit converted to SI: ``value`` [SI], ``dimension`` (None: bare), ``text``."""

    value: float
    dimension: str | None
    text: str
    span: Span


@dataclass(frozen=True)
class Name:
    """An identifier (a let-bound pose, a scene object, a parameter value such as ``tcp``)."""

    id: str
    span: Span


@dataclass(frozen=True)
class PoseLiteral:
    """``pose(x, y, z[, rx, ry, rz])``: position and optional XYZ Euler angles."""

    args: tuple[Quantity, ...]
    span: Span


@dataclass(frozen=True)
class Offset:
    """``base + (dx, dy, dz)`` (sign -1 for ``-``), world frame."""

    base: "Target"
    vector: tuple[Quantity, Quantity, Quantity]
    sign: int
    span: Span


@dataclass(frozen=True)
class Above:
    """``above base by distance``: the base shifted up (world +z)."""

    base: "Target"
    distance: Quantity
    span: Span


@dataclass(frozen=True)
class ToolOffset:
    """``base + tool(dx, dy, dz)`` (sign -1 for ``-``): an offset along the active tool's own axes
    at the target (RAPID's ``RelTool``)."""

    base: "Target"
    vector: tuple[Quantity, Quantity, Quantity]
    sign: int
    span: Span


@dataclass(frozen=True)
class InFrame:
    """``base in frame``: the target ``base`` (a ``pose(...)``, with offsets) given in the
    coordinates of a declared frame or a scene object (``frame``: its name)."""

    base: "Target"
    frame: Name
    span: Span


Target = Union[Name, PoseLiteral, Offset, Above, ToolOffset, InFrame]
Value = Union[Quantity, Name]


@dataclass(frozen=True)
class Arg:
    """A modifier argument: ``key=value`` or a positional ``value`` (key None)."""

    key: str | None
    value: Value
    span: Span


@dataclass(frozen=True)
class Condition:
    """``>= value`` after a modifier, or ``force > 20N`` (``subject`` = ``force``)."""

    op: str
    value: Value
    subject: str | None
    span: Span


@dataclass(frozen=True)
class Modifier:
    """``\\name(args) cond``."""

    name: str
    args: tuple[Arg, ...]
    condition: Condition | None
    span: Span
    #: ``\\z-wall>=0.05 in fixture``: the frame a wall is given in (None: the world; left out
    #: of ``to_json`` then, so that a modifier's JSON is what it was before frames existed)
    frame: Name | None = field(default=None, metadata={"json_omit_none": True})


@dataclass(frozen=True)
class Let:
    name: str
    target: Target
    span: Span


@dataclass(frozen=True)
class FrameDef:
    """``frame name = pose(...) [in parent];``: a frame in the world, or in the frame (or scene
    object) ``parent``."""

    name: Name
    pose: PoseLiteral
    parent: Name | None
    span: Span


@dataclass(frozen=True)
class ToolDef:
    """``tool name = pose(...);``: a tool's point and axes in the TCP frame."""

    name: Name
    pose: PoseLiteral
    span: Span


@dataclass(frozen=True)
class Always:
    modifiers: tuple[Modifier, ...]
    span: Span


@dataclass(frozen=True)
class Measure:
    """Something the controller measures, in a condition: ``force``, ``holding``, ``visible(obj)``,
    ``distance(a, b)`` (``args``: the targets in parentheses)."""

    name: str
    args: tuple["Target", ...]
    span: Span


@dataclass(frozen=True)
class Compare:
    """``left op right`` in a condition (``op``: ``<``, ``<=``, ``>``, ``>=``, ``==``)."""

    left: Union[Quantity, Measure]
    op: str
    right: Union[Quantity, Measure]
    span: Span


@dataclass(frozen=True)
class BoolOp:
    """``left and right``, ``left or right`` (``op``: ``and`` | ``or``)."""

    op: str
    left: "Cond"
    right: "Cond"
    span: Span


@dataclass(frozen=True)
class Not:
    """``not operand``."""

    operand: "Cond"
    span: Span


Cond = Union[Compare, BoolOp, Not, Measure]


#: A statement: ``Let``, ``Always`` or the node of a statement kind (``reactive_lang/statements``;
#: each such node is also reachable here by its class name, e.g. ``ast.MoveTo``).
Statement = Any


def __getattr__(name: str) -> type:
    """``ast.MoveTo`` and the like: the node classes of the statement kinds (defined each in its
    kind's module), looked up in the registry."""
    if name.startswith("_"):  # the import machinery's probes (__path__, ...): never a kind
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from reactive_lang.lang.kinds import statement_nodes

    for cls in statement_nodes().values():
        if cls.__name__ == name:
            return cls
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@dataclass(frozen=True)
class Program:
    statements: tuple[Statement, ...]
    file: str


def substitute(node: Any, bound: dict[str, Any]) -> Any:
    """``node`` with every ``Name`` whose ``id`` is a key of ``bound`` replaced by its value (a
    procedure's body with its parameters bound to a call's arguments)."""
    if isinstance(node, Name):
        return bound.get(node.id, node)
    if isinstance(node, tuple):
        return tuple(substitute(x, bound) for x in node)
    if is_dataclass(node) and not isinstance(node, (type, Span)):
        changes = {}
        for f in fields(node):
            value = getattr(node, f.name)
            new = substitute(value, bound)
            if new is not value:
                changes[f.name] = new
        return replace(node, **changes) if changes else node
    return node


def to_json(node: Any) -> Any:
    """A JSON-ready form of any AST node: dicts with a ``node`` key naming the class.

    Strict JSON: a non-finite float (which the parser refuses, so none should reach here) is
    written as None (``null``), never as ``Infinity``/``NaN``.
    """
    if is_dataclass(node) and not isinstance(node, type):
        out: dict[str, Any] = {"node": type(node).__name__}
        for f in fields(node):
            value = getattr(node, f.name)
            if value is None and f.metadata.get("json_omit_none"):
                continue
            out[f.name] = asdict(value) if isinstance(value, Span) else to_json(value)
        return out
    if isinstance(node, (tuple, list)):
        return [to_json(x) for x in node]
    if isinstance(node, float) and not math.isfinite(node):
        return None
    return node
