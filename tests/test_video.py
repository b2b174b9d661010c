"""The video's close-up of the hand (runtime/video.py): the fingers as the log has them.

A short run without the camera: the fingers closed to 2 cm, then opened to 7 cm; at each, the gap
between the fingers in the close-up's pixels, turned into metres at the close-up's distance, is the
log's ``gripper_width``.
"""

import math

import numpy as np

from reactive_lang.runtime.session import RunOptions, Session
from reactive_lang.runtime.video import CLOSE_UP_DISTANCE_M, VideoRecorder

#: A finger's pixels are darker than this: their front faces render at 40, their inner faces at 8
#: (RGB maximum), what is seen between and beside them at 53 (the rim of the white link behind)
#: and more (the floor 131).
DARK = 45
#: The first dark pixel from the middle is a finger's inner face's far edge, this much behind the
#: point the close-up looks at (the pad's half-depth along x, the view 20 deg down) [m].
FAR_EDGE_M = 0.01 * math.cos(math.radians(20))


def _gap_m(close_up: np.ndarray, fovy_deg: float) -> float:
    """The gap between the two dark finger regions on the close-up's middle row (where it looks:
    3 cm above the TCP, on the pads), from its centre out to each finger's inner edge [m]."""
    h, w = close_up.shape[:2]
    row = close_up[h // 2].max(axis=1)
    c = w // 2
    assert row[c] > DARK, "the middle of the close-up is between the fingers"
    left = c - np.argmax(row[c::-1] <= DARK)  # the first dark pixel to the left of the centre
    right = c + np.argmax(row[c:] <= DARK)
    focal = 0.5 * h / math.tan(math.radians(0.5 * fovy_deg))
    return (right - left - 1) * (CLOSE_UP_DISTANCE_M + FAR_EDGE_M) / focal


def test_the_video_close_up_shows_the_fingers_at_the_logged_width(tmp_path):
    session = Session(None, RunOptions(camera=False))
    try:
        video = VideoRecorder(session, tmp_path / "run.mp4")
        w, h = video.close_up_size()
        for source, opening in (("Close with \\width=2cm;", 0.02), ("Open with \\width=7cm;", 0.07)):
            result = session.run_program(session.load(source, "t.rl"))
            assert result.status == "completed", result.reason
            width = session.log.arrays()["gripper_width"][-1]
            frame = video.frame()
            gap = _gap_m(frame[:h, -w:], session.world.model.vis.global_.fovy)
            assert abs(width - opening) < 2e-3
            assert abs(gap - width) < 2.7e-3, (source, gap, width)  # two pixels there
        assert frame.shape == (480, 640, 3) and np.all(frame[h + 1, -w - 2:] == 255)  # framed in the corner
        video.close()
    finally:
        session.close()
