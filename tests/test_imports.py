"""The language layer stays light: compiling a program and ``rlang check`` load none of the modules
that only running one needs (issues #26, #28).  Each case runs in a fresh interpreter, since this
one has imported everything already, with its own disk cache (``robot/disk_cache.py``): the first
compile of the default arm reads its MJCF with MuJoCo and keeps what it read; later ones load
nothing heavy."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "programs" / "paper_grasp.rl"

#: modules that only a run needs: the simulator, the kernels' compiler, the kinematics, the vision,
#: the solvers, the trajectory generator and the browser view; and of the standard library, what
#: only a run, a profile or a scenario file reads with (the background compiler's pipe, TOML, XML).
HEAVY = ("cv2", "mujoco", "numba", "pinocchio", "scipy", "qpsolvers", "clarabel", "daqp", "ruckig", "viser",
         "subprocess", "tomllib", "xml.etree.ElementTree")

_REPORT = f"import json, sys; print(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))"

CASES = {
    "compile": f"import reactive_lang as rl; rl.compile(open({str(PAPER)!r}).read())",
    "check": f"from reactive_lang.cli.main import main; assert main(['check', {str(PAPER)!r}]) == 0",
    "fmt": f"from reactive_lang.cli.main import main; assert main(['fmt', '--check', {str(PAPER)!r}]) in (0, 1)",
}


def _run(code: str, cache: Path) -> list[str]:
    """Run ``code`` in a fresh interpreter with the disk cache in ``cache``; the HEAVY modules it loaded."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
           "RLANG_CACHE_DIR": str(cache)}
    out = subprocess.run([sys.executable, "-c", f"{code}\n{_REPORT}"], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def warm_cache(tmp_path_factory) -> Path:
    """A disk cache after one compile: the cold compile read the arm with MuJoCo and kept it."""
    cache = tmp_path_factory.mktemp("rlang-cache")
    assert "mujoco" in _run(CASES["compile"], cache), "a cold cache must read the MJCF (else this test proves nothing)"
    assert sorted(p.name.split("-")[0] for p in cache.iterdir()) == ["default", "lark"]
    return cache


@pytest.mark.parametrize("case", sorted(CASES))
def test_language_layer_loads_no_heavy_module(case: str, warm_cache: Path) -> None:
    """Compile the paper program, ``rlang check`` it or ``rlang fmt --check`` it, then list the
    ``HEAVY`` modules loaded.

    Args:
        case: a key of ``CASES``.
        warm_cache: the disk cache after a first compile.
    """
    loaded = _run(CASES[case], warm_cache)
    assert loaded == [], f"{case} loaded {loaded}"


def test_the_disk_cache_keys_a_file_by_its_place_and_its_bytes(tmp_path):
    """Two checkouts with the same arm.xml must not share the cached spec: it holds the file's
    absolute path (``RobotSpec.model_path``), so a copy elsewhere makes a new entry; the same file
    edited makes a new entry too."""
    from reactive_lang.robot.disk_cache import key_of

    a, b = tmp_path / "a" / "arm.xml", tmp_path / "b" / "arm.xml"
    for f in (a, b):
        f.parent.mkdir()
        f.write_text("<mujoco/>")
    assert key_of("spec", (a,)) != key_of("spec", (b,))
    before = key_of("spec", (a,))
    a.write_text("<mujoco model='x'/>")
    assert key_of("spec", (a,)) != before
    assert key_of("spec", (a,)) == key_of("spec", (a,))


def test_mujoco_is_imported_only_through_the_gateway_that_picks_offscreen_rendering():
    """mujoco chooses its GL backend when first imported: every ``import mujoco`` of the package goes
    through ``reactive_lang/mjgl.py``, which sets ``MUJOCO_GL=egl`` first where it is unset."""
    import re

    direct = re.compile(r"^\s*(import mujoco\s*(#.*)?$|from mujoco\b)", re.M)
    found = [f"{p.relative_to(ROOT)}:{s[:m.start()].count(chr(10)) + 1}"
             for p in sorted((ROOT / "reactive_lang").rglob("*.py")) if p.name != "mjgl.py"
             for s in [p.read_text()] for m in direct.finditer(s)]
    assert found == [], f"import mujoco through reactive_lang.mjgl: {found}"


def _fresh(code: str, cache: Path, **env) -> subprocess.CompletedProcess:
    """``code`` in a fresh interpreter with the disk cache ``cache``, MUJOCO_GL and DISPLAY unset
    (plus ``env``)."""
    base = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
    base.update(PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
                RLANG_CACHE_DIR=str(cache), **env)
    return subprocess.run([sys.executable, "-W", "ignore", "-c", code], cwd=ROOT, env=base,
                          capture_output=True, text=True, timeout=300)


def test_the_language_layer_leaves_the_environment_alone_and_the_simulator_renders_offscreen(warm_cache):
    """``import reactive_lang`` and a compile (a warm cache: no MJCF read) set nothing in ``os.environ``; loading the simulator
    sets ``MUJOCO_GL=egl`` (unset before), and a user's own choice is kept."""
    code = ("import os, reactive_lang as rl; rl.compile('Wait 0.1s;'); print(os.environ.get('MUJOCO_GL'));"
            "from reactive_lang.sim.world import World; print(os.environ.get('MUJOCO_GL'))")
    out = _fresh(code, warm_cache)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["None", "egl"]
    out = _fresh(code, warm_cache, MUJOCO_GL="osmesa")
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["osmesa", "osmesa"]


def test_a_camera_run_after_mujoco_chose_a_display_backend_fails_with_the_fix(tmp_path):
    """A user who imports mujoco before reactive_lang, MUJOCO_GL unset and no display: mujoco picks
    GLFW, which cannot render headless.  The camera run fails (log and summary kept) with a reason
    that names the backend and the fix, not an internal error."""
    code = ("import mujoco, json, reactive_lang as rl\n"
            "r = rl.run(rl.compile('Wait 0.1s;'), camera=True)\n"
            "print(json.dumps([r.status, r.reason]))")
    out = _fresh(code, tmp_path)
    assert out.returncode == 0, out.stderr
    status, reason = json.loads(out.stdout.strip().splitlines()[-1])
    assert status == "failed"
    assert reason.startswith("the eye camera cannot render offscreen") and "glfw" in reason
    assert "MUJOCO_GL=egl" in reason and "internal error" not in reason
    assert "leaked" not in out.stderr, out.stderr[-2000:]
