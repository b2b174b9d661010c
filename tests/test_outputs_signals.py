"""Issue 23, inputs, outputs and signals: every check runs the real ``rlang`` in a subprocess and
reads its exit code, its stderr and the file system (real FIFOs, device nodes, a full tmpfs, real
signals).  Bad input: exit 2 and one located line, never a traceback; nothing is lost.
"""

import json
import os
import resource
import signal
import stat
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
RLANG = str(Path(sys.executable).with_name("rlang"))  # the console script, as a user runs it
SCENARIO = str(ROOT / "programs" / "scenarios" / "push_side.toml")
SHORT = "Wait 0.2s;\n"
LONG = "MoveTo pose(0.3, -0.3, 0.5) with \\speed<=0.1;\nWait 300s;\n"


def _env(**extra):
    env = dict(os.environ, PYTHONPATH=str(ROOT), **extra)
    env.pop("COLUMNS", None)
    return env


def _limit_memory():
    """A child that reads an endless input must fail, not take the machine with it."""
    resource.setrlimit(resource.RLIMIT_AS, (6 << 30, 6 << 30))


def rlang(*args, timeout=300, **kw):
    """``rlang ARGS`` to completion: (exit code, stderr)."""
    p = subprocess.run([RLANG, *map(str, args)], capture_output=True, text=True, timeout=timeout,
                       env=kw.pop("env", None) or _env(), preexec_fn=_limit_memory, **kw)
    return p.returncode, p.stderr


def one_error_line(err):
    """The single line a refused command prints (no traceback, nothing else)."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert "Traceback" not in err and len(lines) == 1, err
    return lines[0]


@pytest.fixture
def prog(tmp_path):
    p = tmp_path / "p.rl"
    p.write_text(SHORT)
    return p


def _char_device(path):
    """A character device node like /dev/null (root only), else None."""
    try:
        os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    except (PermissionError, OSError):
        return None
    return path


# ----------------------------------------------------------------------------- item 8: outputs
def test_an_output_that_is_a_fifo_or_a_device_is_refused_before_motion_and_kept(tmp_path, prog):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    node = _char_device(tmp_path / "null")
    plots = tmp_path / "plots"
    plots.mkdir()
    os.mkfifo(plots / "fig5_qp_time.png")
    out = tmp_path / "out"
    out.mkdir()
    os.mkfifo(out / "sweep.json")
    cases = [("--log", ["run", prog, "--no-camera", "--quiet", "--log", fifo]),
             ("--summary", ["run", prog, "--no-camera", "--quiet", "--summary", fifo]),
             ("--video", ["run", prog, "--no-camera", "--quiet", "--video", fifo]),
             ("--plot", ["run", prog, "--no-camera", "--quiet", "--plot", plots]),
             ("--out", ["sweep", prog, "--scenario", SCENARIO, "--trials", "1", "--out", out])]
    if node is not None:
        cases.append(("--log", ["run", prog, "--no-camera", "--quiet", "--log", node]))
    for option, argv in cases:
        code, err = rlang(*argv, timeout=120)
        line = one_error_line(err)
        assert code == 2 and option in line and "an output must be a regular file or not exist yet" in line, line
    assert stat.S_ISFIFO(fifo.stat().st_mode) and stat.S_ISFIFO((plots / "fig5_qp_time.png").stat().st_mode)
    assert stat.S_ISFIFO((out / "sweep.json").stat().st_mode)
    if node is not None:
        assert stat.S_ISCHR(node.stat().st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["p.rl", "fifo", "plots", "out"]
                                                                 + (["null"] if node else []))


def test_the_atomic_writer_never_renames_over_a_fifo(tmp_path):
    """The library's own writes (rl.run(log_path=...), RunResult.save) refuse it too."""
    from reactive_lang.runtime.log import OutputWriteError, write_json

    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    with pytest.raises(OutputWriteError, match="fifo: is a FIFO"):
        write_json(fifo, {"a": 1})
    assert stat.S_ISFIFO(fifo.stat().st_mode) and [p.name for p in tmp_path.iterdir()] == ["fifo"]


def test_a_video_with_an_unknown_extension_is_refused_before_motion(tmp_path, prog):
    code, err = rlang("run", prog, "--no-camera", "--quiet", "--video", tmp_path / "out.txt",
                      "--log", tmp_path / "l.npz", timeout=120)
    line = one_error_line(err)
    assert code == 2 and "--video" in line and ".mp4" in line
    assert not (tmp_path / "out.txt").exists() and not (tmp_path / "l.npz").exists()


