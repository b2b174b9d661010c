"""``rlang bench``: per-cycle timing of the controller, with mink's IK step as the peer.

A representative move (two poses in turn, TCP and elbow walls active, camera off so that only the
controller is timed) runs in the simulated world until ``cycles`` control cycles are collected.
Each cycle records the snapshot, trajectory generation, rows, stage-1 and stage-2 times and their
total; in the same run, at every cycle, one step of mink's ``solve_ik`` (a FrameTask on the TCP and
a PostureTask, ConfigurationLimit and VelocityLimit, daqp) is timed on the same MJCF at the arm's
current configuration, so both figures share the machine's state.

With a scenario (``rlang bench --scenario FILE``) the session runs in its world: its obstacles and
the table get the obstacle rows, and mink's step gets the same geometry as a
``CollisionAvoidanceLimit`` (every arm geom against every obstacle and the table, mink's own
broad phase), the peer of the obstacle rows.  ``camera=True`` runs the eye camera, so that a
program's ``\\visibility`` rows are timed too.
"""

from __future__ import annotations

import copy
import time

import numpy as np

from reactive_lang import jit
from reactive_lang.robot.spec import RobotSpec
from reactive_lang.runtime.session import RunOptions, Session
from reactive_lang.sim.scenario import Scenario, table_height
from reactive_lang.sim.world import ROBOT_CONTACT_BIT, add_obstacles

STAGES = ("snapshot", "otg", "rows", "qp1", "qp2", "total")
#: The fewest and the most timed cycles (``--cycles``): below, the p99 means little; above, a
#: bench runs for hours (a cycle and mink's peer step take about 1 ms of wall time together).
MIN_CYCLES, MAX_CYCLES = 100, 1_000_000

DEFAULT_PROGRAM = r"""
always \y-wall>=-0.25 \z-wall>=0.15;
MoveTo pose(0.45, -0.20, 0.30);
MoveTo pose(0.35, 0.25, 0.45);
"""


class _MinkPeer:
    """mink's differential IK step on the same arm: the robot-only MuJoCo model the plant is built
    from (``spec.mujoco_model()``: for a URDF robot its fingers welded, the uniform ``tcp`` site
    added), the TCP site ``spec.tcp``, the joint ranges and velocity limits of ``spec.limits``."""

    def __init__(self, spec: RobotSpec, obstacles: tuple = ()) -> None:
        import mink

        from reactive_lang.mjgl import mujoco

        from reactive_lang.robot.loader import fingers_welded, fingers_welded_spec

        self.mink = mink
        if obstacles:  # the robot with the scene's obstacles and the table, for the collision limit
            s = fingers_welded_spec(spec)
            add_obstacles(s, obstacles)
            s.worldbody.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.05],
                                 pos=[0, 0, table_height()], contype=0, conaffinity=ROBOT_CONTACT_BIT)
            self.model = s.compile()
        else:  # the spec's model is shared (read only): a copy, with an actuated gripper's fingers welded
            self.model = copy.deepcopy(fingers_welded(spec))
        if self.model.nq != spec.nq:
            raise ValueError(f"{spec.name}: the MuJoCo model has {self.model.nq} coordinates, the arm {spec.nq}")
        for i, name in enumerate(spec.joint_names):  # the ranges the controller uses
            j = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, name)
            self.model.jnt_range[j] = (spec.limits.q_min[i], spec.limits.q_max[i])
            self.model.jnt_limited[j] = 1
        self.config = mink.Configuration(self.model)
        self.task = mink.FrameTask(spec.tcp, "site", position_cost=1.0, orientation_cost=1.0)
        self.posture = mink.PostureTask(self.model, cost=1e-2)
        qd_max = dict(zip(spec.joint_names, spec.limits.qd_max))
        self.limits = [mink.ConfigurationLimit(self.model), mink.VelocityLimit(self.model, qd_max)]
        self.collision_pairs = 0
        if obstacles:
            world = {f"obstacle:{o.name}" for o in obstacles} | {"table"}
            scene = [g for g in range(self.model.ngeom) if self.model.geom(g).name in world]
            arm = [g for g in range(self.model.ngeom) if g not in scene and self.model.geom_bodyid[g] != 0
                   and int(self.model.body_weldid[self.model.geom_bodyid[g]]) != 0]
            self.limits.append(mink.CollisionAvoidanceLimit(self.model, [(arm, scene)]))
            self.collision_pairs = len(arm) * len(scene)
        self.config.update(np.asarray(spec.home, float).copy())
        self.posture.set_target_from_configuration(self.config)
        target = self.config.get_transform_frame_to_world(spec.tcp, "site")
        self.task.set_target(target)

    def step_us(self, q: np.ndarray) -> tuple[float, float]:
        """(solve_ik alone, configuration update + solve_ik) [µs]: the update is mink's kinematics,
        the counterpart of our snapshot, which our total includes."""
        t0 = time.perf_counter()
        self.config.update(q)
        t1 = time.perf_counter()
        self.mink.solve_ik(self.config, [self.task, self.posture], 0.004, solver="daqp", damping=1e-3,
                           limits=self.limits)
        t2 = time.perf_counter()
        return (t2 - t1) * 1e6, (t2 - t0) * 1e6


