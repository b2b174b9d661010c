"""Fuzzing the language: generated and mutated programs raise only RlangError, always located."""

import os

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from reactive_lang.lang.compiler import MODIFIERS, compile_program
from reactive_lang.lang.errors import RlangError
from reactive_lang.lang.parser import parse

SLOW = os.environ.get("RLANG_FUZZ_SLOW") == "1"
CASES = 10_000 if SLOW else 300

numbers = st.sampled_from(["0", "0.4", "-0.4", "10cm", "100mm", "3s", "250ms", "20N", "8px", "4px/s", "45deg",
                           "1e3", "2m/s^2", "3kg", ".5", "9999"])
names = st.sampled_from(["object", "ball", "a", "home", "thing", "tcp", "elbow", "both"])
mods = st.sampled_from(sorted(MODIFIERS) + ["visibilty", "x", "y-wal"])


@st.composite
def modifier(draw):
    m = "\\" + draw(mods)
    if draw(st.booleans()):
        m += "(" + ", ".join(f"{draw(st.sampled_from(['M', 'D', 'margin', 'links', 'K']))}="
                             f"{draw(st.one_of(numbers, names))}" for _ in range(draw(st.integers(1, 2)))) + ")"
    if draw(st.booleans()):
        subj = draw(st.sampled_from(["", "", "force "]))
        m += subj + draw(st.sampled_from([">=", "<=", ">", "<", "="])) + draw(st.one_of(numbers, names))
    return m


@st.composite
def target(draw):
    t = draw(st.one_of(names, st.builds(lambda xs: "pose(" + ", ".join(xs) + ")",
                                        st.lists(numbers, min_size=1, max_size=7))))
    if draw(st.booleans()):
        t += " + (" + ", ".join(draw(st.lists(numbers, min_size=3, max_size=3))) + ")"
    if draw(st.booleans()):
        t = "above " + t + " by " + draw(numbers)
    return t


@st.composite
def statement(draw):
    kind = draw(st.sampled_from(["MoveTo", "MoveJ", "Wait", "Stop", "let", "always"]))
    with_ = (" with " + " ".join(draw(st.lists(modifier(), min_size=1, max_size=3)))) if draw(st.booleans()) else ""
    if kind == "MoveTo":
        return f"MoveTo {draw(target())}{with_};"
    if kind == "MoveJ":
        return "MoveJ [" + ", ".join(draw(st.lists(numbers, min_size=1, max_size=8))) + "]" + with_ + ";"
    if kind == "Wait":
        return f"Wait {draw(numbers)}{with_};"
    if kind == "let":
        return f"let {draw(names)} = {draw(target())};"
    if kind == "always":
        return "always " + " ".join(draw(st.lists(modifier(), min_size=1, max_size=3))) + ";"
    return "Stop;"


@st.composite
def program(draw):
    text = "\n".join(draw(st.lists(statement(), min_size=1, max_size=5)))
    if draw(st.booleans()):  # mutate: delete, insert or swap characters
        chars = list(text)
        for _ in range(draw(st.integers(1, 4))):
            i = draw(st.integers(0, max(len(chars) - 1, 0)))
            op = draw(st.sampled_from(["del", "ins", "dup"]))
            if op == "del" and chars:
                del chars[i]
            elif op == "ins":
                chars.insert(i, draw(st.sampled_from(list(";()[]\\+-=<>,# \n.a0\t\"'{}@"))))
            elif chars:
                chars.insert(i, chars[i])
        text = "".join(chars)
    return text


@settings(max_examples=CASES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(program())
def test_parser_and_compiler_raise_only_located_rlang_errors(source):
    try:
        compile_program(parse(source, "fuzz.rl"), source)
    except RlangError as exc:
        assert exc.diagnostics
        for d in exc.diagnostics:
            assert d.span.file == "fuzz.rl" and d.span.line >= 1 and d.span.column >= 1
            assert d.message
        assert exc.render().startswith("fuzz.rl:")


@settings(max_examples=CASES, deadline=None)
@given(st.text(max_size=200))
def test_arbitrary_text_never_crashes_the_parser(source):
    try:
        parse(source, "fuzz.rl")
    except RlangError as exc:
        assert exc.diagnostics and exc.diagnostics[0].span.line >= 1
