"""The numba kernels' one-time work, seen through numba's own events.

A kernel's first call in a process loads it from numba's cache (milliseconds) or, with a cold
cache (after an install or a change of its source), has it compiled in the background while its
Python source serves the calls (``reactive_lang.jit``).  `first_call_since` tells the recorder
which control cycles did that slower work (warm-up, kept out of the summary's cycle statistics);
`announce_compiles` has the command line say so on stderr when a compile starts, whatever the
terminal.
"""

from __future__ import annotations

import math
import time

from numba.core import event

from reactive_lang import jit


class _FirstCalls(event.Listener):
    """The time [perf_counter s] the compiler lock was last released."""

    def __init__(self) -> None:
        self.latest = -math.inf

    def on_start(self, ev) -> None:
        pass

    def on_end(self, ev) -> None:
        self.latest = time.perf_counter()


_FIRST_CALLS = _FirstCalls()
event.register("numba:compiler_lock", _FIRST_CALLS)


def first_call_since(t0: float) -> bool:
    """Whether a kernel was first called (compiled or loaded from the cache) after ``t0``
    [``time.perf_counter()`` s], or served by its Python source while it compiles (``jit``)."""
    return _FIRST_CALLS.latest >= t0 or jit.slow_since(t0)


def announce_compiles(stream=None) -> None:
    """Print one line (``jit.NOTICE``) on ``stream`` (default stderr) when a kernel starts to
    compile, here or in the background; once per process, however often it is called."""
    jit.announce(stream)
