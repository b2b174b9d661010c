"""Pick one of several objects and stack it on another (issue 25): ``programs/stack.rl`` in
``programs/scenarios/stack.toml``, camera on.  The green box is grasped, lifted, carried over the
blue box and let go on its top; the blue box and the red ball are left where they lie.  Checked
from the log's true positions (``object_pos``); the camera's estimates (``object_pos_est``) are
checked against them while the box is carried and after it is let go.

One run (5.4 s simulated), shared with tests/test_golden.py's summary of the program.
"""

from pathlib import Path

import numpy as np
import pytest

from conftest import shared_run
from reactive_lang.sim.scenario import load_scenario, table_height

ROOT = Path(__file__).resolve().parents[1]
PROGRAM = ROOT / "programs" / "stack.rl"
SCENE = ROOT / "programs" / "scenarios" / "stack.toml"
GREEN, BLUE, BALL = 0, 1, 2  # their places in the scene's object_names
GRASP, LIFT, CARRY, LOWER, RELEASE = range(5)  # the program's statements


@pytest.fixture(scope="module")
def stack():
    session, result = shared_run(PROGRAM.read_text(), PROGRAM.name, SCENE)
    return session.summary(result), session.arrays(), load_scenario(SCENE)


def test_the_green_box_is_lifted_and_ends_resting_on_the_blue_box(stack):
    summary, log, scene = stack
    assert summary["status"] == "completed", summary["reason"]
    assert list(log["object_names"]) == ["green_box", "blue_box", "red_ball"]
    green, blue = log["object_pos"][:, GREEN], log["object_pos"][:, BLUE]
    green_size, blue_size = scene.objects[GREEN].size, scene.objects[BLUE].size
    assert green[:, 2].max() - green[0, 2] > 0.10  # really lifted (its bottom ~6 cm above the blue box's top)
    # on the blue box: centred on it within 5 mm (the blue box located by the camera with the
    # green one in the fingers in front of it), at its top face plus half its own height
    assert np.linalg.norm(green[-1, :2] - blue[-1, :2]) < 5e-3
    assert abs(green[-1, 2] - (blue[-1, 2] + blue_size[2] + green_size[2])) < 2e-3
    last = log["t"] > log["t"][-1] - 0.2
    assert np.ptp(green[last], axis=0).max() < 1e-3  # at rest
    assert log["gripper_width"][-1] > 2 * green_size[1] + 0.01  # let go, the hand above it
    assert log["tcp_pos"][-1, 2] > green[-1, 2] + green_size[2] + 0.02


def test_the_other_objects_are_untouched(stack):
    """The blue box (the green one placed on its top) and the red ball never move by 1 mm, and
    they rest on the table."""
    _, log, scene = stack
    for k in (BLUE, BALL):
        pos = log["object_pos"][:, k]
        assert np.linalg.norm(pos - pos[0], axis=1).max() < 1e-3, scene.objects[k].name
        assert abs(pos[-1, 2] - table_height() - scene.objects[k].size[-1 if k == BLUE else 0]) < 1e-3


def test_a_carried_box_is_located_where_it_is_and_where_it_was_let_go(stack):
    """While held (lifted 15 cm, carried, lowered) the green box's estimate is where the hand
    carries it, not where it lay on the table; let go on the blue box, the camera lays its top face
    back on the height it was released at, not the table's."""
    _, log, _ = stack
    est, true, k = log["object_pos_est"][:, GREEN], log["object_pos"][:, GREEN], log["statement"]
    held = (k >= LIFT) & (k <= LOWER)
    lifted = held & (true[:, 2] > true[0, 2] + 0.03)
    assert lifted.sum() > 100
    assert np.linalg.norm(est[lifted] - true[lifted], axis=1).max() < 5e-3
    after = k == RELEASE
    assert np.linalg.norm(est[after] - true[after], axis=1).max() < 5e-3
    # the last estimate is a fresh detection after the release (it differs from the carried one)
    assert np.linalg.norm(est[-1] - est[np.flatnonzero(held)[-1]]) > 2e-4


def test_the_scene_figure_draws_each_object_s_path_from_the_log(stack, tmp_path):
    """``runtime/plots.scene_figure``: from above and from the side, each object's line is its
    logged true path; the side view has the table; ``scene.png`` is written."""
    from reactive_lang.runtime.plots import _plt, scene_figure

    _, log, scene = stack
    plt = _plt()
    fig = scene_figure(plt, log, scene)
    for ax, (i, j) in zip(fig.axes, ((0, 1), (0, 2))):
        lines = {line.get_label(): line for line in ax.get_lines()}
        for k, name in enumerate(log["object_names"]):
            np.testing.assert_array_equal(lines[name].get_xdata(), log["object_pos"][:, k, i])
            np.testing.assert_array_equal(lines[name].get_ydata(), log["object_pos"][:, k, j])
        assert len(ax.patches) == 2 * len(scene.objects)  # each outline where it started and ended
    assert lines["table"].get_ydata()[0] == table_height()
    fig.savefig(tmp_path / "scene.png", dpi=40)
    plt.close(fig)
    assert (tmp_path / "scene.png").stat().st_size > 5_000


def _yaw(quat: np.ndarray) -> np.ndarray:
    """Yaw about world z [rad] of (w, x, y, z) quaternions (..., 4)."""
    w, x, y, z = np.moveaxis(quat, -1, 0)
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def test_the_grasp_turns_the_hand_to_the_box_s_yaw(stack):
    """The green box lies turned by 0.5 rad: the hand turns to the camera's estimate of it, the
    fingers close across its 40 mm side and leave its yaw as it was (fingers closing at the start
    orientation squared it to yaw 0, across its 50 mm side); held, it turns with the hand."""
    _, log, scene = stack
    box, hand, k = _yaw(log["object_quat"][:, GREEN]), _yaw(log["tcp_quat"]), log["statement"]
    held = np.flatnonzero((k >= LIFT) & (k <= LOWER))
    assert scene.objects[GREEN].yaw == 0.5
    assert abs(box[held[0]] - 0.5) < np.radians(2)  # gripped as it lay
    assert abs(hand[held[0]] - hand[0] - 0.5) < np.radians(2)  # the hand turned to it
    in_hand = np.angle(np.exp(2j * (box[held] - hand[held]))) / 2  # a box is the same turned by π
    assert np.ptp(in_hand) < np.radians(2)
    assert abs(log["gripper_width"][held].mean() - 2 * scene.objects[GREEN].size[1]) < 2e-3
