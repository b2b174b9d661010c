"""MP4 of the scene camera during a run (OpenCV's VideoWriter)."""

from __future__ import annotations

from pathlib import Path

#: The containers written, each with its codec (OpenCV's fourcc).
VIDEO_CODECS = {".mp4": "mp4v"}


def video_problem(path: str | Path) -> str | None:
    """Why ``path`` cannot be a video output, or None: its extension must name a container that
    is written (`VIDEO_CODECS`).  Checked before motion: OpenCV only prints an assertion."""
    suffix = Path(path).suffix.lower()
    if suffix in VIDEO_CODECS:
        return None
    return (f"cannot write a video as '{suffix or Path(path).name}'; give a file ending in "
            f"{', '.join(VIDEO_CODECS)}")


class VideoRecorder:
    """Captures the ``scene`` camera at ``fps`` of simulated time.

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
        img = self.session.world.render("scene", *self.size)
        self._writer.write(self._cv2.cvtColor(img, self._cv2.COLOR_RGB2BGR))
        self.frames += 1

    def close(self) -> None:
        self._writer.release()
