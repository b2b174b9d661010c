"""The reference text of every statement and modifier: one source for docs/language.md's tables
and for the language server's hover and completion documentation.

The prose is here; what a modifier takes (parameters, units, defaults, ranges, the condition,
the statements it applies to) comes from its spec (``MODIFIERS``).  docs/language.md's two tables
are generated between ``<!-- generated: … -->`` markers::

    python -m reactive_lang.lang.docs           # rewrite them
    python -m reactive_lang.lang.docs --check   # exit 1 if they drifted (tests/test_lsp.py checks it too)
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass
from pathlib import Path

from reactive_lang.lang.modifiers import MODIFIERS, OBJECT, ModSpec
from reactive_lang.lang.units import SI_UNIT


@dataclass(frozen=True)
class StatementHelp:
    """A statement's reference entry.

    Attributes:
        syntax: its form, e.g. ``MoveTo <target> [with <modifier>...];``.
        meaning: what it does (Markdown).
        example: one complete statement.
    """

    syntax: str
    meaning: str
    example: str


@dataclass(frozen=True)
class ModifierHelp:
    """The prose of a modifier's reference entry (the rest is its ``ModSpec``).

    Attributes:
        effect: what it does (Markdown).
        default: the default of its condition's value, in words (modifiers with a condition and no
            parameters: the limit that holds without it), or None.
        example: an example, for the modifiers whose ``ModSpec.doc`` gives none (``e.g. …``).
    """

    effect: str
    default: str | None = None
    example: str | None = None


#: Keyed by the keyword's canonical spelling (``parser.STATEMENT_KEYWORDS``).
STATEMENTS: dict[str, StatementHelp] = {
    "MoveTo": StatementHelp(
        "MoveTo <target> [with <modifier>...];",
        "task-space goal for the TCP (position and orientation), Ruckig re-planned every cycle",
        "MoveTo pose(0.4, 0.1, 0.3);"),
    "MoveC": StatementHelp(
        "MoveC <via>, <target> [with <modifier>...];",
        "circular move of the TCP, or with `\\tool` of the tool's point (RAPID's MoveC): on the arc of the circle "
        "through its start, the via point and the target, within 1 mm while no constraint acts, at the path speed (the centripetal acceleration "
        "within half the `\\accel` limit); the orientation turns from the start's to the target's at a constant "
        "rate (the via point's orientation is not used); both points constant poses; the modifiers of a "
        "`MoveTo`; three collinear or coincident points are an error before motion "
        "([fly-by zones and arcs](#fly-by-zones-and-arcs))",
        "MoveC pose(0.45, 0.10, 0.40), pose(0.45, 0.00, 0.50);"),
    "MoveJ": StatementHelp(
        "MoveJ [<n angles>] [with ...];",
        "joint-space goal, one angle per joint of the robot (7 for the default arm, 6 for the UR5): Ruckig in "
        "joint space at half the joint speed limits (`\\joint-speed`)",
        "MoveJ [0, -45deg, 0, -135deg, 0, 90deg, 45deg];"),
    "Home": StatementHelp(
        "Home [with ...];",
        "joint-space move to the robot's home posture (its profile's `home`; the default arm's ready pose; "
        "`rlang robots --json` shows it), with the modifiers a `MoveJ` takes (`\\joint-speed`, `\\timeout`, "
        "`\\until`, walls, `\\visibility`, `\\nominal`; not `\\compliant-behaviour`: a joint-space move has no "
        "task-space admittance, and one declared by `always` does not apply to it)",
        "Home with \\joint-speed<=0.3;"),
    "Wait": StatementHelp(
        "Wait <duration> [with ...];",
        "hold the pose, still reactive: compliance and constraints stay active; ends when the time is up and "
        "the arm is at rest",
        "Wait 2s with \\compliant-behaviour;"),
    "Stop": StatementHelp("Stop;", "bring the arm to rest and end the program", "Stop;"),
    "Grasp": StatementHelp(
        "Grasp <object> [with ...];",
        "take the object in the fingers: the TCP to 10 cm above it (its position from the camera, as for "
        "`MoveTo object`) while the fingers open (a box: the hand turns about the vertical to the yaw the "
        "camera estimates, the fingers across its narrower side), straight down to the grip, close with `\\force` (default 20 N "
        "per finger), then confirm from the gripper's opening and force; held, the object's mass goes into the "
        "controller's dynamics and torque limits and `holding` is true, else the statement fails with the reason "
        "(`missed ball: the fingers closed to 36 mm …`). The modifiers a `MoveTo` takes apply to the motion. "
        "Held by friction: an object that slips out later is a `drop` event and fails the statement running",
        "Grasp ball with \\speed<=0.3;"),
    "Release": StatementHelp(
        "Release [with ...];",
        "let go of the held object: the fingers open fully with the arm held, then the TCP retreats 8 cm "
        "straight up (a move, with the modifiers a `MoveTo` takes)",
        "Release;"),
    "Open": StatementHelp(
        "Open [with \\width=… \\speed=…];",
        "open the fingers fully, or to `\\width`, at the statement's own `\\speed` (the opening's rate, "
        "default 0.1 m/s), the arm held; fails if they stop short",
        "Open with \\width=5cm;"),
    "Close": StatementHelp(
        "Close [with \\width=… \\force=… \\speed=…];",
        "close the fingers fully, or to `\\width`, pushing with at most `\\force` per finger; completes "
        "when they have settled, at the opening or against what is between them (`Grasp` takes an object)",
        "Close with \\force=30N;"),
    "let": StatementHelp("let <name> = <target>;", "a named pose", "let park = pose(0.3, 0, 0.49);"),
    "always": StatementHelp("always <modifier>...;", "constraints/behaviours for every following statement",
                            "always \\z-wall>=0.1 \\speed<=0.3;"),
    "frame": StatementHelp("frame <name> = pose(x, y, z[, rx, ry, rz]) [in <frame>];",
                           "a work-object frame (RAPID `wobjdata`): its origin and axes in the world, in another "
                           "frame, or in a scene object's measured pose (`in ball`); targets are then given in it "
                           "with `pose(...) in <name>` ([frames and tools](#frames-and-tools))",
                           "frame fixture = pose(0.40, 0.00, 0.10, 0, 0, 90deg);"),
    "tool": StatementHelp("tool <name> = pose(x, y, z[, rx, ry, rz]);",
                          "a tool (RAPID `tooldata`): its point and axes in the TCP frame; `\\tool=<name>` makes "
                          "a statement control that point instead of the TCP "
                          "([frames and tools](#frames-and-tools))",
                          "tool probe = pose(0, 0, 0.05);"),
    "def": StatementHelp("def <name>(<params>) { ... }",
                         "a procedure; its parameters stand for poses, objects or quantities; call it with "
                         "`<name>(<args>);` ([structure](#structure-procedures-loops-conditions))",
                         "def nudge(d) { MoveTo here + (0, 0, d); } nudge(2cm);"),
    "repeat": StatementHelp("repeat <N> [with \\timeout=t] { ... }", "run the block N times",
                            "repeat 3 { Wait 1s; }"),
    "while": StatementHelp("while <condition> [with \\timeout=t] { ... }",
                           "run the block while the condition on what is sensed holds (`force`, `visible(obj)`, "
                           "`distance(a, b)`, `holding`)",
                           "while force < 30N { MoveTo here + (0, 0, -1cm) with \\speed<=2cm/s; }"),
    "if": StatementHelp("if <condition> { ... } [else { ... }]", "one block or the other, on what is sensed now",
                        "if force > 15N { MoveTo here + (0, 0, 5cm); } else { Stop; }"),
    "return": StatementHelp("return;", "end the procedure it is in",
                            "def f() { if force > 10N { return; } Wait 1s; } f();"),
    "break": StatementHelp("break;", "end the innermost loop",
                           "repeat 5 { if force > 10N { break; } Wait 0.1s; }"),
}

#: Keyed by the modifier's name (a key of ``MODIFIERS``).
MODIFIER_HELP: dict[str, ModifierHelp] = {
    "compliant-behaviour": ModifierHelp(
        "admittance filter on the TCP position (eqs. 13-14) driven by the sensorless force estimate, with "
        "mass `M` [kg] and damping `D` [N·s/m]",
        example="\\compliant-behaviour(M=2, D=30)"),
    "visibility": ModifierHelp(
        "keep the whole object in the camera image (the object `of` names, default the scene's first; eq. 33: each edge of its exact silhouette `margin` inside "
        "the border of the clear view, the image less what the gripper's fingers hide; and the arm's own links "
        "out of the line of sight), robust (Section 5); each edge moves at most `max_rate`; released once the "
        "object is nearer than `near` (the end of a grasp)",
        example="\\visibility(margin=10px)"),
    "x-wall": ModifierHelp("virtual wall on TCP and elbow (`links`): the allowed side of a plane normal to "
                           "the world axis; `... in <frame>`: normal to the frame's axis, slanted where the "
                           "frame is ([frames and tools](#frames-and-tools)); while the gripper holds an "
                           "object, a wall on the TCP also keeps the object's sphere inside (its row "
                           "`wall_held(<object>)_…`, checked from the object's true position)"),
    "speed": ModifierHelp("TCP speed, the norm of its velocity (see \"Motion\" below); on `Open` and `Close` "
                          "the fingers' (the opening's rate, default 0.1 m/s; an `always \\speed` does not "
                          "apply to them)", "0.5 m/s"),
    "accel": ModifierHelp("TCP acceleration, the norm", "2 m/s²"),
    "orientation-speed": ModifierHelp("the tool's angular speed, the norm", "1 rad/s"),
    "joint-speed": ModifierHelp("`MoveJ`, `Home`: the share of each joint's speed (and acceleration) limit, a "
                                "bare number", "0.5"),
    "timeout": ModifierHelp("fail the statement after this long", "30 s"),
    "until": ModifierHelp(
        "guarded move (like RAPID SearchL): on contact the arm brakes to rest at the statement's limits and the "
        "statement completes; reaching the target without contact is a failure (`no contact`); `here` is then "
        "the pose it stopped at (about one braking distance past the contact: v²/2a + v·a/2j at the "
        "statement's limits from a steady speed v, 7.5 mm at 0.1 m/s with the defaults; 4.7 mm in "
        "`programs/guarded.rl`; `tests/test_braking.py` checks it at 0.3 m/s); a move that starts in contact "
        "completes at once"),
    "zone": ModifierHelp(
        "`MoveTo`, `MoveC`, `MoveJ`, `Home`: fly by (RAPID's zonedata): once the TCP is within this distance of "
        "the target (a joint move's: of where its goal posture puts the TCP) the "
        "next move takes over from the arm's motion, so the corner is rounded without a stop; the next move is "
        "looked for across procedure calls and loop iterations; the move ends at rest (RAPID's `fine`) where "
        "a `Wait`, a condition (`if`, `while`), `Stop`, `break`, `return` or the program's end comes next; at "
        "most half the distance to the next target (an error where both are constant in sequence, reduced at "
        "run time with a `zone` event otherwise); not with `\\until` "
        "([fly-by zones and arcs](#fly-by-zones-and-arcs))", "none: the move ends at rest"),
    "clearance": ModifierHelp(
        "the least distance every link of the arm keeps from each `[[obstacle]]` of the scenario and from the "
        "table (always on; this sets the distance): one row per link capsule and obstacle that come near, "
        "robust (Section 5) like the walls; a move blocked by an obstacle slides along it where it can and "
        "otherwise ends `blocked`, naming it (`obstacle:<name>/<link>`); a guarded move (`\\until`) has none "
        "unless it sets `\\clearance` (touching is its purpose); in a `Grasp`, a `Release`, a `MoveTo` to an "
        "object itself (`MoveTo ball`, no offset) and every move while an object is held the gripper's "
        "fingers have no row with the table (they reach around an "
        "object resting on it, or put one down); a held object keeps the same distance from the obstacles, "
        "as the sphere about its centre that holds it (`obstacle:<name>/held/<object>`), and may touch the "
        "table", "2 cm",
        example="\\clearance>=5cm"),
    "nominal": ModifierHelp("no robust tightening for this statement", example="\\nominal"),
    "width": ModifierHelp("`Open`, `Close`: the opening between the finger pads to go to, within the robot's "
                          "gripper's range (`[gripper] range`; the default arm and the Panda: 0 to 8 cm)",
                          "fully open (`Open`), closed (`Close`)"),
    "force": ModifierHelp("`Close`, `Grasp`: the largest force each finger pushes with, up to the robot's "
                          "gripper's (`[gripper] force`; the default arm and the Panda: 70 N)", "20 N"),
    "tool": ModifierHelp(
        "the statement controls this tool's point and axes (declared by `tool <name> = pose(...)`) instead of "
        "the TCP: its target, speed and acceleration limits, the walls on the TCP (`links=tcp`), the "
        "compliance point and `here`; the log's `tool_pos` is its point",
        example="\\tool=probe"),
}


# ----------------------------------------------------------------------------- from the specs
def modifier_groups() -> dict[str, tuple[str, ...]]:
    """The modifiers by spec: the first name of each group -> every name that shares its spec
    (``x-wall``, ``y-wall`` and ``z-wall`` are one)."""
    groups: dict[int, list[str]] = {}
    for name, spec in MODIFIERS.items():
        groups.setdefault(id(spec), []).append(name)
    return {names[0]: tuple(names) for names in groups.values()}


def help_of(name: str) -> ModifierHelp:
    """The prose of modifier ``name`` (that of the first modifier sharing its spec)."""
    spec = MODIFIERS[name]
    first = next(n for n, s in MODIFIERS.items() if s is spec)
    return MODIFIER_HELP[first]


def _number(x: float) -> str:
    return f"{x:g}"


def unit_of(dimension: str | None) -> str:
    """The SI unit a bare number means for ``dimension`` ('' for a bare number)."""
    return SI_UNIT.get(dimension, "") if dimension else ""


def param_default(name: str, key: str) -> str:
    """A parameter's default with its unit, e.g. ``0.001 m``."""
    p = MODIFIERS[name].params[key]
    text = p.default if isinstance(p.default, str) else _number(p.default)
    unit = unit_of(p.dimension)
    return f"{text} {unit}" if unit else text


