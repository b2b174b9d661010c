"""`rlang fmt FILE [--check]` and the formatter behind it (lang/fmt.py): the printer's layout, the
comments and paragraph breaks kept, the program unchanged."""

from __future__ import annotations

from pathlib import Path

import pytest

from reactive_lang.cli.main import main
from reactive_lang.lang.ast import to_json
from reactive_lang.lang.errors import RlangError
from reactive_lang.lang.fmt import format_source
from reactive_lang.lang.parser import parse

ROOT = Path(__file__).resolve().parents[1]
PROGRAMS = sorted((ROOT / "programs").glob("*.rl"))

MESSY = """# head comment

let a = pose(0.4,0.1,0.3);   # where it goes
moveto a
  # between the lines
  with \\speed<=0.2  \\z-wall>=0.1;


stop;
# tail
"""

TIDY = """# head comment

let a = pose(0.4, 0.1, 0.3);  # where it goes
# between the lines
MoveTo a with \\speed<=0.2 \\z-wall>=0.1;

Stop;
# tail
"""


def _without_spans(node):
    if isinstance(node, dict):
        return {k: _without_spans(v) for k, v in node.items() if k not in ("span", "file")}
    if isinstance(node, list):
        return [_without_spans(v) for v in node]
    return node


def test_the_layout_is_canonical_and_keeps_comments_and_paragraphs():
    assert format_source(MESSY) == TIDY
    assert format_source(TIDY) == TIDY


@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: p.name)
def test_formatting_changes_no_program_and_is_idempotent(path):
    source = path.read_text()
    text = format_source(source, str(path))
    assert format_source(text) == text
    assert _without_spans(to_json(parse(text))) == _without_spans(to_json(parse(source)))
    assert [c for c in source.splitlines() if "#" in c] and all(
        c[c.index("#"):].rstrip() in text for c in source.splitlines() if "#" in c)


def test_fmt_rewrites_the_file_and_check_reports_without_writing(tmp_path, capsys):
    prog = tmp_path / "messy.rl"
    prog.write_text(MESSY)
    assert main(["fmt", str(prog), "--check"]) == 1
    out = capsys.readouterr()
    assert "+MoveTo a with \\speed<=0.2 \\z-wall>=0.1;" in out.out and "would be reformatted" in out.err
    assert prog.read_text() == MESSY
    assert main(["fmt", str(prog)]) == 0
    assert prog.read_text() == TIDY
    assert main(["fmt", str(prog), "--check"]) == 0
    assert main(["fmt", str(prog)]) == 0 and prog.read_text() == TIDY


def test_fmt_of_a_file_that_does_not_parse_is_exit_2_and_changes_nothing(tmp_path, capsys):
    prog = tmp_path / "bad.rl"
    prog.write_text("MoveTo pose(0.4, 0.1;\n")
    for args in (["fmt", str(prog)], ["fmt", str(prog), "--check"]):
        assert main(args) == 2
        assert "bad.rl:1:" in capsys.readouterr().err
    assert prog.read_text() == "MoveTo pose(0.4, 0.1;\n"
    with pytest.raises(RlangError):
        format_source("Stop")
    assert main(["fmt", str(tmp_path / "missing.rl")]) == 2


BLOCKS = """repeat 3 {
  # go there
  MoveTo pose(0.4, 0, 0.3);  # there
  Wait   1s;
  # end of loop
}
if force > 2N {
  Stop;  # stop
} else if force > 1N {
  # middle
  Wait 2s;
} else {
  repeat 2 { Wait 1s;
    # inner end
  }
  # outer end
}
"""


def test_comments_inside_blocks_stay_in_their_blocks():
    """A comment inside a ``repeat`` or an ``if``'s block stays in that block, where it was: at
    the end of its statement's line, before the next statement, or before the closing brace; the
    layout is round-trip stable and the program unchanged."""
    out = format_source(BLOCKS)
    assert out == """repeat 3 {
  # go there
  MoveTo pose(0.4, 0, 0.3);  # there
  Wait 1s;
  # end of loop
}
if force > 2N {
  Stop;  # stop
} else if force > 1N {
  # middle
  Wait 2s;
} else {
  repeat 2 {
    Wait 1s;
    # inner end
  }
  # outer end
}
"""
    from reactive_lang.lang.printer import format_program

    assert format_source(out) == out
    assert format_program(parse(out)) == format_program(parse(BLOCKS))
