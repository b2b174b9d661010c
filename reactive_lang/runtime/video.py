"""MP4 of the scene camera during a run (OpenCV's VideoWriter)."""

from __future__ import annotations

from pathlib import Path

import cv2


class VideoRecorder:
    """Captures the ``scene`` camera at ``fps`` of simulated time.

    Args:
        session: the running session.
        path: output file (.mp4).
        fps: frames per simulated second.
        size: (width, height) [px].
    """

    def __init__(self, session, path: str | Path, fps: float = 25.0, size: tuple[int, int] = (640, 480)):
        self.session = session
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.fps = fps
        self.size = size
        self._writer = cv2.VideoWriter(str(self.path), cv2.VideoWriter_fourcc(*"mp4v"), fps, size)
        self._next = 0.0
        self.frames = 0

    def capture(self) -> None:
        """Called from the progress hook; writes a frame when one is due."""
        if self.session.t + 1e-9 < self._next:
            return
        self._next += 1.0 / self.fps
        img = self.session.world.render("scene", *self.size)
        self._writer.write(cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
        self.frames += 1

    def close(self) -> None:
        self._writer.release()
