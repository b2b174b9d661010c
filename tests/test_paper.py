"""The paper's two experiments (Section 6.2), headless, outcomes asserted from the logs."""

from pathlib import Path

import numpy as np
import pytest

from reactive_lang.runtime.session import RunOptions, Session
from reactive_lang.sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
PROGRAM = (ROOT / "programs" / "paper_grasp.rl").read_text()
SCENARIO = ROOT / "programs" / "scenarios" / "paper_push.toml"
WALL_Y = -0.4


def run(nominal: bool):
    session = Session(load_scenario(SCENARIO), RunOptions(nominal=nominal))
    result = session.run_program(session.load(PROGRAM, "paper_grasp.rl"))
    return session, result, session.log.arrays()


@pytest.fixture(scope="module")
def experiments():
    return {"nominal": run(True), "robust": run(False)}


def test_program_is_the_papers_verbatim():
    body = [l for l in PROGRAM.splitlines() if l and not l.startswith("#")]
    assert body == ["MoveTo object with", "  \\compliant-behaviour", "  \\visibility", "  \\y-wall>=-0.4;"]


def test_experiment_1_nominal_loses_visibility_walls_hold(experiments):
    session, result, a = experiments["nominal"]
    assert result.status == "failed" and result.reason.endswith("visibility lost")
    active = a["visibility_active"] == 1
    # the ball's exact silhouette reached the outermost row of pixels (the rasteriser paints a
    # pixel whose centre, 0.5 px in, it covers; model and render agree to ~0.6 px): not wholly in view
    assert np.min(a["image_margin_true_px"][active]) < 1.0
    # nominal walls ignore the uncertainty: under the 30 N push the TCP grazes the wall by a fraction
    # of a millimetre (measured 0.14 mm; the nominal campaign in docs/reliability.md: up to 2.6 mm)
    assert np.min(a["tcp_pos"][:, 1]) >= WALL_Y - 1e-3 and np.min(a["elbow_pos"][:, 1]) >= WALL_Y


def test_experiment_2_robust_keeps_the_ball_in_view_and_reaches_the_target(experiments):
    session, result, a = experiments["robust"]
    assert result.status == "completed", result.reason
    active = a["visibility_active"] == 1
    assert np.all(a["image_margin_true_px"][active] > 0)  # the whole ball in view all along
    assert np.min(a["tcp_pos"][:, 1]) >= WALL_Y and np.min(a["elbow_pos"][:, 1]) >= WALL_Y
    assert np.min(a["tcp_pos"][:, 1]) < WALL_Y + 0.02  # the push did bring the TCP to the wall


def test_after_the_push_the_arm_goes_straight_to_the_target(experiments):
    session, result, a = experiments["robust"]
    pushed = np.linalg.norm(a["f_ext_true"][:, :3], axis=1) > 0
    release = len(pushed) - 1 - int(np.argmax(pushed[::-1]))  # ② the last pushed cycle
    p2, p3 = a["tcp_pos"][release], session._ws.tcp_pos
    path = a["tcp_pos"][release:]
    d = p3 - p2

    def off_line(points):  # distance from the straight segment ② -> ③
        t = np.clip((points - p2) @ d / (d @ d), 0.0, 1.0)
        return np.linalg.norm(points - (p2 + np.atleast_2d(t).T * d), axis=-1)

    p1 = a["tcp_pos"][int(np.argmax(pushed))]  # ① where the push began
    # no detour back to ①: the path stays at least twice as close to the direct line as ① is
    # (measured: 5 cm at most, ① 21 cm off it; the arm carries the push's velocity into the curve)
    assert np.max(off_line(path)) < 0.5 * off_line(p1[None])[0]
