"""The figures of a run (runtime/plots.py), drawn from a real session's log: what they show of
``\\visibility`` after its release near the object, each wall once, and the side view."""

import json

import numpy as np
import pytest

from reactive_lang.cli.repl import Repl
from reactive_lang.runtime.log import write_json
from reactive_lang.runtime.plots import _plt, image_figure, margins_figure, paths_figure, releases
from reactive_lang.runtime.recorder import RunResult, worst_image_margin
from reactive_lang.runtime.session import Session


def _labels(ax) -> list[str]:
    return [t.get_text() for t in ax.get_legend().get_texts()]


def _line(ax, label: str):
    return next(line for line in ax.get_lines() if line.get_label() == label)


@pytest.fixture(scope="module")
def grasp(tmp_path_factory):
    """A REPL session with the camera: an ``always`` z-wall, then ``:load`` of a program that
    grasps the ball with ``\\visibility`` (released near it), then one more input."""
    repl = Repl(Session())
    prog = tmp_path_factory.mktemp("grasp") / "grasp.rl"
    prog.write_text("MoveTo object with \\visibility;\n")
    assert repl.feed("always \\z-wall>=-0.05;") == ""
    assert "line 1 MoveTo: completed" in repl.feed(f":load {prog}")
    assert "line 1 Wait: completed" in repl.feed("Wait 20ms;")
    yield repl
    repl.session.close()


def test_release_walls_and_side_view_as_the_figures_draw_them(tmp_path, grasp):
    """Issue 23 (plots): after ``\\visibility`` lets go near the ball the image margin goes down
    to about -190 px by design, and the plots drew it as if held, with no mark of the release; the
    REPL's margins legend listed an ``always`` wall twice (once more for each ``:load``); the
    top-down view hid a climb.  From a REPL session with the camera: the held margin never
    goes negative, the release is marked where the log has it, each wall is listed once, and
    the side view (x-z) shows the z-wall."""
    repl, s = grasp, grasp.session
    a = s.log.arrays()
    active = a["visibility_active"]
    rel = releases(active)
    assert len(rel) == 1 and active[rel[0] - 1] == 1 and not active[rel[0]:].any()  # held, then let go
    assert a["image_margin_true_px"][rel[0]:].min() < -50  # beyond the border by design after it
    plt = _plt()

    fig = margins_figure(plt, a, s.walls_seen)
    ax1, ax2 = fig.axes
    labels = _labels(ax1)
    assert len(labels) == len(set(labels)) and labels.count("TCP to wall z >= -0.05") == 1, labels
    held = _line(ax2, "image margin (true, \\visibility held)").get_ydata()
    assert np.nanmin(held) >= 0 and np.isnan(held[rel[0]:]).all()
    assert np.nanmin(_line(ax2, "image margin, not held").get_ydata()) < -50
    assert _line(ax2, "\\visibility released").get_xdata()[0] == a["t"][rel[0]]
    plt.close(fig)

    fig = image_figure(plt, a, s.cam, s.scenario.ball_radius)
    marker = _line(fig.axes[0], "\\visibility released")
    np.testing.assert_array_equal(np.c_[marker.get_xdata(), marker.get_ydata()], a["features_true"][rel])
    plt.close(fig)

    fig = paths_figure(plt, a, s.walls_seen)
    top, side = fig.axes
    assert (top.get_ylabel(), side.get_ylabel()) == ("y [m]", "z [m]")
    np.testing.assert_array_equal(_line(side, "TCP").get_ydata(), a["tcp_pos"][:, 2])
    assert _line(side, "wall z >= -0.05 m").get_ydata()[0] == -0.05 and "wall z >= -0.05 m" not in _labels(top)
    plt.close(fig)
    assert "wrote" in repl.feed(f":plot {tmp_path / 'figs'}") and (tmp_path / "figs" / "margins.png").is_file()


def test_min_image_margin_is_finite_when_the_object_was_behind_the_camera(tmp_path, grasp):
    """Issue 23 item 18: the summary's ``min_image_margin_px`` was null (JSON for -inf) when the
    object had no projection (behind the camera: the log's margin is -inf) in a row
    ``\\visibility`` held.  It is the worst margin, at most -(width + height) px then."""
    s = grasp.session
    a = s.log.arrays()
    held = np.flatnonzero(a["visibility_active"] == 1)
    summary = s.summary(RunResult("completed", "", s.results))
    assert summary["min_image_margin_px"] == pytest.approx(a["image_margin_true_px"][held].min())
    assert summary["min_image_margin_px"] > 0
    a["image_margin_true_px"] = a["image_margin_true_px"].copy()
    a["image_margin_true_px"][held[len(held) // 2]] = -np.inf  # the recorder's value without a projection
    worst = worst_image_margin(a, s.cam)
    assert worst == -(s.cam.width + s.cam.height)
    write_json(tmp_path / "s.json", {"min_image_margin_px": worst})
    assert json.loads((tmp_path / "s.json").read_text())["min_image_margin_px"] == worst
