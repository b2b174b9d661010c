"""Small dense helpers for 3-vectors, where numpy's generic routines cost more than the arithmetic."""

from __future__ import annotations

import math

import numpy as np

from reactive_lang.jit import njit


@njit(cache=True)
def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two 3-vectors, shape (3,); callable from numba kernels and Python
    (``np.cross`` costs ~15-20 µs a call in its generic form, this ~1 µs)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


@njit(cache=True)
def rotation_angle(a: np.ndarray, b: np.ndarray) -> float:
    """Angle [rad] of the rotation a bᵀ between two rotation matrices (3, 3), in [0, π]: the norm
    of its rotation vector, from atan2(|vee(R - Rᵀ)|/2, (tr R - 1)/2), accurate at 0 and near π."""
    R = a @ b.T
    wx, wy, wz = R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]
    s = 0.5 * np.sqrt(wx * wx + wy * wy + wz * wz)
    return float(math.atan2(s, 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)))


def axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix (3, 3) of ``angle`` [rad] about the unit vector ``axis`` (3,) (Rodrigues)."""
    x, y, z = axis
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)
