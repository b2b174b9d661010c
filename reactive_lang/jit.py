"""numba's ``njit``, imported when a kernel is first called rather than when its module loads.

Importing numba costs about a second (llvmlite), and every control module defines kernels, so a
plain ``from numba import njit`` at the top of each would make the language layer (``rlang check``,
the language server, ``rl.compile``) load the compiler although parsing and compiling a program
never runs a kernel.  ``njit`` here records the function and its options; the first call
of any kernel imports numba once and turns every recorded function into its numba dispatcher, with
the same options, so the compiled code and numba's on-disk cache are exactly those of
``numba.njit(**options)(fn)``.

Kernels call each other through their modules' globals, which numba reads when it compiles the
caller; so that it finds dispatchers there, ``materialize`` also replaces the stand-ins in the
globals of every loaded ``reactive_lang`` module (the kernel's own and those that imported it by
name).  After that, calls from Python go straight to numba; a reference kept elsewhere (an
attribute, a tuple) still works through the stand-in's forwarding ``__call__``.
"""

from __future__ import annotations

import sys
from typing import Any, Callable

_PENDING: list["LazyKernel"] = []
_numba_njit: Callable[..., Any] | None = None


class LazyKernel:
    """A function waiting to become a numba dispatcher (on the first call of any kernel).

    Attributes:
        py_func: the Python function, as numba's dispatchers name it.
        options: the keyword arguments for ``numba.njit``.
    """

    def __init__(self, fn: Callable[..., Any], options: dict[str, Any]) -> None:
        self.py_func = fn
        self.options = options
        self.dispatcher: Any = None
        self.__name__ = fn.__name__
        self.__qualname__ = fn.__qualname__
        self.__doc__ = fn.__doc__
        self.__module__ = fn.__module__
        self.__wrapped__ = fn

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        if self.dispatcher is None:
            materialize()
        return self.dispatcher(*args, **kwargs)

    def __repr__(self) -> str:
        return f"<kernel {self.__module__}.{self.__qualname__}{'' if self.dispatcher is None else ' (numba)'}>"


def njit(fn: Callable[..., Any] | None = None, **options: Any):
    """``numba.njit`` with its options, deferred: ``@njit(cache=True)`` or ``@njit``.

    Once numba is loaded (a kernel has run), this is ``numba.njit`` itself.
    """
    def wrap(f: Callable[..., Any]):
        if _numba_njit is not None:
            return _numba_njit(**options)(f)
        kernel = LazyKernel(f, options)
        _PENDING.append(kernel)
        return kernel

    return wrap(fn) if fn is not None else wrap


def materialize() -> None:
    """Import numba and turn every recorded kernel into its dispatcher (idempotent, cheap after
    the first call: creating a dispatcher compiles nothing; numba compiles or loads from its cache
    on each kernel's first call)."""
    global _numba_njit
    if _numba_njit is None:
        import numba

        _numba_njit = numba.njit
    if not _PENDING:
        return
    done = {}
    for kernel in _PENDING:
        kernel.dispatcher = _numba_njit(**kernel.options)(kernel.py_func)
        done[id(kernel)] = kernel.dispatcher
    _PENDING.clear()
    for name, module in list(sys.modules.items()):
        if module is None or not (name == "reactive_lang" or name.startswith("reactive_lang.")):
            continue
        namespace = vars(module)
        for attr, value in list(namespace.items()):
            if isinstance(value, LazyKernel) and id(value) in done:
                namespace[attr] = done[id(value)]
