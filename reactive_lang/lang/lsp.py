"""``rlang lsp``: a Language Server for rlang over stdio (pygls, lsprotocol types).

What it offers (docs/editors.md sets editors up for it):

- diagnostics from the compiler (as ``rl.compile`` and ``rlang check`` report them: the same
  messages, lines and columns; warnings as warnings), at once for an edit that follows a pause,
  ``DEBOUNCE_S`` after the last edit of a burst; the statements an edit left unchanged are not
  parsed again (``lang/incremental.py``) nor, where nothing they read changed, compiled again
  (``lang/compile_memo.py``).  A
  ``# scenario: PATH`` line (relative to the file) checks against that scenario's start, as
  ``rlang check FILE --scenario PATH`` does;
- completion of statements, targets (``let`` and procedure names, the scene's objects, ``here``),
  modifiers and their parameters (units, defaults, ranges, choices);
- hover documentation of statements and modifiers (``lang/docs.py``, the source of
  docs/language.md's tables) and of defined names;
- go-to-definition, find-references and the outline (``lang/symbols.py``);
- signature help for modifier arguments and procedure calls;
- a quick fix for every "did you mean" hint;
- formatting (``lang/fmt.py``, as ``rlang fmt``).

Positions: the compiler's columns count characters; they are converted to the position encoding
the client negotiated.
"""

from __future__ import annotations

import asyncio
import re
import time
from dataclasses import dataclass, field
from pathlib import Path

from lsprotocol import types
from pygls.lsp.server import LanguageServer
from pygls.uris import to_fs_path
from pygls.workspace import TextDocument
from pygls.workspace.position_codec import ServerTextPosition, ServerTextRange

from reactive_lang import __version__
from reactive_lang.lang import ast, docs, symbols
from reactive_lang.lang.compile_memo import StatementMemo
from reactive_lang.lang.compiler import HERE, OBJECT_ALIAS, diagnose
from reactive_lang.lang.errors import RlangError
from reactive_lang.lang.fmt import format_source
from reactive_lang.lang.incremental import IncrementalParser
from reactive_lang.lang.modifiers import MODIFIERS
from reactive_lang.lang.parser import STATEMENT_KEYWORDS

#: A change this long after the document's last one was handled starts a burst of edits: its
#: diagnostics are computed at once; the later changes of the burst (each within this long of the
#: one before) are compiled this long after the last of them [s].
DEBOUNCE_S = 0.015
#: ``# scenario: PATH``: the world a program is written for (PATH relative to the program's file).
SCENARIO_LINE = re.compile(r"^#\s*scenario:\s*(\S.*?)\s*$", re.M)
_DID_YOU_MEAN = re.compile(r"did you mean (\S+)\?")
#: A word under the cursor: a modifier (``\y-wall``) or a name/keyword.
_WORD = re.compile(r"\\?[A-Za-z_][A-Za-z0-9_]*(?:-[A-Za-z0-9_]+)*")
_TARGET_WORDS = {"pose": "pose(x, y, z[, rx, ry, rz])", "above": "above <target> by <distance>"}


# ----------------------------------------------------------------------------- diagnostics
@dataclass(frozen=True)
class Problem:
    """A diagnostic of a document: its message, hint, severity and 0-based character range."""

    message: str
    hint: str | None
    severity: str
    range: ServerTextRange


def _range(span: ast.Span | None) -> ServerTextRange:
    """A compiler span (1-based, the end column inclusive) as a 0-based, end-exclusive range."""
    if span is None:
        return ServerTextRange(ServerTextPosition(0, 0), ServerTextPosition(0, 0))
    return ServerTextRange(ServerTextPosition(span.line - 1, span.column - 1),
                           ServerTextPosition(span.end_line - 1, span.end_column))


def scenario_of(source: str, path: Path | None) -> tuple[Path, int] | None:
    """The scenario a ``# scenario:`` line names (resolved next to ``path``) and that line's
    0-based number, or None."""
    m = SCENARIO_LINE.search(source)
    if m is None:
        return None
    base = path.parent if path is not None else Path.cwd()
    return base / m.group(1), source.count("\n", 0, m.start())


