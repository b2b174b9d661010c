"""``rlang repl``: a live simulated arm that executes statements as you type them.

The core (``Repl.feed``) takes one line at a time and returns what to print, so the REPL can be
driven by a script (tests, ``rlang repl < file``) exactly as by a person at a prompt_toolkit
prompt (history, completion of keywords and modifiers, multi-line input until a ``;`` ends it and
its braces balance).  An ``if`` whose last block has closed waits for the next line: one that
starts with ``else`` continues it, any other (an empty line, the end of the input) runs it first.
``let``, ``always`` and ``def`` typed at the prompt last for the session.

Each statement's outcome follows ``rlang run``'s rule (``run_outcome``): one that completed while
the measured arm broke a wall or a limit is ``violated``.  Fed from a pipe, the REPL exits as
``rlang run`` would: 2 when an input was refused (a syntax, semantic or command error), else 1
when a statement failed or was violated, else 0.
"""

from __future__ import annotations

from dataclasses import replace

import re
import signal
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Callable

import numpy as np

from reactive_lang.lang.ast import Always, Let
from reactive_lang.lang.compiler import MODIFIERS
from reactive_lang.lang.errors import Diagnostic, RlangError
from reactive_lang.lang.parser import KEYWORDS, STATEMENT_KEYWORDS, parse, read_source
from reactive_lang.control.controller import Command
from reactive_lang.runtime.recorder import run_outcome
from reactive_lang.runtime.session import RunResult, Session

HELP = f"""statements end with ';' and run at once on the simulated arm, e.g.
  MoveTo object with \\visibility;      let a = pose(0.4, 0, 0.3);      always \\z-wall>=0.1;
statements: {", ".join(STATEMENT_KEYWORDS)} (docs/language.md)
blocks {{ ... }} may span lines (the prompt shows ...... until the braces balance); after an
if's block, the next line may start with else (an empty line runs the if); a def lasts
for the session; Ctrl-C brakes the arm and ends what runs, a loop included
commands:
  :help            this text
  :state           robot, joints (by name), TCP pose, active constraints, time
  :events [N]      the session's events (statements, violations, contacts, ...), or the last N
  :reset           back to the scenario's start (forgets let/always/def)
  :plot [DIR]      write the figures of everything run so far (default out/repl)
  :load FILE       run a program file
  :quit            leave (Ctrl-D too)"""

WORDS = [k for k in KEYWORDS] + ["\\" + m for m in MODIFIERS] + ["object", "pose", ":help", ":state",
                                                                 ":events", ":reset", ":plot", ":load", ":quit"]


class Pacer:
    """Keeps a session's simulated time from running ahead of the wall clock (a cycle hook), so
    that motion at the REPL takes as long as it would on the arm and Ctrl-C stops it where a user
    sees it.

    Args:
        clock: the wall clock [s] (``time.monotonic``); sleep: waits a number of seconds.
    """

    #: Ahead by less than this, it does not sleep (a sleep's own cost) [s].
    MIN_SLEEP_S = 2e-3

    def __init__(self, clock: Callable[[], float] = time.monotonic, sleep: Callable[[float], None] = time.sleep):
        self.clock, self.sleep = clock, sleep
        self._anchor: tuple[float, float] | None = None  # (simulated, wall) time at the start

    def start(self, sim_t: float) -> None:
        """Anchor at the simulated time ``sim_t`` [s] now (before each input's statements)."""
        self._anchor = (sim_t, self.clock())

    def __call__(self, session: Session, command: "Command", timings: dict) -> None:
        """After a cycle (``Session.cycle_hooks``): sleep while the simulation is ahead of the
        wall clock since ``start``."""
        if self._anchor is None:
            self.start(session.t)
        sim0, wall0 = self._anchor
        ahead = (session.t - sim0) - (self.clock() - wall0)
        if ahead > self.MIN_SLEEP_S:
            self.sleep(ahead)


