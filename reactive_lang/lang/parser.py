"""Parse rlang source into the AST (Lark LALR, grammar loaded once and cached).

Syntax errors are collected for the whole file: after an error the parser skips to the end of
the offending statement (the next ``;``) and continues, so one run reports every statement that
does not parse.
"""

from __future__ import annotations

import math
import re
import unicodedata
from functools import lru_cache

from lark import Lark, Token, Transformer_NonRecursive, v_args
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from reactive_lang.inputs import InputError, read_text
from reactive_lang.lang import ast
from reactive_lang.lang.kinds import statement_nodes
from reactive_lang.lang.errors import Diagnostic, RlangError, describe_character, did_you_mean, shorten
from reactive_lang.lang.units import UNITS, convert, split_quantity
from reactive_lang.paths import grammar_path

#: Names of the punctuation and value terminals in messages ("expected ';'"); the keywords'
#: spellings come from the grammar itself (``KEYWORDS``).
_PUNCTUATION = {
    "SEMICOLON": "';'", "COMMA": "','", "LPAR": "'('", "RPAR": "')'", "LSQB": "'['", "RSQB": "']'",
    "LBRACE": "'{'", "RBRACE": "'}'", "PLUS": "'+'", "MINUS": "'-'", "EQUAL": "'='", "MODIFIER": "a modifier (\\name)",
    "QUANTITY": "a number", "NAME": "a name", "COMPARATOR": "a comparison (>=, <=, >, <, ==)", "$END": "end of file",
}


def _grammar_words() -> tuple[dict[str, str], tuple[str, ...], tuple[str, ...], frozenset[str]]:
    """From the grammar's terminals: (terminal name -> its spelling in messages, the keywords,
    the keywords that start a statement, their terminal names).  A keyword is a case-insensitive string terminal
    (``MOVETO.2: "MoveTo"i``), written in the grammar in its canonical spelling."""
    lark = _parser()
    keywords = {t.name: t.pattern.value for t in lark.terminals
                if type(t.pattern).__name__ == "PatternStr" and "i" in t.pattern.flags}
    statement_rules = {r.expansion[0].name for r in lark.rules if r.origin.name == "statement"}
    starting = tuple(dict.fromkeys(r.expansion[0].name for r in lark.rules
                                   if r.origin.name in statement_rules and r.expansion
                                   and r.expansion[0].name in keywords))
    words = {**_PUNCTUATION, **{name: (f"'{v}'" if v.islower() else v) for name, v in keywords.items()}}
    return words, tuple(keywords.values()), tuple(keywords[t] for t in starting), frozenset(starting)


#: At most this many offsets (``+ (dx, dy, dz)``, ``- (…)``) and ``above … by`` chained on one
#: target: deeper chains are refused with a located error (they are never needed -- one offset
#: can carry the sum -- and every later stage walks the chain, so a bound keeps each one safe).
MAX_TARGET_DEPTH = 100


@lru_cache(maxsize=1)
def _parser() -> Lark:
    """The LALR parser of grammar/rlang.lark.  Building its tables takes about 0.2 s, so Lark keeps
    them in the disk cache (``robot/disk_cache.py``'s folder; Lark checks the grammar's hash when
    it loads them)."""
    from reactive_lang.robot.disk_cache import cache_dir, key_of

    text = grammar_path().read_text()
    folder = cache_dir()
    cache: str | bool = False
    if folder is not None:
        try:
            folder.mkdir(parents=True, exist_ok=True)
            cache = str(folder / (key_of("lark", (text.encode(),)) + ".pickle"))
        except OSError:  # no writable cache: build the tables each time
            pass
    return Lark(text, parser="lalr", propagate_positions=True, maybe_placeholders=False, cache=cache)


_TOKEN_WORDS, KEYWORDS, STATEMENT_KEYWORDS, STATEMENT_TERMINALS = _grammar_words()


