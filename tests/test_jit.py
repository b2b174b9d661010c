"""The kernels' cold start (``reactive_lang/jit.py``): a kernel missing from numba's cache says so
once, is served by its Python source while a background process compiles it (started before
the first call where the cache holds no kernel), and is numba's compiled code once the cache holds
it, silently."""

import os
import subprocess
import sys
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
