"""Shared fixtures.  MUJOCO_GL must be chosen before mujoco is first imported."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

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
