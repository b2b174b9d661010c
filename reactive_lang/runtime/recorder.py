"""The recorder: the run's log (one row per cycle, with the simulator's ground truth), its events,
the statements' results, and the summary computed from the log (DESIGN.md keys).

Worst margins and limit ratios are computed here once, from the logged measurements, for the
summary, the campaigns (``sweep``) and the plots alike.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from reactive_lang.mjgl import mujoco
import numpy as np

from reactive_lang.control.active import ACTIVE_FAMILIES, ACTIVE_BITS, bits_of
from reactive_lang.control.controller import Command
from reactive_lang.control.constraints import Checked, GroundTruth, Violation
from reactive_lang.control.constraints.joint import joint_extremes
from reactive_lang.control.constraints.wall import stepped_margin, worst_corner
from reactive_lang.lang.modifiers import TOOL_POINT, WallSpec
from reactive_lang.robot.spec import JointLimits
from reactive_lang.runtime.kernels import first_call_since
from reactive_lang.runtime.log import RunLog, stats, write_json, write_npz, write_outputs
from reactive_lang.sim.world import StepBounds, WorldState
from reactive_lang.vision.camera import Features
from reactive_lang.vision.interaction import CameraModel, sphere_extent, to_camera

#: Every this many cycles the planned Ruckig trajectory is sampled for Fig. 10.
PLAN_SAMPLE_CYCLES = 50
#: The frames the log keeps as ``<frame>_pos`` columns (programs' names: the TCP, the elbow, the
#: active tool's point), which ``LogTruth.positions`` reads.
LOGGED_FRAMES = ("tcp", "elbow", "tool")
#: The plant's poses of frames at logged joints and finger openings (``World.frame_poses``):
#: (q (K, n), frames (F,), width (K,) or None) -> (positions (K, F, 3), rotations (K, F, 3, 3)).
Kinematics = Callable[[np.ndarray, tuple, "np.ndarray | None"], tuple]


def _quat(rot: np.ndarray) -> np.ndarray:
    """A rotation matrix (3, 3) as the unit quaternion (w, x, y, z), w >= 0."""
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rot).reshape(9))
    return q if q[0] >= 0 else -q


@dataclass
class StatementResult:
    """Outcome of one statement: ``completed`` or a failure (``failed``, ``timeout``, ``blocked``,
    ``interrupted``)."""

    kind: str
    text: str
    line: int
    status: str
    reason: str
    start_s: float
    duration_s: float
    #: the call stack as text, innermost first (``visit ← line 9, iteration 2``; "" at the top level)
    call: str = ""


@dataclass
class RunResult:
    """Outcome of a run: ``completed`` or ``failed`` with the reason, and every statement's result."""

    status: str
    reason: str
    statements: list[StatementResult]
    #: how many of the top-level statements run were reached (the REPL reports the others)
    reached: int = 0


def violated_reason(violations: list[Violation]) -> str:
    """The reason of a run that broke something: the first violation, and how many more."""
    more = len(violations) - 1
    return violations[0].text() + (f" (and {more} more violation{'s' if more > 1 else ''})" if more else "")


def frame_margin(a: dict, frame: str, wall: WallSpec) -> np.ndarray:
    """Worst margin [m] (K,) of ``frame`` to ``wall`` in each row of the log ``a``: at the row's
    state, and, where the log has them (the simulator's), at every physics step of the row's cycle
    (``{frame}_pos_steps_min``/``_max``, ``wall.stepped_margin``)."""
    lo, hi = a.get(f"{frame}_pos_steps_min"), a.get(f"{frame}_pos_steps_max")
    return stepped_margin(wall.margin, wall.side, wall.normal, a[f"{frame}_pos"],
                          None if lo is None or hi is None else (lo, hi))


