"""Benchmark: how fast the editor hears about a change, and how light the language layer starts.

Run: ``python benchmarks/bench_lsp.py [--lines 300] [--edits 30] [--runs 5]``.  It prints

- ``latency``: `rlang lsp` started as an editor starts it, a real client over stdio (pygls's
  ``LanguageClient``); a program of ``--lines`` lines is opened, then edited ``--edits`` times,
  one incremental change at a time as editors send them (a typo made and fixed in its middle; a
  line added at its top and removed, which moves every statement), and the time from sending
  each ``didChange`` to receiving its ``publishDiagnostics`` is measured: the parse and the
  compile of what changed and both transfers (an edit after a pause is compiled at once; the
  later edits of a burst ``lsp.DEBOUNCE_S`` after the last).
  Target (issue 26): median within 50 ms;
- ``startup``: ``rlang check programs/paper_grasp.rl`` against ``python -c "import numpy, lark"``
  (the language layer's own needs), the median of ``--runs`` runs each, interleaved, so that both
  see the same load.  Target (issue 28): at most 2x.

Tests never assert times; this script measures.  The machine is shared: compare figures of one run.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from lsprotocol import types

ROOT = Path(__file__).resolve().parents[1]

BLOCK = """# approach, then the grasp
let hover_{i} = pose(0.40, 0.05, 0.35) + (0, 0, {i}mm);
MoveTo hover_{i} with \\speed<=0.2 \\z-wall>=0.1;
MoveTo object with
  \\compliant-behaviour(M=2, D=30)
  \\visibility(margin=10px)
  \\y-wall>=-0.4;
Wait 100ms;
MoveJ [0, -45deg, 0, -135deg, 0, 90deg, 45deg] with \\timeout=10s;
"""


def program(lines: int) -> str:
    """A valid program of ``lines`` lines (whole blocks of moves, waits, lets and modifiers)."""
    block_lines = BLOCK.count("\n")
    return "".join(BLOCK.format(i=i) for i in range(max(1, round(lines / block_lines))))


def _edits(good: str, kind: str, n: int) -> list[tuple[types.Range, str, bool]]:
    """``n`` incremental edits, as an editor sends them (range, new text, whether the result has an
    error): ``typo`` misspells ``\\visibility`` in the middle of the program and fixes it again;
    ``line`` adds a line at the top (every statement moves down) and removes it again."""
    from lsprotocol import types

    def rng(line, a, b):
        return types.Range(start=types.Position(line=line, character=a), end=types.Position(line=line, character=b))

    at = good.index("\\visibility", len(good) // 2) + 1
    line, ch = good.count("\n", 0, at), at - good.rfind("\n", 0, at) - 1
    if kind == "typo":
        pair = [(rng(line, ch, ch + 10), "visibilty", True), (rng(line, ch, ch + 9), "visibility", False)]
    else:
        pair = [(rng(0, 0, 0), "\n", False), (types.Range(start=types.Position(line=0, character=0),
                                                         end=types.Position(line=1, character=0)), "", False)]
    return [pair[i % 2] for i in range(n)]


async def latency(lines: int, edits: int, kind: str) -> list[float]:
    """The change -> diagnostics times [s] of ``edits`` edits (``_edits``) of a ``lines``-line program."""
    from lsprotocol import types
    from pygls.lsp.client import LanguageClient

    client = LanguageClient("bench", "1")
    published: asyncio.Queue = asyncio.Queue()

    @client.feature(types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
    def _publish(params):
        published.put_nowait((time.perf_counter(), params))

    await client.start_io(sys.executable, "-m", "reactive_lang.cli.main", "lsp", cwd=str(ROOT))
    await client.initialize_async(types.InitializeParams(capabilities=types.ClientCapabilities()))
    client.initialized(types.InitializedParams())
    uri = (ROOT / "bench_lsp.rl").as_uri()  # never written: the text travels in the messages
    good = program(lines)
    client.text_document_did_open(types.DidOpenTextDocumentParams(
        text_document=types.TextDocumentItem(uri=uri, language_id="rlang", version=1, text=good)))
    await asyncio.wait_for(published.get(), 120)  # the first compile imports the simulator's stack
    times = []
    for version, (where, text, error) in enumerate(_edits(good, kind, edits), start=2):
        sent = time.perf_counter()
        client.text_document_did_change(types.DidChangeTextDocumentParams(
            text_document=types.VersionedTextDocumentIdentifier(uri=uri, version=version),
            content_changes=[types.TextDocumentContentChangePartial(range=where, text=text)]))
        while True:
            got, params = await asyncio.wait_for(published.get(), 60)
            if params.version == version:
                break
        assert bool(params.diagnostics) == error, params.diagnostics
        times.append(got - sent)
        await asyncio.sleep(0.1)  # typing speed: the next edit after this one's diagnostics
    await client.shutdown_async(None)
    client.exit(None)
    await client.stop()
    return times


def startup(runs: int) -> tuple[list[float], list[float]]:
    """Wall times [s] of ``rlang check programs/paper_grasp.rl`` and of ``import numpy, lark``."""
    check = [sys.executable, "-m", "reactive_lang.cli.main", "check", "programs/paper_grasp.rl"]
    bare = [sys.executable, "-c", "import numpy, lark"]
    # as on a user's machine, Python keeps the modules' bytecode (a sandbox that sets this makes
    # every start compile every module from source)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    a, b = [], []
    for _ in range(runs):
        for cmd, out in ((check, a), (bare, b)):
            t = time.perf_counter()
            subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, env=env)
            out.append(time.perf_counter() - t)
    return a, b


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lines", type=int, default=300)
    ap.add_argument("--edits", type=int, default=30)
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()
    n = program(args.lines).count("\n")
    for kind, what in (("typo", "a typo made and fixed"), ("line", "a line added at the top and removed")):
        ms = sorted(1e3 * t for t in asyncio.run(latency(args.lines, args.edits, kind)))
        print(f"latency, {n}-line program, {len(ms)} edits ({what}): median {statistics.median(ms):.1f} ms, "
              f"min {ms[0]:.1f} ms, max {ms[-1]:.1f} ms (target: median <= 50 ms)")
    check, bare = startup(args.runs)
    mc, mb = statistics.median(check), statistics.median(bare)
    print(f"startup, median of {args.runs}: rlang check programs/paper_grasp.rl {mc:.2f} s, "
          f"python -c 'import numpy, lark' {mb:.2f} s: {mc / mb:.1f}x (target: <= 2x)")


if __name__ == "__main__":
    main()
