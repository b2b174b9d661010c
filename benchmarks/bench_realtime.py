"""Benchmark: real-time factor of the closed loop with the camera in it (issue target: >= 4×).

Runs the paper's experiment 2 headless and reports simulated time / wall time of the run itself
(model loading and the numba cache excluded), plus the camera frame cost (render + detection)
measured synchronously.  In the loop the frames render and are examined on the render thread
(``sim/render.py``), overlapping the control cycles.

Run: ``python benchmarks/bench_realtime.py``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from reactive_lang.runtime.session import RunOptions, Session
from reactive_lang.sim.scenario import load_scenario
from reactive_lang.vision.camera import detect_ball

ROOT = Path(__file__).resolve().parents[1]
RUNS = 5


def main() -> None:
    scenario = load_scenario(ROOT / "programs" / "scenarios" / "paper_push.toml")
    source = (ROOT / "programs" / "paper_grasp.rl").read_text()
    factors = []
    for _ in range(RUNS):
        session = Session(scenario, RunOptions())
        program = session.load(source, "paper_grasp.rl")
        session.world.render("eye")  # create the GL context outside the timed part
        t0 = time.perf_counter()
        session.run_program(program)
        factors.append((session.t, time.perf_counter() - t0))
    frame = []
    for _ in range(100):
        t0 = time.perf_counter()
        detect_ball(session.world.render("eye"))
        frame.append((time.perf_counter() - t0) * 1e3)
    ratios = [sim / wall for sim, wall in factors]
    sim, wall = factors[int(np.argsort(ratios)[RUNS // 2])]
    print(f"median of {RUNS} runs: {sim:.2f} s simulated in {wall:.2f} s = {sim / wall:.2f}× real time "
          f"(runs: {', '.join(f'{r:.2f}' for r in sorted(ratios))})")
    print(f"camera frame (render 320×240 + detection): median {np.median(frame):.2f} ms, "
          f"p99 {np.percentile(frame, 99):.2f} ms")


if __name__ == "__main__":
    main()
