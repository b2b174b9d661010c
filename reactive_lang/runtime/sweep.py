"""``rlang sweep``: a Monte Carlo robustness campaign over randomised scenarios.

Each trial perturbs the scenario within the declared uncertainty (push magnitude, direction,
start and duration; pixel noise and latency; plant friction; the ball's position and every
object's, ``runtime/jitter.py``), runs the
program headless in its own process, and reduces its log to the worst margin of every constraint,
and to a task's outcomes: grasps that failed, objects dropped, and the least distance between the
arm and the scene's obstacles, recomputed by MuJoCo from the logged joints.
Trials are deterministic per seed; one that crashes is reported with its error, never lost.
"""

from __future__ import annotations

import itertools
import math
import multiprocessing
import os
import signal
import sys
import traceback
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from reactive_lang.runtime.jitter import POSITION_JITTER_M, jitter_objects
from reactive_lang.runtime.recorder import limit_ratios, wall_margins
from reactive_lang.sim.scenario import Push, Scenario


@dataclass(frozen=True)
class TrialSpec:
    """One trial: the program text, the base scenario, its seed and the run options.

    ``robot`` is a built-in robot's name or a profile's path (it pickles; the worker loads it),
    None for the scenario's ``[robot]``, else the project's own arm.
    """

    source: str
    file: str
    scenario: Scenario
    seed: int
    nominal: bool
    keep_log: str | None = None
    robot: str | None = None


def perturb(base: Scenario, seed: int) -> Scenario:
    """The base scenario with every random element drawn for this seed: the ball's and the pushes'
    from ``default_rng(seed)``, the ``[[object]]`` entries' positions from a stream of their own
    (`jitter_objects`: a scene with only the ball draws what it drew before objects were jittered)."""
    rng = np.random.default_rng(seed)
    pushes = []
    for p in base.pushes:
        f = np.asarray(p.force, float)
        horizontal = np.hypot(f[0], f[1])
        angle = math.atan2(f[1], f[0]) + rng.uniform(-math.radians(20), math.radians(20))
        mag = rng.uniform(0.7, 1.3)
        force = (mag * horizontal * math.cos(angle), mag * horizontal * math.sin(angle), mag * f[2])
        pushes.append(Push(start=max(0.0, p.start + rng.uniform(-0.1, 0.3)),
                           duration=max(0.1, p.duration * rng.uniform(0.75, 1.25)), force=force,
                           torque=p.torque, site=p.site, body=p.body))
    ball = tuple(np.asarray(base.ball_pos) + np.append(rng.uniform(-POSITION_JITTER_M, POSITION_JITTER_M, 2), 0.0))
    return base.with_(
        seed=seed, pushes=tuple(pushes), ball_pos=ball, objects=jitter_objects(base, ball, seed),
        pixel_noise_px=float(rng.uniform(0.0, 1.5)),
        camera_latency_s=float(rng.uniform(0.03, 0.06)),
        friction_scale=float(base.friction_scale * rng.uniform(0.8, 1.2)),
    )


def margins_from_log(a: dict, walls, limits, feature_bound_px: float | None = None) -> dict:
    """Worst margins of a run from its log (SI units; negative = violated).

    With ``feature_bound_px`` (the program's declared feature uncertainty Δ) it also says whether
    the trial stayed within the declared bounds: ``feature_error_px`` is the largest error of the
    constrained features, the four edges of the ball's silhouette (estimated - true, so both the
    centre's and the distance's errors count), while the visibility constraint was active, up to
    the first cycle the ball left the image (after that the estimate is meaningless);
    ``within_bounds`` is that error <= Δ.  ``occluded_s``: time the arm itself hid the ball (true line of sight) while
    the constraint was active.  The three are None when no visibility constraint was active (no
    ``\\visibility`` statement, a camera-less trial).
    """
    out = dict(wall_margins(a, walls))
    active = a["visibility_active"] == 1
    out["image_px"] = float(np.min(a["image_margin_true_px"][active])) if np.any(active) else None
    # every row has the three keys; None where they mean nothing (no visibility constraint held)
    out.update(feature_error_px=None, within_bounds=None, occluded_s=None)
    if feature_bound_px is not None and np.any(active):
        outside = np.flatnonzero(active & (a["image_margin_true_px"] < 0))
        upto = outside[0] if len(outside) else len(active)
        err = np.abs(a["silhouette"][:upto] - a["silhouette_true"][:upto]).max(axis=1)
        err = err[active[:upto] & np.isfinite(err)]
        out["feature_error_px"] = float(err.max()) if len(err) else None
        out["within_bounds"] = bool(len(err) and err.max() <= feature_bound_px)
        occluded = a["ball_occluded_true"] == 1
        dt = float(np.median(np.diff(a["t"]))) if len(a["t"]) > 1 else 0.0
        out["occluded_s"] = float(np.sum(occluded & active) * dt)
    ratios = limit_ratios(a, limits)
    out.update({k: ratios[k] for k in ("joint_position_ratio", "joint_velocity_ratio", "torque_ratio")})
    return out