def run_outcome(results: list[StatementResult], violations: list[Violation]) -> tuple[str, str]:
    """How statements that ran end, with the reason: the rule of ``rlang run``'s summary, which the
    REPL applies to each statement it runs.

    Args:
        results: the statements' results, in order.
        violations: what the measured plant broke while they ran.

    Returns:
        ``("failed", "line N: Kind: why")`` at the first statement that did not complete, else
        ``("violated", violated_reason(violations))`` when something was broken, else
        ``("completed", "")``.
    """
    for r in results:
        if r.status != "completed":
            return "failed", f"line {r.line}: {r.kind}: {r.reason}"
    if violations:
        return "violated", violated_reason(violations)
    return "completed", ""


class LogTruth:
    """The plant's ground truth over one statement's rows (``constraints.GroundTruth``), read
    from the log's columns as the families' checks ask for them (a spilled log reads only those).

    Args:
        column: a log column's rows by key, None for a key the log lacks (a dict's ``get``).
        joint_names: the robot's joints (the ``q`` columns' order).
        object_names: the scene's objects (``object_pos``'s order, the ``held`` column's indices).
        kinematics: the plant's world pose of a frame (a site or body of its model) at joints q
            (K, n) [rad] and finger openings (K,) [m] (the log's ``gripper_width``, None without
            that column): positions [m] (K, F, 3) and rotations (K, F, 3, 3) of frames (F,)
            (``World.frame_poses``), for the frames the log has no column of and every frame's
            rotation; None: only the logged positions (``KeyError``).
        geometry: the plant's own distance between a part of the robot (or a held object) and
            an obstacle or the table at rows of the log (``World.geom_gaps``, given the rows'
            ``q``, ``gripper_width``, ``object_pos`` and ``object_quat``, the part, the other and
            the reach [m]); None: no geometry (``gaps`` is None).
    """

    def __init__(self, column: Callable[[str], np.ndarray | None], joint_names: tuple[str, ...],
                 object_names: tuple[str, ...] = (),
                 kinematics: Kinematics | None = None, geometry: Callable[..., np.ndarray] | None = None):
        self._column, self.joint_names, self.object_names = column, tuple(joint_names), tuple(object_names)
        self._kinematics, self._geometry = kinematics, geometry
        self._cache: dict = {}  # columns by key, poses by ("<kinematics>", *frames)
        self.t = self.column("t")

    def column(self, key: str) -> np.ndarray | None:
        if key not in self._cache:
            self._cache[key] = self._column(key)
        return self._cache[key]

    def positions(self, frame: str) -> np.ndarray:
        logged = self.column(f"{frame}_pos") if frame in LOGGED_FRAMES else None
        if logged is not None:
            return logged
        return self.poses((frame,))[0][:, 0]

    def poses(self, frames: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
        if self._kinematics is None:
            raise KeyError(f"the log has no poses of frames {frames!r} and no kinematics to compute them")
        key = ("<kinematics>",) + tuple(frames)
        if key not in self._cache:
            self._cache[key] = self._kinematics(self.column("q"), tuple(frames), self.column("gripper_width"))
        return self._cache[key]

    def gaps(self, part: str, other: str, rows: np.ndarray, reach: float) -> np.ndarray | None:
        if self._geometry is None:
            return None

        def at(key):
            col = self.column(key)
            return None if col is None else col[rows]

        try:
            return self._geometry(at("q"), at("gripper_width"), at("object_pos"), at("object_quat"), part, other,
                                  reach)
        except KeyError:  # the plant has no such part (no geometry of it: the family's own stands)
            return None

    def boxes(self, frame: str) -> tuple[np.ndarray, np.ndarray] | None:
        if frame not in LOGGED_FRAMES:
            return None
        lo, hi = self.column(f"{frame}_pos_steps_min"), self.column(f"{frame}_pos_steps_max")
        return None if lo is None or hi is None else (lo, hi)

    def object_pos(self, name: str) -> np.ndarray | None:
        pos = self.column("object_pos")
        if pos is None or name not in self.object_names:
            return None
        return pos[:, self.object_names.index(name)]

    def held(self, name: str) -> np.ndarray:
        held = self.column("held")
        if held is None or name not in self.object_names:
            return np.zeros(len(self.t), bool)
        return held == self.object_names.index(name)


class FamiliesRun:
    """The constraint families of the plans one statement ran, each once, in the order first seen
    (what its violation check measures: ``statement_violations``)."""

    def __init__(self) -> None:
        self.families: list = []
        self._last: tuple | None = None

    def saw(self, families: tuple) -> None:
        """A cycle ran a plan with these families (cheap when they are the last cycle's)."""
        if families is self._last:
            return
        self._last = families
        self.families += [f for f in families if not any(f is g for g in self.families)]


def statement_violations(truth: GroundTruth, families, joint_box: Checked | None = None) -> list[Violation]:
    """What ``truth`` (one statement's rows of the measured, true state) shows broken, as the
    families that check themselves (``constraints.Checked``) find it, in order: the walls, the
    robot's joint limits (``joint_box``, the controller's ``JointBox``: always on), then the other
    families in the order the plans had them (visibility: the image border).  The order is the
    violations' (the run's reason names the first); each family's check reads the truth at every
    physics step where it has them.  A violation's time is the start of the first cycle in which it
    happened."""
    if not len(truth.t):
        return []
    checked = [f for f in families if isinstance(f, Checked)]
    order = ([f for f in checked if f.name == "walls"] + ([joint_box] if joint_box is not None else [])
             + [f for f in checked if f.name != "walls"])
    return [v for f in order for v in f.check(truth)]


def worst_image_margin(a: dict, cam: CameraModel | None) -> float | None:
    """The worst true image margin [px] over the rows where ``\\visibility`` held (None without
    such rows), always finite: a row where the object had no projection (behind the camera,
    ``-inf`` in the log) makes it at most -(width + height) px, farther out than the image is wide
    and high."""
    held = a["visibility_active"] == 1
    if cam is None or not np.any(held):
        return None
    margin = a["image_margin_true_px"][held]
    finite = margin[np.isfinite(margin)]
    worst = float(finite.min()) if len(finite) else math.inf
    return min(worst, -float(cam.width + cam.height)) if len(finite) < len(margin) else worst


def declared_wall_margins(a: dict, walls_by_statement, radii=()) -> dict[str, float | None]:
    """Worst wall margin [m] per frame, each wall measured only over the rows of the statements
    that declared it (``a["statement"]`` indexes ``walls_by_statement``); with the objects' radii
    [m] (``a["object_names"]`` order, as the log's ``held`` indexes them), also a held object's
    surface against each wall on the hand (``wall_held_m``, ``held_wall_margins``)."""
    out: dict[str, float | None] = {}
    stmt = a["statement"]
    for i, walls in enumerate(walls_by_statement):
        if not walls:
            continue
        rows = stmt == i
        part = {k: v[rows] for k, v in a.items() if k.startswith(("tcp_pos", "tool_pos", "elbow_pos"))}
        found = wall_margins(part, walls)
        if len(radii) and "held" in a:
            found |= held_wall_margins(a["held"][rows], a["object_pos"][rows], radii, walls)
        for key, m in found.items():
            worst = [v for v in (out.get(key), m) if v is not None]
            out[key] = min(worst) if worst else None
    return out


def held_wall_margins(held: np.ndarray, object_pos: np.ndarray, radii, walls) -> dict[str, float]:
    """Worst margin [m] of a held object's surface (``wall_held_m``) to the walls on the hand
    (those with the ``tcp`` or the ``tool`` among their frames: a held object keeps them, as its
    row in the walls family does, ``Wall.held``) over the rows it was held: its true centre's
    margin less its radius.  ``held`` (K,): the held object's index, -1 for none; ``object_pos``
    (K, n, 3) [m]: the objects' true centres; ``radii`` (n,) [m].  {} when nothing was held or
    no wall is on the hand."""
    walls = [w for w in walls if set(w.frames) & {"tcp", TOOL_POINT}]
    rows = np.flatnonzero(held >= 0)
    if not walls or not len(rows):
        return {}
    centre = object_pos[rows, held[rows]]
    radius = np.asarray(radii, float)[held[rows]]
    return {"wall_held_m": min(float((w.margin(centre) - radius).min()) for w in walls)}


def _wall_key(w: WallSpec) -> tuple:
    """What makes two declared walls one entry of the summary's ``walls``."""
    return (w.axis, w.side, float(w.value), tuple(w.frames), w.normal)


def declared_walls(walls_by_statement) -> list[dict]:
    """Each wall declared in the run, once: ``axis``, ``side``, ``value`` [m], ``frames`` and the
    ``statements`` (indices into the log's ``statement``) that declared it (for ``rlang view``); a
    slanted wall adds its unit world ``normal`` (the half-space ``normal·p side value``; its
    ``axis`` is then its frame's)."""
    out: dict[tuple, dict] = {}
    for i, walls in enumerate(walls_by_statement):
        for w in walls:
            key = _wall_key(w)
            entry = out.setdefault(key, {"axis": w.axis, "side": w.side, "value": float(w.value),
                                         "frames": list(w.frames), "statements": []})
            if w.normal is not None:
                entry["normal"] = list(w.normal)
            entry["statements"].append(i)
    return list(out.values())


def wall_margins(a: dict, walls) -> dict[str, float | None]:
    """Worst margin [m] per frame (``wall_tcp_m``, ``wall_elbow_m``) of ``walls`` over the log ``a``
    (at every physics step where it has them, ``frame_margin``)."""
    out: dict[str, float | None] = {}
    for w in walls:
        for frame in w.frames:
            m = frame_margin(a, frame, w)
            key = f"wall_{frame}_m"
            worst = [v for v in (out.get(key), float(np.nanmin(m)) if len(m) else None) if v is not None]
            out[key] = min(worst) if worst else None
    return out


def limit_ratios(a: dict, limits: JointLimits) -> dict[str, float]:
    """The log's largest joint position, velocity and torque ratios to the limits (> 1: exceeded),
    the joints' at every physics step where the log has them (``joint.joint_extremes``).

    ``joint_position_ratio`` is 1 at a limit, measured over the joint's range beyond it.
    """
    if not len(a["q"]):
        return {"joint_position_ratio": 0.0, "joint_velocity_ratio": 0.0, "torque_ratio": 0.0,
                "joint_limit_violation": 0.0}
    span = limits.q_max - limits.q_min
    lo, hi, speed = joint_extremes(lambda key: a[key] if key in a else None)
    beyond = np.maximum(limits.q_min - lo, hi - limits.q_max)
    return {"joint_position_ratio": float(np.max(beyond / span + 1.0)),
            "joint_velocity_ratio": float(np.max(speed / limits.qd_max)),
            "torque_ratio": float(np.max(np.abs(a["tau_applied"]) / limits.tau_max)),
            "joint_limit_violation": float(max(np.max(beyond), 0.0))}


class Recorder:
    """Log, events and results of one run.

    Args:
        cam: the eye camera's model (ground-truth projections for the log); None for a robot
            without a camera (no projections: NaN, a margin of -inf, ``image_size`` (0, 0)).
        object_radius: each scene object's radius [m] (``object_names`` order), or one radius
            for a scene of one object.  The image columns (``features``, ``features_true``,
            the true image margin and silhouette) are of the object the running statement keeps
            in view (``statement_started``), else of the first.
        limits: the robot's joint limits (summary ratios).
        object_names: the scene's objects, in the order of ``WorldState.object_pos`` (the log's
            ``object_names``).
        kinematics: the plant's world pose of any frame of the robot (a site or body of the
            simulated model) at true joints q (K, n) and finger openings (K,) or None
            (``World.frame_poses``): the ground truth of a frame a family checks that the log has
            no column of, or whose rotation it needs (``LogTruth``); None: only the logged frames.
        geometry: the plant's own distances (``World.geom_gaps``) for the obstacle rows'
            check (``LogTruth``); None: none.
        joint_names: the robot's joints, as violations name them (default ``joint1`` ...).
    """

    def __init__(self, cam: CameraModel | None, object_radius: float | tuple[float, ...], limits: JointLimits,
                 object_names: tuple[str, ...] = ("ball",),
                 kinematics: Kinematics | None = None, joint_names: tuple[str, ...] = (),
                 geometry: Callable[..., np.ndarray] | None = None):
        self.cam, self.limits = cam, limits
        self.joint_names = tuple(joint_names) or tuple(f"joint{i + 1}" for i in range(len(limits.q_min)))
        self.kinematics, self.geometry = kinematics, geometry
        #: the families of the running statement's plans (its violation check)
        self.families = FamiliesRun()
        self.object_names = tuple(object_names)
        self.radii = tuple(np.broadcast_to(np.asarray(object_radius, float), (max(len(self.object_names), 1),)))
        self._seen = 0  # index of the object the image columns are of
        self.object_radius = self.radii[0]
        self.log = RunLog(nq=len(limits.q_min), objects=len(self.object_names))
        self.events: list[dict] = []
        self.results: list[StatementResult] = []
        self.walls_seen: list[WallSpec] = []  # the walls of every statement executed
        self.walls_by_statement: list[tuple[WallSpec, ...]] = []  # index: the log's ``statement``
        self.violations: list[Violation] = []
        self._statement_row = 0
        #: the declared walls' indices (``declared_walls`` order) by their key (``_wall_key``)
        self._declared: dict[tuple, int] = {}
        #: per row of the running statement's walls family (its walls, each once per frame, in
        #: ``Modifiers.families`` order), the index of its declared wall
        self._wall_rows: list[int] = []
        self.planned: list[tuple[float, np.ndarray]] = []  # (t, (samples, 3)) for Fig. 10
        self.qp_size = (0, 0)  # the largest stage-1 problem of the run
        #: rows of the cycles that first called a kernel (compiled it, or loaded it from numba's
        #: cache): kept in the log, left out of the summary's cycle statistics
        self.warmup_rows: list[int] = []

    def event(self, t: float, kind: str, detail: str) -> None:
        self.events.append({"t": round(t, 4), "kind": kind, "detail": detail})

    def statement_started(self, walls, seen: str | None = None) -> None:
        """A statement starts: its walls, and ``seen``, the object it keeps in view (None: the
        scene's first), which the image columns follow."""
        self._seen = self.object_names.index(seen) if seen in self.object_names else 0
        self.object_radius = self.radii[self._seen]
        self.walls_seen.extend(w for w in walls if w not in self.walls_seen)
        self.walls_by_statement.append(tuple(walls))
        self._statement_row = self.log.rows
        self.families = FamiliesRun()
        declared = [self._declared.setdefault(_wall_key(w), len(self._declared)) for w in walls]
        # the walls family's rows: each wall once per frame, then each of the hand's once for a
        # held object's sphere (``Settings.families``)
        self._wall_rows = ([i for i, w in zip(declared, walls) for _ in w.frames]
                           + [i for i, w in zip(declared, walls) if set(w.frames) & {"tcp", TOOL_POINT}])

    def plan_ran(self, families: tuple) -> None:
        """A cycle of the running statement ran a plan with these constraint families (its
        violation check measures each, ``FamiliesRun``)."""
        self.families.saw(families)

    def truth(self, start: int = 0) -> LogTruth:
        """The ground truth of the log's rows ``start``.. (``LogTruth``)."""
        schema = self.log.schema
        return LogTruth(lambda key: self.log.column(key, start) if key in schema else None,
                        self.joint_names, self.object_names, self.kinematics, self.geometry)

    def statement_ended(self, joint_box: Checked | None = None) -> list[Violation]:
        """Check the statement's rows against the plant, family by family (``statement_violations``:
        the families of the plans it ran, ``plan_ran``, and the controller's joint box); each
        violation becomes a ``violation`` event."""
        # only the columns the checks read: with a spilled log, the others' chunks stay on disk
        found = statement_violations(self.truth(self._statement_row), self.families.families, joint_box)
        for v in found:
            self.event(v.t, "violation", v.text())
        self.violations += found
        return found

    def record(self, ws: WorldState, cmd: Command, features: Features | None, force: np.ndarray,
               tcp_ref: np.ndarray, statement: int, cycle_us: float, tool_pos: np.ndarray | None = None,
               object_est: np.ndarray | None = None, held: str | None = None) -> None:
        """One cycle's log row: the measured state ``ws`` the cycle started from, its command;
        ``tool_pos``: the active tool's point in the world [m] (3,), true (from the simulated TCP),
        None for the TCP itself (no tool); ``object_est``: each object's camera estimate [m] (n, 3)
        (NaN where none; None: none at all); ``held``: the object the gripper holds (the log's
        ``held``: its index in ``object_names``, -1 for none).
        A cycle in which a kernel was first called (`kernels.first_call_since`) is warm-up."""
        if first_call_since(time.perf_counter() - cycle_us * 1e-6):
            self.warmup_rows.append(self.log.rows)
        if cmd.qp_size[1] > self.qp_size[1]:
            self.qp_size = cmd.qp_size
        true_xi, true_margin, true_box = self._true_projection(ws)
        valid = features is not None and features.valid
        feats = features.xi if valid else np.full(2, np.nan)
        box = sphere_extent(self.cam, features.point_c, self.object_radius) if valid else None
        self.log.append(t=ws.t, q=ws.q, qd=ws.qd, u=cmd.u, tau=cmd.tau, tau_applied=ws.tau_applied,
                        tcp_pos=ws.tcp_pos, tool_pos=ws.tcp_pos if tool_pos is None else tool_pos,
                        tcp_quat=_quat(ws.tcp_rot), elbow_pos=ws.elbow_pos, tcp_ref=tcp_ref,
                        features=feats,
                        features_true=true_xi, f_ext_est=np.concatenate([force, np.zeros(3)]),
                        f_ext_true=ws.f_ext_true, qp_time_us=cmd.timings_us["qp1"], cycle_time_us=cycle_us,
                        status=int(cmd.status), ball_pos=ws.ball_pos, object_pos=ws.object_pos,
                        object_quat=ws.object_quat, statement=statement,
                        image_margin_true_px=true_margin, visibility_active=int("image" in cmd.margins),
                        ball_occluded_true=int(ws.ball_occluded),
                        silhouette=np.concatenate(box) if box is not None else np.full(4, np.nan),
                        silhouette_true=true_box, gripper_width=ws.gripper_width,
                        held=self.object_names.index(held) if held in self.object_names else -1,
                        active_rows=self._active_rows(cmd),
                        **({} if object_est is None else {"object_pos_est": object_est}))

    def _active_rows(self, cmd: Command) -> np.ndarray:
        """``cmd.active_rows`` with the walls column's bits moved from the rows of the statement's
        walls family to the run's declared walls (bit k: the summary's k-th ``walls`` entry, any of
        its frames)."""
        masks = np.asarray(cmd.active_rows, dtype=np.int64).copy()
        col = ACTIVE_FAMILIES.index("walls")
        if masks[col]:
            rows = self._wall_rows
            masks[col] = 0
            for j in bits_of(cmd.active_rows[col]):
                masks[col] |= 1 << min(rows[j] if j < len(rows) else ACTIVE_BITS - 1, ACTIVE_BITS - 1)
        return masks

    def physics_steps(self, bounds: StepBounds) -> None:
        """Complete the last row with its cycle's physics steps (``World.step_bounds``): the TCP's
        and the elbow's boxes, the joints' extremes, and the worst margin [m] of the running
        statement's walls over them (``wall_margin_steps_m``; NaN without a wall)."""
        f = bounds.frames
        boxes = {"tcp_pos_steps_min": f[0], "tcp_pos_steps_max": f[1],
                 "elbow_pos_steps_min": f[2], "elbow_pos_steps_max": f[3]}
        walls = self.walls_by_statement[-1] if self.walls_by_statement else ()
        boxed = {"tcp": f[0:2], "elbow": f[2:4]}  # (a tool's point has no boxes: its rows are checked per cycle)
        margins = [float(w.margin(boxed[frame] if w.normal is None else worst_corner(w.side, *boxed[frame], w.normal)).min())
                   for w in walls for frame in w.frames if frame in boxed]
        self.log.amend(**boxes, q_steps_min=bounds.joints[0], q_steps_max=bounds.joints[1],
                       qd_steps_absmax=bounds.joints[2], wall_margin_steps_m=min(margins) if margins else math.nan)

    def sample_plan(self, t: float, points: np.ndarray | None) -> None:
        """Keep the planned trajectory's positions (samples, 3) at time t [s] (Fig. 10)."""
        if points is not None:
            self.planned.append((t, points[:, :3].copy()))

    def _true_projection(self, ws: WorldState) -> tuple[np.ndarray, float, np.ndarray]:
        """Ground truth from the simulator's camera pose, for the log only: the followed object's centre's
        exact projection [px], the true image margin [px] of the whole object (its exact silhouette's
        distance to the nearest border of the clear view: the image less what the hand hides),
        and that silhouette's box (e_lo, f_lo, e_hi, f_hi) [px] (NaN when behind the camera)."""
        if self.cam is None:
            return np.full(2, np.nan), -math.inf, np.full(4, np.nan)
        if not len(ws.object_pos):
            return np.full(2, np.nan), -math.inf, np.full(4, np.nan)
        p = to_camera(ws.eye_pos, ws.eye_rot, ws.object_pos[self._seen])
        box = sphere_extent(self.cam, p, self.object_radius)
        if box is None:
            return np.full(2, np.nan), -math.inf, np.full(4, np.nan)
        lo, hi = box
        clear_lo, clear_hi = self.cam.clear
        return (self.cam.center - self.cam.focal * p[:2] / p[2], float(min((lo - clear_lo).min(), (clear_hi - hi).min())),
                np.concatenate(box))

    def arrays(self) -> dict[str, np.ndarray]:
        """The log as arrays (DESIGN.md keys), with ``image_size`` and ``object_names``."""
        a = self.log.arrays()
        a["image_size"] = np.array([self.cam.width, self.cam.height] if self.cam is not None else [0, 0])
        a["object_names"] = np.array(self.object_names)
        return a

    def summary(self, result: RunResult, t: float, final_tcp: np.ndarray, extra_events: list[dict],
                **fields) -> dict:
        """The run summary (DESIGN.md keys); ``fields`` are added as they are (scenario, nominal)."""
        a = self.log.arrays()
        walls = [m for m in declared_wall_margins(a, self.walls_by_statement, self.radii).values() if m is not None]
        ratios = limit_ratios(a, self.limits)
        return {
            "status": str(result.status),
            "reason": result.reason,
            "sim_time_s": round(t, 6),
            "cycles": self.log.rows,
            "statements": [{"kind": r.kind, "line": r.line, "text": r.text, "status": str(r.status),
                            "reason": r.reason, "duration_s": round(r.duration_s, 4), "call": r.call}
                           for r in result.statements],
            "cycle_time_us": stats(np.delete(a["cycle_time_us"], self.warmup_rows)),
            "qp_time_us": stats(np.delete(a["qp_time_us"], self.warmup_rows)),
            "warmup_cycles": len(self.warmup_rows),
            "qp_size": {"variables": self.qp_size[0], "constraints": self.qp_size[1]},
            "min_wall_margin_m": min(walls) if walls else None,
            "walls": declared_walls(self.walls_by_statement),
            "min_image_margin_px": worst_image_margin(a, self.cam),
            "max_joint_limit_violation": ratios["joint_limit_violation"],
            "max_torque_ratio": ratios["torque_ratio"],
            "max_joint_velocity_ratio": ratios["joint_velocity_ratio"],
            "final_tcp_pos": [round(float(x), 4) for x in final_tcp],
            **fields,
            "events": sorted(self.events + extra_events, key=lambda e: e["t"]),
        }

    def write(self, summary: dict, log_path: str | Path | None, summary_path: str | Path | None) -> None:
        """Write the summary, then the log (each atomically; the small summary first, so that a
        nearly full disk still takes it).  Raises `OutputWriteError` naming each file not written
        (the previous files are kept)."""
        write_outputs([(summary_path, lambda path: write_json(path, summary)),
                       (log_path, lambda path: write_npz(path, self.arrays()))])
