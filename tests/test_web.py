"""``rlang view`` and ``--serve``: the page in a real browser (headless Chromium driven by
playwright, Debian's ``/usr/bin/chromium``, software WebGL), its security and the live REPL page.

The browser checks look at pixels: the arm's region is where the page changes when the arm is
hidden (so a canvas that draws nothing fails), and moving the scrubber must change that region.
"""

from __future__ import annotations

import http.client
import json
import os
import select
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("viser", reason='the browser view needs the "view" extra (pip install -e ".[view]")')

from reactive_lang.cli.main import main  # noqa: E402
from reactive_lang.web.server import free_port, open_replay  # noqa: E402

CHROMIUM = os.environ.get("RLANG_CHROMIUM", "/usr/bin/chromium")
#: Software WebGL for a headless browser without a GPU.
CHROMIUM_ARGS = ["--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
#: The program of the fixture run: short, with a wall it comes close to, and the ball.
PROGRAM = "MoveTo pose(0.42, 0.0, 0.30) with \\y-wall>=-0.02 \\speed<=0.4;\nMoveTo here + (0, -0.12, 0) with \\y-wall>=-0.02;\n"
#: In the arm's region, at least this share of pixels must change when the arm is hidden or moved.
MIN_CHANGED = 0.02
#: The eye image's ball (its drawn box's centre) lies this close to the log's ``features_true`` [px].
BALL_PX = 3.0
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    """A short run written as ``rlang run`` writes it: log.npz and summary.json (with the camera:
    the log's ``features_true`` place the ball in the eye image)."""
    import reactive_lang as rl

    out = tmp_path_factory.mktemp("run")
    rl.run(rl.compile(PROGRAM, file="view.rl"), camera=True, log_path=out / "log.npz",
           summary_path=out / "summary.json")
    return out


@pytest.fixture(scope="module")
def browser():
    if not Path(CHROMIUM).is_file():
        pytest.skip(f"no Chromium at {CHROMIUM} (Debian: apt-get install chromium; .ci/run installs it)")
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is in the test extra")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture(scope="class")
def replay_page(run_dir, browser):
    """The replay of ``run_dir`` served and open in one page, for the pixel tests of
    ``TestReplayPage`` (opening a page takes seconds of software WebGL): (the server's view, the
    page), closed after them as each test closed its own before.  Each test first moves the
    scrubber to where it starts."""
    view = open_replay(str(run_dir), port=free_port())
    try:
        page = _open(browser, view.url)
        yield view, page
        page.close()
    finally:
        view.close()


def _open(browser, url: str):
    page = browser.new_page(viewport={"width": 960, "height": 800})
    page.goto(url)
    page.wait_for_selector("canvas[data-engine]", state="attached", timeout=120_000)
    _wait_field(page, "now", lambda v: v.startswith("t = "), timeout_s=120)
    return page


#: JS: the text input on the same row as the GUI label ``label`` (viser lays label and input side by side).
_ROW_INPUT = """(label) => {
    const lab = Array.from(document.querySelectorAll('label')).find(l => l.innerText.trim() === label);
    if (!lab) return null;
    const r = lab.getBoundingClientRect(), cy = (r.top + r.bottom) / 2;
    let best = null, dist = 12;
    for (const el of document.querySelectorAll('input')) {
        const e = el.getBoundingClientRect();
        if (el.type !== 'text') continue;
        const d = Math.abs((e.top + e.bottom) / 2 - cy);
        if (e.width > 0 && e.left >= r.left && d < dist) { best = el; dist = d; }
    }
    return best;
}"""


def _field(page, label: str) -> str | None:
    """The value of the GUI text/number input in the row labelled ``label``."""
    return page.evaluate(f"(label) => {{ const el = ({_ROW_INPUT})(label); return el ? el.value : null; }}", label)


def _wait_field(page, label: str, ok, timeout_s: float = 60.0) -> str:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        value = _field(page, label)
        if value is not None and ok(value):
            return value
        time.sleep(0.2)
    raise AssertionError(f"the page's {label!r} field never became as expected (last: {_field(page, label)!r})")


def _set_time(page, seconds: float) -> None:
    """Move the scrubber as a user does: type the time into its box and press Enter."""
    page.evaluate(f"() => ({_ROW_INPUT})('time [s]').setAttribute('data-test', 'scrubber')")
    box = page.locator("[data-test=scrubber]")
    box.fill(f"{seconds:g}")
    box.press("Enter")


def _shot(page) -> np.ndarray:
    """The 3-D canvas alone (the controls sit beside it) as an RGB array, once the page has settled."""
    from io import BytesIO

    from PIL import Image

    time.sleep(1.5)  # software WebGL: let the frame after the last update be drawn
    png = page.locator("canvas[data-engine]").screenshot(timeout=180_000)
    return np.asarray(Image.open(BytesIO(png)).convert("RGB")).astype(int)


def _changed(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(a - b).sum(axis=2) > 30


def _to_start(page) -> None:
    """The scrubber back at t = 0 (a shared page: where the test before left it)."""
    _set_time(page, 0.0)
    _wait_field(page, "now", lambda v: v.startswith("t = 0.000"))


def _ball_pixels(img: np.ndarray) -> np.ndarray:
    """Where the rendered ball's dark orange is (not the overlays' bright colours, not the purple
    tint of the pixels the hand hides), (H, W) bool."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (r > 60) & (r > 2 * g) & (r < 220) & (2 * b < r)


def _ball_share(img: np.ndarray) -> float:
    """The share of the image's pixels that are the rendered ball's."""
    return float(_ball_pixels(img).mean())


def _ball_centre(img: np.ndarray, image_size: np.ndarray) -> np.ndarray:
    """The centre of the ball's drawn pixels' box, in the camera image's pixels (the element on
    the page may be scaled), shape (2,) [px]."""
    ys, xs = np.nonzero(_ball_pixels(img))
    scale = np.asarray(image_size, float) / np.array([img.shape[1], img.shape[0]])
    return scale * np.array([(xs.min() + xs.max() + 1) / 2, (ys.min() + ys.max() + 1) / 2])


def _eye_shot(page, view, row: int) -> np.ndarray:
    """The page's eye-camera image element as RGB, once the server has shown ``row``'s image."""
    from io import BytesIO

    from PIL import Image

    end = time.monotonic() + 60
    while view.image_row != row and time.monotonic() < end:
        time.sleep(0.1)
    assert view.image_row == row, f"the eye image of row {row} was never rendered (last: {view.image_row})"
    time.sleep(1.0)  # the image's bytes reach the page
    # the page's pixels in the element's box (an element screenshot waits for the element to keep
    # its box over two animation frames, which a loaded machine's software renderer may never give)
    image = page.locator("img[src^='blob:']").first
    image.scroll_into_view_if_needed(timeout=60_000)
    box = image.bounding_box(timeout=60_000)
    png = page.screenshot(clip=box, timeout=60_000)
    return np.asarray(Image.open(BytesIO(png)).convert("RGB")).astype(int)


class TestReplayPage:
    """The pixel tests on one served replay page (``replay_page``)."""

    def test_page_draws_the_arm_and_the_scrubber_moves_it(self, replay_page):
        view, page = replay_page
        _to_start(page)
        with_arm = _shot(page)
        page.get_by_label("show the arm").click()
        without_arm = _shot(page)
        arm = _changed(with_arm, without_arm)
        assert arm.mean() > 0.002, "hiding the arm changed (almost) no pixel: the canvas did not draw the arm"
        ys, xs = np.nonzero(arm)
        box = (slice(ys.min(), ys.max() + 1), slice(xs.min(), xs.max() + 1))
        page.get_by_label("show the arm").click()
        _set_time(page, float(view.data.a["t"][-1]))
        _wait_field(page, "now", lambda v: not v.startswith("t = 0.000"))
        moved = _shot(page)
        share = _changed(with_arm[box], moved[box]).mean()
        assert share > MIN_CHANGED, f"the scrubber moved, the arm's region changed by {share:.1%} only"

    def test_page_shows_the_eye_camera_image_and_the_scrubber_changes_it(self, replay_page):
        """The eye camera rendered at the scrubbed state: the ball is in the image element's pixels
        (a blank or overlay-only image fails) and moving the scrubber changes them."""
        view, page = replay_page
        _to_start(page)
        first = _eye_shot(page, view, 0)
        _set_time(page, float(view.data.a["t"][-1]))
        last = _eye_shot(page, view, view.data.rows - 1)
        for name, img in (("first", first), ("last", last)):
            assert img.shape[0] > 50 and img.shape[1] > 50, f"the {name} eye image element is {img.shape[:2]} px"
            assert _ball_share(img) > 0.001, f"no rendered ball in the {name} eye image: blank or not rendered"
        for row, img in ((0, first), (view.data.rows - 1, last)):  # drawn where the camera saw it
            true = view.data.a["features_true"][row]
            drawn = _ball_centre(img, view.data.a["image_size"])
            assert np.all(np.isfinite(true)) and np.linalg.norm(drawn - true) <= BALL_PX, \
                f"row {row}: the ball is drawn at {drawn.round(1)} px, the log's features_true is {true.round(1)}"
        share = _changed(first, last).mean()
        assert share > 0.002, f"the scrubber moved, the eye image changed by {share:.2%} only"


def _get(port: int, path: str) -> int:
    """The HTTP status of GET ``path`` sent as it is (no client-side normalisation)."""
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    try:
        conn.putrequest("GET", path, skip_accept_encoding=True)
        conn.endheaders()
        return conn.getresponse().status
    finally:
        conn.close()


def test_only_the_pages_own_assets_are_served(run_dir):
    view = open_replay(str(run_dir), port=free_port())
    try:
        assert view.host == "127.0.0.1"
        assert _get(view.port, "/") == 200
        for path in ("/log.npz", "/summary.json", f"/{run_dir}/log.npz", "/../../../../etc/passwd",
                     "/%2e%2e/%2e%2e/%2e%2e/etc/passwd", "/..%2f..%2f..%2fetc/passwd", "/__init__.py",
                     "/../_viser.py", "/src/main.tsx", "//etc/passwd"):
            assert _get(view.port, path) in (403, 404), path
    finally:
        view.close()


def test_summary_names_the_robot_and_the_walls(run_dir):
    s = json.loads((run_dir / "summary.json").read_text())
    assert s["robot"] == "rlang-arm"
    assert s["walls"] == [{"axis": "y", "side": ">=", "value": -0.02, "frames": ["tcp", "elbow"],
                           "statements": [0, 1]}]


def test_the_wall_turns_red_where_the_arm_comes_close(run_dir):
    view = open_replay(str(run_dir), port=free_port())
    try:
        margins = view._margins[0]
        near = int(np.nanargmin(margins))
        assert margins[near] < 0.005  # the second move ends at the wall
        view.show(near)
        assert view._walls[0][2].visible and "y-wall" in view._active.value
        view.show(0)
        assert not view._walls[0][2].visible and view._active.value == "none"
    finally:
        view.close()


def test_a_slanted_wall_is_drawn_turned_to_its_normal_and_turns_red_near_the_arm(run_dir, tmp_path):
    """The fixture run's summary with a slanted wall added (its plane 2 mm from the TCP's closest
    approach): the page's plane turned so that its z is the normal, its near patch on the plane."""
    import shutil

    a = dict(np.load(run_dir / "log.npz", allow_pickle=False))
    n = np.array([0.6, -0.8, 0.0])
    value = float((a["tcp_pos"] @ n).min()) - 0.002
    summary = json.loads((run_dir / "summary.json").read_text())
    summary["walls"].append({"axis": "z", "side": ">=", "value": value, "frames": ["tcp"], "statements": [0, 1],
                             "normal": list(n)})
    shutil.copy(run_dir / "log.npz", tmp_path / "log.npz")
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    view = open_replay(str(tmp_path), port=free_port())
    try:
        w, plane, patch = view._walls[1]
        wxyz = np.asarray(plane.wxyz, float)
        z = 2 * np.array([wxyz[1] * wxyz[3] + wxyz[0] * wxyz[2], wxyz[2] * wxyz[3] - wxyz[0] * wxyz[1],
                          0.5 - wxyz[1] ** 2 - wxyz[2] ** 2])  # the box's z axis in the world
        np.testing.assert_allclose(z, n, atol=1e-9)
        assert abs(n @ np.asarray(plane.position) - value) < 1e-9  # on the plane
        near = int(np.nanargmin(view._margins[1]))
        view.show(near)
        assert patch.visible and abs(np.asarray(patch.position)[2]) < 1e-12
        assert "wall (0.6, -0.8, 0)·p>=" in view._active.value  # (named as the summary gives it)
    finally:
        view.close()


