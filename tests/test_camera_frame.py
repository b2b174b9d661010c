"""The camera frame the visibility and line-of-sight rows read is the robot's own
(``RobotSpec.camera.name``), not a fixed name."""

from dataclasses import replace

import numpy as np
import pytest

from reactive_lang.control.constraints import RowContext, RunState
from reactive_lang.control.constraints.sight import Sight
from reactive_lang.control.constraints.visibility import Visibility
from reactive_lang.control.qp import Block
from reactive_lang.robot.model import DEFAULT_FRAMES
from reactive_lang.robot.spec import EYE, default_spec
from reactive_lang.sim.scenario import Scenario
from reactive_lang.vision.camera import Features
from reactive_lang.vision.interaction import CameraModel


def _rows(snap, cam, spec):
    """The visibility and line-of-sight rows (E, lo, hi of each) at one posture, the ball 30 cm
    ahead a little off the optical axis."""
    vis = Visibility(cam)
    sight = Sight(vis, 0.03, robot=spec)
    feats = Features(cam.center + 20.0, 0.30, np.array([0.02, 0.01, 0.30]), True, 0.0, True)
    ctx = RowContext(snap, 0.004, np.zeros(snap.qd.shape[0]), features={"ball": feats}, run=RunState())
    out = []
    for family in (vis, sight):
        n = len(family.names)
        block = Block(np.zeros((n, 7)), np.zeros(n), np.zeros(n))
        family.fill(ctx, block)
        out += [block.E.copy(), block.lo.copy(), block.hi.copy()]
    return out


def test_rows_follow_the_robots_camera_frame_name(robot):
    """A robot whose camera frame is called ``wrist_cam``: the rows read that frame, and are the
    rows the same kinematics give under the name ``eye``."""
    spec = default_spec()
    snap = robot.snapshot(Scenario().start_posture(spec.home), np.zeros(7), DEFAULT_FRAMES + spec.sight_links)
    renamed = replace(snap, frame_names=tuple("wrist_cam" if f == EYE else f for f in snap.frame_names))
    wrist = replace(spec, camera=replace(spec.camera, name="wrist_cam"))
    expected = _rows(snap, CameraModel(), spec)
    got = _rows(renamed, CameraModel(frame="wrist_cam"), wrist)
    assert np.isfinite(expected[1]).any() or np.isfinite(expected[2]).any()  # the rows are held
    for a, b in zip(expected, got):
        np.testing.assert_array_equal(a, b)


def test_no_line_of_sight_rows_without_a_camera():
    """A robot without a camera has no line of sight to keep: the family refuses to be built."""
    spec = replace(default_spec(), camera=None)
    with pytest.raises(ValueError, match="no camera"):
        Sight(Visibility(CameraModel()), 0.03, robot=spec)