def check(source: str, path: Path | None, parser: IncrementalParser | None = None,
          memo: StatementMemo | None = None) -> list[Problem]:
    """What ``rlang check`` reports for ``source`` (as the file ``path``; None: unsaved), located:
    ``rl.compile``'s steps (the scenario, the robot, its start, then ``compiler.compile_source``'s),
    with the parse from ``parser`` (which reuses the unchanged statements of its previous parse)
    and the compile reusing ``memo``'s statements (those that read nothing an edit changed).

    A ``# scenario:`` line's scenario is the world of the start-pose checks; one that cannot be
    loaded is an error on that line.
    """
    from reactive_lang import api
    from reactive_lang.errors import RobotError, ScenarioError

    lines = source.splitlines()
    scenario = scenario_of(source, path)
    try:
        sc = api._scenario(scenario[0] if scenario else None)
        spec = api._robot(sc.robot)
        start = api._start_state(sc, spec)
    except (ScenarioError, RobotError) as exc:
        line = scenario[1] if scenario else 0
        end = len(lines[line]) if line < len(lines) else 0
        return [Problem(str(exc), None, "error", ServerTextRange(ServerTextPosition(line, 0),
                                                                  ServerTextPosition(line, end)))]
    parser = parser or IncrementalParser()
    program, found = parser.parse(source, str(path) if path else "<unsaved>", stand_ins=True)
    if program is not None:
        errors, warnings = diagnose(program, source, start, sc.object_names, spec, memo, parser.place)
        if errors:
            found = sorted(found + errors, key=lambda d: (d.span.line, d.span.column))
        else:
            found = found or list(warnings)
    return [Problem(d.message, d.hint, getattr(d, "severity", "error"), _range(d.span)) for d in found]


def fix_of(problem: Problem, lines: list[str]) -> tuple[ServerTextRange, str] | None:
    """The edit a "did you mean X?" hint suggests: the misspelt word (the first word the message
    quotes that the problem's range holds) replaced by X; None without such a hint."""
    m = _DID_YOU_MEAN.search(problem.hint or "")
    r = problem.range
    if m is None or r.start.line != r.end.line or r.start.line >= len(lines):
        return None
    text = lines[r.start.line][r.start.character:r.end.character]
    for q in re.finditer(r"'([^']+)'|(\\[A-Za-z][\w-]*)", problem.message):
        word = q.group(1) or q.group(2)
        at = text.find(word)
        if at >= 0:
            start = r.start.character + at
            return (ServerTextRange(ServerTextPosition(r.start.line, start),
                                    ServerTextPosition(r.start.line, start + len(word))), m.group(1))
    return None


# ----------------------------------------------------------------------------- the documents
@dataclass
class _State:
    """What the server keeps of a document: its last parsed AST (features use it while an edit
    leaves the text unparsable) and its pending diagnostics."""

    program: ast.Program | None = None
    version: int | None = None
    pending: asyncio.Task | None = field(default=None, repr=False)
    #: when its last change was handled (``time.monotonic``) [s]
    changed: float = float("-inf")
    parser: IncrementalParser = field(default_factory=IncrementalParser, repr=False)
    memo: StatementMemo = field(default_factory=StatementMemo, repr=False)


