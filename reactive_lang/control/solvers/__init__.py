"""QP backends, one module each; ``get_solver(name)`` picks one.

Measured on this QP shape (7 variables, ~40 rows) on the 2-core development machine: daqp native
6-8 µs, quadprog 11-13 µs, clarabel native ~160 µs, clarabel through qpsolvers ~1,100 µs.  daqp
is the default; clarabel (interior point, robust on degenerate problems) is the fallback.
"""

from __future__ import annotations

from typing import Callable

from reactive_lang.control.qp import QpProblem, QpSolution

SolveFn = Callable[[QpProblem], QpSolution]


def get_solver(name: str) -> SolveFn:
    """The solve function of backend ``name`` (``daqp``, ``clarabel``); ValueError otherwise."""
    if name == "daqp":
        from reactive_lang.control.solvers.daqp_backend import solve
    elif name == "clarabel":
        from reactive_lang.control.solvers.clarabel_backend import solve
    else:
        raise ValueError(f"unknown QP solver {name!r}; available: {', '.join(SOLVERS)}")
    return solve


SOLVERS = ("daqp", "clarabel")
