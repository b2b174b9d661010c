"""Which numba kernels pay: each kernel the control loop calls from Python, timed against plain
implementations on inputs recorded from real runs (docs/performance.md, "Which kernels pay").

Run: ``python benchmarks/bench_kernels.py [--calls N]`` from the repository root.

1. Three programs run in the simulator with every kernel's Python call site wrapped to record its
   arguments: ``rlang bench``'s program (walls, camera off), ``programs/paper_grasp.rl`` (the
   camera's visibility and line-of-sight rows) and ``programs/wait_compliant.rl`` (admittance,
   the observer's force).  Up to N calls per kernel are kept, spread over the runs.
2. Each kernel is timed on those calls (one call per timing, median over all, in alternating
   blocks so both see the same machine) three ways, in the same run:
   - ``numba``: the kernel as the code calls it;
   - ``python``: the kernel's own source run by the interpreter (``py_func``), with every kernel
     it calls also interpreted: the plain-Python implementation;
   - ``numpy``: an idiomatic vectorised numpy version, written here for the kernels whose work is
     a few array operations (the plausible alternative).
   Every plain version's outputs (return value and out-arrays) are checked against the kernel's
   on every recorded call (to 1e-9 relative: BLAS and libm may round differently).
3. A kernel pays when the faster plain version is at least ``PAYS`` (1.2) times slower.

Kernels called only from other kernels (``bounds.bound_kernel``/``upper_kernel``/
``velocity_kernel``/``_offset_kernel``/``_tightening_kernel``, ``redundancy._det``,
``sight._closest``/``sight_kinematics``, ``visibility.edge_kinematics``, ``friction.bounds_into``
inside ``model._finish``) cannot be plain while their callers are compiled: they are part of their
callers' figures.  The camera's and the vision module's kernels (``vision/``, ``linalg.py``) are
outside the control loop's rows and not listed.
"""

from __future__ import annotations

import argparse
import copy
import os
import re
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ["RLANG_JIT"] = "sync"  # the kernels compile here: the compiled code is timed, never the source

from reactive_lang.control import admittance, bounds, controller, otg, redundancy  # noqa: E402
from reactive_lang.control.constraints import sight, task_limits, visibility, wall  # noqa: E402
from reactive_lang.robot import friction, model, observer  # noqa: E402
from reactive_lang.runtime.bench import DEFAULT_PROGRAM  # noqa: E402
from reactive_lang.runtime.session import RunOptions, Session  # noqa: E402
from reactive_lang.sim import world  # noqa: E402
from reactive_lang.sim.scenario import load_scenario  # noqa: E402
from reactive_lang.vision import interaction  # noqa: E402

PAYS = 1.2

#: (module, kernel name, where the loop calls it): every kernel called from Python per cycle.
KERNELS = [
    (model, "_finish", "snapshot, twice a cycle"),
    (controller, "_all_finite", "controller: input check"),
    (controller, "_task_kernel", "controller: task state"),
    (otg, "_to_path_frame", "otg: path frame in"),
    (otg, "_from_path_frame", "otg: path frame out"),
    (bounds, "_joint_kernel", "rows: joint box (nominal state)"),
    (bounds, "_joint_kernel_tracked", "rows: joint box (commanded + real)"),
    (task_limits, "_velocity_rows", "rows: task velocity"),
    (task_limits, "_acceleration_rows", "rows: task acceleration"),
    (wall, "_wall_rows", "rows: walls"),
    (visibility, "_visibility_rows", "rows: visibility (camera)"),
    (sight, "_sight_rows", "rows: line of sight (camera)"),
    (controller, "_cost_kernel", "rows: cost"),
    (redundancy, "_null_space", "stage 2: null space"),
    (redundancy, "_scalar_stage2", "stage 2: closed form"),
    (controller, "_command_kernel", "command (9)"),
    (admittance, "_reconcile", "admittance anti-windup"),
    (observer, "_damped_force", "observer: TCP force"),
    (world, "_axis_ctrl", "simulator: axis PD, 4 substeps"),
    (world, "_add_applied", "simulator: applied torque, 4 substeps"),
]
#: Modules whose compiled kernels the plain-Python runs replace by their interpreted source.
KERNEL_MODULES = (model, friction, controller, otg, bounds, task_limits, wall, visibility, sight, redundancy,
                  admittance, observer, world, interaction)


