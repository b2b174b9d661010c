"""Helpers for the motion-semantics tests (issue 16): run a program, measure from the log."""

from pathlib import Path

import numpy as np

from conftest import run_source

ROOT = Path(__file__).resolve().parents[1]
#: Every move starts from here (the first statement of each program brings the arm to it).
START = "MoveTo pose(0.40, 0.0, 0.40);\n"


def run_log(source: str, scenario=None):
    """(result, log arrays) of a headless run without camera."""
    session, result, _ = run_source(source, scenario, camera=False)
    return result, session.log.arrays()


def rows(a: dict, statement: int) -> np.ndarray:
    """Boolean mask of the log rows of one statement."""
    return a["statement"] == statement


def speeds(a: dict, statement: int, key: str = "tcp_pos") -> np.ndarray:
    """|ṗ| of a logged position over one statement [m/s], central differences."""
    m = rows(a, statement)
    return np.linalg.norm(np.gradient(a[key][m], a["t"][m], axis=0), axis=1)


def accelerations(a: dict, statement: int, key: str = "tcp_pos") -> np.ndarray:
    """|p̈| of a logged position over one statement [m/s²]."""
    m = rows(a, statement)
    t = a["t"][m]
    return np.linalg.norm(np.gradient(np.gradient(a[key][m], t, axis=0), t, axis=0), axis=1)


def chord_deviation(a: dict, statement: int, start: np.ndarray, target: np.ndarray) -> float:
    """Largest distance of the measured TCP from the segment start-target [m]."""
    p = a["tcp_pos"][rows(a, statement)]
    d = np.asarray(target, float) - start
    length = float(np.linalg.norm(d))
    u = d / length
    rel = p - start
    along = np.clip(rel @ u, 0.0, length)
    return float(np.max(np.linalg.norm(rel - np.outer(along, u), axis=1)))


def overshoot(a: dict, statement: int, start: np.ndarray, target: np.ndarray) -> float:
    """How far the measured TCP went past the target along the move's direction [m] (<= 0: none)."""
    p = a["tcp_pos"][rows(a, statement)]
    d = np.asarray(target, float) - start
    length = float(np.linalg.norm(d))
    return float(np.max((p - start) @ (d / length)) - length)
