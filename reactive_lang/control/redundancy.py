"""Stage 2 (eq. 12): redundancy resolution in the null space of the task Jacobian.

    min ½ uᵀ Q_u u + g_uᵀ u   s.t.   J u = J u⁰,  lb <= u <= ub,  lo <= A u <= hi

Parametrised as u = u⁰ + N z with N an orthonormal basis of null(J): J u = J u⁰ holds by
construction, so no degenerate equality rows reach a solver (quadprog and proxqp were seen to
fail on the equality form).  For the 7-DOF arm away from singularities N has one column and the
problem is a scalar quadratic on an interval, solved in closed form (the paper also solved stage 2
in closed form); otherwise a small QP in z.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from reactive_lang.control.qp import QpError, QpProblem

RANK_TOL = 1e-6


@njit(cache=True)
def _null_space(J, tol):
    _, s, vt = np.linalg.svd(J)
    rank = 0
    for v in s:
        if v > tol * max(s[0], 1e-12):
            rank += 1
    return np.ascontiguousarray(vt[rank:].T)


@njit(cache=True)
def _scalar_stage2(u0, n, w, grad, lb, ub, A, lo, hi):
    """Closed form for a one-dimensional null space: minimise along n, clip to every row."""
    hz = 0.0
    gz = 0.0
    for i in range(n.shape[0]):
        hz += w[i] * n[i] * n[i]
        gz += n[i] * grad[i]
    z = -gz / hz
    zl, zh = -np.inf, np.inf
    for i in range(n.shape[0]):  # simple bounds
        d = n[i]
        if abs(d) > 1e-12:
            a, b = (lb[i] - u0[i]) / d, (ub[i] - u0[i]) / d
            zl, zh = max(zl, min(a, b)), min(zh, max(a, b))
    for r in range(A.shape[0]):
        d = 0.0
        e = 0.0
        for j in range(n.shape[0]):
            d += A[r, j] * n[j]
            e += A[r, j] * u0[j]
        if abs(d) > 1e-12:
            a, b = (lo[r] - e) / d, (hi[r] - e) / d
            zl, zh = max(zl, min(a, b)), min(zh, max(a, b))
    zl, zh = min(zl, 0.0), max(zh, 0.0)  # round-off in u⁰'s feasibility
    z = min(max(z, zl), zh)
    return u0 + z * n


def null_space(J: np.ndarray) -> np.ndarray:
    """Orthonormal basis of null(J), shape (n, n - rank), rank by relative singular value."""
    return _null_space(np.ascontiguousarray(J, dtype=np.float64), RANK_TOL)


def resolve(problem: QpProblem, u0: np.ndarray, J: np.ndarray, qd: np.ndarray, qd_max: np.ndarray,
            period: float, solve) -> np.ndarray:
    """Stage-2 solution with Q_u = diag(q̇max⁻²), g_u = Q_u q̇ / T (minimum joint velocity at k+1).

    Args:
        problem: the stage-1 problem (its inequalities are inherited).
        u0: stage-1 solution [rad/s²], shape (n,).
        J: task Jacobian, shape (m, n).
        qd: joint velocity [rad/s]; qd_max: limits [rad/s], shape (n,).
        period: T_s [s].
        solve: QP backend for the multi-dimensional case.

    Returns:
        u with J u = J u⁰ (to round-off) and every stage-1 inequality kept.
    """
    N = null_space(J)
    if N.shape[1] == 0:
        return u0
    w = 1.0 / qd_max**2
    grad = w * u0 + w * qd / period  # cost gradient at u⁰
    if N.shape[1] == 1:
        return _scalar_stage2(u0, N[:, 0].copy(), w, grad, problem.lb, problem.ub,
                              np.ascontiguousarray(problem.A), problem.lo, problem.hi)
    k = N.shape[1]
    E = np.vstack([np.eye(len(u0)), problem.A])
    lo = np.concatenate([problem.lb, problem.lo]) - E @ u0
    hi = np.concatenate([problem.ub, problem.hi]) - E @ u0
    sub = QpProblem(N.T @ (w[:, None] * N) + 1e-12 * np.eye(k), N.T @ grad, np.full(k, -np.inf),
                    np.full(k, np.inf), E @ N, np.minimum(lo, 0.0), np.maximum(hi, 0.0),
                    tuple(f"z{i}" for i in range(k)) + problem.names)
    try:
        return u0 + N @ solve(sub).u
    except QpError:
        return u0
