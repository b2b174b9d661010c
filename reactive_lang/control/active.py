"""Which constraint rows were active at a stage-1 solution, as one bit mask per constraint family:
``Command.active_rows`` and the log's ``active_rows`` (docs/contracts.md).

Plain Python and NumPy (no MuJoCo, no numba), so the log's schema and the browser view can read
the columns without loading the controller.
"""

from __future__ import annotations

import numpy as np

#: The constraint families of ``Command.active_rows`` (and the log's ``active_rows``), one column
#: each, in this order.  ``joint`` is the joint box (the simple bounds: position, velocity and
#: acceleration of each joint), ``path_progress`` the row of ``Controller._keep_path``; a family
#: named ``distance_*`` goes to ``distance``, any family not listed to ``other``.
ACTIVE_FAMILIES = ("joint", "torque", "task_velocity", "task_acceleration", "walls", "visibility", "sight",
                   "distance", "path_progress", "other")
#: Bits per column of ``active_rows``: a family's rows past the 31st share bit 30.
ACTIVE_BITS = 31


def active_column(family: str) -> int:
    """The ``ACTIVE_FAMILIES`` column of the family named ``family``."""
    if family in ACTIVE_FAMILIES:
        return ACTIVE_FAMILIES.index(family)
    return ACTIVE_FAMILIES.index("distance" if family.startswith("distance") else "other")


def row_bits(box_names: tuple[str, ...], families) -> dict[str, tuple[int, int]]:
    """Row label -> (``ACTIVE_FAMILIES`` column, bit): the box's rows in ``joint``, each family's
    rows in its column, bit j for its j-th row (``families``: the
    ``Constraint`` families, each with its ``name`` and row ``names``)."""
    bits = {name: (0, min(j, ACTIVE_BITS - 1)) for j, name in enumerate(box_names)}
    bits["path_progress"] = (active_column("path_progress"), 0)
    for f in families:
        col = active_column(f.name)
        for j, name in enumerate(f.names):
            bits.setdefault(name, (col, min(j, ACTIVE_BITS - 1)))
    return bits


def active_masks(active: tuple[str, ...], bits: dict[str, tuple[int, int]]) -> np.ndarray:
    """The active rows ``active`` (labels) as one bit mask per ``ACTIVE_FAMILIES`` column, shape
    (len(ACTIVE_FAMILIES),) int64; a label ``bits`` does not know sets bit 0 of ``other``."""
    masks = np.zeros(len(ACTIVE_FAMILIES), dtype=np.int64)
    other = (len(ACTIVE_FAMILIES) - 1, 0)
    for name in active:
        col, bit = bits.get(name, other)
        masks[col] |= 1 << bit
    return masks


#: The task rows' axes, in the order of a task family's rows.
TASK_AXES = ("x", "y", "z", "rx", "ry", "rz")
#: The visibility family's rows: the image's four borders.
IMAGE_BORDERS = ("e-", "e+", "f-", "f+")


def bits_of(mask: int) -> list[int]:
    """The set bits of ``mask``, lowest first."""
    return [j for j in range(ACTIVE_BITS) if int(mask) >> j & 1]


def active_labels(masks: np.ndarray, joint_names: tuple[str, ...], wall_labels: tuple[str, ...] = ()) -> list[str]:
    """The active rows of one log row's ``active_rows`` ``masks`` (len(ACTIVE_FAMILIES),), in words.

    Args:
        masks: one bit mask per ``ACTIVE_FAMILIES`` column (a negative one: not recorded, skipped).
        joint_names: the robot's joints (the joint box's and torque rows' bits).
        wall_labels: the run's declared walls, in the order of the summary's ``walls`` (the log's
            ``walls`` bit k is its k-th declared wall).

    Returns:
        One label per active row, family by family (``joint4 bound``, ``TCP speed z``, a wall's label).
    """
    def name(seq, j, fallback):
        return seq[j] if j < len(seq) else f"{fallback} {j + 1}"

    words = {
        "joint": lambda j: f"{name(joint_names, j, 'joint')} bound",
        "torque": lambda j: f"{name(joint_names, j, 'joint')} torque",
        "task_velocity": lambda j: f"TCP speed {name(TASK_AXES, j, 'row')}",
        "task_acceleration": lambda j: f"TCP acceleration {name(TASK_AXES, j, 'row')}",
        "walls": lambda j: name(wall_labels, j, "wall"),
        "visibility": lambda j: f"image border {name(IMAGE_BORDERS, j, 'row')}",
        "sight": lambda j: f"line of sight (row {j + 1})",
        "distance": lambda j: "\\distance",
        "path_progress": lambda j: "path kept (progress slowed)",
        "other": lambda j: "another row",
    }
    out: list[str] = []
    for family, mask in zip(ACTIVE_FAMILIES, masks):
        if mask > 0:
            out += [words[family](j) for j in bits_of(mask)]
    return out