class Repl:
    """Line-oriented interpreter over one ``Session``.

    Args:
        session: the session statements run in.
        pacer: keeps the simulation to the wall clock (``Pacer``); None: as fast as it computes.
    """

    def __init__(self, session: Session, pacer: Pacer | None = None):
        self.session = session
        self.buffer: list[str] = []
        self.context: list[str] = []  # let/always statements that persist
        self.done = False
        #: an input was refused (exit 2 from a pipe); a statement failed or was violated (exit 1)
        self.refused = self.failed = False
        self.pacer = pacer
        if pacer is not None:
            session.cycle_hooks.append(pacer)

    @property
    def prompt(self) -> str:
        """The continuation prompt while an input is not complete (a ';' or a brace missing)."""
        return "...... " if self.buffer else "rlang> "

    def feed(self, line: str) -> str:
        """Process one input line; returns the text to show (may be empty)."""
        stripped = line.strip()
        if self.buffer and _open_if("\n".join(self.buffer)) and not _ELSE.match(line):
            out = self.flush()  # the if takes no else: it runs, then this line is an input of its own
            more = self.feed(line)
            return "\n".join(x for x in (out, more) if x)
        if not self.buffer and stripped.startswith(":"):
            return self.command(stripped)
        if not stripped and not self.buffer:
            return ""
        self.buffer.append(line)
        text = "\n".join(self.buffer)
        if not _complete(text) or _open_if(text):
            return ""
        self.buffer = []
        return self.execute(text, "<repl>")

    def flush(self) -> str:
        """Run the input waiting for its end (an ``if`` that might still take an ``else``), as it
        is; nothing when none is waiting or it is not complete."""
        text = "\n".join(self.buffer)
        if not self.buffer or not _complete(text):
            return ""
        self.buffer = []
        return self.execute(text, "<repl>")

    def command(self, cmd: str) -> str:
        name, _, arg = cmd.partition(" ")
        if name == ":help":
            return HELP
        if name == ":quit":
            self.done = True
            return ""
        if name == ":reset":
            self.session.reset()
            self.context = []
            return "reset to the scenario's start"
        if name == ":state":
            return self.state()
        if name == ":events":
            return self.events(arg.strip())
        if name == ":plot":
            from reactive_lang.cli.paths import OutputPathError, check_output_paths
            from reactive_lang.runtime.plots import write_figures

            folder = arg.strip() or "out/repl"
            try:
                check_output_paths(folders={":plot": folder})
                results = self.session.results
                summary = self.session.summary(RunResult(*run_outcome(results, self.session.violations),
                                                         results))
                files = write_figures(self.session, summary, folder)
            except (OutputPathError, OSError) as exc:
                return self._refuse(f"error: {exc}")
            return "wrote " + ", ".join(str(f) for f in files)
        if name == ":load":
            if not arg.strip():
                return self._refuse("error: :load needs a file name")
            path = Path(arg.strip())
            try:
                source = read_source(path)
            except RlangError as exc:
                return self._refuse(exc.render())
            return self.execute(source, str(path))
        return self._refuse(f"unknown command {name}; :help lists them")

    def _refuse(self, text: str) -> str:
        """``text``, the report of a refused input (a pipe's exit status is then 2)."""
        self.refused = True
        return text

    def events(self, arg: str) -> str:
        """The session's events (since the start or ``:reset``), one a line, or the last ``arg`` of them."""
        if arg and not (arg.isascii() and arg.isdigit()):
            return self._refuse(f"error: :events takes a number of events, not {arg!r}")
        events = sorted(self.session.events, key=lambda e: e["t"])  # as the summary lists them
        events = events[-int(arg):] if arg and int(arg) else events
        if not events:
            return "no events yet"
        return "\n".join(f"t = {e['t']:8.3f} s  {e['kind']}: {e['detail']}" for e in events)

    def state(self) -> str:
        st = self.session.state
        active = ", ".join(st.active) if st.active else "none"
        declared = "; ".join(c.strip().rstrip(";") for c in self.context) or "none"
        spec = self.session.spec
        joints = "  ".join(f"{n} {q:+.3f}" for n, q in zip(spec.joint_names, st.q))
        return (f"robot: {spec.name} ({spec.nq} joints)\nt = {st.t:.3f} s\njoints [rad]: {joints}\n"
                f"TCP [m] = {np.array2string(st.tcp_pos, precision=4)}\n"
                f"force estimate [N] = {np.array2string(st.force, precision=1)}\n"
                f"declared (let/always, for every statement): {declared}\n"
                f"constraints active in the last cycle: {active}")

    def execute(self, text: str, file: str) -> str:
        # the persistent let/always lines come first in what is compiled: lines are reported as
        # the user's input numbers them (the REPL said "line 3" for everything, :load was off by 2)
        offset = "\n".join(self.context).count("\n") + 1 if self.context else 0
        try:
            new = parse(text, file)
            compiled = self.session.load("\n".join(self.context + [text]), file)
        except RlangError as exc:
            return self._refuse(_in_input(exc, offset, text).render())
        # only the statements of this input run; let/always persist for the next ones
        n_prior = sum(1 for _ in self._motion_statements("\n".join(self.context)))
        self.context += [_source_of(text, st) for st in new.statements if _persists(st)]
        # the compiler's warnings about this input (a statement after Stop, a duplicate modifier);
        # not "never called" for a def typed here: it lasts for the session, to be called later
        defined = {st.name.span for st in new.statements if getattr(st, "defines", False)}
        out = [replace(w, span=_shift(w.span, offset)).render(text) for w in compiled.warnings
               if (w.span is None or w.span.line > offset) and _shift(w.span, offset) not in defined]
        todo = compiled.statements[n_prior:]
        if self.pacer is not None:
            self.pacer.start(self.session.t)
        before, seen, result = len(self.session.results), len(self.session.violations), None
        with self._ctrl_c_brakes():
            try:
                result = self.session.run_statements(todo)
            except Exception as exc:  # a defect must not end the session: report it, keep going
                self.failed = True
                out.append(f"internal error: {type(exc).__name__}: {exc}")
        ran, found = self.session.results[before:], self.session.violations[seen:]
        for res in ran:
            # as a run ends: completed, but the measured arm broke a wall or a limit: violated
            broke = [v for v in found if res.start_s <= v.t <= res.start_s + res.duration_s]
            outcome, why = run_outcome([res], broke)
            status, reason = (res.status, res.reason) if outcome == "failed" else (outcome, why)
            self.failed |= outcome != "completed"
            where = f"line {res.line - offset} " if res.line > offset else ""  # (a procedure of an earlier input)
            call = _LINE.sub(lambda m: f"line {int(m[1]) - offset}" if int(m[1]) > offset else "an earlier input",
                             res.call)
            out.append(f"{where}{res.kind}: {status} in {res.duration_s:.2f} s"
                       + (f" — {reason}" if reason else "") + (f" [{call}]" if call else ""))
        rest = len(todo) - result.reached if result is not None else 0
        if ran and rest:
            if ran[-1].status == "interrupted":
                out.append(f"interrupted: {rest} statement(s) of this input not run")
            elif ran[-1].status == "completed" and result.status != "failed":  # as in a program: nothing after Stop
                out.append(f"stopped: {rest} statement(s) after it not run")
        return "\n".join(out)

    @contextmanager
    def _ctrl_c_brakes(self):
        """While statements run, Ctrl-C (SIGINT) asks the session to brake the arm to rest and end
        the statement (``Session.interrupt``); afterwards the request is cleared, so the session
        goes on at the next prompt."""
        installed = threading.current_thread() is threading.main_thread()
        old = signal.signal(signal.SIGINT, lambda signum, frame: self.session.interrupt()) if installed else None
        try:
            yield
        finally:
            if installed:
                signal.signal(signal.SIGINT, old)
            self.session.clear_interrupt()

    def _motion_statements(self, source: str):
        if not source.strip():
            return []
        return [s for s in parse(source, "<context>").statements if not _persists(s)]