# ----------------------------------------------------------------------------- item 9: a full disk
@pytest.fixture
def small_disk(tmp_path):
    """A 200 kB tmpfs (root only)."""
    disk = tmp_path / "disk"
    disk.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=200k", "tmpfs", str(disk)],
                      capture_output=True).returncode != 0:
        pytest.skip("mounting a tmpfs needs root")
    yield disk
    subprocess.run(["umount", str(disk)], check=True)


def test_a_full_disk_keeps_the_summary_and_the_old_log_and_says_so_in_one_line(small_disk, tmp_path):
    prog = tmp_path / "p.rl"
    prog.write_text("MoveTo pose(0.40, 0.05, 0.35);\nMoveTo pose(0.45, -0.1, 0.3);\n")
    log, summary = small_disk / "log.npz", small_disk / "summary.json"
    old = os.urandom(150_000)  # the previous log: the 50 kB left take a summary, not a new log
    log.write_bytes(old)
    code, err = rlang("run", prog, "--no-camera", "--quiet", "--log", log, "--summary", summary)
    line = one_error_line(err)
    assert code == 1 and line == f"rlang run: error: cannot write {log}: No space left on device"
    s = json.loads(summary.read_text())
    assert s["status"] == "completed" and s["cycles"] > 300
    assert log.read_bytes() == old
    assert sorted(p.name for p in small_disk.iterdir()) == ["log.npz", "summary.json"]  # no .tmp left


# ----------------------------------------------------------------------------- items 12, 13: signals
def _wait_for_rlang_code(p):
    """Until the process runs rlang's first line (the package catches SIGHUP from then on, see
    cli/early.py): before it, the interpreter is still starting (``site``), beyond our reach."""
    deadline = time.monotonic() + 60
    while p.poll() is None:
        assert time.monotonic() < deadline, "rlang never installed its start-up signal handlers"
        caught = next(ln for ln in Path(f"/proc/{p.pid}/status").read_text().splitlines() if ln.startswith("SigCgt"))
        if int(caught.split()[1], 16) & (1 << (signal.SIGHUP - 1)):
            return
        time.sleep(0.005)


def _signalled(tmp_path, delay, signum, source=LONG):
    """``rlang run`` a program, ``signum`` ``delay`` s after rlang's first line ran: (exit code,
    stderr, seconds it took after the signal, the summary or None)."""
    prog = tmp_path / "long.rl"
    prog.write_text(source)
    log, summary = tmp_path / f"l{delay}.npz", tmp_path / f"s{delay}.json"
    p = subprocess.Popen([RLANG, "run", str(prog), "--no-camera", "--quiet", "--log", str(log),
                          "--summary", str(summary)], stderr=subprocess.PIPE, stdout=subprocess.DEVNULL,
                         text=True, env=_env(), preexec_fn=_limit_memory)
    _wait_for_rlang_code(p)
    time.sleep(delay)
    p.send_signal(signum)
    t0 = time.monotonic()
    try:
        _, err = p.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        p.kill()
        pytest.fail(f"{signal.Signals(signum).name} at {delay} s: the run went on")
    took = time.monotonic() - t0
    return p.returncode, err, took, json.loads(summary.read_text()) if summary.exists() else None


@pytest.fixture(scope="module")
def startup_s(tmp_path_factory):
    """``_start_up_seconds``, measured once for the signal tests of this module (they run one
    after the other, so the load it measures is the same)."""
    return _start_up_seconds(tmp_path_factory.mktemp("startup"))


def _start_up_seconds(tmp_path):
    """Wall time of a whole short run: the start-up on this machine now, and a little more."""
    prog = tmp_path / "short.rl"
    prog.write_text(SHORT)
    t0 = time.monotonic()
    assert rlang("run", prog, "--no-camera", "--quiet", "--log", tmp_path / "w.npz",
                 "--summary", tmp_path / "w.json")[0] == 0
    return time.monotonic() - t0


