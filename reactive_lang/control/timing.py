"""Time-scaling of a straight Cartesian move to what the joints can follow.

The trajectory generator plans the TCP's straight line under Cartesian limits; along the line the
joints need q̇ = q'(s) ṡ and q̈ = q'(s) s̈ + q''(s) ṡ², with s in [0, 1] the line's parameter and
q(s) its joint path.  Where the Cartesian limits ask more of a joint than its limits allow, the
QP's joint bounds keep the arm from its reference and the line bows (docs/decisions.md, "Fast
lines are time-scaled to the joints").  A uniform time-scaling t' = k t of the plan keeps its path and slows its progress:
velocities scale by 1/k, accelerations by 1/k², jerks by 1/k³, so planning with the limits
scaled so is planning the same line, slower.  ``path_time_scale`` gives the k that keeps the
joints within their velocity (``VELOCITY_SHARE``) and acceleration limits all along the line.

The joint path is the minimum-norm (damped least squares) differential inverse kinematics along
the line from the measured joints, in ``PATH_SAMPLES`` steps (the controller's null-space stage
moves the joints a little differently).  The progress follows a trapezoidal profile in s,
accelerating at s̈_max = min(a/L, α/Θ) (the line's length L and turn Θ) up to
ṡ_max = min(v/L, ω/Θ) and braking at s̈_max: the jerk-limited profile the trajectory generator
plans reaches the same speed a little later and brakes a little earlier, with the same peaks.
What is left (a joint path that differs, a push) the controller's path-keeping stage 1 handles
(``Controller._keep_path``); a statement that still leaves its line says so (``path_deviation``).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from reactive_lang.control.otg import MotionLimits
from reactive_lang.control.path import Arc
from reactive_lang.robot.model import RobotModel

#: The share of each joint's velocity limit a scaled line may plan to use: a line cruises at its
#: speed for long, and the QP's joint bounds hold back a little more than the limit (the robust
#: set's velocity uncertainty, the null-space stage's own joint motion).  The accelerations are
#: planned up to their limits: the estimate already takes the profile's peaks.
VELOCITY_SHARE = 0.9
#: Steps of the joint path along the line.
PATH_SAMPLES = 20
#: Damping of the differential inverse kinematics (squared singular value) [m², rad²].
IK_DAMPING = 1e-6


def path_time_scale(robot: RobotModel, q: np.ndarray, frame: str, target_pos: np.ndarray,
                    target_rot: np.ndarray, limits: MotionLimits, arc: Arc | None = None) -> float:
    """The time-scaling factor k >= 1 the straight move of ``frame`` from its pose at ``q`` to
    the target (or its move along ``arc``) needs so that its joints stay within their velocity
    and acceleration limits.

    Args:
        robot: the controller's model (kinematics, joint limits).
        q: the joints at the move's start [rad], shape (n,).
        frame: the moved frame (``tcp``).
        target_pos, target_rot: the target [m] (3,) and world_R_target (3, 3).
        limits: the move's Cartesian limits (``plan.cartesian_limits``: position group first,
            orientation group second).
        arc: the circular path of a ``MoveC`` (``control.path.Arc``), from the pose at ``q``;
            its progress is limited by ``Arc.progress_limits``.  None: the straight line.

    Returns:
        k (1.0 when the limits can be kept as planned, or the line has no length).
    """
    m, d = robot.model, robot.data
    fid = robot.frame_id(frame)
    q = np.array(q, dtype=float)
    pin.framesForwardKinematics(m, d, q)
    start = d.oMf[fid]
    p0, r0 = start.translation.copy(), start.rotation.copy()
    dp = np.asarray(target_pos, float) - p0
    turn = pin.log3(r0.T @ np.asarray(target_rot, float))  # in the start frame
    length, angle = float(np.linalg.norm(dp)), float(np.linalg.norm(turn))
    v, a = limits.v_max, limits.a_max
    rates, accels = [], []
    if arc is not None:
        progress = arc.progress_limits(limits)
        rates.append(float(progress.v_max[0]) / arc.length)
        accels.append(float(progress.a_max[0]) / arc.length)
        length = angle = 0.0
    if length > 1e-6:
        rates.append(v[0] / length)
        accels.append(a[0] / length)
    if angle > 1e-6:
        rates.append(v[3] / angle)
        accels.append(a[3] / angle)
    if not rates:
        return 1.0
    sdd = min(accels)
    sd = min(rates)
    ds = 1.0 / PATH_SAMPLES
    path = np.empty((PATH_SAMPLES + 1, len(q)))
    path[0] = q
    err, damp = np.empty(6), IK_DAMPING * np.eye(6)
    for i in range(1, PATH_SAMPLES + 1):
        s = i * ds
        J = pin.computeFrameJacobian(m, d, q, fid, pin.LOCAL_WORLD_ALIGNED)  # (and the frame's placement)
        now = d.oMf[fid]
        if arc is None:
            err[:3] = p0 + s * dp - now.translation
            err[3:] = pin.log3(r0 @ pin.exp3(s * turn) @ now.rotation.T)  # world frame
        else:
            err[:3] = arc.point(s * arc.length) - now.translation
            err[3:] = pin.log3(arc.rot(s * arc.length) @ now.rotation.T)
        q = q + J.T @ np.linalg.solve(J @ J.T + damp, err)
        path[i] = q
    dq = np.gradient(path, ds, axis=0)  # q'(s)
    ddq = np.gradient(dq, ds, axis=0)  # q''(s)
    # the progress's trapezoidal profile: ṡ(s) and s̈(s) (accelerating, cruising, braking)
    s = np.linspace(0.0, 1.0, PATH_SAMPLES + 1)
    rise, fall = np.sqrt(2.0 * sdd * s), np.sqrt(2.0 * sdd * (1.0 - s))
    rate = np.minimum(sd, np.minimum(rise, fall))
    acc = np.where(rise < np.minimum(sd, fall), sdd, np.where(fall < np.minimum(sd, rise), -sdd, 0.0))
    lim = robot.limits
    k_vel = float(np.max(np.abs(dq) * rate[:, None] / (VELOCITY_SHARE * lim.qd_max)))
    k_acc = float(np.max(np.abs(dq * acc[:, None] + ddq * (rate * rate)[:, None]) / lim.qdd_max))
    return max(1.0, k_vel, math.sqrt(k_acc))


def scaled_limits(limits: MotionLimits, k: float) -> MotionLimits:
    """``limits`` for the plan slowed by the time-scaling k: v/k, a/k², j/k³ (the same path)."""
    if k == 1.0:
        return limits
    return MotionLimits(limits.v_max / k, limits.a_max / k**2, limits.j_max / k**3, limits.norm_groups)
