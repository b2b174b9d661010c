"""Clarabel (interior point) through qpsolvers: slower, robust; the fallback backend."""

from __future__ import annotations

import warnings

import numpy as np
import qpsolvers
from scipy import sparse

from reactive_lang.control.qp import QpError, QpProblem, QpSolution

_ACTIVE_TOL = 1e-7


def solve(problem: QpProblem) -> QpSolution:
    """Solve with clarabel; raise QpError when it returns no solution."""
    A = problem.A
    finite_hi, finite_lo = np.isfinite(problem.hi), np.isfinite(problem.lo)
    G = np.vstack([A[finite_hi], -A[finite_lo]])
    h = np.concatenate([problem.hi[finite_hi], -problem.lo[finite_lo]])
    qp = qpsolvers.Problem(sparse.csc_matrix(problem.H), problem.f, sparse.csc_matrix(G), h,
                           lb=problem.lb, ub=problem.ub)
    with warnings.catch_warnings():  # an infeasible status is reported through QpError instead
        warnings.simplefilter("ignore")
        sol = qpsolvers.solve_problem(qp, solver="clarabel")
    if not sol.found or sol.x is None or not np.all(np.isfinite(sol.x)):
        raise QpError("no solution found", problem, "clarabel", getattr(sol, "extras", None))
    u = np.asarray(sol.x)
    Eu = np.concatenate([u, A @ u])
    flags = (Eu - problem.lower < _ACTIVE_TOL) | (problem.upper - Eu < _ACTIVE_TOL)
    return QpSolution(u, tuple(n for n, a in zip(problem.names, flags) if a), "clarabel")
