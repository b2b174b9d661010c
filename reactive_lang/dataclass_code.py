"""The code of the methods ``@dataclass`` writes, kept on disk between processes.

``dataclasses`` writes each class's ``__init__``, ``__repr__``, ``__eq__``, ``__hash__`` ... as
source text and compiles it with ``exec``.  For the 110 classes that ``rlang check`` defines that
is about 600 compiles, some 40 % of the command's time beyond importing numpy and lark
(docs/performance.md, "The editor and the language layer's start").  `install` gives the
``dataclasses`` module an ``exec`` of its own (a module global, found before the builtin) that
takes the compiled code of a text from a table and compiles only the texts the table lacks; the
table (``marshal``, one file per Python version) lives in the disk cache's folder
(``robot/disk_cache.py``) and is written back when the process exits, if it grew.

Nothing else changes: the code compiled from a text is the same in every process (the same text,
file name and flags: ``dataclasses`` has no ``__future__`` import, and the text is compiled with
none), and it runs with the globals and namespace ``dataclasses`` passes, so a class is the same
whether its methods came from the table or not.  ``RLANG_CACHE_DIR=off``, a Python whose
``dataclasses`` does not ``exec`` text, or a table that cannot be read: the standard behaviour.
"""

from __future__ import annotations

import atexit
import builtins
import dataclasses
import marshal
import os
import sys
from pathlib import Path
from types import CodeType

#: At most this many texts are kept (every dataclass of a process passes through, other packages' too).
MAX_ENTRIES = 4096

#: text -> its compiled code, marshalled: as read from the table on disk, plus what this process compiled
_table: dict[str, bytes] = {}
#: text -> its code, for the texts this process has used (unmarshalled or compiled)
_code: dict[str, CodeType] = {}
_grew = False


def _exec(source, globals=None, locals=None, /):  # noqa: A002 - the builtin's own parameter names
    """``exec`` for ``dataclasses``: a text's code from the table (compiled and added if absent)."""
    global _grew
    if isinstance(source, str):
        code = _code.get(source)
        if code is None:
            stored = _table.get(source)
            if stored is not None:
                try:
                    code = marshal.loads(stored)
                except (EOFError, ValueError, TypeError):  # a damaged entry: compiled again
                    code = None
            if not isinstance(code, CodeType):
                # as builtins.exec compiles it, called from dataclasses.py (no __future__ flags)
                code = compile(source, "<string>", "exec", dont_inherit=True)
                if len(_table) < MAX_ENTRIES:
                    _table[source] = marshal.dumps(code)
                    _grew = True
            _code[source] = code
        source = code
    if globals is None:  # the caller's, as the builtin would take them
        frame = sys._getframe(1)
        globals, locals = frame.f_globals, frame.f_locals if locals is None else locals
    return builtins.exec(source, globals, locals)


def _path() -> Path | None:
    from reactive_lang.robot.disk_cache import cache_dir

    folder = cache_dir()
    if folder is None:
        return None
    version = f"{sys.implementation.cache_tag}-{sys.hexversion:x}-m{marshal.version}"
    return folder / f"dataclass-code-{version}.marshal"


def _save(path: Path) -> None:
    """Write the table if it grew (best effort: a read-only or full disk keeps no table)."""
    if not _grew:
        return
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(tmp, "wb") as f:
            marshal.dump(_table, f)
        os.replace(tmp, path)
    except (OSError, ValueError):
        pass
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def install() -> None:
    """Serve ``dataclasses``' compiles from the table on disk (once per process; a no-op when the
    disk cache is off or ``dataclasses`` has a global ``exec`` of its own already)."""
    if "exec" in vars(dataclasses):
        return
    path = _path()
    if path is None:
        return
    try:
        with open(path, "rb") as f:
            table = marshal.load(f)
        if isinstance(table, dict):
            _table.update((k, v) for k, v in table.items() if isinstance(k, str) and isinstance(v, bytes))
    except (OSError, EOFError, ValueError, TypeError):  # absent, truncated, another version's
        pass
    dataclasses.exec = _exec
    atexit.register(_save, path)
