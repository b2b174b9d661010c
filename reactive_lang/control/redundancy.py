"""Stage 2 (eq. 12): redundancy resolution in the null space of the task Jacobian.

    min ½ uᵀ Q_u u + g_uᵀ u   s.t.   J u = J u⁰,  lb <= u <= ub,  lo <= A u <= hi

Parametrised as u = u⁰ + N z with N an orthonormal basis of null(J): J u = J u⁰ holds by
construction, so no degenerate equality rows reach a solver (quadprog and proxqp were seen to
fail on the equality form).  For the 7-DOF arm away from singularities N has one column and the
problem is a scalar quadratic on an interval, solved in closed form (the paper also solved stage 2
in closed form); otherwise a small QP in z.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from reactive_lang.control.qp import QpError, QpProblem
from reactive_lang.jit import njit

RANK_TOL = 1e-6


class Stage2Status(IntEnum):
    """How stage 2 ended."""

    OK = 0  #: solved
    FAILED = 1  #: the stage-2 QP failed; the stage-1 solution u⁰ is used unchanged
    NO_NULL_SPACE = 2  #: skipped: the task leaves no null space (a 6-DOF arm on a 6-D task, or a
    #: redundant arm's Jacobian of full column rank); u⁰ is used unchanged


@dataclass(slots=True)
class Stage2Result:
    """Stage 2's answer.

    Attributes:
        u: the joint acceleration to command [rad/s²], shape (n,) (u⁰ when the solve failed).
        status: ``Stage2Status``.
        reason: why it failed ('' when OK).
    """

    u: np.ndarray
    status: Stage2Status = Stage2Status.OK
    reason: str = ""


@njit(cache=True)
def _det(M):
    """Determinant by Gaussian elimination with partial pivoting (M is overwritten)."""
    n = M.shape[0]
    det = 1.0
    for k in range(n):
        p = k
        for i in range(k + 1, n):
            if abs(M[i, k]) > abs(M[p, k]):
                p = i
        if M[p, k] == 0.0:
            return 0.0
        if p != k:
            for j in range(n):
                M[k, j], M[p, j] = M[p, j], M[k, j]
            det = -det
        det *= M[k, k]
        for i in range(k + 1, n):
            factor = M[i, k] / M[k, k]
            for j in range(k + 1, n):
                M[i, j] -= factor * M[k, j]
    return det


@njit(cache=True)
def _null_space(J, tol):
    """Basis of null(J) (columns), rank by singular values relative to the largest.

    Fast path for an m × (m+1) Jacobian: the cofactor vector c_i = (-1)^i det(J without column i)
    satisfies J c = 0 and ‖c‖ = σ_1⋯σ_m, so σ_m/σ_1 >= ‖c‖/‖J‖_F^(m+1) (as σ_1 <= ‖J‖_F); when that
    lower bound clears ``tol`` the rank is surely m and c/‖c‖ spans the null space.  Otherwise (near a
    singularity) the SVD decides.  The SVD alone costs ~8 µs a cycle, the cofactors ~1 µs.
    """
    m, n = J.shape
    if n == m + 1:
        c = np.empty(n)
        minor = np.empty((m, m))
        for i in range(n):
            for r in range(m):
                col = 0
                for j in range(n):
                    if j != i:
                        minor[r, col] = J[r, j]
                        col += 1
            c[i] = (-1.0) ** i * _det(minor)
        norm2 = frob2 = 0.0  # sums in numba's np.sum order (numpy's own sums pairwise)
        for i in range(n):
            norm2 += c[i] * c[i]
        for r in range(m):
            for j in range(n):
                frob2 += J[r, j] * J[r, j]
        norm_c, frob = math.sqrt(norm2), math.sqrt(frob2)
        if frob > 0.0 and norm_c > tol * frob ** n:
            return (c / norm_c).reshape(n, 1)
    _, s, vt = np.linalg.svd(J)
    rank = 0
    for v in s:
        if v > tol * max(s[0], 1e-12):
            rank += 1
    return np.ascontiguousarray(vt[rank:].T)


@njit(cache=True)
def _scalar_stage2(u0, n, qd, qd_max, T, lower, upper, A):
    """Closed form for a one-dimensional null space: minimise along n, clip to every row.

    Args:
        u0: stage-1 solution (dofs,); n: the null-space direction (dofs,); qd, qd_max: (dofs,).
        T: period [s].
        lower, upper: (dofs + rows,) the simple bounds, then the rows' (the ``QpProblem``'s).
        A: (rows, dofs) the stage-1 rows.

    Returns:
        u⁰ + z n, shape (dofs,).
    """
    dofs = n.shape[0]
    hz = 0.0
    gz = 0.0
    for i in range(dofs):  # Q_u = diag(q̇max⁻²), gradient at u⁰: Q_u (u⁰ + q̇ / T)
        w = 1.0 / (qd_max[i] * qd_max[i])
        hz += w * n[i] * n[i]
        gz += n[i] * w * (u0[i] + qd[i] / T)
    z = -gz / hz
    zl, zh = -np.inf, np.inf
    for i in range(dofs):  # simple bounds
        d = n[i]
        if abs(d) > 1e-12:
            a, b = (lower[i] - u0[i]) / d, (upper[i] - u0[i]) / d
            zl, zh = max(zl, min(a, b)), min(zh, max(a, b))
    for r in range(A.shape[0]):
        d = 0.0
        e = 0.0
        for j in range(dofs):
            d += A[r, j] * n[j]
            e += A[r, j] * u0[j]
        if abs(d) > 1e-12:
            a, b = (lower[dofs + r] - e) / d, (upper[dofs + r] - e) / d
            zl, zh = max(zl, min(a, b)), min(zh, max(a, b))
    zl, zh = min(zl, 0.0), max(zh, 0.0)  # round-off in u⁰'s feasibility
    z = min(max(z, zl), zh)
    return u0 + z * n


def null_space(J: np.ndarray) -> np.ndarray:
    """Orthonormal basis of null(J), shape (n, n - rank), rank by relative singular value."""
    return _null_space(np.ascontiguousarray(J, dtype=np.float64), RANK_TOL)


def resolve(problem: QpProblem, u0: np.ndarray, J: np.ndarray, qd: np.ndarray, qd_max: np.ndarray,
            period: float, solve) -> Stage2Result:
    """Stage-2 solution with Q_u = diag(q̇max⁻²), g_u = Q_u q̇ / T (minimum joint velocity at k+1).

    Args:
        problem: the stage-1 problem (its inequalities are inherited).
        u0: stage-1 solution [rad/s²], shape (n,).
        J: task Jacobian, shape (m, n).
        qd: joint velocity [rad/s]; qd_max: limits [rad/s], shape (n,).
        period: T_s [s].
        solve: QP backend for the multi-dimensional case.

    Returns:
        u with J u = J u⁰ (to round-off) and every stage-1 inequality kept; u⁰ with status
        ``NO_NULL_SPACE`` when J has no null space (n <= m: a 6-DOF arm, skipped before any
        factorisation); or, when the stage-2 QP fails, u⁰ with status ``FAILED`` and the
        solver's message.
    """
    if J.shape[1] <= J.shape[0]:  # no more joints than task coordinates: nothing to resolve
        return Stage2Result(u0, Stage2Status.NO_NULL_SPACE)
    N = null_space(J)
    if N.shape[1] == 0:
        return Stage2Result(u0, Stage2Status.NO_NULL_SPACE)
    if N.shape[1] == 1:
        return Stage2Result(_scalar_stage2(u0, N[:, 0].copy(), qd, qd_max, period, problem.lower, problem.upper,
                                           problem.A))
    k = N.shape[1]
    w = 1.0 / qd_max**2
    grad = w * u0 + w * qd / period  # cost gradient at u⁰
    E = np.vstack([np.eye(len(u0)), problem.A])
    Eu0 = E @ u0
    sub = QpProblem.from_parts(N.T @ (w[:, None] * N) + 1e-12 * np.eye(k), N.T @ grad, np.full(k, -np.inf),
                               np.full(k, np.inf), E @ N, np.minimum(problem.lower - Eu0, 0.0),
                               np.maximum(problem.upper - Eu0, 0.0), tuple(f"z{i}" for i in range(k)) + problem.names)
    try:
        return Stage2Result(u0 + N @ solve(sub).u)
    except QpError as exc:
        return Stage2Result(u0, Stage2Status.FAILED, f"stage 2 failed ({exc}); stage-1 solution used")
