"""numba's ``njit``, deferred: no kernel is compiled in the user's way.

Importing numba costs about a second (llvmlite), and every control module defines kernels, so a
plain ``from numba import njit`` at the top of each would make the language layer (``rlang check``,
the language server, ``rl.compile``) load the compiler although parsing and compiling a program
never runs a kernel.  ``njit`` here records the function and its options; the first call
of any kernel imports numba once and makes every recorded function's numba dispatcher, with
the same options, so the compiled code and numba's on-disk cache are exactly those of
``numba.njit(**options)(fn)``.

Compiling every kernel takes about a minute (the first run after an install, or with a fresh
``NUMBA_CACHE_DIR``); loading them from numba's cache a fraction of a second.  So a kernel that is
not in the cache is compiled in the background, by a separate Python process (its own core and
its own interpreter lock), while the kernel's own Python source serves the calls; one line
(``NOTICE``, once ``announce`` was called) says so.  The compiling process takes the kernel whose
interpreted call was dearest first and reports each one done; the next call of that kernel loads
it from the cache and calls numba's code from then on.  The Python source gives the same results
as the compiled kernel, bit for bit (the kernels use ``math``'s scalar functions, which numba
also takes from the C library, products rather than powers, and loops rather than numpy's
pairwise sums), so a run's figures do not depend on when each kernel switches.  The compiling
process finishes what it was asked even when the run ends first, so the next run finds more in
the cache.  Should it fail, the kernels are compiled in the calling process, as numba would (an
error then shows as numba's own).  ``RLANG_JIT=sync`` compiles in the calling process from the
start (the compiling process itself runs so).

Kernels call each other through their modules' globals, which numba reads when it compiles the
caller; so that it finds dispatchers there, a kernel's stand-in in the globals of every loaded
``reactive_lang`` module (its own and those that imported it by name) is replaced by its
dispatcher once that is compiled or loaded.  After that, calls from Python go straight to numba;
a reference kept elsewhere (an attribute, a tuple) still works through the stand-in's forwarding
``__call__``.  A kernel served by its Python source calls the other kernels' Python sources.
"""

from __future__ import annotations

import base64
import os
import pickle
import sys
import threading
import time
import types as pytypes
from typing import Any, Callable

import numpy as np

#: The line ``notice`` prints, once per process, when a kernel first compiles (here or in the background).
NOTICE = "rlang: compiling controller kernels (once after install; the run goes on meanwhile) …"
#: Seconds between two looks in the cache for a kernel the Python source still serves.
PROBE_S = 0.1
_ASK = object()  # LazyKernel._ready: not in the cache, not asked for yet

_PENDING: list["LazyKernel"] = []
_KERNELS: dict[int, "LazyKernel"] = {}  # id(dispatcher) -> its kernel
_numba_njit: Callable[..., Any] | None = None
_background = os.environ.get("RLANG_JIT", "") != "sync"
_compiler: subprocess.Popen | None = None
_compiler_pid = 0  # the process that started _compiler (a forked child starts its own)
_sent = 0  # requests sent to it: each one's number is its place in that sequence
_replies = b""  # what the compiling process has written and _reported not yet split
_done: set[int] | None = set()  # the requests it reported compiled (None: it cannot report, look anyway)
_noticed = False
_notice_stream: Any = None  # where notice() prints (None: nowhere); set by announce()
_lock = threading.RLock()
_slow_at = -float("inf")  # perf_counter of the last call served by Python source or a cache load
_probed = False  # start_early has looked at the cache


