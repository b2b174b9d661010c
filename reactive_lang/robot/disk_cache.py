"""What is derived from a robot's model files, kept on disk between processes.

Compiling a program needs a few numbers read from the robot's MJCF (joint limits, the camera) and
the start posture's frames, but reading them takes MuJoCo and pinocchio, about half a second of
imports.  ``load`` keeps such a derived value in a file named by a hash of everything it was made
from (the files' bytes and the package's version), so that ``rlang check``, ``rl.compile`` and the
language server read it back with the standard library and numpy alone, and any change to those
files makes a new entry.

The folder is ``$RLANG_CACHE_DIR``, else ``$XDG_CACHE_HOME/reactive_lang``, else
``~/.cache/reactive_lang``.  Where it cannot be written, or an entry cannot be read back (a
truncated file, another version's pickle), the value is built again: the cache only saves time.
``RLANG_CACHE_DIR=off`` turns it off.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import tempfile
from pathlib import Path
from typing import Callable, Iterable, TypeVar

T = TypeVar("T")

#: The environment variable that names the folder (``off``: no cache).
CACHE_ENV = "RLANG_CACHE_DIR"


def cache_dir() -> Path | None:
    """The cache's folder, or None when the cache is off."""
    chosen = os.environ.get(CACHE_ENV)
    if chosen:
        return None if chosen.lower() == "off" else Path(chosen)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "reactive_lang"


def key_of(kind: str, sources: Iterable[Path | bytes]) -> str:
    """The entry's name: ``kind`` and a hash of the package version and each source (a file's
    resolved path and bytes, or bytes given as they are)."""
    from reactive_lang import __version__

    h = hashlib.sha256(f"{kind}\0{__version__}\0".encode())
    for src in sources:
        # a file by where it is too: what is derived may hold its path (a spec's model_path), and
        # two checkouts of the same files must not share an entry
        data = src if isinstance(src, bytes) else str(Path(src).resolve()).encode() + b"\0" + Path(src).read_bytes()
        h.update(len(data).to_bytes(8, "little"))
        h.update(data)
    return f"{kind}-{h.hexdigest()[:32]}"


def load(kind: str, sources: Iterable[Path | bytes], build: Callable[[], T]) -> T:
    """The value made by ``build()`` from ``sources``: read from the cache when an entry for
    exactly these sources exists, else built and stored (best effort).

    Args:
        kind: what the value is (the entry's prefix), e.g. ``"default-spec"``.
        sources: the files (or bytes) the value is derived from; the code that derives it should be
            among them, so that changing it invalidates the entry.
        build: makes the value; it must pickle.
    """
    folder = cache_dir()
    if folder is None:
        return build()
    path = folder / (key_of(kind, sources) + ".pickle")
    try:
        with open(path, "rb") as f:
            return pickle.load(f)
    except Exception:  # noqa: BLE001 - absent, truncated or from another version: build it again
        pass
    value = build()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=path.stem, suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                pickle.dump(value, f, protocol=pickle.HIGHEST_PROTOCOL)
            os.replace(tmp, path)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
    except OSError:  # a read-only home, a full disk: no cache, same value
        pass
    return value
