"""Obstacles (issue 25): ``[[obstacle]]`` in the scenario and the plant, and the obstacle rows
(control/constraints/obstacle.py) checked against MuJoCo's own distance function, finite
differences and a simulated worst case."""

import functools
from pathlib import Path

from reactive_lang.mjgl import mujoco
import numpy as np
import pytest

import reactive_lang as rl
from reactive_lang.control.bounds import bound_kernel
from reactive_lang.control.constraints import RowContext
from reactive_lang.control.constraints.obstacle import BOX, PLANE, POINT, SEGMENT, Obstacles, pair_row
from reactive_lang.control.qp import Block
from reactive_lang.robot.geometry import Obstacle, link_capsules
from reactive_lang.robot.model import RobotModel
from reactive_lang.robot.spec import default_spec
from reactive_lang.sim.scenario import ScenarioError, parse_scenario
from reactive_lang.sim.world import plant_model

ROOT = Path(__file__).resolve().parents[1]
PROGRAMS = ROOT / "programs"


def min_distance(log_q, obstacles, name):
    """The least MuJoCo distance (``mj_geomDistance``) between any arm geom and the obstacle
    ``name`` over the logged joint positions (K, n) [m]."""
    m = plant_model(default_spec(), obstacles=obstacles)
    d = mujoco.MjData(m)
    post = m.geom(f"obstacle:{name}").id
    arm = [g for g in range(m.ngeom) if m.geom_contype[g] != 0]
    worst = np.inf
    for q in log_q:
        d.qpos[: len(q)] = q
        mujoco.mj_kinematics(m, d)
        worst = min(worst, min(mujoco.mj_geomDistance(m, d, g, post, 1.0, None) for g in arm))
    return worst


@pytest.fixture(scope="module")
def past_post():
    sc = rl.load_scenario(PROGRAMS / "scenarios" / "post.toml")
    prog = rl.compile((PROGRAMS / "past_post.rl").read_text(), "past_post.rl", scenario=sc)
    return sc, rl.run(prog, scenario=sc, camera=False, seed=0)


def test_a_move_past_a_post_in_its_path_never_touches_it(past_post):
    """The post is in the straight path (the same program without it takes the fingers 4 mm
    inside it: docs/decisions.md), yet every arm geom stays at a distance >= 0 from it at every
    logged cycle, recomputed from the logged joints with MuJoCo's own distance; the move slid
    past (it completed, and its TCP left the straight line towards -x)."""
    sc, res = past_post
    assert res.status == "completed", res.reason
    log = res.log
    assert min_distance(log["q"], sc.obstacles, "post") >= 0.0
    second = log["statement"] == 1
    assert log["tcp_pos"][second, 0].min() < 0.45 - 0.01  # it went round the post
    assert np.linalg.norm(log["tcp_pos"][-1] - (0.45, 0.25, 0.22)) <= 2e-3


def test_a_campaigns_obstacle_distance_is_mujocos_over_the_logged_joints(past_post, monkeypatch):
    """``rlang sweep``'s ``obstacle_gap_m``: MuJoCo's least distance between the arm (its fingers
    at the logged opening) and the obstacles over every tenth logged cycle (and the last) is the
    least over all cycles to a millimetre (the arm moves at most 0.5 m/s, and the nearest approach
    is a slow slide), never below it, and agrees with the fingers-closed distance of the tests'
    own ``min_distance`` where the fingers are not the nearest part."""
    from reactive_lang.runtime import sweep

    sc, res = past_post
    gap = sweep.obstacle_gap(res.log, default_spec(), sc.obstacles)
    monkeypatch.setattr(sweep, "GAP_STRIDE", 1)
    every = sweep.obstacle_gap(res.log, default_spec(), sc.obstacles)
    assert 0.0 <= every <= gap <= every + 1e-3, (every, gap)
    assert gap <= min_distance(res.log["q"], sc.obstacles, "post") + 1e-9  # open fingers reach no less near


