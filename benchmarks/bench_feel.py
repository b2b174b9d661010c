"""The speed users feel (issue 28's table), measured side by side with another commit.

Run: ``python benchmarks/bench_feel.py [--against REF] [--repeats N] [--rows ROW ...] [--json]``
from the repository root.  ``--against`` (default ``HEAD~1``) is checked out into a temporary git
worktree; every measurement runs as a fresh subprocess with ``PYTHONPATH`` pointing at one tree or
the other, alternating between the two trees, so both see the same machine.  Figures are medians
of ``--repeats`` runs (default 3); each row prints its target as a same-run ratio.

Rows (``--rows``, default all):

- ``cold``: the first ``rlang run`` of a short camera-less program with an empty numba cache
  (``NUMBA_CACHE_DIR`` a fresh folder), against a second run with that cache warm (once a tree
  that compiles in the background has finished: ``background_after_s`` is how long that took
  after the cold run's end).  Target: cold <= 1.3x warm.  Also reports whether the cold run
  printed anything while it compiled (with its output redirected to a file) and whether its log
  equals the warm run's, bit for bit.
- ``check``: ``rlang check programs/paper_grasp.rl`` against a bare ``python -c "import numpy,
  lark"``.  Target <= 2x.
- ``imports``: which heavy modules ``import reactive_lang; reactive_lang.compile(...)`` loads
  (mujoco, numba, cv2, pinocchio, scipy, ruckig, viser): the language layer should need none of them.
- ``sweep``: a robust campaign of 20 trials on 2 jobs against one warm run of the same program
  (``rl.run``, camera off, same scenario).  Target <= 4x.
- ``cycle``: ``rlang bench --json`` (camera off): the total cycle's median against mink's IK step
  in the same run.  Target <= 0.5x.
- ``camera``: the paper run with the camera (``rlang run programs/paper_grasp.rl`` on its push
  scenario): simulated time over the sum of the log's cycle times.  Target >= 5x real time.
- ``walls``: rows per added wall: ``rlang bench`` with 0 and 8 extra walls; the extra time per
  added row [µs].

Nothing here is asserted: it prints what it measured (docs/performance.md keeps the figures).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
ROWS = ("cold", "check", "imports", "sweep", "cycle", "camera", "walls")
SHORT = "MoveTo pose(0.45, 0.10, 0.35) with \\z-wall>=0.2 \\speed<=0.3;\nWait 0.2s;\n"
HEAVY = ("mujoco", "numba", "cv2", "pinocchio", "scipy", "ruckig", "viser")
#: Waits until a tree that compiles its kernels in the background has finished (``jit.wait_compiled``).
WAIT = [sys.executable, "-c", "from reactive_lang import jit\nif hasattr(jit, 'wait_compiled'): jit.wait_compiled()"]


def _run(tree: Path, args: list[str], env: dict | None = None, timeout: float = 1800) -> tuple[float, subprocess.CompletedProcess]:
    """Run ``args`` with ``tree`` first on the import path; (wall seconds, completed process)."""
    full = {**os.environ, "PYTHONPATH": str(tree), **(env or {})}
    # as on a user's machine, Python keeps the modules' bytecode (some sandboxes set this, and then
    # every start compiles every module from source)
    full.pop("PYTHONDONTWRITEBYTECODE", None)
    t0 = time.perf_counter()
    proc = subprocess.run(args, cwd=tree, env=full, capture_output=True, text=True, timeout=timeout)
    return time.perf_counter() - t0, proc


def _rlang(*args: str) -> list[str]:
    return [sys.executable, "-c", "import sys; from reactive_lang.cli.main import main; sys.exit(main())", *args]


def row_cold(tree: Path, work: Path) -> dict:
    prog = work / "short.rl"
    prog.write_text(SHORT)
    cache = Path(tempfile.mkdtemp(prefix="numba-", dir=work))
    env = {"NUMBA_CACHE_DIR": str(cache)}
    out = ["run", str(prog), "--no-camera", "--log", str(work / "c.npz"), "--summary", str(work / "c.json")]
    cold, p1 = _run(tree, _rlang(*out), env)
    out = ["run", str(prog), "--no-camera", "--log", str(work / "w.npz"), "--summary", str(work / "w.json")]
    background, _ = _run(tree, WAIT, env)  # the warm run finds what the background compiled
    warm, p2 = _run(tree, _rlang(*out), env)
    same = _same_log(work / "c.npz", work / "w.npz") if p1.returncode == p2.returncode == 0 else False
    return {"cold_s": cold, "warm_s": warm, "ratio": cold / warm, "target": "<= 1.3",
            "background_after_s": background, "cold_log_equals_warm": same,
            "cold_printed": bool((p1.stdout + p1.stderr).strip()), "rc": [p1.returncode, p2.returncode]}


def _same_log(a: Path, b: Path) -> bool:
    """Whether two runs' logs hold the same values, bit for bit, timings (``*_us``) aside."""
    x, y = np.load(a), np.load(b)
    return x.files == y.files and all(k.endswith("_us") or np.array_equal(x[k], y[k], equal_nan=x[k].dtype.kind == "f")
                                      for k in x.files)


