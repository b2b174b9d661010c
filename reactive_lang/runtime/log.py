"""The run log (one row per control cycle) and the run summary, written atomically.

Keys and shapes are the DESIGN.md contract; keys may be added, never renamed.  Rows are kept in
fixed-size chunks (no per-cycle reallocation); ``write_npz`` writes to a temporary file in the
same directory and renames it, so a crash never leaves a half-written log.  An output is a
regular file or does not exist yet (`output_problem`): the rename never replaces a device, a
FIFO or a socket.  A write that fails (a full disk) raises `OutputWriteError`, one line naming
the file and the cause, and the previous file is kept.
"""

from __future__ import annotations

import json
import os
import stat
import tempfile
from pathlib import Path
from typing import Callable

import numpy as np

from reactive_lang.control.active import ACTIVE_FAMILIES
from reactive_lang.inputs import file_kind

def schema(nq: int = 7, objects: int = 1) -> dict[str, tuple[int, ...]]:
    """key -> per-row shape, for a robot of ``nq`` joints in a scene of ``objects`` objects."""
    return {
        "t": (), "q": (nq,), "qd": (nq,), "u": (nq,), "tau": (nq,), "tau_applied": (nq,),
        "tcp_pos": (3,), "tool_pos": (3,), "tcp_quat": (4,), "elbow_pos": (3,), "tcp_ref": (3,),
        "features": (2,), "features_true": (2,), "f_ext_est": (6,), "f_ext_true": (6,),
        "qp_time_us": (), "cycle_time_us": (), "status": (), "ball_pos": (3,), "object_pos": (objects, 3),
        "object_quat": (objects, 4), "object_pos_est": (objects, 3),
        "statement": (), "image_margin_true_px": (), "visibility_active": (), "ball_occluded_true": (),
        "silhouette": (4,), "silhouette_true": (4,),
        "tcp_pos_steps_min": (3,), "tcp_pos_steps_max": (3,), "elbow_pos_steps_min": (3,),
        "elbow_pos_steps_max": (3,), "q_steps_min": (nq,), "q_steps_max": (nq,), "qd_steps_absmax": (nq,),
        "wall_margin_steps_m": (), "gripper_width": (), "active_rows": (len(ACTIVE_FAMILIES),), "held": (),
    }


#: The default arm's schema (7 joints, the ball).
SCHEMA = schema()
INT_KEYS = {"status", "statement", "visibility_active", "ball_occluded_true", "active_rows", "held"}
CHUNK = 4096