def run_bench(cycles: int = 5000, program: str | None = None, solver: str = "daqp",
              robot: RobotSpec | None = None, scenario: Scenario | None = None, camera: bool = False) -> dict:
    """Collect ``cycles`` timed cycles on ``robot`` (None: the project's own arm), in ``scenario``'s
    world (None: the built-in one), with the eye camera when ``camera``.

    Returns:
        The ``bench --json`` document (DESIGN.md), plus ``robot`` (its name) and ``nq``.

    Raises:
        ValueError: ``cycles`` outside ``MIN_CYCLES``..``MAX_CYCLES``.
    """
    if not MIN_CYCLES <= cycles <= MAX_CYCLES:
        raise ValueError(f"cycles must be {MIN_CYCLES} to {MAX_CYCLES}, not {cycles}")
    jit.compile_here()  # the compiled kernels are timed, never their Python source
    session = Session(scenario, RunOptions(camera=camera, solver=solver, robot=robot))
    compiled = session.load(program or DEFAULT_PROGRAM, "<bench>")
    times = {k: [] for k in STAGES}
    peer_times: list[tuple[float, float]] = []
    try:
        peer = _MinkPeer(session.spec, session.scenario.obstacles)
    except ImportError:
        peer = None
    sizes = []

    def hook(s, cmd, timings):
        for k in STAGES:
            times[k].append(timings[k] + (timings["snapshot"] if k == "total" else 0.0))
        sizes.append(cmd.qp_size)
        if peer is not None:
            q = s.sensing.qc
            if np.all(np.isfinite(q)):
                peer_times.append(peer.step_us(q))

    session.cycle_hooks.append(hook)
    while len(times["total"]) < cycles:
        if session.t > 60.0:
            session.reset()
        for st in compiled.statements:
            session.execute(st)
            if len(times["total"]) >= cycles:
                break

    def stat(v):
        a = np.asarray(v[:cycles], float)
        return {"median_us": float(np.median(a)), "p99_us": float(np.percentile(a, 99)), "max_us": float(np.max(a))}

    out = {k: stat(times[k]) for k in STAGES}
    n, m = max(sizes, key=lambda s: s[1])
    out["qp_size"] = {"variables": n, "constraints": m}
    out["cycles"] = cycles
    out["robot"] = session.spec.name
    out["nq"] = session.spec.nq
    if peer_times:
        a = np.asarray(peer_times[:cycles])
        out["peer_mink"] = {"median_us": float(np.median(a[:, 0])), "p99_us": float(np.percentile(a[:, 0], 99)),
                            "collision_pairs": peer.collision_pairs}
        out["ratio_total_to_mink"] = out["total"]["median_us"] / out["peer_mink"]["median_us"]
        out["peer_mink_with_update"] = {"median_us": float(np.median(a[:, 1])),
                                        "p99_us": float(np.percentile(a[:, 1], 99))}
        out["ratio_total_to_mink_with_update"] = out["total"]["median_us"] / out["peer_mink_with_update"]["median_us"]
    else:
        out["peer_mink"] = None
    return out