def _persists(st) -> bool:
    """``let``, ``always`` and ``def`` typed at the REPL last for the session."""
    return isinstance(st, (Let, Always)) or getattr(st, "defines", False)


#: A line number in a call stack's text (``visit ← line 9``).
_LINE = re.compile(r"line (\d+)")


def _complete(text: str) -> bool:
    """The input is complete: its braces balance (or close too much: the parser says so) and it
    ends a statement (``;``) or a block (``}``)."""
    code = _code(text)
    return code.count("{") <= code.count("}") and code.endswith((";", "}"))


#: A line that continues an ``if`` with its ``else``.
_ELSE = re.compile(r"\s*else\b", re.IGNORECASE)
_IF = re.compile(r"\s*if\b", re.IGNORECASE)


def _code(text: str) -> str:
    return "\n".join(line.split("#")[0] for line in text.splitlines()).rstrip()


def _open_if(text: str) -> bool:
    """The input is complete and its last top-level statement is an ``if`` (or ``else if``) chain
    whose last block is not a plain ``else``'s: a next line starting with ``else`` continues it."""
    code = _code(text)
    if not code.endswith("}") or code.count("{") != code.count("}"):
        return False
    depth, start, heads = 0, 0, []  # heads: the text before each top-level block of the statement
    for i, c in enumerate(code):
        if c == "{":
            if depth == 0:
                head = code[start:i]
                if heads and not _ELSE.match(head):  # a block's end began a new statement
                    heads = []
                heads.append(head)
            depth += 1
        elif c == "}":
            depth -= 1
            if depth == 0:
                start = i + 1
        elif c == ";" and depth == 0:
            start, heads = i + 1, []
    return bool(heads) and bool(_IF.match(heads[0])) and heads[-1].strip().lower() != "else"


