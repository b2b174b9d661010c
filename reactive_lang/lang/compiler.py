"""AST -> compiled statements: targets, limits, constraints and behaviours, checked before motion.

The compiler resolves names and units, validates every modifier against its specification
(``MODIFIERS``), merges ``always`` declarations into the statements that follow (within their
block), compiles blocks into a tree (a call holds its procedure's body compiled with its
arguments), checks conditions (``lang/conditions.py``), and checks what can be checked before the
arm moves (contradictory walls, a start pose that already violates a wall).  All problems of a
file are reported at once as one ``RlangError``.

What is left to run time is only what needs the world: where the object is (the camera locates it
when the statement starts) and the pose to hold during ``Wait``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from functools import cached_property
from typing import ClassVar

import math

import numpy as np

from reactive_lang.control.constraints.wall import WALL_TARGET_SLACK
from reactive_lang.control.plan import Compliance
from reactive_lang.lang import ast
from reactive_lang.lang.errors import Diagnostic, RlangError, did_you_mean
from reactive_lang.lang.kinds import statement_nodes
from reactive_lang.lang.parser import STATEMENT_KEYWORDS, parse_collecting
from reactive_lang.lang.modifiers import (
    LIMIT_KEYS, MODIFIERS, OBJECT, TOOL_POINT, ModSpec, Param, Setting, Settings, Use, VisibilitySpec, WallSpec, settings_of,
)
from reactive_lang.lang.units import SI_UNIT, UNITS
from reactive_lang.robot.spec import RobotSpec, default_spec
from reactive_lang.robot.tool import Tool


#: The default world's objects (``Scenario().object_names``): what a program is compiled against
#: when no scene is given.
DEFAULT_OBJECTS = ("ball",)
#: The name of a scene's first object, whatever it is called (the ball when there is one).
OBJECT_ALIAS = "object"
#: The target ``here``: the TCP pose when the statement starts.
HERE = "here"
DEFAULT_TIMEOUT_S = 30.0
#: Procedure calls nest at most this deep (recursion deeper is refused: before motion where it
#: never ends, when it is reached where a condition might end it first).
MAX_CALL_DEPTH = 16
#: At most this many calls in a program's text once procedures are expanded.
MAX_EXPANSIONS = 2000
#: A ``repeat`` count is at most this.
MAX_REPEAT = 1_000_000
#: What conditions measure, and how many arguments each takes.
MEASURES = {"force": 0, "holding": 0, "visible": 1, "distance": 2}
MEASURE_FORMS = ("force", "holding", "visible(object)", "distance(here, object)")


# ----------------------------------------------------------------------------- compiled forms
@dataclass(frozen=True)
class TargetSpec:
    """Where a statement goes.

    Attributes:
        kind: ``pose`` (fixed), ``object`` (located by the camera at statement start),
            ``here`` (the TCP pose at statement start), ``joints`` (MoveJ) or ``hold`` (Wait: the
            pose at statement start).
        pos: world position [m] for ``pose``; None otherwise.
        rot: orientation world_R_tcp for ``pose``/``object``.
        offset: world offset [m] added to the position.
        q: joint goal [rad] for ``joints``.
        object_name: the scene object for ``object``: its own name (the alias ``object``
            resolved to the scene's first).
        via: the via point [m] (3,) of a circular move (``MoveC``): the TCP goes on the arc
            from its start through it to ``pos``; None: a straight line.
        tool_offset: for ``here``, an offset [m] (3,) along the controlled frame's own axes at
            the statement's start (``here + tool(dx, dy, dz)``); other kinds fold it into
            ``offset`` at compile time, where their orientation is known.
        frame_offset: for ``object``, a target given in the object's measured frame
            (``pose(...) in red_box``, or in a frame defined in it): its position in that frame
            [m] (3,), ``rot`` then its orientation in that frame; lowering turns both by the
            object's measured yaw about world z (``lower.object_frame``).  None: ``rot`` is the
            world's and the target is the object's position plus ``offset``.
    """

    kind: str
    pos: np.ndarray | None = None
    rot: np.ndarray | None = None
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    q: np.ndarray | None = None
    object_name: str | None = None
    via: np.ndarray | None = None
    tool_offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    frame_offset: np.ndarray | None = None


@dataclass(frozen=True)
class FrameValue:
    """A declared frame, resolved: world_T_frame = world_T_base · (rot, pos).

    Attributes:
        rot: base_R_frame, shape (3, 3).
        pos: the frame's origin in the base [m], shape (3,).
        base: None (the base is the world: the frame is constant), or the scene object whose
            measured pose is the base (a measured frame: the object's position, its axes turned
            by its measured yaw about world z, ``lower.object_frame``).
    """

    rot: np.ndarray
    pos: np.ndarray
    base: str | None

    def world(self, pos: np.ndarray, rot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A point [m] (3,) and a rotation (3, 3) given in the frame, in the frame's base."""
        return self.rot @ pos + self.pos, self.rot @ rot


@dataclass(frozen=True, eq=False)
class CompiledStatement:
    """One executable statement; each kind is a subclass (``reactive_lang/statements/``).

    Attributes:
        span: where it is in the source; text: its source text (``Compiler.text``).
        modifiers: the modifier values that apply, ``always`` declarations first (see
            ``lang/modifiers.py``); ``settings`` is what they amount to.
    """

    kind: ClassVar[str] = ""
    #: the default time after which the statement fails [s]
    default_timeout_s: ClassVar[float] = DEFAULT_TIMEOUT_S
    #: the ``runtime.runners.Runner`` subclass that runs it
    runner: ClassVar[type]
    #: the program ends after it (``Stop``)
    ends_program: ClassVar[bool] = False
    #: the gripper's fingers may come down to the table (``Grasp``, ``Release``: they reach around
    #: an object resting on it): their capsules get no table rows; every other link keeps its clearance
    fingers_to_table: ClassVar[bool] = False

    span: ast.Span
    text: str
    modifiers: tuple = ()

    @cached_property
    def settings(self) -> Settings:
        return settings_of(self.modifiers)

    @property
    def target(self) -> TargetSpec | None:
        return None

    @property
    def walls(self) -> tuple[WallSpec, ...]:
        return tuple(self.settings.walls)

    @property
    def visibility(self) -> VisibilitySpec | None:
        return self.settings.visibility

    @property
    def compliance(self) -> Compliance | None:
        return self.settings.compliance

    @property
    def speed(self) -> float | None:
        return self.settings.speed

    @property
    def accel(self) -> float | None:
        return self.settings.accel

    @property
    def orientation_speed(self) -> float | None:
        return self.settings.orientation_speed

    @property
    def until_force_n(self) -> float | None:
        return self.settings.until_force_n

    @property
    def nominal(self) -> bool:
        return self.settings.nominal

    @property
    def timeout_s(self) -> float:
        t = self.settings.timeout_s
        return self.default_timeout_s if t is None else t

    @property
    def duration_s(self) -> float | None:
        return None

    def execute(self, it):
        """Run it with the interpreter ``it`` (``runtime/program.py``): a generator (``yield from``
        the interpreter's ``leaf``, ``block``, ``hold``), or the ``Flow`` at once (``break``).  A
        statement that moves the arm is one leaf (its runner); a block kind overrides this to run
        its children.

        Returns:
            None to go on, or a ``runtime.program.Flow`` that ends the enclosing blocks.
        """
        return (yield from it.leaf(self))

    def entered(self) -> tuple | None:
        """What it runs first, for a zone's look-ahead (``first_motion``): the statements of its
        body when it runs them with no condition tested first (``repeat``, a call); None for a
        leaf that is not a move and for a block that tests a condition first (``if``, ``while``):
        a move before it ends at rest."""
        return None

    def resumed(self, more: bool) -> tuple | None:
        """What a block runs at the end of its body, for a zone's look-ahead
        (``runtime.program.Interpreter.next_motion``): its body again (``repeat`` with iterations
        left, ``more``), () where the statement after it comes next (``if``, a call), None where
        a condition is tested first (``while``, the default)."""
        return None


@dataclass(frozen=True, eq=False)
class GoalStatement(CompiledStatement):
    """A statement that goes to a goal (the moves: ``MoveTo``, ``MoveJ``, ``Home``).

    Attributes:
        goal: where it goes.
        flown_into: whether a move before it may fly by into it (``\\zone``); False for a statement
            that must start at rest (``Grasp``, ``Release``: RAPID's ``fine`` before them).
    """

    goal: TargetSpec | None = None
    flown_into: ClassVar[bool] = True

    @property
    def target(self) -> TargetSpec | None:
        return self.goal


def first_motion(statements) -> tuple["GoalStatement | None", bool]:
    """The move that runs first among ``statements`` (compiled, in order), entering the blocks
    that run their body with no condition tested first (``CompiledStatement.entered``): a
    zone's look-ahead (docs/language.md, "Fly-by zones").

    Returns:
        (the move, False); (None, False) where something else that ends a move at rest comes
        first (a ``Wait``, ``Stop``, ``if``, ``while``, ``break``, ``return``, a ``Grasp`` or a
        ``Release``: ``GoalStatement.flown_into``); (None, True) when
        the statements run nothing at all (none, or an empty ``repeat``).
    """
    for st in statements:
        if isinstance(st, GoalStatement):
            return (st, False) if st.flown_into else (None, False)
        body = st.entered()
        if body is None:
            return None, False
        move, through = first_motion(body)
        if not through:
            return move, False
    return None, True


@dataclass(frozen=True)
class Head:
    """What the compiler made of a statement before its kind compiles it.

    Attributes:
        span: where the statement is; text: its source text (``Compiler.text``).
        modifiers: the modifier values that apply (``always`` ones first), validated.
        settings: what they amount to (``Settings``).
    """

    span: ast.Span
    text: str
    modifiers: tuple
    settings: Settings


@dataclass(frozen=True)
class CompiledProgram:
    """The compiled statements of a file, and what the compiler warns about (it still runs).

    Attributes:
        statements: in execution order.
        file: the source's name.
        warnings: ``Diagnostic`` s with ``severity="warning"`` (duplicate ``let``, a modifier given
            twice, statements after ``Stop``).
    """

    statements: tuple[CompiledStatement, ...]
    file: str
    warnings: tuple[Diagnostic, ...] = ()


@dataclass(frozen=True)
class StartState:
    """What the compiler may know of the world before motion.

    Attributes:
        frames: frame positions [m] (3,) at the start, by name (``tcp``, ``elbow``).
        table_z: the height [m] of the table's surface in the world (``sim.scenario.table_height``),
            or None where the world has no table: a constant target below it is refused unless
            the move is a guarded search (``\\until``).
    """

    frames: dict[str, np.ndarray]
    table_z: float | None = None


def _article(dim: str) -> str:
    """'a length', 'an angular velocity': a dimension's name in a sentence."""
    words = dim.replace("_", " ")
    return ("an " if words[0] in "aeiou" else "a ") + words


def _units_of(dim: str | None) -> str:
    units = [u for u, (d, _) in UNITS.items() if d == dim]
    return ", ".join(units) if units else "no unit"


class Compiler:
    """Compiles one program.  A statement kind's ``compile(c, head)`` may use ``robot``,
    ``error``/``warn`` (located diagnostics), ``quantity`` (a value in SI of a dimension),
    ``target`` (a target expression to a ``TargetSpec``), ``check_pose`` (reach and walls of a
    constant Cartesian target) and ``joint_goal`` (a constant joint goal, checked)."""

    def __init__(self, program: ast.Program, source: str | None, start: StartState | None,
                 objects: tuple[str, ...], robot: RobotSpec, camera: bool = True, memo=None, place=None):
        self.program = program
        self.memo = memo  # a compile_memo.StatementMemo (top-level statements reused), or None
        #: a top-level statement itself, of a stand-in for it (``IncrementalParser.parse(stand_ins=True)``)
        self.place = place or (lambda statement: statement)
        self.robot = robot
        self.camera = camera
        self.nq = robot.nq
        self.lines = source.splitlines() if source else []
        self.start = start
        self.objects = tuple(objects)
        self.diags: list[Diagnostic] = []
        self.warnings: list[Diagnostic] = []
        self.names: dict[str, TargetSpec] = {}
        self.let_spans: dict[str, ast.Span] = {}
        self.frames: dict[str, FrameValue] = {}  # the frames in scope
        self.tools: dict[str, Tool] = {}  # the tools in scope
        self.declared: dict[str, ast.Span] = {}  # every frame and tool name of the program, first definition
        self.always: tuple = ()  # the always modifiers in scope
        self.moved = False  # a statement that moves the arm has been compiled (start checks are the first's)
        #: where the TCP is when the next statement starts, when the program alone decides it (the
        #: last move's constant target, in the same sequence), else None [m] (3,): a MoveC's start
        self.last_pose: np.ndarray | None = None if start is None else start.frames.get("tcp")
        self.last_tool: Tool | None = None  # the tool whose point ``last_pose`` is (None: the TCP's)
        self.procedures: dict = {}
        self.called: set[str] = set()
        self.calls: list[tuple[str, int]] = []  # the calls being expanded: (procedure, conditionals then)
        self.loops = 0  # loops around the statement being compiled (within its procedure)
        self.conditionals = 0  # if/while bodies around it
        self.expansions = 0
        self.bound: dict[int, tuple[str, str]] = {}  # id(argument node) -> (procedure, parameter)

    def error(self, message: str, span: ast.Span, hint: str | None = None) -> None:
        self.diags.append(Diagnostic(message, span, hint))

    def warn(self, message: str, span: ast.Span, hint: str | None = None) -> None:
        self.warnings.append(Diagnostic(message, span, hint, severity="warning"))

    def diags_and_warnings(self) -> tuple[int, int]:
        """How many errors and warnings were found so far."""
        return len(self.diags), len(self.warnings)

    # -------------------------------------------------------------- values
    def quantity(self, value: ast.Value, dim: str | None, what: str) -> float | None:
        if not isinstance(value, ast.Quantity):
            got = f"'{value.id}'" if isinstance(value, ast.Name) else "a pose"
            self.error(f"{what} expects a number, got {got}", value.span, self.argument_hint(value))
            return None
        if value.dimension == ast.INVALID:  # the parser has reported it
            return None
        if value.dimension is not None and value.dimension != dim:
            if dim is None:
                self.error(f"wrong unit for {what}: '{value.text}' is {_article(value.dimension)}, expected a "
                           "bare number", value.span, "write it without a unit")
                return None
            self.error(f"wrong unit for {what}: '{value.text}' is {_article(value.dimension)}, "
                       f"expected {_article(dim)}", value.span,
                       f"use {_units_of(dim)} (a bare number means {SI_UNIT.get(dim, 'the SI unit')})")
            return None
        if dim == "angle" and value.dimension is None and abs(value.value) > 2 * math.pi:
            self.error(f"{what} = {value.text} rad is more than a full turn: radians by mistake?", value.span,
                       f"write {value.text}deg for degrees (a bare number is radians)")
            return None
        return value.value

    def checked(self, value: ast.Value, param: Param, what: str) -> float | str | None:
        if param.dimension == OBJECT:
            name = self.object_name(value.id) if isinstance(value, ast.Name) else None
            if name is None:
                got = value.id if isinstance(value, ast.Name) else value.text
                self.error(f"{what} must name an object of the scene, not '{got}'", value.span,
                           (did_you_mean(got, list(self.objects)) if isinstance(value, ast.Name) else None)
                           or self.objects_hint())
            return name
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
    def object_name(self, name: str) -> str | None:
        """The scene object ``name`` names (the alias ``object``: the scene's first), or None."""
        if name == OBJECT_ALIAS and self.objects:
            return self.objects[0]
        return name if name in self.objects else None

    def objects_hint(self) -> str:
        """What names a scene object, for hints."""
        if not self.objects:
            return "the scene has no objects"
        return "the scene's objects: " + ", ".join(self.objects) + f" ('{OBJECT_ALIAS}' is {self.objects[0]})"

    def target(self, node: ast.Target) -> TargetSpec | None:
        if isinstance(node, ast.Name):
            if node.id == HERE:
                return TargetSpec("here")
            if node.id in self.names:
                return self.names[node.id]
            obj = self.object_name(node.id)
            if obj is not None:
                return TargetSpec("object", rot=self.robot.tool_down.copy(), object_name=obj)
            hint = did_you_mean(node.id, list(self.names) + list(self.objects))
            if node.id == OBJECT_ALIAS:  # (a scene without objects)
                hint = "the scene has no objects: add [ball] or [[object]] entries to the scenario"
            elif not self.objects:
                hint = hint or f"define it with 'let {node.id} = pose(x, y, z);' (the scene has no objects)"
            self.error(f"unknown name '{node.id}'", node.span,
                       hint or f"define it with 'let {node.id} = pose(x, y, z);' or " +
                       (f"use '{OBJECT_ALIAS}'" if len(self.objects) == 1 else "name one of " + self.objects_hint()))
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
            rot = euler_xyz(*ang) if ang else self.robot.tool_down.copy()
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
        if isinstance(node, ast.ToolOffset):
            base = self.target(node.base)
            vec = [self.quantity(a, "length", "a tool offset") for a in node.vector]
            if base is None or any(v is None for v in vec):
                return None
            d = node.sign * np.array(vec, float)
            if base.kind == "here":  # the orientation is the one at the statement's start
                return replace(base, tool_offset=base.tool_offset + d)
            if base.frame_offset is not None:  # (rot is in the object's frame, as the position)
                return replace(base, frame_offset=base.frame_offset + base.rot @ d)
            return replace(base, offset=base.offset + base.rot @ d)
        if isinstance(node, ast.InFrame):
            return self.in_frame(node)
        if isinstance(node, ast.Quantity):  # a procedure's parameter bound to a number
            self.error(f"a pose is wanted here, got the number '{node.text}'", node.span, self.argument_hint(node))
            return None
        raise AssertionError(node)  # pragma: no cover - the grammar has no other target

    def in_frame(self, node: ast.InFrame) -> TargetSpec | None:
        """``base in f``: a ``pose(...)`` (with its offsets) given in the frame ``f``, to the world
        (a constant frame) or to the scene object ``f`` is measured from."""
        root = node.base
        while isinstance(root, (ast.Offset, ast.ToolOffset, ast.Above)):
            root = root.base
        if not isinstance(root, ast.PoseLiteral):
            what = f"'{root.id}'" if isinstance(root, ast.Name) else "this target"
            self.error(f"only a pose(...) is given in a frame: {what} is a target in the world already", root.span,
                       "write pose(x, y, z) in frame, or drop the 'in'")
            return None
        frame = self.frame_ref(node.frame)
        local = self.target(node.base)
        if frame is None or local is None:
            return None
        pos, rot = frame.world(local.pos + local.offset, local.rot)
        if frame.base is None:
            return TargetSpec("pose", pos=pos, rot=rot)
        return TargetSpec("object", rot=rot, object_name=frame.base, frame_offset=pos)

    def frame_ref(self, node) -> FrameValue | None:
        """The frame a name after ``in`` refers to: a declared frame in scope, or a scene object
        (its measured pose), or None after an error."""
        if not isinstance(node, ast.Name):
            self.error("a frame's name is wanted after 'in'", node.span, self.argument_hint(node))
            return None
        if node.id in self.frames:
            return self.frames[node.id]
        if node.id in self.objects:
            return FrameValue(np.eye(3), np.zeros(3), node.id)
        if node.id in self.tools:
            self.error(f"'{node.id}' is a tool, not a frame", node.span,
                       "targets are given in frames (frame f = pose(...);); a tool moves with the arm")
            return None
        known = list(self.frames) + list(self.objects)
        self.error(f"unknown frame '{node.id}'", node.span,
                   did_you_mean(node.id, known) or f"define it with 'frame {node.id} = pose(x, y, z);' "
                                                   f"(frames: {', '.join(known)})")
        return None

    def tool_ref(self, node) -> Tool | None:
        """The tool ``\\tool=name`` names, or None after an error."""
        if not isinstance(node, ast.Name):
            self.error("\\tool takes a tool's name, e.g. \\tool=probe", node.span, self.argument_hint(node))
            return None
        if node.id in self.tools:
            return self.tools[node.id]
        if node.id in self.frames:
            self.error(f"'{node.id}' is a frame, not a tool", node.span, "declare a tool with tool t = pose(x, y, z);")
            return None
        self.error(f"unknown tool '{node.id}'", node.span,
                   did_you_mean(node.id, list(self.tools)) or f"define it with 'tool {node.id} = pose(x, y, z);'")
        return None

    def declare(self, defs) -> None:
        """The ``frame`` and ``tool`` definitions of a block, in scope for the whole block (a frame
        may be given in one defined later in it): each name once in the program, every frame
        resolved (a circular chain is an error)."""
        pending: dict[str, ast.FrameDef] = {}
        for d in defs:
            name = d.name.id if isinstance(d.name, ast.Name) else None
            if name is None:
                self.error("a frame or tool needs a name", d.span)
                continue
            first = self.declared.get(name)
            if name in self.objects or name == HERE:
                self.error(f"'{name}' is a built-in name and cannot be a frame or a tool", d.name.span,
                           "choose another name" if name == HERE else
                           f"'in {name}' already gives a target in the measured pose of {name}")
                continue
            if first is not None and first != d.span:
                self.error(f"'{name}' is already defined (line {first.line}): a frame or tool is defined once",
                           d.name.span, "choose another name")
                continue
            self.declared[name] = d.span
            if isinstance(d, ast.ToolDef):
                pose = self.frame_pose(d.pose)
                if pose is not None:
                    self.tools[name] = Tool(name, pose[1], pose[0])
            else:
                pending[name] = d
        for name in list(pending):
            if name in pending:  # (not resolved already as another's base)
                self.resolve_frame(name, pending, ())

    def resolve_frame(self, name: str, pending: dict, chain: tuple[str, ...]) -> FrameValue | None:
        """Resolve the pending frame ``name`` (and the pending frames it is given in)."""
        d = pending[name]
        parent = d.parent
        base: FrameValue | None = FrameValue(np.eye(3), np.zeros(3), None)
        if parent is not None:
            if isinstance(parent, ast.Name) and parent.id in chain + (name,):
                loop = " in ".join(chain[chain.index(parent.id):] + (name, parent.id)) if parent.id in chain \
                    else f"{name} in {name}"
                self.error(f"circular frame definition: {loop}", parent.span,
                           "a frame is given in the world, a scene object or another frame, never in itself")
                pending.pop(name, None)
                return None
            if isinstance(parent, ast.Name) and parent.id in pending:
                base = self.resolve_frame(parent.id, pending, chain + (name,))
                if base is None:
                    pending.pop(name, None)
                    return None
            else:
                base = self.frame_ref(parent)
        pose = self.frame_pose(d.pose)
        pending.pop(name, None)
        if base is None or pose is None:
            return None
        pos, rot = base.world(pose[1], pose[0])
        value = self.frames[name] = FrameValue(rot, pos, base.base)
        return value

    def frame_pose(self, node: ast.PoseLiteral) -> tuple[np.ndarray, np.ndarray] | None:
        """A frame's or tool's ``pose(x, y, z[, rx, ry, rz])``: (rotation (3, 3), position [m] (3,));
        without angles its axes are its base's."""
        if len(node.args) not in (3, 6):
            self.error(f"pose takes 3 (x, y, z) or 6 (x, y, z, rx, ry, rz) values, got {len(node.args)}", node.span)
            return None
        xyz = [self.quantity(a, "length", "a pose position") for a in node.args[:3]]
        ang = [self.quantity(a, "angle", "a pose angle") for a in node.args[3:]]
        if any(v is None for v in xyz + ang):
            return None
        return (euler_xyz(*ang) if ang else np.eye(3)), np.array(xyz, float)

    def argument_hint(self, node) -> str | None:
        """Which procedure's parameter ``node`` was passed as, if it was a call's argument."""
        where = self.bound.get(id(node))
        return None if where is None else f"the argument for the parameter '{where[1]}' of {where[0]}()"

    # -------------------------------------------------------------- modifiers
    def modifiers(self, mods: tuple[ast.Modifier, ...], where: str, name: str | None = None) -> tuple:
        """The values of a statement's (or an ``always``'s) modifiers, each validated.

        Args:
            mods: the modifiers as written.
            where: the kind whose modifiers they may be (``ModSpec.statements``), or ``always``.
            name: the statement's own kind, for messages (default: ``where``).
        """
        out = []
        for m in mods:
            spec = MODIFIERS.get(m.name.lower())  # modifiers are case-insensitive, like keywords
            if spec is None:
                self.error(f"unknown modifier \\{m.name}", m.span,
                           did_you_mean(m.name, list(MODIFIERS), "\\") or
                           "modifiers: " + ", ".join("\\" + k for k in MODIFIERS))
                continue
            if where not in spec.statements:
                # the kinds that take the modifiers of a kind listed (Home those of MoveJ), too
                alike = [n.__name__ for n in statement_nodes().values()
                         if getattr(n, "modifiers_as", None) in spec.statements]
                kinds = [k for k in spec.statements if k != "always"] + alike
                allowed = ", ".join(kinds + (["always"] if "always" in spec.statements else []))
                self.error(f"\\{m.name} does not apply to {name or where} (only to {allowed})", m.span)
                continue
            params = self.params(m, spec)
            cond = self.condition(m, spec)
            if params is None or cond is False:
                continue
            op, value = cond if cond is not None else (None, None)
            built = spec.build(Use(m.name.lower(), params, op, value, m.span))
            if m.frame is not None:
                built = self.wall_in_frame(m, built)
                if built is None:
                    continue
            out.append(built)
        return tuple(out)

    def wall_in_frame(self, m: ast.Modifier, wall) -> WallSpec | None:
        """``\\z-wall>=0.05 in f``: the wall across the frame's own axis in the world, or None after
        an error: across the world axis that one lies along (a frame turned by multiples of 90
        degrees), or else the slanted half-space ``n·p side value + n·o`` of the frame's axis n and
        origin o (``WallSpec.normal``); in a measured frame, that half-space in the object's
        coordinates (``WallSpec.base``), placed in the world when the statement starts."""
        if not isinstance(wall, WallSpec):
            self.error(f"only a wall is given in a frame, not \\{m.name}", m.frame.span, "drop the 'in ...'")
            return None
        frame = self.frame_ref(m.frame)
        if frame is None:
            return None
        normal = frame.rot[:, "xyz".index(wall.axis)]
        k = int(np.argmax(np.abs(normal)))
        if frame.base is not None or abs(abs(normal[k]) - 1.0) > 1e-6:  # measured (placed at run time), or slanted
            return replace(wall, value=float(wall.value + normal @ frame.pos), normal=tuple(float(c) for c in normal),
                           given=f"{wall.axis} {wall.side} {wall.value:g} in {m.frame.id}", base=frame.base)
        sign = 1.0 if normal[k] > 0 else -1.0
        side = wall.side if sign > 0 else ("<=" if wall.side == ">=" else ">=")
        return replace(wall, axis="xyz"[k], side=side, value=float(frame.pos[k] + sign * wall.value))

    def params(self, m: ast.Modifier, spec: ModSpec) -> dict | None:
        values = {k: self.object_name(p.default) if p.dimension == OBJECT else p.default
                  for k, p in spec.params.items()}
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
        example = spec.doc.split("e.g. ")[-1].split(" (")[0] if "e.g." in spec.doc else ""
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
        if dim == "tool":
            tool = self.tool_ref(c.value)
            return False if tool is None else (c.op, tool)
        v = self.checked(c.value, Param(dim, 0.0, lo, hi), f"\\{m.name}")
        return False if v is None else (c.op, v)

    # -------------------------------------------------------------- checks
    def check_walls(self, walls: list[WallSpec], first_motion: bool) -> None:
        by_axis: dict[str, list[WallSpec]] = {}
        walls = [w for w in walls if w.base is None]  # (a measured frame's are placed at run time)
        for w in walls:
            if w.normal is None:  # (walls across a world axis: opposite sides of one coordinate)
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
                    if w.normal is not None:  # slanted: by how much it is beyond
                        m = float(w.margin(p))
                        if m < 0:
                            bad.append(f"{frame} {-1e3 * m:.1f} mm beyond {w.text}")
                        continue
                    x = p["xyz".index(w.axis)]
                    if (w.side == ">=" and x < w.value) or (w.side == "<=" and x > w.value):
                        bad.append(f"{frame} {w.axis} = {x:.3f} m")
                if bad:
                    self.error("the robot's start already violates this wall: " + ", ".join(bad), w.span,
                               "move the wall or start the arm on the allowed side")

    def check_pose(self, pos: np.ndarray, walls, span: ast.Span, nominal: bool = False,
                   tool: Tool | None = None, rot: np.ndarray | None = None) -> None:
        """A constant Cartesian target of the controlled point (the TCP, or ``tool``'s point
        with orientation ``rot``): the TCP within reach, and the point on the allowed side of the
        statement's own TCP walls, farther from each than the robust bound keeps the TCP (its position
        uncertainty plus the planner's slack; ``controller.planned_position``)."""
        why = self.robot.reach_error(pos if tool is None else tool.tcp_of(pos, rot)[0])
        if why is not None:
            self.error(why, span)
            return
        self.check_frame("the target", "tcp" if tool is None else TOOL_POINT, pos, walls, span, nominal)

    @cached_property
    def kinematics(self):
        """The robot's kinematic model (``robot.model.RobotModel``), built once per program, when a
        joint goal needs it (``RobotModel.kinematics_of``: kept with the robot's spec)."""
        from reactive_lang.robot.model import RobotModel

        return RobotModel.kinematics_of(self.robot)

    def joint_goal(self, q, head: Head, span: ast.Span) -> TargetSpec:
        """A constant joint goal (``MoveJ``, ``Home``) [rad] (n,) as a target, checked: every frame
        a wall of the statement names (TCP, elbow) is, at the goal posture, on the wall's allowed
        side and outside its robust margin; otherwise the move could never end (an error).  And
        no joint of the arm, nor the TCP, lies below the table's surface (``StartState.table_z``)
        at the goal posture: the arm would press into the table (an error, unless the move is a
        guarded search, ``\\until``)."""
        goal = np.array(q, float)
        table = self.start.table_z if self.start is not None else None
        if table is not None and head.settings.until_force_n is None:
            name, z = self.kinematics.lowest_point(goal)
            if z < table:
                self.error(f"at the goal posture the arm's {name} lies {1e3 * (table - z):.1f} mm below the table's "
                           f"surface (z = {table:g} m): the arm would press into the table", span,
                           "choose joint angles that keep the arm above the table")
        walls = head.settings.walls
        if walls:
            model = self.kinematics
            tool = head.settings.tool  # (with one, the walls on the TCP hold the tool's point)
            for frame, name in (("tcp" if tool is None else TOOL_POINT, self.robot.tcp), ("elbow", self.robot.elbow)):
                if any(frame in w.frames for w in walls):
                    pos, rot = model.frame_pose(goal, name)
                    if frame == TOOL_POINT:
                        pos = tool.point(pos, rot)[0]
                    self.check_frame(f"the goal posture's {frame}", frame, pos, walls, span, head.settings.nominal)
        return TargetSpec("joints", q=goal)

    def check_frame(self, what: str, frame: str, pos: np.ndarray, walls, span: ast.Span, nominal: bool) -> None:
        """``frame`` at ``pos`` [m] (3,) where a statement ends: on the allowed side of each of the
        statement's walls on that frame, and farther from it than the robust bound keeps the frame
        (not a wall in a measured frame: placed at run time, ``lower.check_start``)."""
        for w in walls:
            if frame not in w.frames or w.base is not None:
                continue
            m = float(w.margin(pos))
            inset = WALL_TARGET_SLACK + (0.0 if nominal else float(w.unc.dp + w.unc.nu_p))
            if m < 0:
                self.error(f"{what} lies beyond its own wall {w.text} (line {w.span.line}) "
                           f"by {-1e3 * m:.1f} mm: the move could never end", span, "move the target or the wall")
            elif m < inset:
                self.error(f"{what} lies {1e3 * m:.1f} mm inside its wall {w.text} "
                           f"(line {w.span.line}), within the {1e3 * inset:.1f} mm the robust bound keeps the {frame} "
                           "from it: the move could never end", span,
                           "move the target or the wall, or lower the wall's uncertainty")

    def raised_limits(self, always: tuple, own: tuple) -> None:
        """Warn where a statement's own limit raises one an ``always`` declaration set (it
        overrides it: the statement's value is used)."""
        caps = {v.key: v for v in always if isinstance(v, Setting) and v.key in LIMIT_KEYS}
        for v in own:
            cap = caps.get(getattr(v, "key", None)) if isinstance(v, Setting) else None
            if cap is not None and v.value > cap.value and v.span is not None:
                where = f" (line {cap.span.line})" if cap.span is not None else ""
                self.warn(f"this {v.key.replace('_', ' ')} limit ({v.value:g}) raises the always one ({cap.value:g}"
                          f"{where}) for this statement", v.span, "a statement's own limit overrides the always one")

    def duplicates(self, mods: tuple[ast.Modifier, ...]) -> None:
        """Warn about a modifier given twice in one statement (the later one wins; walls add up)."""
        seen: dict[str, ast.Span] = {}
        for m in mods:
            name = m.name.lower()
            if name in seen and not name.endswith("-wall"):
                self.warn(f"\\{m.name} is given twice (first at column {seen[name].column}); the later one is used",
                          m.span)
            seen.setdefault(name, m.span)

    # -------------------------------------------------------------- statements
    def text(self, span: ast.Span) -> str:
        """The source text of ``span`` (a statement), all its lines, comments dropped and each run of
        whitespace one space: ``MoveTo a with \\speed<=0.3;`` of a statement written on two lines."""
        if not 1 <= span.line <= span.end_line <= len(self.lines):
            return ""
        lines = self.lines[span.line - 1 : span.end_line]
        lines[-1] = lines[-1][: span.end_column]
        lines[0] = lines[0][span.column - 1 :]
        return " ".join(word for line in lines for word in line.split("#", 1)[0].split())

    def run(self) -> CompiledProgram:
        self.procedures = self.definitions([self.place(st) if getattr(st, "defines", False) else st
                                            for st in self.program.statements])
        out = self.block(self.program.statements)
        for name, proc in self.procedures.items():
            if name not in self.called:
                self.warn(f"the procedure '{name}' is never called (its body is checked only where it is called)",
                          proc.name.span, "call it, or remove it")
        if self.diags:
            unique = {(d.span, d.message): d for d in self.diags}  # a procedure's body compiled at each call
            self.diags[:] = sorted(unique.values(), key=lambda d: (d.span.line, d.span.column))
        return CompiledProgram(out, self.program.file, tuple(dict.fromkeys(self.warnings)))

    def definitions(self, statements) -> dict:
        """The program's procedures (``def`` at the top level) by name; a duplicate is an error."""
        procs: dict = {}
        for st in statements:
            if getattr(st, "defines", False):
                first = procs.get(st.name.id)
                if first is not None:
                    self.error(f"the procedure '{st.name.id}' is defined twice (first at line {first.span.line})",
                               st.name.span, "rename one of them")
                else:
                    procs[st.name.id] = st
        return procs

    def block(self, statements, *, loop: bool = False, conditional: bool = False,
              procedure: bool = False) -> tuple[CompiledStatement, ...]:
        """The statements of a block, compiled in order.  ``let`` and ``always`` hold until the
        block ends; ``loop``: the block is a loop's body (``break`` may end it); ``conditional``:
        it runs only when a condition holds; ``procedure``: a procedure's body (``return`` may end
        it, and a ``break`` there cannot end a loop around the call)."""
        saved = (self.always, dict(self.names), dict(self.let_spans), self.loops, self.conditionals,
                 dict(self.frames), dict(self.tools))
        if procedure:
            self.loops = 0
        self.loops += loop
        self.conditionals += conditional
        if loop:  # a later iteration starts where the body ended
            self.last_pose = None
        out: list[CompiledStatement] = []
        stopped, warned_stop = None, False  # the first Stop's span; statements after it were warned about
        top = statements is self.program.statements
        memo = self.memo if top else None
        try:
            self.declare([self.place(st) for st in statements if isinstance(st, (ast.FrameDef, ast.ToolDef))])
            if memo is not None:
                memo.begin(self)
            for st in statements:
                if isinstance(st, (ast.FrameDef, ast.ToolDef)):
                    continue  # (declared for the whole block above)
                if stopped is not None and not warned_stop:
                    self.warn(f"this statement is never executed: the program stops at line {stopped.line}", st.span,
                              "remove it, or move the Stop")
                    warned_stop = True
                if isinstance(st, (ast.Let, ast.Always)) or getattr(st, "defines", False):
                    before = memo.snapshot(self) if memo is not None else None
                    if isinstance(st, ast.Let):
                        if memo is not None and self.reused_let(st, memo):
                            continue
                        self.let(self.place(st))
                    elif isinstance(st, ast.Always):
                        self.always += self.modifiers(self.place(st).modifiers, "always")
                    elif statements is not self.program.statements:
                        self.error("a procedure is defined only at the top level of a program", st.span,
                                   "move the def out of the block")
                    if memo is not None:
                        memo.after(self, st, before)
                    continue
                compiled = self.reused_or_compiled(st, out[-1] if out else None, memo)
                if compiled is not None:
                    if out:
                        self.check_zone(out[-1], compiled)
                    out.append(compiled)
                    if compiled.ends_program and stopped is None:  # the statements after it never run
                        stopped = st.span
            if top and out:
                self.check_zone(out[-1], None)
            if loop or conditional:  # the arm is where the block left it, or where it was before
                self.last_pose = None
        finally:
            (self.always, self.names, self.let_spans, self.loops, self.conditionals, self.frames,
             self.tools) = saved
        return tuple(out)

    def reused_let(self, st: ast.Let, memo) -> bool:
        """Whether ``memo`` (at the top level) keeps what ``let`` statement ``st`` sets, and it is set."""
        step = memo.step(self, st)
        if step is None:
            return False
        self.names[st.name] = step
        self.let_spans[st.name] = st.span
        return True

    def reused_or_compiled(self, st, previous: CompiledStatement | None, memo) -> CompiledStatement | None:
        """``statement(st)``; with ``memo`` (at the top level), the compiled form the memo keeps of
        ``st`` where it would compile the same (``lang/compile_memo.py``).  ``previous``: the
        statement compiled before it in the block (its fly-by zone is checked against ``st``)."""
        if memo is None:
            return self.statement(self.place(st))
        if getattr(st, "is_block", False):
            before = memo.snapshot(self)
            compiled = self.statement(self.place(st))
            memo.after(self, st, before)
            return compiled
        key = memo.key(self, st, previous)
        compiled = memo.get(key)
        if compiled is not None:
            return self.leaf(compiled, st)
        counts = self.diags_and_warnings()
        compiled = self.statement(self.place(st))
        memo.put(key, compiled, counts == self.diags_and_warnings())
        return compiled

    def check_zone(self, st: CompiledStatement, after: CompiledStatement | None) -> None:
        """A fly-by zone (``\\zone=r``) of ``st`` against the statement ``after`` it in the same
        block (None: the program's end).  A zone larger than half the distance from its target to
        the next move's, both constant, is an error; a zone that can never hand over (a ``Wait``,
        a condition or the program's end comes next: the move ends at rest) is a warning.  Where
        the next move is known only at run time (the next iteration, after a call's return) the
        interpreter reduces the zone to half the distance (``runtime/program.py``)."""
        r = st.settings.zone
        if r is None:
            return
        span = next((v.span for v in reversed(st.modifiers) if getattr(v, "key", None) == "zone"), None) or st.span
        move, through = first_motion(() if after is None else (after,))
        if move is None:
            if after is None or not through:
                what = "the program's end" if after is None else f"'{after.kind}' (line {after.span.line})"
                self.warn(f"\\zone has no effect here: {what} comes next, so the move ends at rest", span,
                          "a zone hands over only to a move that follows with no Wait or condition between")
            return
        a, b = self.end_point(st), self.end_point(move)
        if a is None or b is None:
            return
        half = 0.5 * float(np.linalg.norm(b - a))
        if r > half:
            self.error(f"\\zone={1e3 * r:g}mm is larger than half the distance to the next target "
                       f"(line {move.span.line}): {1e3 * half:.1f} mm", span,
                       f"a zone of at most {1e3 * half:.1f} mm (half of {2e3 * half:.1f} mm)")

    def end_point(self, st: CompiledStatement) -> np.ndarray | None:
        """Where a move leaves its controlled point when the program alone decides it [m] (3,): a
        constant pose's position; at a joint goal (``MoveJ``, ``Home``) the TCP, or the tool's
        point, in the goal posture; None where it is known only at run time."""
        t = st.target
        if t is None:
            return None
        if t.kind == "pose":
            return t.pos + t.offset
        if t.kind == "joints":
            pos, rot = self.kinematics.frame_pose(t.q, self.robot.tcp)
            tool = st.settings.tool
            return pos if tool is None else tool.point(pos, rot)[0]
        return None

    def let(self, st: ast.Let) -> None:
        t = self.target(st.target)
        if self.object_name(st.name) is not None or st.name in (HERE, OBJECT_ALIAS):
            self.error(f"'{st.name}' is a built-in name and cannot be redefined", st.span)
        elif t is not None:
            keyword = next((k for k in STATEMENT_KEYWORDS if k.lower() == st.name.lower()), None)
            if keyword is not None:
                self.warn(f"'{st.name}' is also the statement {keyword}: 'MoveTo {st.name}' goes to this pose, "
                          f"'{keyword};' is the statement", st.span, "choose another name to avoid the confusion")
            if st.name in self.let_spans:
                self.warn(f"'{st.name}' is defined again (first at line {self.let_spans[st.name].line}); "
                          "the later definition is used from here on", st.span)
            self.names[st.name] = t
            self.let_spans[st.name] = st.span

    def statement(self, st) -> CompiledStatement | None:
        """One statement, compiled with the ``always`` modifiers before its own (None after an
        error): the checks common to every kind, then the kind's own ``compile``.  A block kind
        (``Repeat``, ``If``, a call, ...) gets only its own modifiers: the ``always`` ones apply to
        the statements it runs."""
        span, text = st.span, self.text(st.span)
        own_mods = getattr(st, "modifiers", None)
        if own_mods is None:  # a kind without modifiers (Stop): no always ones either
            return self.leaf(st.compile(self, Head(span, text, (), settings_of(()))), st)
        self.duplicates(own_mods)
        own = self.modifiers(own_mods, getattr(st, "modifiers_as", type(st).__name__), type(st).__name__)
        if getattr(st, "is_block", False):
            return st.compile(self, Head(span, text, own, settings_of(own)))
        always = self.always
        self.raised_limits(always, own)
        mods = always + own
        settings = settings_of(mods)
        self.check_walls(settings.walls, not self.moved)
        if settings.visibility is not None and (not self.camera or self.robot.camera is None):
            none, fix = ((f"the robot '{self.robot.name}' has none (its profile has no [camera])",
                          "give the profile a [camera] (docs/robots.md)") if self.robot.camera is None
                         else ("this run has none (--no-camera)", "run with the camera"))
            self.error(f"\\visibility needs the camera, and {none}", settings.visibility.span or span,
                       f"{fix}, or drop \\visibility")
        if settings.zone is not None and settings.until_force_n is not None:
            self.error("a guarded move (\\until) ends where it touches: it cannot fly by (\\zone)", span,
                       "drop \\zone or \\until")
            return None
        compiled = st.compile(self, Head(span, text, mods, settings))
        if compiled is not None:
            self.check_table(compiled, getattr(getattr(st, "target", None), "span", span))
        return self.leaf(compiled, st)

    def check_table(self, st: CompiledStatement, span: ast.Span) -> None:
        """A constant Cartesian target below the table's surface (``StartState.table_z``) can never
        be reached: an error, unless the statement is a guarded search (``\\until``), which is
        meant to stop on the table."""
        target, table = st.target, self.start.table_z if self.start is not None else None
        if table is None or target is None or target.kind != "pose" or st.until_force_n is not None:
            return
        z = float(target.pos[2] + target.offset[2])
        if z < table:
            self.error(f"the target lies {1e3 * (table - z):.1f} mm below the table's surface (z = {table:g} m): "
                       "the arm would press into the table", span,
                       "raise the target, or search for the table with \\until force>...N")

    def leaf(self, compiled: CompiledStatement | None, st) -> CompiledStatement | None:
        """A statement that moves (or holds) the arm was compiled: the start checks were its."""
        if not getattr(st, "is_block", False):
            self.moved = True
            target = getattr(compiled, "target", None)
            if target is not None and target.kind == "pose":
                self.last_pose = target.pos + target.offset
                self.last_tool = compiled.settings.tool
            elif target is not None and target.kind != "hold":
                self.last_pose = None  # an object's, here (a guarded stop), a joint goal's: known at run time
        return compiled

    # -------------------------------------------------------------- structure
    def count(self, value: ast.Value) -> int | None:
        """A ``repeat`` count: a positive whole bare number."""
        if not isinstance(value, ast.Quantity):
            got = value.id if isinstance(value, ast.Name) else "a pose"
            self.error(f"a repeat count must be a positive whole number, got '{got}'", value.span,
                       "write e.g. repeat 3 { ... }")
            return None
        if value.dimension == ast.INVALID:
            return None
        n = value.value
        if value.dimension is not None or n != int(n) or n < 1:
            self.error(f"a repeat count must be a positive whole number, got '{value.text}'", value.span,
                       "a bare whole number of at least 1, e.g. repeat 3 { ... }")
            return None
        if n > MAX_REPEAT:
            self.error(f"a repeat count of at most {MAX_REPEAT}, got '{value.text}'", value.span,
                       "use while with a condition for a loop that runs until something happens")
            return None
        return int(n)

    def flow(self, st, what: str) -> bool:
        """``break`` (``what`` = "loop") or ``return`` ("procedure") where it can end something."""
        if what == "loop" and self.loops == 0:
            self.error("break outside a loop", st.span, "break ends the innermost repeat or while")
            return False
        if what == "procedure" and not self.calls:
            self.error("return outside a procedure", st.span, "return ends the procedure it is in (def ...)")
            return False
        return True

    def call(self, node, head: Head):
        """A call ``name(args)``: the procedure's body compiled with its parameters bound to the
        arguments (so every static check of the body applies to this call), or None after an error.

        Returns:
            (the procedure's name, its compiled body), or (name, None) for a call nested too deep
            under a condition (it fails when it is reached), or None after an error.
        """
        name = node.name.id
        proc = self.procedures.get(name)
        if proc is None:
            hint = did_you_mean(name, list(self.procedures))
            self.error(f"unknown procedure '{name}'", node.name.span,
                       hint or (f"procedures: {', '.join(self.procedures)}" if self.procedures
                                else f"define it with def {name}(...) {{ ... }}"))
            return None
        self.called.add(name)
        params = ", ".join(p.id for p in proc.params)
        if len(node.args) != len(proc.params):
            self.error(f"{name}() takes {len(proc.params)} argument{'s' * (len(proc.params) != 1)}, "
                       f"got {len(node.args)}", node.span, f"def {name}({params}) at line {proc.span.line}")
            return None
        if len(self.calls) >= MAX_CALL_DEPTH:
            chain = " → ".join(n for n, _ in self.calls[-4:]) + f" → {name}"
            first = next((c for n, c in self.calls if n == name), self.calls[0][1])
            if self.conditionals > first:
                return name, None  # it may never be reached: refused when it is
            self.error(f"procedure calls nest deeper than {MAX_CALL_DEPTH} (… {chain}): the recursion never ends",
                       node.span, "end the recursion under a condition (if, while), or use repeat")
            return None
        self.expansions += 1
        if self.expansions > MAX_EXPANSIONS:
            if self.expansions == MAX_EXPANSIONS + 1:
                self.error(f"the program makes more than {MAX_EXPANSIONS} procedure calls in its text", node.span,
                           "fewer nested calls: a loop can repeat one call")
            return None
        for param, arg in zip(proc.params, node.args):
            self.bound[id(arg)] = (name, param.id)
        body = ast.substitute(proc.body, {p.id: a for p, a in zip(proc.params, node.args)})
        self.calls.append((name, self.conditionals))
        try:
            return name, self.block(body, procedure=True)
        finally:
            self.calls.pop()

    def test(self, node):
        """A condition (``if``, ``while``) compiled and checked, or None after an error."""
        from reactive_lang.lang import conditions as cd

        if isinstance(node, ast.BoolOp):
            left, right = self.test(node.left), self.test(node.right)
            return None if left is None or right is None else cd.Both(left, right, node.op == "or")
        if isinstance(node, ast.Not):
            inner = self.test(node.operand)
            return None if inner is None else cd.Negation(inner)
        if isinstance(node, ast.Measure):
            m = self.measure(node)
            if m is None:
                return None
            if not isinstance(m[0], (cd.Visible, cd.Holding)):
                self.error(f"'{node.name}' is {_article(m[1])}, not true or false", node.span,
                           f"compare it, e.g. {node.name}{'(...)' if node.args else ''} > "
                           f"{'10N' if m[1] == 'force' else '5cm'}")
                return None
            return m[0]
        if isinstance(node, ast.Compare):
            if node.op == "=":
                self.error("'=' in a condition: compare with '=='", node.span, "write ==")
                return None
            sides = []
            for side in (node.left, node.right):
                if isinstance(side, ast.Measure):
                    m = self.measure(side)
                    if m is not None and isinstance(m[0], (cd.Visible, cd.Holding)):
                        self.error(f"'{side.name}' is true or false: it cannot be compared", side.span,
                                   f"use it alone, e.g. if {side.name}({', '.join('obj' for _ in side.args)}) {{ … }}"
                                   if side.args else f"use it alone, e.g. if {side.name} {{ … }}")
                        m = None
                    sides.append(m)
                else:
                    sides.append(("const", side))
            if any(x is None for x in sides):
                return None
            dims = [d for kind, d in sides if not isinstance(kind, str)]
            if not dims:
                self.error("this comparison compares two numbers: it measures nothing", node.span,
                           "compare force, distance(a, b) with a number")
                return None
            dim = dims[0]
            if any(d != dim for d in dims):
                self.error(f"this comparison compares {_article(dims[0])} with {_article(dims[1])}", node.span)
                return None
            values = []
            for kind, v in sides:
                if isinstance(kind, str):
                    x = self.quantity(v, dim, f"a comparison with {_article(dim)}")
                    if x is None:
                        return None
                    values.append(cd.Number(x))
                else:
                    values.append(kind)
            return cd.Compare(values[0], node.op, values[1])
        got = getattr(node, "text", None) or type(node).__name__
        self.error(f"'{got}' is not a condition", node.span, "e.g. force > 10N, visible(object)")
        return None

    def measure(self, node: ast.Measure):
        """What ``node`` measures: (the condition part, its dimension), or None after an error."""
        from reactive_lang.lang import conditions as cd

        name, n = node.name.lower(), len(node.args)
        arity = MEASURES.get(name)
        if arity is None:
            hint = did_you_mean(node.name, list(MEASURES))
            self.error(f"unknown measurement '{node.name}'", node.span,
                       hint or "conditions measure " + ", ".join(MEASURE_FORMS))
            return None
        if n != arity:
            self.error(f"{name} takes {arity} argument{'s' * (arity != 1)}, got {n}", node.span,
                       "e.g. " + MEASURE_FORMS[list(MEASURES).index(name)])
            return None
        if name == "force":
            return cd.Force(), "force"
        if name == "holding":
            return cd.Holding(), None
        if name == "visible":
            obj = node.args[0]
            name = self.object_name(obj.id) if isinstance(obj, ast.Name) else None
            if name is None:
                got = obj.id if isinstance(obj, ast.Name) else self.text(obj.span)
                self.error(f"visible() takes an object of the scene, not '{got}'", obj.span,
                           (did_you_mean(got, list(self.objects)) if isinstance(obj, ast.Name) else None)
                           or self.objects_hint())
                return None
            if not self.camera or self.robot.camera is None:
                self.error(f"visible({obj.id}) is never measured: this run has no camera", node.span,
                           "run with the camera, or test something else (force, distance)")
                return None
            return cd.Visible(name), None
        a, b = self.target(node.args[0]), self.target(node.args[1])
        if a is None or b is None:
            return None
        return cd.Distance(a, b, settings_of(self.always).tool), "length"

    # -------------------------------------------------------------- statements
def tools_in(statements) -> tuple[Tool, ...]:
    """Every tool a statement of ``statements`` (compiled, with the blocks they hold) uses,
    once each: the frames a driver's snapshots must carry before those statements run."""
    found: dict[int, Tool] = {}
    stack = list(statements)
    while stack:
        st = stack.pop()
        if not isinstance(st, CompiledStatement):
            continue
        if st.settings.tool is not None:
            found.setdefault(id(st.settings.tool), st.settings.tool)
        for f in fields(st):
            value = getattr(st, f.name)
            if isinstance(value, tuple):
                stack.extend(value)
    return tuple(found.values())


def euler_xyz(rx: float, ry: float, rz: float) -> np.ndarray:
    """Rotation from XYZ Euler angles [rad]: R = Rx(rx) Ry(ry) Rz(rz)."""
    cx, sx, cy, sy, cz, sz = np.cos(rx), np.sin(rx), np.cos(ry), np.sin(ry), np.cos(rz), np.sin(rz)
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return Rx @ Ry @ Rz


def compile_program(program: ast.Program, source: str | None = None, start: StartState | None = None,
                    objects: tuple[str, ...] = DEFAULT_OBJECTS, robot: RobotSpec | None = None,
                    camera: bool = True) -> CompiledProgram:
    """Compile a parsed program.

    Args:
        program: the AST.
        source: its text (for error rendering and statement labels).
        start: frame positions at the start, for checks before motion (optional).
        objects: names of the scene's objects (``Scenario.object_names``), first the one
            ``object`` names.
        robot: the arm the program is for (default: the project's own).
        camera: the run has a camera (without one, ``\\visibility`` is an error).

    Raises:
        RlangError: every semantic error of the program.
    """
    c = Compiler(program, source, start, objects, robot or default_spec(), camera)
    result = c.run()
    if c.diags:
        raise RlangError(c.diags, source)
    return result


def diagnose(program: ast.Program, source: str, start: StartState | None, objects: tuple[str, ...],
             robot: RobotSpec, memo=None, place=None) -> tuple[list[Diagnostic], tuple[Diagnostic, ...]]:
    """What ``compile_program`` reports of ``program``: (its errors, sorted; its warnings), with
    the top-level statements that compiled without a diagnostic in ``memo``'s last compile reused
    where nothing they read changed (``lang/compile_memo.StatementMemo``; the language server's).
    ``place``: a top-level statement itself for a stand-in of it (``IncrementalParser.place``: the
    program may have stand-ins for the statements that moved, of which only the span is read
    where the memo has the statement).  Other arguments as ``compile_program``.  The compiled
    program is not returned: a reused statement keeps the span of where it was compiled."""
    c = Compiler(program, source, start, objects, robot, memo=memo, place=place)
    try:
        result = c.run()
    finally:
        if memo is not None:
            memo.finish()
    return c.diags, result.warnings


def compile_source(source: str, file: str, start: StartState | None = None,
                   objects: tuple[str, ...] = DEFAULT_OBJECTS, robot: RobotSpec | None = None,
                   camera: bool = True) -> CompiledProgram:
    """Parse and compile a program's text, reporting every error at once: the syntax errors, or,
    when the file parses, its value errors (a bad unit, a non-finite number) together with the
    compiler's (less those about the same offending values).  Arguments as ``compile_program``.

    Raises:
        RlangError: every error found.
    """
    program, diags = parse_collecting(source, file)
    if program is None:
        raise RlangError(diags, source)
    c = Compiler(program, source, start, objects, robot or default_spec(), camera)
    result = c.run()
    found = diags + c.diags  # (the compiler passes over the values the parser refused)
    if found:
        found.sort(key=lambda d: (d.span.line, d.span.column))
        raise RlangError(found, source)
    return result