class RlangServer(LanguageServer):
    """The rlang language server: ``RlangServer().start_io()``."""

    def __init__(self) -> None:
        super().__init__("rlang", __version__)
        self.states: dict[str, _State] = {}

    def state(self, uri: str) -> _State:
        """The server's record of document ``uri``."""
        return self.states.setdefault(uri, _State())

    def program(self, doc: TextDocument) -> ast.Program | None:
        """The document's AST: of its present text if it parses, else the last one that did."""
        st = self.state(doc.uri)
        if st.version != doc.version or st.program is None:
            program, _ = st.parser.parse(doc.source, doc.uri)
            st.version = doc.version
            if program is not None:
                st.program = program
        return st.program

    def schedule(self, uri: str) -> None:
        """``uri`` changed: publish its diagnostics now where the change starts a burst of edits
        (the last change was handled ``DEBOUNCE_S`` or longer ago), else ``DEBOUNCE_S`` after now,
        unless another edit comes first."""
        st = self.state(uri)
        if st.pending is not None:
            st.pending.cancel()
            st.pending = None
        if time.monotonic() - st.changed >= DEBOUNCE_S:
            self.publish(uri)
        else:
            st.pending = asyncio.get_running_loop().create_task(self._publish_later(uri))
        st.changed = time.monotonic()  # (after the compile: the changes that queued up during it are a burst)

    async def _publish_later(self, uri: str) -> None:
        await asyncio.sleep(DEBOUNCE_S)
        self.publish(uri)

    def publish(self, uri: str) -> None:
        """Compile document ``uri`` and publish its diagnostics."""
        doc = self.workspace.get_text_document(uri)
        path = Path(to_fs_path(uri)) if uri.startswith("file:") else None
        plain = [line.rstrip("\r\n") for line in doc.lines]
        out = []
        st = self.state(uri)
        for p in check(doc.source, path, st.parser, st.memo):
            fix = fix_of(p, plain)
            data = None if fix is None else {"range": _json_range(doc.range_to_client_units(fix[0])), "newText": fix[1]}
            severity = types.DiagnosticSeverity.Warning if p.severity == "warning" else types.DiagnosticSeverity.Error
            out.append(types.Diagnostic(range=doc.range_to_client_units(p.range),
                                        message=p.message + (f"\nhint: {p.hint}" if p.hint else ""),
                                        severity=severity, source="rlang", data=data))
        self.text_document_publish_diagnostics(types.PublishDiagnosticsParams(uri=uri, diagnostics=out,
                                                                              version=doc.version))


def _json_range(r: types.Range) -> dict:
    return {"start": {"line": r.start.line, "character": r.start.character},
            "end": {"line": r.end.line, "character": r.end.character}}


def _client_range(doc: TextDocument, span: ast.Span) -> types.Range:
    return doc.range_to_client_units(_range(span))


def _cursor(doc: TextDocument, position: types.Position) -> tuple[str, int, int]:
    """(the text before the cursor in its statement, comments removed; 0-based line, character)."""
    pos = doc.position_from_client_units(position)
    offset = doc.offset_at_server_position(pos)
    before = re.sub(r"#[^\n]*", "", doc.source[:offset])
    return before[max(before.rfind(";"), before.rfind("{"), before.rfind("}")) + 1:], pos.line, pos.character


def _word_at(doc: TextDocument, position: types.Position) -> tuple[str, ServerTextRange] | None:
    pos = doc.position_from_client_units(position)
    if pos.line >= len(doc.lines):
        return None
    for m in _WORD.finditer(doc.lines[pos.line]):
        if m.start() <= pos.character <= m.end():
            return m.group(0), ServerTextRange(ServerTextPosition(pos.line, m.start()),
                                               ServerTextPosition(pos.line, m.end()))
    return None


def _definition_text(doc: TextDocument, sym: symbols.Symbol) -> str:
    s = sym.statement
    lines = [line.rstrip("\r\n") for line in doc.lines[s.line - 1:s.end_line]]
    return "\n".join(lines).strip()


# ----------------------------------------------------------------------------- completion
def _markdown(text: str) -> types.MarkupContent:
    return types.MarkupContent(kind=types.MarkupKind.Markdown, value=text)


def _edit(line: int, start: int, end: int, text: str, doc: TextDocument) -> types.TextEdit:
    return types.TextEdit(range=doc.range_to_client_units(ServerTextRange(ServerTextPosition(line, start),
                                                                          ServerTextPosition(line, end))),
                          new_text=text)


def _modifier_items(doc: TextDocument, line: int, start: int, end: int) -> list[types.CompletionItem]:
    return [types.CompletionItem(label=f"\\{name}", kind=types.CompletionItemKind.Property, detail=spec.doc,
                                 documentation=_markdown(docs.modifier_markdown(name)), filter_text=f"\\{name}",
                                 text_edit=_edit(line, start, end, f"\\{name}", doc))
            for name, spec in MODIFIERS.items()]


def _param_detail(name: str, key: str) -> str:
    unit = docs.unit_of(MODIFIERS[name].params[key].dimension)
    return f"{unit or 'bare number'}, default {docs.param_default(name, key)}, {docs.param_range(name, key)}"


