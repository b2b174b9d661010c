"""The Python API: compile programs, run them on the simulated arm, and run campaigns.

```python
import reactive_lang as rl

prog = rl.compile("MoveTo pose(0.45, 0.10, 0.35);")
res = rl.run(prog, camera=False)
res.status, res.reason          # as in the summary
res.log["tcp_pos"]              # (K, 3) [m], one row per 4 ms control cycle
```

`rlang run` and `rlang sweep` are clients of `run` and `sweep`: the same summary keys, the same log
keys, the same trials.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Union

import numpy as np

from reactive_lang.errors import RobotError
from reactive_lang.sim.scenario import Scenario

if TYPE_CHECKING:
    from reactive_lang.embedding import CameraFeatures, Executor, ExecutorCommand
    from reactive_lang.lang.compiler import CompiledStatement, StartState
    from reactive_lang.lang.errors import Diagnostic
    from reactive_lang.robot.friction import FrictionModel
    from reactive_lang.robot.spec import RobotSpec
    from reactive_lang.runtime.session import Session
    from reactive_lang.runtime.session import RunResult as _SessionResult

__all__ = ["ARM_MJCF", "Program", "RunResult", "Executor", "CameraFeatures", "ExecutorCommand", "compile", "compile_file", "run",
           "sweep", "sweep_totals", "load_scenario", "parse_scenario", "robots", "DEFAULT_ROBOT", "SWEEP_CSV_KEYS"]

DEFAULT_ROBOT = "rlang-arm"
"""The name of the project's own 7-DOF arm, the robot used when neither ``robot=`` nor the
scenario names one."""

ARM_MJCF = Path(__file__).resolve().parent / "sim" / "assets" / "arm.xml"
"""The default arm's MJCF (the robot alone: joints ``joint1``..``joint7``, torque motors, sites
``tcp`` and ``elbow``, camera ``eye``), for your own simulation of it (see `Executor`)."""

ScenarioLike = Union[None, str, os.PathLike, Scenario]
"""A scenario argument: None (the built-in default world), a TOML file's path, or a `Scenario`."""

SWEEP_CSV_KEYS = ("seed", "status", "reason", "wall_tcp_m", "wall_elbow_m", "image_px", "joint_position_ratio",
                  "joint_velocity_ratio", "torque_ratio", "feature_error_px", "within_bounds", "occluded_s",
                  "grasp_failed", "drops", "obstacle_gap_m")
"""The columns of ``sweep.csv`` (``rlang sweep --out DIR`` and ``sweep(..., out=DIR)``), in order."""


#: The embedding's names (``embedding.py``), imported on first use: compiling loads no controller.
_EMBEDDING = ("CameraFeatures", "Executor", "ExecutorCommand")


def __getattr__(name: str):
    """``Executor``, ``CameraFeatures`` and ``ExecutorCommand``, from ``embedding.py`` on first use."""
    if name not in _EMBEDDING:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from reactive_lang import embedding

    value = getattr(embedding, name)
    globals()[name] = value
    return value


# --------------------------------------------------------------------------- robots
_NUMBER = (int, float, np.integer, np.floating)
_PATH = (str, os.PathLike)


def _check_type(name: str, value: Any, kinds: tuple[type, ...], what: str, optional: bool = False) -> None:
    """Refuse an argument of the wrong type, before it means something else (``camera="no"`` is
    truthy).  A bool is a bool only: not a number, not a path.

    Args:
        name: the argument's name, for the message.
        value: its value.
        kinds: the types allowed.
        what: them in words (``a bool``).
        optional: None is allowed too.

    Raises:
        TypeError: ``value`` is none of ``kinds``.
    """
    if optional and value is None:
        return
    if not isinstance(value, kinds) or (isinstance(value, bool) and bool not in kinds):
        shown = repr(value) if len(repr(value)) <= 40 else repr(value)[:39] + "…"
        raise TypeError(f"{name} must be {what}{' or None' if optional else ''}, not {type(value).__name__} "
                        f"({shown})")