class LazyKernel:
    """A function waiting to become a numba dispatcher (on the first call of any kernel).

    Attributes:
        py_func: the Python function, as numba's dispatchers name it.
        options: the keyword arguments for ``numba.njit``.
        dispatcher: numba's dispatcher (None before the first call of any kernel).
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
        self._compiled = False  # the dispatcher serves the calls from now on
        self._python: Callable[..., Any] | None = None  # py_func calling the other kernels' sources
        self._asked: dict[tuple, int] = {}  # signature -> its request's number (``_ask``)
        self._next_probe = 0.0

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        if self.dispatcher is None:
            materialize()
        if self._compiled or kwargs or not (_background and self.options.get("cache")):
            return self.dispatcher(*args, **kwargs)
        global _slow_at
        ready: bool | object = False
        if time.monotonic() >= self._next_probe:  # numba's typing of the arguments costs ~40 µs
            typeof = self.dispatcher.typeof_pyval
            sig = tuple(typeof(a) for a in args)
            ready = self._ready(sig)
            if ready is True:
                return self.dispatcher(*args)
        t0 = time.perf_counter()
        with np.errstate(all="ignore"):  # numba's arithmetic does not warn either
            result = self.python()(*args)
        _slow_at = time.perf_counter()
        if ready is _ASK:
            self._request(sig, _slow_at - t0)
        return result

    @property
    def _numba_type_(self) -> Any:
        """numba's type of this kernel as a global of another kernel compiled here: its dispatcher's."""
        if self.dispatcher is None:
            materialize()
        return self.dispatcher._numba_type_

    def _ready(self, sig: tuple) -> bool | object:
        """Whether the dispatcher can serve ``sig`` now: loaded from numba's cache, or compiled
        here once the compiling process has failed; ``_ASK`` for a signature not in the cache on
        its first look (``_request`` it).  The cache is looked at again when the compiling process
        reports it done (it is asked at most every ``PROBE_S``)."""
        self._next_probe = time.monotonic() + PROBE_S
        with _lock:
            if not _background:
                self._compiled = True
                return True
            request = self._asked.get(sig)
            if request is None or _reported(request):
                if _load_cached(self.dispatcher, sig):
                    self._use_dispatcher()
                    return True
                if request is None:
                    return _ASK
            elif _compiler is not None and _compiler.poll() is None:
                return False
            # compiled there but not in the cache (none could be written), or the compiling
            # process is gone: compile here, as numba would
            compile_here()
            return True

    def _request(self, sig: tuple, cost: float) -> None:
        """Send ``sig`` to the compiling process, with what an interpreted call cost [s] (the
        dearest kernels are compiled first); compile here when it cannot take it."""
        with _lock:
            number = _ask(self, sig, cost) if _background else None
            if number is None:
                compile_here()
            else:
                self._asked[sig] = number

    def _use_dispatcher(self) -> None:
        self._compiled = True
        _replace_globals({id(self): self.dispatcher})

    def python(self) -> Callable[..., Any]:
        """``py_func`` with a copy of its module's globals in which every kernel is its own
        ``python()``: the whole call runs in the interpreter."""
        if self._python is None:
            namespace = dict(vars(sys.modules[self.__module__]))
            self._python = pytypes.FunctionType(self.py_func.__code__, namespace, self.__name__,
                                                self.py_func.__defaults__, self.py_func.__closure__)
            self._python.__kwdefaults__ = self.py_func.__kwdefaults__
            for attr, value in namespace.items():
                kernel = value if isinstance(value, LazyKernel) else _KERNELS.get(id(value))
                if kernel is not None:
                    namespace[attr] = kernel.python()
        return self._python

    def __repr__(self) -> str:
        return f"<kernel {self.__module__}.{self.__qualname__}{'' if self.dispatcher is None else ' (numba)'}>"


def njit(fn: Callable[..., Any] | None = None, **options: Any):
    """``numba.njit`` with its options, deferred: ``@njit(cache=True)`` or ``@njit``."""
    def wrap(f: Callable[..., Any]):
        kernel = LazyKernel(f, options)
        _PENDING.append(kernel)
        if _numba_njit is not None:
            materialize()
        return kernel

    return wrap(fn) if fn is not None else wrap


def materialize() -> None:
    """Import numba and make every recorded kernel's dispatcher (idempotent, cheap after the first
    call: creating a dispatcher compiles nothing; numba compiles or loads from its cache on each
    kernel's first call).  Kernels to be inlined into others are never called from Python: their
    stand-ins are replaced by their dispatchers at once (every stand-in, with ``RLANG_JIT=sync``)."""
    global _numba_njit
    with _lock:
        if _numba_njit is None:
            import numba
            from numba.core import event

            _numba_njit = numba.njit

            class CompileNotice(event.Listener):
                """``notice()`` when this process starts compiling a kernel."""

                def on_start(self, event: Any) -> None:
                    notice()

                def on_end(self, event: Any) -> None:
                    pass

            event.register("numba:compile", CompileNotice())
        if not _PENDING:
            return
        done = {}
        for kernel in _PENDING:
            kernel.dispatcher = _numba_njit(**kernel.options)(kernel.py_func)
            _KERNELS[id(kernel.dispatcher)] = kernel
            if not _background or kernel.options.get("inline", "never") != "never":
                kernel._compiled = True
                done[id(kernel)] = kernel.dispatcher
        _PENDING.clear()
        _replace_globals(done)


def _replace_globals(done: dict[int, Any]) -> None:
    """In every loaded ``reactive_lang`` module, the stand-ins named by id in ``done`` by their values."""
    for name, module in list(sys.modules.items()):
        if module is None or not (name == "reactive_lang" or name.startswith("reactive_lang.")):
            continue
        namespace = vars(module)
        for attr, value in list(namespace.items()):
            if isinstance(value, LazyKernel) and id(value) in done:
                namespace[attr] = done[id(value)]


def announce(stream: Any = None) -> None:
    """Have ``notice`` print on ``stream`` (default: stderr at the time of the notice)."""
    global _notice_stream
    _notice_stream = stream if stream is not None else sys


def notice() -> None:
    """Print ``NOTICE`` on the stream ``announce`` named, the first time in this process."""
    global _noticed
    if not _noticed and _notice_stream is not None:
        _noticed = True
        try:
            print(NOTICE, file=sys.stderr if _notice_stream is sys else _notice_stream, flush=True)
        except (OSError, ValueError):  # a closed stream must not stop the run
            pass


def slow_since(t0: float) -> bool:
    """Whether a kernel call after ``t0`` [``time.perf_counter()`` s] was served by its Python
    source or loaded the kernel from numba's cache (a cycle slower than the compiled one)."""
    return _slow_at >= t0


