"""Parser: every construct round-trips; syntax errors are located, all reported, with hints."""

import dataclasses

import pytest

from reactive_lang.lang import ast
from reactive_lang.lang.errors import RlangError
from reactive_lang.lang.parser import parse
from reactive_lang.lang.printer import format_program

PAPER = r"""MoveTo object with
  \compliant-behaviour
  \visibility
  \y-wall>=-0.4;
"""

CONSTRUCTS = [
    PAPER,
    "moveto object;",  # keywords are case-insensitive
    "MoveTo pose(0.4, 0.1, 0.3);",
    "MoveTo pose(400mm, 10cm, 0.3m, 180deg, 0, 0.5rad);",
    "MoveTo object + (0, 0, 100mm);",
    "MoveTo object - (1cm, 0, 0) + (0, 2cm, 0);",
    "MoveTo above object by 10cm;",
    "let a = pose(0.4, 0, 0.3); MoveTo a;",
    "MoveJ [0, -45deg, 0, -135deg, 0, 90deg, 45deg] with \\timeout=10s;",
    "Wait 2s with \\compliant-behaviour(M=2, D=30);",
    "Wait 250ms;",
    "Stop;",
    "always \\x-wall<=0.8 \\speed<=0.2;",
    "MoveTo object with \\visibility(margin=10px, uncertainty=8px, rate_uncertainty=4px/s);",
    "MoveTo object with \\y-wall(links=tcp)>=-0.4 \\until force>20N \\nominal \\accel<=1m/s^2;",
    "# a comment\nMoveTo object; # trailing comment\n",
]


def strip_spans(node):
    """The AST with every Span replaced by None (for structural comparison)."""
    if isinstance(node, ast.Span):
        return None
    if dataclasses.is_dataclass(node):
        return type(node).__name__, tuple(strip_spans(getattr(node, f.name)) for f in dataclasses.fields(node)
                                          if f.name != "file")
    if isinstance(node, tuple):
        return tuple(strip_spans(x) for x in node)
    return node


@pytest.mark.parametrize("source", CONSTRUCTS)
def test_round_trip(source):
    program = parse(source, "t.rl")
    again = parse(format_program(program), "t.rl")
    assert strip_spans(again) == strip_spans(program)


def test_paper_program_structure_and_spans():
    program = parse(PAPER, "paper.rl")
    (st,) = program.statements
    assert isinstance(st, ast.MoveTo) and st.target.id == "object"
    assert [m.name for m in st.modifiers] == ["compliant-behaviour", "visibility", "y-wall"]
    wall = st.modifiers[2]
    assert wall.condition.op == ">=" and wall.condition.value.value == -0.4
    assert wall.span.line == 4 and wall.span.column == 3
    assert st.span.file == "paper.rl" and st.span.line == 1


def test_units_convert_to_si():
    program = parse("MoveTo pose(400mm, 10cm, 0.3, 90deg, 0, 0); Wait 250ms;", "t.rl")
    pose = program.statements[0].target
    assert [round(a.value, 9) for a in pose.args[:4]] == [0.4, 0.1, 0.3, round(3.141592653589793 / 2, 9)]
    assert pose.args[0].dimension == "length" and pose.args[2].dimension is None
    assert program.statements[1].duration.value == pytest.approx(0.25)


def render(source):
    with pytest.raises(RlangError) as info:
        parse(source, "bad.rl")
    return info.value.render()


def test_unknown_keyword_has_location_caret_and_hint():
    text = render("MovTo object;")
    assert text.splitlines()[0] == ("bad.rl:1:1: error: unexpected name 'MovTo': a statement starts with "
                                   "MoveTo, MoveC, MoveJ, Home, Wait, Stop, Grasp, Release, Open, Close, let, always, "
                                   "frame, tool, def, repeat, while, if, return, break, or a procedure's name (a call)")
    assert text.splitlines()[2] == "  ^~~~~"
    assert "hint: did you mean MoveTo?" in text


def test_every_statement_error_is_reported():
    text = render("MoveTo object with /visibility;\nWait 1s;\nMoveTo pose(1, 2 with \\x;\nWait 2s;\n")
    lines = [l for l in text.splitlines() if ": error:" in l]
    assert [l.split(":")[1] for l in lines] == ["1", "3"]
    assert "modifiers start with a backslash" in text


def test_missing_semicolon_and_end_of_file():
    assert "is a ';' missing at the end of the previous statement?" in render("MoveTo object\nWait 2s;")
    assert "unexpected end of file" in render("MoveTo object")


def test_unknown_unit():
    text = render("MoveTo object with \\y-wall>=3kg;")
    assert "bad.rl:1:29: error: unknown unit 'kg' in '3kg'" in text


