"""Benchmark: ``rlang check`` stays linear in the program's size (issue 17).

Run: ``python benchmarks/bench_check.py [--sizes 1000 10000 100000]``.  For each size N it times
parse + compile + rendering of the errors (what ``rlang check`` does after reading the file) on

- ``valid``: N statements that compile (moves, waits, walls);
- ``errors``: N statements, each with one semantic error (an unknown modifier);
- ``unit``: one quantity whose unit is N characters long (``split_quantity`` was quadratic).

and prints the time and the ratio to the previous size: about 10 for a 10x larger input when the
work is linear (about 100 when it is quadratic).  Tests never assert times; this script measures.
"""

from __future__ import annotations

import argparse
import time

from reactive_lang.lang.compiler import compile_program
from reactive_lang.lang.errors import RlangError
from reactive_lang.lang.parser import parse

STATEMENTS = ("MoveTo pose(0.40, 0.05, 0.35) with \\speed<=0.2;", "Wait 100ms;",
              "MoveTo pose(0.40, 0.05, 0.35) + (1cm, 0, 0) with \\z-wall>=0.1;")


def source(kind: str, n: int) -> str:
    if kind == "valid":
        return "\n".join(STATEMENTS[i % len(STATEMENTS)] for i in range(n)) + "\n"
    if kind == "errors":
        return "".join(f"MoveTo pose(0.40, 0.05, 0.35) with \\bogus{i};\n" for i in range(n))
    if kind == "unit":
        return "Wait 3" + "x" * n + ";\n"
    raise ValueError(kind)


def check(text: str) -> int:
    """parse + compile + render, as ``rlang check``; returns the number of errors."""
    try:
        compile_program(parse(text, "bench.rl"), text)
        return 0
    except RlangError as exc:
        exc.render()
        return len(exc.diagnostics)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000, 100000])
    args = ap.parse_args()
    check(source("valid", 10))  # grammar loaded, caches warm
    print(f"{'input':8s} {'size':>8s} {'chars':>10s} {'errors':>7s} {'time s':>9s} {'ratio':>6s}")
    for kind in ("valid", "errors", "unit"):
        prev = None
        for n in args.sizes:
            text = source(kind, n)
            t0 = time.perf_counter()
            errors = check(text)
            dt = time.perf_counter() - t0
            ratio = f"{dt / prev:6.1f}" if prev else "     -"
            print(f"{kind:8s} {n:8d} {len(text):10d} {errors:7d} {dt:9.3f} {ratio}", flush=True)
            prev = dt


if __name__ == "__main__":
    main()
