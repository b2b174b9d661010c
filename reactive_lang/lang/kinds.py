"""The registry of statement kinds: which AST node each grammar rule of a statement builds.

A statement kind is one module of ``reactive_lang.statements`` (docs/architecture.md, "How to add a
statement kind"): its node class is registered here for its grammar rule with ``@statement_node``,
and everything else about the kind hangs off that class and the compiled statement it compiles
to.  The parser asks ``statement_nodes()`` which node a rule builds; the built-in kinds are loaded
on that first call (``reactive_lang.statements`` imports every module of its package), so the
language layer itself imports no kind.
"""

from __future__ import annotations

import importlib
from typing import Callable, Mapping, TypeVar

N = TypeVar("N", bound=type)

_NODES: dict[str, type] = {}
_LOADED = False


def statement_node(rule: str) -> Callable[[N], N]:
    """Class decorator: ``cls`` is the AST node of the grammar rule ``rule``.

    The class provides ``from_tree(items, span)`` (build the node from the rule's children that
    are not tokens, in order: names and numbers arrive as ``ast.Name`` and ``ast.Quantity``), ``format()`` (its canonical source text) and
    ``compile(compiler, head)`` (see ``lang/compiler.py``).

    Raises:
        ValueError: another node is registered for ``rule``.
    """
    def register(cls: N) -> N:
        other = _NODES.get(rule)
        if other is not None and other is not cls:
            raise ValueError(f"grammar rule '{rule}' already builds {other.__name__}")
        _NODES[rule] = cls
        cls.rule = rule
        return cls
    return register


def statement_nodes() -> Mapping[str, type]:
    """Grammar rule -> AST node class of every statement kind (the built-in kinds loaded once)."""
    global _LOADED
    if not _LOADED:
        importlib.import_module("reactive_lang.statements")
        _LOADED = True  # (after the import: a kind that failed to import is tried again, not half-loaded)
    return _NODES