def test_active_at_t_is_what_the_log_says_the_controller_had_active(run_dir):
    """``active at t`` reads the log's ``active_rows``: the second move's target lies behind the
    wall, which holds the arm there (``planned_position``); the first move never touches it."""
    from reactive_lang.control.active import ACTIVE_FAMILIES

    view = open_replay(str(run_dir), port=free_port())
    try:
        a, names = view.data.a, view.scene.spec.joint_names
        walls = a["active_rows"][:, ACTIVE_FAMILIES.index("walls")]
        assert not np.any(walls[a["statement"] == 0]) and walls[-1] == 1
        view.show(0)
        assert view._qp_active.value == "none"
        view.show(view.data.rows - 1)
        assert view._qp_active.value == "\\y-wall>=-0.02 (tcp, elbow)"
        a["active_rows"][0] = 0
        a["active_rows"][0, ACTIVE_FAMILIES.index("joint")] = 0b100
        a["active_rows"][0, ACTIVE_FAMILIES.index("task_velocity")] = 0b100
        view.show(0)
        assert view._qp_active.value == f"{names[2]} bound, TCP speed z"
    finally:
        view.close()


def test_near_at_t_is_derived_from_the_log(run_dir):
    view = open_replay(str(run_dir), port=free_port())
    try:
        a, lim, names = view.data.a, view.scene.spec.limits, view.scene.spec.joint_names
        view.show(0)
        assert view._near.value == "none"  # the start: at rest, far from the limits
        a["q"][0, 2] = lim.q_max[2] - 0.01
        a["qd"][0, 1] = 0.95 * lim.qd_max[1]
        a["visibility_active"][0] = True
        a["image_margin_true_px"][0] = 3.0
        view.show(0)
        assert view._near.value == (f"\\visibility active, image margin 3.0 px, {names[2]} 0.6° from its limit, "
                                    f"{names[1]} speed 95% of its limit")
    finally:
        view.close()


