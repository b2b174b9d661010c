"""The QP of Algorithm 1: assembled in one thin place, solved by a selectable backend.

Problem form (n variables, m general rows), the simple bounds stacked first:

    minimise ½ uᵀ H u + fᵀ u   subject to   lower <= [I; A] u <= upper

i.e. ``lb = lower[:n] <= u <= ub = upper[:n]`` and ``lo = lower[n:] <= A u <= hi = upper[n:]``.
Building is separate from solving; a failed solve raises ``QpError`` carrying the problem.

``QpLayout`` is the one place stage 1 is assembled: for a fixed set of constraint families it
allocates the problem once and hands each family its block (views into the stacked arrays) to
write every cycle, so a cycle allocates and concatenates nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class QpProblem:
    """One QP instance (see module docstring).

    Args:
        H: cost Hessian, shape (n, n); f: linear cost, shape (n,).
        A: general rows, shape (m, n).
        lower, upper: bounds of [u; A u], shape (n + m,); ±inf where one-sided.
        names: one label per bound/row, length n + m.
    """

    __slots__ = ("H", "f", "A", "lower", "upper", "names")

    def __init__(self, H: np.ndarray, f: np.ndarray, A: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                 names: tuple[str, ...]) -> None:
        self.H, self.f, self.A, self.lower, self.upper, self.names = H, f, A, lower, upper, names

    @classmethod
    def from_parts(cls, H, f, lb, ub, A, lo, hi, names: tuple[str, ...]) -> "QpProblem":
        """Build from separate simple bounds (lb, ub) and row bounds (lo, hi)."""
        return cls(H, f, np.ascontiguousarray(A, dtype=float), np.concatenate([lb, lo]),
                   np.concatenate([ub, hi]), names)

    @property
    def n(self) -> int:
        return self.H.shape[0]

    @property
    def lb(self) -> np.ndarray:
        return self.lower[: self.n]

    @property
    def ub(self) -> np.ndarray:
        return self.upper[: self.n]

    @property
    def lo(self) -> np.ndarray:
        return self.lower[self.n :]

    @property
    def hi(self) -> np.ndarray:
        return self.upper[self.n :]

    @property
    def size(self) -> tuple[int, int]:
        """(variables, constraints) with the simple bounds counted as rows, as the paper counts."""
        return self.n, len(self.lower)

    def copy(self) -> "QpProblem":
        """A copy owning its arrays (a layout's problem is rewritten every cycle)."""
        return QpProblem(self.H.copy(), self.f.copy(), self.A.copy(), self.lower.copy(), self.upper.copy(),
                         self.names)

    def violation(self, u: np.ndarray) -> float:
        """Largest constraint violation of u (0 when feasible)."""
        Eu = np.concatenate([u, self.A @ u])
        return max(float(np.max(self.lower - Eu, initial=0.0)), float(np.max(Eu - self.upper, initial=0.0)))


def elastic(problem: QpProblem, weights: np.ndarray) -> tuple[QpProblem, np.ndarray]:
    """The problem with its soft rows made elastic: one slack per row of weight w > 0,

        minimise ½ uᵀHu + fᵀu + ½ Σ w_j (s_j / |E_j|)²   s.t.  lo_j <= E_j u + s_j <= hi_j,

    the rows of weight 0 and the simple bounds kept hard.  Always feasible when the hard part is;
    its solution violates the soft rows as little as their weights allow (rows normalised by |E_j|,
    so a slack costs the same per unit of u whatever the row's units).

    Args:
        problem: the original problem (n variables, m rows).
        weights: per general row, shape (m,): 0 hard, > 0 soft (free rows, ±inf both sides, get no slack).

    Returns:
        (a problem over [u (n); s (k)] with slack bounds labelled ``slack:<row>``, the indices of
        the k soft rows among the general rows, in slack order).
    """
    n, m = problem.n, problem.A.shape[0]
    bounded = np.isfinite(problem.lo) | np.isfinite(problem.hi)  # free rows need no slack
    soft = np.flatnonzero((weights > 0) & bounded)
    k = len(soft)
    norms = np.maximum(np.linalg.norm(problem.A[soft], axis=1), 1e-3)  # a (near-)zero row: no 1e20 weights
    H = np.zeros((n + k, n + k))
    H[:n, :n] = problem.H
    H[n:, n:] = np.diag(weights[soft] / norms**2)
    A = np.zeros((m, n + k))
    A[:, :n] = problem.A
    A[soft, n + np.arange(k)] = 1.0
    names = problem.names[:n] + tuple(f"slack:{problem.names[n + j]}" for j in soft) + problem.names[n:]
    return QpProblem.from_parts(H, np.concatenate([problem.f, np.zeros(k)]),
                                np.concatenate([problem.lb, np.full(k, -np.inf)]),
                                np.concatenate([problem.ub, np.full(k, np.inf)]), A, problem.lo, problem.hi,
                                names), soft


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
    """A QP could not be solved; carries (a copy of) the problem and the backend's status."""

    def __init__(self, message: str, problem: QpProblem, solver: str, status: object = None):
        super().__init__(f"{solver}: {message}")
        self.problem = problem.copy()
        self.solver = solver
        self.status = status


class QpInfeasible(QpError):
    """The backend proved the constraint set empty."""


@dataclass(slots=True)
class Block:
    """One family's rows inside a layout: ``lo <= E u <= hi``, views of the stacked arrays.

    Attributes:
        E: shape (rows, n); lo, hi: shape (rows,).
    """

    E: np.ndarray
    lo: np.ndarray
    hi: np.ndarray


class QpLayout:
    """Stage-1 problem storage for a fixed list of constraint families.

    Args:
        n: number of variables.
        box_names: labels of the n simple bounds (written through ``box``).
        families: (row labels) per general-row family, in order.
    """

    def __init__(self, n: int, box_names: tuple[str, ...], families: list[tuple[str, ...]]) -> None:
        m = sum(len(names) for names in families)
        A = np.zeros((m, n))
        lower, upper = np.full(n + m, -np.inf), np.full(n + m, np.inf)
        names = tuple(box_names) + tuple(label for fam in families for label in fam)
        self.problem = QpProblem(np.zeros((n, n)), np.zeros(n), A, lower, upper, names)
        self.box = Block(np.eye(n), lower[:n], upper[:n])
        self.blocks = []
        start = 0
        for fam in families:
            stop = start + len(fam)
            self.blocks.append(Block(A[start:stop], lower[n + start : n + stop], upper[n + start : n + stop]))
            start = stop
