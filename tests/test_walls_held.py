"""While the gripper holds an object, the object keeps every wall on the hand (issue 25): its
sphere (centre fixed in the TCP frame, radius) gets a row of the walls' robust closed form, and
the recorder checks it from the object's true position."""

from pathlib import Path

import numpy as np
import pytest

import reactive_lang as rl
from reactive_lang.control.active import ACTIVE_FAMILIES
from reactive_lang.control.constraints.wall import Wall
from reactive_lang.runtime.recorder import LogTruth
from reactive_lang.sim.scenario import parse_scenario

ROOT = Path(__file__).resolve().parents[1]
#: The wall the carried ball is taken towards: the TCP's target is 2 cm inside it, the gripped
#: ball (centred on the TCP, 3 cm radius) would reach 1 cm beyond it.
WALL_X = 0.36
RADIUS = 0.03


@pytest.fixture(scope="module")
def carried():
    text = (ROOT / "programs" / "scenarios" / "pick_place.toml").read_text().replace("max_time_s = 40.0",
                                                                                       "max_time_s = 12.0")
    sc = parse_scenario(text, "held_wall.toml")
    prog = rl.compile("Grasp ball with \\speed<=0.5;\n"
                      f"MoveTo here + (-0.12, 0, 0.08) with \\speed<=0.3 \\x-wall(links=tcp)>={WALL_X};\n",
                      "held_wall.rl", scenario=sc)
    return rl.run(prog, scenario=sc, camera=False, seed=0)


def test_a_held_ball_keeps_the_wall_the_fingers_alone_would_pass(carried):
    res = carried
    kinds = [(s["kind"], s["status"]) for s in res.summary["statements"]]
    assert kinds == [("Grasp", "completed"), ("MoveTo", "blocked")], kinds
    assert f"wall_held(ball)_x>={WALL_X:g}" in res.summary["statements"][-1]["reason"]
    a = res.log
    last = a["statement"] == 1
    held = last & (a["held"] == 0)  # the log's held column: the ball in the fingers
    assert held.sum() == last.sum()
    ball = a["object_pos"][:, 0]  # the simulator's, not the controller's belief
    assert np.linalg.norm(ball[held] - a["tcp_pos"][held], axis=1).max() < 0.02  # carried with the hand
    surface = ball[held, 0] - RADIUS
    assert surface.min() >= WALL_X - 1e-3, f"the held ball went {1e3 * (WALL_X - surface.min()):.1f} mm past the wall"
    # the TCP alone stayed well inside: its own row was not what stopped the move
    assert a["tcp_pos"][held, 0].min() > WALL_X + 0.02
    assert not [e for e in res.summary["events"] if e["kind"] == "violation"]
    # the log's active rows give the held row as its declared wall's bit, the summary's first wall
    walls = a["active_rows"][held, ACTIVE_FAMILIES.index("walls")]
    assert (walls & 1).any() and not (walls & ~1).any()


def test_the_summarys_wall_margin_counts_the_held_objects_surface(carried):
    """``min_wall_margin_m`` is the worst of every row of the walls, the held object's included:
    here the ball's true surface (the log's ``object_pos`` less its radius, over the rows it was
    held), which came nearer the wall than the TCP by more than 2 cm."""
    a = carried.log
    rows = (a["statement"] == 1) & (a["held"] == 0)
    surface = a["object_pos"][rows, 0, 0] - RADIUS - WALL_X
    tcp = a["tcp_pos"][a["statement"] == 1, 0] - WALL_X
    assert surface.min() < tcp.min() - 0.02
    assert carried.summary["min_wall_margin_m"] == pytest.approx(float(surface.min()), abs=1e-12)


def test_the_recorder_checks_a_held_object_from_its_true_position(carried):
    """The held row's check (``Wall.check``, as the recorder calls it) on the run's log: the
    ball's true surface against a wall 5 mm further in is a violation found at the row it first
    crossed it, by the depth MuJoCo's object position gives; over the rows it was not held
    (before the grasp), nothing counts."""
    a = carried.log
    truth = LogTruth(a.get, tuple(f"joint{i + 1}" for i in range(7)), ("ball",))
    inner = WALL_X + 0.005
    row = Wall("tcp", "x", ">=", inner, held="ball", radius=RADIUS, label=f"wall x >= {inner:g} (line 2)")
    found = row.check(truth)
    surface = np.where(a["held"] == 0, a["object_pos"][:, 0, 0] - RADIUS, np.nan)
    assert found is not None and found.link == "held(ball)" and found.constraint == f"wall x >= {inner:g} (line 2)"
    assert found.amount == pytest.approx(1e3 * (inner - np.nanmin(surface)), rel=1e-9)
    assert found.t == a["t"][np.argmax(surface < inner)]
    # before the grasp the ball rests at x = 0.50 - 0.03: a wall beyond that is broken only once held
    far = Wall("tcp", "x", ">=", 0.49, held="ball", radius=RADIUS).check(truth)
    assert far is not None and far.t >= a["t"][np.argmax(a["held"] == 0)]


@pytest.mark.parametrize("normal", [None, (0.6, 0.0, 0.8)])
def test_a_held_spheres_row_is_the_walls_closed_form_at_its_centre(normal):
    """The sphere's row (centre o in the TCP frame, radius r) is exactly the row of a wall on a
    frame fixed at o (a tool's, whose Jacobian and J̇q̇ pinocchio computes) moved in by r: the
    one closed form, at a point the kernel moves itself (``_sphere_point``); slanted too."""
    from reactive_lang.control.constraints import RowContext
    from reactive_lang.control.constraints.wall import Walls
    from reactive_lang.control.qp import Block
    from reactive_lang.robot.model import RobotModel
    from reactive_lang.robot.tool import Tool

    robot = RobotModel()
    centre = np.array([0.01, -0.02, 0.05])
    frame = robot.add_tool(Tool("ball_centre", centre))
    rng = np.random.default_rng(3)
    q, qd = np.array(robot.spec.home) + 0.1 * rng.standard_normal(7), 0.5 * rng.standard_normal(7)
    snap = robot.snapshot(q, qd, ("tcp", "elbow", frame))
    for side, value in ((">=", 0.1), ("<=", 0.9)):
        held = Walls([Wall("tcp", "z", side, value, normal=normal, held="ball", offset=tuple(centre), radius=0.03)])
        moved = Walls([Wall(frame, "z", side, value + (0.03 if side == ">=" else -0.03), normal=normal)])
        rows = []
        for family in (held, moved):
            block = Block(np.empty((1, 7)), np.empty(1), np.empty(1))
            family.fill(RowContext(snap, 0.004, np.zeros(7)), block)
            rows.append(np.concatenate([block.E[0], block.lo, block.hi]))
        assert np.allclose(rows[0], rows[1], rtol=1e-9, atol=1e-9), (side, rows)