def _scene_objects(source: str, path: Path | None) -> list[tuple[str, str]]:
    """(name, description) of each object a target may name in the document's scene (its
    ``# scenario:``, else the default world), the alias ``object`` first."""
    from reactive_lang.sim.scenario import Scenario, ScenarioError, load_scenario

    scenario = scenario_of(source, path)
    where = scenario[0].name if scenario else "the default world"
    try:
        sc = load_scenario(scenario[0]) if scenario else Scenario()
    except ScenarioError:
        return [(OBJECT_ALIAS, f"the scene's first object ({where} does not load)")]
    items = []
    for o in sc.scene_objects:
        x, y, z = o.pos
        items.append((o.name, f"the {o.color} {o.shape} of {where}: at ({x:g}, {y:g}, {z:g}) m, "
                              f"size {', '.join(f'{v:g}' for v in o.size)} m"))
    if items:
        items.insert(0, (OBJECT_ALIAS, f"{sc.scene_objects[0].name}, the first object of {where}"))
    return items


def completions(server: RlangServer, doc: TextDocument, position: types.Position) -> list[types.CompletionItem]:
    """What may be written at ``position``: a modifier after ``\\``, a parameter or one of its choices
    inside a modifier's parentheses, a statement at a statement's start, else a target."""
    before, line, char = _cursor(doc, position)
    current = doc.lines[line][:char] if line < len(doc.lines) else ""
    m = re.search(r"\\[\w-]*$", current)
    if m is not None:
        return _modifier_items(doc, line, m.start(), char)
    m = re.search(r"\\([\w-]+)\(([^()]*)$", before)
    spec = MODIFIERS.get(m.group(1).lower()) if m else None
    if spec is not None:
        name, last = m.group(1).lower(), m.group(2).split(",")[-1]
        key = re.match(r"\s*(\w+)\s*=", last)
        if key is not None:
            param = spec.params.get(key.group(1))
            return [types.CompletionItem(label=c, kind=types.CompletionItemKind.EnumMember)
                    for c in (param.choices if param else ())]
        return [types.CompletionItem(label=k, kind=types.CompletionItemKind.Field, insert_text=f"{k}=",
                                     detail=_param_detail(name, k)) for k in spec.params]
    program = server.program(doc)
    defs = symbols.definitions(program, [ln.rstrip("\r\n") for ln in doc.lines]) if program else []
    if re.fullmatch(r"\s*[A-Za-z_]*", before):  # a statement's first word
        items = [types.CompletionItem(label=k, kind=types.CompletionItemKind.Keyword, detail=docs.STATEMENTS[k].syntax,
                                      documentation=_markdown(docs.statement_markdown(k))) for k in STATEMENT_KEYWORDS]
        return items + [types.CompletionItem(label=d.name, kind=types.CompletionItemKind.Function,
                                             detail=f"{d.name}({', '.join(d.params)})")
                        for d in defs if d.kind == "procedure"]
    if re.search(r"(?i)\bwith\b|^\s*always\b", before):
        return _modifier_items(doc, line, char, char)
    path = Path(to_fs_path(doc.uri)) if doc.uri.startswith("file:") else None
    items = [types.CompletionItem(label=d.name, kind=types.CompletionItemKind.Variable, detail=_definition_text(doc, d))
             for d in {d.name: d for d in defs if d.kind == "pose"}.values()]
    items += [types.CompletionItem(label=o, kind=types.CompletionItemKind.Constant, detail=detail)
              for o, detail in _scene_objects(doc.source, path)]
    items.append(types.CompletionItem(label=HERE, kind=types.CompletionItemKind.Constant,
                                      detail="the TCP's pose when the statement starts"))
    items += [types.CompletionItem(label=w, kind=types.CompletionItemKind.Keyword, detail=d)
              for w, d in _TARGET_WORDS.items()]
    items.append(types.CompletionItem(label="with", kind=types.CompletionItemKind.Keyword,
                                      detail="with <modifier>...: the statement's modifiers"))
    return items


# ----------------------------------------------------------------------------- the features
server = RlangServer()


@server.feature(types.TEXT_DOCUMENT_DID_OPEN)
def _did_open(ls: RlangServer, params: types.DidOpenTextDocumentParams) -> None:
    ls.schedule(params.text_document.uri)


@server.feature(types.TEXT_DOCUMENT_DID_CHANGE)
def _did_change(ls: RlangServer, params: types.DidChangeTextDocumentParams) -> None:
    ls.schedule(params.text_document.uri)