# ----------------------------------------------------------------------------- numpy versions
def np_all_finite(q, qd, mass, torque, other):
    return bool(np.isfinite(q.sum() + qd.sum() + mass.sum() + torque.sum() + other.sum()))


def np_acceleration_rows(jac, jdqd, xdd_max, E, lo, hi):
    E[:] = jac
    np.subtract(-xdd_max, jdqd, out=lo)
    np.subtract(xdd_max, jdqd, out=hi)


def np_velocity_rows(jac, jdqd, qd, T, xd_max, brake_acc, E, lo, hi):
    np.multiply(T, jac, out=E)
    xd = T * jdqd + jac @ qd
    slack = T * brake_acc
    np.minimum(-xd_max - xd, slack, out=lo)
    np.maximum(xd_max - xd, -slack, out=hi)


def np_cost_kernel(x, xd, jdqd, ref_pos, ref_vel, J, T, wp, wv, damping, H, f):
    scale = 0.25 * T * T * wp + wv
    g = (0.5 * wp * (x + T * xd + 0.5 * T * T * jdqd - ref_pos) + wv * (xd + T * jdqd - ref_vel) / T) / scale
    np.matmul(J.T, J, out=H)
    H[np.diag_indices_from(H)] += damping
    np.matmul(J.T, g, out=f)


def np_command_kernel(q, qd, u, mass, bias, friction_, tau_max, jac, jdqd, xd, ref_acc, offset_acc, jerk_step,
                      acc_cap, ref_ok, T):
    q_next = q + T * qd + 0.5 * T * T * u
    qd_next = qd + T * u
    tau = np.clip(bias + friction_ + mass @ u, -tau_max, tau_max)
    achieved = jdqd + jac @ u
    vel_next = xd + T * achieved
    achieved = achieved - offset_acc
    a = np.clip(ref_acc, achieved - jerk_step, achieved + jerk_step) if ref_ok else achieved
    return q_next, qd_next, tau, np.clip(a, -acc_cap, acc_cap), vel_next


def np_reconcile(plan_vel_next, realised_vel, dv, v_max):
    short = realised_vel - (plan_vel_next + dv)
    shrink = np.where(dv > 0, np.clip(short, -dv, 0.0), np.clip(short, 0.0, -dv))
    return dv + shrink, np.clip(plan_vel_next + (short - shrink), -v_max, v_max)


def np_damped_force(J, r, damping):
    return np.linalg.solve(J @ J.T + damping * np.eye(3), J @ r)


def np_axis_ctrl(q_next, qd_next, qdd, tau_ff, rem, kp, kd, position, ctrl):
    if position:
        q_ref = q_next - qd_next * rem + 0.5 * qdd * rem * rem
        qd_ref = qd_next - qdd * rem
        ctrl[:] = tau_ff + kp * q_ref + kd * qd_ref
    else:
        ctrl[:] = tau_ff


def np_add_applied(ctrl, kp, kd, q0, qvel, force, tau_max, position, applied):
    if position:
        pd = np.clip(ctrl - kp * q0 - kd * qvel, -tau_max, tau_max)
        applied += np.where(np.abs(force) < tau_max, pd, force)
    else:
        applied += force


def np_finish(poses, joint_jac, support, upper, qd, viscous, coulomb, band_const, band_visc, v_eps, pos, rot, jac,
              mass, friction_):
    pos[:] = poses[:, :3, 3]
    rot[:] = poses[:, :3, :3]
    lin = joint_jac[None, :3] - np.cross(pos[:, :, None], joint_jac[None, 3:], axis=1)
    full = np.concatenate([lin, np.broadcast_to(joint_jac[3:], lin.shape)], axis=1)
    jac[:] = np.where(support[:, None, :], full, 0.0)
    np.copyto(mass, np.triu(upper) + np.triu(upper, 1).T)
    tau = viscous * qd + coulomb * np.tanh(qd / v_eps)
    half = band_const + band_visc * np.abs(qd)
    friction_[0, 0], friction_[1, 0], friction_[2, 0] = tau, tau - half, tau + half