class _ToAst(Transformer_NonRecursive):
    """Lark tree -> frozen dataclasses, converting units as it goes (iterative: a deep tree
    cannot exhaust Python's recursion limit)."""

    def __init__(self, file: str):
        super().__init__()
        self.file = file
        self.errors: list[Diagnostic] = []

    def _span(self, meta_or_token) -> ast.Span:
        m = meta_or_token
        return ast.Span(self.file, m.line, m.column, m.end_line, max(m.end_column - 1, m.column))

    def QUANTITY(self, tok: Token) -> ast.Quantity:
        span = self._span(tok)
        value, unit = split_quantity(str(tok))
        try:
            si, dim = convert(value, unit)
        except KeyError:
            hint = did_you_mean(shorten(unit, 20), list(UNITS)) or f"units: {', '.join(UNITS)}"
            self.errors.append(Diagnostic(f"unknown unit '{shorten(unit)}' in '{shorten(str(tok))}'", span, hint))
            si, dim = value, ast.INVALID
        if not (math.isfinite(value) and math.isfinite(si)):
            # 1e309, a 400-digit number: a float overflows to infinity (a Wait that never ends,
            # NaN in a pose's rotation): refused here, so that no later stage sees it
            self.errors.append(Diagnostic(f"number '{shorten(str(tok))}' is too large (not a finite value)",
                                          span, "numbers must be finite: below about 1.8e308 in magnitude"))
            si, dim = 0.0, ast.INVALID
        return ast.Quantity(si, dim, str(tok), span)

    def NAME(self, tok: Token) -> ast.Name:
        return ast.Name(str(tok), self._span(tok))

    @v_args(meta=True)
    def start(self, meta, items):
        return ast.Program(tuple(items), self.file)

    def __default__(self, data, children, meta):
        """A statement kind's rule builds its registered node (``lang/kinds.py``) from the
        children that are not keyword tokens."""
        node = statement_nodes().get(data)
        if node is None:
            return super().__default__(data, children, meta)
        return node.from_tree([c for c in children if not isinstance(c, Token)], self._span(meta))

    @v_args(meta=True)
    def with_clause(self, meta, items):
        return tuple(i for i in items if isinstance(i, ast.Modifier))

    @v_args(meta=True)
    def let(self, meta, items):
        rest = [i for i in items if not isinstance(i, Token)]
        return ast.Let(rest[0].id, rest[1], self._span(meta))

    @v_args(meta=True)
    def frame_def(self, meta, items):
        rest = [i for i in items if not isinstance(i, Token)]
        return ast.FrameDef(rest[0], rest[1], rest[2] if len(rest) > 2 else None, self._span(meta))

    @v_args(meta=True)
    def tool_def(self, meta, items):
        rest = [i for i in items if not isinstance(i, Token)]
        return ast.ToolDef(rest[0], rest[1], self._span(meta))

    @v_args(meta=True)
    def always(self, meta, items):
        return ast.Always(tuple(i for i in items if isinstance(i, ast.Modifier)), self._span(meta))

    @v_args(meta=True)
    def block(self, meta, items):
        return tuple(items)

    @v_args(meta=True)
    def measure(self, meta, items):
        return ast.Measure(items[0].id, tuple(items[1:]), self._span(meta))

    @v_args(meta=True)
    def compare(self, meta, items):
        return ast.Compare(items[0], str(items[1]), items[2], self._span(meta))

    @v_args(meta=True)
    def and_cond(self, meta, items):
        return ast.BoolOp("and", items[0], items[2], self._span(meta))

    @v_args(meta=True)
    def or_cond(self, meta, items):
        return ast.BoolOp("or", items[0], items[2], self._span(meta))

    @v_args(meta=True)
    def not_cond(self, meta, items):
        return ast.Not(items[1], self._span(meta))

    @v_args(meta=True)
    def named(self, meta, items):
        return items[0]

    @v_args(meta=True)
    def pose(self, meta, items):
        return ast.PoseLiteral(tuple(i for i in items if isinstance(i, (ast.Quantity, ast.Name))), self._span(meta))

    @v_args(meta=True)
    def vector(self, meta, items):
        return tuple(items)

    @v_args(meta=True)
    def joint_list(self, meta, items):
        return tuple(items)

    @v_args(meta=True)
    def offset_plus(self, meta, items):
        return ast.Offset(items[0], items[1], 1, self._span(meta))

    @v_args(meta=True)
    def offset_minus(self, meta, items):
        return ast.Offset(items[0], items[1], -1, self._span(meta))

    @v_args(meta=True)
    def tool_plus(self, meta, items):
        rest = [i for i in items if not isinstance(i, Token)]
        return ast.ToolOffset(rest[0], rest[1], 1, self._span(meta))

    @v_args(meta=True)
    def tool_minus(self, meta, items):
        rest = [i for i in items if not isinstance(i, Token)]
        return ast.ToolOffset(rest[0], rest[1], -1, self._span(meta))

    @v_args(meta=True)
    def in_frame(self, meta, items):
        rest = [i for i in items if not isinstance(i, Token)]
        return ast.InFrame(rest[0], rest[1], self._span(meta))

    @v_args(meta=True)
    def above(self, meta, items):
        rest = [i for i in items if not isinstance(i, Token)]
        return ast.Above(rest[0], rest[1], self._span(meta))

    @v_args(meta=True)
    def modifier(self, meta, items):
        name = str(items[0])[1:]
        args = next((i for i in items[1:] if isinstance(i, tuple)), ())
        cond = next((i for i in items[1:] if isinstance(i, ast.Condition)), None)
        frame = items[-1] if len(items) > 2 and isinstance(items[-2], Token) and items[-2].type == "IN" else None
        return ast.Modifier(name, args, cond, self._span(meta), frame)

    @v_args(meta=True)
    def args(self, meta, items):
        return tuple(items)

    @v_args(meta=True)
    def keyword_arg(self, meta, items):
        return ast.Arg(items[0].id, items[1], self._span(meta))

    @v_args(meta=True)
    def positional_arg(self, meta, items):
        return ast.Arg(None, items[0], self._span(meta))

    @v_args(meta=True)
    def condition(self, meta, items):
        return ast.Condition(str(items[0]), items[1], None, self._span(meta))

    @v_args(meta=True)
    def subject_condition(self, meta, items):
        return ast.Condition(str(items[1]), items[2], items[0].id, self._span(meta))