def compiler_lock_path() -> str:
    """The file the compiling process holds locked while it works (one per numba cache folder:
    two runs started together do not compile the same kernels twice at once)."""
    import hashlib
    import tempfile

    where = os.environ.get("NUMBA_CACHE_DIR") or os.path.dirname(os.path.abspath(__file__))
    key = hashlib.sha1(os.path.abspath(where).encode()).hexdigest()[:16]
    return os.path.join(tempfile.gettempdir(), f"rlang-jit-{key}.lock")


def wait_compiled(timeout: float = 600.0) -> bool:
    """Wait until no process compiles kernels into this numba cache (``compiler_lock_path``);
    whether it ended within ``timeout`` [s]."""
    try:
        import fcntl
    except ImportError:  # no advisory locks here: nothing to wait on
        return True
    end = time.monotonic() + timeout
    with open(compiler_lock_path(), "a") as f:
        while True:
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
                fcntl.flock(f, fcntl.LOCK_UN)
                return True
            except OSError:
                if time.monotonic() > end:
                    return False
                time.sleep(0.1)


def _load_cached(dispatcher: Any, sig: tuple) -> bool:
    """Whether ``dispatcher`` has ``sig`` compiled, after loading it from numba's cache if it is
    there (what ``Dispatcher.compile`` does before it compiles)."""
    from numba.core.compiler_lock import global_compiler_lock

    with global_compiler_lock:
        if sig in dispatcher.overloads:
            return True
        cres = dispatcher._cache.load_overload(sig, dispatcher.targetctx)
        if cres is None:
            return False
        global _slow_at
        _slow_at = time.perf_counter()
        dispatcher._cache_hits[sig] += 1
        if not cres.objectmode:
            dispatcher.targetctx.insert_user_function(cres.entry_point, cres.fndesc, [cres.library])
        dispatcher.add_overload(cres)
        return True