def np_from_path_frame(sample, target, groups, basis):
    for g in range(groups.shape[0]):
        idx = groups[g]
        sample[:, idx] = 0.0 + sample[:, idx] @ basis[g].T
    sample[0] += target
    return bool(np.isfinite(sample.sum()))


def np_task_kernel(k, pos, rot, target_rot, jac, qd, x, xd):
    R = rot[k] @ target_rot.T
    c = 0.5 * (np.trace(R) - 1.0)
    x[:3] = pos[k]
    np.matmul(jac[k], qd, out=xd)
    if c < -0.98:
        return False
    theta = np.arccos(min(c, 1.0))
    scale = 1.0 + theta * theta / 6.0 if theta < 1e-4 else theta / np.sin(theta)
    x[3:] = 0.5 * scale * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return True


NUMPY = {
    "_all_finite": np_all_finite, "_acceleration_rows": np_acceleration_rows, "_velocity_rows": np_velocity_rows,
    "_cost_kernel": np_cost_kernel, "_command_kernel": np_command_kernel, "_reconcile": np_reconcile,
    "_damped_force": np_damped_force, "_axis_ctrl": np_axis_ctrl, "_add_applied": np_add_applied,
    "_finish": np_finish, "_from_path_frame": np_from_path_frame, "_task_kernel": np_task_kernel,
}


# ----------------------------------------------------------------------------- recording
def _copy(args):
    return tuple(a.copy() if isinstance(a, np.ndarray) else copy.copy(a) for a in args)


def record(calls: int) -> dict[str, list[tuple]]:
    """Run the three programs with every kernel's call site wrapped; up to ``calls`` argument
    tuples per kernel (copies taken before the call)."""
    seen: dict[str, list[tuple]] = {name: [] for _, name, _ in KERNELS}
    originals = []
    for mod, name, _ in KERNELS:
        kernel = getattr(mod, name)
        originals.append((mod, name, kernel))

        def wrapper(*args, _k=kernel, _n=name):
            if len(seen[_n]) < calls:
                seen[_n].append(_copy(args))
            return _k(*args)

        setattr(mod, name, wrapper)
    try:
        runs = [(None, DEFAULT_PROGRAM, RunOptions(camera=False))]
        for stem in ("paper_grasp", "wait_compliant"):
            path = ROOT / "programs" / f"{stem}.rl"
            m = re.search(r"^# scenario: (\S+)", path.read_text(), re.M)
            runs.append((load_scenario(path.parent / m.group(1)) if m else None, path.read_text(), RunOptions()))
        for scenario, text, options in runs:
            session = Session(scenario, options)
            session.run_program(session.load(text, "<bench_kernels>"))
    finally:
        for mod, name, kernel in originals:
            setattr(mod, name, kernel)
    return seen


# ----------------------------------------------------------------------------- timing
class _Interpreted:
    """Within the block, every compiled kernel of ``KERNEL_MODULES`` is its interpreted source
    (so an interpreted kernel calls interpreted kernels); the compiled dispatchers keep their
    compiled code, which resolved its callees when it was compiled."""

    def __enter__(self):
        self.saved = []
        for mod in KERNEL_MODULES:
            for key, val in list(vars(mod).items()):
                if hasattr(val, "py_func") and hasattr(val, "signatures"):
                    self.saved.append((mod, key, val))
                    setattr(mod, key, val.py_func)
        return self

    def __exit__(self, *exc):
        for mod, key, val in self.saved:
            setattr(mod, key, val)


def _outputs(ret, args):
    arrays = [a for a in args if isinstance(a, np.ndarray)]
    return ret, arrays


def _same(a, b) -> float:
    """Largest relative difference between two outputs (0.0 when identical); inf on a mismatch of kind."""
    if isinstance(a, tuple) or isinstance(b, tuple) or isinstance(a, list) or isinstance(b, list):
        if len(a) != len(b):
            return np.inf
        return max([_same(x, y) for x, y in zip(a, b)] + [0.0])
    if isinstance(a, (bool, np.bool_)) or a is None:
        return 0.0 if a == b else np.inf
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape:
        return np.inf
    fin = np.isfinite(a) & np.isfinite(b)
    if not np.array_equal(np.isfinite(a), np.isfinite(b)) or not np.array_equal(a[~fin], b[~fin]):
        return np.inf
    if not fin.any():
        return 0.0
    return float(np.max(np.abs(a[fin] - b[fin]) / np.maximum(1.0, np.abs(a[fin]))))


