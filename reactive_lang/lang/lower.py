"""Lowering: a compiled statement becomes the controller's ``Plan`` for one robot, at run time.

The compiler checks what the program alone decides; lowering adds what needs the robot and the
world at the moment the statement starts: the pose to hold (``Wait``, ``Stop``), where the object
is (``MoveTo object``), the constraint families built for the robot's frames and camera, and the
reach and joint-limit checks.  A statement that cannot run raises ``LoweringError`` with the
reason; nothing moves.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from reactive_lang.control.constraints.distance import Distance
from reactive_lang.control.otg import stopping_distance
from reactive_lang.control.path import Arc
from reactive_lang.control.plan import CartesianTarget, JointTarget, Plan, cartesian_limits, joint_motion_limits
from reactive_lang.lang.compiler import CompiledStatement
from reactive_lang.lang.errors import LoweringError
from reactive_lang.lang.modifiers import TOOL_POINT, WallSpec
from reactive_lang.linalg import axis_angle
from reactive_lang.robot.geometry import HeldObject
from reactive_lang.robot.spec import RobotSpec
from reactive_lang.vision.interaction import CameraModel


@dataclass(frozen=True)
class RunSettings:
    """What lowering needs of the run, the same for every statement.

    Attributes:
        robot: the robot description.
        period: control period [s].
        variant: robust set (``tightened`` or ``paper``).
        nominal: every uncertainty bound zero for the whole run (``--nominal``).
        camera: the eye camera's model, or None when the run has no camera.
        object_radius: a scene object's radius [m] by name (visibility and line of sight).
        obstacles: the scene's obstacles (``robot.geometry.Obstacle``): every link keeps the
            statement's clearance from each (``control/constraints/obstacle.py``).
        table_z: the table's surface height [m], kept clear of the same way; None: no table.
    """

    robot: RobotSpec
    period: float
    variant: str
    nominal: bool
    camera: CameraModel | None
    object_radius: Callable[[str], float]
    obstacles: tuple = ()
    table_z: float | None = None


@dataclass(frozen=True)
class LoweringContext:
    """What lowering needs: the run's settings and the measured state the statement starts at.

    Attributes:
        run: the run's settings (the camera's model as the fingers' opening is now).
        tcp_pos, tcp_rot: the TCP pose at the statement's start [m] (3,), world_R_tcp (3, 3).
        elbow_pos: the elbow frame's position at the statement's start [m] (3,).
        locate: where the named object is now [m] (3,), or None if it cannot be found.
        time_scale: the time-scaling a Cartesian plan needs from the joints at the statement's
            start (the controller's ``time_scale``), stored in the plan (``Plan.time_scale``) so
            the move's first control cycle does not compute it; None: that cycle does.
        held: the object the gripper holds, a sphere in the TCP frame (``robot.geometry.HeldObject``,
            ``Hand.held_object``); None: nothing held.  Held, it keeps the statement's walls on
            the hand (``Settings.families``) and its clearance from every obstacle as the links do, and it and the fingers may come to the
            table (to put it down), as in a ``Grasp`` (``CompiledStatement.fingers_to_table``).
        object_yaw: the yaw about world z [rad] of the named object's measured frame now (a
            box's estimate; 0 for a sphere or cylinder), for a target in it; None: 0 (the frame
            world-aligned).
    """

    run: RunSettings
    tcp_pos: np.ndarray
    tcp_rot: np.ndarray
    elbow_pos: np.ndarray
    locate: Callable[[str], np.ndarray | None]
    time_scale: Callable[[Plan], float] | None = None
    held: HeldObject | None = None
    object_yaw: Callable[[str], float] | None = None


def object_frame(yaw: float) -> np.ndarray:
    """The axes of an object's measured frame, world_R_object (3, 3): turned by its yaw [rad]
    about world z (the camera measures a box's yaw, up to a half turn; it sees no turn of a sphere
    or a cylinder, nor a tilt)."""
    return axis_angle(np.array([0.0, 0.0, 1.0]), yaw)


def object_offset(spec, plan_rot: np.ndarray) -> np.ndarray:
    """Where an ``object`` target lies from the object [m] (3,), in the world, once lowered to a
    plan whose target orientation is ``plan_rot`` (3, 3): ``spec.offset``, plus for a target in
    the object's frame its position there turned as its orientation was (``plan_rot spec.rotᵀ``,
    the frame's axes at lowering)."""
    if spec.frame_offset is None:
        return spec.offset
    return spec.offset + plan_rot @ spec.rot.T @ spec.frame_offset