#: A trial's obstacle distance is recomputed every this many logged rows (40 ms), and at the last.
GAP_STRIDE = 10


def obstacle_gap(a: dict, spec, obstacles) -> float | None:
    """The least distance between any geom of the arm (its fingers at the logged opening) and any
    obstacle, over a run's logged joints, by MuJoCo's own distance (``mj_geomDistance``) on the
    plant's model, every ``GAP_STRIDE`` rows and the last [m]; negative: they interpenetrated (a
    collision); None for a scene without obstacles.

    Args:
        a: the run's log (``q`` (K, n) [rad], ``gripper_width`` (K,) [m] where there is one).
        spec: the robot (``RobotSpec``).
        obstacles: the scene's obstacles (``robot.geometry.Obstacle``).
    """
    if not obstacles or len(a["t"]) == 0:
        return None
    from reactive_lang.mjgl import mujoco
    from reactive_lang.sim.world import plant_model

    m = plant_model(spec, objects=(), obstacles=tuple(obstacles))
    d = mujoco.MjData(m)
    posts = [m.geom(f"obstacle:{o.name}").id for o in obstacles]
    arm = [g for g in range(m.ngeom) if m.geom_contype[g] != 0 and m.geom_bodyid[g] != 0 and g not in posts]
    fingers = ([m.joint(j).qposadr[0] for j in spec.gripper.joints]
               if spec.gripper is not None and spec.gripper.actuated and "gripper_width" in a else [])
    rows = sorted({*range(0, len(a["t"]), GAP_STRIDE), len(a["t"]) - 1})
    worst = math.inf
    for k in rows:
        q = a["q"][k]
        d.qpos[: len(q)] = q
        for adr in fingers:  # each finger half the opening
            d.qpos[adr] = 0.5 * float(a["gripper_width"][k])
        mujoco.mj_kinematics(m, d)
        worst = min(worst, min(mujoco.mj_geomDistance(m, d, g, p, 1.0, None) for g in arm for p in posts))
    return float(worst)


def task_outcomes(result, events: list[dict], a: dict, spec, obstacles) -> dict:
    """A trial's task outcomes: ``grasp_failed`` (a ``Grasp`` did not complete), ``drops`` (the
    ``drop`` events: a held object slipped out) and ``obstacle_gap_m`` (`obstacle_gap`)."""
    return {"grasp_failed": any(s.kind == "Grasp" and s.status != "completed" for s in result.statements),
            "drops": sum(1 for e in events if e["kind"] == "drop"),
            "obstacle_gap_m": obstacle_gap(a, spec, obstacles)}


def run_trial(spec: TrialSpec) -> dict:
    """Run one trial; never raises (a crash becomes status ``crashed``)."""
    try:
        from reactive_lang.runtime.log import write_npz
        from reactive_lang.robot.profile import load_robot
        from reactive_lang.runtime.session import RunOptions, Session

        robot = load_robot(spec.robot) if spec.robot is not None else None
        scenario = perturb(spec.scenario, spec.seed)
        session = Session(scenario, RunOptions(nominal=spec.nominal, robot=robot))
        program = session.load(spec.source, spec.file)
        result = session.run_program(program)
        arrays = session.arrays()
        walls = [w for st in program.statements for w in st.walls if w.base is None]  # (measured: placed per run)
        bounds = [st.visibility.unc_px for st in program.statements if st.visibility is not None]
        row = {"seed": spec.seed, "status": result.status, "reason": result.reason,
               **margins_from_log(arrays, walls, session.robot.limits,
                                  (0.0 if spec.nominal else min(bounds)) if bounds else None),
               **task_outcomes(result, session.recorder.events, arrays, session.spec, scenario.obstacles)}
        if spec.keep_log:
            write_npz(spec.keep_log, arrays)
        session.close()
        return row
    except Exception as exc:  # the campaign reports a crashed trial instead of losing it
        return {"seed": spec.seed, "status": "crashed", "reason": f"{type(exc).__name__}: {exc}",
                "traceback": traceback.format_exc(limit=4)}


