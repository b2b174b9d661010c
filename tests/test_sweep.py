"""Monte Carlo campaign: shape of the output, determinism per seed, crashes reported not lost."""

import json
from pathlib import Path

import numpy as np
import pytest

import reactive_lang.runtime.sweep as sweep
from reactive_lang.cli.main import main
from reactive_lang.sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
PROGRAM = "MoveTo pose(0.40, 0.0, 0.35) with \\compliant-behaviour \\y-wall>=-0.3;\n"
SCENARIO = load_scenario(ROOT / "programs" / "scenarios" / "push_side.toml")


@pytest.fixture(scope="module")
def seeds_10_11() -> dict:
    """Seeds 10 and 11 of the campaign, run in this process (the reference of the executors)."""
    return sweep.run_sweep(PROGRAM, "p.rl", SCENARIO, 2, 10, 1, False, None)


def test_trials_are_deterministic_and_reduced_to_margins(seeds_10_11):
    a = seeds_10_11
    b = sweep.run_sweep(PROGRAM, "p.rl", SCENARIO, 2, 10, 2, False, None)  # in worker processes
    assert a == b
    assert [u["seed"] for u in a["trials"]] == [10, 11]
    for t in a["trials"]:
        for key in ("wall_tcp_m", "wall_elbow_m", "joint_position_ratio", "joint_velocity_ratio", "torque_ratio"):
            assert isinstance(t[key], float)
        # completed or failed (a control change may make the push defeat the move), never crashed,
        # and either way the promise held: the y-wall >= -0.3, measured from the log, and the limits
        assert t["status"] in ("completed", "failed"), t
        if t["status"] == "completed":
            assert t["reason"] == ""
        else:
            assert "line 1" in t["reason"] and "MoveTo" in t["reason"], t["reason"]
        assert t["wall_tcp_m"] >= 0.0 and t["wall_elbow_m"] >= 0.0, t
        assert t["joint_position_ratio"] <= 1.0 and t["torque_ratio"] <= 1.0 + 1e-9, t
    assert a["totals"]["completed"] == sum(u["status"] == "completed" for u in a["trials"])
    assert a["totals"]["violations"]["wall_tcp"] == a["totals"]["violations"]["wall_elbow"] == 0
    assert a["totals"]["trials"] == 2 and set(a["totals"]["violations"]) >= {"wall_tcp", "image", "torque"}


def test_the_totals_count_failed_grasps_drops_and_collisions(seeds_10_11):
    """A trial's task outcomes reach the totals: a failed grasp, a drop, an obstacle distance below
    zero; a scene without obstacles or gripper (the paper's) has them empty, counted as none."""
    for t in seeds_10_11["trials"]:
        assert t["grasp_failed"] is False and t["drops"] == 0 and t["obstacle_gap_m"] is None
    base = {"status": "failed", "reason": ""}
    rows = [base | {"seed": 0, "grasp_failed": True, "drops": 0, "obstacle_gap_m": 0.02},
            base | {"seed": 1, "grasp_failed": False, "drops": 2, "obstacle_gap_m": -0.001},
            base | {"seed": 2, "grasp_failed": False, "drops": 0, "obstacle_gap_m": None}]
    tot = sweep.totals(rows)
    assert (tot["grasp_failed"], tot["dropped"], tot["violations"]["obstacle"]) == (1, 1, 1)


def test_perturbations_differ_per_seed_and_stay_in_range():
    s1, s2 = sweep.perturb(SCENARIO, 1), sweep.perturb(SCENARIO, 2)
    assert s1 != s2 and s1 == sweep.perturb(SCENARIO, 1)
    for s in (s1, s2):
        assert 0.03 <= s.camera_latency_s <= 0.06 and 0.0 <= s.pixel_noise_px <= 1.5
        f = abs(s.pushes[0].force[1])
        assert 0.5 * 25 <= f <= 1.3 * 25


def test_a_crashing_trial_is_reported(monkeypatch):
    import reactive_lang.runtime.session as session_mod

    class Boom(session_mod.Session):
        def run_program(self, program, progress=None):
            if self.scenario.seed == 21:
                raise RuntimeError("injected fault")
            return super().run_program(program, progress)

    monkeypatch.setattr(session_mod, "Session", Boom)
    out = sweep.run_sweep(PROGRAM, "p.rl", SCENARIO, 2, 20, 1, False, None)
    assert [t["status"] for t in out["trials"]][1] == "crashed"
    assert "injected fault" in out["trials"][1]["reason"] and out["totals"]["crashed"] == 1


def test_sweep_command_writes_json_csv_and_logs(tmp_path):
    prog = tmp_path / "p.rl"
    prog.write_text(PROGRAM)
    out = tmp_path / "out"
    assert main(["sweep", str(prog), "--scenario", str(ROOT / "programs/scenarios/push_side.toml"),
                 "--trials", "2", "--jobs", "1", "--out", str(out), "--keep-logs"]) == 0
    data = json.loads((out / "sweep.json").read_text())
    assert len(data["trials"]) == 2 and "totals" in data
    assert (out / "sweep.csv").read_text().startswith("seed,status,reason")
    assert sorted(p.name for p in out.glob("trial-*.npz")) == ["trial-0.npz", "trial-1.npz"]