def place_walls(st: CompiledStatement, locate: Callable[[str], np.ndarray | None],
                object_yaw: Callable[[str], float] | None) -> CompiledStatement:
    """``st`` with its walls in measured frames (``WallSpec.base``) placed in the world: the
    object's measured frame now (``locate``: its position [m] (3,); ``object_yaw``: its yaw [rad],
    None for world-aligned) turns the wall's normal and moves its plane; ``st`` itself when it has
    none.

    Raises:
        LoweringError: the object is not found (the statement cannot start).
    """
    if not any(w.base is not None for w in st.walls):
        return st
    placed = []
    for m in st.modifiers:
        if isinstance(m, WallSpec) and m.base is not None:
            pos = locate(m.base)
            if pos is None:
                raise LoweringError(f"'{m.base}' is not visible: the camera found no object to place the wall "
                                    f"{m.text} (line {m.span.line}) on")
            n = object_frame(object_yaw(m.base) if object_yaw is not None else 0.0) @ np.asarray(m.normal)
            m = replace(m, normal=tuple(float(c) for c in n), value=float(m.value + n @ pos), base=None)
        placed.append(m)
    return replace(st, modifiers=tuple(placed))


def without_measured_walls(st: CompiledStatement) -> CompiledStatement:
    """``st`` without the walls in measured frames (a statement that failed to place them: what
    the recorder keeps for it)."""
    return replace(st, modifiers=tuple(m for m in st.modifiers if not (isinstance(m, WallSpec) and m.base is not None)))


def check_start(st: CompiledStatement, ctx: LoweringContext) -> None:
    """A statement may not start with the arm beyond one of its walls: it is refused (no motion),
    naming the wall, the frame and by how much.  (The controller's invariant sets assume the
    allowed side; recovering from the wrong side is the program's business, e.g. a move there
    before the wall is declared.)"""
    tool = st.settings.tool
    where = {"tcp": ctx.tcp_pos, "elbow": ctx.elbow_pos}
    if tool is not None:
        where[TOOL_POINT] = tool.point(ctx.tcp_pos, ctx.tcp_rot)[0]
    for w in st.walls:
        for frame in w.frames:
            m = float(w.margin(where[frame]))
            if m < 0:
                raise LoweringError(f"the {frame} starts {-1e3 * m:.1f} mm beyond the wall {w.text} "
                                    f"(line {w.span.line}): refused before motion (bring the arm "
                                    "to the allowed side first)")


def lower(st: CompiledStatement, ctx: LoweringContext) -> Plan:
    """The plan of ``st`` from the present state.

    Raises:
        LoweringError: the statement cannot run (the arm starts beyond one of its walls, object not
            found, target out of reach, joint goal outside the limits, visibility without a camera,
            a non-finite target, a ``MoveC`` whose start, via point and target span no circle).
    """
    st = place_walls(st, ctx.locate, ctx.object_yaw)  # (the interpreter has placed them already)
    check_start(st, ctx)
    settings, run = st.settings, ctx.run
    tool = settings.tool  # the controlled point: the tool's frame, or the TCP
    point = run.robot.tcp if tool is None else tool.frame
    frames = {**run.robot.named_frames, TOOL_POINT: point}
    families = settings.families(frames, run.camera, run.object_radius, run.period, run.variant, robot=run.robot,
                                 held=ctx.held)
    families += settings.obstacle_families(run.obstacles, run.table_z, run.robot, run.period, run.variant,
                                           st.fingers_to_table or ctx.held is not None, ctx.held)
    common = dict(constraints=families, nominal=run.nominal or st.nominal, compliance=st.compliance, tool=tool)
    here_pos, here_rot = (ctx.tcp_pos, ctx.tcp_rot) if tool is None else tool.point(ctx.tcp_pos, ctx.tcp_rot)
    spec = st.target
    if spec is None or spec.kind == "hold":
        return Plan(CartesianTarget(here_pos.copy(), here_rot.copy()), cartesian_limits(), **common)
    if spec.kind == "joints":
        why = run.robot.joint_limit_error(spec.q)
        if why is not None:
            raise LoweringError(why)
        lim = run.robot.limits
        return Plan(JointTarget(spec.q.copy()), settings.joint_limits(lim.qd_max, lim.qdd_max), **common)
    rot = spec.rot
    if spec.kind == "object":
        pos = ctx.locate(spec.object_name)
        if pos is None:
            raise LoweringError(f"'{spec.object_name}' is not visible: the camera found no object to go to")
        if spec.frame_offset is not None:  # given in the object's measured frame: turned by its yaw
            axes = object_frame(ctx.object_yaw(spec.object_name) if ctx.object_yaw is not None else 0.0)
            pos, rot = pos + axes @ spec.frame_offset, axes @ rot
    elif spec.kind == "here":
        pos, rot = here_pos.copy(), here_rot.copy()
    else:
        pos = spec.pos
    target = pos + spec.offset + rot @ spec.tool_offset
    if not np.all(np.isfinite(target)):
        raise LoweringError("target position is not finite")
    why = run.robot.reach_error(target if tool is None else tool.tcp_of(target, rot)[0])
    if why is not None:
        raise LoweringError(why)
    path = None
    if spec.via is not None:  # MoveC: the arc of the controlled point (the TCP or the tool) from where it is now
        try:
            path = Arc.through(here_pos, spec.via, target, here_rot, rot)
        except ValueError as exc:
            raise LoweringError(f"no arc from the start ({', '.join(f'{x:.3f}' for x in here_pos)}) m: "
                                f"{exc}") from None
    plan = Plan(CartesianTarget(target, rot.copy()), settings.cartesian_limits(),
                xd_max=settings.task_velocity_bound(), path=path, **common)
    return plan if ctx.time_scale is None else replace(plan, time_scale=ctx.time_scale(plan))


