"""AST -> compiled statements: targets, limits, constraints and behaviours, checked before motion.

The compiler resolves names and units, validates every modifier against its specification
(``MODIFIERS``), merges ``always`` declarations into the statements that follow, and checks what can
be checked before the arm moves (contradictory walls, a start pose that already violates a wall).
All problems of a file are reported at once as one ``RlangError``.

What is left to run time is only what needs the world: where the object is (the camera locates it
when the statement starts) and the pose to hold during ``Wait``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from reactive_lang.control.bounds import Uncertainty
from reactive_lang.control.plan import Compliance
from reactive_lang.lang import ast
from reactive_lang.lang.errors import Diagnostic, RlangError, did_you_mean
from reactive_lang.lang.units import SI_UNIT, UNITS

#: Tool pointing straight down (the home orientation): the default target orientation.
R_DOWN = np.diag([1.0, -1.0, -1.0])

SCENE_OBJECTS = ("object", "ball")
DEFAULT_TIMEOUT_S = 30.0


# ----------------------------------------------------------------------------- compiled forms
@dataclass(frozen=True)
class TargetSpec:
    """Where a statement goes.

    Attributes:
        kind: ``pose`` (fixed), ``object`` (located by the camera at statement start),
            ``joints`` (MoveJ) or ``hold`` (Wait: the pose at statement start).
        pos: world position [m] for ``pose``; None otherwise.
        rot: orientation world_R_tcp for ``pose``/``object``.
        offset: world offset [m] added to the position.
        q: joint goal [rad] for ``joints``.
        object_name: the scene object for ``object``.
    """

    kind: str
    pos: np.ndarray | None = None
    rot: np.ndarray = field(default_factory=lambda: R_DOWN.copy())
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    q: np.ndarray | None = None
    object_name: str | None = None


@dataclass(frozen=True)
class WallSpec:
    """``\\<axis>-wall<side><value>`` on the listed frames."""

    axis: str
    side: str
    value: float
    frames: tuple[str, ...]
    unc: Uncertainty
    span: ast.Span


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
    """

    margin_px: float = 5.0
    unc_px: float = 8.0
    rate_unc_px: float = 4.0
    max_rate_px: float = 150.0
    near_m: float = 0.12
    lost_s: float = 0.1
    span: ast.Span | None = None


@dataclass(frozen=True)
class CompiledStatement:
    """One executable statement.

    Attributes:
        kind: ``MoveTo``, ``MoveJ``, ``Wait`` or ``Stop``.
        span: where it is in the source; text: its first source line.
        target: the goal (None for Stop).
        speed, accel: task-space limits [m/s, m/s²] (None: defaults).
        walls, visibility, compliance: constraints and behaviour.
        timeout_s: the statement fails after this long.
        until_force_n: guarded move: ends successfully when the estimated force exceeds it [N].
        duration_s: Wait's duration [s].
        nominal: robust tightening off.
    """

    kind: str
    span: ast.Span
    text: str
    target: TargetSpec | None = None
    speed: float | None = None
    accel: float | None = None
    walls: tuple[WallSpec, ...] = ()
    visibility: VisibilitySpec | None = None
    compliance: Compliance | None = None
    timeout_s: float = DEFAULT_TIMEOUT_S
    until_force_n: float | None = None
    duration_s: float | None = None
    nominal: bool = False


@dataclass(frozen=True)
class CompiledProgram:
    statements: tuple[CompiledStatement, ...]
    file: str


@dataclass(frozen=True)
class StartState:
    """What the compiler may know of the world before motion: frame positions [m] at the start."""

    frames: dict[str, np.ndarray]


# ----------------------------------------------------------------------------- modifier specs
@dataclass(frozen=True)
class Param:
    """A modifier parameter: its dimension (a bare number means the SI unit), default and range."""

    dimension: str | None
    default: float | str
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] = ()