def param_range(name: str, key: str) -> str:
    """A parameter's allowed values: ``tcp | elbow | both`` or ``[0, 0.1] m``."""
    p = MODIFIERS[name].params[key]
    if p.choices:
        return " | ".join(p.choices)
    if p.dimension == OBJECT:
        return "an object of the scene"
    return f"[{_number(p.lo)}, {_number(p.hi)}] {unit_of(p.dimension)}".rstrip()


def condition_syntax(spec: ModSpec) -> str:
    """``>=<length>``, ``force><force>``: the form of a spec's condition ('' without one)."""
    if spec.condition is None:
        return ""
    ops, dim, _, _ = spec.condition
    subject = f" {spec.subject}" if spec.subject else ""
    return f"{subject}{'/'.join(ops)}<{(dim or 'number').replace('_', ' ')}>"


def condition_values(spec: ModSpec) -> str:
    """The values a spec's condition allows: ``[0.001, 1.5] m/s``, or ``a declared tool's name``."""
    _, dim, lo, hi = spec.condition
    if dim == "tool":
        return "a declared tool's name"
    return f"[{_number(lo)}, {_number(hi)}] {unit_of(dim)}".rstrip()


def arguments(spec: ModSpec) -> str:
    """``(margin=…, uncertainty=…)>=<length>``: what follows a modifier's name."""
    params = f"({', '.join(f'{k}=…' for k in spec.params)})" if spec.params else ""
    return params + condition_syntax(spec)