def test_a_blocked_move_ends_blocked_naming_the_obstacle_without_touching_it():
    """A tall box straight across the hand's path: no way round for a local controller; the
    move ends ``blocked`` naming the obstacle, and no arm geom ever meets it (MuJoCo's distance)."""
    text = ("[[obstacle]]\nname = \"wall_post\"\nshape = \"box\"\nsize = [0.03, 0.03, 0.25]\n"
            "pos = [0.45, 0.0, 0.25]\n")
    sc = parse_scenario(text, "blocked.toml").with_(max_time_s=6.0)
    prog = rl.compile("always \\clearance>=4cm;\nMoveTo pose(0.45, -0.25, 0.30);\nMoveTo pose(0.45, 0.25, 0.30);\n",
                      "b.rl", scenario=sc)
    res = rl.run(prog, scenario=sc, camera=False, seed=0)
    assert res.status != "completed"
    last = res.summary["statements"][-1]
    assert last["status"] == "blocked", last
    assert "obstacle:wall_post" in last["reason"]
    assert any(e["kind"] == "obstacle" and "blocked by wall_post" in e["detail"] for e in res.summary["events"])
    # never touched, and \clearance>=4cm held (the capsules enclose the geoms: at least as far)
    assert min_distance(res.log["q"], sc.obstacles, "wall_post") >= 0.04 - 1e-3


def test_a_held_ball_keeps_the_clearance_from_an_obstacle_as_the_links_do():
    """Carry a gripped ball towards a low block whose face the fingers alone would keep 2 cm from,
    with the ball, which sticks out 2 cm past them, only 5 mm off it: the held ball joins the rows
    (a sphere on the TCP), and the log's true ball position keeps the 2 cm (\\clearance's default)
    from the block; the move ends blocked naming the ball."""
    text = (Path(ROOT / "programs" / "scenarios" / "pick_place.toml").read_text().replace("max_time_s = 40.0", "max_time_s = 12.0")
            + '[[obstacle]]\nname = "block"\nshape = "box"\nsize = [0.03, 0.10, 0.06]\npos = [0.37, 0.05, 0.06]\n')
    sc = parse_scenario(text, "held.toml")
    prog = rl.compile("Grasp ball with \\speed<=0.3;\nMoveTo here + (0, 0, 0.10) with \\speed<=0.2;\n"
                      "MoveTo here + (-0.12, 0, 0) with \\speed<=0.2;\n", "held.rl", scenario=sc)
    res = rl.run(prog, scenario=sc, camera=False, seed=0)
    kinds = [(s["kind"], s["status"]) for s in res.summary["statements"]]
    assert kinds == [("Grasp", "completed"), ("MoveTo", "completed"), ("MoveTo", "blocked")], kinds
    assert "obstacle:block/held/ball" in res.summary["statements"][-1]["reason"]
    ball = res.log["object_pos"][:, 0]  # the simulator's, not the controller's belief
    assert ball[-1, 2] > 0.10  # still carried, at the block's height (its top at 0.12 m)
    gap = (ball[:, 0] - sc.ball_radius) - (0.37 + 0.03)  # the ball's surface to the block's face
    assert gap.min() >= 0.02 - 1e-3, f"the held ball came {1e3 * gap.min():.1f} mm from the block"
    # and the family's own check against the plant (the ball's geom, every link's) found nothing broken
    assert not [e for e in res.summary["events"] if e["kind"] == "violation"]


def test_a_move_to_just_above_the_table_keeps_every_link_off_it():
    """The table is an obstacle for every link: a target 2 mm above it (where the fingertips
    pressed on it with 86 N before, tests/test_world.py) stops with every arm geom at least the
    default clearance above the table by MuJoCo's distance (the capsules enclose the geoms)."""
    res = rl.run(rl.compile("MoveTo pose(0.45, 0, 0.06);\nMoveTo pose(0.45, 0, 0.002) with \\timeout=3s;"),
                 camera=False)
    m = plant_model(default_spec())
    d = mujoco.MjData(m)
    floor = m.geom("floor").id
    # the moving arm's geoms (the base stands on the table)
    arm = [g for g in range(m.ngeom) if m.geom_contype[g] != 0 and m.body_weldid[m.geom_bodyid[g]] != 0]
    worst = np.inf
    for q in res.log["q"][::4]:
        d.qpos[: len(q)] = q
        mujoco.mj_kinematics(m, d)
        worst = min(worst, min(mujoco.mj_geomDistance(m, d, g, floor, 1.0, None) for g in arm))
    assert worst >= 0.02 - 1e-3, worst
    assert np.abs(res.log["f_ext_true"][:, 2]).max() < 1.0  # no contact force
    assert res.summary["statements"][-1]["status"] in ("blocked", "timeout")


