"""Monte Carlo campaign: shape of the output, determinism per seed, crashes reported not lost."""

import json
from pathlib import Path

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