def _index_path(kernel: LazyKernel) -> str | None:
    """Where numba keeps ``kernel``'s cache index, by its cache locators' rules (without importing
    numba): in ``NUMBA_CACHE_DIR``'s folder for the module's folder, else in the module's
    ``__pycache__``; None where numba would look elsewhere (a module folder it cannot write)."""
    import hashlib

    source = os.path.abspath(kernel.py_func.__code__.co_filename)
    folder = os.path.dirname(source)
    root = os.environ.get("NUMBA_CACHE_DIR")
    if root:
        where = os.path.join(root, f"{os.path.basename(folder)}_{hashlib.sha1(folder.encode()).hexdigest()}")
    elif os.access(folder, os.W_OK):
        where = os.path.join(folder, "__pycache__")
    else:
        return None
    name = f"{os.path.splitext(os.path.basename(source))[0]}.{kernel.__qualname__}".replace("<", "").replace(">", "")
    version = f"py{sys.version_info[0]}{sys.version_info[1]}{getattr(sys, 'abiflags', '')}"
    return os.path.join(where, f"{name}-{kernel.py_func.__code__.co_firstlineno}.{version}.nbi")


def start_early() -> None:
    """Start the compiling process now, before any kernel is called, when numba's cache holds none
    of the kernels recorded so far (after an install, or with a fresh ``NUMBA_CACHE_DIR``; a
    cache that lacks only some, such as those a program has not called yet, waits for the first
    request as before): it imports numba and does numba's own set-up (most of the first
    compile's seconds) while the caller builds its world, so that the kernels land sooner.  Once
    per process; nothing with a warm cache, with ``RLANG_JIT=sync``, or where the index cannot be
    found."""
    global _probed
    if _probed or not _background:
        return
    _probed = True
    paths = [_index_path(k) for k in (*_PENDING, *_KERNELS.values())
             if k.options.get("cache") and k.options.get("inline", "never") == "never"]
    if not paths or None in paths or any(os.path.exists(p) for p in paths):
        return
    with _lock:
        if _compiler is None or _compiler_pid != os.getpid():
            _start_compiler()


def _start_compiler() -> bool:
    """Start the compiling process (and ``notice``); whether it started."""
    global _compiler, _compiler_pid, _done, _sent, _replies
    notice()
    code = ("import sys, json; sys.path[:0] = json.loads(sys.argv[1]); "
            "from reactive_lang.jit import _serve; _serve(int(sys.argv[2]))")
    env = {**os.environ, "RLANG_JIT": "sync"}
    lock = _take_lock()  # handed to the compiling process: held from now until it ends
    try:
        import subprocess  # here: the language layer imports this module, not the compiler

        _compiler = subprocess.Popen([sys.executable, "-c", code, _json_path(), str(lock)], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=env,
                                     pass_fds=() if lock < 0 else (lock,))
    except OSError:
        _compiler = None
        return False
    finally:
        if lock >= 0:
            os.close(lock)
    _compiler_pid, _sent, _replies = os.getpid(), 0, b""
    try:
        os.set_blocking(_compiler.stdout.fileno(), False)
        _done = set()
    except OSError:  # a pipe that cannot be polled: look in the cache at every probe
        _done = None
    return True


def _ask(kernel: LazyKernel, sig: tuple, cost: float) -> int | None:
    """Send (kernel, sig) to the compiling process, started on the first request (or earlier,
    `start_early`); the request's number, or None when it cannot take it (it could not start, or
    has ended)."""
    global _sent
    if (_compiler is None or _compiler_pid != os.getpid()) and not _start_compiler():
        return None
    try:
        _compiler.stdin.write(base64.b64encode(pickle.dumps((kernel.__module__, kernel.__name__, sig, cost))) + b"\n")
        _compiler.stdin.flush()
    except (OSError, ValueError):
        return None
    _sent += 1
    return _sent - 1 if _compiler.poll() is None else None