def _expected(exc: UnexpectedInput) -> list[str]:
    """What the parser could have taken where ``exc`` happened, in words: the terminals of its
    state's row of the parse table.  Not the contextual lexer's set (``exc.allowed``): that one
    lacks the keywords, which its ``NAME`` retypes, and a state's lexer may be shared by states
    that accept different terminals."""
    state = getattr(exc, "state", None)
    table = getattr(getattr(state, "parse_conf", None), "parse_table", None)
    if table is not None:
        allowed = {t for t in table.states[state.position] if t.isupper()}
    else:
        allowed = getattr(exc, "expected", None) or getattr(exc, "allowed", None) or set()
    return sorted({_TOKEN_WORDS.get(t, t.lower()) for t in allowed if not t.startswith("__")})


def _describe(tok: Token) -> str:
    if tok.type == "NAME":
        return f"name '{tok}'"
    if tok.type == "QUANTITY":
        return f"number '{tok}'"
    if tok.type == "MODIFIER":
        return f"modifier '{tok}'"
    return f"'{tok}'"


def _open_bracket(source: str, pos: int) -> tuple[str, int] | None:
    """The innermost bracket ``(`` or ``[`` still open at ``pos`` within its statement (comments
    skipped), and its offset; None when none is."""
    start = source.rfind(";", 0, pos) + 1
    stack: list[tuple[str, int]] = []
    i = start
    while i < pos:
        c = source[i]
        if c == "#":
            nl = source.find("\n", i)
            i = pos if nl < 0 else nl
            continue
        if c in "([":
            stack.append((c, i))
        elif c in ")]" and stack:
            stack.pop()
        i += 1
    return stack[-1] if stack else None


def _statement_name_before(exc: UnexpectedToken, source: str) -> tuple[str, int] | None:
    """(the name, its offset) when ``exc`` is a call's missing ``(`` right after a name that starts
    a statement, a misspelt keyword more likely than a call; None otherwise."""
    allowed = set(getattr(exc, "expected", None) or ())
    if allowed != {"LPAR"} or exc.token.start_pos is None:
        return None
    before = source[:exc.token.start_pos]
    m = re.search(r"([A-Za-z_][A-Za-z0-9_]*)\s*$", before)
    if m is None:
        return None
    head = "\n".join(line.split("#")[0] for line in before[:m.start()].lstrip("\ufeff").splitlines()).rstrip()
    if head and not head.endswith((";", "{", "}")):
        return None
    return m.group(1), m.start()


def _where(source: str, offset: int) -> str:
    line = source.count("\n", 0, offset) + 1
    return f"line {line}, column {offset - (source.rfind(chr(10), 0, offset) + 1) + 1}"