def robots() -> list[str]:
    """The built-in robots' names (``robot=`` of `compile`, ``--robot`` of the CLI): the project's
    own arm (`DEFAULT_ROBOT`) first, then ``panda``, ``ur5``, ``xarm7`` ...  A robot profile's
    path (TOML, docs/robots.md) is accepted wherever a name is."""
    from reactive_lang.robot.profile import builtin_names

    return list(builtin_names())


def _robot(robot: Any) -> "RobotSpec":
    """The robot description for a name, a profile path or None (the default arm); raises RobotError."""
    from reactive_lang.robot.profile import load_robot

    if robot is not None and not isinstance(robot, (str, os.PathLike)):
        raise TypeError(f"robot must be a name or a profile path, not {type(robot).__name__}")
    return load_robot(None if robot is None else os.fspath(robot))


# --------------------------------------------------------------------------- scenarios
def load_scenario(path: str | os.PathLike[str] | None = None) -> Scenario:
    """Load and validate a scenario TOML file (DESIGN.md's scenario keys).

    Args:
        path: the file; None gives the built-in default world.

    Returns:
        The validated, immutable scenario (SI units); ``scenario.with_(seed=3)`` copies it with
        fields replaced.

    Raises:
        ScenarioError: the file is unreadable or invalid (the message names file, key and what is
            allowed).
    """
    from reactive_lang.sim.scenario import load_scenario as _load

    return _load(path)


def parse_scenario(text: str, source: str = "<string>") -> Scenario:
    """Parse and validate scenario TOML text.

    Args:
        text: the TOML document.
        source: the name its errors give.

    Raises:
        ScenarioError: the text is not valid TOML or not a valid scenario.
    """
    from reactive_lang.sim.scenario import parse_scenario as _parse

    return _parse(text, source)


def _scenario(scenario: ScenarioLike, seed: int | None = None) -> Scenario:
    if scenario is None or isinstance(scenario, (str, os.PathLike)):
        sc = load_scenario(scenario)
    elif isinstance(scenario, Scenario):
        sc = scenario
    else:
        raise TypeError(f"scenario must be None, a path or a Scenario, not {type(scenario).__name__}")
    if seed is not None:
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, not {seed!r}")
        sc = sc.with_(seed=int(seed))
    return sc


# --------------------------------------------------------------------------- programs
@dataclass(frozen=True)
class Program:
    """A compiled program: every statement checked, ready to run.

    Made by `compile` or `compile_file`; `run` compiles it again against the start pose of the
    scenario it runs in (the checks before motion depend on it), so one program runs in any world.

    Attributes:
        source: the program's text.
        file: the name its diagnostics and the summary give.
        robot: the name of the robot it was compiled for (`DEFAULT_ROBOT` for the default arm).
        statements: the compiled statements in source order (their fields are internal and may
            change; ``kind`` and ``span.line`` are stable).
        warnings: what the compiler warns about (a ``let`` defined twice or named like a
            statement, a modifier given twice, statements after ``Stop``): each has ``line``,
            ``col``, ``message``, ``hint`` and ``span`` as a `Diagnostic` has, unpacks as one, and
            its ``severity`` is ``"warning"``.
    """

    source: str
    file: str
    robot: str
    statements: tuple["CompiledStatement", ...] = field(repr=False)
    warnings: tuple["Diagnostic", ...] = field(default=(), repr=False)
    spec: "RobotSpec | None" = field(default=None, repr=False, compare=False)
    chosen: bool = field(default=False, repr=False)  # the robot was named (compile's robot=), not defaulted

    def __len__(self) -> int:
        return len(self.statements)


#: `compile`'s default ``table_z``: the simulator's table surface, at z = 0 m in the world
#: (``sim.scenario.table_height``; tests/test_api.py checks the two agree).
SCENE_TABLE_Z = 0.0


