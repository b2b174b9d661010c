"""Soak: 10 minutes of simulated time, moves between poses with pushes, log spilled to disk.

Reports, per simulated minute, the process RSS (anonymous and file-backed apart) and the median cycle time, so that memory growth
after the first minute and any drift of the cycle time are visible.  Camera off (the program has
no visibility constraint) so the 600 s take a few minutes.

Run: ``python benchmarks/soak.py [--minutes 10]``.
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time

import numpy as np

from reactive_lang.runtime.log import RunLog
from reactive_lang.runtime.session import RunOptions, Session
from reactive_lang.sim.scenario import Push, Scenario

PROGRAM = r"""
always \y-wall>=-0.3 \z-wall>=0.12;
MoveTo pose(0.45, -0.20, 0.30) with \compliant-behaviour;
MoveTo pose(0.35, 0.25, 0.45) with \compliant-behaviour;
Wait 0.5s with \compliant-behaviour;
"""


def rss_mb() -> tuple[float, float, float]:
    """The process's resident memory [MB]: total, anonymous (heap: a leak shows here) and
    file-backed (among them the spilled log chunks that were read back through their memory maps;
    the kernel can drop those pages at any time)."""
    fields = {}
    with open("/proc/self/status") as fh:
        for line in fh:
            key, _, value = line.partition(":")
            if key in ("VmRSS", "RssAnon", "RssFile"):
                fields[key] = int(value.split()[0]) / 1024
    if "VmRSS" not in fields:
        total = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        return total, float("nan"), float("nan")
    return fields["VmRSS"], fields.get("RssAnon", float("nan")), fields.get("RssFile", float("nan"))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=10.0)
    args = ap.parse_args()
    horizon = 60.0 * args.minutes
    pushes = tuple(Push(start=t, duration=0.8, force=(0.0, (-1) ** i * 20.0, 0.0))
                   for i, t in enumerate(np.arange(5.0, horizon, 20.0)))
    session = Session(Scenario(pushes=pushes, max_time_s=horizon + 60), RunOptions(camera=False))
    with tempfile.TemporaryDirectory() as spill:
        session.recorder.log = RunLog(spill, nq=session.robot.nq)
        program = session.load(PROGRAM, "soak.rl")
        minute, per_minute, times = 1, [], []
        session.cycle_hooks.append(lambda s, cmd, t: times.append(t["total"] + t["snapshot"]))
        t0 = time.perf_counter()
        while session.t < horizon:
            for st in program.statements:
                session.execute(st)
            while session.t >= 60.0 * minute:
                per_minute.append((minute, rss_mb(), float(np.median(times)) if times else float("nan")))
                times.clear()
                minute += 1
        wall = time.perf_counter() - t0
        for m, (rss, anon, file), med in per_minute:
            print(f"minute {m:2d}: RSS {rss:7.1f} MB (anonymous {anon:7.1f}, file-backed {file:7.1f}), "
                  f"cycle median {med:6.1f} µs")
        if not per_minute:  # shorter than a simulated minute: one sample at the end
            per_minute.append((0, rss_mb(), float(np.median(times)) if times else float("nan")))
        growth = [last - first for first, last in zip(per_minute[0][1], per_minute[-1][1])]
        print(f"{session.t:.0f} s simulated in {wall:.0f} s; {session.log.rows} cycles; "
              f"RSS growth after the first minute: {growth[0]:.1f} MB (anonymous {growth[1]:.1f}, "
              f"file-backed {growth[2]:.1f}); "
              f"statements: {len(session.results)}, failed: {sum(r.status != 'completed' for r in session.results)}")
        for r in session.results:
            if r.status != "completed":
                print(f"  line {r.line} {r.kind}: {r.status}: {r.reason}")


if __name__ == "__main__":
    main()
