"""Where a campaign's trial puts the scene's ``[[object]]`` entries: each jittered in the
horizontal plane, clear of each other, the ball and the obstacles (``runtime/sweep.perturb``).

The objects' draws come from their own random stream, ``default_rng([seed, OBJECT_STREAM])``,
independent of the trial's main stream (the ball, the pushes, the camera, friction), so that a
scenario with only the ball, the paper's campaigns, draws exactly what it drew before objects
were jittered, and adding an object to a scene changes none of the other draws.

Rules (docs/reliability.md):

- each object moves by an offset uniform in ±``POSITION_JITTER_M`` along world x and y, the same
  range as the ball's; its height and yaw are kept, so an object resting on the table still rests
  on it and none is put into the table;
- objects within ``OBJECT_GAP_M`` of each other in the base scenario (a stack, two touching boxes)
  form a group and move as one, by one offset; a group within the gap of the ball moves with the
  ball's offset, and one within the gap of an obstacle (resting on a platform, leaning on a post)
  is not moved;
- each other group's offset is drawn until its objects keep ``OBJECT_GAP_M`` from every object
  already placed, the ball where it was jittered to, the obstacles and the groups still to place
  (at their base positions), at most ``MAX_DRAWS`` times; after that the group stays where the
  scenario put it (the base is valid: the gaps there are the scenario author's).

Clearances are conservative: each object and obstacle is taken as the upright cylinder about it
(``_Extent``), so a box turned by its yaw is never found clear when it is not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from reactive_lang.robot.geometry import Obstacle
from reactive_lang.sim.scenario import Scenario, SceneObject

#: Half-range of the horizontal jitter of the ball and of each object, along x and y [m].
POSITION_JITTER_M = 0.02
#: The least gap a jittered object keeps from the other objects and the obstacles [m].
OBJECT_GAP_M = 0.005
#: The objects' random stream: ``default_rng([seed, OBJECT_STREAM])``.
OBJECT_STREAM = 1
#: Draws of one group's offset before it stays where the scenario put it.
MAX_DRAWS = 100


@dataclass(frozen=True)
class _Extent:
    """The upright cylinder about an object or obstacle: its centre [m] (3,), horizontal radius
    [m] and half-height [m]."""

    center: np.ndarray
    radius: float
    half_height: float

    def moved(self, offset: np.ndarray) -> "_Extent":
        return replace(self, center=self.center + np.append(offset, 0.0))

    def clear_of(self, other: "_Extent", gap: float) -> bool:
        """Whether the two cylinders are at least ``gap`` apart, horizontally or vertically."""
        d = other.center - self.center
        return (math.hypot(d[0], d[1]) >= self.radius + other.radius + gap
                or abs(d[2]) >= self.half_height + other.half_height + gap)


def _object_extent(o: SceneObject) -> _Extent:
    radius = float(math.hypot(o.size[0], o.size[1])) if o.shape == "box" else float(o.size[0])
    return _Extent(np.asarray(o.pos, float), radius, o.half_height)


def _obstacle_extent(o: Obstacle) -> _Extent:
    if o.shape == "box":
        radius, half = float(math.hypot(o.size[0], o.size[1])), float(o.size[2])
    else:  # a sphere, or a capsule with its axis vertical
        radius, half = float(o.size[0]), float(o.size[0] + (o.size[1] if o.shape == "capsule" else 0.0))
    return _Extent(np.asarray(o.pos, float), radius, half)


def _groups(extents: list[_Extent]) -> list[list[int]]:
    """The objects (indices into ``extents``) within ``OBJECT_GAP_M`` of each other, transitively,
    each group in index order, the groups in the order of their first object."""
    parent = list(range(len(extents)))

    def root(i: int) -> int:
        while parent[i] != i:
            i = parent[i]
        return i

    for i in range(len(extents)):
        for j in range(i + 1, len(extents)):
            if not extents[i].clear_of(extents[j], OBJECT_GAP_M):
                parent[root(j)] = root(i)
    groups: dict[int, list[int]] = {}
    for i in range(len(extents)):
        groups.setdefault(root(i), []).append(i)
    return list(groups.values())


def _near(objects: list[_Extent], members: list[int], extents: list[_Extent]) -> bool:
    """Whether any of the objects ``members`` is within ``OBJECT_GAP_M`` of any of ``extents``."""
    return any(not objects[i].clear_of(e, OBJECT_GAP_M) for i in members for e in extents)


def jitter_objects(base: Scenario, ball_pos: tuple[float, float, float], seed: int) -> tuple[SceneObject, ...]:
    """The base scenario's ``[[object]]`` entries moved for the trial ``seed`` (module docstring).

    Args:
        base: the scenario; its ball (when in the scene) is at ``base.ball_pos`` there.
        ball_pos: where the trial put the ball [m] (3,).
        seed: the trial's seed.

    Returns:
        The objects in the scenario's order, each at its trial position.
    """
    if not base.objects:
        return ()
    rng = np.random.default_rng([seed, OBJECT_STREAM])
    objects = [_object_extent(o) for o in base.objects]
    obstacles = [_obstacle_extent(o) for o in base.obstacles]
    ball = _Extent(np.asarray(base.ball_pos, float), base.ball_radius, base.ball_radius) if base.ball else None
    ball_offset = np.zeros(2) if ball is None else (np.asarray(ball_pos, float) - ball.center)[:2]
    fixed = obstacles + ([] if ball is None else [ball.moved(ball_offset)])
    groups = _groups(objects)
    offsets = [np.zeros(2) for _ in objects]
    for g, members in enumerate(groups):
        if _near(objects, members, obstacles):
            continue  # on or at an obstacle: stays
        if ball is not None and _near(objects, members, [ball]):
            for i in members:  # at the ball: moves with it
                offsets[i] = ball_offset
            continue
        others = fixed + [objects[i].moved(offsets[i]) for h in groups[:g] for i in h] \
            + [objects[i] for h in groups[g + 1:] for i in h]
        for _ in range(MAX_DRAWS):
            offset = rng.uniform(-POSITION_JITTER_M, POSITION_JITTER_M, 2)
            if all(objects[i].moved(offset).clear_of(o, OBJECT_GAP_M) for i in members for o in others):
                for i in members:
                    offsets[i] = offset
                break
    return tuple(replace(o, pos=tuple(float(x) for x in np.asarray(o.pos, float) + np.append(offsets[i], 0.0)))
                 for i, o in enumerate(base.objects))
