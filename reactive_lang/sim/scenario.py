"""Scenario files (TOML): the world a program runs in.

Every key is validated on load: an unknown key, a wrong type or an out-of-range value raises
``ScenarioError`` naming the file, the line, the key (and the index into a list or an array of
tables) and what is allowed.  Push ``site``/``body`` names are checked against the simulated scene
(``paths.SCENE_XML``); the start pose against the robot's joint limits with
``check_against_limits`` (the CLI calls it with ``RobotModel().limits``).  ``Scenario()`` is the
built-in default, so ``rlang run program.rl`` needs no file.

The ranges, and why each is bounded there (docs/reliability.md lists them too):

- ``[robot] q0``: 1 to 12 finite values, |q| <= 4 rad on load, then as many as the robot has joints,
  inside each joint's limits (none: the robot's home posture).
- ``[robot] name`` (a built-in robot, ``rlang robots``) or ``profile`` (a robot profile TOML, relative
  to the scenario file): the robot; ``--robot`` on the command line wins.
- ``[robot] friction_scale`` in [0, 10]: the plant's friction x this (the controller models 1x).
- ``[ball] pos`` within 3 m of the origin, ``radius`` in [5 mm, 0.5 m]: the scene's default object,
  welded in place and colliding with nothing (the object named ``ball``, alias ``object``);
  ``free`` (true/false, default false) makes it a free body that rests on the table, meets the
  fingers and can be grasped; ``mass`` in [1 g, 2 kg] (default 50 g).
- ``[[object]]`` (any number; ``SceneObject``): ``name`` (an identifier, unique, not ``object`` or
  ``here``), ``shape`` (``sphere``, ``box`` or ``cylinder``), ``size`` (radius | box half-sizes |
  [radius, half-height], each in [5 mm, 0.5 m]), ``pos`` within 3 m of the origin, ``color`` (one of
  ``COLORS``, a different one for each object: the camera tells them apart by it), ``mass`` in
  (0, 20] kg (default 0.1), ``yaw`` about world z in [-2π, 2π] rad (default 0), ``fixed`` (default
  false: the object is free, collides with the table, the arm and the other objects, and must not
  start below the table; true: welded where it is and colliding with nothing, like the ball).
  With ``[[object]]`` entries the ball is in the scene only when ``[ball]`` is given too.
- ``[camera] rate_hz`` in [1, 250] (at most one frame per control cycle), ``latency_s`` in [0, 1],
  ``pixel_noise_px`` in [0, 50].
- ``[sim] physics_dt`` in [0.1, 10] ms, ``control_dt`` in [1, 50] ms and a whole multiple of it,
  ``max_time_s`` in (0, 3600].
- ``[[push]] start`` >= 0, ``duration`` in (0, 3600] s, ``|force|`` <= 1000 N per component,
  ``|torque|`` <= 200 N·m per component, at ``site`` (a site of the scene) or ``body`` (a moving body
  of the scene).
- ``[[occlusion]] start`` >= 0, ``duration`` in (0, 3600] s.
- ``[[obstacle]] shape`` ``box`` | ``sphere`` | ``capsule``, ``size`` its half-sizes (3) | radius (1) |
  radius and half-length (2, the axis vertical), each in [1 mm, 2 m], ``pos`` within 3 m of the
  origin, an optional unique ``name`` (default ``obstacle_<i>``, i from 1).  Static, colliding with
  the arm (``sim/world.py``); every link keeps a clearance from each (``control/constraints/obstacle.py``).

Example::

    seed = 1
    [robot]
    q0 = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]   # rad (default: the robot's home)
    name = "panda"                                       # or profile = "my_arm.toml"
    axis_mode = "position"                               # or "torque"
    friction_scale = 1.0                                 # plant friction x this
    [ball]
    pos = [0.45, 0.05, 0.05]                             # m, world
    radius = 0.03                                        # m
    free = false                                         # true: a free body the gripper can pick
    mass = 0.05                                          # kg
    [[object]]
    name = "blue_box"
    shape = "box"                                        # sphere | box | cylinder
    size = [0.03, 0.02, 0.02]                            # m: radius | half-sizes | [radius, half-height]
    pos = [0.5, -0.1, 0.02]                              # m, world
    color = "blue"
    mass = 0.1                                           # kg
    yaw = 0.3                                            # rad, about world z
    [camera]
    rate_hz = 30.0
    latency_s = 0.033
    pixel_noise_px = 0.5
    extrapolation = "kinematic"                          # or "linear" (see vision/camera.py)
    [[push]]
    start = 1.0          # s
    duration = 2.0       # s
    force = [0, -25, 0]  # N, world frame
    torque = [0, 0, 0]   # N·m, optional
    site = "tcp"         # point of application: a site (default tcp) or `body = "link5"`
    [[obstacle]]
    name = "post"
    shape = "box"        # box | sphere | capsule
    size = [0.03, 0.03, 0.20]   # m: half-sizes | [radius] | [radius, half-length]
    pos = [0.45, 0.0, 0.20]     # m, world (the centre)
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable

import numpy as np

from reactive_lang.errors import ScenarioError as _ScenarioError
from reactive_lang.inputs import InputError, read_text
from reactive_lang.robot.geometry import OBSTACLE_SHAPES, Obstacle



class ScenarioError(_ScenarioError, ValueError):
    """A scenario file is unreadable or invalid; the message names file, key and what is allowed."""


#: Nesting deeper than this (arrays in arrays, inline tables) is refused before TOML parsing:
#: Python's tomllib is recursive and raised RecursionError on 3000 levels.
MAX_TOML_NESTING = 50


@dataclass(frozen=True)
class Push:
    """A scripted external wrench (a human pushing), world frame, over [start, start+duration)."""

    start: float
    duration: float
    force: tuple[float, float, float]
    torque: tuple[float, float, float] = (0.0, 0.0, 0.0)
    site: str | None = "tcp"
    body: str | None = None

    def active(self, t: float) -> bool:
        return self.start <= t < self.start + self.duration


@dataclass(frozen=True)
class Occlusion:
    """The ball hidden from the camera over [start, start+duration) [s]."""

    start: float
    duration: float


#: The colours an object may have: name -> RGB in [0, 1] (the camera's hue ranges are
#: ``vision.camera.HUE_RANGES``, one per name; ``orange`` is the ball's).
COLORS: dict[str, tuple[float, float, float]] = {
    "red": (1.0, 0.1, 0.1), "orange": (1.0, 0.45, 0.0), "yellow": (1.0, 0.95, 0.0),
    "green": (0.1, 1.0, 0.2), "cyan": (0.0, 0.85, 1.0), "blue": (0.1, 0.3, 1.0),
    "purple": (0.7, 0.1, 1.0),
}
SHAPES = ("sphere", "box", "cylinder")
#: How many ``size`` values each shape takes.
SHAPE_SIZES = {"sphere": 1, "box": 3, "cylinder": 2}
#: The name of the ``[ball]`` object and the alias of the scene's first object.
BALL, ALIAS = "ball", "object"
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


@dataclass(frozen=True)
class SceneObject:
    """One object of the scene (``[ball]`` or an ``[[object]]`` entry).

    Attributes:
        name: its name in programs and in the log's ``object_names``.
        shape: ``sphere``, ``box`` or ``cylinder`` (upright).
        size: radius | box half-sizes (x, y, z) | (radius, half-height) [m].
        pos: its centre's world position at the start [m] (3,).
        color: a name of ``COLORS``.
        mass: [kg] (a free object's).
        yaw: rotation about world z [rad].
        fixed: welded in place, colliding with nothing (the ball); else free (a free joint).
    """

    name: str
    shape: str = "sphere"
    size: tuple[float, ...] = (0.03,)
    pos: tuple[float, float, float] = (0.45, 0.05, 0.05)
    color: str = "orange"
    mass: float = 0.1
    yaw: float = 0.0
    fixed: bool = False

    @property
    def radius(self) -> float:
        """The radius of the smallest sphere about its centre that holds it [m] (what the
        visibility constraint keeps in the image)."""
        if self.shape == "sphere":
            return float(self.size[0])
        if self.shape == "box":
            return float(np.linalg.norm(self.size))
        return float(math.hypot(self.size[0], self.size[1]))

    @property
    def half_height(self) -> float:
        """Half its extent along world z [m]."""
        return float(self.size[0] if self.shape == "sphere" else self.size[2] if self.shape == "box" else self.size[1])


@dataclass(frozen=True)
class Scenario:
    """A validated scenario; all values in SI units."""

    q0: tuple[float, ...] | None = None
    axis_mode: str = "position"
    friction_scale: float = 1.0
    ball_pos: tuple[float, float, float] = (0.45, 0.05, 0.05)
    ball_radius: float = 0.03
    #: the ``[ball]`` is in the scene (with ``[[object]]`` entries only when ``[ball]`` is given)
    ball: bool = True
    #: the ``[[object]]`` entries, in file order
    objects: tuple[SceneObject, ...] = ()
    ball_free: bool = False
    ball_mass: float = 0.05
    camera_rate_hz: float = 30.0
    camera_latency_s: float = 0.033
    pixel_noise_px: float = 0.0
    extrapolation: str = "kinematic"
    pushes: tuple[Push, ...] = ()
    occlusions: tuple[Occlusion, ...] = ()
    physics_dt: float = 0.001
    control_dt: float = 0.004
    max_time_s: float = 60.0
    seed: int = 0
    source: str = "<built-in default>"
    robot: str | None = None
    obstacles: tuple[Obstacle, ...] = ()

    def with_(self, **changes: Any) -> "Scenario":
        """A copy with fields replaced (used by sweeps and tests)."""
        return replace(self, **changes)

    @property
    def scene_objects(self) -> tuple[SceneObject, ...]:
        """Every object of the scene, in the order of the log's ``object_names``: the ball (when in
        the scene) first, then the ``[[object]]`` entries."""
        ball = (SceneObject(BALL, "sphere", (self.ball_radius,), tuple(self.ball_pos), "orange",
                            mass=self.ball_mass, fixed=not self.ball_free),)
        return (ball if self.ball else ()) + tuple(self.objects)

    @property
    def object_names(self) -> tuple[str, ...]:
        return tuple(o.name for o in self.scene_objects)

    def scene_object(self, name: str) -> SceneObject:
        """The object called ``name``; ``object`` is the scene's first (the ball when there is
        one).  Raises KeyError for an unknown name."""
        objects = self.scene_objects
        if name == ALIAS and objects:
            return objects[0]
        for o in objects:
            if o.name == name:
                return o
        raise KeyError(name)

    def start_posture(self, home) -> np.ndarray:
        """The joint positions the arm starts at [rad] (n,): ``q0``, or the robot's ``home`` when
        the scenario gives none."""
        return np.array(self.q0 if self.q0 is not None else home, dtype=float)


# --------------------------------------------------------------------------- validation
def _number(lo: float | None = None, hi: float | None = None, *, open_lo: bool = False) -> Callable:
    def check(v: Any) -> tuple[bool, str]:
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        if ok and lo is not None:
            ok = v > lo if open_lo else v >= lo
        if ok and hi is not None:
            ok = v <= hi
        rng = f"{'(' if open_lo else '['}{lo if lo is not None else '-inf'}, {hi if hi is not None else 'inf'}]"
        return ok, f"a number in {rng}"

    return check


def _vector(n: int | tuple[int, int], lo: float | None = None, hi: float | None = None) -> Callable:
    """A list of ``n`` numbers (or between ``n[0]`` and ``n[1]`` of them) in [lo, hi]."""
    num = _number(lo, hi)
    least, most = (n, n) if isinstance(n, int) else n
    count = f"{least}" if least == most else f"{least} to {most}"

    def check(v: Any) -> tuple[bool, str]:
        allowed = f"a list of {count} numbers" + (f" in [{lo}, {hi}]" if lo is not None else "")
        if not (isinstance(v, list) and least <= len(v) <= most):
            return False, allowed
        bad = next((i for i, x in enumerate(v) if not num(x)[0]), None)
        return bad is None, allowed + ("" if bad is None else f" (element [{bad}] = {v[bad]!r} is not)")

    return check


def _choice(*options: str) -> Callable:
    return lambda v: (v in options, "one of " + ", ".join(repr(o) for o in options))


def _string(v: Any) -> tuple[bool, str]:
    return isinstance(v, str) and bool(v), "a non-empty string"


def _boolean(v: Any) -> tuple[bool, str]:
    return isinstance(v, bool), "true or false"


def _integer(v: Any) -> tuple[bool, str]:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 0, "a non-negative integer"


#: Largest physics step [s] and control period [s] accepted (see the module docstring).
PHYSICS_DT_MAX = 0.01
CONTROL_DT_MAX = 0.05
#: Largest push force per component [N] and torque per component [N·m].
PUSH_FORCE_MAX = 1000.0
PUSH_TORQUE_MAX = 200.0

_SCHEMA: dict[str, dict[str, Callable]] = {
    "": {"seed": _integer},
    "robot": {"q0": _vector((1, 12), -4.0, 4.0), "axis_mode": _choice("position", "torque"),
              "friction_scale": _number(0.0, 10.0), "name": _string, "profile": _string},
    "ball": {"pos": _vector(3, -3.0, 3.0), "radius": _number(0.005, 0.5), "free": _boolean,
             "mass": _number(0.001, 2.0)},
    "camera": {"rate_hz": _number(1.0, 250.0), "latency_s": _number(0.0, 1.0),
               "pixel_noise_px": _number(0.0, 50.0), "extrapolation": _choice("linear", "kinematic")},
    "sim": {"physics_dt": _number(1e-4, PHYSICS_DT_MAX), "control_dt": _number(1e-3, CONTROL_DT_MAX),
            "max_time_s": _number(0.0, 3600.0, open_lo=True)},
    "push": {"start": _number(0.0), "duration": _number(0.0, 3600.0, open_lo=True),
             "force": _vector(3, -PUSH_FORCE_MAX, PUSH_FORCE_MAX), "torque": _vector(3, -PUSH_TORQUE_MAX, PUSH_TORQUE_MAX),
             "site": _string, "body": _string},
    "occlusion": {"start": _number(0.0), "duration": _number(0.0, 3600.0, open_lo=True)},
    "object": {"name": _string, "shape": _choice(*SHAPES), "size": _vector((1, 3), 0.005, 0.5),
               "pos": _vector(3, -3.0, 3.0), "color": _choice(*COLORS), "mass": _number(0.0, 20.0, open_lo=True),
               "yaw": _number(-2 * math.pi, 2 * math.pi), "fixed": _boolean},
    "obstacle": {"name": _string, "shape": _choice(*OBSTACLE_SHAPES), "size": _vector((1, 3), 1e-3, 2.0),
                 "pos": _vector(3, -3.0, 3.0)},
}
_REQUIRED = {"push": ("start", "duration", "force"), "occlusion": ("start", "duration"),
             "object": ("name", "shape", "size", "pos", "color"), "obstacle": ("shape", "size", "pos")}
_ARRAYS = ("push", "occlusion", "object", "obstacle")


def _line_of(text: str | None, section: str, key: str | None, index: int = 0) -> int | None:
    """The 1-based line of ``key =`` in table ``[section]`` (the ``index``-th ``[[section]]``), or
    of the table's header when ``key`` is None; None when not found (a dotted or inline key).
    A line scan, not a TOML parser: good for messages, never for values."""
    if text is None:
        return None
    current, seen = "", -1
    for n, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if line.startswith("["):
            name = line.strip("[]").split("]")[0].strip()
            current = name
            if name == section:
                seen += 1
                if key is None and seen == index:
                    return n
            continue
        if key is not None and current == section and (section == "" or seen == index):
            k = line.split("=", 1)[0].strip().strip("'\"")
            if "=" in line and k == key:
                return n
    return None


def _where(path: str, text: str | None, section: str, key: str | None, index: int | None) -> str:
    """``file: line N: [section]`` (``[[section]] #i`` for arrays of tables) for messages."""
    line = _line_of(text, section, key, index or 0)
    loc = f"{path}: line {line}: " if line is not None else f"{path}: "
    if not section:
        return loc + "top level"
    return loc + (f"[[{section}]] #{index + 1}" if index is not None else f"[{section}]")


def _check_table(path: str, section: str, table: Any, text: str | None = None, index: int | None = None) -> dict:
    if not isinstance(table, dict):
        raise ScenarioError(f"{_where(path, text, section, None, index)} must be a table")
    schema = _SCHEMA[section]
    for key, value in table.items():
        if key not in schema:
            line = _line_of(text, section, key, index or 0)
            loc = f"{path}: line {line}: " if line is not None else f"{path}: "
            where = (f"[[{section}]] #{index + 1}" if index is not None else f"[{section}]") if section else "top level"
            raise ScenarioError(f"{loc}unknown key '{key}' in {where}; allowed: {', '.join(schema)}")
        ok, allowed = schema[key](value)
        if not ok:
            where = _where(path, text, section, key, index)
            raise ScenarioError(f"{where} '{key}' = {_short_repr(value)} is invalid; expected {allowed}")
    for key in _REQUIRED.get(section, ()):
        if key not in table:
            raise ScenarioError(f"{_where(path, text, section, None, index)} is missing required key '{key}'")
    return table


def _short_repr(value: Any, limit: int = 80) -> str:
    r = repr(value)
    return r if len(r) <= limit else r[: limit - 1] + "…"


def _nesting_depth(text: str) -> int:
    """Deepest nesting of ``[``/``{`` outside strings and comments (a linear scan; table headers
    count 1-2, arrays and inline tables 1 per level)."""
    depth = deepest = 0
    quote = None
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if quote:
            if c == "\\" and quote == '"':
                i += 2
                continue
            if c == quote:
                quote = None
        elif c in "\"'":
            quote = c
        elif c == "#":
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        elif c in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif c in "]}":
            depth = max(0, depth - 1)
        i += 1
    return deepest


@lru_cache(maxsize=1)
def scene_names() -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(sites, moving bodies) of the simulated scene (``paths.SCENE_XML``): where a push can act.

    A body welded to the world (the base ``link0``, the fixed ball) cannot be pushed: only bodies
    that a joint moves are listed.
    """
    from reactive_lang.mjgl import mujoco

    from reactive_lang.paths import SCENE_XML

    m = mujoco.MjModel.from_xml_path(str(SCENE_XML))
    sites = tuple(m.site(i).name for i in range(m.nsite) if m.site(i).name)
    bodies = tuple(m.body(i).name for i in range(1, m.nbody) if m.body(i).name and int(m.body_weldid[i]) != 0)
    return sites, bodies


@lru_cache(maxsize=1)
def table_height() -> float:
    """The height [m] (world z) of the table's surface: the ``floor`` plane of the simulated scene
    (``paths.SCENE_XML``; a profile's robot stands on the same one, ``scene_parts.xml``).  The
    robot's geoms collide with it; the compiler refuses a constant target below it.  Read with
    MuJoCo once, then from the disk cache (``robot/disk_cache.py``: compiling loads no MuJoCo)."""
    from reactive_lang.paths import SCENE_XML
    from reactive_lang.robot import disk_cache

    assets = sorted(SCENE_XML.parent.glob("*.xml"))  # the scene and every file it may include
    return disk_cache.load("table-height", (*assets, Path(__file__).resolve()), _read_table_height)


def _read_table_height() -> float:
    """``table_height`` read from the scene's MJCF."""
    from reactive_lang.mjgl import mujoco

    from reactive_lang.paths import SCENE_XML

    m = mujoco.MjModel.from_xml_path(str(SCENE_XML))
    floor = m.geom("floor")
    if int(floor.type[0]) != mujoco.mjtGeom.mjGEOM_PLANE or not np.allclose(floor.quat, (1, 0, 0, 0)):
        raise ValueError(f"{SCENE_XML}: the floor must be a level plane")
    return float(floor.pos[2])


def obstacle_entry(scenario: "Scenario", name: str) -> str:
    """``file: line N: [[obstacle]] #i`` of the obstacle ``name``, for messages."""
    index = [o.name for o in scenario.obstacles].index(name)
    return _where(scenario.source, _source_text(scenario.source), "obstacle", None, index)


def check_against_limits(scenario: "Scenario", q_min, q_max, joint_names=None) -> None:
    """Refuse a start pose outside the robot's joint limits.

    The plant would start where the controller's invariant sets do not hold: with ``q0[0] = 3.9``
    (limit 2.8973 rad) joint 1 was driven back at 18.5 rad/s, 8.5x its speed limit.

    Args:
        scenario: the validated scenario.
        q_min, q_max: the robot's position limits [rad], shape (n,).
        joint_names: names for the message (default joint1..jointn).

    Raises:
        ScenarioError: naming the file, the line, ``[robot] q0[i]``, the value and the allowed range.
    """
    q0 = scenario.q0
    if q0 is None:  # the robot's home posture
        return
    if len(q0) != len(q_min):
        raise ScenarioError(f"{scenario.source}: [robot] 'q0' has {len(q0)} values; the robot has "
                            f"{len(q_min)} joints")
    for i, (q, lo, hi) in enumerate(zip(q0, q_min, q_max)):
        if not (float(lo) <= q <= float(hi)):
            name = joint_names[i] if joint_names is not None else f"joint{i + 1}"
            text = _source_text(scenario.source)
            where = _where(scenario.source, text, "robot", "q0", None)
            raise ScenarioError(f"{where} 'q0'[{i}] = {q:g} rad is outside {name}'s limits "
                                f"[{float(lo):g}, {float(hi):g}] rad")


def _source_text(source: str) -> str | None:
    """The scenario's text again (only for a line number in a message); None when unreadable."""
    try:
        return read_text(source, "scenario")
    except InputError:
        return None


def parse_scenario(text: str, source: str = "<string>") -> Scenario:
    """Parse and validate scenario TOML text (a leading byte-order mark is dropped).

    Raises:
        ScenarioError: naming the file, the line, the key and what is allowed.
        TypeError: ``text`` or ``source`` is not a str (for a file, `load_scenario` takes its path).
    """
    if not isinstance(text, str):
        raise TypeError(f"parse_scenario() takes the scenario's TOML text (str), not {type(text).__name__}; "
                        "for a file, load_scenario() takes its path")
    if not isinstance(source, str):
        raise TypeError(f"parse_scenario()'s source must be the name its errors give (str), not "
                        f"{type(source).__name__}")
    text = text[1:] if text.startswith("\ufeff") else text
    depth = _nesting_depth(text)
    if depth > MAX_TOML_NESTING:
        raise ScenarioError(f"{source}: arrays or tables nested {depth} deep; at most {MAX_TOML_NESTING}")
    import tomllib  # here: the built-in default world (a compile's) reads no TOML

    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML: {exc}") from None
    except RecursionError:  # pragma: no cover - the nesting bound above comes first
        raise ScenarioError(f"{source}: arrays or tables nested too deep") from None
    top = {k: v for k, v in data.items() if not isinstance(v, (dict, list)) or k == "seed"}
    sections = {k: v for k, v in data.items() if k not in top}
    _check_table(source, "", top, text)
    kw: dict[str, Any] = {"source": source}
    if "seed" in top:
        kw["seed"] = top["seed"]
    for name, value in sections.items():
        if name not in _SCHEMA or name == "":
            allowed = ", ".join(["seed"] + [s for s in _SCHEMA if s])
            raise ScenarioError(f"{source}: unknown section '{name}'; allowed: {allowed}")
        if name in _ARRAYS:
            if not isinstance(value, list):
                raise ScenarioError(f"{source}: '{name}' must be an array of tables ([[{name}]])")
            for i, item in enumerate(value):
                _check_table(source, name, item, text, i)
        else:
            _check_table(source, name, value, text)
    robot, ball = sections.get("robot", {}), sections.get("ball", {})
    cam, sim = sections.get("camera", {}), sections.get("sim", {})
    if "q0" in robot:
        kw["q0"] = tuple(float(x) for x in robot["q0"])
    if "name" in robot and "profile" in robot:
        raise ScenarioError(f"{_where(source, text, 'robot', 'profile', None)} takes 'name' or 'profile', "
                            "not both")
    if "name" in robot:
        kw["robot"] = robot["name"]
    if "profile" in robot:  # relative to the scenario file
        base = Path(source).parent if not source.startswith("<") else Path.cwd()
        kw["robot"] = str((base / robot["profile"]).resolve())
    if "axis_mode" in robot:
        kw["axis_mode"] = robot["axis_mode"]
    if "friction_scale" in robot:
        kw["friction_scale"] = float(robot["friction_scale"])
    if "pos" in ball:
        kw["ball_pos"] = tuple(float(x) for x in ball["pos"])
    if "radius" in ball:
        kw["ball_radius"] = float(ball["radius"])
    if "free" in ball:
        kw["ball_free"] = ball["free"]
    if "mass" in ball:
        kw["ball_mass"] = float(ball["mass"])
    for key, attr in (("rate_hz", "camera_rate_hz"), ("latency_s", "camera_latency_s"),
                      ("pixel_noise_px", "pixel_noise_px")):
        if key in cam:
            kw[attr] = float(cam[key])
    if "extrapolation" in cam:
        kw["extrapolation"] = cam["extrapolation"]
    for key in ("physics_dt", "control_dt", "max_time_s"):
        if key in sim:
            kw[key] = float(sim[key])
    pushes = []
    # push targets are checked here against the default arm's scene; another robot's plant checks
    # them when it is built (World)
    default_arm = "robot" not in kw
    sites, bodies = scene_names() if sections.get("push") and default_arm else ((), ())
    for i, p in enumerate(sections.get("push", [])):
        if "site" in p and "body" in p:
            raise ScenarioError(f"{_where(source, text, 'push', 'body', i)} takes 'site' or 'body', not both")
        for key, names in (("site", sites), ("body", bodies)):
            if default_arm and key in p and p[key] not in names:
                raise ScenarioError(f"{_where(source, text, 'push', key, i)} '{key}' = {_short_repr(p[key])} is not "
                                    f"a {key} of the scene; allowed: {', '.join(names)}")
        pushes.append(Push(start=float(p["start"]), duration=float(p["duration"]),
                           force=tuple(float(x) for x in p["force"]),
                           torque=tuple(float(x) for x in p.get("torque", (0.0, 0.0, 0.0))),
                           site=p.get("site", None if "body" in p else "tcp"), body=p.get("body")))
    kw["pushes"] = tuple(pushes)
    kw["occlusions"] = tuple(Occlusion(float(o["start"]), float(o["duration"]))
                             for o in sections.get("occlusion", []))
    if "object" in sections:
        kw["ball"] = "ball" in sections
        kw["objects"] = _objects(source, text, sections["object"], kw["ball"])
    kw["obstacles"] = _obstacles(source, text, sections.get("obstacle", []))
    scenario = Scenario(**kw)
    ratio = scenario.control_dt / scenario.physics_dt
    if abs(ratio - round(ratio)) > 1e-9:
        raise ScenarioError(f"{source}: [sim] control_dt must be a whole multiple of physics_dt "
                            f"(got {scenario.control_dt} / {scenario.physics_dt})")
    return scenario


def _keywords() -> frozenset[str]:
    """The language's keywords (``MoveTo``, ``frame`` ...), which no object may be named."""
    from reactive_lang.lang.parser import KEYWORDS  # (the grammar's spellings)

    return frozenset(KEYWORDS)


def _objects(source: str, text: str, entries: list[dict], ball: bool) -> tuple[SceneObject, ...]:
    """The validated ``[[object]]`` entries (each table's keys and ranges already checked)."""
    reserved = (ALIAS, "here")  # the alias, and the target the TCP is at
    seen = {BALL: "[ball]"} if ball else {}
    colors = {"orange": BALL} if ball else {}
    floor = table_height()
    out = []
    for i, e in enumerate(entries):
        def where(key: str | None) -> str:
            return _where(source, text, "object", key, i)
        name = e["name"]
        if not _IDENT.match(name) or name in reserved:
            raise ScenarioError(f"{where('name')} 'name' = {_short_repr(name)} is invalid; expected an identifier "
                                f"(letters, digits, _) other than {' and '.join(reserved)}")
        if name in _keywords():
            raise ScenarioError(f"{where('name')} 'name' = {name!r} is a keyword of the language: a program could "
                                "not name the object; choose another name")
        if name in seen:
            raise ScenarioError(f"{where('name')} 'name' = {name!r} is taken (by {seen[name]}); each object needs "
                                "its own name")
        seen[name] = f"[[object]] #{i + 1}"
        count = SHAPE_SIZES[e["shape"]]
        if len(e["size"]) != count:
            raise ScenarioError(f"{where('size')} 'size' = {_short_repr(e['size'])} is invalid; a {e['shape']} "
                                f"takes {count} value{'s' * (count > 1)} "
                                f"({ {'sphere': 'radius', 'box': 'half-sizes x, y, z', 'cylinder': 'radius, half-height'}[e['shape']] } [m])")
        if e["color"] in colors:
            raise ScenarioError(f"{where('color')} 'color' = {e['color']!r} is taken by '{colors[e['color']]}'; the "
                                f"camera tells objects apart by colour: choose another of {', '.join(COLORS)}")
        colors[e["color"]] = name
        obj = SceneObject(name, e["shape"], tuple(float(x) for x in e["size"]), tuple(float(x) for x in e["pos"]),
                          e["color"], float(e.get("mass", 0.1)), float(e.get("yaw", 0.0)), bool(e.get("fixed", False)))
        bottom = obj.pos[2] - obj.half_height
        if not obj.fixed and bottom < floor - 1e-3:
            raise ScenarioError(f"{where('pos')} 'pos' puts the free object '{name}' {1e3 * (floor - bottom):.0f} mm "
                                f"into the table (its bottom at z = {bottom:g} m, the table at {floor:g} m); "
                                f"raise it to z >= {floor + obj.half_height:g} m or make it fixed = true")
        out.append(obj)
    return tuple(out)


def _obstacles(source: str, text: str, items: list[dict]) -> tuple[Obstacle, ...]:
    """The ``[[obstacle]]`` entries (each table already checked against the schema): as many
    ``size`` values as the shape takes, unique names.

    Raises:
        ScenarioError: located at the entry's key.
    """
    out: list[Obstacle] = []
    for i, o in enumerate(items):
        shape, size = o["shape"], o["size"]
        want = OBSTACLE_SHAPES[shape]
        if len(size) != want:
            what = {"sphere": "[radius]", "box": "the half-sizes [x, y, z]", "capsule": "[radius, half-length]"}[shape]
            raise ScenarioError(f"{_where(source, text, 'obstacle', 'size', i)} 'size' = {_short_repr(size)} is "
                                f"invalid for a {shape}; expected {want} number{'s' if want > 1 else ''}: {what} in m")
        name = o.get("name", f"obstacle_{i + 1}")
        if name == "table" or any(prev.name == name for prev in out):
            why = "the table's name" if name == "table" else "already an obstacle's name"
            raise ScenarioError(f"{_where(source, text, 'obstacle', 'name', i)} 'name' = {name!r} is {why}; "
                                "each obstacle needs its own")
        out.append(Obstacle(name, shape, tuple(float(x) for x in size), tuple(float(x) for x in o["pos"])))
    return tuple(out)


def load_scenario(path: str | Path | None) -> Scenario:
    """Load a scenario file (`reactive_lang.inputs.read_text`: a regular file, at most
    ``MAX_INPUT_BYTES``, UTF-8 with a byte-order mark allowed), or the built-in default when
    ``path`` is None.  Raises ScenarioError (unreadable, not a regular file, too large, not UTF-8:
    located at the bad byte)."""
    if path is None:
        return Scenario()
    try:
        text = read_text(path, "scenario")
    except InputError as exc:  # a scenario's location reads "file: line L, column C:"
        where = f"{exc.path}: line {exc.line}, column {exc.col}" if exc.line is not None else exc.path
        hint = f" ({exc.hint})" if exc.hint else ""
        raise ScenarioError(f"{where}: cannot read scenario: {exc.reason}{hint}") from None
    return parse_scenario(text, str(path))
