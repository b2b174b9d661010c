"""The page (viser: a three.js client bundled in its wheel, a websocket to this process).

``ViewServer`` draws one run: the arm from its own model (``RobotScene``), the table, the walls (red
where a frame comes within ``NEAR_WALL_M``), the ball and objects, the TCP path and the OTG
reference, the eye camera's image (rendered offscreen from the robot's model at the logged state) with
the features, the clear view and the margin band, a scrubber, the statements and events,
and plots of speed and margins up to the scrubbed time.  ``LiveView`` feeds it from a running
session (a cycle hook).

What the page can do to this process: move the scrubber, pick a statement or event, play.  The
HTTP side is viser's: it serves its bundled client (``index.html``) and nothing else (404), no path
of the URL reaches the file system beyond that folder, and nothing is written.
"""

from __future__ import annotations

import math
import socket
import sys
import threading
import time

import numpy as np

from reactive_lang.control.constraints.wall import wall_margin
from reactive_lang.lang.modifiers import VisibilitySpec
from reactive_lang.web import DEFAULT_HOST, DEFAULT_PORT
from reactive_lang.web.run_data import NEAR_WALL_M, RunData
from reactive_lang.web.scene import RobotScene

#: The plots show this much time up to the scrubbed time [s].
PLOT_WINDOW_S = 4.0
#: At most this many points of a path are drawn (longer logs are thinned evenly).
MAX_PATH_POINTS = 4000
#: The live page is redrawn at most this often [Hz].
LIVE_RATE_HZ = 10.0
#: The eye camera's image is rendered at most this often while scrubbing or playing [Hz].
IMAGE_RATE_HZ = 10.0
#: The band inside the clear view that ``\\visibility`` keeps the ball out of (its default
#: ``margin_px``, ``lang.modifiers.VisibilitySpec``) [px].
IMAGE_MARGIN_PX = VisibilitySpec.margin_px

WALL_COLOR = (70, 130, 230)
NEAR_COLOR = (230, 30, 30)
PATH_COLOR = (30, 90, 220)
REF_COLOR = (20, 170, 60)
BALL_COLOR = (255, 115, 0)


class ServeError(RuntimeError):
    """The page cannot be served (a port in use, ...): a usage error (exit 2)."""


def check_port(host: str, port: int) -> None:
    """Raise ``ServeError`` (naming a free port to try) when ``host:port`` cannot be bound."""
    try:
        with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as s:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            s.bind((host, port))
    except OSError as exc:
        raise ServeError(f"cannot serve on {host}:{port}: {exc.strerror or exc}; "
                         f"try another port, e.g. --port {free_port(host)}") from None


def free_port(host: str = DEFAULT_HOST) -> int:
    """A port the OS says is free on ``host`` now."""
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as s:
        s.bind((host, 0))
        return s.getsockname()[1]


def is_local(host: str) -> bool:
    return host in ("127.0.0.1", "localhost", "::1")


def _to_wall(w, p: np.ndarray) -> float:
    """The signed distance [m] of the point ``p`` (3,) from the wall ``w`` (``run_data.Wall``)."""
    return float(wall_margin(w.axis, w.side, w.value, p, w.normal))


def _z_to(n: np.ndarray) -> np.ndarray:
    """The unit quaternion (w, x, y, z) turning the z axis onto the unit vector ``n`` (3,)."""
    axis = np.cross([0.0, 0.0, 1.0], n)
    s, c = float(np.linalg.norm(axis)), float(n[2])
    if s < 1e-12:
        return np.array([1.0, 0.0, 0.0, 0.0]) if c > 0 else np.array([0.0, 1.0, 0.0, 0.0])
    half = 0.5 * math.atan2(s, c)
    return np.concatenate([[math.cos(half)], math.sin(half) * axis / s])


def _quat_matrix(q: np.ndarray) -> np.ndarray:
    """The rotation (3, 3) of the unit quaternion ``q`` (w, x, y, z)."""
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _thin(n: int, limit: int = MAX_PATH_POINTS) -> np.ndarray:
    return np.unique(np.linspace(0, n - 1, min(n, limit)).astype(int))


