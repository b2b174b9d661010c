"""Benchmark: joint-space robust bounds for 7 joints in one call (issue: <= 10 µs median).

Run: ``python benchmarks/bench_bounds.py``.  Prints median and p99 over 20,000 timed calls.
"""

from __future__ import annotations

import time

import numpy as np

from reactive_lang.control.bounds import JointLimitBounds, Uncertainty, upper_bound
from reactive_lang.robot.model import RobotModel


def timeit_us(fn, reps: int = 20000) -> np.ndarray:
    fn()
    out = np.empty(reps)
    for i in range(reps):
        t0 = time.perf_counter_ns()
        fn()
        out[i] = (time.perf_counter_ns() - t0) / 1e3
    return out


def main() -> None:
    lim = RobotModel().limits
    rng = np.random.default_rng(0)
    q = rng.uniform(lim.q_min, lim.q_max)
    qd = rng.uniform(-1, 1, 7) * lim.qd_max
    unc = Uncertainty.symmetric(1e-4, 1e-3)
    jb = JointLimitBounds(lim.q_min, lim.q_max, lim.qd_max, lim.qdd_max, 0.004, unc)
    t_joint = timeit_us(lambda: jb(q, qd))
    t_wall = timeit_us(lambda: upper_bound(0.1, 0.2, 0.4, 2.0, 0.004, unc), reps=5000)
    for name, t in (("JointLimitBounds (7 joints, both sides + velocity)", t_joint),
                    ("upper_bound (one scalar, general wrapper)", t_wall)):
        print(f"{name:55s} median {np.median(t):6.2f} µs   p99 {np.percentile(t, 99):6.2f} µs")


if __name__ == "__main__":
    main()