@dataclass(frozen=True)
class ModSpec:
    """Specification of one modifier.

    Attributes:
        params: keyword parameters.
        condition: (allowed comparators, dimension) of the condition, or None if it takes none.
        subject: required subject of the condition (``force`` for ``\\until``).
        statements: where it may appear.
        doc: one line for help and completion.
    """

    params: dict[str, Param]
    condition: tuple[tuple[str, ...], str | None, float | None, float | None] | None = None
    subject: str | None = None
    statements: tuple[str, ...] = ("MoveTo", "MoveJ", "Wait", "always")
    doc: str = ""


_WALL = ModSpec(
    params={"links": Param(None, "both", choices=("tcp", "elbow", "both")),
            "uncertainty": Param("length", 1e-3, 0.0, 0.1),
            "rate_uncertainty": Param("velocity", 1e-3, 0.0, 1.0)},
    condition=((">=", "<="), "length", -3.0, 3.0),
    doc="virtual wall on TCP and elbow, e.g. \\y-wall>=-0.4",
)

MODIFIERS: dict[str, ModSpec] = {
    "compliant-behaviour": ModSpec(
        params={"M": Param(None, 1.0, 0.01, 100.0), "D": Param(None, 20.0, 0.1, 1000.0)},
        doc="yield to pushes: admittance filter with mass M [kg] and damping D [N·s/m]"),
    "visibility": ModSpec(
        params={"margin": Param("pixel", 5.0, 0.0, 100.0),
                "uncertainty": Param("pixel", 8.0, 0.0, 50.0),
                "rate_uncertainty": Param("pixel_rate", 4.0, 0.0, 500.0),
                "max_rate": Param("pixel_rate", 150.0, 1.0, 5000.0),
                "near": Param("length", 0.12, 0.0, 1.0)},
        doc="keep the object fully in the camera image"),
    "x-wall": _WALL, "y-wall": _WALL, "z-wall": _WALL,
    "speed": ModSpec({}, (("<=",), "velocity", 1e-3, 1.5), statements=("MoveTo", "always"),
                     doc="TCP speed bound, e.g. \\speed<=0.2 (m/s)"),
    "accel": ModSpec({}, (("<=",), "acceleration", 1e-2, 10.0), statements=("MoveTo", "always"),
                     doc="TCP acceleration bound, e.g. \\accel<=1 (m/s^2)"),
    "timeout": ModSpec({}, (("=",), "time", 1e-3, 3600.0), statements=("MoveTo", "MoveJ"),
                       doc="fail the statement after this long, e.g. \\timeout=5s"),
    "until": ModSpec({}, ((">", ">="), "force", 0.1, 500.0), subject="force",
                     statements=("MoveTo", "MoveJ"),
                     doc="guarded move: stop on contact, e.g. \\until force>20N"),
    "nominal": ModSpec({}, doc="no robust tightening for this statement"),
}


def _units_of(dim: str | None) -> str:
    units = [u for u, (d, _) in UNITS.items() if d == dim]
    return ", ".join(units) if units else "no unit"