class RunLog:
    """Append-only per-cycle log.

    Full chunks (4096 cycles, ~16 s of simulated time, ~1.3 MB) stay in memory, or, with
    ``spill_dir``, are written there as they fill and read back (memory-mapped) only when the log
    is requested: memory then stays flat however long the run.

    Args:
        spill_dir: directory for full chunks (None: keep them in memory).
        nq: the robot's joint count (the joint keys' width).
        objects: how many objects the scene has (``object_pos``'s width).
    """

    def __init__(self, spill_dir: str | Path | None = None, nq: int = 7, objects: int = 1) -> None:
        self.schema = schema(nq, objects)
        self._chunks: dict[str, list[np.ndarray]] = {k: [] for k in self.schema}
        self._n = 0  # rows in the last chunk
        self.rows = 0
        self._spill = Path(spill_dir) if spill_dir is not None else None
        self._spilled = 0
        if self._spill is not None:
            self._spill.mkdir(parents=True, exist_ok=True)
        self._new_chunk()

    def _new_chunk(self) -> None:
        if self._spill is not None and self._chunks["t"]:
            for k in self.schema:  # the full chunk goes to disk, its memory is released
                np.save(self._spill / f"{k}.{self._spilled}.npy", self._chunks[k][-1])
                self._chunks[k][-1] = np.load(self._spill / f"{k}.{self._spilled}.npy", mmap_mode="r")
            self._spilled += 1
        for k, shape in self.schema.items():
            self._chunks[k].append(np.full((CHUNK, *shape), -1 if k in INT_KEYS else np.nan,
                                           dtype=np.int32 if k in INT_KEYS else np.float64))
        self._n = 0

    def append(self, **row) -> None:
        """Add one cycle; missing keys stay NaN (or -1 for integer keys)."""
        if self._n == CHUNK:
            self._new_chunk()
        i = self._n
        for k, v in row.items():
            self._chunks[k][-1][i] = v
        self._n += 1
        self.rows += 1

    def amend(self, **row) -> None:
        """Set keys of the last row (what is known only after its cycle: the physics steps')."""
        for k, v in row.items():
            self._chunks[k][-1][self._n - 1] = v

    def column(self, key: str, start: int = 0) -> np.ndarray:
        """Rows ``start``.. of one key, shape (K - start, *shape); only the chunks they lie in are read."""
        parts = self._chunks[key]
        first = min(start // CHUNK, len(parts) - 1)
        rows = parts[first:-1] + [parts[-1][: self._n]]
        return np.concatenate(rows)[start - first * CHUNK:]

    def arrays(self, start: int = 0) -> dict[str, np.ndarray]:
        """Every key's rows ``start``.. (the whole log by default)."""
        return {k: self.column(k, start) for k in self.schema}


def _umask() -> int:
    """The process's file-creation mask."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


class OutputWriteError(OSError):
    """An output file that could not be written; ``str()`` is one line per file, naming it and the
    cause (``cannot write out/log.npz: No space left on device``).  The previous files are kept.

    Attributes:
        failures: ``(path, cause)`` for each file not written.
        result: what the write was for (the run's `RunResult`), set by the caller that has it.
    """

    def __init__(self, failures: list[tuple[str, str]]) -> None:
        self.failures = failures
        self.result = None
        super().__init__("\n".join(f"cannot write {path}: {cause}" for path, cause in failures))

    def __str__(self) -> str:
        return self.args[0]


def output_problem(path: str | Path) -> str | None:
    """Why ``path`` cannot be an output, or None: an output is a regular file or does not exist
    yet (renaming over a device node, a FIFO or a socket would replace it, e.g. ``/dev/null``)."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return None  # does not exist (or below something that is not a folder: the write says so)
    if stat.S_ISREG(mode):
        return None
    return f"is {file_kind(mode)}; an output must be a regular file or not exist yet"


def _atomic_write(path: Path, write) -> None:
    """Write through a temporary file in the same folder, then rename it over ``path``.

    Whatever interrupts the write (an error, a KeyboardInterrupt), the temporary file is removed
    and ``path`` keeps its previous content; the CLI defers signals during its final writes
    (cli/main.py ``SignalGuard``) so that they are not interrupted at all.

    Raises:
        OutputWriteError: ``path`` is not a regular file (`output_problem`), or the write failed
            (a full disk, no permission); one line naming ``path`` and the cause.
    """
    problem = output_problem(path)
    if problem:
        raise OutputWriteError([(str(path), problem)])
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            write(fh)
        os.chmod(tmp, 0o666 & ~_umask())  # as open() would create it (mkstemp makes it 0600)
        os.replace(tmp, path)
        tmp = None
    except OSError as exc:
        raise OutputWriteError([(str(path), exc.strerror or str(exc))]) from None
    finally:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)


def write_outputs(items: list[tuple[str | Path | None, Callable[[Path], None]]]) -> None:
    """Write several outputs in turn (``(path, write)`` each, skipped when path is None); one that
    fails does not stop the others.  Callers put the small, precious files first (the summary
    before the log), so that a nearly full disk still takes them.

    Raises:
        OutputWriteError: every file that failed, one line each.
    """
    failures = []
    for path, write in items:
        if path:
            try:
                write(Path(path))
            except OutputWriteError as exc:
                failures += exc.failures
    if failures:
        raise OutputWriteError(failures)


def write_npz(path: str | Path, arrays: dict[str, np.ndarray]) -> None:
    """Write the log as ``.npz`` atomically."""
    _atomic_write(Path(path), lambda fh: np.savez_compressed(fh, **arrays))


def json_text(data: dict) -> str:
    """``data`` as the JSON text `write_json` writes (NaN/inf as null, numpy values as Python's)."""

    def clean(x):
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        if isinstance(x, (np.floating, float)):
            return float(x) if np.isfinite(x) else None
        if isinstance(x, np.integer):
            return int(x)
        if isinstance(x, np.bool_):
            return bool(x)
        return x

    return json.dumps(clean(data), indent=2) + "\n"


def write_json(path: str | Path, data: dict) -> None:
    """Write a JSON document atomically (`json_text`)."""
    write_text(path, json_text(data))


def write_text(path: str | Path, text: str) -> None:
    """Write a text file (UTF-8) atomically."""
    _atomic_write(Path(path), lambda fh: fh.write(text.encode()))


def stats(values: np.ndarray) -> dict[str, float]:
    """{"median", "p99", "max"} of the finite values (NaN when none)."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"median": float("nan"), "p99": float("nan"), "max": float("nan")}
    return {"median": float(np.median(v)), "p99": float(np.percentile(v, 99)), "max": float(np.max(v))}