def test_a_move_to_an_object_on_the_table_lets_the_fingers_reach_round_it():
    """``MoveTo object`` brings the TCP to the object's centre, so the fingers reach round it as
    in a ``Grasp``: they get no table rows, every other link keeps the clearance.  Before, the
    table rows held the fingers 2 cm off the table and the move ended blocked (the paper's robust
    campaign: 13 of 200 trials failed so, its ball 2 cm above the table).  Checked with MuJoCo's
    distance over the logged joints: no arm geom touches the table, every link but the fingers
    keeps the clearance, and the TCP reaches the ball's true centre."""
    sc = rl.parse_scenario("[ball]\npos = [0.45, 0.0, 0.03]\nradius = 0.03\n")
    res = rl.run(rl.compile("MoveTo object with \\timeout=6s;", scenario=sc), scenario=sc, camera=False)
    assert res.status == "completed", res.reason
    assert np.linalg.norm(res.log["tcp_pos"][-1] - res.log["ball_pos"][-1]) <= 2e-3
    m = plant_model(default_spec())
    d = mujoco.MjData(m)
    floor = m.geom("floor").id
    arm = [g for g in range(m.ngeom) if m.geom_contype[g] != 0 and m.body_weldid[m.geom_bodyid[g]] != 0]
    fingers = {g for g in arm if "finger" in (m.body(m.geom_bodyid[g]).name or "")}
    assert fingers, "the default arm's finger geoms"
    touch, links = np.inf, np.inf
    for q in res.log["q"][::4]:
        d.qpos[: len(q)] = q
        mujoco.mj_kinematics(m, d)
        gaps = {g: mujoco.mj_geomDistance(m, d, g, floor, 1.0, None) for g in arm}
        touch = min(touch, min(gaps.values()))
        links = min(links, min(v for g, v in gaps.items() if g not in fingers))
    assert touch > 0.0, touch  # the fingers come near the table, never onto it
    assert links >= 0.02 - 1e-3, links  # the rest keep the default clearance
    assert np.abs(res.log["f_ext_true"][:, 2]).max() < 1.0  # no contact force


def test_the_executor_keeps_the_links_off_the_table_and_the_obstacles_of_its_scenario():
    """``rl.Executor(prog, scenario=...)``: the same rows in a loop the caller owns (here an ideal
    plant, q = q_next): a move to 2 mm above the table stops with every arm geom the clearance
    above it; without a scenario the executor knows no world and has no obstacle rows."""
    prog = rl.compile("MoveTo pose(0.45, 0, 0.002) with \\timeout=2s;")
    m = plant_model(default_spec())
    d = mujoco.MjData(m)
    floor = m.geom("floor").id
    arm = [g for g in range(m.ngeom) if m.geom_contype[g] != 0 and m.body_weldid[m.geom_bodyid[g]] != 0]
    worst = {}
    for world in (None, PROGRAMS / "scenarios" / "post.toml"):
        ex = rl.Executor(prog, scenario=world)
        q, qd = np.array(default_spec().home), np.zeros(7)
        lowest = np.inf
        for _ in range(700):
            if ex.done:
                break
            cmd = ex.step(q, qd)
            q, qd = cmd.q_next, cmd.qd_next
            d.qpos[:7] = q
            mujoco.mj_kinematics(m, d)
            lowest = min(lowest, min(mujoco.mj_geomDistance(m, d, g, floor, 1.0, None) for g in arm))
        worst[world is None] = lowest
    assert worst[False] >= 0.02 - 1e-3, worst
    assert worst[True] < 0.0, worst  # no world: the fingers go into the (unknown) table