class _Compiler:
    def __init__(self, program: ast.Program, source: str | None, start: StartState | None,
                 objects: tuple[str, ...]):
        self.program = program
        self.lines = source.splitlines() if source else []
        self.start = start
        self.objects = objects
        self.diags: list[Diagnostic] = []
        self.names: dict[str, TargetSpec] = {}

    def error(self, message: str, span: ast.Span, hint: str | None = None) -> None:
        self.diags.append(Diagnostic(message, span, hint))

    # -------------------------------------------------------------- values
    def quantity(self, value: ast.Value, dim: str | None, what: str) -> float | None:
        if not isinstance(value, ast.Quantity):
            self.error(f"{what} expects a number, got '{value.id}'", value.span)
            return None
        if value.dimension is not None and value.dimension != dim:
            self.error(f"wrong unit for {what}: '{value.text}' is a {value.dimension.replace('_', ' ')}, "
                       f"expected a {str(dim).replace('_', ' ')}", value.span,
                       f"use {_units_of(dim)} (a bare number means {SI_UNIT.get(dim, 'the SI unit')})")
            return None
        return value.value

    def checked(self, value: ast.Value, param: Param, what: str) -> float | str | None:
        if param.choices:
            if not isinstance(value, ast.Name) or value.id not in param.choices:
                got = value.id if isinstance(value, ast.Name) else value.text
                self.error(f"{what} must be one of {', '.join(param.choices)}, got '{got}'", value.span,
                           did_you_mean(got, param.choices))
                return None
            return value.id
        x = self.quantity(value, param.dimension, what)
        if x is None:
            return None
        if (param.lo is not None and x < param.lo) or (param.hi is not None and x > param.hi):
            unit = SI_UNIT.get(param.dimension, "")
            self.error(f"{what} = {value.text} is out of range [{param.lo:g}, {param.hi:g}] {unit}".rstrip(),
                       value.span)
            return None
        return x

    # -------------------------------------------------------------- targets
    def target(self, node: ast.Target) -> TargetSpec | None:
        if isinstance(node, ast.Name):
            if node.id in self.names:
                return self.names[node.id]
            if node.id in self.objects:
                return TargetSpec("object", object_name=node.id)
            hint = did_you_mean(node.id, list(self.names) + list(self.objects))
            self.error(f"unknown name '{node.id}'", node.span,
                       hint or f"define it with 'let {node.id} = pose(x, y, z);' or use 'object'")
            return None
        if isinstance(node, ast.PoseLiteral):
            if len(node.args) not in (3, 6):
                self.error(f"pose takes 3 (x, y, z) or 6 (x, y, z, rx, ry, rz) values, got {len(node.args)}",
                           node.span)
                return None
            xyz = [self.quantity(a, "length", "a pose position") for a in node.args[:3]]
            ang = [self.quantity(a, "angle", "a pose angle") for a in node.args[3:]]
            if any(v is None for v in xyz + ang):
                return None
            rot = euler_xyz(*ang) if ang else R_DOWN.copy()
            return TargetSpec("pose", pos=np.array(xyz, float), rot=rot)
        if isinstance(node, ast.Offset):
            base = self.target(node.base)
            vec = [self.quantity(a, "length", "an offset") for a in node.vector]
            if base is None or any(v is None for v in vec):
                return None
            return replace(base, offset=base.offset + node.sign * np.array(vec, float))
        if isinstance(node, ast.Above):
            base = self.target(node.base)
            d = self.quantity(node.distance, "length", "'above ... by'")
            if base is None or d is None:
                return None
            return replace(base, offset=base.offset + np.array([0.0, 0.0, d]))
        raise AssertionError(node)  # pragma: no cover - the grammar has no other target

    # -------------------------------------------------------------- modifiers
    def modifiers(self, mods: tuple[ast.Modifier, ...], where: str) -> dict:
        out: dict = {"walls": []}
        for m in mods:
            spec = MODIFIERS.get(m.name)
            if spec is None:
                self.error(f"unknown modifier \\{m.name}", m.span,
                           did_you_mean(m.name, list(MODIFIERS), "\\") or
                           "modifiers: " + ", ".join("\\" + k for k in MODIFIERS))
                continue
            if where not in spec.statements:
                allowed = ", ".join(s for s in spec.statements)
                self.error(f"\\{m.name} does not apply to {where} (only to {allowed})", m.span)
                continue
            params = self.params(m, spec)
            cond = self.condition(m, spec)
            if params is None or cond is False:
                continue
            self.apply(m, spec, params, cond, out)
        return out

    def params(self, m: ast.Modifier, spec: ModSpec) -> dict | None:
        values = {k: p.default for k, p in spec.params.items()}
        ok = True
        for arg in m.args:
            if arg.key is None:
                self.error(f"\\{m.name} takes named parameters "
                           f"({', '.join(spec.params) or 'none'})", arg.span)
                ok = False
                continue
            if arg.key not in spec.params:
                hint = did_you_mean(arg.key, list(spec.params)) or (
                    f"parameters: {', '.join(spec.params)}" if spec.params else f"\\{m.name} takes no parameters")
                self.error(f"unknown parameter '{arg.key}' for \\{m.name}", arg.span, hint)
                ok = False
                continue
            v = self.checked(arg.value, spec.params[arg.key], f"\\{m.name}({arg.key})")
            if v is None:
                ok = False
            else:
                values[arg.key] = v
        return values if ok else None

    def condition(self, m: ast.Modifier, spec: ModSpec):
        c = m.condition
        if spec.condition is None:
            if c is not None:
                self.error(f"\\{m.name} takes no condition", c.span)
                return False
            return None
        ops, dim, lo, hi = spec.condition
        example = spec.doc.split("e.g. ")[-1].rstrip(")") if "e.g." in spec.doc else ""
        if c is None:
            self.error(f"\\{m.name} needs a condition, e.g. {example}", m.span)
            return False
        if spec.subject is not None and c.subject != spec.subject:
            self.error(f"\\{m.name} needs '{spec.subject}', e.g. {example}", c.span)
            return False
        if spec.subject is None and c.subject is not None:
            self.error(f"\\{m.name} takes no subject '{c.subject}'", c.span)
            return False
        if c.op not in ops:
            self.error(f"\\{m.name} takes {' or '.join(ops)}, not {c.op}", c.span)
            return False
        v = self.checked(c.value, Param(dim, 0.0, lo, hi), f"\\{m.name}")
        return False if v is None else (c.op, v)

    def apply(self, m: ast.Modifier, spec: ModSpec, params: dict, cond, out: dict) -> None:
        name = m.name
        if name.endswith("-wall"):
            frames = ("tcp", "elbow") if params["links"] == "both" else (params["links"],)
            unc = Uncertainty.symmetric(params["uncertainty"], params["rate_uncertainty"])
            out["walls"].append(WallSpec(name[0], cond[0], cond[1], frames, unc, m.span))
        elif name == "compliant-behaviour":
            out["compliance"] = Compliance(np.full(3, params["M"]), np.full(3, params["D"]))
        elif name == "visibility":
            out["visibility"] = VisibilitySpec(params["margin"], params["uncertainty"],
                                               params["rate_uncertainty"], params["max_rate"],
                                               params["near"], span=m.span)
        elif name in ("speed", "accel", "timeout"):
            out[name] = cond[1]
        elif name == "until":
            out["until_force_n"] = cond[1]
        elif name == "nominal":
            out["nominal"] = True

    # -------------------------------------------------------------- checks
    def check_walls(self, walls: list[WallSpec], first_motion: bool) -> None:
        by_axis: dict[str, list[WallSpec]] = {}
        for w in walls:
            by_axis.setdefault(w.axis, []).append(w)
        for axis, ws in by_axis.items():
            lows = [w for w in ws if w.side == ">="]
            highs = [w for w in ws if w.side == "<="]
            for lo in lows:
                for hi in highs:
                    if lo.value >= hi.value and set(lo.frames) & set(hi.frames):
                        later = max(lo, hi, key=lambda w: (w.span.line, w.span.column))
                        self.error(f"contradictory walls: {axis} >= {lo.value:g} and {axis} <= {hi.value:g} "
                                   "leave no room", later.span)
        if first_motion and self.start is not None:
            for w in walls:
                bad = []
                for frame in w.frames:
                    p = self.start.frames.get(frame)
                    if p is None:
                        continue
                    x = p["xyz".index(w.axis)]
                    if (w.side == ">=" and x < w.value) or (w.side == "<=" and x > w.value):
                        bad.append(f"{frame} {w.axis} = {x:.3f} m")
                if bad:
                    self.error("the robot's start already violates this wall: " + ", ".join(bad), w.span,
                               "move the wall or start the arm on the allowed side")

    # -------------------------------------------------------------- statements
    def text(self, span: ast.Span) -> str:
        return self.lines[span.line - 1].strip() if 1 <= span.line <= len(self.lines) else ""

    def run(self) -> CompiledProgram:
        always: dict = {"walls": []}
        out: list[CompiledStatement] = []
        for st in self.program.statements:
            if isinstance(st, ast.Let):
                t = self.target(st.target)
                if st.name in self.objects:
                    self.error(f"'{st.name}' is a scene object and cannot be redefined", st.span)
                elif t is not None:
                    self.names[st.name] = t
                continue
            if isinstance(st, ast.Always):
                mods = self.modifiers(st.modifiers, "always")
                always = {**always, **{k: v for k, v in mods.items() if k != "walls"},
                          "walls": always["walls"] + mods["walls"]}
                continue
            if isinstance(st, ast.Stop):
                out.append(CompiledStatement("Stop", st.span, self.text(st.span)))
                continue
            kind = type(st).__name__
            mods = self.modifiers(st.modifiers, kind)
            merged = {**always, **{k: v for k, v in mods.items() if k != "walls"},
                      "walls": always["walls"] + mods["walls"]}
            first_motion = not out
            self.check_walls(merged["walls"], first_motion)
            common = dict(walls=tuple(merged["walls"]), visibility=merged.get("visibility"),
                          compliance=merged.get("compliance"), nominal=merged.get("nominal", False))
            if isinstance(st, ast.MoveTo):
                target = self.target(st.target)
                if target is None:
                    continue
                out.append(CompiledStatement("MoveTo", st.span, self.text(st.span), target,
                                             merged.get("speed"), merged.get("accel"),
                                             timeout_s=merged.get("timeout", DEFAULT_TIMEOUT_S),
                                             until_force_n=merged.get("until_force_n"), **common))
            elif isinstance(st, ast.MoveJ):
                if len(st.joints) != 7:
                    self.error(f"MoveJ takes 7 joint angles, got {len(st.joints)}", st.span)
                    continue
                q = [self.quantity(j, "angle", "a joint angle") for j in st.joints]
                if any(v is None for v in q):
                    continue
                out.append(CompiledStatement("MoveJ", st.span, self.text(st.span),
                                             TargetSpec("joints", q=np.array(q, float)),
                                             timeout_s=merged.get("timeout", DEFAULT_TIMEOUT_S),
                                             until_force_n=merged.get("until_force_n"), **common))
            elif isinstance(st, ast.Wait):
                d = self.quantity(st.duration, "time", "Wait")
                if d is None:
                    continue
                if d < 0:
                    self.error("Wait needs a non-negative duration", st.duration.span)
                    continue
                out.append(CompiledStatement("Wait", st.span, self.text(st.span), TargetSpec("hold"),
                                             duration_s=d, timeout_s=d + 1.0, **common))
        if self.diags:
            self.diags.sort(key=lambda d: (d.span.line, d.span.column))
        return CompiledProgram(tuple(out), self.program.file)


def euler_xyz(rx: float, ry: float, rz: float) -> np.ndarray:
    """Rotation from XYZ Euler angles [rad]: R = Rx(rx) Ry(ry) Rz(rz)."""
    cx, sx, cy, sy, cz, sz = np.cos(rx), np.sin(rx), np.cos(ry), np.sin(ry), np.cos(rz), np.sin(rz)
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return Rx @ Ry @ Rz


def compile_program(program: ast.Program, source: str | None = None, start: StartState | None = None,
                    objects: tuple[str, ...] = SCENE_OBJECTS) -> CompiledProgram:
    """Compile a parsed program.

    Args:
        program: the AST.
        source: its text (for error rendering and statement labels).
        start: frame positions at the start, for checks before motion (optional).
        objects: names of the scene's objects.

    Raises:
        RlangError: every semantic error of the program.
    """
    c = _Compiler(program, source, start, objects)
    result = c.run()
    if c.diags:
        raise RlangError(c.diags, source)
    return result