@server.feature(types.TEXT_DOCUMENT_DID_CLOSE)
def _did_close(ls: RlangServer, params: types.DidCloseTextDocumentParams) -> None:
    st = ls.states.pop(params.text_document.uri, None)
    if st is not None and st.pending is not None:
        st.pending.cancel()
    ls.text_document_publish_diagnostics(types.PublishDiagnosticsParams(uri=params.text_document.uri, diagnostics=[]))


@server.feature(types.TEXT_DOCUMENT_COMPLETION, types.CompletionOptions(trigger_characters=["\\", "(", ",", "="]))
def _completion(ls: RlangServer, params: types.CompletionParams) -> types.CompletionList:
    doc = ls.workspace.get_text_document(params.text_document.uri)
    return types.CompletionList(is_incomplete=False, items=completions(ls, doc, params.position))


@server.feature(types.TEXT_DOCUMENT_HOVER)
def _hover(ls: RlangServer, params: types.HoverParams) -> types.Hover | None:
    doc = ls.workspace.get_text_document(params.text_document.uri)
    found = _word_at(doc, params.position)
    if found is None:
        return None
    word, where = found
    text = None
    if word.startswith("\\") and word[1:].lower() in MODIFIERS:
        text = docs.modifier_markdown(word[1:].lower())
    elif word.lower() in {k.lower() for k in STATEMENT_KEYWORDS}:
        text = docs.statement_markdown(next(k for k in STATEMENT_KEYWORDS if k.lower() == word.lower()))
    else:
        program = ls.program(doc)
        sym = program and symbols.symbol_at(program, [ln.rstrip("\r\n") for ln in doc.lines],
                                            where.start.line + 1, where.start.character + 1)
        if sym:
            text = f"```rlang\n{_definition_text(doc, sym)}\n```\n{sym.kind}, line {sym.span.line}"
    if text is None:
        return None
    return types.Hover(contents=_markdown(text), range=doc.range_to_client_units(where))


def _symbol(ls: RlangServer, params) -> tuple[TextDocument, ast.Program, list[str], symbols.Symbol] | None:
    doc = ls.workspace.get_text_document(params.text_document.uri)
    program = ls.program(doc)
    if program is None:
        return None
    lines = [ln.rstrip("\r\n") for ln in doc.lines]
    pos = doc.position_from_client_units(params.position)
    sym = symbols.symbol_at(program, lines, pos.line + 1, pos.character + 1)
    return None if sym is None else (doc, program, lines, sym)


@server.feature(types.TEXT_DOCUMENT_DEFINITION)
def _definition(ls: RlangServer, params: types.DefinitionParams) -> types.Location | None:
    found = _symbol(ls, params)
    if found is None:
        return None
    doc, _, _, sym = found
    return types.Location(uri=doc.uri, range=_client_range(doc, sym.span))


@server.feature(types.TEXT_DOCUMENT_REFERENCES)
def _references(ls: RlangServer, params: types.ReferenceParams) -> list[types.Location]:
    found = _symbol(ls, params)
    if found is None:
        return []
    doc, program, lines, sym = found
    spans = symbols.references(program, lines, sym, params.context.include_declaration)
    return [types.Location(uri=doc.uri, range=_client_range(doc, s)) for s in spans]


_SYMBOL_KINDS = {"pose": types.SymbolKind.Variable, "procedure": types.SymbolKind.Function,
                 "frame": types.SymbolKind.Struct, "tool": types.SymbolKind.Object}


@server.feature(types.TEXT_DOCUMENT_DOCUMENT_SYMBOL)
def _document_symbols(ls: RlangServer, params: types.DocumentSymbolParams) -> list[types.DocumentSymbol]:
    doc = ls.workspace.get_text_document(params.text_document.uri)
    program = ls.program(doc)
    if program is None:
        return []
    lines = [ln.rstrip("\r\n") for ln in doc.lines]
    defs = {d.statement: d for d in symbols.definitions(program, lines)}
    out = []
    for st in program.statements:
        d = defs.get(st.span)
        if d is not None:
            out.append(types.DocumentSymbol(name=d.name, kind=_SYMBOL_KINDS[d.kind], range=_client_range(doc, st.span),
                                            selection_range=_client_range(doc, d.span),
                                            detail=_definition_text(doc, d)))
        else:
            text = lines[st.span.line - 1][st.span.column - 1:].strip()
            out.append(types.DocumentSymbol(name=text[:60], kind=types.SymbolKind.Event,
                                            range=_client_range(doc, st.span), selection_range=_client_range(doc, st.span)))
    return out