def _start_state(scenario: Scenario, spec: "RobotSpec", table_z: float | None = SCENE_TABLE_Z) -> "StartState":
    """The frames the compiler checks before motion, at the scenario's start posture, and the
    table's height [m] (None: no table)."""
    from reactive_lang.lang.compiler import StartState
    from reactive_lang.sim.scenario import check_against_limits

    check_against_limits(scenario, spec.limits.q_min, spec.limits.q_max, spec.joint_names)
    q0 = scenario.start_posture(spec.home)
    table = None if table_z is None else float(table_z)
    home = spec.cached("home_frames")  # the default arm's, from the disk cache: no model to build
    if home is not None and np.array_equal(q0, spec.home):
        return StartState({name: pos.copy() for name, pos in home.items()}, table)
    from reactive_lang.robot.model import RobotModel  # pinocchio: only where the cache has no answer

    snap = RobotModel.kinematics_of(spec).snapshot(q0, np.zeros(len(q0)), spec.arm_frames)
    return StartState(spec.frame_positions(snap), table)


def compile(source: str, file: str = "<string>", robot: str | os.PathLike[str] | None = None, *,
            scenario: ScenarioLike = None, table_z: float | None = SCENE_TABLE_Z) -> Program:
    """Parse and compile a program; report every error at once.

    Args:
        source: the program's text (rlang, see docs/language.md).
        file: the name diagnostics give (``file:line:col``).
        robot: a built-in robot's name (`robots`) or a robot profile's path; None: the scenario's
            robot if it names one, else the project's own arm (`DEFAULT_ROBOT`).
        scenario: the world whose start posture the checks before motion use (e.g. a wall the
            arm already violates at the start); None: the built-in default world.
        table_z: the height [m] of the surface the robot stands on, in its base's world frame:
            a constant MoveTo target, or a MoveJ/Home goal posture with a joint or the TCP,
            below it is refused (unless the move is a guarded search, ``\\until``).  Default:
            the simulator's table, z = 0 (`SCENE_TABLE_Z`); give your own cell's for an
            `Executor` on real hardware, or None where there is no such surface.

    Returns:
        The compiled `Program`.

    Raises:
        ProgramError: with ``.diagnostics``, every syntax and semantic error as
            ``(line, col, message, hint)``; ``str(err)`` renders them as ``rlang check`` does.
        ScenarioError: ``scenario`` is a path to an invalid scenario.
        RobotError: an unknown robot.
    """
    from reactive_lang.lang.compiler import compile_source

    if not isinstance(source, str):
        raise TypeError(f"source must be the program's text (str), not {type(source).__name__}")
    _check_type("file", file, (str,), "the name diagnostics give (a str)")
    _check_type("table_z", table_z, _NUMBER, "a number [m]", optional=True)
    if table_z is not None and not math.isfinite(table_z):
        raise ValueError(f"table_z must be finite, got {table_z!r}")
    sc = _scenario(scenario)
    spec = _robot(robot if robot is not None else sc.robot)
    compiled = compile_source(source, file, _start_state(sc, spec, table_z), objects=sc.object_names, robot=spec)
    return Program(source, file, spec.name, compiled.statements, compiled.warnings, spec, robot is not None)


def compile_file(path: str | os.PathLike[str], robot: str | os.PathLike[str] | None = None, *,
                 scenario: ScenarioLike = None, table_z: float | None = SCENE_TABLE_Z) -> Program:
    """`compile` the program in a file; its path is the ``file`` the diagnostics give.

    Raises:
        ProgramError: the file is unreadable (located at ``path:1:1``, or at its first byte that is
            not UTF-8), or the program's errors.
    """
    from reactive_lang.lang.parser import read_source

    p = Path(path)
    source = read_source(p)  # a ProgramError located at the unreadable file or its first non-UTF-8 byte
    return compile(source, str(p), robot, scenario=scenario, table_z=table_z)


