"""The paper's two experiments (Section 6.2), headless, outcomes asserted from the logs."""

from pathlib import Path

import numpy as np
import pytest

from conftest import shared_run
from reactive_lang.sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
PROGRAM = (ROOT / "programs" / "paper_grasp.rl").read_text()
SCENARIO = ROOT / "programs" / "scenarios" / "paper_push.toml"
WALL_Y = -0.4


def run(nominal: bool):
    """(session, result, log arrays) of the paper's program in its scenario; the robust run is
    tests/test_golden.py's run of programs/paper_grasp.rl (the same program, scenario and options)."""
    session, result = shared_run(PROGRAM, "paper_grasp.rl", SCENARIO, nominal=nominal)
    return session, result, session.log.arrays()


@pytest.fixture(scope="module")
def experiments():
    return {"nominal": run(True), "robust": run(False)}


def test_program_is_the_papers_verbatim():
    body = [l for l in PROGRAM.splitlines() if l and not l.startswith("#")]
    assert body == ["MoveTo object with", "  \\compliant-behaviour", "  \\visibility", "  \\y-wall>=-0.4;"]


def test_experiment_1_nominal_keeps_far_smaller_margins_than_robust(experiments):
    """The single nominal run.  Since the visibility rows constrain the ball's exact silhouette, the
    nominal run of this scenario no longer loses the ball (it did with the centre-and-constant-radius
    rows: the paper's outcome then came partly from that modelling error); it keeps a few pixels
    where the robust run keeps over ten, and its walls, without their 1 mm bound, are crossed."""
    _, nominal, a = experiments["nominal"]
    _, robust, b = experiments["robust"]
    margin_nominal = np.min(a["image_margin_true_px"][a["visibility_active"] == 1])
    margin_robust = np.min(b["image_margin_true_px"][b["visibility_active"] == 1])
    assert margin_nominal < 0.5 * margin_robust  # measured 2.7 px vs 16.9 px (3.2 vs 16.9 before issue 23 item 3, 6.7 vs 17.0 with session 10's hand-over at a wall)
    # nominal walls ignore the uncertainty: under the 30 N push the TCP reaches the wall and crosses
    # it by a fraction of a millimetre (measured 0.070 mm at t = 1.436 s; the nominal campaign: more)
    assert np.min(a["tcp_pos"][:, 1]) < WALL_Y and np.min(a["elbow_pos"][:, 1]) >= WALL_Y
    assert np.min(a["tcp_pos"][:, 1]) >= WALL_Y - 1e-3


def test_experiment_1_nominal_fails_and_names_the_crossing(experiments):
    """The paper's failure showing itself: the nominal run crosses the wall, so it is not "completed"
    (exit 1) and its violation event names the TCP, the wall and the amount the log shows."""
    session, nominal, a = experiments["nominal"]
    assert nominal.status == "violated", (nominal.status, nominal.reason)
    y = np.fmin(a["tcp_pos"][:, 1], a["tcp_pos_steps_min"][:, 1])  # true TCP: rows and physics steps
    crossing = WALL_Y - np.min(y)  # m
    t_first = a["t"][np.argmax(y < WALL_Y)]  # the cycle it first happened in
    violations = [e for e in session.events if e["kind"] == "violation"]
    assert any(e["detail"].startswith("tcp broke the wall y >= -0.4") for e in violations), violations
    v = next(e for e in violations if e["detail"].startswith("tcp broke the wall"))
    amount_mm = float(v["detail"].split(" by ")[1].split(" mm")[0])
    assert amount_mm == pytest.approx(1e3 * crossing, rel=1e-2)  # measured 0.070 mm
    assert v["t"] == pytest.approx(t_first)
    assert "tcp broke the wall" in nominal.reason
    # nothing else was broken: the elbow kept the wall and the ball stayed in the clear view
    assert not any("elbow" in e["detail"] or "image border" in e["detail"] for e in violations)


CAMPAIGN_SEEDS = 24  # seeds 0-23 of rlang sweep; see the test's docstring for why 24