def test_view_usage_errors(run_dir, tmp_path, capsys):
    assert main(["view", str(tmp_path / "none")]) == 2
    assert "no run log there" in capsys.readouterr().err
    (tmp_path / "log.npz").write_bytes(b"not a log")
    assert main(["view", str(tmp_path)]) == 2
    assert "not a run log" in capsys.readouterr().err
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        assert main(["view", str(run_dir), "--port", str(port)]) == 2
        err = capsys.readouterr().err
        assert f"127.0.0.1:{port}" in err and "try another port, e.g. --port " in err


def test_view_without_the_extra_says_how_to_install_it(run_dir, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "viser", None)  # import viser raises ImportError
    assert main(["view", str(run_dir)]) == 2
    assert 'pip install -e ".[view]"' in capsys.readouterr().err


def test_ctrl_c_ends_the_server_with_130(run_dir):
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "reactive_lang.cli.main", "view", str(run_dir), "--port", str(port)],
                            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        _wait_line(proc.stderr, "serving http://127.0.0.1:", 120)
        proc.send_signal(2)
        assert proc.wait(60) == 130
    finally:
        proc.kill()


def _wait_line(stream, text: str, timeout_s: float) -> str:
    end = time.monotonic() + timeout_s
    seen = []
    while time.monotonic() < end:
        ready, _, _ = select.select([stream], [], [], 0.5)
        if ready:
            line = stream.readline()
            seen.append(line)
            if text in line:
                return line
            if not line:
                break
    raise AssertionError(f"never printed {text!r}; printed: {''.join(seen)[-2000:]}")


