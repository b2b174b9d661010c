"""Modifiers: each ``\\name`` is one ``ModSpec`` (its parameters, condition and where it applies)
and one value class that knows what it contributes to the statement.

The compiler validates a modifier against its spec and calls ``spec.build`` to get its value; the
values of ``always`` declarations and of the statement itself are kept in order on the compiled
statement, and each value's ``apply`` writes its part into the statement's ``Settings`` (a later
value overrides an earlier one; walls accumulate).  Adding a modifier is one spec and, where it
carries something new, one value class here (``docs/architecture.md``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np

from reactive_lang.control.bounds import Uncertainty
from reactive_lang.control.constraints.obstacle import DEFAULT_CLEARANCE_M, Obstacles
from reactive_lang.control.constraints.sight import Sight
from reactive_lang.control.constraints.visibility import Visibility
from reactive_lang.control.constraints.wall import Wall, Walls, wall_margin
from reactive_lang.control.otg import MotionLimits
from reactive_lang.control.plan import (
    DEFAULT_ACCEL, DEFAULT_ANG_SPEED, DEFAULT_SPEED, Compliance, cartesian_limits, joint_motion_limits,
)
from reactive_lang.lang import ast
from reactive_lang.lang.errors import LoweringError
from reactive_lang.robot.geometry import finger_links
from reactive_lang.robot.tool import Tool

#: Comparison of a wall: the allowed side.
WALL_SIDES = (">=", "<=")


# ----------------------------------------------------------------------------- values
@dataclass(frozen=True)
class WallSpec:
    """``\\<axis>-wall<side><value>`` on the listed frames.

    Attributes:
        axis: ``x``, ``y`` or ``z`` (world axes; a slanted wall's: the axis of its frame).
        side: ``>=`` or ``<=``: the allowed half-space.
        value: the wall's position along the axis [m] (a slanted wall's: along its normal).
        frames: the robot frames it applies to (``tcp``, ``elbow``; ``tool``: the active tool's
            point, in place of the TCP).
        unc: uncertainty of the frames' positions and velocities (Section 5).
        span: where it was declared.
        normal: a slanted wall's unit world normal (3,) (a wall across a turned frame's axis,
            ``\\z-wall>=0 in slope``): the half-space ``n·p side value``; None: across ``axis``.
        given: a slanted wall as written (``z >= 0 in slope``), for messages.
        base: a wall in a measured frame (``\\z-wall>=0.02 in red_box``): the scene object whose
            frame ``normal`` and ``value`` are given in (the wall is ``normal·p side value`` in
            the object's coordinates); ``lower.place_walls`` puts it in the world when the
            statement starts.  None: ``normal`` and ``value`` are the world's.
    """

    axis: str
    side: str
    value: float
    frames: tuple[str, ...]
    unc: Uncertainty
    span: ast.Span
    normal: tuple[float, float, float] | None = None
    given: str = ""
    base: str | None = None

    def margin(self, points: np.ndarray) -> np.ndarray:
        """Signed distance [m] of ``points`` (..., 3) to the wall, positive on the allowed side."""
        return wall_margin(self.axis, self.side, self.value, points, self.normal)

    @property
    def text(self) -> str:
        """The wall in words: ``y >= -0.05``; a slanted one as written, ``z >= 0 in slope``."""
        return self.given if self.normal is not None else f"{self.axis} {self.side} {self.value:g}"

    def apply(self, s: "Settings") -> None:
        s.walls.append(self)


@dataclass(frozen=True)
class VisibilitySpec:
    """``\\visibility``: keep the object fully in the image (Section 6.1, eq. 33).

    Attributes:
        margin_px: extra margin beyond the ball's apparent radius [px].
        unc_px, rate_unc_px: uncertainty of features [px] and feature rates [px/s] (Δ and ν).
        max_rate_px: bound on |ξ̇| [px/s].
        near_m: once the object is closer than this the constraint is released for the rest of the
            statement (the grasp takes it between the fingers) [m].
        lost_s: not fully visible for longer than this ends the run ("visibility lost") [s].
        of: the scene object kept in view (``\\visibility(of=red_ball)``; the compiler resolves
            the default, the alias ``object``, to the scene's first).
    """

    margin_px: float = 5.0
    unc_px: float = 8.0
    rate_unc_px: float = 4.0
    max_rate_px: float = 150.0
    near_m: float = 0.12
    lost_s: float = 0.1
    span: ast.Span | None = None
    of: str = "object"

    def apply(self, s: "Settings") -> None:
        s.visibility = self


@dataclass(frozen=True)
class Setting:
    """A modifier that sets one scalar of the statement's ``Settings`` (speed, timeout, ...).

    Attributes:
        key: the ``Settings`` attribute.
        value: its value (SI units; True for flags).
    """

    key: str
    value: float | bool | Compliance
    span: ast.Span | None = None

    def apply(self, s: "Settings") -> None:
        setattr(s, self.key, self.value)


@dataclass(slots=True)
class Settings:
    """What a statement's modifiers (``always`` ones first) amount to.

    Attributes:
        walls: the virtual walls, in declaration order.
        visibility: the visibility constraint, or None.
        compliance: admittance parameters, or None for a stiff statement.
        speed, accel: TCP path speed [m/s] and acceleration [m/s²] limits (None: defaults).
        orientation_speed: TCP angular speed limit [rad/s] (None: default).
        joint_speed: a joint move's (MoveJ, Home) share of each joint's velocity (and acceleration)
            limit (None: default).
        timeout_s: the statement fails after this long [s] (None: default).
        until_force_n: guarded move: ends when the estimated force exceeds it [N].
        nominal: robust tightening off.
        zone: fly-by radius [m]: the move hands over to the next motion statement once the TCP is
            this near its target (a joint move's: near where the goal posture puts it) (None: it ends at rest, RAPID's ``fine``; runtime/program.py).
        grip_width: the fingers' opening ``Open`` and ``Close`` go to [m] (None: fully open or
            closed).
        grip_force: the force each finger closes with, ``Close`` and ``Grasp`` [N] (None: default).
        clearance: the least distance every link keeps from the obstacles and the table [m]
            (None: ``obstacle.DEFAULT_CLEARANCE_M``).
        tool: the active tool (``\\tool=t``), or None for the robot's TCP.
    """

    walls: list[WallSpec] = field(default_factory=list)
    visibility: VisibilitySpec | None = None
    compliance: Compliance | None = None
    speed: float | None = None
    accel: float | None = None
    orientation_speed: float | None = None
    joint_speed: float | None = None
    timeout_s: float | None = None
    until_force_n: float | None = None
    nominal: bool = False
    zone: float | None = None
    grip_width: float | None = None
    grip_force: float | None = None
    clearance: float | None = None
    tool: Tool | None = None

    # ------------------------------------------------------------- what the settings lower to
    def cartesian_limits(self) -> MotionLimits:
        """The OTG limits of a Cartesian move (norms of the TCP's linear and angular motion)."""
        return cartesian_limits(self.speed or DEFAULT_SPEED, self.accel or DEFAULT_ACCEL,
                                ang_speed=self.orientation_speed or DEFAULT_ANG_SPEED)

    def task_velocity_bound(self) -> np.ndarray:
        """The QP's per-axis task velocity bound (8g) [m/s, rad/s], shape (6,): loose, the OTG holds
        the norms; it only catches a runaway."""
        return np.array([max(1.0, 2 * (self.speed or DEFAULT_SPEED))] * 3
                        + [max(2.0, 2 * (self.orientation_speed or DEFAULT_ANG_SPEED))] * 3)

    def joint_limits(self, qd_max: np.ndarray, qdd_max: np.ndarray) -> MotionLimits:
        """The OTG limits of a joint-space move for the robot's limits [rad/s, rad/s²] (n,)."""
        if self.joint_speed is None:
            return joint_motion_limits(qd_max, qdd_max)
        return joint_motion_limits(qd_max, qdd_max, self.joint_speed)

    def families(self, frames: dict[str, str], camera, object_radius: Callable[[str], float], period: float,
                 variant: str, robot=None, held=None) -> tuple:
        """The constraint families: the walls (one block, on the robot's frames: ``frames`` maps
        ``tcp``/``elbow``/``tool`` to them; with a ``held`` object, a ``robot.geometry.HeldObject``,
        each wall on the hand, the TCP's or the tool's, also keeps its sphere), visibility and the
        line of sight with it (on ``robot``'s links, a ``RobotSpec``; None: the default arm), of the
        object ``\\visibility(of=)`` names, whose radius [m] ``object_radius(name)`` gives.

        Raises:
            LoweringError: ``\\visibility`` without a camera (``camera`` None).
        """
        out: list = []
        walls = [Wall(frames[frame], w.axis, w.side, w.value, unc=w.unc, variant=variant, period=period,
                      normal=w.normal, link=frame, label=f"wall {w.text} (line {w.span.line})")
                 for w in self.walls for frame in w.frames]
        if held is not None:  # the held object's sphere, centred in the TCP frame, on the hand's walls
            walls += [Wall(frames["tcp"], w.axis, w.side, w.value, unc=w.unc, variant=variant, period=period,
                           normal=w.normal, label=f"wall {w.text} (line {w.span.line})", held=held.name,
                           offset=tuple(float(c) for c in held.centre), radius=float(held.radius))
                      for w in self.walls if set(w.frames) & {"tcp", TOOL_POINT}]
        if walls:
            out.append(Walls(walls))
        v = self.visibility
        if v is not None:
            if camera is None:
                raise LoweringError("\\visibility needs the camera (run without --no-camera)")
            radius = object_radius(v.of)
            vis = Visibility(camera, v.margin_px, v.unc_px, v.rate_unc_px, v.max_rate_px, v.near_m,
                             period=period, variant=variant, ball_radius=radius, of=v.of)
            out += [vis, Sight(vis, radius, period=period, variant=variant, robot=robot)]
        return tuple(out)


    def obstacle_families(self, obstacles: tuple, table_z: float | None, robot, period: float,
                          variant: str, fingers_to_table: bool = False, held=None) -> tuple:
        """The obstacle rows (one ``Obstacles`` family): every link of ``robot`` (a ``RobotSpec``)
        and a ``held`` object (``robot.geometry.HeldObject``, or None) kept
        ``clearance`` from each of ``obstacles`` and from the table at ``table_z`` [m], the
        gripper's fingers and the held object excepted from the table with ``fingers_to_table``
        (``Grasp``, ``Release``, moves while holding: an object is put down on it); ()
        when there is neither, and for a guarded move (``\\until``) that sets no ``\\clearance``:
        its purpose is the contact.  (Always on: no modifier is needed, ``\\clearance`` sets the distance.)"""
        if not obstacles and table_z is None:
            return ()
        if self.until_force_n is not None and self.clearance is None:
            return ()  # a guarded move is made to touch (a surface, an obstacle): \\clearance keeps its links off
        clearance = DEFAULT_CLEARANCE_M if self.clearance is None else self.clearance
        spared = finger_links(robot) if fingers_to_table else ()
        return (Obstacles(tuple(obstacles), robot, table_z, clearance, period=period, variant=variant,
                          held=() if held is None else (held,), table_spared=spared),)


#: The frame name a wall on the TCP acts on while a tool is active (the tool's point: its log
#: column is ``tool_pos``).
TOOL_POINT = "tool"


def settings_of(values: tuple) -> Settings:
    """Apply modifier values in order into a fresh ``Settings``; with a tool active, the walls on
    the TCP act on the tool's point (frame ``TOOL_POINT``) instead."""
    s = Settings()
    for v in values:
        v.apply(s)
    if s.tool is not None:
        s.walls = [replace(w, frames=tuple(TOOL_POINT if f == "tcp" else f for f in w.frames)) for w in s.walls]
    return s


# ----------------------------------------------------------------------------- specs
@dataclass(frozen=True)
class Param:
    """A modifier parameter: its dimension (a bare number means the SI unit), default and range."""

    dimension: str | None
    default: float | str
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] = ()


#: The ``Param.dimension`` of a parameter whose value names a scene object (``of=red_ball``).
OBJECT = "object"


@dataclass(frozen=True)
class Use:
    """A validated modifier occurrence, what ``ModSpec.build`` receives.

    Attributes:
        name: the modifier's name (without the backslash).
        params: every parameter, defaults filled in.
        op, value: the condition's comparator and value (SI), or None.
        span: where it was written.
    """

    name: str
    params: dict
    op: str | None
    value: float | None
    span: ast.Span


@dataclass(frozen=True)
class ModSpec:
    """Specification of one modifier.

    Attributes:
        params: keyword parameters.
        condition: (allowed comparators, dimension, lo, hi) of the condition, or None if it takes none.
        subject: required subject of the condition (``force`` for ``\\until``).
        statements: where it may appear.
        doc: one line for help and completion.
        build: the validated occurrence -> its value (with an ``apply(settings)`` method).
    """

    params: dict[str, Param]
    condition: tuple[tuple[str, ...], str | None, float | None, float | None] | None = None
    subject: str | None = None
    statements: tuple[str, ...] = ("MoveTo", "MoveJ", "Wait", "Grasp", "Release", "Open", "Close", "always")
    doc: str = ""
    build: Callable[[Use], object] = lambda use: None


def _wall(use: Use) -> WallSpec:
    links = use.params["links"]
    frames = ("tcp", "elbow") if links == "both" else (links,)
    unc = Uncertainty.symmetric(use.params["uncertainty"], use.params["rate_uncertainty"])
    return WallSpec(use.name[0], use.op, use.value, frames, unc, use.span)


def _setting(key: str) -> Callable[[Use], Setting]:
    return lambda use: Setting(key, use.value, use.span)


#: The limits an ``always`` declaration may set that a statement's own modifier can raise (the
#: compiler warns: a global cap overridden is a surprise to a RAPID or URScript programmer).
LIMIT_KEYS = ("speed", "accel", "orientation_speed", "joint_speed")


_WALL = ModSpec(
    params={"links": Param(None, "both", choices=("tcp", "elbow", "both")),
            "uncertainty": Param("length", 1e-3, 0.0, 0.1),
            "rate_uncertainty": Param("velocity", 1e-3, 0.0, 1.0)},
    condition=(WALL_SIDES, "length", -3.0, 3.0),
    doc="virtual wall on TCP and elbow, e.g. \\y-wall>=-0.4",
    build=_wall,
)

MODIFIERS: dict[str, ModSpec] = {
    "compliant-behaviour": ModSpec(
        params={"M": Param(None, 1.0, 0.01, 100.0), "D": Param(None, 20.0, 0.1, 1000.0)},
        statements=("MoveTo", "Wait", "Grasp", "Release", "always"),  # a joint move has no task-space admittance
        doc="yield to pushes: admittance filter with mass M [kg] and damping D [N·s/m]",
        build=lambda use: Setting("compliance", Compliance(np.full(3, use.params["M"]), np.full(3, use.params["D"])))),
    "visibility": ModSpec(
        params={"margin": Param("pixel", 5.0, 0.0, 100.0),
                "uncertainty": Param("pixel", 8.0, 0.0, 50.0),
                "rate_uncertainty": Param("pixel_rate", 4.0, 0.0, 500.0),
                "max_rate": Param("pixel_rate", 150.0, 1.0, 5000.0),
                "near": Param("length", 0.12, 0.0, 1.0),
                "of": Param(OBJECT, "object")},
        statements=("MoveTo", "MoveJ", "Wait", "Grasp", "always"),
        doc="keep an object (default: the scene's first) fully in the camera image",
        build=lambda use: VisibilitySpec(use.params["margin"], use.params["uncertainty"],
                                         use.params["rate_uncertainty"], use.params["max_rate"],
                                         use.params["near"], span=use.span, of=use.params["of"])),
    "x-wall": _WALL, "y-wall": _WALL, "z-wall": _WALL,
    "speed": ModSpec({}, (("<=", "="), "velocity", 1e-3, 1.5),
                     statements=("MoveTo", "Grasp", "Release", "Open", "Close", "always"),
                     doc="TCP speed bound, e.g. \\speed<=0.2 (m/s); the fingers' on Open and Close",
                     build=_setting("speed")),
    "accel": ModSpec({}, (("<=",), "acceleration", 1e-2, 10.0), statements=("MoveTo", "Grasp", "Release", "always"),
                     doc="TCP acceleration bound, e.g. \\accel<=1 (m/s^2)", build=_setting("accel")),
    "orientation-speed": ModSpec({}, (("<=",), "angular_velocity", 1e-3, 10.0),
                                 statements=("MoveTo", "Grasp", "Release", "always"),
                                 doc="tool angular speed bound, e.g. \\orientation-speed<=45deg/s (rad/s)",
                                 build=_setting("orientation_speed")),
    "joint-speed": ModSpec({}, (("<=",), None, 0.01, 1.0), statements=("MoveJ", "always"),
                           doc="a joint move's share of each joint's speed limit, e.g. \\joint-speed<=0.2",
                           build=_setting("joint_speed")),
    "timeout": ModSpec({}, (("=",), "time", 1e-3, 3600.0),
                       statements=("MoveTo", "MoveJ", "Grasp", "Release", "Open", "Close", "Repeat", "While"),
                       doc="fail the statement after this long, e.g. \\timeout=5s", build=_setting("timeout_s")),
    "until": ModSpec({}, ((">", ">="), "force", 0.1, 500.0), subject="force",
                     statements=("MoveTo", "MoveJ"),
                     doc="guarded move: stop on contact, e.g. \\until force>20N", build=_setting("until_force_n")),
    "zone": ModSpec({}, (("=",), "length", 1e-4, 1.0), statements=("MoveTo", "MoveJ"),
                    doc="fly by: hand over to the next move within this distance of the target, e.g. \\zone=2cm",
                    build=_setting("zone")),
    "clearance": ModSpec({}, ((">=",), "length", 0.0, 0.5), statements=("MoveTo", "MoveJ", "Wait", "always"),
                         doc="least distance of every link from the obstacles and the table, e.g. \\clearance>=5cm",
                         build=_setting("clearance")),
    "nominal": ModSpec({}, doc="no robust tightening for this statement",
                       build=lambda use: Setting("nominal", True)),
    "width": ModSpec({}, (("=",), "length", 0.0, 0.5), statements=("Open", "Close"),
                     doc="the fingers' opening, e.g. \\width=4cm (m)", build=_setting("grip_width")),
    "force": ModSpec({}, (("=",), "force", 0.5, 500.0), statements=("Close", "Grasp"),
                     doc="the grip force per finger, e.g. \\force=30N (N)", build=_setting("grip_force")),
    # (the condition's dimension "tool": the compiler looks the name up among the declared tools)
    "tool": ModSpec({}, (("=",), "tool", None, None),
                    doc="control this tool's point and axes instead of the TCP, e.g. \\tool=probe",
                    build=lambda use: Setting("tool", use.value, use.span)),
}
