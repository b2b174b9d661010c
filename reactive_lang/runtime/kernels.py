"""The numba kernels' one-time work, seen through numba's own events.

A kernel's first call in a process takes numba's compiler lock: it is compiled (a cold cache:
after an install or a change of its source, a minute or more for all of them) or loaded from the
cache (milliseconds).  `first_call_since` tells the recorder which control cycles did that work
(warm-up, kept out of the summary's cycle statistics); `announce_compiles` has the command line
say so on stderr when a real compile starts, whatever the terminal.
"""

from __future__ import annotations

import math
import sys
import time

from numba.core import event


class _FirstCalls(event.Listener):
    """The time [perf_counter s] the compiler lock was last released."""

    def __init__(self) -> None:
        self.latest = -math.inf

    def on_start(self, ev) -> None:
        pass

    def on_end(self, ev) -> None:
        self.latest = time.perf_counter()


class _Announce(event.Listener):
    """Prints `NOTICE` once, when the first real compile of the process starts."""

    def __init__(self, stream) -> None:
        self.stream = stream
        self.done = False

    def on_start(self, ev) -> None:
        if not self.done:
            self.done = True
            try:
                print(NOTICE, file=self.stream, flush=True)
            except (OSError, ValueError):  # a closed stream must not stop the compile
                pass

    def on_end(self, ev) -> None:
        pass


#: The line printed when the kernels compile.
NOTICE = ("rlang: compiling the controller's numba kernels (once after an install or a change; "
          "1-3 minutes; later runs load them from the cache)")

_FIRST_CALLS = _FirstCalls()
event.register("numba:compiler_lock", _FIRST_CALLS)
_announced: list[_Announce] = []


def first_call_since(t0: float) -> bool:
    """Whether a kernel was first called (compiled or loaded from the cache) after ``t0``
    [``time.perf_counter()`` s]."""
    return _FIRST_CALLS.latest >= t0


def announce_compiles(stream=None) -> None:
    """Print one line on ``stream`` (default stderr) when a kernel starts to compile; once per
    process, however often it is called."""
    if not _announced:
        _announced.append(_Announce(stream if stream is not None else sys.stderr))
        event.register("numba:compile", _announced[0])
