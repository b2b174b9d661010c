"""The QP of Algorithm 1: assembled in one thin place, solved by a selectable backend.

Problem form (n variables, m general rows):

    minimise ½ uᵀ H u + fᵀ u   subject to   lb <= u <= ub,   lo <= A u <= hi

Building is separate from solving; a failed solve raises ``QpError`` carrying the problem.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reactive_lang.control.constraints import Rows


@dataclass
class QpProblem:
    """One QP instance (see module docstring); arrays are owned by the instance."""

    H: np.ndarray
    f: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    A: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    names: tuple[str, ...]

    @property
    def size(self) -> tuple[int, int]:
        """(variables, constraints) with the simple bounds counted as rows, as the paper counts."""
        n = self.H.shape[0]
        return n, n + self.A.shape[0]

    def violation(self, u: np.ndarray) -> float:
        """Largest constraint violation of u (0 when feasible)."""
        v = max(float(np.max(self.lb - u, initial=0.0)), float(np.max(u - self.ub, initial=0.0)))
        if self.A.shape[0]:
            Au = self.A @ u
            v = max(v, float(np.max(self.lo - Au, initial=0.0)), float(np.max(Au - self.hi, initial=0.0)))
        return v


@dataclass(slots=True)
class QpSolution:
    """A solve's result.

    Attributes:
        u: the minimiser, shape (n,).
        active: names of the bounds/rows active at the solution.
        solver: backend name.
        iterations: backend iterations (0 where unknown).
    """

    u: np.ndarray
    active: tuple[str, ...]
    solver: str
    iterations: int = 0


class QpError(RuntimeError):
    """A QP could not be solved; carries the problem and the backend's status."""

    def __init__(self, message: str, problem: QpProblem, solver: str, status: object = None):
        super().__init__(f"{solver}: {message}")
        self.problem = problem
        self.solver = solver
        self.status = status


class QpInfeasible(QpError):
    """The backend proved the constraint set empty."""


def assemble(H: np.ndarray, f: np.ndarray, box: Rows, rows: list[Rows]) -> QpProblem:
    """Stack a box (identity rows) and general rows into one problem.

    Args:
        H: cost Hessian, shape (n, n); f: linear cost, shape (n,).
        box: rows with E = identity (the joint bounds), used as simple bounds.
        rows: the other families' rows.
    """
    if rows:
        A = np.vstack([r.E for r in rows])
        lo = np.concatenate([r.lo for r in rows])
        hi = np.concatenate([r.hi for r in rows])
        names = box.names + tuple(n for r in rows for n in r.names)
    else:
        A, lo, hi, names = np.zeros((0, H.shape[0])), np.zeros(0), np.zeros(0), box.names
    return QpProblem(H, f, box.lo.copy(), box.hi.copy(), A, lo, hi, names)
