"""The motion of a point fixed on a link, shared by the rows that constrain such a point (a held
object's centre against a wall, ``wall._sphere_point``; a capsule's nearest point against an
obstacle, ``obstacle.pair_row``).

With o the point's offset from the link frame's origin, in world axes (o = X - p), the point
moves as

    ẋ_X = J_X q̇,   J_X = J_v + J_ω × o,   ẍ_X = J_X u + J̇q̇_v + α × o + ω × (ω × o),

where ω = J_ω q̇ and α = J̇q̇_ω.  Each function works on one frame row ``k`` of the snapshot's
Jacobians ``jac`` (F, 6, n) and drifts ``jdqd`` (F, 6), on scalars, so that a caller's loop keeps
its own order of operations.
"""

from __future__ import annotations

from reactive_lang.jit import njit


@njit(cache=True)
def point_column(jac, k, j, ox, oy, oz):
    """Column ``j`` of J_X = J_v + J_ω × o of frame row ``k``: (x, y, z) [m/rad]."""
    jx, jy, jz = jac[k, 3, j], jac[k, 4, j], jac[k, 5, j]
    return (jac[k, 0, j] + jy * oz - jz * oy,
            jac[k, 1, j] + jz * ox - jx * oz,
            jac[k, 2, j] + jx * oy - jy * ox)


@njit(cache=True)
def point_drift(jdqd, k, wx, wy, wz, ox, oy, oz):
    """ẍ_X at u = 0 of frame row ``k``: J̇q̇_v + α × o + ω × (ω × o) [m/s²], (x, y, z), with
    ω = (wx, wy, wz) [rad/s] the frame's angular velocity."""
    ax, ay, az = jdqd[k, 3], jdqd[k, 4], jdqd[k, 5]
    px, py, pz = wy * oz - wz * oy, wz * ox - wx * oz, wx * oy - wy * ox
    return (jdqd[k, 0] + ay * oz - az * oy + wy * pz - wz * py,
            jdqd[k, 1] + az * ox - ax * oz + wz * px - wx * pz,
            jdqd[k, 2] + ax * oy - ay * ox + wx * py - wy * px)
