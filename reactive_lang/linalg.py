"""Small dense helpers for 3-vectors, where numpy's generic routines cost more than the arithmetic."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two 3-vectors, shape (3,); callable from numba kernels and Python
    (``np.cross`` costs ~15-20 µs a call in its generic form, this ~1 µs)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])