def test_obstacle_entries_are_validated_with_located_messages():
    with pytest.raises(ScenarioError, match=r"x.toml: line 3: \[\[obstacle\]\] #1 'size'.*box.*3 numbers"):
        parse_scenario('[[obstacle]]\nshape = "box"\nsize = [0.1, 0.1]\npos = [0, 0, 0]\n', "x.toml")
    with pytest.raises(ScenarioError, match="missing required key 'pos'"):
        parse_scenario('[[obstacle]]\nshape = "sphere"\nsize = [0.1]\n', "x.toml")
    with pytest.raises(ScenarioError, match="'name' = 'a' is already"):
        parse_scenario('[[obstacle]]\nname="a"\nshape="sphere"\nsize=[0.1]\npos=[0,0,0]\n'
                       '[[obstacle]]\nname="a"\nshape="sphere"\nsize=[0.1]\npos=[1,0,0]\n', "x.toml")
    sc = parse_scenario('[[obstacle]]\nshape = "capsule"\nsize = [0.02, 0.1]\npos = [0.4, 0, 0.1]\n')
    assert sc.obstacles == (Obstacle("obstacle_1", "capsule", (0.02, 0.1), (0.4, 0.0, 0.1)),)


def test_an_obstacle_that_overlaps_the_arm_at_its_start_is_refused_naming_it_and_the_link():
    """A scene whose obstacle the arm starts inside could only be left by force (the run used to
    struggle for 30 s and time out, "QP failed" on the way): refused before any cycle, located at
    the obstacle's entry, with the link and the overlap; a scene whose obstacle is merely near
    starts (the nearest gap checked against MuJoCo's own distance)."""
    text = '[[obstacle]]\nname = "inbase"\nshape = "sphere"\nsize = [0.3]\npos = [0.0, 0.0, 0.2]\n'
    with pytest.raises(ScenarioError, match=r"inbase.toml: (line 1: )?\[\[obstacle\]\] #1: the arm's link1/\S+ "
                                            r"starts \d+ mm inside obstacle 'inbase'"):
        rl.run(rl.compile("Wait 0.1s;"), scenario=parse_scenario(text, "inbase.toml"), camera=False)
    from reactive_lang.runtime.session import RunOptions, Session

    near = parse_scenario(text.replace("size = [0.3]", "size = [0.05]").replace("0.0, 0.0, 0.2", "0.45, 0.0, 0.3"),
                          "near.toml")
    session = Session(near, RunOptions(camera=False))
    q = session.state.q
    snap = session.robot.snapshot(q, np.zeros_like(q), session._frames)
    gap, pair = Obstacles(near.obstacles, session.spec).gaps(snap)[0]
    assert 0 < gap <= min_distance(q[None], near.obstacles, "inbase") + 1e-6  # the capsules enclose the geoms


# --------------------------------------------------------------------------- the row
@pytest.fixture(scope="module")
def model():
    return RobotModel()


CASES = [  # (kind, centre, half-extents, radius)
    (POINT, (0.45, 0.05, 0.35), (0.0, 0.0, 0.0), 0.04),
    (SEGMENT, (0.40, -0.10, 0.30), (0.0, 0.0, 0.15), 0.03),
    (BOX, (0.50, 0.0, 0.25), (0.05, 0.08, 0.10), 0.0),
    (PLANE, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0),
]


