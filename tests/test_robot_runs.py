"""Issue 18: everything follows the robot.  The golden programs and the paper's program run on the
built-in robots (each program on one arm at least, each arm every statement kind: see
``_golden_runs``), a user's own MJCF arm (dm_control's Kinova Jaco, described only by a profile) runs
a program with walls and speed limits, and the CLI (``--robot``, ``rlang robots``), sweep, identify,
bench, the REPL and the plots take the robot.  Every promise is checked from the log (``tcp_pos``,
``elbow_pos``, ``q``, ``image_margin_true_px``), not from the controller's belief.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

import reactive_lang as rl
from reactive_lang.cli.main import main
from reactive_lang.robot.profile import load_robot

ROOT = Path(__file__).resolve().parents[1]
PROGRAMS = ROOT / "programs"
GOLDEN = ROOT / "tests" / "golden" / "programs"
ROBOTS = ("panda", "ur5", "xarm7")

#: Golden programs that cannot fit an arm, and what the compiler's refusal before motion says.
DOES_NOT_FIT = {
    ("ur5", "movej_tour.rl"): "MoveJ takes 6 joint angles, got 7",
    ("xarm7", "movej_tour.rl"): "joint4 = -2.000 rad is outside its limits [-0.192, 3.927] rad",
    # the gripper statements need fingers the plant moves: the Panda's hand (its [gripper]) has them
    ("ur5", "pick_place.rl"): "Grasp needs a gripper, and the robot 'ur5' has no gripper",
    ("xarm7", "pick_place.rl"): "Grasp needs a gripper, and the robot 'xarm7' has no gripper",
    ("ur5", "stack.rl"): "Grasp needs a gripper, and the robot 'ur5' has no gripper",
    ("xarm7", "stack.rl"): "Grasp needs a gripper, and the robot 'xarm7' has no gripper",
}
#: Golden programs run on an arm by another test file (with more checks): not run again here.
RUN_ELSEWHERE = {
    ("panda", "pick_place.rl"): "tests/test_gripper_panda.py",
}
#: Golden programs that end otherwise on an arm, and why: (robot, program) -> the reason's text.
BLOCKED_ON = {
    # the Panda's right fingertip meets the post head on: the local controller stops before it
    ("panda", "past_post.rl"): "obstacle:post/panda_rightfinger",
}


def _scenario_of(path: Path):
    m = re.search(r"^# scenario: (\S+)", path.read_text(), re.M)
    return rl.load_scenario(path.parent / m.group(1)) if m else rl.load_scenario(None)


def _uses_camera(text: str) -> bool:
    return bool(re.search(r"\\visibility|\bobject\b", re.sub(r"#.*", "", text)))


def _check_walls_from_log(prog: rl.Program, res: rl.RunResult) -> None:
    """Every wall of every statement holds, recomputed from the logged TCP and elbow positions
    (``always`` walls are part of each statement's walls).  Every statement with walls that the run
    reports (it ran: completed, failed, blocked, ...) has log rows to check, and at least one wall
    was checked when the program has any."""
    log = res.log
    ran = {s["line"] for s in res.statements}
    checked = 0
    for i, st in enumerate(prog.statements):
        rows = log["statement"] == i
        if st.walls and st.span.line in ran:
            assert rows.any(), f"line {st.span.line} ran but has no log rows to check its walls against"
        for w in st.walls:
            for frame in w.frames:
                pos = log[f"{frame}_pos"][rows]
                k = {"x": 0, "y": 1, "z": 2}[w.axis]
                margin = pos[:, k] - w.value if w.side == ">=" else w.value - pos[:, k]
                assert margin.size == 0 or margin.min() >= 0.0, (st.span.line, frame, w, margin.min())
                checked += int(margin.size > 0)
    if any(st.walls for st in prog.statements):
        assert checked > 0, "the program has walls but no log row was checked against one"


def _run(name: str, robot: str, scenario=None, camera: bool | None = None):
    path = PROGRAMS / name
    text = path.read_text()
    sc = scenario if scenario is not None else _scenario_of(path)
    cam = _uses_camera(text) if camera is None else camera
    prog = rl.compile(text, str(path), robot=robot, scenario=sc)
    return prog, rl.run(prog, scenario=sc, camera=cam, seed=0)


def _statement_kinds(path: Path) -> set[str]:
    """The statement keywords (parser.STATEMENT_KEYWORDS: MoveTo, MoveC, MoveJ, Wait, Stop, let,
    always, def, repeat, ...) a program uses, comments left out."""
    from reactive_lang.lang.parser import STATEMENT_KEYWORDS

    text = re.sub(r"#.*", "", path.read_text())
    return {k for k in STATEMENT_KEYWORDS if re.search(rf"(?<![\w\\]){k}\b", text)}


def _golden_runs() -> list[tuple[str, str]]:
    """Which golden program runs on which built-in arm (paper_grasp.rl: its own test below).

    Not every program on every arm (3 x 10 runs before, 26 of them in motion): a subset that still
    checks the promise on each arm.  Each program runs on one arm at least (round robin
    over the arms, by name, among the arms it fits), and each arm then gets programs until it has
    run every statement kind that any program fitting it uses (greedy: the program that adds most
    kinds, then by name) — so every arm runs MoveTo, MoveC, Wait, Stop, always, let, def, repeat
    (and MoveJ where a program's MoveJ fits it), and a program added to programs/ joins
    automatically.  Every pair in DOES_NOT_FIT is kept: its refusal costs no motion.  A pair in
    RUN_ELSEWHERE counts as run, and is left out."""
    names = [p.name for p in sorted(PROGRAMS.glob("*.rl")) if p.name != "paper_grasp.rl"]
    kinds = {n: _statement_kinds(PROGRAMS / n) for n in names}
    runs = {r: [n for n in names if (r, n) in DOES_NOT_FIT] for r in ROBOTS}
    fits = {r: [n for n in names if (r, n) not in DOES_NOT_FIT] for r in ROBOTS}
    for i, n in enumerate(n for n in names if any(n in fits[r] for r in ROBOTS)):
        arms = [r for r in ROBOTS if n in fits[r]]
        runs[arms[i % len(arms)]].append(n)
    for r in ROBOTS:
        covered = set().union(*(kinds[n] for n in runs[r] if n in fits[r]))
        needed = set().union(*(kinds[n] for n in fits[r]))
        while covered < needed:
            # the first by name among equals: max keeps the first of its maxima
            best = max((n for n in fits[r] if n not in runs[r]), key=lambda n: len(kinds[n] - covered))
            runs[r].append(best)
            covered |= kinds[best]
    return [(r, n) for r in ROBOTS for n in names if n in runs[r] and (r, n) not in RUN_ELSEWHERE]


GOLDEN_RUNS = _golden_runs()


def test_the_golden_subset_runs_every_program_and_every_statement_kind_on_every_arm():
    """What ``_golden_runs`` promises, from the programs' text: each program that fits an arm runs
    on one at least, each arm runs every statement kind of the programs that fit it, and every
    pair that does not fit is checked for its refusal."""
    names = [p.name for p in sorted(PROGRAMS.glob("*.rl")) if p.name != "paper_grasp.rl"]
    assert {n for _, n in GOLDEN_RUNS} == set(names)
    assert set(DOES_NOT_FIT) <= set(GOLDEN_RUNS)
    for r in ROBOTS:
        fitting = [n for n in names if (r, n) not in DOES_NOT_FIT]
        ran = [n for robot, n in (*GOLDEN_RUNS, *RUN_ELSEWHERE) if robot == r and (r, n) not in DOES_NOT_FIT]
        assert set().union(*map(_statement_kinds, (PROGRAMS / n for n in ran))) == \
            set().union(*map(_statement_kinds, (PROGRAMS / n for n in fitting))), r
    assert {"MoveTo", "MoveC", "Wait", "Stop"} <= _statement_kinds(PROGRAMS / "zones.rl") | _statement_kinds(
        PROGRAMS / "always_constraints.rl")  # the kinds the keyword search must find


@pytest.mark.parametrize("robot,name", GOLDEN_RUNS, ids=[f"{r}-{n[:-3]}" for r, n in GOLDEN_RUNS])
def test_golden_program_on_each_builtin(robot, name):
    """The golden programs that fit the arm end as on the default arm (the golden summary's status:
    ``wall_slide`` ends blocked by design); those that do not fit are refused before motion.  Which
    program runs on which arm: ``_golden_runs`` (each program on one arm at least, each arm every
    statement kind)."""
    if (robot, name) in DOES_NOT_FIT:
        with pytest.raises(rl.ProgramError) as err:
            _run(name, robot)
        assert DOES_NOT_FIT[robot, name] in str(err.value)
        return
    prog, res = _run(name, robot)
    expected = json.loads((GOLDEN / name.replace(".rl", ".summary.json")).read_text())["status"]
    if (robot, name) in BLOCKED_ON:
        assert res.status == "failed" and res.summary["statements"][-1]["status"] == "blocked", res.reason
        assert BLOCKED_ON[robot, name] in res.reason
    else:
        assert res.status == expected, res.reason
    spec = load_robot(robot)
    assert res.log["q"].shape[1] == spec.nq and res.log["tau"].shape[1] == spec.nq
    _check_walls_from_log(prog, res)
    lim = spec.limits
    q = res.log["q"]
    assert np.all(q >= lim.q_min - 1e-6) and np.all(q <= lim.q_max + 1e-6)


#: The table is in the physics (issue 23 item 5): on the UR5, from its home, the paper's grasp took
#: a link through the table's surface (the contact reached 950 N at 2.8 s, the arm was deflected and
#: lost sight of the ball).  With the obstacle rows (issue 25) the links keep 2 cm above the table,
#: and the move ends blocked by them (upper arm and forearm, 31 cm from the ball): from the UR5's
#: home, in that posture family, the grasp needs the links lower than the table allows.
TABLE_IN_THE_WAY = pytest.mark.xfail(strict=True, reason="the UR5's links cannot reach the ball above the table")


@pytest.mark.parametrize("robot", [pytest.param(r, marks=TABLE_IN_THE_WAY) if r == "ur5" else r for r in ROBOTS])
def test_paper_program_with_camera_on_each_builtin(robot):
    """The paper's program (\\visibility, compliance, a y-wall) in the paper's scenario (push,
    latency, noise, friction), camera on, starting from the robot's home (the scenario's q0 is the
    default arm's): it completes, the wall holds, the ball stays in the image (true projection)."""
    sc = rl.load_scenario(PROGRAMS / "scenarios" / "paper_push.toml").with_(q0=None)
    prog, res = _run("paper_grasp.rl", robot, scenario=sc, camera=True)
    assert res.status == "completed", res.reason
    _check_walls_from_log(prog, res)
    active = res.log["visibility_active"] == 1
    assert active.any()
    assert np.nanmin(res.log["image_margin_true_px"][active]) >= 0.0
    assert np.linalg.norm(res.log["f_ext_true"][:, :3], axis=1).max() > 20.0  # the push happened


def test_paper_scenario_q0_of_the_default_arm_is_refused_on_another_arm():
    """paper_push.toml's q0 is the default arm's (7 values): on the UR5 a located scenario error."""
    sc = PROGRAMS / "scenarios" / "paper_push.toml"
    with pytest.raises(rl.ScenarioError, match="q0"):
        rl.compile((PROGRAMS / "paper_grasp.rl").read_text(), robot="ur5", scenario=sc)


# --------------------------------------------------------------------------- a user's own MJCF arm
@pytest.fixture(scope="module")
def jaco_profile(tmp_path_factory) -> Path:
    """tests/robots/jaco.toml pointed at dm_control's installed Kinova Jaco (a published MJCF arm)."""
    dm_control = pytest.importorskip("dm_control")
    xml = Path(dm_control.__file__).parent / "third_party" / "kinova" / "jaco_arm.xml"
    text = (ROOT / "tests" / "robots" / "jaco.toml").read_text().replace('model = "jaco_arm.xml"',
                                                                          f'model = "{xml}"')
    path = tmp_path_factory.mktemp("jaco") / "jaco.toml"
    path.write_text(text)
    return path


JACO_PROGRAM = r"""always \z-wall>=0.25 \y-wall>=-0.12;
MoveTo pose(0.35, -0.10, 0.40) with \speed<=0.2;
MoveTo pose(0.28, 0.10, 0.32) with \speed<=0.15;
"""


def test_user_mjcf_arm_runs_walls_and_speed_limits(jaco_profile):
    """The Jaco (6 DOF, MJCF, no actuators), known only by its profile: the program completes,
    both walls hold for the TCP and the elbow, each target is reached within 2 mm and each speed
    limit holds within the arm's tracking error (as tests/test_motion_speed.py) — from the log."""
    prog = rl.compile(JACO_PROGRAM, "jaco.rl", robot=jaco_profile)
    assert prog.robot == "jaco-user"
    res = rl.run(prog, camera=False, seed=0)
    assert res.status == "completed", res.reason
    log = res.log
    assert log["q"].shape[1] == 6
    _check_walls_from_log(prog, res)
    assert log["tcp_pos"][:, 2].min() >= 0.25 and log["elbow_pos"][:, 2].min() >= 0.25
    assert log["tcp_pos"][:, 1].min() >= -0.12 and log["elbow_pos"][:, 1].min() >= -0.12
    targets = [(0.35, -0.10, 0.40), (0.28, 0.10, 0.32)]
    speeds = [0.2, 0.15]
    for i, (target, limit) in enumerate(zip(targets, speeds)):
        rows = np.flatnonzero(log["statement"] == i)
        assert rows.size
        assert np.linalg.norm(log["tcp_pos"][rows[-1]] - target) <= 2e-3
        p, t = log["tcp_pos"][rows], log["t"][rows]
        v = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(t)
        assert v.max() <= limit * 1.02
        assert v.max() >= limit * 0.9  # the limit was what bounded the move


# --------------------------------------------------------------------------- line of sight
def test_sight_takes_the_robots_links_and_camera():
    from reactive_lang.control.constraints.sight import Sight
    from reactive_lang.robot.geometry import sight_capsules
    from reactive_lang.robot.profile import load_robot

    default = Sight(None, 0.03)
    same = Sight(None, 0.03, robot=load_robot(None))
    assert default.names == same.names and default.links == same.links == load_robot(None).sight_links
    ur5 = load_robot("ur5")
    s = Sight(None, 0.03, robot=ur5)
    assert s.links == ur5.sight_links and s.eye == ur5.camera.name
    assert s.names == sight_capsules(ur5)[0] and len(s.names) > 0
    assert set(s.capsule_links) <= set(range(len(ur5.sight_links)))


# --------------------------------------------------------------------------- the CLI
SHORT = "always \\z-wall>=0.15;\nMoveTo pose(0.40, 0.10, 0.35) with \\speed<=0.3;\n"


def test_run_with_robot_writes_a_log_as_wide_as_the_arm(tmp_path, capsys):
    prog = tmp_path / "p.rl"
    prog.write_text(SHORT)
    log, summary = tmp_path / "log.npz", tmp_path / "s.json"
    rc = main(["run", str(prog), "--robot", "ur5", "--no-camera", "--quiet", "--log", str(log),
               "--summary", str(summary), "--plot", str(tmp_path / "figs")])
    assert rc == 0, capsys.readouterr().err
    a = np.load(log)
    assert a["q"].shape[1] == 6 and a["qd"].shape[1] == 6
    assert np.linalg.norm(a["tcp_pos"][-1] - (0.40, 0.10, 0.35)) <= 2e-3
    assert a["tcp_pos"][:, 2].min() >= 0.15
    assert json.loads(summary.read_text())["status"] == "completed"
    assert (tmp_path / "figs" / "joints.png").is_file()


def test_robot_option_wins_over_the_scenario(tmp_path, capsys):
    prog = tmp_path / "p.rl"
    prog.write_text(SHORT)
    sc = tmp_path / "sc.toml"
    sc.write_text('[robot]\nname = "xarm7"\n')
    log = tmp_path / "log.npz"
    assert main(["run", str(prog), "--scenario", str(sc), "--no-camera", "--quiet", "--log", str(log),
                 "--summary", str(tmp_path / "s.json")]) == 0
    q_xarm = np.load(log)["q"]
    assert main(["run", str(prog), "--scenario", str(sc), "--robot", "ur5", "--no-camera", "--quiet",
                 "--log", str(log), "--summary", str(tmp_path / "s.json")]) == 0
    assert q_xarm.shape[1] == 7 and np.load(log)["q"].shape[1] == 6


@pytest.mark.parametrize("command", ["run", "check", "sweep", "bench", "identify", "repl"])
def test_unknown_robot_is_a_located_usage_error(tmp_path, capsys, command):
    prog = tmp_path / "p.rl"
    prog.write_text(SHORT)
    argv = {"run": ["run", str(prog)], "check": ["check", str(prog)],
            "sweep": ["sweep", str(prog), "--scenario", str(PROGRAMS / "scenarios" / "push_side.toml"),
                      "--trials", "1", "--out", str(tmp_path / "sw")],
            "bench": ["bench"], "identify": ["identify", "--out", str(tmp_path / "f.toml")],
            "repl": ["repl"]}[command]
    assert main(argv + ["--robot", "ur6"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'robot'" in err[0] and "unknown robot 'ur6'" in err[0] and "did you mean 'ur5'" in err[0]


def test_bad_profile_names_the_file_and_the_key(tmp_path, capsys):
    prog = tmp_path / "p.rl"
    prog.write_text(SHORT)
    bad = tmp_path / "bad.toml"
    text = (ROOT / "reactive_lang" / "robot" / "profiles" / "ur5.toml").read_text()
    bad.write_text(re.sub(r"(?m)^home = .*$", "home = [0.0, 0.0]", text))
    assert main(["run", str(prog), "--robot", str(bad), "--no-camera", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(bad) in err[0] and "'home'" in err[0], err


def test_check_with_robot_reports_movej_arity(capsys):
    assert main(["check", str(PROGRAMS / "movej_tour.rl"), "--robot", "ur5"]) == 2
    assert "MoveJ takes 6 joint angles, got 7" in capsys.readouterr().err
    assert main(["check", str(PROGRAMS / "movej_tour.rl"), "--robot", "panda"]) == 0


def test_robots_command_lists_the_builtins(capsys):
    assert main(["robots", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    names = [r["name"] for r in rows]
    assert names[0] == "rlang-arm" and {"panda", "ur5", "xarm7"} <= set(names)
    ur5 = rows[names.index("ur5")]
    assert ur5["joints"] == 6 and len(ur5["joint_names"]) == 6 and not ur5["redundant"]
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    assert "ur5" in out and "shoulder_pan_joint" in out


def test_sweep_runs_the_trials_on_the_robot(tmp_path, capsys):
    prog = tmp_path / "p.rl"
    prog.write_text("MoveTo pose(0.40, 0.10, 0.35) with \\y-wall>=-0.1;\n")
    out = tmp_path / "sw"
    rc = main(["sweep", str(prog), "--scenario", str(PROGRAMS / "scenarios" / "push_side.toml"), "--trials", "2",
               "--jobs", "1", "--robot", "ur5", "--keep-logs", "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    trials = json.loads((out / "sweep.json").read_text())["trials"]
    assert [t["seed"] for t in trials] == [0, 1] and all(t["status"] == "completed" for t in trials)
    assert all(t["wall_tcp_m"] >= 0 for t in trials)
    assert np.load(out / "trial-0.npz")["q"].shape[1] == 6
    assert (out / "sweep.csv").read_text().splitlines()[0].startswith("seed,status,reason")


def test_sweep_of_a_profile_robot_pickles_its_path(jaco_profile, monkeypatch):
    """What rl.sweep hands its workers to load the robot again: the profile's path, a built-in's
    name, or None (the scenario's robot)."""
    import inspect

    import reactive_lang.runtime.sweep as sweeps

    real, sent = sweeps.run_sweep, []

    def record(*a, **k):  # the campaign itself is not run: only what its workers would get
        sent.append(inspect.signature(real).bind(*a, **k).arguments["robot"])
        return {"trials": []}

    monkeypatch.setattr(sweeps, "run_sweep", record)
    for prog in (rl.compile("MoveTo pose(0.30, 0.05, 0.40);", robot=jaco_profile),
                 rl.compile("Wait 10ms;", robot="panda"), rl.compile("Wait 10ms;")):
        assert rl.sweep(prog, None, 1) == []
    assert len(sent) == 3
    assert Path(sent[0]) == jaco_profile.resolve()
    assert sent[1] == "panda"
    assert sent[2] is None  # the scenario's robot, in the worker too


def test_identify_follows_the_robot(tmp_path, capsys):
    out = tmp_path / "f.toml"
    assert main(["identify", "--robot", "ur5", "--seconds", "3", "--out", str(out)]) == 0
    import tomllib

    model = tomllib.loads(out.read_text())
    vectors = [model[k] for k in ("viscous", "coulomb", "band_const", "band_visc")]
    assert vectors and all(len(v) == 6 for v in vectors)
    assert "ur5" in capsys.readouterr().out


def test_bench_json_on_a_robot_with_its_mink_peer(capsys):
    assert main(["bench", "--robot", "ur5", "--cycles", "100", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["robot"] == "ur5" and r["nq"] == 6
    assert r["peer_mink"] is not None and r["peer_mink"]["median_us"] > 0
    assert r["qp_size"]["variables"] == 6


def test_repl_state_names_the_robot_and_its_joints():
    from reactive_lang.cli.repl import Repl
    from reactive_lang.robot.profile import load_robot
    from reactive_lang.runtime.session import RunOptions, Session

    spec = load_robot("ur5")
    state = Repl(Session(None, RunOptions(camera=False, robot=spec))).feed(":state")
    assert "robot: ur5 (6 joints)" in state
    assert all(name in state for name in spec.joint_names)
