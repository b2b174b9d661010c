"""The ``rlang`` command line.  Exit codes: 0 completed, 1 run failed (or an output could not be
written), 2 usage/parse/semantic error, 129 / 130 / 143 ended by SIGHUP (a closed terminal) /
Ctrl-C (SIGINT) / SIGTERM (see ``SignalGuard`` and docs/contracts.md), 141 stdout closed by its
reader (``rlang ast … | head``).

All commands are thin front ends: ``run`` and ``sweep`` over the Python API (``rl.run``'s
``api.prepare_run``/``api.finish_run``, ``rl.sweep``), the others over ``runtime.session.Session``.
``--robot NAME|PROFILE.toml`` (run, check, repl, bench, sweep, identify) wins over a scenario's
``[robot]``; a robot that cannot be loaded is exit 2 with one located line.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
from pathlib import Path

from reactive_lang import __version__
from reactive_lang.cli.early import EXIT_CODES

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2
#: Exit codes of a command ended by a signal (the shell's 128 + signal number): a closed terminal
#: (SIGHUP), Ctrl-C (SIGINT) and SIGTERM, during start-up or after an interrupted run has written
#: its log and summary.  SIGHUP ends a run as SIGTERM does (brake, write), with its own code.
EXIT_SIGHUP, EXIT_SIGINT, EXIT_SIGTERM = (EXIT_CODES[s] for s in (signal.SIGHUP, signal.SIGINT, signal.SIGTERM))
#: stdout's reader went away (``| head``): as a program killed by SIGPIPE.
EXIT_PIPE = 141
#: The commands that run the controller (and so its numba kernels).
_CONTROLLER_COMMANDS = ("run", "sweep", "bench", "repl", "identify")
_WORDS = {signal.SIGHUP: "hung up (SIGHUP)", signal.SIGINT: "interrupted (Ctrl-C)",
          signal.SIGTERM: "terminated (SIGTERM)"}


class _Terminated(BaseException):
    """SIGTERM or SIGHUP outside a run's motion, or any signal during a sweep: unwinds the command
    (``finally`` blocks run), exit 143, 129 or 130.  Not a KeyboardInterrupt, so that nothing that
    handles Ctrl-C (the REPL, a session's run) swallows it.

    Attributes:
        signum: the signal.
    """

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


class SignalGuard:
    """SIGINT/SIGTERM/SIGHUP handling of one command, from its first line to the last written byte.

    ``main`` installs one guard before anything else (argument parsing, the heavy imports); the
    commands switch its phase:

    - start-up (``on_signal`` None, not deferring): a signal raises ``KeyboardInterrupt``
      (``_Terminated`` for SIGTERM and SIGHUP), which ``main`` turns into exit 130/143/129 without
      a traceback.  Each signal is also recorded, so that one a library swallowed is not lost:
      `raise_received` at the start of motion, and ``main`` when the command returns, act on it;
    - motion (``on_signal`` set, e.g. ``session.interrupt``): the first signal asks the run to
      brake to rest and end; further ones are recorded and change nothing;
    - writing (``defer()``): every signal is only recorded, so that a second Ctrl-C cannot cut
      the log or the summary short.

    The handlers stay installed until the guard is left (when ``main`` returns).
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)

    def __init__(self) -> None:
        self.received: list[int] = []
        self.on_signal = None
        self.deferring = False
        self._old: dict = {}

    def __enter__(self) -> "SignalGuard":
        import threading

        if threading.current_thread() is threading.main_thread():
            self._old = {s: signal.signal(s, self._handle) for s in self.SIGNALS}
        return self

    def __exit__(self, *exc) -> None:
        for s, h in self._old.items():
            signal.signal(s, h)
        self._old = {}

    def _handle(self, signum, frame) -> None:
        first = not self.received
        self.received.append(signum)
        if self.deferring:
            return
        if self.on_signal is not None:
            if first:
                self.on_signal()
            return
        self.raise_received()

    def raise_received(self) -> None:
        """Raise for the first signal received, if any (``KeyboardInterrupt`` or ``_Terminated``)."""
        if self.received:
            signum = self.received[0]
            raise KeyboardInterrupt() if signum == signal.SIGINT else _Terminated(signum)

    def unwind(self) -> None:
        """Raise ``_Terminated`` for the first signal received, whichever it is: unlike a
        KeyboardInterrupt, no layer below (a session turning Ctrl-C into an interrupted run)
        takes it for an outcome, so the command itself ends (``rlang sweep``)."""
        if self.received:
            raise _Terminated(self.received[0])

    def defer(self) -> None:
        """From now on, signals are recorded only."""
        self.deferring = True

    def wait_phase(self) -> None:
        """A phase that Ctrl-C ends, not the command (the page kept up after a run): a signal
        raises again, and what it raised for is forgotten once the caller has caught it."""
        self.on_signal, self.deferring = None, False

    @property
    def exit_code(self) -> int | None:
        """129, 130 or 143 for the first signal received, None without one."""
        return EXIT_CODES[self.received[0]] if self.received else None