def signature(name: str) -> str:
    """``\\visibility(margin=…, uncertainty=…)``, ``\\speed<=<velocity>``: a modifier's form."""
    return f"\\{name}{arguments(MODIFIERS[name])}"


def example(name: str) -> str:
    """An example of modifier ``name``: its spec's ``e.g.`` or its help's."""
    doc = MODIFIERS[name].doc
    if "e.g. " in doc:
        return doc.split("e.g. ")[-1].split(" (")[0]
    return help_of(name).example or f"\\{name}"


def defaults(name: str) -> str:
    """A modifier's defaults in words: its parameters' (``M = 1, D = 20``) or its condition's."""
    spec = MODIFIERS[name]
    if spec.params:
        return ", ".join(f"{k} = {param_default(name, k)}" for k in spec.params)
    return help_of(name).default or "—"


def applies_to(name: str) -> str:
    """Where modifier ``name`` may be written, e.g. ``MoveTo, Wait, always``: the kinds its spec
    lists, and those that take the modifiers of a kind listed (``Home`` those of ``MoveJ``)."""
    from reactive_lang.lang.kinds import statement_nodes

    listed = MODIFIERS[name].statements
    alike = [n.__name__ for n in statement_nodes().values() if getattr(n, "modifiers_as", None) in listed]
    return ", ".join([k for k in listed if k != "always"] + alike + ["always"] * ("always" in listed))