def _rlang(*args, cwd=None):
    """``rlang ARGS`` in a real process: (exit code, stdout, stderr)."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "reactive_lang.cli.main", *map(str, args)], capture_output=True,
                         text=True, cwd=cwd, timeout=600)
    return out.returncode, out.stdout, out.stderr


def test_look_alike_digits_and_invisible_characters_are_located_errors_naming_them(tmp_path):
    """Issue 23 item 16: ``0٠5s`` (U+0660) read as 05 s, ``2٠0N`` as 200 N; a zero-width space in
    a keyword gave "unexpected name 'Move' ... did you mean MoveJ?".  Every one is an error at
    its character, naming it; a comment may hold any character."""
    prog = tmp_path / "p.rl"
    prog.write_text("Wait 0\u06605s;\n"
                    "MoveTo pose(0.4, 0, 0.3) with \\until force>2\u06600N;\n"
                    "Move\u200bTo pose(0.4, 0, 0.3);\n"
                    "M\u043eveTo pose(0.4, 0, 0.3);  # caf\u00e9 \u0660 in a comment is fine\n"
                    "Wait 1s;\n", encoding="utf-8")
    rc, out, err = _rlang("check", prog)
    errors = [line for line in err.splitlines() if ": error: " in line]
    assert rc == 2 and "Traceback" not in err, err
    assert errors == [
        f"{prog}:1:7: error: U+0660 ARABIC-INDIC DIGIT ZERO in '0\u06605s': numbers are written with the ASCII "
        "digits 0-9 (this is a digit 0)",
        f"{prog}:2:45: error: U+0660 ARABIC-INDIC DIGIT ZERO in '2\u06600N': numbers are written with the ASCII "
        "digits 0-9 (this is a digit 0)",
        f"{prog}:3:5: error: U+200B ZERO WIDTH SPACE in 'Move\\u200bTo': an invisible character",
        f"{prog}:4:2: error: U+043E CYRILLIC SMALL LETTER O in 'M\u043eveTo': rlang's words are ASCII letters",
    ], err
    assert "hint: delete it ('MoveTo' is meant)" in err and "did you mean MoveJ" not in err
    for comment in ("Wait 0.5s;  # \u0660\u200b\n", "Wait 0.5s;  # \u0660 at the end of the file"):
        prog.write_text(comment, encoding="utf-8")
        assert _rlang("check", prog)[0] == 0


def test_numbers_are_ascii_digits_only():
    """Issue 23 item 16: the grammar's and the units' number patterns take ASCII digits only
    (Python's ``\\d`` and ``float`` take every script's)."""
    from reactive_lang.lang.units import split_quantity

    with pytest.raises(ValueError):
        split_quantity("\u0665s")  # ARABIC-INDIC DIGIT FIVE
    assert "U+0665 ARABIC-INDIC DIGIT FIVE" in render("Wait \u0665s;")


def test_a_chain_over_the_bound_is_located_for_check_and_rl_compile(tmp_path):
    """Issue 23 item 18: 2000 chained offsets gave an unlocated "nested too deeply" from
    ``rlang check`` and a bare RecursionError from ``rl.compile``."""
    import reactive_lang as rl

    source = "MoveTo pose(0.4, 0, 0.3)" + " + (0, 0, 0)" * 2000 + ";\n"
    prog = tmp_path / "deep.rl"
    prog.write_text(source)
    rc, _, err = _rlang("check", prog)
    assert rc == 2 and err.startswith(f"{prog}:1:8: error: 2000 offsets chained on one target; at most 100"), err
    with pytest.raises(rl.ProgramError) as info:
        rl.compile(source, "deep.rl")
    assert str(info.value).startswith("deep.rl:1:8: error: 2000 offsets chained")


def test_the_summary_keeps_the_whole_statement_text(tmp_path):
    """Issue 23 (newcomers): a statement written on several lines kept only its first line in the
    summary's ``text``; now all of it, comments dropped and whitespace made single spaces (and a
    line with two statements gives each its own)."""
    import json

    prog, summ = tmp_path / "p.rl", tmp_path / "s.json"
    prog.write_text("Wait 10ms   # the first\n    with \\compliant-behaviour;\nWait 5ms; Wait  6ms;\n")
    rc, _, err = _rlang("run", prog, "--no-camera", "--quiet", "--summary", summ)
    texts = [st["text"] for st in json.loads(summ.read_text())["statements"]]
    assert rc == 0 and texts == ["Wait 10ms with \\compliant-behaviour;", "Wait 5ms;", "Wait 6ms;"], (texts, err)


def _keyword_names():
    from reactive_lang.lang.parser import KEYWORDS

    assert len(KEYWORDS) >= 20
    return [name for kw in KEYWORDS for name in (f"{kw.lower()}s", f"{kw}_2", f"{kw.upper()}X")]


@pytest.mark.parametrize("name", _keyword_names())
def test_a_name_that_starts_with_a_keyword_is_a_name(name):
    """Every keyword of the grammar (a new one included) leaves the names it begins usable as a
    ``let`` name, a target and a call's argument: ``let poses = pose(...); MoveTo poses;``
    (grammar/rlang.lark's keyword comment: a keyword at a priority above NAME's breaks this)."""
    prog = parse(f"let {name} = pose(0.4, 0, 0.3);\nMoveTo {name} with \\speed<=0.1;\n"
                 f"def visit(p) {{ MoveTo p; }}\nvisit({name});\n")
    let, move, _, call = prog.statements
    assert let.name == name and isinstance(move.target, ast.Name) and move.target.id == name
    assert [a.id for a in call.args] == [name]
