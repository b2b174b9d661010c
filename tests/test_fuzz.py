"""Fuzzing the language: generated and mutated programs raise only RlangError, always located."""

import os

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from reactive_lang.lang.compiler import MODIFIERS, compile_program
from reactive_lang.lang.errors import RlangError
from reactive_lang.lang.parser import parse

#: RLANG_FUZZ_SLOW=1: many more cases, drawn at random; otherwise a fixed sequence (``derandomize``),
#: so that CI is deterministic.
SLOW = os.environ.get("RLANG_FUZZ_SLOW") == "1"
CASES = 10_000 if SLOW else 300

numbers = st.sampled_from(["0", "0.4", "-0.4", "10cm", "100mm", "3s", "250ms", "20N", "8px", "4px/s", "45deg",
                           "1e3", "2m/s^2", "3kg", ".5", "9999", "1e309", "-1e309s", "9" * 400 + "mm"])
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
    if draw(st.integers(0, 9)) == 0:  # a long chain of offsets, sometimes past the bound (100)
        t += " - (1mm, 0, 0)" * draw(st.integers(1, 150))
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


@settings(derandomize=not SLOW, database=None, max_examples=CASES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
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


@settings(derandomize=not SLOW, database=None, max_examples=CASES, deadline=None)
@given(st.text(max_size=200))
def test_arbitrary_text_never_crashes_the_parser(source):
    try:
        parse(source, "fuzz.rl")
    except RlangError as exc:
        assert exc.diagnostics and exc.diagnostics[0].span.line >= 1


# ----------------------------------------------------------------------------- scenarios (issue 17)
import json  # noqa: E402
import math  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from reactive_lang.robot.spec import default_spec  # noqa: E402
from reactive_lang.sim.scenario import (  # noqa: E402
    Scenario, ScenarioError, check_against_limits, load_scenario, parse_scenario,
)

SCENARIO_CASES = 2000 if SLOW else 150
#: the robot's joint limits (arm.xml), for valid start poses
Q_MIN = (-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973)
Q_MAX = (2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973)


def _toml(v) -> str:
    """A Python value as a TOML value (floats as repr: inf and nan are TOML too)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return {"inf": "inf", "-inf": "-inf", "nan": "nan"}.get(repr(v), repr(v))
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


def _floats(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


def _vec(n, lo, hi):
    return st.lists(_floats(lo, hi), min_size=n, max_size=n)


@st.composite
def valid_scenario(draw, max_push_n: float = 1000.0) -> dict:
    """A scenario every value of which is in its documented range."""
    sc: dict = {}
    if draw(st.booleans()):
        sc["seed"] = draw(st.integers(0, 2 ** 63 - 1))
    robot = {}
    if draw(st.booleans()):
        robot["q0"] = [draw(_floats(lo, hi)) for lo, hi in zip(Q_MIN, Q_MAX)]
    if draw(st.booleans()):
        robot["axis_mode"] = draw(st.sampled_from(["position", "torque"]))
    if draw(st.booleans()):
        robot["friction_scale"] = draw(_floats(0.0, 10.0))
    sc["robot"] = robot
    if draw(st.booleans()):
        sc["ball"] = {"pos": draw(_vec(3, -3.0, 3.0)), "radius": draw(_floats(0.005, 0.5))}
    if draw(st.booleans()):
        sc["camera"] = {"rate_hz": draw(_floats(1.0, 250.0)), "latency_s": draw(_floats(0.0, 1.0)),
                        "pixel_noise_px": draw(_floats(0.0, 50.0)),
                        "extrapolation": draw(st.sampled_from(["linear", "kinematic"]))}
    if draw(st.booleans()):
        physics = draw(st.sampled_from([0.0005, 0.001, 0.002]))
        k = draw(st.integers(max(1, round(0.001 / physics)), 8))  # control_dt >= 1 ms
        sc["sim"] = {"physics_dt": physics, "control_dt": physics * k,
                     "max_time_s": draw(_floats(0.1, 3600.0))}
    pushes = []
    for _ in range(draw(st.integers(0, 2))):
        p = {"start": draw(_floats(0.0, 100.0)), "duration": draw(_floats(0.01, 10.0)),
             "force": draw(_vec(3, -max_push_n, max_push_n))}
        if draw(st.booleans()):
            p["torque"] = draw(_vec(3, -200.0 * max_push_n / 1000.0, 200.0 * max_push_n / 1000.0))
        where = draw(st.sampled_from(["", "site", "body"]))
        if where == "site":
            p["site"] = draw(st.sampled_from(["tcp", "elbow"]))
        elif where == "body":
            p["body"] = draw(st.sampled_from(["link3", "link5", "hand"]))
        pushes.append(p)
    if pushes:
        sc["push"] = pushes
    if draw(st.booleans()):
        sc["occlusion"] = [{"start": draw(_floats(0.0, 10.0)), "duration": draw(_floats(0.01, 5.0))}]
    return sc


_NOT_NUMBERS = st.sampled_from([math.inf, -math.inf, math.nan, 1e300, -1e300, True, "x", "", [], {"a": 1}])


def _bad_number(lo, hi):
    """A value that is not a number in [lo, hi]."""
    return st.one_of(_NOT_NUMBERS, _floats(hi + 1e-6 * max(1.0, abs(hi)), 1e12),
                     _floats(-1e12, lo - 1e-6 * max(1.0, abs(lo))))


def _bad_vector(n, lo, hi):
    """A list that is not n numbers in [lo, hi]: wrong length, or one bad element."""
    good = _vec(n, lo, hi)
    return st.one_of(
        st.lists(_floats(lo, hi), min_size=0, max_size=n - 1), st.lists(_floats(lo, hi), min_size=n + 1, max_size=9),
        st.tuples(good, st.integers(0, n - 1), _bad_number(lo, hi)).map(lambda t: t[0][:t[1]] + [t[2]] + t[0][t[1] + 1:]),
        st.sampled_from(["x", 1.0, {"a": 1}]))


#: (section, key) -> values that key must refuse
BAD = {
    ("", "seed"): st.one_of(st.integers(-2 ** 63, -1), st.sampled_from([1.5, "1", True, [1]])),
    ("robot", "q0"): _bad_vector(7, -4.0, 4.0),
    ("robot", "axis_mode"): st.sampled_from(["velocity", "", 1, "Position"]),
    ("robot", "friction_scale"): _bad_number(0.0, 10.0),
    ("ball", "pos"): _bad_vector(3, -3.0, 3.0),
    ("ball", "radius"): _bad_number(0.005, 0.5),
    ("camera", "rate_hz"): _bad_number(1.0, 250.0),
    ("camera", "latency_s"): _bad_number(0.0, 1.0),
    ("camera", "pixel_noise_px"): _bad_number(0.0, 50.0),
    ("camera", "extrapolation"): st.sampled_from(["none", 1, ""]),
    ("sim", "physics_dt"): _bad_number(1e-4, 0.01),
    ("sim", "control_dt"): _bad_number(1e-3, 0.05),
    ("sim", "max_time_s"): st.one_of(_bad_number(1e-9, 3600.0), st.just(0.0)),
    # (unbounded above: 1e300 s is a start, if a late one)
    ("push", "start"): st.one_of(_NOT_NUMBERS.filter(lambda v: v != 1e300), _floats(-1e12, -1e-9)),
    ("push", "duration"): st.one_of(_bad_number(1e-9, 3600.0), st.just(0.0)),
    ("push", "force"): _bad_vector(3, -1000.0, 1000.0),
    ("push", "torque"): _bad_vector(3, -200.0, 200.0),
    ("push", "site"): st.sampled_from(["", "nope", 1]),
    ("occlusion", "duration"): st.one_of(_bad_number(1e-9, 3600.0), st.just(0.0)),
}


@st.composite
def invalid_scenario(draw) -> str:
    """A valid scenario with one defect: a bad value, an unknown key or section, an unknown push
    site/body, a missing key, a q0 outside the limits, a syntax mutation or deep nesting."""
    sc = draw(valid_scenario())
    kind = draw(st.sampled_from(["value", "value", "value", "key", "section", "site", "missing", "q0", "nest",
                                 "syntax"]))
    if kind == "value":
        section, key = draw(st.sampled_from(sorted(BAD)))
        bad = draw(BAD[(section, key)])
        if section == "":
            sc["seed"] = bad
        elif section in ("push", "occlusion"):
            item = {"start": 1.0, "duration": 1.0} | ({"force": [0.0, 1.0, 0.0]} if section == "push" else {})
            sc[section] = [item | {key: bad}]
        else:
            sc.setdefault(section, {})[key] = bad
    elif kind == "key":
        sc.setdefault(draw(st.sampled_from(["robot", "ball", "camera", "sim"])), {})[draw(
            st.sampled_from(["colour", "q", "dt", "rate"]))] = 1
    elif kind == "section":
        sc[draw(st.sampled_from(["wind", "robots", "Push", "pushes"]))] = {"a": 1}
    elif kind == "site":
        key = draw(st.sampled_from(["site", "body"]))
        sc["push"] = [{"start": 0.0, "duration": 1.0, "force": [0.0, 0.0, 1.0],
                       key: draw(st.sampled_from(["nope", "world", "link0", "ball", "TCP", " tcp"]))}]
    elif kind == "missing":
        sc["push"] = [{"start": 0.0, "force": [0.0, 0.0, 1.0]}]
    elif kind == "q0":
        i = draw(st.integers(0, 6))
        q = list(default_spec().home)
        q[i] = draw(st.one_of(_floats(Q_MAX[i] + 1e-6, 4.0), _floats(-4.0, Q_MIN[i] - 1e-6)))
        sc["robot"] = {"q0": q}
    text = _render(sc)
    if kind == "nest":
        depth = draw(st.integers(51, 3000))
        text += "deep = " + "[" * depth + "]" * depth + "\n"
    elif kind == "syntax":
        chars = list(text) or [" "]
        for _ in range(draw(st.integers(1, 3))):
            chars.insert(draw(st.integers(0, len(chars))), draw(st.sampled_from(list("[]{}=\"'#\n,.x"))))
        text = "".join(chars)
        text += "\n[robot]\n" if "[robot]" in text else ""  # a duplicated table is an error too
    return text


def _render(sc: dict) -> str:
    out = [f"seed = {_toml(sc['seed'])}"] if "seed" in sc else []
    for name, table in sc.items():
        if name == "seed":
            continue
        if isinstance(table, list):
            for item in table:
                out.append(f"[[{name}]]")
                out += [f"{k} = {_toml(v)}" for k, v in item.items()]
        else:
            out.append(f"[{name}]")
            out += [f"{k} = {_toml(v)}" for k, v in table.items()]
    return "\n".join(out) + "\n"


def _outcome(text: str, source: str = "fuzz.toml"):
    """The scenario, or the ScenarioError; any other exception fails the test."""
    try:
        sc = parse_scenario(text, source)
        check_against_limits(sc, np.array(Q_MIN), np.array(Q_MAX))
        return sc
    except ScenarioError as exc:
        msg = str(exc)
        assert msg.startswith(f"{source}: ") and "\n" not in msg.strip(), msg
        return exc


@settings(derandomize=not SLOW, database=None, max_examples=SCENARIO_CASES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(valid_scenario())
def test_every_valid_generated_scenario_is_accepted_as_written(sc):
    out = _outcome(_render(sc))
    assert isinstance(out, Scenario), out
    if "q0" in sc.get("robot", {}):
        assert out.q0 == tuple(sc["robot"]["q0"])
    assert len(out.pushes) == len(sc.get("push", []))
    assert all(math.isfinite(x) for p in out.pushes for x in (*p.force, *p.torque, p.start, p.duration))


@settings(derandomize=not SLOW, database=None, max_examples=SCENARIO_CASES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(invalid_scenario())
def test_every_invalid_generated_scenario_is_refused_with_a_located_one_line_message(text):
    assert isinstance(_outcome(text), ScenarioError)


@settings(derandomize=not SLOW, database=None, max_examples=SCENARIO_CASES, deadline=None)
@given(st.binary(max_size=300))
def test_arbitrary_bytes_as_a_scenario_file_raise_only_scenario_errors(data):
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "fuzz.toml"
        path.write_bytes(data)
        try:
            load_scenario(path)
        except ScenarioError as exc:
            assert str(exc).startswith(f"{path}: ")


@settings(derandomize=not SLOW, database=None, max_examples=100 if not SLOW else 500, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(invalid_scenario())
def test_rlang_check_exits_2_naming_the_file_for_every_invalid_scenario(text):
    import contextlib
    import io

    from reactive_lang.cli.main import main

    with tempfile.TemporaryDirectory() as d:
        path, prog = Path(d) / "fuzz.toml", Path(d) / "p.rl"
        path.write_text(text)
        prog.write_text("Wait 10ms;\n")
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            rc = main(["check", str(prog), "--scenario", str(path)])
        assert rc == 2
        assert err.getvalue().startswith(f"rlang check: error: {path}: ") and "Traceback" not in err.getvalue()


@pytest.mark.slow
@settings(derandomize=not SLOW, database=None, max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(valid_scenario(max_push_n=40.0))
def test_runs_in_generated_scenarios_have_summaries_that_agree_with_their_logs(sc):
    """A short run in a generated world: the summary's figures are those of its own log, and a
    run that says "completed" kept the joint limits (pushes up to 40 N here: stronger ones still
    overshoot and say "completed", which needs issue 16's violation outcomes)."""
    from conftest import run_source

    from reactive_lang.robot.model import RobotModel

    scenario = parse_scenario(_render(sc), "fuzz.toml")
    session, result, summary = run_source("MoveTo pose(0.40, 0.05, 0.35); Wait 0.5s;", scenario, camera=False)
    a = session.log.arrays()
    lim = RobotModel().limits
    q = a["q"]
    # the joints at the rows and at the physics steps between them
    lo, hi = np.fmin(q, a["q_steps_min"]), np.fmax(q, a["q_steps_max"])
    speed = np.fmax(np.abs(a["qd"]), a["qd_steps_absmax"])
    assert summary["cycles"] == len(a["t"])
    over = float(max(np.max(lim.q_min - lo), np.max(hi - lim.q_max), 0.0)) if len(q) else 0.0
    assert summary["max_joint_limit_violation"] == pytest.approx(over, abs=1e-12)
    if len(q):
        assert summary["max_joint_velocity_ratio"] == pytest.approx(float(np.max(speed / lim.qd_max)))
    assert [s["status"] for s in summary["statements"]] == [r.status for r in result.statements]
    if summary["status"] == "completed":
        assert all(s["status"] == "completed" for s in summary["statements"])
        assert over == 0.0


@pytest.mark.slow
@settings(derandomize=not SLOW, database=None, max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(valid_scenario().map(lambda sc: (True, _render(sc))),
                 invalid_scenario().map(lambda text: (False, text))))
def test_many_generated_scenarios_load_or_fail_cleanly(case):
    """The bigger scenario run (``-m slow``): each generated scenario, valid or invalid, gets the
    outcome its generator says: a valid one loads as a Scenario, an invalid one is refused with a
    one-line ScenarioError naming the file."""
    valid, text = case
    out = _outcome(text)
    assert isinstance(out, Scenario if valid else ScenarioError), (valid, out, text)