@pytest.mark.parametrize("case", range(len(CASES)))
@pytest.mark.parametrize("seed", range(3))
def test_the_distance_rows_jacobian_against_finite_differences(model, case, seed):
    """E = ∂d/∂q (the closest points' normal through the link's Jacobian) against central
    differences of the distance recomputed from the pose, for each core kind and every link
    capsule; and for the table (an axis end, no sliding) the drift too: E u + drift = d̈."""
    kind, c, h, r_obs = CASES[case]
    c, h = np.array(c), np.array(h)
    caps = link_capsules(model.spec)
    frames = caps.links
    rng = np.random.default_rng(seed)
    q = model.spec.home + rng.uniform(-0.3, 0.3, model.nq)
    qd = rng.uniform(-0.8, 0.8, model.nq)
    u = rng.uniform(-2.0, 2.0, model.nq)
    work = np.empty((4, 3))

    def dist(qq, k):
        s = model.snapshot(qq, np.zeros(model.nq), frames)
        return pair_row(s.pos, s.rot, s.jac, s.jdot_qdot, s.qd, caps.body[k], caps.a[k], caps.b[k],
                        caps.radius[k], kind, c, h, r_obs, np.empty(model.nq), work)[0]

    snap = model.snapshot(q, qd, frames)
    eps = 1e-6
    for k in range(len(caps.names)):
        E = np.empty(model.nq)
        d, rate, drift = pair_row(snap.pos, snap.rot, snap.jac, snap.jdot_qdot, snap.qd, caps.body[k], caps.a[k],
                                  caps.b[k], caps.radius[k], kind, c, h, r_obs, E, work)
        grad = np.array([(dist(q + eps * e, k) - dist(q - eps * e, k)) / (2 * eps) for e in np.eye(model.nq)])
        assert E == pytest.approx(grad, abs=1e-5), caps.names[k]
        assert rate == pytest.approx(grad @ qd, abs=1e-5)
        if kind == PLANE:
            t = 1e-4

            def along(s):
                return dist(q + qd * s + 0.5 * u * s * s, k)

            dd = (along(t) - 2 * along(0.0) + along(-t)) / (t * t)
            assert E @ u + drift == pytest.approx(dd, rel=1e-3, abs=1e-3)


def test_the_family_names_its_rows_by_pair_and_keeps_only_what_is_near(model):
    """Only the pairs within the horizon get rows (a far obstacle none), each row's label names
    its pair, and the rows are the one robust bound of the distance (d >= clearance)."""
    near = Obstacle("near", "sphere", (0.04,), (0.55, 0.0, 0.45))
    far = Obstacle("far", "sphere", (0.04,), (2.5, 2.5, 0.5))
    fam = Obstacles((near, far), model.spec, table_z=None, clearance=0.02)
    snap = model.snapshot(model.spec.home, np.zeros(model.nq), fam.links)
    block = Block(np.zeros((fam.max_rows, model.nq)), np.zeros(fam.max_rows), np.zeros(fam.max_rows))
    ctx = RowContext(snap, 0.004, np.zeros(model.nq), nominal=True)
    assert fam.fill(ctx, block)
    labels = set(ctx.run.labels.values())
    assert labels and all(v.startswith("obstacle:near/") for v in labels)
    used = np.isfinite(block.lo)
    assert used.sum() == len(labels) and not np.isfinite(block.lo[~used]).any()
    assert np.all(block.E[~used] == 0.0)


def test_a_distance_driven_inwards_by_the_worst_input_never_goes_below_the_clearance(model):
    """Invariance (Section 5) for the obstacle row, as tests/test_bounds.py does for walls: a
    distance d measured with errors up to the family's box (1 mm, 1 mm/s, drawn at random each
    cycle), driven by the most inward acceleration its bound allows (the QP's worst choice), never
    comes nearer than the clearance.  The bound is computed with the family's own parameters and
    set (``Obstacles``: the walls' box makes it the paper's, exact for measurement error)."""
    from reactive_lang.control.constraints import obstacle as ob

    fam = Obstacles((), model.spec, table_z=0.0, clearance=0.02)
    p, T = fam._params[False], 0.004
    rng = np.random.default_rng(5)
    worst = np.inf
    for trial in range(15):
        d, v = rng.uniform(0.05, 0.15), -rng.uniform(0.0, 0.3)
        for _ in range(800):
            md = d + rng.uniform(-p[ob.DP], p[ob.DP])
            mv = v + rng.uniform(-p[ob.DV], p[ob.DV])
            val = bound_kernel(-md, -mv, -p[ob.CLEARANCE], p[ob.A_MAX], T, p[ob.DP], p[ob.DV], p[ob.NU_P],
                               p[ob.NU_V], p[ob.DA], fam.paper, False, np.inf)[0]
            a = -val  # the row: d̈ >= -val; the worst input takes exactly that
            d, v = d + T * v + 0.5 * T * T * a, v + T * a
            worst = min(worst, d)
    assert 0.02 - 1e-9 <= worst < 0.02 + 5e-3, worst  # driven to the clearance, not below


