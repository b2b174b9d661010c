"""AST -> canonical source text (parse(format(p)) == p up to spans)."""

from __future__ import annotations

from reactive_lang.lang import ast


def format_value(v: ast.Value) -> str:
    """A number's text as written, or a name."""
    return v.text if isinstance(v, ast.Quantity) else v.id


def format_target(t: ast.Target) -> str:
    """A target expression's canonical text."""
    if isinstance(t, ast.Name):
        return t.id
    if isinstance(t, ast.PoseLiteral):
        return "pose(" + ", ".join(format_value(a) for a in t.args) + ")"
    if isinstance(t, ast.Offset):
        return f"{format_target(t.base)} {'+' if t.sign > 0 else '-'} (" + ", ".join(format_value(a) for a in t.vector) + ")"
    if isinstance(t, ast.ToolOffset):
        return f"{format_target(t.base)} {'+' if t.sign > 0 else '-'} tool(" + ", ".join(
            format_value(a) for a in t.vector) + ")"
    if isinstance(t, ast.InFrame):
        return f"{format_target(t.base)} in {format_target(t.frame)}"
    if isinstance(t, ast.Above):
        return f"above {format_target(t.base)} by {format_value(t.distance)}"
    raise TypeError(t)


def _modifier(m: ast.Modifier) -> str:
    out = "\\" + m.name
    if m.args:
        out += "(" + ", ".join((f"{a.key}=" if a.key else "") + format_value(a.value) for a in m.args) + ")"
    if m.condition is not None:
        c = m.condition
        out += (f" {c.subject}" if c.subject else "") + c.op + format_value(c.value)
    if m.frame is not None:
        out += f" in {m.frame.id}"
    return out


def format_with(mods: tuple[ast.Modifier, ...]) -> str:
    """`` with \\m1 \\m2`` (empty without modifiers)."""
    return (" with " + " ".join(_modifier(m) for m in mods)) if mods else ""


def format_condition(c) -> str:
    """A condition's canonical text (``and`` binds tighter than ``or``; parentheses where needed)."""
    if isinstance(c, ast.Measure):
        return c.name + (f"({', '.join(format_target(a) for a in c.args)})" if c.args else "")
    if isinstance(c, ast.Compare):
        side = [x.text if isinstance(x, ast.Quantity) else format_condition(x) for x in (c.left, c.right)]
        return f"{side[0]} {c.op} {side[1]}"
    if isinstance(c, ast.Not):
        inner = format_condition(c.operand)
        return "not " + (f"({inner})" if isinstance(c.operand, ast.BoolOp) else inner)
    if isinstance(c, ast.BoolOp):
        def part(x, right: bool) -> str:
            text = format_condition(x)
            loose = isinstance(x, ast.BoolOp) and (x.op == "or" and c.op == "and" or right)
            return f"({text})" if loose else text
        return f"{part(c.left, False)} {c.op} {part(c.right, True)}"
    raise TypeError(c)


def format_block(body) -> str:
    """``{``, each statement on its own line indented by two spaces, ``}``."""
    if not body:
        return "{ }"
    inner = "".join("".join("  " + line + "\n" for line in format_statement(s).splitlines()) for s in body)
    return "{\n" + inner + "}"


def format_statement(st) -> str:
    """The canonical text of one statement (a kind's node formats itself)."""
    if isinstance(st, ast.Let):
        return f"let {st.name} = {format_target(st.target)};"
    if isinstance(st, ast.FrameDef):
        parent = f" in {st.parent.id}" if st.parent is not None else ""
        return f"frame {st.name.id} = {format_target(st.pose)}{parent};"
    if isinstance(st, ast.ToolDef):
        return f"tool {st.name.id} = {format_target(st.pose)};"
    if isinstance(st, ast.Always):
        return "always " + " ".join(_modifier(m) for m in st.modifiers) + ";"
    return st.format()


def format_program(program: ast.Program) -> str:
    """One statement per line, canonical keyword spelling."""
    return "".join(format_statement(s) + "\n" for s in program.statements)
