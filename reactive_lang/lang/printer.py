"""AST -> canonical source text (parse(format(p)) == p up to spans)."""

from __future__ import annotations

from reactive_lang.lang import ast


def _value(v: ast.Value) -> str:
    return v.text if isinstance(v, ast.Quantity) else v.id


def _target(t: ast.Target) -> str:
    if isinstance(t, ast.Name):
        return t.id
    if isinstance(t, ast.PoseLiteral):
        return "pose(" + ", ".join(a.text for a in t.args) + ")"
    if isinstance(t, ast.Offset):
        return f"{_target(t.base)} {'+' if t.sign > 0 else '-'} (" + ", ".join(a.text for a in t.vector) + ")"
    if isinstance(t, ast.Above):
        return f"above {_target(t.base)} by {t.distance.text}"
    raise TypeError(t)


def _modifier(m: ast.Modifier) -> str:
    out = "\\" + m.name
    if m.args:
        out += "(" + ", ".join((f"{a.key}=" if a.key else "") + _value(a.value) for a in m.args) + ")"
    if m.condition is not None:
        c = m.condition
        out += (f" {c.subject}" if c.subject else "") + c.op + _value(c.value)
    return out


def _with(mods: tuple[ast.Modifier, ...]) -> str:
    return (" with " + " ".join(_modifier(m) for m in mods)) if mods else ""


def format_statement(st: ast.Statement) -> str:
    if isinstance(st, ast.MoveTo):
        return f"MoveTo {_target(st.target)}{_with(st.modifiers)};"
    if isinstance(st, ast.MoveJ):
        return "MoveJ [" + ", ".join(j.text for j in st.joints) + "]" + _with(st.modifiers) + ";"
    if isinstance(st, ast.Wait):
        return f"Wait {st.duration.text}{_with(st.modifiers)};"
    if isinstance(st, ast.Stop):
        return "Stop;"
    if isinstance(st, ast.Let):
        return f"let {st.name} = {_target(st.target)};"
    if isinstance(st, ast.Always):
        return "always " + " ".join(_modifier(m) for m in st.modifiers) + ";"
    raise TypeError(st)


def format_program(program: ast.Program) -> str:
    """One statement per line, canonical keyword spelling."""
    return "".join(format_statement(s) + "\n" for s in program.statements)