def test_dask_executor_matches_the_local_one(tmp_path, seeds_10_11):
    """The same seeds on a dask LocalCluster (two spawned worker processes) give the same rows."""
    distributed = pytest.importorskip("distributed")
    local = seeds_10_11
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = sweep.run_sweep(PROGRAM, "p.rl", SCENARIO, 2, 10, 1, False, None, executor="dask",
                                 scheduler=cluster.scheduler_address)
    assert remote == local
    assert all(t["status"] != "crashed" for t in remote["trials"])


def test_dask_executor_needs_a_scheduler(tmp_path, capsys):
    prog = tmp_path / "p.rl"
    prog.write_text(PROGRAM)
    code = main(["sweep", str(prog), "--scenario", str(ROOT / "programs" / "scenarios" / "push_side.toml"),
                 "--trials", "1", "--out", str(tmp_path / "o"), "--executor", "dask"])
    assert code == 2 and "--scheduler" in capsys.readouterr().err


#: ``perturb`` of the paper's scenario at seed 7, as main gave it before the objects were jittered
#: (commit d678333): the ball's and every other draw of a ball-only scene must stay these bits.
PAPER_SEED_7 = ((0.492006651396449, -0.13505786218414953, 0.05), 0.007897956848362087, 0.054636852551482984,
                1.454476102951064, 0.5102742760980774, 1.7252071899905919,
                (3.2402891756395813, -37.008266150927966, 0.0))


def test_a_ball_only_trial_draws_what_it_drew_before_objects_were_jittered():
    s = sweep.perturb(load_scenario(ROOT / "programs" / "scenarios" / "paper_push.toml"), 7)
    p = s.pushes[0]
    assert (s.ball_pos, s.pixel_noise_px, s.camera_latency_s, s.friction_scale, p.start, p.duration, p.force) \
        == PAPER_SEED_7 and s.objects == ()
    # a scene with objects: its main stream's draws are the same as without them
    stack = load_scenario(ROOT / "programs" / "scenarios" / "stack.toml")
    a, b = sweep.perturb(stack, 7), sweep.perturb(stack.with_(objects=()), 7)
    assert (a.ball_pos, a.pixel_noise_px, a.camera_latency_s, a.friction_scale) \
        == (b.ball_pos, b.pixel_noise_px, b.camera_latency_s, b.friction_scale)


#: Two boxes apart and a red ball resting on the blue one (a stack: it moves with it), a post nearby.
TWO_BOXES = """
[[object]]
name = "blue_box"
shape = "box"
size = [0.04, 0.04, 0.02]
pos = [0.50, -0.07, 0.02]
color = "blue"
[[object]]
name = "green_box"
shape = "box"
size = [0.025, 0.02, 0.025]
pos = [0.50, 0.08, 0.025]
color = "green"
yaw = 0.5
[[object]]
name = "red_ball"
shape = "sphere"
size = [0.02]
pos = [0.50, -0.07, 0.06]
color = "red"
[[obstacle]]
name = "post"
shape = "capsule"
size = [0.02, 0.1]
pos = [0.56, 0.16, 0.1]
[sim]
max_time_s = 1.0
"""


def test_every_object_is_jittered_per_seed_the_same_for_the_same_seed(tmp_path):
    """Each trial moves every object (the red ball with the blue box it rests on), differently per
    seed and the same for the same seed, from the log's true positions at the start of the run;
    heights kept, within the jitter's range, clear of each other and the post."""
    from reactive_lang.runtime.jitter import OBJECT_GAP_M, POSITION_JITTER_M
    from reactive_lang.sim.scenario import parse_scenario

    scene = parse_scenario(TWO_BOXES, "two_boxes.toml")
    out = sweep.run_sweep("Wait 20ms;\n", "w.rl", scene, 2, 3, 1, False, tmp_path, keep_logs=True)
    assert [t["status"] for t in out["trials"]] == ["completed"] * 2, out["trials"]
    again = sweep.run_trial(sweep.TrialSpec("Wait 20ms;\n", "w.rl", scene, 3, False, str(tmp_path / "again.npz")))
    assert again["status"] == "completed"
    first = {s: np.load(tmp_path / f"trial-{s}.npz")["object_pos"][0] for s in (3, 4)}
    np.testing.assert_array_equal(np.load(tmp_path / "again.npz")["object_pos"][0], first[3])
    base = np.array([o.pos for o in scene.objects])
    blue, green, ball = range(3)
    for s, pos in first.items():
        moved = pos - base
        assert np.all(np.abs(moved[:, :2]) <= POSITION_JITTER_M + 1e-4) and np.all(np.abs(moved[:, 2]) < 1e-4), s
        assert np.all(np.linalg.norm(moved[:, :2], axis=1) > 1e-3), s  # every object moved
        np.testing.assert_allclose(moved[ball], moved[blue], atol=1e-4)  # the stack as one
        # clear by their upright cylinders: the boxes' half-diagonals, the post's radius
        green_r = np.hypot(0.025, 0.02)
        assert np.linalg.norm(pos[blue, :2] - pos[green, :2]) >= np.hypot(0.04, 0.04) + green_r + OBJECT_GAP_M
        assert np.linalg.norm(pos[green, :2] - (0.56, 0.16)) >= green_r + 0.02 + OBJECT_GAP_M
    assert np.all(np.abs(first[3] - first[4])[:, :2] > 1e-4)  # differently per seed
