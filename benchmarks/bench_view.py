"""Benchmark: the browser view (``rlang view``) on a run, in headless Chromium without a GPU.

Reports the server's start-up (import, scene export, first draw), the time until the page's
controls are up in the browser, the page's frame rate (requestAnimationFrame over 5 s, software
WebGL), a scrub's server-side cost, and the same for the run tiled to 50 000 rows.  With
``--figure PATH`` it also saves the page's screenshot (docs/figures/view.png).

Run: ``python benchmarks/bench_view.py out/paper_grasp [--figure docs/figures/view.png]``
(needs the ``view`` and ``test`` extras and Debian's ``chromium``).
"""

from __future__ import annotations

import argparse
import resource
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

CHROMIUM_ARGS = ["--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
FPS_JS = """() => new Promise(r => { let n = 0; const t0 = performance.now();
  function f() { n++; if (performance.now() - t0 < 5000) requestAnimationFrame(f);
                 else r(n / ((performance.now() - t0) / 1000)); }
  requestAnimationFrame(f); })"""
GUI_JS = "() => Array.from(document.querySelectorAll('label')).some(l => l.innerText.trim() === 'now')"


def tiled(run: Path, rows: int, out: Path) -> Path:
    """The run's log repeated to ``rows`` rows (time continued at 4 ms), with its summary."""
    with np.load(run / "log.npz") as npz:
        a = {k: npz[k] for k in npz.files}
    k = len(a["t"])
    reps = rows // k + 1
    big = {key: (np.concatenate([v] * reps)[:rows] if v.ndim and v.shape[0] == k else v) for key, v in a.items()}
    big["t"] = np.arange(rows) * 0.004
    out.mkdir(parents=True, exist_ok=True)
    np.savez(out / "log.npz", **big)
    shutil.copy(run / "summary.json", out / "summary.json")
    return out


def measure(run: Path, browser, figure: Path | None = None) -> None:
    from reactive_lang.web.server import free_port, open_replay

    t0 = time.perf_counter()
    view = open_replay(str(run), port=free_port())
    t_open = time.perf_counter() - t0
    costs = []
    for row in np.linspace(0, view.data.rows - 1, 20).astype(int):
        t = time.perf_counter()
        view.show(row)
        costs.append(time.perf_counter() - t)
    try:
        page = browser.new_page(viewport={"width": 1280, "height": 760})
        t = time.perf_counter()
        page.goto(view.url)
        page.wait_for_function(GUI_JS, timeout=300_000)
        t_page = time.perf_counter() - t
        time.sleep(5)
        fps = page.evaluate(FPS_JS)
        print(f"{run}: {view.data.rows} rows: server up {t_open:.2f} s, a scrub {1e3 * np.median(costs):.1f} ms "
              f"(max {1e3 * max(costs):.1f}), page controls up {t_page:.1f} s, {fps:.1f} frames/s")
        if figure is not None:
            view._time.value = float(view.data.a["t"][int(view.data.rows * 0.55)])
            time.sleep(5)
            page.mouse.click(290, 85)  # close viser's "software WebGL" notice (top left)
            time.sleep(2)
            page.screenshot(path=str(figure), timeout=300_000)
        page.close()
    finally:
        view.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path, help="a run's output folder (log.npz and summary.json)")
    ap.add_argument("--figure", type=Path, help="save the page's screenshot there")
    args = ap.parse_args()
    from playwright.sync_api import sync_playwright

    t = time.perf_counter()
    import viser  # noqa: F401

    print(f"import viser {time.perf_counter() - t:.2f} s")
    with sync_playwright() as p, tempfile.TemporaryDirectory() as tmp:
        browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=CHROMIUM_ARGS)
        measure(args.run, browser, args.figure)
        measure(tiled(args.run, 50_000, Path(tmp)), browser)
        browser.close()
    print(f"peak memory of this process {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")


if __name__ == "__main__":
    main()