# --------------------------------------------------------------------------- runs
@dataclass(frozen=True)
class RunResult:
    """The outcome of `run`: what ``rlang run --summary`` and ``--log`` would have written.

    Attributes:
        status: ``"completed"`` when every statement completed and nothing declared was
            violated; otherwise the failure status (as the summary's ``status``).
        reason: why it failed (``"line 3: MoveTo: target not reachable under the constraints: ..."``),
            ``""`` when completed.
        summary: the summary dict, equal to the JSON that ``rlang run --summary`` writes (same
            keys; NaN and infinity as None): ``sim_time_s``, ``cycles``, ``statements``,
            ``events``, the worst margins, timing statistics.
        log: the per-cycle log, the arrays ``rlang run --log`` writes: ``t`` (K,) [s], ``q``, ``qd``
            (K, 7) [rad, rad/s], ``tau`` (K, 7) [N·m], ``tcp_pos``, ``elbow_pos``, ``tcp_ref``
            (K, 3) [m, world], ``features`` (K, 2) [px], ``status`` (K,), ``statement`` (K,),
            ``image_size`` (2,) [px] and the rest of DESIGN.md's log keys.
    """

    status: str
    reason: str
    summary: dict[str, Any] = field(repr=False)
    log: dict[str, np.ndarray] = field(repr=False)

    @property
    def completed(self) -> bool:
        """True when the program completed."""
        return self.status == "completed"

    @property
    def statements(self) -> list[dict[str, Any]]:
        """One entry per executed statement: ``kind``, ``line``, ``text``, ``status``, ``reason``,
        ``duration_s`` [s]."""
        return self.summary["statements"]

    @property
    def events(self) -> list[dict[str, Any]]:
        """The run's events: ``{"t": [s], "kind": str, "detail": str}`` each."""
        return self.summary["events"]

    def save(self, log: str | os.PathLike[str] | None = None,
             summary: str | os.PathLike[str] | None = None) -> None:
        """Write the log (``.npz``) and/or the summary (``.json``) as ``rlang run`` does (atomically,
        the summary first).  Raises `OutputWriteError` naming each file not written."""
        from reactive_lang.runtime.log import write_json, write_npz, write_outputs

        write_outputs([(summary, lambda path: write_json(path, self.summary)),
                       (log, lambda path: write_npz(path, self.log))])


def _options(camera: bool, nominal: bool, solver: str, variant: str,
             friction: "FrictionModel | str | os.PathLike[str] | None", force: str):
    from reactive_lang.control.solvers import SOLVERS
    from reactive_lang.robot.friction import FrictionModel
    from reactive_lang.runtime.session import RunOptions

    _check_type("camera", camera, (bool,), "a bool")
    _check_type("nominal", nominal, (bool,), "a bool")
    for name, value in (("solver", solver), ("variant", variant), ("force", force)):
        _check_type(name, value, (str,), "a str")
    if solver not in SOLVERS:
        raise ValueError(f"unknown solver {solver!r}; available: {', '.join(SOLVERS)}")
    if variant not in ("tightened", "paper"):
        raise ValueError(f"unknown variant {variant!r}; available: tightened, paper")
    if force not in ("observer", "ideal"):
        raise ValueError(f"unknown force estimate {force!r}; available: observer, ideal")
    if friction is not None and not isinstance(friction, FrictionModel):
        try:
            friction = FrictionModel.from_toml(friction)
        except ValueError as exc:
            raise RobotError(str(exc)) from None
    return RunOptions(nominal=nominal, camera=camera, solver=solver, variant=variant,
                      friction=friction, force=force)


