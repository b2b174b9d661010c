"""Constraint families.  Each returns its QP part as two-sided rows ``lo <= E u <= hi`` (``Rows``).

Every family reads the cycle's ``RowContext`` (one kinematics snapshot, nothing recomputed) and
owns nothing else; the QP is assembled from the rows in ``control/qp.py``.

Per-cycle value types in the control path (``Rows``, ``Snapshot``, ``Command``, ...) are slotted
dataclasses, not frozen ones: a frozen ``__init__`` costs about 0.1 µs per field, some 10 µs a
cycle in all.  They are treated as immutable all the same.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from reactive_lang.robot.model import Snapshot


@dataclass(slots=True)
class Rows:
    """Two-sided linear rows on the joint accelerations u [rad/s²].

    Attributes:
        E: shape (m, n).
        lo, hi: shape (m,); ±inf for a one-sided row.
        names: one label per row (for diagnostics and the active set).
        margins: name -> current margin of the constrained quantity (SI units, >= 0 inside).
        recoverable: False when a robust bound could not be kept from the current state.
    """

    E: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    names: tuple[str, ...]
    margins: dict[str, float] = field(default_factory=dict)
    recoverable: bool = True


@dataclass(slots=True)
class RowContext:
    """What a constraint may read in one cycle.

    Attributes:
        snapshot: the robot's kinematics and dynamics at (q_k, q̇_k).
        period: control period T_s [s].
        nominal: uncertainty bounds set to zero (``--nominal`` / ``\\nominal``).
        features: measured image features and rates (None when no camera).
        tracking: measured minus commanded position of each frame [m] (position mode: the axis
            controller's tracking error, e.g. its deflection under a push), or None.
    """

    snapshot: Snapshot
    period: float
    nominal: bool = False
    features: object | None = None
    tracking: dict[str, np.ndarray] | None = None


class Constraint(Protocol):
    """A constraint family instance: ``rows(ctx)`` gives its QP part for this cycle."""

    name: str

    def rows(self, ctx: RowContext) -> Rows: ...
