"""The command line of the browser view: ``rlang view RUN`` and the ``--serve`` of ``rlang run``
and ``rlang repl`` (``cli/main.py`` adds the flags and calls these)."""

from __future__ import annotations

import sys

from reactive_lang.web import DEFAULT_HOST, DEFAULT_PORT, require_viewer

EXIT_USAGE = 2

SERVE_HELP = (f"serve the live page on 127.0.0.1:PORT (default {DEFAULT_PORT}) while the arm moves "
              '(needs the "view" extra; docs/view.md)')


def add_view_parser(sub) -> None:
    """``rlang view RUN [--port N] [--host H] [--robot NAME|PROFILE.toml]``."""
    view = sub.add_parser("view", help="serve a run's 3-D replay page in the browser (docs/view.md)")
    view.add_argument("run", help="a run's log.npz, or its output folder (log.npz and summary.json)")
    view.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"port (default {DEFAULT_PORT})")
    view.add_argument("--host", default=DEFAULT_HOST,
                      help=f"address to bind (default {DEFAULT_HOST}: this machine only; another opens the page "
                           "to the network, without authentication)")
    view.add_argument("--robot", metavar="NAME|PROFILE.toml",
                      help="the run's robot, when its summary does not name it (or to override it)")


def add_serve_flag(parser) -> None:
    """``--serve [PORT]`` on ``rlang run`` and ``rlang repl``."""
    parser.add_argument("--serve", nargs="?", type=int, const=DEFAULT_PORT, metavar="PORT", help=SERVE_HELP)


def _error(command: str, message: str) -> int:
    print(f"rlang {command}: error: {message}", file=sys.stderr)
    return EXIT_USAGE


def check_serve(command: str, port: int | None) -> int | None:
    """Before anything moves: exit 2 (with how to install it) when ``--serve`` cannot work here."""
    if port is None:
        return None
    missing = require_viewer()
    if missing:
        return _error(command, f"--serve: {missing}")
    if not 0 < port < 65536:
        return _error(command, f"--serve {port}: a port is 1..65535")
    from reactive_lang.web.server import ServeError, check_port

    try:
        check_port(DEFAULT_HOST, port)
    except ServeError as exc:
        return _error(command, f"--serve: {exc}")
    return None


def cmd_view(args) -> int:
    """``rlang view``: serve the page until Ctrl-C (``KeyboardInterrupt``: the caller's exit 130)."""
    from reactive_lang.robot.spec import RobotError
    from reactive_lang.sim.scenario import ScenarioError
    from reactive_lang.web.run_data import RunFileError

    missing = require_viewer()
    if missing:
        return _error("view", missing)
    if not 0 < args.port < 65536:
        return _error("view", f"--port {args.port}: a port is 1..65535")
    from reactive_lang.web.server import ServeError, open_replay

    try:
        view = open_replay(args.run, args.host, args.port, args.robot)
    except (RunFileError, RobotError, ScenarioError, ServeError) as exc:
        return _error("view", str(exc))
    view.announce()
    view.serve_forever()
    return 0


def start_live(command: str, session, port: int):
    """The live page of ``session`` on 127.0.0.1:``port`` (a ``LiveView``: ``.view`` is the page,
    ``.view.close()`` ends it); returns (live, None) or (None, exit code 2)."""
    from reactive_lang.web.server import ServeError, open_live

    try:
        view, live = open_live(session, DEFAULT_HOST, port)
    except ServeError as exc:
        return None, _error(command, f"--serve: {exc}")
    view.announce()
    return live, None


def keep_serving(live) -> None:
    """After a run: the page stays up (the finished run, to scrub) until Ctrl-C, which ends only
    the page (the command keeps the run's exit code)."""
    print("rlang run: the run has ended; the page stays up until Ctrl-C", file=sys.stderr, flush=True)
    try:
        live.view.serve_forever()
    except KeyboardInterrupt:
        pass
