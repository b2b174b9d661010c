"""Offscreen rendering on a thread of its own, overlapping the control loop.

A camera frame is taken in two parts: ``mjv_updateScene`` copies the geometry out of ``MjData`` (in
the caller's thread, at the capture instant, so the image shows exactly that state), and
``mjr_render`` + ``mjr_readPixels`` rasterise it (on the render thread, which owns every GL context:
an EGL context is current in one thread only).  MuJoCo releases the GIL while it rasterises, so on
a machine with a spare core a frame costs the control loop only the scene copy; the camera's
latency (Section 6.2: 50 ms in the paper's scenario) leaves the render thread time to finish.  The
image does not depend on when the thread gets to it, so runs stay deterministic.

Before it rasterises a frame, the render thread leaves out the geoms wholly outside the camera's
view (``cull_unseen``: the arm's links behind the eye camera, most of the time): such a geom
draws no pixel, and with shadows and reflections off it changes none, so the image is the same to
the bit, at less of the software rasteriser's time; and each renderer's offscreen framebuffer is
its image's size (``_sized_renderer``), not the model's largest.
"""

from __future__ import annotations

import math
import os
import queue
import threading
import weakref
from concurrent.futures import Future
from typing import Callable

from reactive_lang.mjgl import mujoco
import numpy as np

#: Scene features off for the offscreen cameras: shadows, reflections, skybox, haze (5 ms vs 46 ms).
_OFF = (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION,
        mujoco.mjtRndFlag.mjRND_SKYBOX, mujoco.mjtRndFlag.mjRND_HAZE)


#: Slack of ``cull_unseen``: a geom is left out only when its bounding sphere, this much wider
#: (relative, and [m]), is outside the cone about the view by at least ``_CULL_SLACK_RAD``.
_CULL_SLACK_REL, _CULL_SLACK_M, _CULL_SLACK_RAD = 0.05, 1e-3, 1e-3


def cull_unseen(scene: mujoco.MjvScene, aspect: float) -> int:
    """Leave out of ``scene`` (set to ``mjGEOM_NONE``, which ``mjr_render`` skips) the model geoms
    whose bounding sphere lies wholly outside the cone that holds the camera's view frustum.

    The cone is about the camera ``mjr_render`` draws a mono scene from (the average of the
    scene's two eye cameras), its half-angle that of the frustum's corners; the test is
    conservative (``_CULL_SLACK_*``), so a geom that may show a pixel is always kept.  Stereo and
    orthographic scenes are left as they are.  The next ``mjv_updateScene`` brings every geom back.

    Args:
        scene: the scene as ``mjv_updateScene`` left it.
        aspect: the viewport's width over its height.

    Returns:
        How many geoms were left out.
    """
    if scene.stereo != mujoco.mjtStereo.mjSTEREO_NONE:
        return 0
    cam = mujoco.mjv_averageCamera(scene.camera[0], scene.camera[1])
    near = cam.frustum_near
    if cam.orthographic or near <= 0:
        return 0
    half_h = max(abs(cam.frustum_top), abs(cam.frustum_bottom))
    half_w = (cam.frustum_width if cam.frustum_width > 0 else 0.5 * aspect * (cam.frustum_top - cam.frustum_bottom))
    cone = math.atan(math.hypot(half_h, half_w + abs(cam.frustum_center)) / near) + _CULL_SLACK_RAD
    eye, ahead = np.asarray(cam.pos, float), np.asarray(cam.forward, float)
    ahead = ahead / np.linalg.norm(ahead)
    left_out = 0
    for i in range(scene.ngeom):
        g = scene.geoms[i]
        radius = g.modelrbound
        if g.objtype != mujoco.mjtObj.mjOBJ_GEOM or radius <= 0 or g.type == mujoco.mjtGeom.mjGEOM_NONE:
            continue  # decor, planes (unbounded)
        radius = radius * (1.0 + _CULL_SLACK_REL) + _CULL_SLACK_M
        to = np.asarray(g.pos, float) - eye
        dist = math.sqrt(float(to @ to))
        if dist <= radius:
            continue  # the camera is inside its bounds
        off_axis = math.acos(max(-1.0, min(1.0, float(to @ ahead) / dist)))
        if off_axis - math.asin(radius / dist) > cone:
            g.type = mujoco.mjtGeom.mjGEOM_NONE
            left_out += 1
    return left_out


def _sized_renderer(model: mujoco.MjModel, width: int, height: int) -> mujoco.Renderer:
    """A renderer whose offscreen framebuffer is the image's size rather than the model's
    (``visual/global`` offwidth × offheight, the largest image any camera asks for): the
    rasteriser then clears and keeps only the image's pixels (a 320×240 frame in the 640×480
    buffer cost 14 % more), and the image is the same.  A size beyond the model's buffer gets
    MuJoCo's own error, as before."""
    g = model.vis.global_
    declared = g.offwidth, g.offheight
    if width <= declared[0] and height <= declared[1]:
        g.offwidth, g.offheight = width, height
    try:
        return mujoco.Renderer(model, height, width)
    finally:
        g.offwidth, g.offheight = declared


