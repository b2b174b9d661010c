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
