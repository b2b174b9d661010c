"""Output paths checked before anything moves: every file and folder a command will write.

A run found a bad ``--log``/``--summary``/``--video``/``--plot`` only after the arm had moved, and
then lost the summary too.  ``check_output_paths`` is called before the session starts: it
refuses a file path that is a folder, a folder path that is a file, a path below a file, a
folder it cannot create or write into, one path given to two options, and an output that exists
but is not a regular file (a device such as ``/dev/null``, a FIFO, a socket: the atomic rename
would replace it), also among the files a command writes inside its output folders.  It creates nothing:
the nearest folder that exists is probed with a temporary file, removed at once (permission bits
alone say nothing when running as root); the command creates the missing folders when it writes.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Iterable

from reactive_lang.runtime.log import output_problem


class OutputPathError(ValueError):
    """An output path cannot be written; the message names the option and the path."""


def _probe_dir(option: str, shown: Path, folder: Path) -> None:
    """Check that ``folder`` exists or can be created, and that a file can be created in it: its
    nearest existing ancestor must be a folder that takes a probe file.  Messages name ``option``
    and the path as given (``shown``)."""
    existing = None
    for parent in [folder, *folder.absolute().parents]:
        if parent.exists():
            if not parent.is_dir():
                raise OutputPathError(f"{option} {shown}: {parent} is a file, not a folder")
            existing = parent
            break
    try:
        if existing is None:
            raise FileNotFoundError(2, "no such folder")
        fd, tmp = tempfile.mkstemp(dir=existing, prefix=".rlang-probe.", suffix=".tmp")
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise OutputPathError(f"{option} {shown}: cannot write to {existing or folder}: {exc.strerror or exc}") from None


def check_output_paths(files: dict[str, str | Path | None] | None = None,
                       folders: dict[str, str | Path | None] | None = None,
                       contents: dict[str, Iterable[str]] | None = None) -> None:
    """Check every output of a command before it starts.

    Args:
        files: option name -> file path the command will write (None: not written).
        folders: option name -> folder the command will write files into (None: not written).
        contents: folder option -> glob patterns of the files the command writes in that folder
            (``"*.png"``): those that exist already must be regular files.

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
                problem = output_problem(path)
                if problem:
                    raise OutputPathError(f"{option} {path}: {problem}")
                if path.exists() and not os.access(path, os.W_OK):
                    raise OutputPathError(f"{option} {path}: the file is not writable")
                _probe_dir(option, path, path.parent)
            else:
                if path.exists() and not path.is_dir():
                    raise OutputPathError(f"{option} {path}: is a file, not a folder")
                _probe_dir(option, path, path)
                for pattern in (contents or {}).get(option, ()):
                    for inside in sorted(path.glob(pattern)) if path.is_dir() else ():
                        problem = output_problem(inside)
                        if problem:
                            raise OutputPathError(f"{option} {path}: {inside} {problem}")
