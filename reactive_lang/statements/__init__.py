"""Statement kinds, one module each: the syntax node, the compiled form and the run-time policy.

Every module of this package is imported when the parser first needs the kinds
(``lang.kinds.statement_nodes``), so adding a statement kind is its grammar rule plus one module
here (docs/architecture.md, "How to add a statement kind").  A kind module defines:

* its AST node, a frozen dataclass with a ``span``, registered for its grammar rule with
  ``@statement_node("rule")``: ``from_tree`` builds it from the parse, ``format`` writes it back,
  ``compile`` turns it (with what the compiler already made of its modifiers, a ``Head``) into
* its compiled statement, a ``lang.compiler.CompiledStatement`` subclass: its ``kind``, default
  timeout and target, and ``runner``, the class that runs it:
* a ``runtime.runners.Runner`` subclass with its completion policy ``done(tick)``, unless one that
  exists fits (``MoveRunner`` for moves).
"""

from __future__ import annotations

import importlib
import pkgutil

for _module in pkgutil.iter_modules(__path__):
    importlib.import_module(f"{__name__}.{_module.name}")