def _reported(request: int) -> bool:
    """Whether the compiling process has reported request number ``request`` done (reads what it
    wrote so far: one number a line)."""
    global _replies
    if _done is None:
        return True
    if request in _done:
        return True
    if _compiler is not None and _compiler_pid == os.getpid():
        try:
            while chunk := os.read(_compiler.stdout.fileno(), 1 << 16):
                _replies += chunk
        except (BlockingIOError, OSError, ValueError):
            pass
        *lines, _replies = _replies.split(b"\n")
        _done.update(int(line) for line in lines)
    return request in _done


def _json_path() -> str:
    import json

    return json.dumps([p for p in sys.path if isinstance(p, str)])


def compile_here() -> None:
    """Stop compiling in the background: every kernel compiles in this process from now on (what
    a benchmark of the compiled code wants; a kernel already served by numba stays so)."""
    global _background
    _background = False
    done = {}
    for kernel in _KERNELS.values():
        kernel._compiled = True
        done[id(kernel)] = kernel.dispatcher
    _replace_globals(done)


def _take_lock() -> int:
    """A descriptor of ``compiler_lock_path`` locked here, or -1 when another process holds it
    (or there are no advisory locks)."""
    try:
        import fcntl
    except ImportError:
        return -1
    fd = os.open(compiler_lock_path(), os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return fd
    except OSError:
        os.close(fd)
        return -1


def _forget_compiler() -> None:
    """In a forked child: the compiling process is its parent's (it starts its own when needed)."""
    global _compiler, _compiler_pid, _sent, _replies, _done
    _compiler, _compiler_pid, _sent, _replies, _done = None, 0, 0, b"", set()
    for kernel in _KERNELS.values():
        kernel._asked.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_compiler)


def _identity(x: float) -> float:
    """What the compiling process compiles first (not cached): numba's set-up, on no kernel's time."""
    return x


def _serve(lock: int) -> None:
    """The compiling process: compile each (module, kernel, signature, cost) read from stdin into
    numba's cache, the dearest interpreted call among those waiting first, until stdin closes;
    one at a time per cache folder: ``lock`` is the locked descriptor of ``compiler_lock_path`` the
    caller handed over, or -1 to wait for the lock here.  The lock is held only while requests
    wait: an idle process (its run has every kernel it asked for, and goes on) lets another
    process's compiler work (a campaign's parent must not starve its workers' compilers)."""
    import heapq
    import importlib

    waiting: list[tuple[float, int, bytes]] = []
    arrived = threading.Condition()
    closed = []

    def read() -> None:
        for number, line in enumerate(sys.stdin.buffer):
            with arrived:
                heapq.heappush(waiting, (-pickle.loads(base64.b64decode(line))[3], number, line))
                arrived.notify()
        with arrived:
            closed.append(True)
            arrived.notify()

    try:
        import fcntl
    except ImportError:  # no advisory locks here
        fcntl = None
    held = [lock]  # the locked descriptor, or -1 while not held

    def hold() -> None:
        if fcntl is not None and held[0] < 0:
            fd = os.open(compiler_lock_path(), os.O_RDWR | os.O_CREAT, 0o666)
            fcntl.flock(fd, fcntl.LOCK_EX)
            held[0] = fd

    def let_go() -> None:
        if held[0] >= 0:
            os.close(held[0])  # (closing the only descriptor releases the lock)
            held[0] = -1

    threading.Thread(target=read, daemon=True).start()
    import numba

    numba.njit(_identity)(0.0)  # numba's own set-up, while the requests arrive (the dearest goes first)
    while True:
        with arrived:
            if not waiting and not closed:
                let_go()
            arrived.wait_for(lambda: waiting or closed)
            if not waiting:
                return
            _, number, line = heapq.heappop(waiting)
        hold()
        module, name, sig, _ = pickle.loads(base64.b64decode(line))
        kernel = getattr(importlib.import_module(module), name)
        if isinstance(kernel, LazyKernel):
            materialize()
            kernel = kernel.dispatcher
        kernel.compile(sig)
        try:
            sys.stdout.buffer.write(b"%d\n" % number)
            sys.stdout.buffer.flush()
        except OSError:  # the run has ended: the cache is for the next one
            pass
