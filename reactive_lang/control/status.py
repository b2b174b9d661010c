"""The status of a control cycle, apart from the controller so that what only reads it (the
statement runners, the language layer that loads them) does not load the controller's libraries."""

from __future__ import annotations

from enum import IntEnum


class Status(IntEnum):
    """Cycle status, ordered by severity (a command reports the worst that applied)."""

    OK = 0
    OTG_FALLBACK = 1  #: Ruckig failed; braking reference used
    SOLVER_FALLBACK = 2  #: primary QP backend failed; the fallback backend solved it
    UNRECOVERABLE = 3  #: a robust constraint could not be kept from the current state
    SAFE_STOP = 4  #: no QP solution; maximum-deceleration stop
    INVALID_INPUT = 5  #: NaN/inf in the measurement; stop on the last finite data
