"""The kernels' cold start (``reactive_lang/jit.py``): a kernel missing from numba's cache says so
once, is served by its Python source while a background process compiles it (started before
the first call where the cache holds no kernel), and is numba's compiled code once the cache holds
it, silently."""

import os
import subprocess
import sys
import time
from pathlib import Path

from reactive_lang import jit

ROOT = Path(__file__).resolve().parents[1]
CALL = ("from reactive_lang import jit; jit.announce(); import numpy as np; from reactive_lang.linalg import cross3;"
        "jit.start_early(); started = jit._compiler is not None;"
        "print(cross3(np.array([1.0, 2.0, 3.0]), np.array([-2.0, 0.5, 4.0])).tolist(), cross3._compiled, started)")


def test_a_cold_kernel_says_so_once_runs_its_source_and_is_compiled_code_when_warm(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "numba"))
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    env.pop("RLANG_JIT", None)
    expected = str([2.0 * 4.0 - 3.0 * 0.5, 3.0 * -2.0 - 1.0 * 4.0, 1.0 * 0.5 - 2.0 * -2.0])
    cold = subprocess.run([sys.executable, "-c", CALL], capture_output=True, text=True, env=env, timeout=300)
    assert cold.returncode == 0, cold.stderr
    assert cold.stderr.splitlines() == [jit.NOTICE]
    # the Python source; the compiling process started before the call (no kernel in the cache)
    assert cold.stdout.split() == [*expected.split(), "False", "True"]
    assert jit.wait_compiled(300)  # the background process has filled the cache
    warm = subprocess.run([sys.executable, "-c", CALL], capture_output=True, text=True, env=env, timeout=300)
    assert warm.returncode == 0, warm.stderr
    assert warm.stderr == ""
    # numba's compiled code, from the cache, and no compiling process: start_early found its index
    assert warm.stdout.split() == [*expected.split(), "True", "False"]


#: A process whose kernel is compiled and that goes on running: its compiling process is idle.
IDLE = CALL + "; import sys; sys.stdin.read()"
#: Another process, cold on another kernel: does it get that kernel compiled meanwhile?
OTHER = ("from reactive_lang import jit; import time, numpy as np; from reactive_lang.linalg import rotation_angle;"
         "a, b = np.eye(3), np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]); end = time.monotonic() + 240\n"
         "while True:\n    rotation_angle(a, b)\n"
         "    if rotation_angle._compiled or time.monotonic() > end: break\n    time.sleep(0.2)\n"
         "print(rotation_angle._compiled)")


def test_an_idle_compiling_process_does_not_keep_another_from_compiling(tmp_path, monkeypatch):
    """A campaign's parent asks for a few kernels, then only gathers its workers' trials; its
    compiling process, idle, used to keep the cache folder's lock to the end, and the workers'
    compilers waited on it: every trial ran the kernels' Python sources (found re-running the
    200-trial campaigns)."""
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "numba"))
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    env.pop("RLANG_JIT", None)
    first = subprocess.Popen([sys.executable, "-c", IDLE], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                             stderr=subprocess.DEVNULL, text=True, env=env)
    try:
        assert first.stdout.readline()  # it ran cross3 (cold) and goes on, its compiler alive
        deadline = time.monotonic() + 240
        while not any((tmp_path / "numba").rglob("*cross3*.nbi")) and time.monotonic() < deadline:
            time.sleep(0.2)  # cross3 compiled: the first compiler is idle from now on
        other = subprocess.run([sys.executable, "-c", OTHER], capture_output=True, text=True, env=env, timeout=300)
        assert other.returncode == 0, other.stderr
        assert other.stdout.split() == ["True"]  # compiled while the first process still runs
        assert first.poll() is None
    finally:
        first.kill()
        first.wait()
