"""Families that say what they need and check themselves (issue 25): a constraint family declares
the frames its rows read (``needs``: the snapshot carries them) and its own check against the
plant's ground truth (``check``), which the recorder calls for every family alike.  A family
defined here, the recorder untouched, is carried and checked against the simulated plant."""

import numpy as np
import pytest

import reactive_lang as rl
from reactive_lang.control.constraints import Checked, first_breach, free_rows
from reactive_lang.lang.modifiers import Settings
from reactive_lang.mjgl import mujoco
from reactive_lang.robot.spec import default_spec
from reactive_lang.sim.world import plant_model


class Floor:
    """A toy family: a height floor on a frame of the robot, ``z >= floor`` [m].  It writes no
    rows (a monitor) and keeps, for the test, the heights its snapshots gave it."""

    name = "floor"
    soft_weight = 0.0
    names = ("floor",)

    def __init__(self, frame: str, floor: float):
        self.frame, self.floor = frame, floor
        self.needs = (frame,)
        self.seen: list[float] = []

    def fill(self, ctx, block) -> bool:
        snap = ctx.snapshot
        self.seen.append(float(snap.pos[snap.index(self.frame), 2]))  # KeyError unless carried
        free_rows(block)
        return True

    def check(self, truth):
        found = first_breach(f"floor z >= {self.floor:g}", self.frame, truth.positions(self.frame)[:, 2] - self.floor,
                             truth.t)
        return [found] if found is not None else []


#: The eye camera's height [m] at the default start, and a floor 1 cm under it that a move 10 cm
#: down breaks; without the camera (``camera=False``) no snapshot carries the eye's frame but
#: through the family's ``needs``.
FLOOR = 0.535


@pytest.fixture(scope="module")
def floored():
    families = Settings.families
    floors: list[Floor] = []

    def with_floor(self, *args, **kwargs):
        floors.append(Floor("eye", FLOOR))
        return families(self, *args, **kwargs) + (floors[-1],)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Settings, "families", with_floor)
        res = rl.run(rl.compile("MoveTo here + (0, 0, -0.10) with \\speed<=0.5;"), camera=False)
    return res, floors


def test_a_family_defined_outside_is_carried_and_checked_against_the_plant(floored):
    res, floors = floored
    assert isinstance(floors[0], Checked)
    eye = mujoco_heights(res.log["q"], "eye")  # MuJoCo's own kinematics at the true joints
    assert eye[0] > FLOOR > eye.min(), (eye[0], eye.min())
    # the snapshot carried the frame (the family read it every cycle): the plant's, but for the
    # axis controller's tracking error (position mode plans on the commanded joints)
    assert len(floors[0].seen) == len(eye) and np.abs(np.array(floors[0].seen) - eye).max() < 1e-3
    hits = [e for e in res.summary["events"] if e["kind"] == "violation"]
    assert len(hits) == 1 and hits[0]["detail"].startswith("eye broke the floor z >= 0.535 by "), hits
    first = res.log["t"][np.argmax(eye < FLOOR)]
    assert hits[0]["detail"] == (f"eye broke the floor z >= 0.535 by {1e3 * (FLOOR - eye.min()):.3g} mm "
                                 f"at t = {first:.3f} s")
    assert res.status == "violated" and res.summary["reason"] == hits[0]["detail"]


def mujoco_heights(q, camera):
    """The camera's world height [m] (K,) in MuJoCo's plant at each logged joint row (K, n)."""
    m = plant_model(default_spec())
    d = mujoco.MjData(m)
    out = []
    for row in q:
        d.qpos[: len(row)] = row
        mujoco.mj_forward(m, d)
        out.append(d.cam_xpos[m.camera(camera).id, 2])
    return np.array(out)


def test_the_executor_carries_a_new_familys_frame_from_its_plans_first_cycle():
    """``rl.Executor`` senses before it knows the plan: a statement whose family needs a frame no
    snapshot carried yet (the hand's body: the default arm carries tcp, elbow, the eye and the
    links up to link6) gets it in its first cycle too (before, the first cycle's snapshot lacked
    it and the family's read failed), read at the measured joints as MuJoCo places the body, and
    the family's check finds the floor broken by the depth MuJoCo gives.  The loop feeds the
    executor its own command (an ideal position loop)."""
    spec = default_spec()
    m = plant_model(spec)
    d = mujoco.MjData(m)
    hand = m.body("hand").id

    def hand_z(q):
        d.qpos[: len(q)] = q
        mujoco.mj_kinematics(m, d)
        return float(d.xpos[hand, 2])

    floor = hand_z(np.array(spec.home)) - 0.01
    families = Settings.families
    floors: list[Floor] = []

    def with_floor(self, *args, **kwargs):
        floors.append(Floor("hand", floor))
        return families(self, *args, **kwargs) + (floors[-1],)

    ex = rl.Executor(rl.compile("MoveTo here + (0, 0, -0.05) with \\speed<=0.5;"))
    q, qd, fed = np.array(spec.home, float), np.zeros(7), []
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Settings, "families", with_floor)
        for k in range(400):
            if ex.done:
                break
            fed.append(q.copy())
            cmd = ex.step(q, qd, t=0.004 * k)
            q, qd = cmd.q_next, cmd.qd_next
    assert ex.done and ex.statements[0]["status"] == "completed", ex.reason
    seen = np.array(floors[0].seen)
    heights = np.array([hand_z(row) for row in fed[: len(seen)]])
    assert len(seen) == len(fed) - 1  # every cycle (the last step found the program ended)
    assert np.abs(seen - heights).max() < 1e-9
    first = 0.004 * int(np.argmax(heights < floor))
    assert ex.status == "violated" and ex.reason == (f"hand broke the floor z >= {floor:g} by "
                                                     f"{1e3 * (floor - heights.min()):.3g} mm at t = {first:.3f} s")