def test_ctrl_c_at_any_moment_of_start_up_exits_130_without_a_traceback(tmp_path, startup_s):
    """Issue 23 item 12: a traceback in the first second, a lost Ctrl-C after it (the run went on,
    exit 0).  From the package's first import to the motion, every delay ends with 130 and one line."""
    startup = startup_s
    delays = sorted({0.0, 0.05, 0.2, 0.5, 0.8, 1.0, 1.1, 1.2, 1.25, 1.6, 2.2, 3.0,
                     *np.linspace(3.5, startup + 1, 5).round(2)})
    for delay in delays:
        code, err, took, summary = _signalled(tmp_path, float(delay), signal.SIGINT)
        assert code == 130 and "Traceback" not in err and len(err.strip().splitlines()) == 1, (delay, err)
        if summary is not None:  # it came during motion: the arm braked, the files are written
            assert "interrupted" in summary["reason"], delay


@pytest.mark.parametrize("signum, code", [(signal.SIGHUP, 129), (signal.SIGTERM, 143)])
def test_a_closed_terminal_ends_a_run_like_sigterm_with_log_and_summary(tmp_path, startup_s, signum, code):
    """Issue 23 item 13: SIGHUP killed the run at once, without log or summary."""
    delay = startup_s + 4.0  # in motion: the long program moves for minutes
    got, err, took, summary = _signalled(tmp_path, delay, signum)
    assert got == code and "Traceback" not in err, err
    assert summary is not None and summary["status"] == "failed", err
    assert "interrupted: arm brought to rest" in summary["reason"] and summary["sim_time_s"] < 290
    a = np.load(tmp_path / f"l{delay}.npz")
    assert len(a["t"]) == summary["cycles"] and np.linalg.norm(a["qd"][-1]) < 1e-2


# ----------------------------------------------------------------------------- item 14: endless inputs
@pytest.mark.parametrize("role", ["program", "scenario", "profile", "friction"])
def test_endless_and_blocking_inputs_are_refused_with_one_located_line(tmp_path, prog, role):
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    big = tmp_path / "big.toml"
    big.write_bytes(b"# " + b"x" * (5 << 20) + b"\n")
    for bad, why in (("/dev/zero", "it is a character device"), (fifo, "it is a FIFO"),
                     (big, "larger than 4194304 bytes")):
        argv = {"program": ["run", bad, "--no-camera", "--quiet"], "scenario": ["check", prog, "--scenario", bad],
                "profile": ["check", prog, "--robot", bad],
                "friction": ["run", prog, "--no-camera", "--quiet", "--friction", bad]}[role]
        t0 = time.monotonic()
        code, err = rlang(*argv, timeout=120)
        line = one_error_line(err)
        assert code == 2 and str(bad) in line and why in line, line
        assert time.monotonic() - t0 < 60


def test_one_reader_for_every_input():
    from reactive_lang.inputs import InputError, read_text

    with pytest.raises(InputError, match="larger than 10 bytes"):
        read_text(__file__, "program", max_bytes=10)
    assert read_text(__file__, "program").startswith('"""Issue 23')


# ----------------------------------------------------------------------------- item 17: campaign sizes
def test_campaign_and_bench_sizes_are_bounded_with_a_clear_message(tmp_path, prog):
    out = tmp_path / "o"
    for argv, words in ((["sweep", prog, "--scenario", SCENARIO, "--trials", "1000000000", "--out", out],
                         "at most 1000000 in one campaign"),
                        (["sweep", prog, "--scenario", SCENARIO, "--trials", "2", "--jobs", "400", "--out", out],
                         "400 jobs: at most"),
                        (["bench", "--cycles", "1000000000"], "--cycles 1000000000: give 100 to 1000000")):
        t0 = time.monotonic()
        code, err = rlang(*argv, timeout=120)
        assert code == 2 and words in one_error_line(err)
        assert time.monotonic() - t0 < 60
    assert not out.exists()


@pytest.mark.parametrize("signum, code, jobs", [(signal.SIGINT, 130, 2), (signal.SIGTERM, 143, 2),
                                                 (signal.SIGINT, 130, 1)])