def hold_plan(plan: Plan, pos: np.ndarray, rot: np.ndarray) -> Plan:
    """Brake and hold the TCP at (pos [m] (3,), rot (3, 3)) under ``plan``'s constraints, with
    its compliance (a compliant statement stays compliant while it stops)."""
    return Plan(CartesianTarget(pos.copy(), rot.copy()), plan.limits if plan.is_cartesian else cartesian_limits(),
                constraints=plan.constraints, nominal=plan.nominal, compliance=plan.compliance, tool=plan.tool)


def brake_plan(plan: Plan, pos: np.ndarray, rot: np.ndarray, twist: np.ndarray, q: np.ndarray,
               qd: np.ndarray, acc: np.ndarray, q_limits: tuple[np.ndarray, np.ndarray] | None = None) -> Plan:
    """Brake to rest where the stop ends, under ``plan``'s constraints, so that the arm stops
    there: it is neither driven back to where the stop was asked for nor beyond.

    A joint-space plan brakes in joint space: each joint's target is where its own time-optimal
    stop ends with the plan's joint limits.  A Cartesian one brakes the TCP: its position where a
    stop along its velocity ends, its orientation where a stop about its angular velocity ends,
    with the plan's limits; both from the cycle's acceleration (``otg.stopping_distance``).

    Args:
        plan: the plan being braked.
        pos, rot: the TCP's pose [m] (3,), world_R_tcp (3, 3).
        twist: the TCP's linear [m/s] and angular [rad/s] velocity, world frame, shape (6,).
        q, qd: the joints' positions [rad] and velocities [rad/s] (n,).
        acc: the cycle's commanded acceleration in ``plan``'s coordinates (``Command.task_acc``):
            the TCP's (6,) for a Cartesian plan, the joints' (n,) for a joint one.
        q_limits: the joints' (q_min, q_max) [rad] (n,) each: a joint stop ends within them.

    Returns:
        The braking plan: a joint target, or a Cartesian hold with ``plan``'s limits (the
        defaults for a plan that has none), both with ``plan``'s constraints and compliance.
    """
    lim = plan.limits
    if not plan.is_cartesian:
        stop = q + stopping_distance(qd, acc, lim.a_max, lim.j_max)
        if q_limits is not None:
            stop = np.clip(stop, q_limits[0], q_limits[1])
        return Plan(JointTarget(stop), lim, constraints=plan.constraints, nominal=plan.nominal,
                    compliance=plan.compliance, tool=plan.tool)
    stop_pos, stop_rot = pos, rot
    for part, (lo, hi) in enumerate(((0, 3), (3, 6))):
        w = twist[lo:hi]
        speed = float(np.linalg.norm(w))
        if speed < 1e-6:
            continue
        along = w / speed
        d = float(stopping_distance(np.array([speed]), np.array([float(acc[lo:hi] @ along)]),
                                    lim.a_max[lo:lo + 1], lim.j_max[lo:lo + 1])[0])
        if part == 0:
            stop_pos = pos + along * d
        else:  # world-frame angular velocity: R' = [ω]× R
            stop_rot = axis_angle(along, d) @ rot
    return hold_plan(plan, stop_pos, stop_rot)


def joint_plan(goal: Plan, posture: np.ndarray, robot: RobotSpec, within: float | None = None,
               period: float = 0.004, variant: str = "tightened") -> Plan:
    """A joint-space move to ``posture`` [rad] (n,) under ``goal``'s constraints (the recovery).

    Args:
        goal: the Cartesian plan the recovery serves (its constraints apply; its target is the
            centre of ``within``).
        posture: the joint goal [rad] (n,).
        robot: the robot description.
        within: if given, the controlled point (the TCP, or ``goal``'s tool) is also kept within
            this distance [m] of ``goal``'s target (a ``Distance`` family): the recovery never takes
            it farther than the move started.
        period: control period [s]; variant: robust set (for ``within``).
    """
    lim = robot.limits
    constraints = goal.constraints
    if within is not None:
        constraints = constraints + (Distance(goal.frame, goal.target.pos, within, period=period, variant=variant),)
    return Plan(JointTarget(posture), joint_motion_limits(lim.qd_max, lim.qdd_max), constraints=constraints,
                nominal=goal.nominal, tool=goal.tool)