def prepare_run(prog: Program, scenario: ScenarioLike = None, camera: bool = True, nominal: bool = False,
                seed: int | None = None, *, solver: str = "daqp", variant: str = "tightened",
                friction: Any = None, force: str = "observer") -> tuple["Session", Any]:
    """The session `run` executes ``prog`` in, and ``prog`` compiled against its start pose.

    For front ends that drive the session themselves (the CLI's progress bar, video and viewer):
    `run` is ``prepare_run``, ``session.run_program`` and `finish_run`.  Not in ``__all__``: it
    may change with the front ends.  Raises what `run` raises.
    """
    from reactive_lang.runtime.session import Session

    if not isinstance(prog, Program):
        raise TypeError(f"run() takes a Program from rl.compile(), not {type(prog).__name__}")
    options = _options(camera, nominal, solver, variant, friction, force)
    if prog.chosen:  # a robot named at compile time wins over the scenario's
        options = replace(options, robot=prog.spec)
    session = Session(_scenario(scenario, seed), options)
    try:
        compiled = session.load(prog.source, prog.file)
    except BaseException:
        session.close()
        raise
    return session, compiled


def finish_run(session: "Session", result: "_SessionResult", log_path: str | os.PathLike[str] | None = None,
               summary_path: str | os.PathLike[str] | None = None) -> RunResult:
    """The `RunResult` of a finished session run (files written if asked); closes the session.

    Raises:
        OutputWriteError: a file that could not be written (one line each, naming it and the
            cause; the others are written, the previous files kept); its ``result`` is the run's.
    """
    import json

    from reactive_lang.runtime.log import OutputWriteError, json_text

    failed = None
    try:
        try:
            summary = session.write(result, log_path, summary_path)
        except OutputWriteError as exc:
            failed, summary = exc, session.summary(result)  # the same summary (the log is complete)
        # the summary as the file has it (one JSON writer: NaN/inf -> null, numpy -> Python)
        summary = json.loads(json_text(summary))
        log = session.arrays()
    finally:
        session.close()
    run_result = RunResult(summary["status"], summary["reason"], summary, log)
    if failed is not None:
        failed.result = run_result
        raise failed
    return run_result


def run(prog: Program, scenario: ScenarioLike = None, camera: bool = True, nominal: bool = False,
        seed: int | None = None, *, solver: str = "daqp", variant: str = "tightened",
        friction: "FrictionModel | str | os.PathLike[str] | None" = None, force: str = "observer",
        log_path: str | os.PathLike[str] | None = None,
        summary_path: str | os.PathLike[str] | None = None) -> RunResult:
    """Run a program on the simulated arm (MuJoCo), as ``rlang run`` does.

    A run that fails (a move blocked by a wall, a timeout, lost visibility, a simulation error)
    does not raise: it is ``result.status`` and ``result.reason``.

    Args:
        prog: from `compile` or `compile_file`.
        scenario: the world: None (built-in default), a scenario TOML file's path, or a `Scenario`
            (`load_scenario`, `parse_scenario`).  TOML text is not accepted here: parse it with
            `parse_scenario`.
        camera: render and process the eye-in-hand camera; False runs faster, without vision
            (a ``\\visibility`` statement or an ``object`` target then fails the run).
        nominal: every uncertainty bound zero (``--nominal``, the paper's experiment 1).
        seed: overrides the scenario's seed (noise, perturbations).
        solver: QP backend (``--solver``): ``"daqp"`` or ``"clarabel"``.
        variant: robust invariant set (``--variant``): ``"tightened"`` or ``"paper"``.
        friction: the controller's friction model (``--friction``): a `FrictionModel` or the path
            of a TOML from ``rlang identify``; None for the default.
        force: force estimate (``--force``): ``"observer"`` (sensorless) or ``"ideal"``.
        log_path: also write the log there (``.npz``, as ``--log``).
        summary_path: also write the summary there (``.json``, as ``--summary``).

    Returns:
        The `RunResult`: ``status``, ``reason``, ``summary`` and ``log``.

    Raises:
        ProgramError: the program cannot run in this scenario (checked before motion, e.g. the
            start pose already violates a declared wall).
        ScenarioError: the scenario is unreadable or invalid.
        RobotError: an unknown robot or an invalid friction model.
        ValueError: an unknown solver, variant or force estimate, or a negative seed.
        TypeError: an argument of the wrong type (a flag is a bool: ``camera="no"`` is refused).
    """
    _check_type("log_path", log_path, _PATH, "a path", optional=True)
    _check_type("summary_path", summary_path, _PATH, "a path", optional=True)
    session, compiled = prepare_run(prog, scenario, camera, nominal, seed, solver=solver, variant=variant,
                                 friction=friction, force=force)
    try:
        result = session.run_program(compiled)
    except BaseException:
        session.close()
        raise
    return finish_run(session, result, log_path, summary_path)


