"""Reading input files: one bounded, non-blocking reader for every file a command takes.

Programs, scenarios, robot profiles and friction models are all read by `read_text`.  It refuses
what is not a regular file (a FIFO would block, ``/dev/zero`` would never end) before reading a
byte, reads at most `MAX_INPUT_BYTES`, and decodes UTF-8 (a leading byte-order mark dropped),
locating the first byte that is not.  Each caller turns the `InputError` into its own located
error (`ProgramError`, `ScenarioError`, `RobotError`).
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from reactive_lang.errors import ReactiveLangError

#: The largest input file read [bytes]: far above any real program, scenario or profile
#: (the largest shipped is a few kB), small enough that a wrong file cannot exhaust memory.
MAX_INPUT_BYTES = 4 * 1024 * 1024


class InputError(ReactiveLangError):
    """An input file that cannot be read: not a regular file, too large, unreadable, not UTF-8.

    Attributes:
        path: the file as given.
        what: what it was read as ("program", "scenario", "robot profile", ...).
        reason: what is wrong, one line, without the path.
        line, col: 1-based location of the first byte that is not UTF-8, else None.
        hint: how to fix it, or None.
    """

    def __init__(self, path: str | os.PathLike[str], what: str, reason: str, line: int | None = None,
                 col: int | None = None, hint: str | None = None) -> None:
        self.path, self.what, self.reason = str(path), what, reason
        self.line, self.col, self.hint = line, col, hint
        where = f"{self.path}:{line}:{col}" if line is not None else self.path
        super().__init__(f"{where}: cannot read {what}: {reason}")


def file_kind(mode: int) -> str:
    """What a non-regular file is, in words."""
    for test, name in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def read_bytes(path: str | os.PathLike[str], what: str, max_bytes: int = MAX_INPUT_BYTES) -> bytes:
    """The content of a regular file of at most ``max_bytes`` bytes.

    The file is opened without blocking (a FIFO without a writer does not hang) and checked to be
    a regular file before anything is read.

    Raises:
        InputError: not a regular file, larger than ``max_bytes``, or unreadable.
    """
    p = Path(path)
    try:
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise InputError(p, what, exc.strerror or str(exc)) from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise InputError(p, what, f"it is {file_kind(mode)}; give a regular file")
        os.set_blocking(fd, True)
        chunks, size = [], 0
        while size <= max_bytes:
            chunk = os.read(fd, min(1 << 20, max_bytes + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as exc:
        raise InputError(p, what, exc.strerror or str(exc)) from None
    finally:
        os.close(fd)
    if size > max_bytes:
        raise InputError(p, what, f"larger than {max_bytes} bytes, the most an input may have")
    return b"".join(chunks)


def read_text(path: str | os.PathLike[str], what: str, max_bytes: int = MAX_INPUT_BYTES) -> str:
    """The UTF-8 text of an input file (`read_bytes`), a leading byte-order mark dropped.

    Args:
        path: the file.
        what: what it is read as, for the message ("program", "scenario", "robot profile").
        max_bytes: the largest file accepted.

    Raises:
        InputError: as `read_bytes`, or a byte that is not UTF-8 (with its line and column).
    """
    data = read_bytes(path, what, max_bytes)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise InputError(path, what, f"byte 0x{data[exc.start]:02x} is not UTF-8", line, col,
                         "save the file as UTF-8") from None
