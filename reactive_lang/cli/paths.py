"""Output paths checked before anything moves: every file and folder a command will write.

A run found a bad ``--log``/``--summary``/``--video``/``--plot`` only after the arm had moved, and
then lost the summary too.  ``check_output_paths`` is called before the session starts: it
refuses a file path that is a folder, a folder path that is a file, a path below a file, a
folder it cannot create or write into, and one path given to two options.  It creates the
missing parent folders (the command would create them anyway) and probes each with a temporary
file, which is removed: permission bits alone say nothing when running as root.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


class OutputPathError(ValueError):
    """An output path cannot be written; the message names the option and the path."""


def _probe_dir(option: str, shown: Path, folder: Path) -> None:
    """Create ``folder`` (and its parents) and check that a file can be created in it; messages
    name ``option`` and the path as given (``shown``)."""
    for parent in [folder, *folder.parents]:
        if parent.exists() and not parent.is_dir():
            raise OutputPathError(f"{option} {shown}: {parent} is a file, not a folder")
        if parent.exists():
            break
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".rlang-probe.", suffix=".tmp")
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise OutputPathError(f"{option} {shown}: cannot write to {folder}: {exc.strerror or exc}") from None


def check_output_paths(files: dict[str, str | Path | None] | None = None,
                       folders: dict[str, str | Path | None] | None = None) -> None:
    """Check every output of a command before it starts.

    Args:
        files: option name -> file path the command will write (None: not written).
        folders: option name -> folder the command will write files into (None: not written).

    Raises:
        OutputPathError: the first bad path, naming its option.
    """
    seen: dict[Path, str] = {}
    for kind, table in (("file", files or {}), ("folder", folders or {})):
        for option, raw in table.items():
            if raw is None or raw == "":
                if raw == "":
                    raise OutputPathError(f"{option}: an empty path")
                continue
            path = Path(raw)
            key = path.resolve()
            if key in seen:
                raise OutputPathError(f"{option} {path}: the same path as {seen[key]}; give each its own file")
            seen[key] = option
            if kind == "file":
                if path.is_dir():
                    raise OutputPathError(f"{option} {path}: is a folder; give a file name")
                if path.exists() and not os.access(path, os.W_OK):
                    raise OutputPathError(f"{option} {path}: the file is not writable")
                _probe_dir(option, path, path.parent)
            else:
                if path.exists() and not path.is_dir():
                    raise OutputPathError(f"{option} {path}: is a file, not a folder")
                _probe_dir(option, path, path)
