"""daqp (dual active set, the qpOASES family) through its native API."""

from __future__ import annotations

import daqp
import numpy as np

from reactive_lang.control.qp import QpError, QpInfeasible, QpProblem, QpSolution

_BIG = 1e20  # daqp takes finite bounds; ±inf rows become ±1e20 (never active)


def solve(problem: QpProblem) -> QpSolution:
    """Solve with daqp; raise QpInfeasible / QpError on failure."""
    upper = np.minimum(problem.upper, _BIG)
    lower = np.maximum(problem.lower, -_BIG)
    x, _, flag, info = daqp.solve(problem.H, problem.f, problem.A, upper, lower)
    if flag == -1:
        raise QpInfeasible("constraints are infeasible", problem, "daqp", flag)
    if flag < 1:
        raise QpError(f"exit flag {flag}", problem, "daqp", flag)
    names = problem.names
    active = tuple([names[i] for i in info["lam"].nonzero()[0].tolist()])  # 4x faster than a genexpr
    return QpSolution(np.asarray(x), active, "daqp", info["iterations"])