def test_live_page_follows_a_repl_session(browser):
    """``rlang repl --serve``: a statement piped into the REPL moves the arm on the served page."""
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "reactive_lang.cli.main", "repl", "--no-camera", "--fast",
                             "--serve", str(port)], cwd=ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, bufsize=1)
    try:
        _wait_line(proc.stderr, f"serving http://127.0.0.1:{port}/", 180)
        page = _open(browser, f"http://127.0.0.1:{port}/")
        before_text = _field(page, "now")
        before = _shot(page)
        proc.stdin.write("MoveTo here + (0, 0.15, -0.1);\n")
        proc.stdin.flush()
        line = _wait_line(proc.stdout, "MoveTo: ", 180)
        duration = float(line.split("completed in ")[1].split()[0])
        # the page ends showing the statement's end (the live redraws come at most 10 a second,
        # and the last one is made when the statement ends), not a frame before it
        after_text = _wait_field(page, "now", lambda v: v.startswith("t = ") and float(v.split()[2]) >= duration - 0.01)
        assert after_text != before_text
        share = _changed(before, _shot(page)).mean()
        assert share > 0.005, f"the live page changed by {share:.2%} only after the move"
        proc.stdin.write(":quit\n")
        proc.stdin.flush()
        assert proc.wait(60) == 0
    finally:
        proc.kill()


