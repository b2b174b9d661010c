"""Signals before ``rlang``'s ``main`` runs: the package's imports take seconds (numpy, MuJoCo,
pinocchio, numba), and a Ctrl-C there used to give a ``KeyboardInterrupt`` traceback or be lost.

The package's ``__init__`` calls `install` first when the process is the ``rlang`` console
script.  Until ``main`` installs its `SignalGuard`, a signal ends the process at once with its
exit code and one line: nothing has been read or written yet, so nothing is lost.
"""

from __future__ import annotations

import os
import signal

#: The exit code of a command ended by each signal (the shell's 128 + signal number).
EXIT_CODES = {signal.SIGHUP: 129, signal.SIGINT: 130, signal.SIGTERM: 143}


def _exit_now(signum, frame) -> None:
    try:
        os.write(2, f"rlang: {signal.Signals(signum).name} during start-up\n".encode())
    except OSError:
        pass
    os._exit(EXIT_CODES[signum])


def install() -> None:
    """Make SIGHUP, SIGINT and SIGTERM end the process at once (until ``main`` takes over)."""
    for signum in EXIT_CODES:
        signal.signal(signum, _exit_now)