def totals(trials: list[dict], partial: bool = False) -> dict:
    """The campaign's counts (``sweep.json``'s ``totals``); ``partial``: the campaign was ended
    (Ctrl-C, SIGTERM) before every trial had run, and these are the trials that finished."""
    n = len(trials)

    def count(pred):
        return sum(1 for t in trials if pred(t))

    def neg(key):
        return count(lambda t: t.get(key) is not None and t[key] < 0)

    return {
        "trials": n,
        "partial": partial,
        "completed": count(lambda t: t["status"] == "completed"),
        "crashed": count(lambda t: t["status"] == "crashed"),
        "success_rate": count(lambda t: t["status"] == "completed") / n if n else 0.0,
        "visibility_lost": count(lambda t: "visibility lost" in t.get("reason", "")),
        # lost while the arm itself hid the ball (its true projection inside the image)
        "visibility_lost_occluded": count(lambda t: "visibility lost" in t.get("reason", "")
                                          and (t.get("occluded_s") or 0) > 0 and (t.get("image_px") or 0) >= 0),
        # the declared bounds: trials whose feature error stayed within Δ, and how they fared
        "within_bounds": count(lambda t: t.get("within_bounds")),
        "within_bounds_visibility_kept": count(lambda t: t.get("within_bounds")
                                               and "visibility lost" not in t.get("reason", "")
                                               and (t.get("image_px") is None or t["image_px"] >= 0)),
        # a task's: trials whose grasp failed, and whose held object slipped out
        "grasp_failed": count(lambda t: t.get("grasp_failed")),
        "dropped": count(lambda t: (t.get("drops") or 0) > 0),
        "violations": {
            "wall_tcp": neg("wall_tcp_m"), "wall_elbow": neg("wall_elbow_m"), "image": neg("image_px"),
            "obstacle": neg("obstacle_gap_m"),
            "joint_position": count(lambda t: t.get("joint_position_ratio", 0) > 1.0),
            "joint_velocity": count(lambda t: t.get("joint_velocity_ratio", 0) > 1.0 + 1e-9),
            "torque": count(lambda t: t.get("torque_ratio", 0) > 1.0 + 1e-9),
        },
    }


EXECUTORS = ("local", "dask")
#: The most trials of one campaign: each row stays in memory for the totals and sweep.json.
MAX_TRIALS = 1_000_000