def test_a_host_other_than_this_machine_warns(run_dir, monkeypatch, capsys):
    """``rlang view --host``: 127.0.0.1 (the default) serves quietly; another address binds there
    and warns that anyone who can reach the machine sees the run."""
    from reactive_lang.web import server

    bound = []
    monkeypatch.setattr(server.ViewServer, "serve_forever", lambda self: (bound.append(self.host), self.close()))
    for host, warned in (("127.0.0.1", False), ("0.0.0.0", True)):
        assert main(["view", str(run_dir), "--host", host, "--port", str(free_port())]) == 0
        err = capsys.readouterr().err
        assert f"serving http://{host}:" in err and bound[-1] == host
        assert ("warning: serving on 0.0.0.0:" in err and "no authentication" in err) == warned, err


class _Lines:
    """A child's stream read line by line on a thread (so a full pipe never blocks the child)."""

    def __init__(self, stream):
        import threading

        self.lines: list[str] = []
        self._thread = threading.Thread(target=lambda: self.lines.extend(iter(stream.readline, "")), daemon=True)
        self._thread.start()

    def wait_for(self, text: str, timeout_s: float) -> None:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if any(text in line for line in self.lines):
                return
            time.sleep(0.2)
        raise AssertionError(f"never printed {text!r}; printed: {''.join(self.lines)[-2000:]}")

    def has(self, text: str) -> bool:
        return any(text in line for line in list(self.lines))


#: A run to watch live, back and forth along y, far longer than the test needs (some 12 minutes at
#: --realtime): the test ends it with Ctrl-C once the page has followed it, so a slow page load on a
#: busy machine cannot outlast it.
LIVE_PROGRAM = "repeat 400 { MoveTo pose(0.45, 0.15, 0.30) with \\speed<=0.5; MoveTo pose(0.45, -0.15, 0.30) with \\speed<=0.5; }\n"


def test_the_live_page_of_run_serve_follows_the_run(browser, tmp_path):
    """``rlang run PROGRAM --serve PORT --realtime``: while the run goes on, the served page's time advances
    and the arm's pixels change; Ctrl-C brakes the run and ends the command (130), its files written."""
    program = tmp_path / "live.rl"
    program.write_text(LIVE_PROGRAM)
    scenario = tmp_path / "long.toml"  # the default world stops a run after 60 s of simulated time
    scenario.write_text("[sim]\nmax_time_s = 1800\n")
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "reactive_lang.cli.main", "run", str(program), "--no-camera",
                             "--scenario", str(scenario), "--quiet", "--realtime", "--log", str(tmp_path / "log.npz"), "--summary", str(tmp_path / "s.json"),
                             "--serve", str(port)], cwd=ROOT, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, bufsize=1)
    err = _Lines(proc.stderr)
    try:
        err.wait_for(f"serving http://127.0.0.1:{port}/", 180)
        page = _open(browser, f"http://127.0.0.1:{port}/")
        first_text = _wait_field(page, "now", lambda v: v.startswith("t = "))
        first = _shot(page)
        # the arm goes back and forth (about 2 s a period), so two frames a half-period apart can show
        # it at mirrored places, near the middle even the same: later frames, every half second of
        # the run, until one shows the arm moved (some 20 cm a second) or 3 s of the run have gone by
        t_first = float(first_text.split()[2])
        share, t_later = 0.0, t_first
        for offset in (1.0, 1.5, 2.0, 2.5, 3.0):
            later_text = _wait_field(page, "now", lambda v, o=offset: v.startswith("t = ")
                                     and float(v.split()[2]) >= t_first + o)
            t_later = float(later_text.split()[2])
            share = max(share, _changed(first, _shot(page)).mean())
            if share > 0.005:
                break
        assert not err.has("the run has ended"), "the run ended before the page could follow it: make it longer"
        assert t_later > t_first, f"the live page's time went from {t_first} s to {t_later} s"
        assert share > 0.005, f"the live page changed by {share:.2%} at most in {t_later - t_first:.1f} s while the arm moved"
        proc.send_signal(2)  # Ctrl-C during the run: the arm brakes, the files are written, exit 130
        assert proc.wait(120) == 130
        err.wait_for("interrupted: arm brought to rest", 10)
        assert (tmp_path / "log.npz").is_file() and (tmp_path / "s.json").is_file()
        page.close()
    finally:
        proc.kill()