def _segments(points: np.ndarray) -> np.ndarray:
    """A polyline (P, 3) as line segments (P-1, 2, 3); finite points only."""
    p = points[np.all(np.isfinite(points), axis=1)]
    if len(p) < 2:
        p = np.zeros((2, 3))
    return np.stack([p[:-1], p[1:]], axis=1).astype(np.float32)


class ViewServer:
    """The page for one run (replayed or live).

    Args:
        scene: the robot's geometry (``RobotScene``).
        data: the run.
        host, port: where to listen (``check_port`` first: a port in use is a ``ServeError``).
        ball_radius: the ball's radius [m].
        title: shown in the page's title bar.
        scenario: the run's world (``sim.scenario.Scenario``): its objects are drawn by their shape,
            size and colour, at the log's ``object_pos``/``object_quat``, and its obstacles where
            they stand; None: the ball alone.
    """

    def __init__(self, scene: RobotScene, data: RunData, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 ball_radius: float = 0.03, title: str = "rlang view", scenario=None):
        import viser

        check_port(host, port)
        self.scene, self.data = scene, data
        self._lock = threading.RLock()
        self.server = viser.ViserServer(host=host, port=port, label=title, verbose=False)
        if self.server.get_port() != port:  # viser moves on to the next port when one is taken
            self.server.stop()
            raise ServeError(f"cannot serve on {host}:{port}: the port is in use; "
                             f"try another port, e.g. --port {free_port(host)}")
        self.host, self.port = host, port
        self.server.gui.configure_theme(show_share_button=False, control_width="large")
        self.server.gui.main_panel.dock_right()  # beside the 3-D view, not over it
        self._qd_max = np.asarray(scene.spec.limits.qd_max, dtype=float)
        self._ball_radius = ball_radius
        self._view = self._clear_view()
        self._closed = False
        self._image_row = 0
        #: the row whose eye image the page shows (None before the first render)
        self.image_row: int | None = None
        self._image_wanted = threading.Event()
        self._build_scene(ball_radius, scenario)
        self._build_gui()
        self._playing = threading.Event()
        self._closing = threading.Event()
        #: the player and the eye renderer; ``close`` ends and joins them (a daemon thread still in
        #: native code, e.g. OpenCV's PNG encoder, when the interpreter exits aborts the process)
        self._threads = (threading.Thread(target=self._play_loop, daemon=True, name="rlang-view-play"),
                         threading.Thread(target=self._render_loop, daemon=True, name="rlang-view-eye"))
        for thread in self._threads:
            thread.start()
        self.set_data(data)

    @property
    def url(self) -> str:
        return f"http://{self.host if ':' not in self.host else f'[{self.host}]'}:{self.port}/"

    # ------------------------------------------------------------------ building
    def _build_scene(self, ball_radius: float, scenario=None) -> None:
        import trimesh

        sc = self.server.scene
        sc.set_up_direction("+z")
        cam = self.server.initial_camera
        cam.position, cam.look_at = (1.6, -1.3, 1.1), (0.3, 0.0, 0.3)
        sc.add_box("/table", dimensions=(2.0, 2.0, 0.01), position=(0.0, 0.0, -0.005), color=(150, 155, 160),
                   cast_shadow=False)
        sc.add_grid("/table/grid", width=2.0, height=2.0, cell_size=0.1, position=(0.0, 0.0, 0.006),
                    shadow_opacity=0.0)
        self._bodies = []
        for b in self.scene.bodies:
            mesh = trimesh.Trimesh(b.vertices, b.faces, vertex_colors=b.colors, process=False)
            self._bodies.append(sc.add_mesh_trimesh(f"/arm/{b.name}", mesh))
        self._ball = sc.add_icosphere("/ball", radius=ball_radius, color=BALL_COLOR, subdivisions=3)
        names = [str(n) for n in self.data.a.get("object_names", ())]
        known = {o.name: o for o in (scenario.scene_objects if scenario is not None else ())}
        #: the meshes drawn for the scene's objects and obstacles, by node name
        self._meshes: dict[str, trimesh.Trimesh] = {}
        #: (index into object_pos, handle) of the objects other than the ball (drawn from ball_pos):
        #: by their shape and colour where the scenario is known, else as small purple spheres
        self._objects = []
        for i, name in enumerate(names):
            if name == "ball" or "object_pos" not in self.data.a:
                continue
            node = f"/objects/{name}"
            if name in known:
                o = known[name]
                self._meshes[node] = _shape_mesh(o.shape, o.size, o.color)
                self._objects.append((i, sc.add_mesh_trimesh(node, self._meshes[node])))
            else:
                self._objects.append((i, sc.add_icosphere(node, radius=0.02, color=(120, 60, 200))))
        #: the scenario's obstacles, static: drawn once
        self._obstacles = []
        for o in (scenario.obstacles if scenario is not None else ()):
            node = f"/obstacles/{o.name}"
            self._meshes[node] = _shape_mesh(o.shape, o.size, None)
            self._obstacles.append(sc.add_mesh_trimesh(node, self._meshes[node], position=tuple(o.pos)))
        self._tcp = sc.add_frame("/tcp", axes_length=0.06, axes_radius=0.004)
        self._ref = sc.add_icosphere("/tcp_ref", radius=0.008, color=REF_COLOR)
        self._path = sc.add_line_segments("/path/tcp", _segments(np.zeros((2, 3))), PATH_COLOR, thickness=0.004)
        self._ref_path = sc.add_line_segments("/path/ref", _segments(np.zeros((2, 3))), REF_COLOR, thickness=0.003)
        self._walls: list[tuple] = []

    def _build_gui(self) -> None:
        from viser import uplot

        gui = self.server.gui
        gui.add_markdown("**rlang** — a run of the reactive controller")
        self._time = gui.add_slider("time [s]", min=0.0, max=1.0, step=0.004, initial_value=0.0)
        self._time.on_update(lambda _: self._on_time())
        self._play = gui.add_checkbox("play", initial_value=False)
        self._play.on_update(lambda _: self._playing.set() if self._play.value else self._playing.clear())
        self._follow = gui.add_checkbox("follow the arm (live)", initial_value=True, visible=False)
        self._show_arm = gui.add_checkbox("show the arm", initial_value=True)
        self._show_arm.on_update(lambda _: self._set_arm_visible(self._show_arm.value))
        self._now = gui.add_text("now", initial_value="", disabled=True)
        self._active = gui.add_text("walls near", initial_value="", disabled=True)
        self._qp_active = gui.add_text("active at t", initial_value="", disabled=True)
        self._near = gui.add_text("near at t", initial_value="", disabled=True)
        self._jump = gui.add_dropdown("jump to", options=("—",), initial_value="—")
        self._jump.on_update(lambda _: self._on_jump())
        with gui.add_folder("timeline"):
            self._timeline = gui.add_markdown("")
        with gui.add_folder("plots"):
            empty = (np.zeros(2), np.zeros(2), np.zeros(2))
            self._speed_plot = gui.add_uplot(
                empty, (uplot.Series(label="t [s]"), uplot.Series(label="TCP speed [m/s]", stroke="blue", width=2),
                        uplot.Series(label="joint speed / limit", stroke="red", width=2)),
                title="speed and its limit (1)", aspect=2.0, scales={"x": {"time": False}})
            self._margin_plot = gui.add_uplot(
                (np.zeros(2), np.zeros(2)), (uplot.Series(label="t [s]"), uplot.Series(label="wall margin [m]")),
                title="wall margins", aspect=2.0, scales={"x": {"time": False}})
        with gui.add_folder("eye camera"):
            self._image = gui.add_image(np.full((240, 320, 3), 255, np.uint8), label="eye image, features",
                                        format="png")

    def _clear_view(self):
        """The eye camera's clear view past the hand (``vision.view``); None without a camera."""
        from reactive_lang.vision.view import robot_camera

        return robot_camera(self.scene.spec).view if self.scene.spec.camera is not None else None

    def _set_arm_visible(self, visible: bool) -> None:
        for h in self._bodies:
            h.visible = visible

    # ------------------------------------------------------------------ data
    def set_data(self, data: RunData, follow: bool = False) -> None:
        """Show ``data`` (a new run, or the live run grown); ``follow``: scrub to its last row."""
        with self._lock:
            self.data = data
            a = data.a
            t_end = float(a["t"][-1])
            idx = _thin(data.rows)
            with self.server.atomic():
                self._path.points = _segments(a["tcp_pos"][idx])
                self._ref_path.points = _segments(a["tcp_ref"][idx])
                self._time.max = max(t_end, 0.004)
                self._sync_walls()
                self._speed = data.tcp_speed()
                self._ratio = data.joint_speed_ratio(self._qd_max)
                self._margins = [w.margins(a) for w in data.walls]
                self._timeline.content = self._timeline_text()
                self._jump.options = ("—", *self._jump_targets())
                if follow or self._time.value > t_end:
                    self._time.value = t_end
            self.show(data.row_at(self._time.value))

    def _sync_walls(self) -> None:
        """One translucent plane per declared wall (and its red patch), made once."""
        sc = self.server.scene
        a = self.data.a
        centre = np.nanmean(a["tcp_pos"], axis=0)
        for w in self.data.walls[len(self._walls):]:
            i = "xyz".index(w.axis) if w.normal is None else 2  # (a slanted plane: its box's z along the normal)
            dims = np.array([1.4, 1.4, 1.4])
            dims[i] = 0.002
            k = len(self._walls)
            if w.normal is None:
                pos = centre.copy()
                pos[i] = w.value
                pos[2] = 0.7 if i != 2 else w.value
                plane = sc.add_box(f"/walls/{k}", dimensions=tuple(dims), position=tuple(pos), color=WALL_COLOR,
                                   opacity=0.25, cast_shadow=False, receive_shadow=False)
            else:  # the plane's point nearest the run's mean TCP, turned so that its z is the normal
                n = np.asarray(w.normal, float)
                pos = centre + (w.value - n @ centre) * n
                plane = sc.add_box(f"/walls/{k}", dimensions=tuple(dims), position=tuple(pos),
                                   wxyz=tuple(_z_to(n)), color=WALL_COLOR, opacity=0.25, cast_shadow=False,
                                   receive_shadow=False)
            patch_dims = np.full(3, 0.08)
            patch_dims[i] = 0.004
            patch = sc.add_box(f"/walls/{k}/near", dimensions=tuple(patch_dims), color=NEAR_COLOR, opacity=0.8,
                               visible=False, cast_shadow=False, receive_shadow=False)
            sc.add_label(f"/walls/{k}/label", w.label, position=(0.0, 0.0, 0.72))
            self._walls.append((w, plane, patch))

    def _timeline_text(self) -> str:
        a = self.data.a
        lines = ["| t [s] | |", "|---:|---|"]
        starts = {}
        for i in np.unique(a["statement"]):
            starts[int(i)] = float(a["t"][np.argmax(a["statement"] == i)])
        for i, s in enumerate(self.data.statements):
            t = starts.get(i)
            lines.append(f"| {'' if t is None else f'{t:.2f}'} | line {s['line']} **{s['kind']}** {s['status']}"
                         + (f" — {s['reason']}" if s.get("reason") else "") + " |")
        for e in self.data.events[:200]:
            if e["kind"] != "statement":
                lines.append(f"| {e['t']:.2f} | *{e['kind']}*: {str(e['detail'])[:80]} |")
        return "\n".join(lines).replace("\\", "\\\\")

    def _jump_targets(self) -> list[str]:
        a = self.data.a
        out = []
        for i, s in enumerate(self.data.statements):
            rows = np.flatnonzero(a["statement"] == i)
            if len(rows):
                out.append(f"{a['t'][rows[0]]:.3f} s: line {s['line']} {s['kind']}")
        out += [f"{e['t']:.3f} s: {e['kind']}" for e in self.data.events[:200] if e["kind"] != "statement"]
        return out

    # ------------------------------------------------------------------ drawing
    def _on_time(self) -> None:
        self.show(self.data.row_at(self._time.value))

    def _on_jump(self) -> None:
        choice = self._jump.value
        if choice != "—":
            self._time.value = float(choice.split(" s:")[0])

    def show(self, row: int) -> None:
        """Draw the run at ``row``: the pose, the objects, the walls' state, the plots, the image."""
        with self._lock:
            a = self.data.a
            row = int(np.clip(row, 0, self.data.rows - 1))
            width = float(a["gripper_width"][row]) if "gripper_width" in a else math.nan
            pos, quat = self.scene.poses(a["q"][row], width)
            with self.server.atomic():
                for h, p, w in zip(self._bodies, pos, quat):
                    h.position, h.wxyz = p, w
                ball = a["ball_pos"][row]
                self._ball.visible = bool(np.all(np.isfinite(ball)))  # NaN: the scene has no ball
                if self._ball.visible:
                    self._ball.position = ball
                for i, h in self._objects:
                    h.position = a["object_pos"][row, i]
                    if "object_quat" in a:
                        h.wxyz = a["object_quat"][row, i]
                self._tcp.position = a["tcp_pos"][row]
                if "tcp_quat" in a:
                    self._tcp.wxyz = a["tcp_quat"][row]
                self._ref.position = a["tcp_ref"][row]
                near = self._draw_walls(row)
                self._now.value = (f"t = {a['t'][row]:.3f} s, row {row + 1}/{self.data.rows}, "
                                   f"{self.data.statement_label(row)}")
                self._active.value = ", ".join(near) or "none"
                lim = self.scene.spec.limits
                active = self.data.active_at(row, self.scene.spec.joint_names)
                self._qp_active.value = "not in this log" if active is None else ", ".join(active) or "none"
                self._near.value = ", ".join(self.data.near_at(row, lim.q_min, lim.q_max, self._qd_max,
                                                               self.scene.spec.joint_names)) or "none"
                self._draw_plots(row)
            self._image_row = row
            self._image_wanted.set()

    def _draw_walls(self, row: int) -> list[str]:
        """Each wall shown while a statement that declared it runs, with a red patch where its
        nearest frame is within ``NEAR_WALL_M``; returns the near walls' descriptions."""
        a = self.data.a
        near = []
        for (w, plane, patch), m in zip(self._walls, self._margins):
            active = bool(np.isfinite(m[row]))
            plane.visible = active
            frame = min(w.frames, key=lambda f: abs(_to_wall(w, a[f"{f}_pos"][row])))
            closest = abs(_to_wall(w, a[f"{frame}_pos"][row]))
            patch.visible = active and closest < NEAR_WALL_M
            if patch.visible:
                local = np.asarray(a[f"{frame}_pos"][row], dtype=float) - np.asarray(plane.position, dtype=float)
                if w.normal is None:
                    local["xyz".index(w.axis)] = 0.0
                else:  # in the turned plane's frame, on it
                    local = _quat_matrix(np.asarray(plane.wxyz, float)).T @ local
                    local[2] = 0.0
                patch.position = local
                near.append(f"{w.label}: {frame} at {1e3 * closest:.1f} mm")
        return near

    def _draw_plots(self, row: int) -> None:
        a = self.data.a
        t = a["t"]
        lo = int(np.searchsorted(t, t[row] - PLOT_WINDOW_S))
        idx = np.arange(lo, row + 1)
        if len(idx) < 2:
            idx = np.array([max(row - 1, 0), row])
        idx = idx[_thin(len(idx), 600)]
        self._speed_plot.data = (t[idx], self._speed[idx], self._ratio[idx])
        if self._margins:
            margin = np.fmin.reduce(np.stack([m[idx] for m in self._margins]), axis=0)  # NaN: no wall then
            self._margin_plot.data = (t[idx], np.where(np.isfinite(margin), margin, None).astype(float))

    def _eye_image(self, row: int) -> np.ndarray:
        """The eye camera's image at ``row``, rendered from the robot's model (the arm at the logged
        ``q``, the ball at ``ball_pos``), with the hidden pixels tinted, the clear-view rectangle
        (green), the margin band inside it (yellow), the true projection (orange) and the measured
        features (blue) of the last second.  A robot without a camera: the image plane on white."""
        import cv2

        a = self.data.a
        w, h = (int(v) for v in a.get("image_size", np.array([320, 240])))
        img = self.scene.eye_image(a["q"][row], a["ball_pos"][row], w, h, self._ball_radius)
        if img is None:
            img = np.full((h, w, 3), 255, np.uint8)
        img = img.copy()
        if self._view is not None and self._view.hidden.shape == img.shape[:2]:
            img[self._view.hidden] = (img[self._view.hidden] // 2 + np.array([60, 0, 60], np.uint8))
        if "silhouette" in a and np.all(np.isfinite(a["silhouette"][row])):
            lo, hi = a["silhouette"][row, :2], a["silhouette"][row, 2:]
        elif self._view is not None:
            lo, hi = self._view.lo, self._view.hi
        else:
            lo, hi = np.zeros(2), np.array([w, h], float)
        m = IMAGE_MARGIN_PX
        cv2.rectangle(img, (int(lo[0]), int(lo[1])), (int(hi[0]) - 1, int(hi[1]) - 1), (40, 200, 60), 1)
        cv2.rectangle(img, (int(lo[0] + m), int(lo[1] + m)), (int(hi[0] - m) - 1, int(hi[1] - m) - 1),
                      (230, 200, 30), 1)
        lo_row = int(np.searchsorted(a["t"], a["t"][row] - 1.0))
        for key, color in (("features_true", (255, 140, 0)), ("features", (60, 140, 255))):
            if key not in a:
                continue
            pts = a[key][lo_row:row + 1]
            pts = pts[np.all(np.isfinite(pts), axis=1)]
            for p in pts.astype(int):
                cv2.circle(img, (int(p[0]), int(p[1])), 1, color, -1)
            if len(pts):
                cv2.circle(img, tuple(int(v) for v in pts[-1]), 5, color, 2)
        return img

    def _render_loop(self) -> None:
        """Render the latest requested row's eye image, at most ``IMAGE_RATE_HZ`` times a second
        (scrubbing asks for many rows; the renders in between are skipped)."""
        while True:
            self._image_wanted.wait()
            self._image_wanted.clear()
            with self._lock:
                if self._closed:
                    return
                row = self._image_row
                img = self._eye_image(row)
            self._image.image = img
            self.image_row = row
            if self._closing.wait(1.0 / IMAGE_RATE_HZ):
                return

    # ------------------------------------------------------------------ running
    def _play_loop(self) -> None:
        """While ``play`` is ticked, advance the scrubber in real time (and wrap at the end)."""
        while True:
            self._playing.wait()
            if self._closing.is_set():
                return
            t0, wall0 = self._time.value, time.monotonic()
            while self._playing.is_set():
                if self._closing.wait(1 / 20):
                    return
                t = t0 + time.monotonic() - wall0
                t_end = float(self.data.a["t"][-1])
                if t > t_end:
                    t0, wall0, t = 0.0, time.monotonic(), 0.0
                self._time.value = t

    def announce(self, out=None) -> None:
        """Print where the page is (and warn when it is open to other machines) on ``out``
        (None: the ``sys.stderr`` of the moment)."""
        out = sys.stderr if out is None else out
        if not is_local(self.host):
            print(f"warning: serving on {self.host}:{self.port}: anyone who can reach this machine can see "
                  "the run (no authentication); prefer SSH port forwarding (docs/view.md)", file=out)
        print(f"rlang: serving {self.url}  (the run in the browser; Ctrl-C to stop)", file=out, flush=True)

    def serve_forever(self) -> None:
        """Block until Ctrl-C (``KeyboardInterrupt`` propagates: exit 130), then stop the server."""
        try:
            while True:
                time.sleep(0.5)
        finally:
            self.close()

    def close(self) -> None:
        """Stop the player and the eye renderer (their threads joined), the server, and free the
        renderer's GL context; idempotent."""
        self._closing.set()
        with self._lock:
            self._closed = True
        self._playing.set()  # wake both loops: each sees the closing and returns
        self._image_wanted.set()
        for thread in self._threads:
            if thread is not threading.current_thread():
                thread.join(timeout=10.0)
        self.server.stop()
        with self._lock:
            self.scene.close()


class LiveView:
    """Follows a running session on a ``ViewServer``: a cycle hook (``Session.cycle_hooks``) that
    redraws the page from the session's recorder at most ``LIVE_RATE_HZ`` times a second.

    Args:
        session: the session (``runtime.session.Session``).
        view: the page.
    """

    def __init__(self, session, view: ViewServer, clock=time.monotonic):
        self.session, self.view, self.clock = session, view, clock
        self._last = -np.inf
        view._follow.visible = True
        session.cycle_hooks.append(self)
        session.end_hooks.append(lambda _: self.refresh())

    def __call__(self, session, command, timings: dict) -> None:
        """After a cycle: redraw when the last redraw is older than 1 / ``LIVE_RATE_HZ``."""
        now = self.clock()
        if now - self._last >= 1.0 / LIVE_RATE_HZ:
            self._last = now
            self.refresh()

    def refresh(self) -> None:
        """Redraw the page from everything the session has recorded so far."""
        data = live_data(self.session)
        if data is not None:
            self.view.set_data(data, follow=self.view._follow.value)


def live_data(session) -> RunData | None:
    """The session's run so far as ``RunData`` (None before its first cycle)."""
    from reactive_lang.runtime.recorder import declared_walls

    rec = session.recorder
    a = rec.arrays()
    if len(a["t"]) == 0:
        return None
    statements = [{"kind": r.kind, "line": r.line, "text": r.text, "status": str(r.status), "reason": r.reason}
                  for r in rec.results]
    events = sorted(rec.events, key=lambda e: e["t"])
    summary = {"statements": statements, "events": events, "walls": declared_walls(rec.walls_by_statement)}
    return RunData.from_summary(a, summary)


def _shape_mesh(shape: str, size: tuple[float, ...], color: str | None):
    """A trimesh of a scene object (``sphere``, ``box``, ``cylinder``: colour by name, ``COLORS``)
    or an obstacle (also ``capsule``; ``color`` None: the plant's obstacle colour), centred at its
    origin, sizes as the scenario gives them (radius | half-sizes | radius and half-height or
    half-length) [m]."""
    import trimesh

    from reactive_lang.sim.scenario import COLORS
    from reactive_lang.sim.world import OBSTACLE_RGBA

    if shape == "sphere":
        mesh = trimesh.creation.icosphere(subdivisions=2, radius=size[0])
    elif shape == "box":
        mesh = trimesh.creation.box(extents=[2.0 * x for x in size])
    elif shape == "cylinder":
        mesh = trimesh.creation.cylinder(radius=size[0], height=2.0 * size[1])
    else:  # a capsule along world z, its half-length between the caps' centres
        mesh = trimesh.creation.capsule(height=2.0 * size[1], radius=size[0])
    rgba = OBSTACLE_RGBA if color is None else (*COLORS[color], 1.0)
    mesh.visual.vertex_colors = np.tile(np.round(np.asarray(rgba) * 255).astype(np.uint8), (len(mesh.vertices), 1))
    return mesh


def open_replay(run: str, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, robot: str | None = None) -> ViewServer:
    """The page of a recorded run (``rlang view RUN``).

    Args:
        run: a ``log.npz`` or the folder holding it (and ``summary.json``).
        host, port: where to listen.
        robot: the robot (name or profile) when the summary does not say, or to override it.

    Raises:
        RunFileError: no readable run there.  RobotError: the robot cannot be loaded.
        ScenarioError: the run's scenario file is unreadable.  ServeError: the port is taken.
    """
    from pathlib import Path

    from reactive_lang.robot.profile import load_robot
    from reactive_lang.sim.scenario import Scenario, load_scenario

    data = RunData.load(run)
    scenario = load_scenario(data.scenario) if data.scenario and Path(data.scenario).is_file() else Scenario()
    scene = RobotScene(load_robot(robot or data.robot))
    return ViewServer(scene, data, host, port, ball_radius=scenario.ball_radius, title=f"rlang view {run}",
                      scenario=scenario)


def open_live(session, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT) -> tuple[ViewServer, LiveView]:
    """The live page of a session (``rlang run --serve``, ``rlang repl --serve``): it follows the
    session through a cycle hook.  Raises ``ServeError`` when the port is taken."""
    data = live_data(session)
    if data is None:  # before the first cycle: the start pose
        state = session.state
        p = state.tcp_pos[None]
        data = RunData({"t": np.zeros(1), "q": state.q[None], "tcp_pos": p, "elbow_pos": p, "tcp_ref": p,
                        "statement": np.zeros(1, int), "status": np.zeros(1, int),
                        "ball_pos": np.asarray(session.scenario.ball_pos, dtype=float)[None]})
    view = ViewServer(RobotScene(session.spec), data, host, port, ball_radius=session.scenario.ball_radius,
                      title="rlang live", scenario=session.scenario)
    return view, LiveView(session, view)
