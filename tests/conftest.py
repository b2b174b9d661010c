"""Shared fixtures.  MUJOCO_GL must be chosen before mujoco is first imported."""

import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
# the suite times and checks the compiled kernels: a cold cache compiles them in the foreground, once
# (tests/test_jit.py and the cold CLI run in tests/test_outputs_signals.py drop this for their runs)
os.environ.setdefault("RLANG_JIT", "sync")

import pytest  # noqa: E402

from reactive_lang.robot.model import RobotModel  # noqa: E402


@pytest.fixture(scope="session")
def robot() -> RobotModel:
    return RobotModel()


def pytest_addoption(parser):
    parser.addoption("--update-goldens", action="store_true",
                     help="rewrite tests/golden files from the current behaviour (review the diff!)")


@pytest.fixture
def update_goldens(request) -> bool:
    return request.config.getoption("--update-goldens")


def run_source(source: str, scenario=None, **options):
    """Run a program headless; returns (session, result, summary)."""
    from reactive_lang.runtime.session import RunOptions, Session

    session = Session(scenario, RunOptions(**options))
    program = session.load(source, "test.rl")
    result = session.run_program(program)
    return session, result, session.summary(result)


_SHARED_RUNS: dict = {}


def shared_run(source: str, file: str, scenario_path=None, **options):
    """A headless run that several tests only read, run once per pytest session.

    The same program, scenario file and options give the same (deterministic) run, so tests in
    different files that check it (e.g. tests/test_golden.py's summary of paper_grasp.rl and
    tests/test_paper.py's robust experiment) share it.  The caller must not change what it gets.

    Args:
        source: program text.
        file: its file name (for spans and the summary).
        scenario_path: scenario TOML path, or None for the default scenario.
        **options: ``RunOptions`` fields.

    Returns:
        (session, result) of the finished run.
    """
    from reactive_lang.runtime.session import RunOptions, Session
    from reactive_lang.sim.scenario import load_scenario

    key = (source, file, None if scenario_path is None else str(Path(scenario_path).resolve()), RunOptions(**options))
    if key not in _SHARED_RUNS:
        session = Session(None if scenario_path is None else load_scenario(scenario_path), RunOptions(**options))
        _SHARED_RUNS[key] = session, session.run_program(session.load(source, file))
    return _SHARED_RUNS[key]