def _in_input(exc: RlangError, offset: int, text: str) -> RlangError:
    """``exc`` located in the user's input: its diagnostics' lines less the ``offset`` lines of
    persistent context compiled before it, rendered against the input."""
    if not offset:
        return exc
    return RlangError([Diagnostic(d.message, _shift(d.span, offset), d.hint) for d in exc.diagnostics], text)


def _shift(span, offset: int):
    """``span`` with its lines less ``offset`` (the context's lines), when it lies in the input."""
    if span is not None and span.line > offset:
        return replace(span, line=span.line - offset, end_line=span.end_line - offset)
    return span


def _source_of(text: str, st) -> str:
    lines = text.splitlines()
    sp = st.span
    if sp.line == sp.end_line:
        return lines[sp.line - 1][sp.column - 1 : sp.end_column]
    first = lines[sp.line - 1][sp.column - 1 :]
    middle = lines[sp.line : sp.end_line - 1]
    last = lines[sp.end_line - 1][: sp.end_column]
    return "\n".join([first, *middle, last])


def run_repl(session: Session, stdin=None, stdout=None, realtime: bool | None = None) -> int:
    """Interactive with prompt_toolkit on a terminal, line-by-line from a pipe otherwise.

    Args:
        session: the session.
        stdin, stdout: the streams (default: the process's).
        realtime: pace the simulation to the wall clock (``Pacer``); None: on a terminal only.

    Returns:
        The exit status: 0 on a terminal; from a pipe, 2 when an input was refused, else 1 when a
        statement failed or was violated, else 0 (as ``rlang run``).
    """
    stdin = stdin or sys.stdin
    stdout = stdout or sys.stdout
    interactive = stdin.isatty() and stdout.isatty()
    repl = Repl(session, Pacer() if (interactive if realtime is None else realtime) else None)
    if interactive:
        from prompt_toolkit import PromptSession
        from prompt_toolkit.completion import WordCompleter
        from prompt_toolkit.history import FileHistory

        history = Path.home() / ".rlang_history"
        prompt = PromptSession(history=FileHistory(str(history)),
                               completer=WordCompleter(WORDS, ignore_case=True, WORD=True))
        print("rlang repl — :help for commands, :quit to leave", file=stdout)
        while not repl.done:
            try:
                line = prompt.prompt(repl.prompt)
            except KeyboardInterrupt:
                repl.buffer = []
                continue
            except EOFError:
                break
            out = _feed(repl, line)
            if out:
                print(out, file=stdout)
        if not repl.done:
            out = _feed(repl, None)
            if out:
                print(out, file=stdout)
        return 0
    for line in stdin:
        out = _feed(repl, line.rstrip("\n"))
        if out:
            print(out, file=stdout)
        if repl.done:
            break
    else:
        out = _feed(repl, None)  # the end of the input: an if waiting for an else runs
        if out:
            print(out, file=stdout)
    return 2 if repl.refused else 1 if repl.failed else 0


def _feed(repl: Repl, line: str | None) -> str:
    """``repl.feed`` (``repl.flush`` for ``None``: the end of the input) that never ends the REPL:
    Ctrl-C outside a motion (while compiling, plotting) drops the input, and an unexpected error
    is reported as one line."""
    try:
        return repl.flush() if line is None else repl.feed(line)
    except KeyboardInterrupt:
        repl.buffer = []
        repl.session.clear_interrupt()
        return "interrupted"
    except RecursionError:
        repl.buffer = []
        return repl._refuse("error: the input is nested too deeply")
    except Exception as exc:
        repl.buffer = []
        repl.failed = True
        return f"internal error: {type(exc).__name__}: {exc}"
