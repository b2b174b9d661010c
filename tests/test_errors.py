"""The public error hierarchy (reactive_lang/errors.py) and the internal classes built on it."""

import pickle

import pytest

import reactive_lang as rl
from reactive_lang.lang.errors import RlangError
from reactive_lang.lang.parser import parse
from reactive_lang.sim.scenario import ScenarioError as SimScenarioError
from reactive_lang.sim.scenario import parse_scenario


def test_the_parser_and_compiler_errors_are_program_errors_with_located_tuples():
    with pytest.raises(rl.ProgramError) as info:
        rl.compile("MoveTo pose(0.4, 0, 0.3) with \\y-wal>=0;\n", "w.rl")
    err = info.value
    assert isinstance(err, RlangError) and isinstance(err, rl.ReactiveLangError)
    (d,) = err.diagnostics
    assert isinstance(d, tuple) and len(d) == 4 and d == (d.line, d.col, d.message, d.hint)
    assert d.span.file == "w.rl" and d.file == "w.rl" and (d.span.line, d.span.column) == (d.line, d.col)
    # the rendering the CLI prints is the error's text
    assert str(err) == err.render() and err.render().startswith(f"w.rl:{d.line}:{d.col}: error: ")


def test_scenario_errors_are_program_errors_and_still_value_errors():
    with pytest.raises(rl.ScenarioError) as info:
        parse_scenario("[robot]\nspeed = 3\n", "s.toml")
    err = info.value
    assert isinstance(err, SimScenarioError) and isinstance(err, ValueError) and isinstance(err, rl.ProgramError)
    (d,) = err.diagnostics
    assert d.line is None and d.col is None and "unknown key 'speed'" in d.message
    assert str(err) == d.message and str(err).startswith("s.toml: ")


def test_errors_survive_pickling_for_worker_processes():
    for make in (lambda: parse("MoveTo x\n", "p.rl"), lambda: parse_scenario("seed = -1\n")):
        try:
            make()
        except rl.ProgramError as exc:
            back = pickle.loads(pickle.dumps(exc))
            assert type(back) is type(exc) and back.diagnostics == exc.diagnostics and str(back) == str(exc)
        else:
            pytest.fail("no error raised")


def test_a_program_error_from_plain_tuples():
    err = rl.ProgramError([(2, 5, "bad thing", "do the good thing")])
    assert err.diagnostics == [(2, 5, "bad thing", "do the good thing")]
    assert str(err) == "2:5: bad thing\n  hint: do the good thing"
    assert rl.ProgramError("no location").diagnostics == [(None, None, "no location", None)]
    assert not issubclass(rl.RobotError, rl.ProgramError) and issubclass(rl.RobotError, rl.ReactiveLangError)


def test_a_bad_number_does_not_hide_the_programs_other_errors():
    """Every error at once (user trial D6): a non-finite number or an unknown unit is reported
    together with the compiler's errors elsewhere, and not again as an out-of-range value."""
    import reactive_lang as rl

    source = "Wait 1e309s;\nMoveTo nowhere;\nMoveTo pose(0.4, 0, 0.3) with \\speed<=1e309 \\y-wall>=3kg;\n"
    with pytest.raises(rl.ProgramError) as info:
        rl.compile(source, file="d6.rl")
    found = [(d.line, d.col, d.message.split(":")[0]) for d in info.value.diagnostics]
    assert found == [(1, 6, "number '1e309s' is too large (not a finite value)"), (2, 8, "unknown name 'nowhere'"),
                     (3, 39, "number '1e309' is too large (not a finite value)"), (3, 54, "unknown unit 'kg' in '3kg'")]
