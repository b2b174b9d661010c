"""Benchmark: real-time factor of the closed loop with the camera in it (issue target: >= 4×).

Runs the paper's experiment 2 headless and reports simulated time / wall time of the run itself
(model loading and the numba cache excluded), plus the camera frame cost (render + detection)
measured synchronously.  In the loop the frames render and are examined on the render thread
(``sim/render.py``), overlapping the control cycles.

``--share`` measures what the camera's frames cost the loop: the run with the camera live,
alternating with the same run fed its frames' detections from a recording (nothing rendered or
examined; the run is the same to the bit, checked on the joint trajectory), each as the sum of
the log's cycle times (issue 28's figure: simulated time over it).

Run: ``python benchmarks/bench_realtime.py [--share]``.
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import Future
from pathlib import Path

import numpy as np

from reactive_lang.runtime.session import RunOptions, Session
from reactive_lang.sim.scenario import load_scenario
from reactive_lang.vision.camera import detect_ball

ROOT = Path(__file__).resolve().parents[1]
RUNS = 5


def share(scenario, source: str, repeats: int = 3) -> None:
    """The cycle-time sum with the camera live against the same run with its detections replayed."""
    recorded: list[Future] = []

    def run(mode: str) -> tuple[float, np.ndarray, np.ndarray]:
        session = Session(scenario, RunOptions())
        program = session.load(source, "paper_grasp.rl")
        session.world.render("eye")
        live, replay = session.world.render_async, iter(recorded)

        def render_async(*args, **kwargs) -> Future:
            if mode == "replay":
                done: Future = Future()
                done.set_result(next(replay).result())
                return done
            frame = live(*args, **kwargs)
            if mode == "record":
                recorded.append(frame)
            return frame

        session.world.render_async = render_async
        session.run_program(program)
        log = session.recorder.log
        t, c, q = session.t, log.column("cycle_time_us", 0), log.column("q", 0)
        session.close()
        return t, np.asarray(c), np.asarray(q)

    _, _, q_ref = run("record")
    sums: dict[str, list[float]] = {"live": [], "replay": []}
    for rep in range(repeats):
        for mode in ("live", "replay") if rep % 2 == 0 else ("replay", "live"):
            t, c, q = run(mode)
            assert np.array_equal(q, q_ref), "the replayed run differs from the live one"
            sums[mode].append(float(np.sum(c)) / 1e6)
    for mode, v in sums.items():
        print(f"{mode:6s}: cycle-time sum median {np.median(v):.3f} s for {t:.2f} s simulated = "
              f"{t / np.median(v):.2f}x real time (runs: {', '.join(f'{x:.3f}' for x in v)})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--share", action="store_true", help="the camera's share of the cycle-time sum")
    args = ap.parse_args()
    scenario = load_scenario(ROOT / "programs" / "scenarios" / "paper_push.toml")
    source = (ROOT / "programs" / "paper_grasp.rl").read_text()
    if args.share:
        share(scenario, source)
        return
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