def test_clearance_modifier_sets_the_rows_distance_and_its_documented_default(model):
    from reactive_lang.control.constraints.obstacle import DEFAULT_CLEARANCE_M
    from reactive_lang.lang import docs

    prog = rl.compile("MoveTo pose(0.4, 0.0, 0.3) with \\clearance>=5cm;\nMoveTo pose(0.4, 0.1, 0.3);\n")
    fams = [st.settings.obstacle_families((), 0.0, model.spec, 0.004, "tightened") for st in prog.statements]
    assert [f[0].clearance for f in fams] == [0.05, DEFAULT_CLEARANCE_M]
    assert docs.help_of("clearance").default == f"{100 * DEFAULT_CLEARANCE_M:g} cm"
    assert fams[0][0].obstacle_names == ("table",)


def test_bench_with_a_scene_times_mink_with_its_collision_limit(capsys):
    """``rlang bench --scenario``: the obstacle rows' budget is in the QP, and mink's peer step has
    a CollisionAvoidanceLimit over the moving arm geoms against the ten obstacles and the table."""
    import json

    from reactive_lang.cli.main import main

    bench = ROOT / "benchmarks"
    assert main(["bench", str(bench / "obstacles.rl"), "--scenario", str(bench / "obstacles.toml"),
                 "--camera", "--cycles", "100", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    arm = len([g for g in range(default_spec().mujoco_model().ngeom)])
    assert 0 < out["peer_mink"]["collision_pairs"] <= arm * 11
    assert out["peer_mink"]["collision_pairs"] % 11 == 0  # ten obstacles and the table
    assert out["qp_size"]["constraints"] >= 7 + 12


#: A knob (a sphere, 2 cm radius) 1.3 cm beside the fingers' straight path of a 20 cm move along y
#: from the start: with the obstacle rows defeated the right finger runs into it.
KNOB = "[[obstacle]]\nname = \"knob\"\nshape = \"sphere\"\nsize = [0.02]\npos = [0.32, 0.10, 0.47]\n"


@pytest.fixture(scope="module")
def knocked():
    """The move past the knob with the obstacle rows made free each cycle (the family is in the
    plan, its rows say nothing), so the arm hits it."""
    from reactive_lang.control.constraints import free_rows

    fill = Obstacles.fill

    def defeated(self, ctx, block):
        ok = fill(self, ctx, block)
        free_rows(block)
        return ok

    sc = parse_scenario(KNOB, "knob.toml").with_(max_time_s=3.0)
    prog = rl.compile("MoveTo here + (0, 0.20, 0) with \\speed<=0.5;", "knob.rl", scenario=sc)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Obstacles, "fill", defeated)
        return rl.run(prog, scenario=sc, camera=False, seed=0)


def finger_distances(log, body):
    """MuJoCo's distance [m] (K,) between the finger ``body``'s geoms and the knob at each logged
    row: the logged joints, each finger at half the logged opening."""
    sc = parse_scenario(KNOB, "knob.toml")
    m = plant_model(default_spec(), obstacles=sc.obstacles)
    d = mujoco.MjData(m)
    knob = m.geom("obstacle:knob").id
    geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == m.body(body).id and m.geom_contype[g] != 0]
    fingers = [m.joint(j).qposadr[0] for j in default_spec().gripper.joints]
    out = []
    for q, width in zip(log["q"], log["gripper_width"]):
        d.qpos[: len(q)] = q
        d.qpos[fingers] = 0.5 * width
        mujoco.mj_kinematics(m, d)
        out.append(min(mujoco.mj_geomDistance(m, d, g, knob, 1.0, None) for g in geoms))
    return np.array(out)