def test_objects_are_drawn_by_shape_and_colour_and_obstacles_where_they_stand():
    """The page draws a scene's objects as what they are (a blue box, not a stand-in sphere) at
    the log's true pose, each row, and its obstacles where the scenario puts them; a scene without
    a ball shows none (its ``ball_pos`` is NaN)."""
    import reactive_lang as rl
    from reactive_lang.robot.spec import default_spec
    from reactive_lang.web.run_data import RunData
    from reactive_lang.web.scene import RobotScene
    from reactive_lang.web.server import ViewServer

    sc = rl.parse_scenario('[[object]]\nname = "blue_box"\nshape = "box"\nsize = [0.03, 0.02, 0.01]\n'
                           'pos = [0.45, -0.1, 0.01]\ncolor = "blue"\n'
                           '[[obstacle]]\nname = "post"\nshape = "capsule"\nsize = [0.03, 0.2]\npos = [0.5, 0.1, 0.2]\n')
    spec = default_spec()
    k = 3
    quat = np.array([[np.cos(0.2), 0.0, 0.0, np.sin(0.2)]] * k)[:, None]  # 0.4 rad about z
    pos = np.array([[0.45, -0.1, 0.01], [0.45, -0.1, 0.05], [0.40, -0.1, 0.09]])[:, None]
    p = np.tile([0.3, 0.0, 0.5], (k, 1))
    data = RunData({"t": np.arange(k) * 0.004, "q": np.tile(spec.home, (k, 1)), "tcp_pos": p, "elbow_pos": p,
                    "tcp_ref": p, "statement": np.zeros(k, int), "status": np.zeros(k, int),
                    "ball_pos": np.full((k, 3), np.nan), "object_names": np.array(["blue_box"]),
                    "object_pos": pos, "object_quat": quat})
    view = ViewServer(RobotScene(spec), data, port=free_port(), scenario=sc)
    try:
        (index, box), = view._objects
        mesh = view._meshes["/objects/blue_box"]
        assert index == 0 and np.allclose(mesh.extents, [0.06, 0.04, 0.02])
        assert np.allclose(mesh.visual.vertex_colors[0, :3], np.round(np.array([0.1, 0.3, 1.0]) * 255))  # its blue
        for row in (0, 2):
            view.show(row)
            assert np.allclose(box.position, pos[row, 0]) and np.allclose(box.wxyz, quat[row, 0])
        assert not view._ball.visible
        (post,) = view._obstacles
        assert np.allclose(post.position, [0.5, 0.1, 0.2])
        extent = view._meshes["/obstacles/post"].extents
        assert np.allclose(extent, [0.06, 0.06, 0.46], atol=2e-3)  # 2 x half-length + 2 radii tall
    finally:
        view.close()


def test_the_fingers_are_drawn_at_the_logged_opening():
    """The replay poses the gripper's fingers from the log's ``gripper_width`` (the finger joints'
    sum): opened from 2 cm to 8 cm, each finger body moves 3 cm sideways, the hand not at all."""
    from reactive_lang.robot.spec import default_spec
    from reactive_lang.web.scene import RobotScene

    spec = default_spec()
    scene = RobotScene(spec)
    names = [b.name for b in scene.bodies]
    fingers = [i for i, n in enumerate(names) if n.startswith("finger")]
    assert len(fingers) == 2, names
    closed, _ = scene.poses(spec.home, 0.02)
    opened, _ = scene.poses(spec.home, 0.08)
    moved = np.linalg.norm(opened - closed, axis=1)
    assert np.allclose(moved[fingers], 0.03, atol=1e-6)
    assert np.allclose(np.delete(moved, fingers), 0.0, atol=1e-9)