# --------------------------------------------------------------------------- campaigns
def sweep(program: Program, scenario: ScenarioLike, trials: int, seed: int = 0, jobs: int = 1,
          nominal: bool = False, *, out: str | os.PathLike[str] | None = None, keep_logs: bool = False,
          progress: Callable[[dict[str, Any]], None] | None = None, executor: str = "local",
          scheduler: str | None = None) -> list[dict[str, Any]]:
    """A Monte Carlo robustness campaign, as ``rlang sweep`` runs it.

    Trial ``i`` runs the program (with the camera) in the scenario perturbed by seed ``seed + i``
    (push magnitude, direction, start and duration; pixel noise and latency; plant friction; the
    ball's and every object's position, ``runtime/jitter.py``) and reduces its log to the worst margin of every constraint.  Each trial
    depends on its seed alone: any ``jobs`` or executor gives the same rows.

    Args:
        program: from `compile`.
        scenario: the base world (None, a path or a `Scenario`), which each trial perturbs.
        trials: how many trials (>= 1).
        seed: the first trial's seed.
        jobs: parallel worker processes (1: in this process).
        nominal: every uncertainty bound zero.
        out: also write ``out/sweep.json`` (``{"trials": [...], "totals": {...}}``) and
            ``out/sweep.csv`` (columns `SWEEP_CSV_KEYS`), as ``rlang sweep --out`` does.
        keep_logs: with ``out``, also each trial's log as ``out/trial-<seed>.npz``.
        progress: called with each trial's row as it finishes (in completion order).  An
            exception it raises ends the campaign like Ctrl-C does.
        executor: ``"local"`` processes or ``"dask"`` (a dask.distributed cluster at ``scheduler``).
        scheduler: the dask scheduler's address, e.g. ``"tcp://10.0.0.5:8786"``.

    Returns:
        The trials, sorted by seed, one dict each: ``seed``, ``status``, ``reason`` and the worst
        margins (``wall_tcp_m``, ``wall_elbow_m`` [m], ``image_px`` [px], ``joint_position_ratio``,
        ``joint_velocity_ratio``, ``torque_ratio``, and with ``\\visibility`` ``feature_error_px``,
        ``within_bounds``, ``occluded_s``); a trial that crashed has status ``"crashed"`` and its
        error as ``reason``.  `sweep_totals` counts them.

    Raises:
        ProgramError: the program cannot run in the scenario.
        ScenarioError: the scenario is unreadable or invalid.
        ValueError: ``trials`` or ``jobs`` below 1, more than ``MAX_TRIALS`` trials, more local
            ``jobs`` than the machine's CPUs (`runtime.sweep.campaign_problem`), or an unknown
            executor.
        TypeError: an argument of the wrong type (a flag is a bool: ``camera="no"`` is refused).

    An interrupted campaign (Ctrl-C, SIGTERM, any exception) stops its workers at once and, with
    ``out``, still writes the trials that finished, with ``"partial": true`` in the totals.
    Worker processes never import the calling script again, so a script needs no
    ``if __name__ == "__main__":`` guard.
    """
    from reactive_lang.runtime.sweep import EXECUTORS, campaign_problem, run_sweep, totals

    if not isinstance(program, Program):
        raise TypeError(f"sweep() takes a Program from rl.compile(), not {type(program).__name__}")
    _check_type("seed", seed, (int, np.integer), "an int")
    _check_type("nominal", nominal, (bool,), "a bool")
    _check_type("keep_logs", keep_logs, (bool,), "a bool")
    _check_type("out", out, _PATH, "a path", optional=True)
    _check_type("executor", executor, (str,), "a str")
    _check_type("scheduler", scheduler, (str,), "a str", optional=True)
    if progress is not None and not callable(progress):
        raise TypeError(f"progress must be a function of one trial's row, or None, not {type(progress).__name__}")
    for name, value in (("trials", trials), ("jobs", jobs)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"{name} must be an integer >= 1, not {value!r}")
    if executor not in EXECUTORS:
        raise ValueError(f"unknown executor {executor!r}; available: {', '.join(EXECUTORS)}")
    if executor == "dask" and not scheduler:
        raise ValueError("the dask executor needs scheduler= (e.g. 'tcp://10.0.0.5:8786')")
    problem = campaign_problem(int(trials), int(jobs), executor)
    if problem:
        raise ValueError(problem)
    base = _scenario(scenario)
    robot = _robot_ref(program)
    compile(program.source, program.file, robot, scenario=base)  # errors before any trial
    out_dir = Path(out) if out is not None else None
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
    finished: list[dict[str, Any]] = []

    def collect(row: dict[str, Any]) -> None:
        finished.append(row)
        if progress:
            progress(row)

    try:
        result = run_sweep(program.source, program.file, base, int(trials), int(seed), int(jobs), bool(nominal),
                           out_dir, keep_logs and out_dir is not None, collect, executor, scheduler, robot)
    except BaseException:  # Ctrl-C, SIGTERM: the finished trials are kept, marked partial
        if out_dir is not None:
            rows = sorted(finished, key=lambda r: r["seed"])
            _write_sweep(out_dir, {"trials": rows, "totals": totals(rows, partial=True)})
        raise
    if out_dir is not None:
        _write_sweep(out_dir, result)
    return result["trials"]