def _syntax_diagnostic(exc: UnexpectedInput, source: str, file: str) -> Diagnostic:
    line, col = exc.line, exc.column
    if isinstance(exc, UnexpectedEOF) or (isinstance(exc, UnexpectedToken) and exc.token.type == "$END"):
        lines = source.splitlines() or [""]
        line = len(lines)
        col = len(lines[-1]) + 1 if lines else 1
        span = ast.Span(file, line, max(col - 1, 1), line, max(col - 1, 1))
        return Diagnostic("unexpected end of file: a statement is not finished", span,
                          "every statement ends with ';'")
    if isinstance(exc, UnexpectedToken):
        tok = exc.token
        misnamed = _statement_name_before(exc, source)
        if misnamed is not None:  # 'MovTo object;': a name starts the statement, and no call follows
            word, start = misnamed
            line = source.count("\n", 0, start) + 1
            col = start - (source.rfind("\n", 0, start) + 1) + 1
            return Diagnostic(f"unexpected name '{word}': a statement starts with " + ", ".join(STATEMENT_KEYWORDS)
                              + ", or a procedure's name (a call)", ast.Span(file, line, col, line, col + len(word) - 1),
                              did_you_mean(word, KEYWORDS))
        text = str(tok)
        end_col = (tok.end_column or col + len(text)) - 1
        span = ast.Span(file, line, col, tok.end_line or line, max(end_col, col))
        hint = None
        if tok.type == "NAME":
            hint = did_you_mean(text, KEYWORDS)
        expected = _expected(exc)
        # the parser's state is shared by pose(...) and [...]: offer only the closing bracket open here
        opened = _open_bracket(source, tok.start_pos) if tok.start_pos is not None else None
        closing = {"(": "')'", "[": "']'"}
        if opened is not None:
            expected = [e for e in expected if e not in closing.values() or e == closing[opened[0]]]
        else:  # (LALR shares states between a target in a statement and one in a call's arguments)
            expected = [e for e in expected if e not in (*closing.values(), "','")]
        msg = f"unexpected {_describe(tok)}"
        if "MoveTo" in expected:
            msg += ": a statement starts with " + ", ".join(STATEMENT_KEYWORDS)
        elif expected:
            msg += "; expected " + ", ".join(expected)
        previous = source[:tok.start_pos].rstrip()[-1:] if tok.start_pos else ""
        if hint is None and opened is not None and closing[opened[0]] in expected:
            hint = f"is a {closing[opened[0]]} missing? the '{opened[0]}' at {_where(source, opened[1])} is not closed"
        elif hint is None and tok.type == "NAME" and text in UNITS and previous.isdigit():
            number = source[:tok.start_pos].split()[-1]
            hint = f"write the unit right after the number, without a space: {number}{text}"
        elif hint is None and tok.type in STATEMENT_TERMINALS:
            hint = "is a ';' missing at the end of the previous statement?"
        return Diagnostic(msg, span, hint)
    assert isinstance(exc, UnexpectedCharacters)
    ch = source[exc.pos_in_stream] if exc.pos_in_stream < len(source) else "?"
    span = ast.Span(file, line, col, line, col)
    hint = "modifiers start with a backslash, e.g. \\visibility" if ch == "/" else None
    return Diagnostic(f"unexpected character {ch!r}", span, hint)


#: What ends a word around a foreign character, for its message (``'2٠0N'`` in ``force>2٠0N``).
_WORD_ENDS = set(" \t\r\n\f(),;[]=<>+#")


def _foreign_characters(source: str, file: str) -> list[Diagnostic]:
    """A located error for each word that holds a character outside ASCII (comments aside, where
    any character is allowed), naming the character: a digit of another script (``0٠5s``, which
    would read as 05), an invisible one (a zero-width space in ``Mo\u200bveTo``) or a look-alike
    letter (a Cyrillic ``о`` in ``MоveTo``).  The language's words and numbers are ASCII."""
    out: list[Diagnostic] = []
    line, line_start, word_end = 1, 0, -1
    for i, ch in enumerate(source):
        if ch == "\n":
            line, line_start = line + 1, i + 1
        elif ch == "#":  # a comment: skip to its end (or the file's)
            nl = source.find("\n", i)
            word_end = len(source) if nl < 0 else nl
        if ch.isascii() or i < word_end or (i == 0 and ch == "\ufeff"):
            continue
        start = i
        while start > line_start and source[start - 1] not in _WORD_ENDS:
            start -= 1
        word_end = i
        while word_end < len(source) and (source[word_end] not in _WORD_ENDS or word_end == i):
            word_end += 1
        word = source[start:word_end]
        shown = "".join(c if c.isascii() or c.isprintable() and not c.isspace() else f"\\u{ord(c):04x}"
                        for c in word)
        col = i - line_start + 1
        span = ast.Span(file, line, col, line, col)
        category, plain = unicodedata.category(ch), "".join(c for c in word if c.isascii())
        if category == "Nd":
            why = f"numbers are written with the ASCII digits 0-9 (this is a digit {unicodedata.digit(ch)})"
            hint = "type the number again with 0-9 and '.'"
        elif category[0] in "CZ":  # a format, control or space character: nothing to see
            why, hint = "an invisible character", f"delete it ('{plain}' is meant)" if plain in KEYWORDS else "delete it"
        else:
            why = "rlang's words are ASCII letters"
            hint = (did_you_mean(plain, KEYWORDS) if plain else None) or "retype the word in ASCII"
        out.append(Diagnostic(f"{describe_character(ch)} in '{shorten(shown)}': {why}", span, hint))
    return out