def test_randomised_campaign_shows_the_papers_contrast():
    """The paper's contrast over randomised trials of its scenario (rlang sweep, seeds 0-23):
    without the uncertainty bounds the TCP crosses the wall in most trials and the ball's image
    margin is near zero; with them no trial breaks any constraint and the margin stays well inside.

    24 seeds, not 12: since moves approach in straight lines, the nominal silhouette crosses the
    border in 32 of 200 trials (16 %; 37 before the admittance's hand-over of issue 23 item 3),
    and only one of them (seed 10) among seeds 0-11: at that rate 24 seeds are expected to hold
    3.8, and they hold two, the bar (10 and 17; the trials are functions of their seeds).  The test takes 66 s in the full suite here (48 trials, 2
    jobs), some 30 s more than with 12 seeds.
    """
    from reactive_lang.runtime.sweep import run_sweep

    n = CAMPAIGN_SEEDS

    def campaign(nominal):
        return run_sweep(PROGRAM, "paper_grasp.rl", load_scenario(SCENARIO), n, 0, 2, nominal, None)

    robust, nominal = campaign(False), campaign(True)
    # the robust promise: no constraint of any family broken, in any trial (measured: none of 24)
    assert robust["totals"]["violations"] == dict.fromkeys(robust["totals"]["violations"], 0)
    assert not any(t["status"] in ("violated", "crashed") for t in robust["trials"])
    assert nominal["totals"]["violations"]["wall_tcp"] >= n // 2  # measured 20 / 24 (200 trials: 163)
    median = lambda r: np.median([t["image_px"] for t in r["trials"]])
    assert median(nominal) < median(robust) - 5.0  # measured 3.4 px vs 17.2 px
    assert nominal["totals"]["visibility_lost"] >= robust["totals"]["visibility_lost"]  # measured 0 vs 0 (200 trials: 19 vs 0)
    # the robust-vs-nominal test: scenarios (pixel noise, latency) where the nominal constraint
    # lets the ball's true silhouette cross the border and the robust one does not (measured: 2 of 24, seeds 10 and 17)
    crossed = [r["seed"] for r, n in zip(robust["trials"], nominal["trials"]) if n["image_px"] < 0 <= r["image_px"]]
    assert len(crossed) >= 2
    # the joints' speed: the robust set keeps a margin the nominal one spends (measured: worst ratio
    # 0.991 vs 1.0002 of the limit; the nominal crossed it in 3 of 24 before the fingers' mass and
    # the table rows, docs/decisions.md)
    worst = lambda r: max(t["joint_velocity_ratio"] for t in r["trials"])
    assert robust["totals"]["violations"]["joint_velocity"] == 0 and worst(robust) < worst(nominal)


def test_experiment_2_robust_keeps_the_ball_in_view_and_reaches_the_target(experiments):
    session, result, a = experiments["robust"]
    assert result.status == "completed", result.reason
    active = a["visibility_active"] == 1
    assert np.all(a["image_margin_true_px"][active] > 0)  # the whole ball in view all along
    assert np.min(a["tcp_pos"][:, 1]) >= WALL_Y and np.min(a["elbow_pos"][:, 1]) >= WALL_Y
    assert np.min(a["tcp_pos"][:, 1]) < WALL_Y + 0.02  # the push did bring the TCP to the wall (measured 2.0 mm)


def test_after_the_push_the_arm_goes_straight_to_the_target(experiments):
    session, result, a = experiments["robust"]
    pushed = np.linalg.norm(a["f_ext_true"][:, :3], axis=1) > 0
    release = len(pushed) - 1 - int(np.argmax(pushed[::-1]))  # ② the last pushed cycle
    p2, p3 = a["tcp_pos"][release], session.state.tcp_pos
    path = a["tcp_pos"][release:]
    d = p3 - p2

    def off_line(points):  # distance from the straight segment ② -> ③
        t = np.clip((points - p2) @ d / (d @ d), 0.0, 1.0)
        return np.linalg.norm(points - (p2 + np.atleast_2d(t).T * d), axis=-1)

    p1 = a["tcp_pos"][int(np.argmax(pushed))]  # ① where the push began
    # no detour back to ①: the path stays at least twice as close to the direct line as ① is
    # (measured: 7.3 cm at most, ① 23.5 cm off it; the arm carries the push's velocity into the curve)
    assert np.max(off_line(path)) < 0.5 * off_line(p1[None])[0]