def test_a_link_driven_into_an_obstacle_is_a_violation_naming_it(knocked):
    """The obstacle family checks itself against the plant (``Obstacles.check``): the finger that
    ran into the knob broke the clearance, reported by the depth and at the time MuJoCo's own
    distance from the logged joints gives (a real contact, 1 cm deep), and the run that completed
    its statement is ``violated`` with it as the reason; the other finger came inside the
    clearance but not into contact, and is reported too."""
    res = knocked
    assert [s["status"] for s in res.summary["statements"]] == ["completed"]
    hits = [e["detail"] for e in res.summary["events"] if e["kind"] == "violation"]
    assert len(hits) == 2, hits
    t = res.log["t"]
    for body, hit in zip(("finger_right", "finger_left"), hits):
        gap = finger_distances(res.log, body)
        assert gap.min() < 0.02
        first = t[np.argmax(gap < 0.02)]
        assert hit == (f"{body} broke the clearance >= 2 cm from knob by {1e3 * (0.02 - gap.min()):.3g} mm "
                       f"at t = {first:.3f} s"), hit
    assert finger_distances(res.log, "finger_right").min() < -0.005  # a contact
    assert res.status == "violated" and res.summary["reason"] == hits[0] + " (and 1 more violation)"


@functools.cache
def _robot():
    return RobotModel(default_spec())


class _Truth:
    """A ground truth of three rows for ``Obstacles.check``: the arm at rest at ``q``, the ball's
    true centres, whether it was held, and the plant's distances (``gaps``; None: no geometry),
    recording what it was asked."""

    def __init__(self, q, ball, held, gaps=None):
        self.t = 0.004 * np.arange(len(ball))
        self.q, self.ball, self._held, self._gaps = q, ball, held, gaps
        self.asked = []

    def poses(self, frames):
        snap = _robot().snapshot(self.q, np.zeros(7), tuple(frames))
        return (np.broadcast_to(snap.pos, (len(self.t), *snap.pos.shape)),
                np.broadcast_to(snap.rot, (len(self.t), *snap.rot.shape)))

    def object_pos(self, name):
        return self.ball if name == "ball" else None

    def held(self, name):
        return self._held

    def gaps(self, part, other, rows, reach):
        self.asked.append((part, other, rows.tolist()))
        return None if self._gaps is None else self._gaps[rows]


def test_a_held_objects_clearance_is_checked_from_its_true_centre_while_held():
    """``Obstacles.check`` on a held ball (a 3 cm sphere) beside a block far from the arm: its
    true centre 1 cm from the block's face (inside the 2 cm clearance) is a breach only in the rows
    it was held; the plant's own distance is asked for those rows alone and, where it has one,
    decides the depth; without one (``rl.Executor``) the sphere's closed form stands."""
    from reactive_lang.robot.geometry import HeldObject

    block = Obstacle("block", "box", (0.05, 0.05, 0.05), (-0.6, 0.0, 0.3))
    fam = Obstacles((block,), default_spec(), None, held=(HeldObject("ball", np.zeros(3), 0.03),))
    face = -0.6 + 0.05
    ball = np.array([[face + 0.03 + 0.005, 0.0, 0.3], [face + 0.03 + 0.01, 0.0, 0.3], [face + 0.03 + 0.05, 0.0, 0.3]])
    held = np.array([False, True, True])
    q = np.array(default_spec().home, float)
    truth = _Truth(q, ball, held)
    (v,) = fam.check(truth)
    assert (v.constraint, v.link, v.t) == ("clearance >= 2 cm from block", "held(ball)", 0.004)
    assert v.amount == pytest.approx(10.0, abs=1e-9)
    assert truth.asked == [("held(ball)", "block", [1])]
    real = _Truth(q, ball, held, gaps=np.array([0.0, 0.015, 0.05]))
    (v,) = fam.check(real)
    assert v.amount == pytest.approx(5.0, abs=1e-9) and v.t == 0.004
    assert fam.check(_Truth(q, ball, held, gaps=np.array([0.0, 0.025, 0.05]))) == []  # the real object kept it