def _blank_statement(source: str, pos: int) -> str:
    """Replace the statement containing ``pos`` by spaces (newlines kept, positions preserved): from
    the end of the statement before (a ``;`` or a block's brace) to its ``;``, or to the brace that
    ends its block."""
    start = max(source.rfind(c, 0, pos) for c in ";{}") + 1
    semi, brace = source.find(";", pos), source.find("}", pos)
    if brace >= 0 and (semi < 0 or brace < semi):
        end = brace if brace > pos else brace + 1  # (the brace itself when it is the unexpected token)
    else:
        end = len(source) if semi < 0 else semi + 1
    chunk = "".join(c if c == "\n" else " " for c in source[start:end])
    return source[:start] + chunk + source[end:]


def _target_depth_errors(program: ast.Program) -> list[Diagnostic]:
    """A located error for every statement whose target chains more than ``MAX_TARGET_DEPTH``
    offsets (walked iteratively)."""
    out = []
    for st in program.statements:
        node, depth = getattr(st, "target", None), 0
        while isinstance(node, (ast.Offset, ast.Above, ast.ToolOffset, ast.InFrame)):
            depth += 1
            node = node.base
        if depth > MAX_TARGET_DEPTH:
            out.append(Diagnostic(f"{depth} offsets chained on one target; at most {MAX_TARGET_DEPTH}",
                                  st.target.span, "add the offsets up into one: pose + (dx, dy, dz)"))
    return out


def parse(source: str, file: str = "<input>") -> ast.Program:
    """Parse a whole program.

    A leading UTF-8 byte-order mark is read as a space (columns stay those of ``source``).

    Raises:
        RlangError: with every syntax error of the file, every bad unit, every non-finite number
            and every over-long offset chain.
    """
    program, diags = parse_collecting(source, file)
    if diags:
        raise RlangError(diags, source)
    return program


def parse_collecting(source: str, file: str = "<input>") -> tuple[ast.Program | None, list[Diagnostic]]:
    """Parse a whole program, returning what is wrong instead of raising it.

    Returns:
        (the program, the value errors: bad units, non-finite numbers, over-long offset chains;
        an offending number's ``dimension`` is ``ast.INVALID``: the compiler passes over it), or (None, the
        syntax errors and those value errors) when the file does not parse.  Sorted by position.
    """
    diags: list[Diagnostic] = []
    text = " " + source[1:] if source.startswith("\ufeff") else source
    tree = None
    for _ in range(200):
        try:
            tree = _parser().parse(text)
            break
        except UnexpectedInput as exc:
            diags.append(_syntax_diagnostic(exc, source, file))
            pos = getattr(exc, "pos_in_stream", None)
            if pos is None and isinstance(exc, UnexpectedToken):
                pos = exc.token.start_pos
            if pos is None or isinstance(exc, UnexpectedEOF) or (
                    isinstance(exc, UnexpectedToken) and exc.token.type == "$END"):
                break
            new_text = _blank_statement(text, pos)
            if new_text == text:
                break
            text = new_text
    foreign = _foreign_characters(source, file)
    if foreign:  # the lexer's error at such a character says less (unexpected name 'Mo'): the one to show
        lines = {d.span.line for d in foreign}
        diags = foreign + [d for d in diags if d.span.line not in lines]
    if tree is None or foreign:
        return None, sorted(diags, key=lambda d: (d.span.line, d.span.column))
    syntax = bool(diags)
    transformer = _ToAst(file)
    program = transformer.transform(tree)
    diags += transformer.errors
    deep = _target_depth_errors(program)
    diags += deep
    diags.sort(key=lambda d: (d.span.line, d.span.column))
    # every later stage walks an offset chain: one over the bound leaves nothing to compile
    return (None if syntax or deep else program), diags


def read_source(path, what: str = "program") -> str:
    """The text of a source file (`reactive_lang.inputs.read_text`: a regular file of at most
    ``MAX_INPUT_BYTES``, UTF-8, a leading byte-order mark dropped).

    Raises:
        RlangError: located at the file (unreadable, not a regular file, too large) or at the line
            and column of the first byte that is not UTF-8.
    """
    try:
        return read_text(path, what)
    except InputError as exc:
        line, col = exc.line or 1, exc.col or 1
        span = ast.Span(str(path), line, col, line, col)
        raise RlangError([Diagnostic(f"cannot read {what}: {exc.reason}", span, exc.hint)], None) from None


def parse_file(path) -> ast.Program:
    """Parse a file; unreadable files raise RlangError too (no traceback for bad input)."""
    return parse(read_source(path), str(path))