def row_check(tree: Path, work: Path) -> dict:
    check, p = _run(tree, _rlang("check", "programs/paper_grasp.rl"))
    bare, _ = _run(tree, [sys.executable, "-c", "import numpy, lark"])
    return {"check_s": check, "bare_s": bare, "ratio": check / bare, "target": "<= 2", "rc": p.returncode}


def row_imports(tree: Path, work: Path) -> dict:
    code = ("import sys, json, reactive_lang as rl; rl.compile('MoveTo pose(0.4, 0.1, 0.3);');"
            f"print(json.dumps([m for m in {list(HEAVY)!r} if m in sys.modules]))")
    _, p = _run(tree, [sys.executable, "-c", code])
    loaded = json.loads(p.stdout.strip().splitlines()[-1]) if p.returncode == 0 else ["<failed>"]
    return {"heavy_loaded": loaded, "target": "none"}


def row_sweep(tree: Path, work: Path) -> dict:
    scen = "programs/scenarios/paper_push.toml"
    prog = work / "sweep.rl"
    prog.write_text(SHORT)
    out = work / f"sweep-{time.monotonic_ns()}"
    one_code = ("import reactive_lang as rl, time; from reactive_lang.sim.scenario import load_scenario;"
                f"p = rl.compile(open({str(prog)!r}).read()); s = load_scenario({scen!r});"
                "rl.run(p, scenario=s, camera=False); t0 = time.perf_counter();"
                "rl.run(p, scenario=s, camera=False); print(time.perf_counter() - t0)")
    _, p1 = _run(tree, [sys.executable, "-c", one_code])
    one = float(p1.stdout.strip().splitlines()[-1]) if p1.returncode == 0 else float("nan")
    sweep, p2 = _run(tree, _rlang("sweep", str(prog), "--scenario", scen, "--trials", "20", "--jobs", "2",
                                  "--out", str(out)))
    return {"sweep_s": sweep, "one_warm_run_s": one, "ratio": sweep / one, "target": "<= 4", "rc": p2.returncode}


def _bench(tree: Path, program: Path | None, cycles: int = 3000) -> dict:
    args = ["bench", "--json", "--cycles", str(cycles)] + ([str(program)] if program else [])
    _, p = _run(tree, _rlang(*args))
    return json.loads(p.stdout) if p.returncode == 0 else {}


def row_cycle(tree: Path, work: Path) -> dict:
    b = _bench(tree, None)
    if not b:
        return {"error": "rlang bench failed"}
    return {"total_us": b["total"]["median_us"], "mink_us": (b.get("peer_mink") or {}).get("median_us"),
            "ratio": b.get("ratio_total_to_mink"), "target": "<= 0.5"}


