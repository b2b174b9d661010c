"""What a newcomer reads first agrees with itself (issue 23, newcomer experience): the README's
quick start, and the campaign's figures where two documents give them."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _doc(name: str) -> str:
    return (ROOT / name).read_text(encoding="utf-8")


def test_the_quick_start_makes_a_virtual_environment_first_and_says_how_long_the_suite_takes():
    quick = _doc("README.md").split("## Quick start", 1)[1].split("```bash", 1)[1].split("```", 1)[0]
    commands = [line.split("#", 1)[0].strip() for line in quick.strip().splitlines()]
    assert commands[0] == "python3 -m venv .venv && . .venv/bin/activate"
    assert commands[1].startswith("pip install -e") and commands[2] == "pytest"
    assert re.search(r"pytest\s+# the whole suite: about \d+-\d+ minutes on a 2-core machine", quick)


def test_the_paper_reproduction_quotes_the_reliability_campaign():
    """paper-reproduction.md said 184 of 200 robust trials completed where reliability.md's
    campaign says 200, and 37 nominal trials with the ball beyond the clear view where the
    campaign's table says 38."""
    table = _doc("docs/reliability.md").split("| 200 trials each |", 1)[1].split("\n\n", 1)[0]
    rows = {r.split("|")[1].strip(): [c.strip().strip("*") for c in r.split("|")[2:-1]]
            for r in table.splitlines()[2:]}
    robust_completed = rows["completed"][0]
    beyond = rows["ball's true silhouette outside the clear view while the constraint was active"][1].split()[0]
    repro = _doc("docs/paper-reproduction.md")
    robust_row = next(line for line in repro.splitlines() if line.startswith("| experiment 2 (robust)"))
    nominal_row = next(line for line in repro.splitlines() if line.startswith("| experiment 1 (nominal)"))
    assert f"Over 200 trials: {robust_completed} completed" in robust_row, robust_row
    assert f"beyond the clear view in {beyond}," in nominal_row and f"leaves the clear view in {beyond};" in repro
    assert f"beyond it in {beyond} trials" in _doc("docs/reliability.md")


def test_the_otg_tests_leave_no_trajectory_generator_alive():
    """The nanobind "leaked instances" lines after pytest's summary: two ``ruckig.InputParameter``
    and two ``ruckig.Trajectory``, no ``Ruckig``: the two generators of
    tests/test_motion_otg.py whose Ruckig the test replaces, kept until the end by the
    traceback of the exception objects its parameters held.  After those tests none is alive."""
    import subprocess
    import sys

    code = ("import gc, sys, pytest\n"
            "rc = pytest.main(['-q', '-p', 'no:cacheprovider', sys.argv[1]])\n"
            "gc.collect()\n"
            "from reactive_lang.control.otg import TrajectoryGenerator\n"
            "print('alive', int(rc), sum(isinstance(o, TrajectoryGenerator) for o in gc.get_objects()))\n")
    out = subprocess.run([sys.executable, "-c", code, "tests/test_motion_otg.py"], cwd=ROOT, capture_output=True,
                         text=True, timeout=900)
    assert out.stdout.strip().splitlines()[-1] == "alive 0 0", out.stdout + out.stderr
