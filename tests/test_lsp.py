"""`rlang lsp` through a real client over stdio (pygls's LanguageClient, lsprotocol types), and the
reference text's single source (lang/docs.py -> docs/language.md and the hover)."""

from __future__ import annotations

import asyncio
import random
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("pygls")

from lsprotocol import types  # noqa: E402
from pygls.lsp.client import LanguageClient  # noqa: E402

from reactive_lang.lang import ast, docs, lsp  # noqa: E402
from reactive_lang.lang.ast import to_json  # noqa: E402
from reactive_lang.lang.compile_memo import StatementMemo  # noqa: E402
from reactive_lang.lang.incremental import IncrementalParser  # noqa: E402
from reactive_lang.lang.modifiers import MODIFIERS  # noqa: E402
from reactive_lang.lang.parser import STATEMENT_KEYWORDS, parse_collecting  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TIMEOUT = 60.0  # s: the server's first compile imports the simulator's stack


class Client:
    """A client that has started `rlang lsp` and collects its diagnostics per document version."""

    def __init__(self) -> None:
        self.lc = LanguageClient("test-client", "1")
        self.diagnostics: asyncio.Queue = asyncio.Queue()
        self.skipped: list[int | None] = []  # versions next_diagnostics passed over

        @self.lc.feature(types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
        def _publish(params: types.PublishDiagnosticsParams) -> None:
            self.diagnostics.put_nowait(params)

    async def start(self) -> types.InitializeResult:
        await self.lc.start_io(sys.executable, "-m", "reactive_lang.cli.main", "lsp", cwd=str(ROOT))
        result = await asyncio.wait_for(self.lc.initialize_async(types.InitializeParams(
            capabilities=types.ClientCapabilities(), process_id=None, root_uri=None)), TIMEOUT)
        self.lc.initialized(types.InitializedParams())
        return result

    async def stop(self) -> None:
        await asyncio.wait_for(self.lc.shutdown_async(None), TIMEOUT)
        self.lc.exit(None)
        await asyncio.wait_for(self.lc.stop(), TIMEOUT)

    async def next_diagnostics(self, uri: str, version: int) -> list[types.Diagnostic]:
        """The diagnostics published for ``uri`` at ``version`` (earlier versions' are skipped)."""
        while True:
            p = await asyncio.wait_for(self.diagnostics.get(), TIMEOUT)
            if p.uri == uri and p.version == version:
                return p.diagnostics
            self.skipped.append(p.version)

    def open(self, uri: str, text: str, version: int = 1) -> None:
        self.lc.text_document_did_open(types.DidOpenTextDocumentParams(
            text_document=types.TextDocumentItem(uri=uri, language_id="rlang", version=version, text=text)))

    def change(self, uri: str, text: str, version: int) -> None:
        self.lc.text_document_did_change(types.DidChangeTextDocumentParams(
            text_document=types.VersionedTextDocumentIdentifier(uri=uri, version=version),
            content_changes=[types.TextDocumentContentChangeWholeDocument(text=text)]))


@pytest.fixture(scope="module")
def server():
    """One ``rlang lsp`` for the module's client tests (each start imports the simulator's stack
    on its first compile: seconds): (event loop, its Client, the server's InitializeResult).  Each
    test runs its scenario in that loop on its own documents; at the end the server is shut down
    and exits (``Client.stop`` waits for both)."""
    loop = asyncio.new_event_loop()

    async def start():
        c = Client()
        return c, await c.start()

    c, init = loop.run_until_complete(start())
    yield loop, c, init
    loop.run_until_complete(c.stop())
    loop.close()


def _doc(uri: str) -> types.TextDocumentIdentifier:
    return types.TextDocumentIdentifier(uri=uri)


def _pos(line: int, character: int) -> types.Position:
    return types.Position(line=line, character=character)


TYPO = "let a = pose(0.4, 0.1, 0.3);\nMoveTo a with \\visibilty;\nMoveTo object with \\visibility;\n"


def test_a_client_gets_capabilities_a_located_typo_completions_hover_then_no_diagnostics(tmp_path, server):
    uri = (tmp_path / "typo.rl").as_uri()
    loop, c, init = server

    async def scenario():
        caps = init.capabilities
        assert caps.completion_provider is not None and "\\" in caps.completion_provider.trigger_characters
        assert caps.hover_provider and caps.definition_provider and caps.references_provider
        assert caps.document_symbol_provider and caps.document_formatting_provider and caps.code_action_provider
        assert caps.signature_help_provider is not None and caps.text_document_sync is not None

        c.open(uri, TYPO)
        (d,) = await c.next_diagnostics(uri, 1)
        assert d.severity == types.DiagnosticSeverity.Error
        assert (d.range.start.line, d.range.start.character) == (1, 14)  # rlang check: 2:15
        assert (d.range.end.line, d.range.end.character) == (1, 24)
        assert "unknown modifier \\visibilty" in d.message and "did you mean \\visibility?" in d.message

        items = (await asyncio.wait_for(c.lc.text_document_completion_async(types.CompletionParams(
            text_document=_doc(uri), position=_pos(1, 15))), TIMEOUT)).items
        labels = {i.label for i in items}
        assert {"\\visibility", "\\compliant-behaviour", "\\speed"} <= labels

        hover = await asyncio.wait_for(c.lc.text_document_hover_async(types.HoverParams(
            text_document=_doc(uri), position=_pos(1, 17))), TIMEOUT)
        assert hover is None  # the typo names no modifier
        hover = await asyncio.wait_for(c.lc.text_document_hover_async(types.HoverParams(
            text_document=_doc(uri), position=_pos(2, 22))), TIMEOUT)
        assert "keep the whole object in the camera image" in hover.contents.value
        assert "| `margin` | 5 px |" in hover.contents.value
        assert hover.range.start == _pos(2, 19) and hover.range.end == _pos(2, 30)

        c.change(uri, TYPO.replace("visibilty", "visibility"), 2)
        assert list(await c.next_diagnostics(uri, 2)) == []

    loop.run_until_complete(scenario())


PROGRAM = """# scenario: scenarios/paper_push.toml
let a = pose(0.4, 0.1, 0.3);
let b = a + (0, 0, 5cm);
MoveTo a;
MoveTo  b with \\speed<=2;
let a = b - (0, 0.1, 0);
MoveTo a with \\y-wall(links=tpc)>=-0.4;
"""


def test_definitions_references_symbols_signatures_quick_fix_and_formatting(tmp_path, server):
    (tmp_path / "scenarios").mkdir()
    (tmp_path / "scenarios" / "paper_push.toml").write_text(
        (ROOT / "programs" / "scenarios" / "paper_push.toml").read_text())
    uri = (tmp_path / "prog.rl").as_uri()

    loop, c, _ = server

    async def scenario():
        lc = c.lc
        c.open(uri, PROGRAM)
        diags = await c.next_diagnostics(uri, 1)
        messages = [d.message for d in diags]
        assert any("\\speed = 2 is out of range" in m for m in messages), messages
        typo = next(d for d in diags if "tpc" in d.message)
        assert "did you mean tcp?" in typo.message

        # the quick fix replaces just the misspelt word
        actions = await asyncio.wait_for(lc.text_document_code_action_async(types.CodeActionParams(
            text_document=_doc(uri), range=typo.range, context=types.CodeActionContext(diagnostics=[typo]))), TIMEOUT)
        (action,) = actions
        (edit,) = action.edit.changes[uri]
        assert edit.new_text == "tcp" and edit.range.start == _pos(6, 28) and edit.range.end == _pos(6, 31)

        # the use of `a` in line 7 is the second `let a`; the one in line 4 the first
        loc = await asyncio.wait_for(lc.text_document_definition_async(types.DefinitionParams(
            text_document=_doc(uri), position=_pos(6, 7))), TIMEOUT)
        assert loc.range.start == _pos(5, 4)
        loc = await asyncio.wait_for(lc.text_document_definition_async(types.DefinitionParams(
            text_document=_doc(uri), position=_pos(3, 7))), TIMEOUT)
        assert loc.range.start == _pos(1, 4) and loc.range.end == _pos(1, 5)
        refs = await asyncio.wait_for(lc.text_document_references_async(types.ReferenceParams(
            text_document=_doc(uri), position=_pos(1, 4), context=types.ReferenceContext(include_declaration=True))),
            TIMEOUT)
        assert [(r.range.start.line, r.range.start.character) for r in refs] == [(1, 4), (2, 8), (3, 7)]
        refs = await asyncio.wait_for(lc.text_document_references_async(types.ReferenceParams(
            text_document=_doc(uri), position=_pos(4, 8), context=types.ReferenceContext(include_declaration=False))),
            TIMEOUT)
        assert [(r.range.start.line, r.range.start.character) for r in refs] == [(4, 8), (5, 8)]

        syms = await asyncio.wait_for(lc.text_document_document_symbol_async(types.DocumentSymbolParams(
            text_document=_doc(uri))), TIMEOUT)
        assert [s.name for s in syms][:3] == ["a", "b", "MoveTo a;"]
        assert [s.kind for s in syms][:2] == [types.SymbolKind.Variable] * 2 and len(syms) == 6

        # completion: the let names and the scenario's objects as targets; parameters and choices
        items = (await asyncio.wait_for(lc.text_document_completion_async(types.CompletionParams(
            text_document=_doc(uri), position=_pos(3, 7))), TIMEOUT)).items
        by_label = {i.label: i for i in items}
        assert {"a", "b", "object", "ball", "here", "pose"} <= set(by_label)
        assert "paper_push.toml: at (0.5, -0.15, 0.05) m" in by_label["ball"].detail
        items = (await asyncio.wait_for(lc.text_document_completion_async(types.CompletionParams(
            text_document=_doc(uri), position=_pos(6, 22))), TIMEOUT)).items
        assert {i.label for i in items} == {"links", "uncertainty", "rate_uncertainty"}
        assert next(i.detail for i in items if i.label == "uncertainty") == "m, default 0.001 m, [0, 0.1] m"
        items = (await asyncio.wait_for(lc.text_document_completion_async(types.CompletionParams(
            text_document=_doc(uri), position=_pos(6, 28))), TIMEOUT)).items
        assert {i.label for i in items} == {"tcp", "elbow", "both"}
        items = (await asyncio.wait_for(lc.text_document_completion_async(types.CompletionParams(
            text_document=_doc(uri), position=_pos(4, 0))), TIMEOUT)).items
        assert set(STATEMENT_KEYWORDS) <= {i.label for i in items}

        sig = await asyncio.wait_for(lc.text_document_signature_help_async(types.SignatureHelpParams(
            text_document=_doc(uri), position=_pos(6, 28))), TIMEOUT)
        assert sig.signatures[0].label.startswith("\\y-wall(links=both, uncertainty=0.001m")
        assert sig.active_parameter == 0

        # formatting: the printer's layout, comments kept
        edits = await asyncio.wait_for(lc.text_document_formatting_async(types.DocumentFormattingParams(
            text_document=_doc(uri), options=types.FormattingOptions(tab_size=2, insert_spaces=True))), TIMEOUT)
        (edit,) = edits
        assert "MoveTo b with \\speed<=2;\n" in edit.new_text and edit.new_text.startswith("# scenario:")

    loop.run_until_complete(scenario())


def test_a_burst_of_edits_is_compiled_once_for_its_last_version(tmp_path, server):
    uri = (tmp_path / "burst.rl").as_uri()
    loop, c, _ = server

    async def scenario():
        c.open(uri, "Stop;\n")
        assert list(await c.next_diagnostics(uri, 1)) == []
        for v in range(2, 22):
            c.change(uri, "MoveTo pose(0.4, 0.1, 0.3) with \\speed<=0.2;\n" * v + "Stop;\n", v)
        c.change(uri, "Stp;\n", 22)
        c.skipped.clear()  # from here on: only the burst's versions
        (d,) = await c.next_diagnostics(uri, 22)
        assert d.range.start == _pos(0, 0)
        # the edits came faster than the debounce: the burst's 21 versions were compiled far fewer
        # times (its first at once, then its last, unless the loaded machine paused the server mid-burst)
        assert len(c.skipped) <= 10, c.skipped

    loop.run_until_complete(scenario())


# ----------------------------------------------------------------------------- one source of the reference
def test_language_md_tables_are_generated_from_the_specs_and_the_help():
    text = (ROOT / "docs" / "language.md").read_text(encoding="utf-8")
    assert docs.render_language_md(text) == text, "run: python -m reactive_lang.lang.docs"


def test_every_statement_and_modifier_has_reference_text():
    assert set(docs.STATEMENTS) == set(STATEMENT_KEYWORDS)
    assert set(docs.MODIFIER_HELP) == set(docs.modifier_groups())
    for name in MODIFIERS:
        md = docs.modifier_markdown(name)
        assert docs.help_of(name).effect in md and docs.signature(name) in md


def test_the_documented_defaults_are_the_ones_that_apply():
    from reactive_lang.control.plan import DEFAULT_ACCEL, DEFAULT_ANG_SPEED, DEFAULT_SPEED, joint_motion_limits
    from reactive_lang.lang.compiler import DEFAULT_TIMEOUT_S
    import inspect

    fraction = inspect.signature(joint_motion_limits).parameters["fraction"].default
    assert {n: docs.help_of(n).default for n in ("speed", "accel", "orientation-speed", "joint-speed", "timeout")} == {
        "speed": f"{DEFAULT_SPEED:g} m/s", "accel": f"{DEFAULT_ACCEL:g} m/s²", "orientation-speed": f"{DEFAULT_ANG_SPEED:g} rad/s",
        "joint-speed": f"{fraction:g}", "timeout": f"{DEFAULT_TIMEOUT_S:g} s"}


def test_every_reference_example_compiles():
    import reactive_lang as rl

    for kw, h in docs.STATEMENTS.items():
        rl.compile(("let park = pose(0.3, 0, 0.49);\n" if kw != "let" else "") + h.example)
    for name in MODIFIERS:
        kinds = MODIFIERS[name].statements
        statement = ("MoveTo pose(0.4, 0.1, 0.3)" if "MoveTo" in kinds else "MoveJ [0, 0, 0, -2, 0, 2, 0]"
                     if "MoveJ" in kinds else kinds[0])  # the gripper's (\\width: Open)
        declared = "tool probe = pose(0, 0, 0.05);\n" if name == "tool" else ""  # (its example names a tool)
        rl.compile(f"{declared}{statement} with {docs.example(name)};")
    assert re.search(r"\\y-wall", docs.modifiers_table())


# ----------------------------------------------------------------------------- the same diagnostics as rlang check
def _variants(source: str, seed: int, n: int) -> list[str]:
    """``source`` after ``n`` random edits (insertions of the language's punctuation, deletions),
    each one a variant, sometimes back to ``source``."""
    rng = random.Random(seed)
    chars = list(";()[]{}#\\ \nabc0.5mm,=<>+-")
    out, cur = [], source
    for _ in range(n):
        k = rng.randrange(len(cur))
        op = rng.random()
        if op < 0.4:
            cur = cur[:k] + rng.choice(chars) + cur[k:]
        elif op < 0.85:
            cur = cur[:k] + cur[k + rng.randrange(1, 4):]
        else:
            cur = source
        out.append(cur)
    return out


def _parsed(result):
    program, diags = result
    return (to_json(program) if program is not None else None), [(d.message, d.span, d.hint) for d in diags]


@pytest.mark.parametrize("seed", [1, 2])
def test_the_incremental_parse_is_the_whole_files_over_random_edits(seed):
    source = "".join(p.read_text() for p in sorted((ROOT / "programs").glob("*.rl")))
    parser = IncrementalParser()
    for text in [source] + _variants(source, seed, 150):
        assert _parsed(parser.parse(text, "f.rl")) == _parsed(parse_collecting(text, "f.rl"))


def _same_as_rl_compile(text: str, path: Path, parser: IncrementalParser, memo: StatementMemo) -> list:
    """The server's diagnostics of ``text`` (parsed and compiled with ``parser`` and ``memo``),
    checked to be ``rl.compile``'s: messages, hints, lines, columns and severities."""
    import reactive_lang as rl

    try:
        expected, severity = rl.compile(text, str(path)).warnings, "warning"
    except rl.ProgramError as exc:
        expected, severity = exc.diagnostics, "error"
    got = lsp.check(text, path, parser, memo)
    assert [(p.message, p.hint, p.range.start.line + 1, p.range.start.character + 1) for p in got] == [
        (d.message, d.hint, d.line, d.col) for d in expected], text
    assert all(p.severity == severity for p in got)
    return got


def test_the_servers_diagnostics_are_rl_compiles(tmp_path):
    import reactive_lang as rl

    parser, memo = IncrementalParser(), StatementMemo()
    base = (ROOT / "programs" / "always_constraints.rl").read_text()
    warned = base + "let a = pose(0.3, 0, 0.4);\nMoveTo a with \\speed<=0.5;\n"  # a let again; the always speed raised
    assert rl.compile(warned).warnings
    for text in [warned] + _variants(warned, 3, 25) + _variants(base + "MoveJ [0, 0];\n", 4, 25):
        _same_as_rl_compile(text, tmp_path / "p.rl", parser, memo)


#: Every kind of top-level statement the compile memo meets: lets used later, always, frames and a
#: tool, fly-by zones, arcs (which start where the last move left the arm), a block, a procedure,
#: a Stop (the random edits copy statements after it).
MEMO_PROGRAM = """frame fixture = pose(0.30, -0.05, 0.30, 0, 0, 90deg);
tool probe = pose(0.02, 0, 0.05);
let a = pose(0.40, 0.10, 0.30);
let b = a + (0, -0.1, 0);
always \\speed<=0.3;
def visit(p) {
  MoveTo p with \\zone=1cm;
}
MoveTo a;
MoveTo b with \\zone=2cm;
MoveTo pose(0.45, 0.0, 0.32);
MoveC pose(0.45, 0.08, 0.40), pose(0.45, 0.0, 0.48);
MoveTo pose(0.05, 0.00, 0.12) in fixture with \\tool=probe;
visit(a);
repeat 2 {
  MoveTo b;
}
Wait 0.1s;
MoveTo a with \\z-wall>=0.12;
MoveJ [0, -45deg, 0, -135deg, 0, 90deg, 45deg];
Stop;
"""


def _line_edits(source: str, seed: int, n: int) -> list[str]:
    """``source`` after ``n`` random edits that mostly keep it parsable: a line added (blank or a
    copy of another), removed or swapped with the next, or one digit changed; sometimes back to
    ``source``."""
    rng = random.Random(seed)
    out, cur = [], source
    for _ in range(n):
        lines = cur.split("\n")
        k = rng.randrange(len(lines))
        op = rng.random()
        if op < 0.2:
            lines.insert(k, rng.choice(["", "  ", "# a comment", lines[rng.randrange(len(lines))]]))
        elif op < 0.35 and len(lines) > 2:
            del lines[k]
        elif op < 0.5 and k + 1 < len(lines):
            lines[k], lines[k + 1] = lines[k + 1], lines[k]
        elif op < 0.9:
            digits = [i for i, ch in enumerate(lines[k]) if ch.isdigit()]
            if digits:
                i = rng.choice(digits)
                lines[k] = lines[k][:i] + rng.choice("0123456789") + lines[k][i + 1:]
        else:
            lines = source.split("\n")
        cur = "\n".join(lines)
        out.append(cur)
    return out


@pytest.mark.parametrize("seed", [5, 6])
def test_the_compile_memos_diagnostics_are_rl_compiles_over_random_line_edits(tmp_path, seed):
    parser, memo = IncrementalParser(), StatementMemo()
    for text in [MEMO_PROGRAM] + _line_edits(MEMO_PROGRAM, seed, 30):
        _same_as_rl_compile(text, tmp_path / "p.rl", parser, memo)
        # the stand-ins for moved statements (what the server compiles) place as the whole file parses
        program, _ = parser.parse(text, str(tmp_path / "p.rl"), stand_ins=True)
        whole, _ = parse_collecting(text, str(tmp_path / "p.rl"))
        if whole is not None:
            assert [st.span for st in program.statements] == [st.span for st in whole.statements]
            assert to_json(ast.Program(tuple(map(parser.place, program.statements)), whole.file)) == to_json(whole)


def test_the_compile_memo_compiles_again_what_reads_an_edited_let(tmp_path):
    path = tmp_path / "p.rl"
    parser, memo = IncrementalParser(), StatementMemo()
    assert _same_as_rl_compile(MEMO_PROGRAM, path, parser, memo) == []
    # a line added at the top moves every statement: the lets and moves are taken from the memo
    # (2 + 7), only the two next to a zone are compiled again (and always, the def and the blocks)
    assert _same_as_rl_compile("\n" + MEMO_PROGRAM, path, parser, memo) == []
    assert (memo.reused, memo.compiled) == (9, 2)
    # the let the moves read now lies below the table: the moves to a and to b (given in a), the
    # call visit(a) and the move in the repeat are refused, each at its own line (one line down)
    below = MEMO_PROGRAM.replace("let a = pose(0.40, 0.10, 0.30)", "let a = pose(0.40, 0.10, -0.30)")
    lines = {p.range.start.line + 1 for p in _same_as_rl_compile("\n" + below, path, parser, memo)}
    assert lines == {10, 11, 15, 17, 20}, lines  # MoveTo a; MoveTo b; visit(a); repeat's MoveTo b; MoveTo a with
    assert _same_as_rl_compile(MEMO_PROGRAM, path, parser, memo) == []
    # a let renamed: the statements that name it are errors again
    renamed = MEMO_PROGRAM.replace("let a =", "let c =")
    assert {p.range.start.line + 1 for p in _same_as_rl_compile(renamed, path, parser, memo)} == {4, 9, 10, 14, 16, 19}
    moved = {p.range.start.line + 1 for p in _same_as_rl_compile("\n" + renamed, path, parser, memo)}
    assert moved == {5, 10, 11, 15, 17, 20}  # (the statements that moved, compiled again where they are)
    assert _same_as_rl_compile(MEMO_PROGRAM, path, parser, memo) == []
    # a move changed: it is compiled again (with the two next to a zone), the rest reused
    assert _same_as_rl_compile(MEMO_PROGRAM.replace("Wait 0.1s", "Wait 0.2s"), path, parser, memo) == []
    assert (memo.reused, memo.compiled) == (8, 3)
    # an always changed: the moves after it that reach below its wall are refused
    walled = MEMO_PROGRAM.replace("always \\speed<=0.3;", "always \\speed<=0.3 \\z-wall>=0.35;")
    assert {9, 19} <= {p.range.start.line + 1 for p in _same_as_rl_compile(walled, path, parser, memo)}
    assert {10, 20} <= {p.range.start.line + 1 for p in _same_as_rl_compile("\n" + walled, path, parser, memo)}
    # a frame defined twice, then moved: the second definition is refused where it now is
    twice = MEMO_PROGRAM + "frame fixture = pose(0.1, 0, 0);\n"
    for text, line in ((twice, 22), ("\n" + twice, 23)):
        (p,) = _same_as_rl_compile(text, path, parser, memo)
        assert "already defined" in p.message and p.range.start.line + 1 == line


def test_the_compile_memo_keys_a_move_on_whether_the_arm_moved_and_where_it_went(tmp_path):
    path = tmp_path / "p.rl"
    parser, memo = IncrementalParser(), StatementMemo()
    # the start checks are the first motion's: the same wall after a Wait is no error
    walled = "MoveTo pose(0.4, 0.1, 0.3) with \\z-wall<=0.35;\n"  # the TCP starts at z = 0.49 m
    assert _same_as_rl_compile("Wait 0.1s;\n" + walled, path, parser, memo) == []
    (first,) = _same_as_rl_compile(walled, path, parser, memo)
    assert "start already violates" in first.message
    # a MoveC starts where the last move's target is: from (0.45, 0, 0.32) its points lie on a line
    arc = "MoveC pose(0.45, 0.08, 0.40), pose(0.45, 0.16, 0.48);\n"
    assert _same_as_rl_compile("MoveTo pose(0.45, 0.0, 0.30);\n" + arc, path, parser, memo) == []
    (line,) = _same_as_rl_compile("MoveTo pose(0.45, 0.0, 0.32);\n" + arc, path, parser, memo)
    assert line.message.startswith("no arc from the previous target") and line.range.start.line == 1


# ----------------------------------------------------------------------------- a light start
HEAVY = ("mujoco", "numba", "cv2", "pinocchio", "ruckig")


def test_import_reactive_lang_loads_no_simulator_kernels_or_vision():
    code = ("import sys, reactive_lang as rl; rl.__version__; rl.Diagnostic; rl.ProgramError\n"
            f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]", out.stdout


def test_every_public_name_resolves_lazily_from_its_module():
    import reactive_lang as rl

    assert set(rl._LAZY) == set(rl.__all__) - {"__version__"}
    for name in rl.__all__:
        assert getattr(rl, name) is not None and name in dir(rl)
    with pytest.raises(AttributeError):
        rl.no_such_name  # noqa: B018


# ----------------------------------------------------------------------------- the VS Code extension
VSCODE = ROOT / "editors" / "vscode"


def _rules() -> dict[str, dict]:
    import json

    return json.loads((VSCODE / "syntaxes" / "rlang.tmLanguage.json").read_text())["repository"]


def _highlighted(word: str, scope_prefix: str) -> bool:
    return any(rule.get("name", "").startswith(scope_prefix) and re.fullmatch(rule["match"], word)
               for rule in _rules().values() if "match" in rule)


def test_every_keyword_terminal_of_the_grammar_is_highlighted_in_any_case():
    from reactive_lang.lang.parser import KEYWORDS

    assert KEYWORDS and set(STATEMENT_KEYWORDS) <= set(KEYWORDS)
    for kw in KEYWORDS:
        for spelling in (kw, kw.lower(), kw.upper()):
            assert _highlighted(spelling, "keyword."), f"keyword {spelling} of grammar/rlang.lark is not highlighted"
    for kw in STATEMENT_KEYWORDS:
        assert _highlighted(kw, "keyword.control.")
    assert not _highlighted("MoveToX", "keyword.") and not _highlighted("above_1", "keyword.")


def test_modifiers_targets_and_comments_are_highlighted():
    from reactive_lang.lang.compiler import DEFAULT_OBJECTS, HERE, OBJECT_ALIAS

    for name in MODIFIERS:
        assert _highlighted(f"\\{name}", "entity.name.function.modifier.")
    for name in (OBJECT_ALIAS, *DEFAULT_OBJECTS, HERE):
        assert _highlighted(name, "constant.language.")
    assert _highlighted("# a comment", "comment.")
    assert re.fullmatch(_rules()["quantity"]["match"], "-45deg") and re.fullmatch(_rules()["quantity"]["match"], "1m/s^2")


def test_the_extension_starts_rlang_lsp_for_rl_files_with_comments_and_brackets():
    import json

    pkg = json.loads((VSCODE / "package.json").read_text())
    (language,) = pkg["contributes"]["languages"]
    assert language["extensions"] == [".rl"] and (VSCODE / language["configuration"]).is_file()
    assert all((VSCODE / g["path"]).is_file() for g in pkg["contributes"]["grammars"])
    assert (VSCODE / pkg["main"]).is_file() and "vscode-languageclient" in pkg["dependencies"]
    assert pkg["contributes"]["configuration"]["properties"]["rlang.server.command"]["default"] == ["rlang", "lsp"]
    conf = json.loads((VSCODE / "language-configuration.json").read_text())
    assert conf["comments"]["lineComment"] == "#"
    assert {tuple(b) for b in conf["brackets"]} >= {("(", ")"), ("[", "]")}
    assert {(p["open"], p["close"]) for p in conf["autoClosingPairs"]} >= {("(", ")"), ("[", "]")}
    assert '"rlang", "lsp"' in (VSCODE / "extension.js").read_text()