def _check(fn, ref, calls, interpreted=False) -> float:
    worst = 0.0
    for args in calls:
        a1, a2 = _copy(args), _copy(args)
        r1 = ref(*a1)
        if interpreted:
            with _Interpreted():
                r2 = fn(*a2)
        else:
            r2 = fn(*a2)
        worst = max(worst, _same(_outputs(r1, a1), _outputs(r2, a2)))
    return worst


def _time(fn, prepared) -> list[float]:
    out = []
    for args in prepared:
        t0 = time.perf_counter()
        fn(*args)
        out.append(time.perf_counter() - t0)
    return out


def bench(name: str, kernel, calls: list[tuple], blocks: int = 3) -> dict:
    variants = {"numba": kernel, "python": kernel.py_func}
    if name in NUMPY:
        variants["numpy"] = NUMPY[name]
    diff = {v: _check(fn, kernel, calls, interpreted=(v == "python")) for v, fn in variants.items() if v != "numba"}
    times: dict[str, list[float]] = {v: [] for v in variants}
    for _ in range(blocks):
        for v, fn in variants.items():
            prepared = [_copy(a) for a in calls]
            if v == "python":
                with _Interpreted():
                    times[v] += _time(fn, prepared)
            else:
                times[v] += _time(fn, prepared)
    med = {v: float(np.median(t)) * 1e6 for v, t in times.items()}
    plain = min((v for v in variants if v != "numba"), key=lambda v: med[v])
    return {"median_us": med, "diff": diff, "best_plain": plain, "ratio": med[plain] / med["numba"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=400, help="recorded calls per kernel (default 400)")
    parser.add_argument("--markdown", action="store_true", help="print the table as docs/performance.md has it")
    args = parser.parse_args()
    seen = record(args.calls)
    if args.markdown:
        print("| kernel | where | numba µs | python µs | numpy µs | ratio | kept |")
        print("|---|---|---|---|---|---|---|")
        for mod, name, where in KERNELS:
            if seen[name]:
                res = bench(name, getattr(mod, name), seen[name])
                med = res["median_us"]
                numpy_txt = f"{med['numpy']:.2f}" if "numpy" in med else "-"
                kept = "kept" if res["ratio"] >= PAYS else "removed"
                print(f"| `{mod.__name__.split('.')[-1]}.{name}` | {where} | {med['numba']:.2f} | {med['python']:.2f} "
                      f"| {numpy_txt} | {res['ratio']:.1f}× | {kept} |")
        return
    print(f"{'kernel':38s} {'calls':>5s} {'numba µs':>9s} {'python µs':>10s} {'numpy µs':>9s} {'ratio':>7s}  "
          f"{'verdict':8s} {'max diff':>8s}  where")
    for mod, name, where in KERNELS:
        calls = seen[name]
        label = f"{mod.__name__.split('.')[-1]}.{name}"
        if not calls:
            print(f"{label:38s} {0:5d}  (not called in these runs)")
            continue
        res = bench(name, getattr(mod, name), calls)
        med, bad = res["median_us"], [v for v, d in res["diff"].items() if d > 1e-9]
        numpy_txt = f"{med['numpy']:9.2f}" if "numpy" in med else f"{'-':>9s}"
        verdict = "pays" if res["ratio"] >= PAYS else "REMOVE"
        print(f"{label:38s} {len(calls):5d} {med['numba']:9.2f} {med['python']:10.2f} {numpy_txt} "
              f"{res['ratio']:6.1f}x  {verdict:8s} {max(res['diff'].values()):8.1e}  {where}"
              + ("  [MISMATCH: " + ", ".join(f"{v} {res['diff'][v]:.1e}" for v in bad) + "]" if bad else ""))


if __name__ == "__main__":
    main()