# ----------------------------------------------------------------------------- hover text
def modifier_markdown(name: str) -> str:
    """The hover documentation of modifier ``name`` (a key of ``MODIFIERS``), Markdown."""
    spec = MODIFIERS[name]
    lines = [f"```rlang\n{signature(name)}\n```", spec.doc, "", help_of(name).effect, ""]
    if spec.params:
        lines += ["| parameter | default | allowed |", "|---|---|---|"]
        lines += [f"| `{k}` | {param_default(name, k)} | {param_range(name, k)} |" for k in spec.params]
        lines.append("")
    if spec.condition is not None:
        ops, dim, lo, hi = spec.condition
        lines.append(f"Condition: `{condition_syntax(spec).strip()}`: {condition_values(spec)}"
                     + (f"; default {help_of(name).default}" if help_of(name).default else ""))
        lines.append("")
    lines += [f"Applies to: {applies_to(name)}", "", f"Example: `{example(name)}`"]
    return "\n".join(lines)


def statement_markdown(keyword: str) -> str:
    """The hover documentation of the statement ``keyword`` (canonical spelling), Markdown."""
    h = STATEMENTS[keyword]
    return f"```rlang\n{h.syntax}\n```\n{h.meaning}\n\nExample: `{h.example}`"


# ----------------------------------------------------------------------------- docs/language.md
def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def statements_table() -> str:
    """docs/language.md's statement table."""
    rows = ["| statement | meaning | example |", "|---|---|---|"]
    rows += [f"| `{_cell(h.syntax)}` | {_cell(h.meaning)} | `{_cell(h.example)}` |" for h in STATEMENTS.values()]
    return "\n".join(rows)