class RenderError(RuntimeError):
    """The offscreen renderer could not start: no OpenGL context in this process."""


def _cannot_render(exc: Exception) -> RenderError:
    """The error, with what MuJoCo's GL backend is and how to choose another."""
    context = getattr(mujoco, "GLContext", None)  # absent: mujoco imported with MUJOCO_GL=disable
    backend = context.__module__.removeprefix("mujoco.") if context is not None else "none"
    chosen = os.environ.get("MUJOCO_GL", "")
    why = (f"MUJOCO_GL={chosen}" if chosen == backend else
           "mujoco was imported before MUJOCO_GL was set, and chose it itself")
    return RenderError(f"the eye camera cannot render offscreen: {exc}; MuJoCo's GL backend is {backend} ({why}). "
                       "Set MUJOCO_GL=egl (or osmesa) before mujoco is first imported, or run without the camera "
                       "(--no-camera, camera=False)")


class _Worker:
    """One daemon thread running submitted calls in order.  A daemon (not a ThreadPoolExecutor,
    whose threads are joined before ``atexit``) so that the GL contexts can still be released on
    it when the interpreter exits with a world open."""

    def __init__(self) -> None:
        self._jobs: queue.SimpleQueue = queue.SimpleQueue()
        threading.Thread(target=self._run, name="rlang-render", daemon=True).start()

    def _run(self) -> None:
        while (job := self._jobs.get()) is not None:
            fn, future = job
            if future.set_running_or_notify_cancel():
                try:
                    future.set_result(fn())
                except BaseException as exc:  # handed to whoever waits on the future
                    future.set_exception(exc)

    def submit(self, fn: Callable[[], object]) -> Future:
        future: Future = Future()
        self._jobs.put((fn, future))
        return future

    def stop(self) -> None:
        self._jobs.put(None)


def _release(worker: _Worker, renderers: dict) -> None:
    """Free the GL contexts on the thread where they are current, then stop it."""
    for r in renderers.values():
        worker.submit(r.close).result()
    renderers.clear()
    worker.stop()


class RenderThread:
    """Renderers of one model, one per image size, all on one worker thread.

    Args:
        model: the MuJoCo model rendered.
    """

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        self._worker = _Worker()
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}
        self._inflight: dict[tuple[int, int], Future] = {}
        self._lock = threading.Lock()
        # a world dropped without close() (or open at exit) still frees its contexts on their thread
        self._finalizer = weakref.finalize(self, _release, self._worker, self._renderers)

    def _renderer(self, width: int, height: int) -> mujoco.Renderer:
        key = (width, height)
        r = self._renderers.get(key)
        if r is None:
            made = self._worker.submit(lambda: _sized_renderer(self.model, width, height))  # GL context there
            failure = made.exception()  # mujoco's FatalError or a backend's own error
            if failure is not None:
                raise _cannot_render(failure)
            r = made.result()
            for flag in _OFF:
                r.scene.flags[flag] = 0
            self._renderers[key] = r
        return r

    def submit(self, data: mujoco.MjData, camera: str, width: int, height: int,
               then: Callable[[np.ndarray], object] | None = None,
               option: mujoco.MjvOption | None = None) -> Future:
        """Capture ``data`` now from ``camera`` and rasterise it on the render thread.

        Args:
            data: the state shown (read before this returns; free to change afterwards).
            camera: camera name; width, height: image size [px].
            then: optional function applied to the image on the render thread (e.g. detection).
            option: what to draw (e.g. no sites); MuJoCo's default when None.

        Returns:
            A future of the RGB image (height, width, 3) uint8, rows top to bottom, or of
            ``then(image)``.
        """
        with self._lock:
            key = (width, height)
            r = self._renderer(width, height)
            previous = self._inflight.get(key)
            if previous is not None:
                previous.result()  # its scene is about to be overwritten
            r.update_scene(data, camera=camera, scene_option=option)
            for flag in _OFF:
                r.scene.flags[flag] = 0
            aspect = width / height

            def frame() -> np.ndarray:
                cull_unseen(r.scene, aspect)
                return r.render()

            job = (lambda: then(frame())) if then is not None else frame
            future = self._inflight[key] = self._worker.submit(job)
            return future

    def close(self) -> None:
        """Release the GL contexts (on their thread) and stop the thread; idempotent."""
        with self._lock:
            self._inflight.clear()
            self._finalizer()