def row_camera(tree: Path, work: Path) -> dict:
    log = work / f"cam-{time.monotonic_ns()}.npz"
    _, p = _run(tree, _rlang("run", "programs/paper_grasp.rl", "--scenario", "programs/scenarios/paper_push.toml",
                             "--log", str(log), "--summary", str(log.with_suffix(".json"))))
    if not log.exists():
        return {"error": f"run failed (rc {p.returncode})"}
    a = np.load(log)
    busy = float(np.sum(a["cycle_time_us"])) / 1e6
    sim = float(a["t"][-1] - a["t"][0])
    return {"sim_s": sim, "cycle_sum_s": busy, "ratio": sim / busy, "target": ">= 5"}


def row_walls(tree: Path, work: Path) -> dict:
    base = "MoveTo pose(0.45, -0.20, 0.30);\nMoveTo pose(0.35, 0.25, 0.45);\n"
    walls = " ".join(f"\\x-wall>={-0.9 - 0.01 * i}" for i in range(8))
    p0, p8 = work / "w0.rl", work / "w8.rl"
    p0.write_text("always \\y-wall>=-0.25 \\z-wall>=0.15;\n" + base)
    p8.write_text(f"always \\y-wall>=-0.25 \\z-wall>=0.15 {walls};\n" + base)
    b0, b8 = _bench(tree, p0), _bench(tree, p8)
    if not (b0 and b8):
        return {"error": "rlang bench failed"}
    rows = b8["qp_size"]["constraints"] - b0["qp_size"]["constraints"]
    extra = b8["total"]["median_us"] - b0["total"]["median_us"]
    return {"added_rows": rows, "extra_us": extra, "us_per_row": extra / rows if rows else None,
            "target": "linear"}


MEASURE = {"cold": row_cold, "check": row_check, "imports": row_imports, "sweep": row_sweep,
           "cycle": row_cycle, "camera": row_camera, "walls": row_walls}


def _median(runs: list[dict]) -> dict:
    """Per key, the median of the numeric values over the runs (other values from the first run)."""
    out = dict(runs[0])
    for k, v in runs[0].items():
        vals = [r.get(k) for r in runs]
        if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in vals):
            out[k] = float(np.median(vals))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--against", default="HEAD~1", help="git ref to compare with (default HEAD~1)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--rows", nargs="+", choices=ROWS, default=list(ROWS))
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-feel-") as tmp:
        tmp = Path(tmp)
        other = tmp / "other"
        subprocess.run(["git", "worktree", "add", "--detach", "-q", str(other), args.against], cwd=ROOT, check=True)
        try:
            trees = {"this": ROOT, args.against: other}
            for tree in trees.values():  # fill each tree's own numba cache (__pycache__) first
                (tmp / "warm.rl").write_text(SHORT)
                _run(tree, _rlang("run", str(tmp / "warm.rl"), "--no-camera", "--log", str(tmp / "w.npz"),
                                  "--summary", str(tmp / "w.json")))
                _run(tree, WAIT)
            results: dict = {row: {name: [] for name in trees} for row in args.rows}
            for row in args.rows:
                for rep in range(args.repeats):
                    order = list(trees.items()) if rep % 2 == 0 else list(trees.items())[::-1]
                    for name, tree in order:
                        work = tmp / f"{name.replace('/', '_')}-{row}-{rep}"
                        work.mkdir()
                        results[row][name].append(MEASURE[row](tree, work))
                summary = {name: _median(runs) for name, runs in results[row].items()}
                results[row] = summary
                if not args.json:
                    print(f"{row:8s} " + "  |  ".join(f"{name}: " + ", ".join(
                        f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}" for k, v in s.items())
                        for name, s in summary.items()), flush=True)
            if args.json:
                print(json.dumps(results, indent=1))
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(other)], cwd=ROOT)


if __name__ == "__main__":
    main()
