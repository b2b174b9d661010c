"""A run as the page shows it: the log's arrays (docs/contracts.md keys), the summary's statements,
events and walls, and the series the plots draw (TCP speed, joint-speed ratio, margins).

Built from files (``RunData.load``: ``rlang view``) or from a running session's recorder
(``RunData.from_arrays``: the live page).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from reactive_lang.control.active import active_labels
from reactive_lang.control.constraints.wall import wall_margin

#: A frame closer than this to a wall turns the wall red on the page [m].
NEAR_WALL_M = 0.005
#: A joint closer than this to a position limit is listed as near it [rad].
NEAR_JOINT_RAD = 0.05
#: A joint speed above this share of its limit is listed as near it.
NEAR_SPEED_RATIO = 0.9
#: The ball's image closer than this to the clear view's border is listed as near it [px].
NEAR_IMAGE_PX = 10.0


class RunFileError(ValueError):
    """The run to view is missing or unreadable (``rlang view`` exits 2)."""


@dataclass
class Wall:
    """A declared wall (``summary["walls"]``): ``axis`` ``side`` ``value`` [m] on ``frames``,
    declared by the log's ``statements`` (indices); a slanted one's unit world ``normal`` (3,):
    the half-space ``normal·p side value``."""

    axis: str
    side: str
    value: float
    frames: tuple[str, ...]
    statements: tuple[int, ...]
    normal: tuple[float, float, float] | None = None

    @property
    def label(self) -> str:
        if self.normal is not None:
            n = ", ".join(f"{c:.3g}" for c in self.normal)
            return f"wall ({n})·p{self.side}{self.value:.3g} ({', '.join(self.frames)})"
        return f"\\{self.axis}-wall{self.side}{self.value:g} ({', '.join(self.frames)})"

    def margins(self, a: dict) -> np.ndarray:
        """The smallest margin [m] of its frames per row (K,), NaN in rows of other statements."""
        m = np.min([wall_margin(self.axis, self.side, self.value, a[f"{f}_pos"], self.normal) for f in self.frames],
                   axis=0)
        return np.where(np.isin(a["statement"], self.statements), m, np.nan)


@dataclass
class RunData:
    """What the page shows of one run.

    Attributes:
        a: the log's arrays (at least ``t``, ``q``, ``tcp_pos``, ``elbow_pos``, ``tcp_ref``,
            ``statement``, ``status``, ``ball_pos``).
        statements: the summary's statements (``kind``, ``line``, ``text``, ``status``, ...).
        events: the summary's events (``t``, ``kind``, ``detail``).
        walls: the declared walls.
        robot: the robot's name or profile path (None: not recorded, the default arm).
        scenario: the scenario's file (``<built-in default>`` or None: the built-in one).
    """

    a: dict
    statements: list[dict] = field(default_factory=list)
    events: list[dict] = field(default_factory=list)
    walls: list[Wall] = field(default_factory=list)
    robot: str | None = None
    scenario: str | None = None

    REQUIRED = ("t", "q", "tcp_pos", "elbow_pos", "tcp_ref", "statement", "status", "ball_pos")

    @classmethod
    def load(cls, run: str | Path) -> "RunData":
        """A run's ``log.npz`` (with the ``summary.json`` beside it, when there is one), or a
        folder holding both.

        Raises:
            RunFileError: no log there, or not a log.
        """
        path = Path(run)
        log = path / "log.npz" if path.is_dir() else path
        if not log.is_file():
            raise RunFileError(f"{run}: no run log there (a log.npz, or a folder holding log.npz)")
        try:
            with np.load(log, allow_pickle=False) as npz:
                a = {k: npz[k] for k in npz.files}
        except (OSError, ValueError) as exc:
            raise RunFileError(f"{log}: not a run log: {exc}") from None
        missing = [k for k in cls.REQUIRED if k not in a]
        if missing:
            raise RunFileError(f"{log}: not a run log: missing {', '.join(missing)}")
        if len(a["t"]) == 0:
            raise RunFileError(f"{log}: the log has no rows")
        summary_path = log.with_name("summary.json")
        summary = {}
        if summary_path.is_file():
            try:
                summary = json.loads(summary_path.read_text(encoding="utf-8"))
            except (OSError, ValueError) as exc:
                raise RunFileError(f"{summary_path}: not a summary: {exc}") from None
        return cls.from_summary(a, summary)

    @classmethod
    def from_summary(cls, a: dict, summary: dict) -> "RunData":
        """From a log's arrays and a summary dict (``Session.summary``; {} when there is none)."""
        walls = [Wall(w["axis"], w["side"], float(w["value"]), tuple(w["frames"]), tuple(w["statements"]),
                      tuple(w["normal"]) if w.get("normal") is not None else None)
                 for w in summary.get("walls") or []]
        return cls(a, list(summary.get("statements") or []), list(summary.get("events") or []), walls,
                   summary.get("robot"), summary.get("scenario"))

    @property
    def rows(self) -> int:
        return len(self.a["t"])

    def row_at(self, t: float) -> int:
        """The last row at or before time ``t`` [s]."""
        return int(np.clip(np.searchsorted(self.a["t"], t, side="right") - 1, 0, self.rows - 1))

    def tcp_speed(self) -> np.ndarray:
        """|TCP velocity| [m/s] per row, from the logged positions."""
        t, p = self.a["t"], self.a["tcp_pos"]
        if len(t) < 2:
            return np.zeros(len(t))
        return np.linalg.norm(np.gradient(p, t, axis=0), axis=1)

    def joint_speed_ratio(self, qd_max: np.ndarray) -> np.ndarray:
        """max_i |qd_i| / qd_max_i per row (1: a joint at its velocity limit)."""
        return np.max(np.abs(self.a["qd"]) / qd_max, axis=1) if "qd" in self.a else np.zeros(self.rows)

    def statement_label(self, row: int) -> str:
        """``line N Kind: status`` of the statement that ran at ``row``."""
        i = int(self.a["statement"][row])
        if 0 <= i < len(self.statements):
            s = self.statements[i]
            return f"line {s['line']} {s['kind']}: {s['status']}"
        return f"statement {i}"

    def active_at(self, row: int, joint_names: tuple[str, ...]) -> list[str] | None:
        """The constraint rows active at the stage-1 solution of ``row``'s cycle, as the controller
        reported them (the log's ``active_rows``, ``control.active.active_labels``; walls by their
        labels); None for a log without the key.

        Args:
            row: the log's row.
            joint_names: the joints' names (n,).
        """
        if "active_rows" not in self.a:
            return None
        return active_labels(self.a["active_rows"][row], joint_names, tuple(w.label for w in self.walls))

    def near_at(self, row: int, q_min: np.ndarray, q_max: np.ndarray, qd_max: np.ndarray,
                joint_names: tuple[str, ...]) -> list[str]:
        """What the log's measurements say was held or near its bound at ``row`` (derived, beside
        the rows the controller reports active, ``active_at``): ``\\visibility`` active
        (``visibility_active``), the ball's image margin (``image_margin_true_px``) under
        ``NEAR_IMAGE_PX``, joints within ``NEAR_JOINT_RAD`` of a position limit, and joints above
        ``NEAR_SPEED_RATIO`` of their speed limit.  The walls are listed apart (``NEAR_WALL_M``).

        Args:
            row: the log's row.
            q_min, q_max, qd_max: the robot's limits (n,) [rad], [rad/s].
            joint_names: the joints' names (n,).

        Returns:
            One description per item, empty when nothing is near.
        """
        a = self.a
        out = []
        if "visibility_active" in a and bool(a["visibility_active"][row]):
            out.append("\\visibility active")
        if "image_margin_true_px" in a:
            m = float(a["image_margin_true_px"][row])
            if np.isfinite(m) and m < NEAR_IMAGE_PX:
                out.append(f"image margin {m:.1f} px")
        q = np.asarray(a["q"][row], dtype=float)
        for i, name in enumerate(joint_names):
            gap = min(q[i] - q_min[i], q_max[i] - q[i])
            if gap < NEAR_JOINT_RAD:
                out.append(f"{name} {np.degrees(gap):.1f}° from its limit")
        if "qd" in a:
            ratio = np.abs(np.asarray(a["qd"][row], dtype=float)) / qd_max
            out += [f"{joint_names[i]} speed {100 * ratio[i]:.0f}% of its limit"
                    for i in np.flatnonzero(ratio > NEAR_SPEED_RATIO)]
        return out