def test_the_plants_distance_of_a_held_object_is_its_geom_at_its_logged_pose():
    """``World.geom_gaps`` (the simulated run's ``GroundTruth.gaps``) puts a free object where
    the rows say it was: a ball (3 cm radius) beside a box's face is at its centre's distance
    less the radius; a finger at the start pose is as far from the table as MuJoCo's own
    distance with the fingers at half the opening."""
    from reactive_lang.sim.world import World

    text = (ROOT / "programs" / "scenarios" / "pick_place.toml").read_text()
    sc = parse_scenario(text + '[[obstacle]]\nname = "block"\nshape = "box"\nsize = [0.05, 0.05, 0.05]\n'
                        'pos = [-0.6, 0.0, 0.3]\n', "gaps.toml")
    world = World(sc)
    q = np.tile(np.array(default_spec().home, float), (2, 1))
    centre = np.array([[[-0.55 + 0.03 + 0.007, 0.0, 0.3]], [[-0.55 + 0.03 + 0.02, 0.01, 0.31]]])
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (2, 1, 1))
    gaps = world.geom_gaps(q, np.array([0.04, 0.08]), centre, quat, "held(ball)", "block", 1.0)
    assert gaps == pytest.approx([0.007, 0.02], abs=1e-9)
    table = world.geom_gaps(q, np.array([0.04, 0.08]), centre, quat, "finger_left", "table", 1.0)
    m = plant_model(default_spec(), obstacles=sc.obstacles)
    d = mujoco.MjData(m)
    fingers = [m.joint(j).qposadr[0] for j in default_spec().gripper.joints]
    finger = [g for g in range(m.ngeom) if m.geom_bodyid[g] == m.body("finger_left").id and m.geom_contype[g]]
    for k, width in enumerate((0.04, 0.08)):
        d.qpos[:7] = q[k]
        d.qpos[fingers] = 0.5 * width
        mujoco.mj_kinematics(m, d)
        assert table[k] == pytest.approx(min(mujoco.mj_geomDistance(m, d, g, m.geom("floor").id, 1.0, None)
                                             for g in finger), abs=1e-12)


def test_the_tables_clearance_is_checked_for_every_link_whose_height_a_joint_moves():
    """The table in ``Obstacles.check``: with its surface 1 cm under the second link's capsules
    at the start pose, that link broke the table's 2 cm clearance by 1 cm (the capsules' distance,
    where the truth has no geometry), and the plant's distance was asked for it alone; the first
    link, turning about the vertical only (``level_links``), has no pair with the table, though
    the table is above its lowest point: its height is the robot's build, no row keeps it."""
    q = np.array(default_spec().home, float)
    caps = link_capsules(default_spec())
    snap = _robot().snapshot(q, np.zeros(7), caps.links)
    lowest = {}
    for k in range(len(caps.names)):
        link = caps.links[caps.body[k]]
        i = snap.frame_names.index(link)
        ends = snap.pos[i] + np.stack([caps.a[k], caps.b[k]]) @ snap.rot[i].T
        lowest[link] = min(lowest.get(link, np.inf), ends[:, 2].min() - caps.radius[k])
    table = lowest["link2"] - 0.01
    assert lowest["link1"] < table and sorted(lowest.values())[2] > table + 0.2  # link1, link2, then far above
    truth = _Truth(q, np.full((3, 3), np.nan), np.zeros(3, bool))
    (v,) = Obstacles((), default_spec(), table).check(truth)
    assert (v.constraint, v.link, v.t) == ("clearance >= 2 cm from the table", "link2", 0.0)
    assert v.amount == pytest.approx(10.0, abs=1e-9)
    assert [(part, other) for part, other, rows in truth.asked] == [("link2", "table")]