def _robot_ref(program: Program) -> str | None:
    """What loads ``program``'s robot again in another process: None when the robot was not named
    at compile time (the scenario's, else the default arm), else its profile's path or its name."""
    if not program.chosen:
        return None
    from reactive_lang.robot.profile import PROFILES

    path = program.spec.profile_path if program.spec is not None else None
    if path is None or Path(path).resolve().parent == Path(PROFILES).resolve():
        return program.robot  # the default arm or a built-in: by name
    return str(Path(path).resolve())


def sweep_totals(trials: list[dict[str, Any]]) -> dict[str, Any]:
    """The campaign's counts, as ``sweep.json``'s ``totals``: ``trials``, ``completed``,
    ``crashed``, ``success_rate``, ``visibility_lost``, ``within_bounds``, and ``violations``
    per constraint family (``wall_tcp``, ``wall_elbow``, ``image``, ``joint_position``,
    ``joint_velocity``, ``torque``)."""
    from reactive_lang.runtime.sweep import totals

    return totals(trials)


def _write_sweep(out_dir: Path, result: dict[str, Any]) -> None:
    """``sweep.json`` and ``sweep.csv`` in ``out_dir`` (each atomically, the JSON first).

    Raises:
        OutputWriteError: a file that could not be written (one line each).
    """
    import csv
    import io

    from reactive_lang.runtime.log import write_json, write_outputs, write_text

    table = io.StringIO(newline="")
    w = csv.DictWriter(table, fieldnames=list(SWEEP_CSV_KEYS), extrasaction="ignore")
    w.writeheader()
    w.writerows(result["trials"])
    write_outputs([(out_dir / "sweep.json", lambda path: write_json(path, result)),
                   (out_dir / "sweep.csv", lambda path: write_text(path, table.getvalue()))])
