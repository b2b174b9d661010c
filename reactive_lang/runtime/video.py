"""MP4 of the scene camera during a run (OpenCV's VideoWriter), with a close-up of the hand.

The scene camera sees the whole arm from 2.5 m: the fingers are a few pixels there.  Each frame
therefore carries, in its top-right corner, the view of a free camera (MuJoCo's ``MjvCamera``)
that looks at the hand from in front of it, ``CLOSE_UP_DISTANCE_M`` from a point
``CLOSE_UP_ABOVE_M`` above the TCP: the fingers as the simulation has them (the log's
``gripper_width``), and what they hold.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

#: The containers written, each with its codec (OpenCV's fourcc).
VIDEO_CODECS = {".mp4": "mp4v"}
#: The close-up looks at this point above the TCP [m] (the fingers' pads reach 50 mm above it) ...
CLOSE_UP_ABOVE_M = 0.03
#: ... from this far [m], ...
CLOSE_UP_DISTANCE_M = 0.3
#: ... from in front (MuJoCo's azimuth: looking towards -x, at the robot) and above [deg].
CLOSE_UP_AZIMUTH_DEG, CLOSE_UP_ELEVATION_DEG = 180.0, -20.0
#: The close-up's share of the frame's width and height.
CLOSE_UP_SHARE = 0.4


def close_up_camera(tcp_pos: np.ndarray):
    """The free camera of the close-up, looking at the hand whose TCP is at ``tcp_pos`` [m] (3,)
    (a ``mujoco.MjvCamera``; its vertical field of view is the model's ``vis.global.fovy``)."""
    from reactive_lang.mjgl import mujoco

    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = np.asarray(tcp_pos, float) + np.array([0.0, 0.0, CLOSE_UP_ABOVE_M])
    cam.distance, cam.azimuth, cam.elevation = CLOSE_UP_DISTANCE_M, CLOSE_UP_AZIMUTH_DEG, CLOSE_UP_ELEVATION_DEG
    return cam


def video_problem(path: str | Path) -> str | None:
    """Why ``path`` cannot be a video output, or None: its extension must name a container that
    is written (`VIDEO_CODECS`).  Checked before motion: OpenCV only prints an assertion."""
    suffix = Path(path).suffix.lower()
    if suffix in VIDEO_CODECS:
        return None
    return (f"cannot write a video as '{suffix or Path(path).name}'; give a file ending in "
            f"{', '.join(VIDEO_CODECS)}")


class VideoRecorder:
    """Captures the ``scene`` camera at ``fps`` of simulated time, the close-up of the hand in the
    frame's top-right corner (``frame``).

    Args:
        session: the running session.
        path: output file (`VIDEO_CODECS`: .mp4).
        fps: frames per simulated second.
        size: (width, height) [px].

    Raises:
        ValueError: an extension that is not written (`video_problem`), or a file OpenCV cannot open.
    """

    def __init__(self, session, path: str | Path, fps: float = 25.0, size: tuple[int, int] = (640, 480)):
        import cv2

        problem = video_problem(path)
        if problem:
            raise ValueError(f"{path}: {problem}")
        self.session = session
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.fps = fps
        self.size = size
        self._cv2 = cv2
        fourcc = cv2.VideoWriter_fourcc(*VIDEO_CODECS[self.path.suffix.lower()])
        self._writer = cv2.VideoWriter(str(self.path), fourcc, fps, size)
        if not self._writer.isOpened():
            raise ValueError(f"{path}: OpenCV cannot open it for writing")
        self._next = 0.0
        self.frames = 0

    def capture(self) -> None:
        """Called from the progress hook; writes a frame when one is due."""
        if self.session.t + 1e-9 < self._next:
            return
        self._next += 1.0 / self.fps
        self._writer.write(self._cv2.cvtColor(self.frame(), self._cv2.COLOR_RGB2BGR))
        self.frames += 1

    def close_up_size(self) -> tuple[int, int]:
        """The close-up's (width, height) [px] in the frame."""
        return int(CLOSE_UP_SHARE * self.size[0]), int(CLOSE_UP_SHARE * self.size[1])

    def frame(self) -> np.ndarray:
        """The frame now (height, width, 3) uint8 RGB: the scene camera's view with the close-up
        (``close_up_camera``, ``close_up_size``) in its top-right corner, framed by a white line."""
        world = self.session.world
        img = world.render("scene", *self.size).copy()
        w, h = self.close_up_size()
        img[: h + 2, -w - 2:] = 255
        img[:h, -w:] = world.render(close_up_camera(world.state().tcp_pos), w, h)
        return img

    def close(self) -> None:
        self._writer.release()