def _usage_error(command: str, message: str) -> int:
    """One line on stderr, ``rlang COMMAND: error: …``; returns exit code 2."""
    print(f"rlang {command}: error: {message}", file=sys.stderr)
    return EXIT_USAGE


def check_seed(option: str, seed: int | None, count: int = 1) -> str | None:
    """None when ``seed`` (and the ``count - 1`` after it) are valid random seeds, else the message."""
    if seed is None:
        return None
    if seed < 0:
        return f"{option} {seed}: a seed must be a non-negative integer"
    if seed + count - 1 >= 2 ** 63:
        return f"{option} {seed}: seeds must stay below 2**63"
    return None


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # usage errors exit 2 with a one-line message, no traceback
        self.print_usage(sys.stderr)
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


ROBOT_HELP = "robot: a built-in name (`rlang robots`) or a profile .toml (default: the scenario's [robot], else rlang-arm)"


def _add_robot(parser) -> None:
    parser.add_argument("--robot", metavar="NAME|PROFILE.toml", help=ROBOT_HELP)


def build_parser() -> argparse.ArgumentParser:
    from reactive_lang.web.cli import add_serve_flag, add_view_parser

    ap = _Parser(prog="rlang", description="reactive_lang: declarative robot programs executed by a "
                                           "robust reactive controller (Zanchettin & Rocco 2017).")
    ap.add_argument("--version", action="version", version=f"rlang {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    run = sub.add_parser("run", help="run a program on the simulated arm")
    run.add_argument("program", help="program file (.rl)")
    run.add_argument("--scenario", help="scenario TOML (default: built-in)")
    run.add_argument("--seed", type=int, help="random seed (overrides the scenario's)")
    run.add_argument("--nominal", action="store_true", help="set every uncertainty bound to zero")
    run.add_argument("--no-camera", action="store_true", help="no rendering or vision")
    run.add_argument("--solver", default="daqp", help="QP backend: daqp (default) or clarabel")
    run.add_argument("--variant", default="tightened", choices=("tightened", "paper"),
                     help="robust invariant set (default: tightened)")
    run.add_argument("--friction", help="friction model TOML from `rlang identify`")
    run.add_argument("--force", default="observer", choices=("observer", "ideal"),
                     help="force estimate: sensorless observer (default) or the ideal wrist F/T sensor")
    run.add_argument("--log", help="write the per-cycle log (.npz); default out/<program>/log.npz")
    run.add_argument("--summary", help="write the summary (.json); default out/<program>/summary.json")
    run.add_argument("--plot", metavar="DIR", help="write figures (PNG) to DIR")
    run.add_argument("--video", metavar="FILE", help="write an MP4 of the scene camera")
    run.add_argument("--viewer", action="store_true", help="show the MuJoCo viewer (needs a display)")
    run.add_argument("--quiet", action="store_true", help="no progress bar or table")
    add_serve_flag(run)
    run.add_argument("--realtime", action="store_true",
                     help="keep the simulation to the wall clock (to watch it, e.g. with --serve); default: as fast "
                          "as it computes")
    _add_robot(run)

    chk = sub.add_parser("check", help="parse and compile a program, report every error")
    chk.add_argument("program")
    chk.add_argument("--scenario", help="scenario for the start-pose checks")
    _add_robot(chk)

    astp = sub.add_parser("ast", help="print the program's AST as JSON")
    astp.add_argument("program")

    sweep = sub.add_parser("sweep", help="Monte Carlo robustness campaign over randomised scenarios")
    sweep.add_argument("program")
    sweep.add_argument("--scenario", required=True, help="the base scenario TOML")
    sweep.add_argument("--trials", type=int, required=True)
    sweep.add_argument("--seed", type=int, default=0, help="first trial's seed (trial i uses seed + i)")
    sweep.add_argument("--jobs", type=int, default=2, help="parallel processes (1: in this process)")
    sweep.add_argument("--nominal", action="store_true")
    sweep.add_argument("--out", required=True, metavar="DIR", help="writes DIR/sweep.json and DIR/sweep.csv")
    sweep.add_argument("--keep-logs", action="store_true", help="also DIR/trial-<seed>.npz")
    sweep.add_argument("--executor", choices=("local", "dask"), default="local",
                       help="local processes (default) or a dask.distributed cluster (pip install -e \".[cluster]\")")
    sweep.add_argument("--scheduler", metavar="ADDRESS", help="the dask scheduler, e.g. tcp://10.0.0.5:8786")
    _add_robot(sweep)

    ident = sub.add_parser("identify", help="least-squares friction identification on the simulated plant")
    ident.add_argument("--scenario", help="scenario TOML (its friction_scale sets the plant)")
    ident.add_argument("--out", required=True, help="friction model TOML to write")
    ident.add_argument("--seconds", type=float, default=20.0, help="excitation length [s]")
    ident.add_argument("--seed", type=int, default=0, help="excitation seed")
    _add_robot(ident)

    repl = sub.add_parser("repl", help="interactive session on a live simulated arm")
    repl.add_argument("--scenario", help="scenario TOML (default: built-in)")
    repl.add_argument("--no-camera", action="store_true", help="no rendering or vision")
    repl.add_argument("--fast", action="store_true",
                      help="run the simulation as fast as it computes (default on a terminal: in real time)")
    _add_robot(repl)
    add_serve_flag(repl)

    bench = sub.add_parser("bench", help="per-cycle timing breakdown (and mink's IK step as the peer)")
    bench.add_argument("program", nargs="?", help="program to time (default: a move with walls)")
    bench.add_argument("--cycles", type=int, default=5000, help="timed control cycles (default 5000)")
    bench.add_argument("--solver", default="daqp", help="QP backend")
    bench.add_argument("--json", action="store_true", help="print one JSON object")
    bench.add_argument("--scenario", help="the world (TOML): its obstacles get rows, and mink's peer step a "
                                          "CollisionAvoidanceLimit on the same geometry")
    bench.add_argument("--camera", action="store_true", help="run the eye camera (time \\visibility's rows)")
    _add_robot(bench)

    fmt = sub.add_parser("fmt", help="rewrite a program in the canonical layout (comments kept)")
    fmt.add_argument("program")
    fmt.add_argument("--check", action="store_true",
                     help="change nothing: print the diff, exit 1 if the file would change")

    sub.add_parser("lsp", help="the language server, over stdin/stdout (docs/editors.md)")

    from reactive_lang.cli.robots import add_robots_parser

    add_robots_parser(sub)
    add_view_parser(sub)
    return ap


def cmd_ast(args) -> int:
    import json

    from reactive_lang.lang.ast import to_json
    from reactive_lang.lang.errors import RlangError
    from reactive_lang.lang.parser import parse_file

    try:
        program = parse_file(args.program)
    except RlangError as exc:
        print(exc.render(), file=sys.stderr)
        return EXIT_USAGE
    json.dump(to_json(program), sys.stdout, indent=2, allow_nan=False)  # strict JSON
    print()
    return EXIT_OK


def cmd_fmt(args) -> int:
    """``rlang fmt``: exit 0 formatted (or already so), 1 with ``--check`` if it would change,
    2 if it does not parse."""
    import difflib

    from reactive_lang.lang.errors import RlangError
    from reactive_lang.lang.fmt import format_source
    from reactive_lang.lang.parser import read_source
    from reactive_lang.runtime.log import write_text

    try:
        source = read_source(args.program)
        text = format_source(source, args.program)
    except RlangError as exc:
        print(exc.render(), file=sys.stderr)
        return EXIT_USAGE
    if text == source:
        return EXIT_OK
    if args.check:
        sys.stdout.writelines(difflib.unified_diff(source.splitlines(True), text.splitlines(True),
                                                   args.program, f"{args.program} (formatted)"))
        print(f"rlang fmt: {args.program} would be reformatted", file=sys.stderr)
        return EXIT_FAILED
    write_text(args.program, text)
    print(f"reformatted {args.program}")
    return EXIT_OK


def cmd_lsp(args) -> int:
    from reactive_lang.lang.lsp import serve

    return serve()


def _scenario(path, seed=None):
    """The scenario (built-in default for None), with ``seed`` if given; raises ScenarioError.
    Its start pose is checked against the robot's joint limits where the robot is known (the
    compiler, the session, `_robot`)."""
    from reactive_lang.sim.scenario import load_scenario

    sc = load_scenario(path)
    return sc.with_(seed=seed) if seed is not None else sc


def _robot(option, scenario):
    """The robot of a command: ``--robot`` (a name or a profile) wins over the scenario's
    ``[robot]``; neither: the project's own arm.  The scenario's start pose is checked against its
    joint limits.  Raises RobotError or ScenarioError."""
    from reactive_lang.robot.profile import load_robot
    from reactive_lang.sim.scenario import check_against_limits

    spec = load_robot(option if option is not None else scenario.robot)
    check_against_limits(scenario, spec.limits.q_min, spec.limits.q_max, spec.joint_names)
    return spec


def _warnings(program) -> None:
    """Print the compiler's warnings (the program still runs)."""
    for w in program.warnings:
        print(w.render(program.source), file=sys.stderr)


def cmd_check(args) -> int:
    import reactive_lang as rl

    try:
        program = rl.compile_file(args.program, robot=args.robot, scenario=args.scenario)
    except (rl.ScenarioError, rl.RobotError) as exc:
        return _usage_error("check", str(exc))
    except rl.ProgramError as exc:
        print(exc.render(), file=sys.stderr)
        n = len(exc.diagnostics)
        print(f"{n} error{'s' if n != 1 else ''}", file=sys.stderr)
        return EXIT_USAGE
    _warnings(program)
    print(f"{args.program}: ok, {len(program.statements)} statement(s)")
    return EXIT_OK


def cmd_run(args) -> int:
    """``rlang run``: a client of the Python API (``rl.run``): the session is ``api.prepare_run``'s and
    the result ``api.finish_run``'s; the CLI adds the progress bar, video, viewer and signal guard."""
    import reactive_lang as rl
    from reactive_lang import api
    from reactive_lang.cli.paths import OutputPathError, check_output_paths
    from reactive_lang.cli.render import console, summary_table
    from reactive_lang.control.solvers import SOLVERS
    from reactive_lang.robot.friction import FrictionModel
    from reactive_lang.runtime.log import OutputWriteError
    from reactive_lang.runtime.video import video_problem

    out = console()
    if args.solver not in SOLVERS:
        return _usage_error("run", f"--solver {args.solver!r} is unknown; available: {', '.join(SOLVERS)}")
    bad_seed = check_seed("--seed", args.seed)
    if bad_seed:
        return _usage_error("run", bad_seed)
    stem = Path(args.program).stem
    log_path = args.log or f"out/{stem}/log.npz"
    summary_path = args.summary or f"out/{stem}/summary.json"
    try:  # every output before anything moves
        check_output_paths({"--log": log_path, "--summary": summary_path, "--video": args.video},
                           {"--plot": args.plot}, {"--plot": ("*.png",)})
    except OutputPathError as exc:
        return _usage_error("run", str(exc))
    if args.video and video_problem(args.video):
        return _usage_error("run", f"--video {args.video}: {video_problem(args.video)}")
    from reactive_lang.web.cli import check_serve, keep_serving, start_live

    if check_serve("run", args.serve):
        return EXIT_USAGE
    guard = args.guard  # start-up: a signal ends the command (exit 130/143/129)
    try:
        scenario = _scenario(args.scenario, args.seed)
    except rl.ScenarioError as exc:
        return _usage_error("run", str(exc))
    try:
        friction = FrictionModel.from_toml(args.friction) if args.friction else None
    except ValueError as exc:  # UnicodeDecodeError too
        return _usage_error("run", f"--friction {args.friction}: {exc}")
    try:
        prog = rl.compile_file(args.program, robot=args.robot, scenario=scenario)
        session, program = api.prepare_run(prog, scenario, camera=not args.no_camera, nominal=args.nominal,
                                        solver=args.solver, variant=args.variant, friction=friction,
                                        force=args.force)
    except (rl.ScenarioError, rl.RobotError) as exc:
        return _usage_error("run", str(exc))
    except rl.ProgramError as exc:
        print(exc.render(), file=sys.stderr)
        return EXIT_USAGE

    if args.realtime:
        from reactive_lang.cli.repl import Pacer

        session.cycle_hooks.append(Pacer())
    live = None
    if args.serve is not None:
        live, failed = start_live("run", session, args.serve)
        if failed:
            session.close()
            return failed
    recorder = viewer = None
    try:
        if args.video:
            from reactive_lang.runtime.video import VideoRecorder

            recorder = VideoRecorder(session, args.video)
        if args.viewer:
            viewer = _open_viewer(session, out)
        guard.raise_received()  # a start-up signal that a library swallowed: end before motion
        guard.on_signal = session.interrupt  # motion: the first signal brakes the arm to rest
        result = _run_with_progress(session, program, out, args.quiet, recorder, viewer)
    except BaseException:
        session.close()
        raise
    finally:
        guard.defer()  # writing: further signals are recorded only, nothing is cut short
        if recorder is not None:
            recorder.close()
        if viewer is not None:
            viewer.close()
    code = EXIT_OK
    try:
        res = api.finish_run(session, result, log_path, summary_path)  # writes both files, closes the session
    except OutputWriteError as exc:  # one line per file not written; the others are
        code, res = _write_failed("run", exc), exc.result
    summary = res.summary
    if args.plot:
        from reactive_lang.runtime.plots import write_figures

        files = write_figures(session, summary, args.plot)
        if not args.quiet:
            out.print(f"figures: {', '.join(str(f) for f in files)}")
    if args.quiet:
        if res.status != "completed":  # failures are printed even when quiet: one line
            print(f"rlang run: {args.program}: {res.status}: {res.reason}", file=sys.stderr)
    else:
        out.print(summary_table(summary))
        out.print(f"log: {log_path}   summary: {summary_path}")
    if guard.exit_code is not None:  # a signal ended the run: so does it the command
        return guard.exit_code
    code = code if res.status == "completed" else EXIT_FAILED
    if live is not None:  # the page stays up until Ctrl-C, which ends only the page
        guard.wait_phase()
        keep_serving(live)
        guard.received.clear()
    return code


def _open_viewer(session, out):
    import os

    if not os.environ.get("DISPLAY") and sys.platform.startswith("linux"):
        out.print("[yellow]--viewer: no display found; running headless[/]")
        return None
    try:
        import mujoco.viewer

        return mujoco.viewer.launch_passive(session.world.model, session.world.data)
    except Exception as exc:  # the viewer is optional: any backend failure degrades to headless
        out.print(f"[yellow]--viewer unavailable ({exc}); running headless[/]")
        return None


def _run_with_progress(session, program, out, quiet: bool, recorder, viewer):
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    hooks = [h for h in (recorder, viewer) if h is not None]
    if quiet:
        return session.run_program(program, _hook_progress(hooks, None, None))
    horizon = sum(min(st.timeout_s, st.duration_s or st.timeout_s) for st in program.statements) or 1.0
    with Progress(TextColumn("[bold]{task.fields[stmt]}"), BarColumn(), TextColumn("{task.fields[simt]}"),
                  TextColumn("{task.fields[status]}"), TimeElapsedColumn(), console=out, transient=True) as bar:
        task = bar.add_task("run", total=horizon, stmt="", simt="", status="")
        return session.run_program(program, _hook_progress(hooks, bar, task))


def _hook_progress(hooks, bar, task):
    def progress(session, finished):
        for h in hooks:
            if hasattr(h, "sync"):
                h.sync()
            elif hasattr(h, "capture"):
                h.capture()
        if bar is not None:
            state = session.state
            bar.update(task, completed=state.t, stmt=state.statement,
                       simt=f"t = {state.t:5.2f} s", status=state.status)
    return progress


def cmd_sweep(args) -> int:
    """``rlang sweep``: a client of ``rl.sweep`` (which writes ``sweep.json`` and ``sweep.csv``)."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
    from rich.table import Table

    import reactive_lang as rl
    from reactive_lang.cli.paths import OutputPathError, check_output_paths
    from reactive_lang.cli.render import console
    from reactive_lang.runtime.sweep import campaign_problem

    if args.trials < 1 or args.jobs < 1:
        print("rlang sweep: error: --trials and --jobs must be >= 1", file=sys.stderr)
        return EXIT_USAGE
    problem = campaign_problem(args.trials, args.jobs, args.executor)
    if problem:
        return _usage_error("sweep", problem)
    bad_seed = check_seed("--seed", args.seed, args.trials)
    if bad_seed:
        return _usage_error("sweep", bad_seed)
    out_dir = Path(args.out)
    try:  # before any trial runs
        check_output_paths(folders={"--out": out_dir},
                           contents={"--out": ("sweep.json", "sweep.csv", "trial-*.npz")})
    except OutputPathError as exc:
        return _usage_error("sweep", str(exc))
    if args.executor == "dask":
        import importlib.util

        if importlib.util.find_spec("distributed") is None:
            print('rlang sweep: error: --executor dask needs the cluster extra: pip install -e ".[cluster]"',
                  file=sys.stderr)
            return EXIT_USAGE
        if not args.scheduler:
            print("rlang sweep: error: --executor dask needs --scheduler ADDRESS", file=sys.stderr)
            return EXIT_USAGE
    try:
        scenario = _scenario(args.scenario)
        program = rl.compile_file(args.program, robot=args.robot, scenario=scenario)
    except (rl.ScenarioError, rl.RobotError) as exc:
        return _usage_error("sweep", str(exc))
    except rl.ProgramError as exc:
        print(exc.render(), file=sys.stderr)
        return EXIT_USAGE
    out = console()
    with Progress(TextColumn("[bold]sweep"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[ok]}"),
                  TimeElapsedColumn(), console=out, transient=True) as bar:
        task = bar.add_task("sweep", total=args.trials, ok="")
        done = {"ok": 0, "n": 0}

        def progress(row):
            done["ok"] += row["status"] == "completed"
            done["n"] += 1
            bar.update(task, advance=1, ok=f"{done['ok']} completed")

        # the first signal ends the campaign, also a trial running in this process (rl.sweep
        # keeps the finished trials); later ones are recorded only, not to cut that write short
        args.guard.on_signal = args.guard.unwind
        try:
            trials = rl.sweep(program, scenario, args.trials, args.seed, args.jobs, args.nominal, out=out_dir,
                              keep_logs=args.keep_logs, progress=progress, executor=args.executor,
                              scheduler=args.scheduler)
        except _Terminated:
            bar.stop()
            print(f"rlang sweep: kept the {done['n']} finished trial(s) in {out_dir / 'sweep.json'} "
                  f"(\"partial\": true)", file=sys.stderr)
            raise
        finally:
            args.guard.defer()
    tot = rl.sweep_totals(trials)
    t = Table(title=f"{args.program} on {program.robot}: {tot['trials']} trials "
                    f"({'nominal' if args.nominal else 'robust'})")
    t.add_column("what")
    t.add_column("count", justify="right")
    t.add_row("completed", f"{tot['completed']} ({100 * tot['success_rate']:.0f} %)")
    t.add_row("visibility lost", str(tot["visibility_lost"]))
    t.add_row("  of which the arm hid the ball", str(tot["visibility_lost_occluded"]))
    t.add_row("feature error within the declared bound", str(tot["within_bounds"]))
    t.add_row("  of which visibility kept", str(tot["within_bounds_visibility_kept"]))
    t.add_row("grasp failed", str(tot["grasp_failed"]))
    t.add_row("object dropped", str(tot["dropped"]))
    t.add_row("crashed", str(tot["crashed"]))
    for k, v in tot["violations"].items():
        t.add_row(f"{k} violations", str(v))
    out.print(t)
    out.print(f"wrote {out_dir / 'sweep.json'} and {out_dir / 'sweep.csv'}")
    return EXIT_OK


def cmd_identify(args) -> int:
    from reactive_lang.cli.paths import OutputPathError, check_output_paths
    from reactive_lang.runtime.identify import identify
    from reactive_lang.runtime.log import write_text
    from reactive_lang.sim.scenario import ScenarioError

    from reactive_lang.robot.spec import RobotError

    try:
        scenario = _scenario(args.scenario)
        spec = _robot(args.robot, scenario)
    except (ScenarioError, RobotError) as exc:
        return _usage_error("identify", str(exc))
    if not 3.0 <= args.seconds <= 600.0:
        print("rlang identify: error: --seconds must be in [3, 600]", file=sys.stderr)
        return EXIT_USAGE
    bad_seed = check_seed("--seed", args.seed)
    if bad_seed:
        return _usage_error("identify", bad_seed)
    out = Path(args.out)
    try:  # before the excitation runs
        check_output_paths({"--out": out})
    except OutputPathError as exc:
        return _usage_error("identify", str(exc))
    model = identify(scenario, args.seconds, args.seed, spec)
    write_text(out, model.to_toml())
    print(f"wrote {out} ({spec.name}, joints {', '.join(spec.joint_names)}): viscous {model.viscous.round(3).tolist()} N·m·s/rad, "
          f"Coulomb {model.coulomb.round(3).tolist()} N·m")
    print(f"use it with: rlang run PROGRAM --friction {out}")
    return EXIT_OK


def cmd_repl(args) -> int:
    from reactive_lang.cli.repl import run_repl
    from reactive_lang.runtime.session import RunOptions, Session
    from reactive_lang.robot.spec import RobotError
    from reactive_lang.sim.scenario import ScenarioError

    from reactive_lang.web.cli import check_serve, start_live

    if check_serve("repl", args.serve):
        return EXIT_USAGE
    try:
        scenario = _scenario(args.scenario)
        session = Session(scenario, RunOptions(camera=not args.no_camera, robot=_robot(args.robot, scenario)))
    except (ScenarioError, RobotError) as exc:
        return _usage_error("repl", str(exc))
    if args.serve is None:
        return run_repl(session, realtime=False if args.fast else None)
    live, failed = start_live("repl", session, args.serve)
    if failed:
        return failed
    try:
        return run_repl(session, realtime=False if args.fast else None)
    finally:
        live.view.close()


def cmd_bench(args) -> int:
    from reactive_lang.control.solvers import SOLVERS
    from reactive_lang.lang.errors import RlangError
    from reactive_lang.lang.parser import read_source
    from reactive_lang.runtime.bench import MAX_CYCLES, MIN_CYCLES, STAGES, run_bench

    if args.solver not in SOLVERS:
        return _usage_error("bench", f"--solver {args.solver!r} is unknown; available: {', '.join(SOLVERS)}")
    source = None
    if args.program:
        try:
            source = read_source(args.program)
        except RlangError as exc:
            print(exc.render(), file=sys.stderr)
            return EXIT_USAGE
    if not MIN_CYCLES <= args.cycles <= MAX_CYCLES:
        return _usage_error("bench", f"--cycles {args.cycles}: give {MIN_CYCLES} to {MAX_CYCLES} "
                                     f"(the most is about {MAX_CYCLES // 250 // 60} minutes of simulated time)")
    from reactive_lang.robot.profile import load_robot
    from reactive_lang.robot.spec import RobotError

    try:
        spec = load_robot(args.robot)
    except RobotError as exc:
        return _usage_error("bench", str(exc))
    scenario = None
    if args.scenario:
        from reactive_lang.sim.scenario import ScenarioError, load_scenario

        try:
            scenario = load_scenario(args.scenario)
        except ScenarioError as exc:
            return _usage_error("bench", str(exc))
    try:
        result = run_bench(args.cycles, source, args.solver, robot=spec, scenario=scenario, camera=args.camera)
    except RlangError as exc:
        print(exc.render(), file=sys.stderr)
        return EXIT_USAGE
    if args.json:
        import json

        json.dump(result, sys.stdout, indent=2)
        print()
        return EXIT_OK
    from rich.table import Table

    from reactive_lang.cli.render import console

    t = Table(title=f"controller cycle on {result['robot']} ({result['nq']} joints), {result['cycles']} cycles, QP {result['qp_size']['variables']}×"
                    f"{result['qp_size']['constraints']}")
    for col in ("stage", "median µs", "p99 µs", "max µs"):
        t.add_column(col, justify="right" if col != "stage" else "left")
    for k in STAGES:
        r = result[k]
        t.add_row(k, f"{r['median_us']:.1f}", f"{r['p99_us']:.1f}", f"{r['max_us']:.1f}")
    if result["peer_mink"]:
        p = result["peer_mink"]
        t.add_row("mink solve_ik (peer)", f"{p['median_us']:.1f}", f"{p['p99_us']:.1f}", "")
        pu = result["peer_mink_with_update"]
        t.add_row("mink update + solve_ik", f"{pu['median_us']:.1f}", f"{pu['p99_us']:.1f}", "")
        t.caption = (f"total / mink median ratio: {result['ratio_total_to_mink']:.2f} "
                     f"(with mink's kinematics update: {result['ratio_total_to_mink_with_update']:.2f})")
    console().print(t)
    return EXIT_OK


def _cmd_robots(args) -> int:
    from reactive_lang.cli.robots import cmd_robots

    return cmd_robots(args)


def _cmd_view(args) -> int:
    from reactive_lang.web.cli import cmd_view

    return cmd_view(args)


def _say(message: str) -> None:
    """One line on stderr; a closed terminal (SIGHUP) or stream does not turn it into a traceback."""
    try:
        print(message, file=sys.stderr, flush=True)
    except (OSError, ValueError):
        pass


def _write_failed(command: str, exc: OSError) -> int:
    """Report an ``OutputWriteError``: one line per file not written; returns exit code 1."""
    for path, cause in exc.failures:
        _say(f"rlang {command}: error: cannot write {path}: {cause}")
    return EXIT_FAILED


def _stdout_gone() -> None:
    """stdout's reader went away: point stdout at /dev/null so that Python's own flush at exit
    does not fail again (the documented way to handle ``EPIPE``)."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)


def main(argv: list[str] | None = None) -> int:
    """Run one ``rlang`` command; returns its exit code (the module docstring lists them).

    The signal guard is installed before anything else, so that a signal at any moment of the
    command ends it with its exit code and one line, never a traceback or a run that goes on.
    """
    with SignalGuard() as guard:
        command = "?"
        try:
            ap = build_parser()
            args = ap.parse_args(argv)
            if args.command is None:
                ap.print_help()
                return EXIT_USAGE
            command, args.guard = args.command, guard
            handler = {"run": cmd_run, "check": cmd_check, "ast": cmd_ast, "bench": cmd_bench,
                       "repl": cmd_repl, "identify": cmd_identify,
                       "sweep": cmd_sweep, "robots": _cmd_robots, "fmt": cmd_fmt, "lsp": cmd_lsp,
                       "view": _cmd_view}[args.command]
            if command in _CONTROLLER_COMMANDS:
                from reactive_lang.runtime.kernels import announce_compiles

                announce_compiles()  # a cold cache is minutes of silence otherwise
            code = handler(args)
            if guard.received and code != guard.exit_code and command != "repl":  # the REPL takes Ctrl-C
                guard.raise_received()  # a signal that a library swallowed: not lost
            return code
        except (_Terminated, KeyboardInterrupt) as exc:
            signum = exc.signum if isinstance(exc, _Terminated) else signal.SIGINT
            guard.defer()
            _say(f"rlang {command}: {_WORDS[signum]}")
            return EXIT_CODES[signum]
        except BrokenPipeError:
            guard.defer()
            _stdout_gone()
            _say(f"rlang {command}: stdout was closed by its reader; output cut short")
            return EXIT_PIPE
        except OSError as exc:
            from reactive_lang.runtime.log import OutputWriteError

            if not isinstance(exc, OutputWriteError):
                raise
            return _write_failed(command, exc)  # sweep.json, identify's model: the old file is kept
        except RecursionError:  # a defence in depth: the parser bounds nesting before this
            _say(f"rlang {command}: error: the input is nested too deeply")
            return EXIT_USAGE
        except Exception:
            if not guard.received:
                raise
            # a signal raised inside a library's machinery can surface as another exception: an
            # ImportError during an extension's import (mujoco), a RuntimeError from a class body's
            # __set_name__ (numba's cached_property at import); the signal is what ended it
            guard.defer()
            _say(f"rlang {command}: {_WORDS[guard.received[0]]} during start-up")
            return guard.exit_code


if __name__ == "__main__":
    sys.exit(main())