def test_an_interrupted_sweep_keeps_its_finished_trials_marked_partial(tmp_path, prog, signum, code, jobs):
    """In worker processes or in this one (where a run turns Ctrl-C into an interrupted trial)."""
    out = tmp_path / "o"
    p = subprocess.Popen([RLANG, "sweep", str(prog), "--scenario", SCENARIO, "--trials", "40", "--jobs", str(jobs),
                          "--out", str(out), "--keep-logs"], stderr=subprocess.PIPE, stdout=subprocess.DEVNULL,
                         text=True, env=_env(), preexec_fn=_limit_memory)
    deadline = time.monotonic() + 400
    while not list(out.glob("trial-*.npz")):  # a worker writes its trial's log as it finishes
        assert p.poll() is None and time.monotonic() < deadline, p.stderr.read()
        time.sleep(0.2)
    time.sleep(0.5)
    p.send_signal(signum)
    _, err = p.communicate(timeout=60)  # the workers are stopped, not waited for
    assert p.returncode == code and "Traceback" not in err, err
    data = json.loads((out / "sweep.json").read_text())
    assert data["totals"]["partial"] is True and 1 <= data["totals"]["trials"] == len(data["trials"]) < 40
    assert all(t["status"] != "crashed" and "interrupted" not in str(t["reason"]) for t in data["trials"])
    assert (out / "sweep.csv").read_text().count("\n") == len(data["trials"]) + 1
    assert f"kept the {len(data['trials'])} finished trial(s)" in err


# ----------------------------------------------------------------------------- item 18 (parts)
def test_ast_into_a_closed_pipe_ends_quietly(tmp_path):
    prog = tmp_path / "big.rl"
    prog.write_text("Wait 1s;\n" * 5000)  # an AST far larger than a pipe's buffer
    p = subprocess.Popen([RLANG, "ast", str(prog)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=_env())
    assert p.stdout.read(100).startswith(b"{")
    p.stdout.close()  # as `| head -c 100` does
    err = p.stderr.read().decode()
    assert p.wait(timeout=60) == 141 and "Traceback" not in err, err
    assert "stdout was closed" in one_error_line(err)


def test_a_script_without_a_main_guard_can_sweep_in_parallel(tmp_path):
    script = tmp_path / "campaign.py"
    script.write_text(textwrap.dedent(f"""\
        import reactive_lang as rl
        prog = rl.compile({SHORT!r})
        rows = rl.sweep(prog, {SCENARIO!r}, trials=2, jobs=2)
        print([str(r["status"]) for r in rows])
        """))
    p = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=600, env=_env(),
                       cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "['completed', 'completed']", p.stdout + p.stderr


def test_camera_less_trials_have_every_contract_key():
    from reactive_lang.runtime.sweep import run_sweep
    from reactive_lang.sim.scenario import load_scenario

    rows = run_sweep(SHORT, "p.rl", load_scenario(SCENARIO), 1, 0, 1, False, None)["trials"]
    assert {"feature_error_px", "within_bounds", "occluded_s"} <= set(rows[0])
    assert rows[0]["feature_error_px"] is None and rows[0]["within_bounds"] is None and rows[0]["occluded_s"] is None


# ----------------------------------------------------------------------------- newcomer items
def test_a_cold_first_run_says_it_compiles_and_logs_what_a_warm_run_logs(tmp_path, prog, monkeypatch):
    """With an empty numba cache: one line on stderr (redirected to a file); the kernels compile in
    the background while their Python source serves the cycles (warm-up, kept out of the summary's
    cycle statistics), and the log is the warm run's bit for bit.  The warm run (once the
    background compile has ended) says nothing."""
    from reactive_lang import jit

    cache = tmp_path / "numba-cache"
    env = _env(NUMBA_CACHE_DIR=str(cache))
    env.pop("RLANG_JIT", None)  # as a user runs it (the suite compiles in the foreground)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(cache))
    runs = []
    for name in ("cold", "warm"):
        with open(tmp_path / f"{name}.err", "w") as err:
            p = subprocess.run([RLANG, "run", str(prog), "--no-camera", "--quiet", "--log", str(tmp_path / f"{name}.npz"),
                                "--summary", str(tmp_path / f"{name}.json")], stdout=subprocess.DEVNULL, stderr=err,
                               env=env, timeout=900)
        assert p.returncode == 0
        assert jit.wait_compiled(900)
        runs.append(((tmp_path / f"{name}.err").read_text(), json.loads((tmp_path / f"{name}.json").read_text()),
                     np.load(tmp_path / f"{name}.npz")))
    (cold_err, cold, cold_log), (warm_err, warm, warm_log) = runs
    assert cold_err.splitlines() == [jit.NOTICE]
    assert warm_err == ""
    assert cold_log.files == warm_log.files
    for key in cold_log.files:
        if not key.endswith("_us"):  # timings
            assert np.array_equal(cold_log[key], warm_log[key], equal_nan=cold_log[key].dtype.kind == "f"), key
    assert cold["warmup_cycles"] > warm["warmup_cycles"] >= 1
