"""The language layer stays light: compiling a program and ``rlang check`` load none of the modules
that only running one needs (issues #26, #28).  Each case runs in a fresh interpreter, since this
one has imported everything already."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "programs" / "paper_grasp.rl"

#: modules that only a run needs.  mujoco, numba and pinocchio still load on compile (the default
#: robot is read with MuJoCo and the compiler's modifiers build numba-backed constraints), so they
#: are not listed yet.
HEAVY = ("cv2",)

_REPORT = f"import json, sys; print(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))"

CASES = {
    "compile": f"import reactive_lang as rl; rl.compile(open({str(PAPER)!r}).read())",
    "check": f"from reactive_lang.cli.main import main; assert main(['check', {str(PAPER)!r}]) == 0",
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_language_layer_loads_no_heavy_module(case: str) -> None:
    """Compile the paper program, or ``rlang check`` it, then list the ``HEAVY`` modules loaded.

    Args:
        case: a key of ``CASES``.
    """
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run([sys.executable, "-c", f"{CASES[case]}\n{_REPORT}"], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    loaded = json.loads(out.stdout.strip().splitlines()[-1])
    assert loaded == [], f"{case} loaded {loaded}"
