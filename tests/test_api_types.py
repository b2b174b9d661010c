"""The Python API refuses arguments of the wrong type with a TypeError that names them (issue 23
item 18: ``camera="no"`` turned the camera on; ``rl.parse_scenario(bytes)`` raised internal errors)."""

import pytest

import reactive_lang as rl


@pytest.fixture(scope="module")
def prog():
    return rl.compile("Wait 10ms;")


@pytest.mark.parametrize("kwargs, words", [
    ({"camera": "no"}, "camera must be a bool, not str ('no')"),
    ({"camera": 0}, "camera must be a bool, not int (0)"),
    ({"nominal": "yes"}, "nominal must be a bool, not str ('yes')"),
    ({"solver": 1}, "solver must be a str, not int (1)"),
    ({"log_path": 3}, "log_path must be a path or None, not int (3)"),
])
def test_run_refuses_arguments_of_the_wrong_type(prog, kwargs, words):
    with pytest.raises(TypeError) as err:
        rl.run(prog, **kwargs)
    assert str(err.value) == words


def test_compile_executor_and_sweep_refuse_arguments_of_the_wrong_type(prog, tmp_path):
    with pytest.raises(TypeError, match="file must be the name diagnostics give"):
        rl.compile("Wait 1s;", file=None)
    with pytest.raises(TypeError, match=r"dt must be a number \[s\], not bool"):
        rl.Executor(prog, dt=True)
    with pytest.raises(TypeError, match="axis_mode must be a str, not NoneType"):
        rl.Executor(prog, axis_mode=None)
    with pytest.raises(TypeError, match="nominal must be a bool, not str"):
        rl.sweep(prog, None, 1, nominal="false")
    with pytest.raises(TypeError, match="keep_logs must be a bool, not int"):
        rl.sweep(prog, None, 1, keep_logs=1, out=tmp_path)
    with pytest.raises(TypeError, match="progress must be a function"):
        rl.sweep(prog, None, 1, progress="print")
    assert not any(tmp_path.iterdir())  # refused before anything was written


@pytest.mark.parametrize("text", [b"seed = 1", None, 3])
def test_parse_scenario_takes_text_only(text):
    with pytest.raises(TypeError, match="parse_scenario\\(\\) takes the scenario's TOML text \\(str\\)"):
        rl.parse_scenario(text)
    with pytest.raises(TypeError, match="source must be the name its errors give"):
        rl.parse_scenario("seed = 1", source=None)


def test_robot_name_and_profile_together_is_said_once():
    """Issue 23 item 18: "[robot] [robot] takes 'name' or 'profile'" repeated itself."""
    with pytest.raises(rl.ScenarioError) as err:
        rl.parse_scenario('[robot]\nname = "panda"\nprofile = "arm.toml"\n', "s.toml")
    assert str(err.value) == "s.toml: line 3: [robot] takes 'name' or 'profile', not both"