@server.feature(types.TEXT_DOCUMENT_SIGNATURE_HELP, types.SignatureHelpOptions(trigger_characters=["(", ","]))
def _signature_help(ls: RlangServer, params: types.SignatureHelpParams) -> types.SignatureHelp | None:
    doc = ls.workspace.get_text_document(params.text_document.uri)
    before, _, _ = _cursor(doc, params.position)
    m = re.search(r"(\\?)([A-Za-z_][\w-]*)\(([^()]*)$", before)
    if m is None:
        return None
    backslash, name, written = m.groups()
    pieces = written.split(",")
    if backslash:
        spec = MODIFIERS.get(name.lower())
        if spec is None or not spec.params:
            return None
        name = name.lower()
        keys = list(spec.params)
        labels = [f"{k}={docs.param_default(name, k).replace(' ', '')}" for k in keys]
        label = f"\\{name}(" + ", ".join(labels) + ")" + docs.condition_syntax(spec)
        key = re.match(r"\s*(\w+)\s*=", pieces[-1])
        active = keys.index(key.group(1)) if key and key.group(1) in keys else min(len(pieces) - 1, len(keys) - 1)
        parameters = [types.ParameterInformation(label=lab, documentation=_param_detail(name, k))
                      for k, lab in zip(keys, labels)]
        documentation = _markdown(docs.modifier_markdown(name))
    else:
        program = ls.program(doc)
        lines = [ln.rstrip("\r\n") for ln in doc.lines]
        proc = next((d for d in (symbols.definitions(program, lines) if program else [])
                     if d.kind == "procedure" and d.name == name), None)
        if proc is None:
            return None
        label = f"{name}({', '.join(proc.params)})"
        parameters = [types.ParameterInformation(label=p) for p in proc.params]
        active = min(len(pieces) - 1, max(len(proc.params) - 1, 0))
        documentation = _markdown(f"```rlang\n{_definition_text(doc, proc).splitlines()[0]}\n```")
    return types.SignatureHelp(signatures=[types.SignatureInformation(label=label, parameters=parameters,
                                                                      documentation=documentation)],
                               active_signature=0, active_parameter=active)


@server.feature(types.TEXT_DOCUMENT_CODE_ACTION,
                types.CodeActionOptions(code_action_kinds=[types.CodeActionKind.QuickFix]))
def _code_action(ls: RlangServer, params: types.CodeActionParams) -> list[types.CodeAction]:
    out = []
    for d in params.context.diagnostics:
        fix = d.data if isinstance(d.data, dict) and "newText" in d.data else None
        if fix is None:
            continue
        r = fix["range"]
        edit = types.TextEdit(range=types.Range(start=types.Position(**r["start"]), end=types.Position(**r["end"])),
                              new_text=fix["newText"])
        out.append(types.CodeAction(title=f"Change to {fix['newText']}", kind=types.CodeActionKind.QuickFix,
                                    diagnostics=[d], is_preferred=True,
                                    edit=types.WorkspaceEdit(changes={params.text_document.uri: [edit]})))
    return out


@server.feature(types.TEXT_DOCUMENT_FORMATTING)
def _formatting(ls: RlangServer, params: types.DocumentFormattingParams) -> list[types.TextEdit] | None:
    doc = ls.workspace.get_text_document(params.text_document.uri)
    try:
        text = format_source(doc.source, doc.uri)
    except RlangError:
        return None  # the diagnostics say why
    if text == doc.source:
        return []
    end = ServerTextPosition(len(doc.lines), 0)
    return [types.TextEdit(range=doc.range_to_client_units(ServerTextRange(ServerTextPosition(0, 0), end)),
                           new_text=text)]


def serve() -> int:
    """Run the server on stdin/stdout until the client shuts it down; returns the exit code."""
    server.start_io()
    return 0
