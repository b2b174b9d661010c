"""Scenario files (TOML): the world a program runs in.

Every key is validated on load: an unknown key, a wrong type or an out-of-range value raises
``ScenarioError`` naming the file, the key and what is allowed.  ``Scenario()`` is the built-in
default, so ``rlang run program.rl`` needs no file.

Example::

    seed = 1
    [robot]
    q0 = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]   # rad
    axis_mode = "position"                               # or "torque"
    friction_scale = 1.0                                 # plant friction x this
    [ball]
    pos = [0.45, 0.05, 0.05]                             # m, world
    radius = 0.03                                        # m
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
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Callable

from reactive_lang.errors import ScenarioError as _ScenarioError

HOME_Q = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)


class ScenarioError(_ScenarioError, ValueError):
    """A scenario file is unreadable or invalid; the message names file, key and what is allowed."""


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


@dataclass(frozen=True)
class Scenario:
    """A validated scenario; all values in SI units."""

    q0: tuple[float, ...] = HOME_Q
    axis_mode: str = "position"
    friction_scale: float = 1.0
    ball_pos: tuple[float, float, float] = (0.45, 0.05, 0.05)
    ball_radius: float = 0.03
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

    def with_(self, **changes: Any) -> "Scenario":
        """A copy with fields replaced (used by sweeps and tests)."""
        return replace(self, **changes)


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


def _vector(n: int, lo: float | None = None, hi: float | None = None) -> Callable:
    num = _number(lo, hi)

    def check(v: Any) -> tuple[bool, str]:
        ok = isinstance(v, list) and len(v) == n and all(num(x)[0] for x in v)
        return ok, f"a list of {n} numbers" + (f" in [{lo}, {hi}]" if lo is not None else "")

    return check


def _choice(*options: str) -> Callable:
    return lambda v: (v in options, "one of " + ", ".join(repr(o) for o in options))


def _string(v: Any) -> tuple[bool, str]:
    return isinstance(v, str) and bool(v), "a non-empty string"


def _integer(v: Any) -> tuple[bool, str]:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 0, "a non-negative integer"


_SCHEMA: dict[str, dict[str, Callable]] = {
    "": {"seed": _integer},
    "robot": {"q0": _vector(7, -4.0, 4.0), "axis_mode": _choice("position", "torque"),
              "friction_scale": _number(0.0, 10.0)},
    "ball": {"pos": _vector(3, -3.0, 3.0), "radius": _number(0.005, 0.5)},
    "camera": {"rate_hz": _number(1.0, 250.0), "latency_s": _number(0.0, 1.0),
               "pixel_noise_px": _number(0.0, 50.0), "extrapolation": _choice("linear", "kinematic")},
    "sim": {"physics_dt": _number(1e-4, 0.01), "control_dt": _number(1e-3, 0.05),
            "max_time_s": _number(0.0, 3600.0, open_lo=True)},
    "push": {"start": _number(0.0), "duration": _number(0.0, open_lo=True),
             "force": _vector(3, -1000.0, 1000.0), "torque": _vector(3, -200.0, 200.0),
             "site": _string, "body": _string},
    "occlusion": {"start": _number(0.0), "duration": _number(0.0, open_lo=True)},
}
_REQUIRED = {"push": ("start", "duration", "force"), "occlusion": ("start", "duration")}
_ARRAYS = ("push", "occlusion")


def _check_table(path: str, section: str, table: Any) -> dict:
    where = f"[{section}]" if section else "top level"
    if not isinstance(table, dict):
        raise ScenarioError(f"{path}: '{section}' must be a table")
    schema = _SCHEMA[section]
    for key, value in table.items():
        if key not in schema:
            raise ScenarioError(f"{path}: unknown key '{key}' in {where}; allowed: {', '.join(schema)}")
        ok, allowed = schema[key](value)
        if not ok:
            raise ScenarioError(f"{path}: {where} '{key}' = {value!r} is invalid; expected {allowed}")
    for key in _REQUIRED.get(section, ()):
        if key not in table:
            raise ScenarioError(f"{path}: {where} is missing required key '{key}'")
    return table


def parse_scenario(text: str, source: str = "<string>") -> Scenario:
    """Parse and validate scenario TOML text. Raises ScenarioError."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML: {exc}") from None
    top = {k: v for k, v in data.items() if not isinstance(v, (dict, list)) or k == "seed"}
    sections = {k: v for k, v in data.items() if k not in top}
    _check_table(source, "", top)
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
            for item in value:
                _check_table(source, name, item)
        else:
            _check_table(source, name, value)
    robot, ball = sections.get("robot", {}), sections.get("ball", {})
    cam, sim = sections.get("camera", {}), sections.get("sim", {})
    if "q0" in robot:
        kw["q0"] = tuple(float(x) for x in robot["q0"])
    if "axis_mode" in robot:
        kw["axis_mode"] = robot["axis_mode"]
    if "friction_scale" in robot:
        kw["friction_scale"] = float(robot["friction_scale"])
    if "pos" in ball:
        kw["ball_pos"] = tuple(float(x) for x in ball["pos"])
    if "radius" in ball:
        kw["ball_radius"] = float(ball["radius"])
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
    for p in sections.get("push", []):
        if "site" in p and "body" in p:
            raise ScenarioError(f"{source}: [[push]] takes 'site' or 'body', not both")
        pushes.append(Push(start=float(p["start"]), duration=float(p["duration"]),
                           force=tuple(float(x) for x in p["force"]),
                           torque=tuple(float(x) for x in p.get("torque", (0.0, 0.0, 0.0))),
                           site=p.get("site", None if "body" in p else "tcp"), body=p.get("body")))
    kw["pushes"] = tuple(pushes)
    kw["occlusions"] = tuple(Occlusion(float(o["start"]), float(o["duration"]))
                             for o in sections.get("occlusion", []))
    scenario = Scenario(**kw)
    ratio = scenario.control_dt / scenario.physics_dt
    if abs(ratio - round(ratio)) > 1e-9:
        raise ScenarioError(f"{source}: [sim] control_dt must be a whole multiple of physics_dt "
                            f"(got {scenario.control_dt} / {scenario.physics_dt})")
    return scenario


def load_scenario(path: str | Path | None) -> Scenario:
    """Load a scenario file, or the built-in default when ``path`` is None."""
    if path is None:
        return Scenario()
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read scenario: {exc.strerror}") from None
    return parse_scenario(text, str(path))