def modifiers_table() -> str:
    """docs/language.md's modifier table, one row per spec."""
    rows = ["| modifier | effect | defaults | allowed | example |", "|---|---|---|---|---|"]
    for first, names in modifier_groups().items():
        spec = MODIFIERS[first]
        if len(names) == 1:
            form = f"`{_cell(signature(first))}`"
        else:  # one spec under several names: the names, then its form once
            form = ", ".join(f"`\\{n}`" for n in names) + f" `{_cell(arguments(spec))}`"
        allowed = "; ".join(f"`{k}` {_cell(param_range(first, k))}" for k in spec.params)
        if spec.condition is not None:
            allowed += ("; " if allowed else "") + condition_values(spec)
        effect = f"{_cell(help_of(first).effect)} (applies to {applies_to(first)})"
        rows.append(f"| {form} | {effect} | {_cell(defaults(first))} | {allowed or '—'} | "
                    f"`{_cell(example(first))}` |")
    return "\n".join(rows)


LANGUAGE_MD = Path(__file__).resolve().parents[2] / "docs" / "language.md"
_TABLES = {"statements": statements_table, "modifiers": modifiers_table}


def render_language_md(text: str) -> str:
    """``text`` (docs/language.md) with its generated tables rewritten from this module.

    Raises:
        ValueError: a table's ``<!-- generated: NAME -->`` … ``<!-- end generated -->`` markers are missing.
    """
    for name, table in _TABLES.items():
        pattern = re.compile(rf"(<!-- generated: {name} .*?-->\n).*?(<!-- end generated -->)", re.S)
        if not pattern.search(text):
            raise ValueError(f"docs/language.md has no generated {name} table")
        text = pattern.sub(lambda m: m.group(1) + table() + "\n" + m.group(2), text)
    return text


def main(argv: list[str] | None = None) -> int:
    """Rewrite docs/language.md's tables; with ``--check``, exit 1 if they are out of date."""
    args = sys.argv[1:] if argv is None else argv
    text = LANGUAGE_MD.read_text(encoding="utf-8")
    new = render_language_md(text)
    if "--check" in args:
        if new != text:
            print(f"{LANGUAGE_MD}: the generated tables are out of date; run python -m reactive_lang.lang.docs",
                  file=sys.stderr)
            return 1
        return 0
    LANGUAGE_MD.write_text(new, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