def max_jobs() -> int:
    """The most local worker processes: this machine's CPUs available to the process (each worker
    holds its own simulator, about 200 MB; more workers than CPUs only cost memory)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def campaign_problem(trials: int, jobs: int, executor: str = "local") -> str | None:
    """Why a campaign of ``trials`` on ``jobs`` local processes is refused, or None."""
    if trials < 1 or jobs < 1:
        return "trials and jobs must be >= 1"
    if trials > MAX_TRIALS:
        return f"{trials} trials: at most {MAX_TRIALS} in one campaign (split it over seeds)"
    if executor == "local" and jobs > max_jobs():
        return (f"{jobs} jobs: at most {max_jobs()}, the CPUs of this machine (each worker holds "
                f"its own simulator, about 200 MB)")
    return None


def _specs(source, file, scenario, trials, seed, nominal, out_dir, keep_logs, robot) -> Iterator[TrialSpec]:
    """The trials, one at a time (a campaign of a million trials is never built up front)."""
    for i in range(trials):
        keep = str(out_dir / f"trial-{seed + i}.npz") if (keep_logs and out_dir) else None
        yield TrialSpec(source, file, scenario, seed + i, nominal, keep, robot)


def run_sweep(source: str, file: str, scenario: Scenario, trials: int, seed: int, jobs: int, nominal: bool,
              out_dir: Path | None, keep_logs: bool = False,
              progress: Callable[[dict], None] | None = None, executor: str = "local",
              scheduler: str | None = None, robot: str | None = None) -> dict:
    """Run the campaign on ``robot`` (a name or a profile's path; None: the scenario's robot, else
    the project's own arm): trials in parallel processes (``jobs``), in-process (``jobs == 1``), or on
    a dask.distributed cluster (``executor="dask"``, ``scheduler`` its address; the ``cluster``
    extra).  Each trial depends on its seed alone, so every executor gives the same rows.  Trials
    are handed out as workers free up (at most two per worker waiting), never all at once.

    Raises:
        ValueError: ``seed`` negative (numpy's generators refuse it: every trial would crash), or
            a campaign `campaign_problem` refuses.
    """
    if seed < 0:
        raise ValueError(f"the first seed must be a non-negative integer, got {seed}")
    problem = campaign_problem(trials, jobs, executor)
    if problem:
        raise ValueError(problem)
    specs = _specs(source, file, scenario, trials, seed, nominal, out_dir, keep_logs, robot)
    rows: list[dict] = []
    if executor == "dask":
        rows = _run_dask(list(specs), scheduler, progress)
    elif jobs <= 1:
        for spec in specs:
            rows.append(run_trial(spec))
            if progress:
                progress(rows[-1])
    else:
        rows = _run_local(specs, jobs, progress)
    rows.sort(key=lambda r: r["seed"])
    return {"trials": rows, "totals": totals(rows)}


def _worker_init() -> None:
    """A worker leaves Ctrl-C and a closed terminal (sent to the whole process group) to the
    parent, which ends the campaign and stops the workers itself; it says when it compiles the
    kernels (its stderr is the parent's)."""
    from reactive_lang.runtime.kernels import announce_compiles

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
    announce_compiles()


@contextmanager
def _main_module_hidden():
    """Start worker processes without re-running the user's ``__main__``.

    A spawned process first imports the parent's main script again; a script that calls
    ``rl.sweep(jobs=2)`` without ``if __name__ == "__main__":`` then starts a sweep inside every
    worker, and every trial crashed.  The workers run only this module's `run_trial` on specs
    of this package, so they need nothing of ``__main__``: while they start, its file and spec
    are hidden from multiprocessing (as for an interactive session), then put back.
    """
    main = sys.modules.get("__main__")
    saved = {k: main.__dict__[k] for k in ("__file__", "__spec__") if main is not None and k in main.__dict__}
    try:
        if main is not None:
            main.__dict__.pop("__file__", None)
            main.__spec__ = None
        yield
    finally:
        if main is not None:
            main.__dict__.update(saved)
            if "__spec__" not in saved:
                del main.__spec__


def _run_local(specs: Iterator[TrialSpec], jobs: int, progress) -> list[dict]:
    """The trials on ``jobs`` local processes, fed as they free up; a worker that dies is a
    ``crashed`` row (and a fresh pool takes the trials after it).  An exception here (Ctrl-C,
    SIGTERM) cancels what is queued and stops the workers at once; the rows already given to
    ``progress`` are the finished trials."""
    # spawn, not fork: a forked child inherits the parent's GL context and library threads
    # (numba, OpenGL), which can deadlock it
    context = multiprocessing.get_context("spawn")
    pools: list[ProcessPoolExecutor] = []
    rows: list[dict] = []
    pending: dict = {}

    def submit(batch) -> None:
        for spec in batch:
            if not pools or getattr(pools[-1], "_broken", False):
                pools.append(ProcessPoolExecutor(max_workers=jobs, mp_context=context, initializer=_worker_init))
            with _main_module_hidden():  # a pool starts its workers during its first submissions
                pending[pools[-1].submit(run_trial, spec)] = spec

    try:
        submit(itertools.islice(specs, 2 * jobs))
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            finished = {fut: pending.pop(fut) for fut in done}
            rows += _collect(finished, finished, progress, "worker died")
            submit(itertools.islice(specs, len(done)))
    except BaseException:
        for pool in pools:
            workers = list((getattr(pool, "_processes", None) or {}).values())  # shutdown forgets them
            pool.shutdown(wait=False, cancel_futures=True)
            for proc in workers:  # stop the running trials now
                proc.terminate()
        raise
    for pool in pools:
        pool.shutdown(wait=True)
    return rows


def _run_dask(specs: list[TrialSpec], scheduler: str | None, progress) -> list[dict]:
    """The trials as dask tasks on the cluster at ``scheduler``; a lost task is reported, not lost."""
    try:
        from distributed import Client, as_completed as dask_completed
    except ImportError:
        raise RuntimeError("the dask executor needs the cluster extra: pip install -e \".[cluster]\"") from None
    if not scheduler:
        raise RuntimeError("the dask executor needs --scheduler ADDRESS (e.g. tcp://10.0.0.5:8786)")
    with Client(scheduler) as client:
        futures = {client.submit(run_trial, s, pure=False): s for s in specs}
        return _collect(dask_completed(list(futures)), futures, progress, "dask task failed")


def _collect(done, futures: dict, progress, failure: str) -> list[dict]:
    """Rows of finished futures (``done`` in completion order; ``futures`` maps each to its spec);
    a future whose worker died becomes a ``crashed`` row instead of being lost."""
    rows = []
    for fut in done:
        try:
            row = fut.result()
        except Exception as exc:
            row = {"seed": futures[fut].seed, "status": "crashed", "reason": f"{failure}: {exc}"}
        rows.append(row)
        if progress:
            progress(row)
    return rows
