"""Sensing: from the plant's measured state to the controller's ``Measurement`` inputs.

Each cycle: the joint state Algorithm 1 runs on (``control_state``), the kinematics snapshot at it,
the camera's features, the measured-state snapshot and tracking errors (position mode), and the
external force estimate (momentum observer, or the ideal wrist sensor for comparison).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Callable, Mapping

import numpy as np

from reactive_lang.robot.model import RobotModel, Snapshot
from reactive_lang.robot.observer import MomentumObserver
from reactive_lang.vision.camera import CameraPipeline, Features

#: Position mode: command-to-measurement deviation that triggers a re-synchronisation [rad].
RESYNC_RAD = 0.05


@dataclass(frozen=True)
class Sensed:
    """One cycle's sensing.

    Attributes:
        snapshot: kinematics and dynamics at the control state.
        measured: the snapshot at the measured joint state (TCP and elbow frames at least).
        features: the camera's features of the scene's first object, or None.
        object_features: each object's features by name (an object not detected yet is None).
        force: estimated external force at the TCP [N], shape (3,).
        tau_ext: external joint torque to compensate (torque mode), or None [N·m] (n,).
        tracking: measured minus controlled frame positions [m] (F, 3), or None (torque mode).
        joint_tracking: measured minus controlled (q, q̇) [rad, rad/s] (2, n), or None.
        snapshot_us: time the control snapshot took [µs].
    """

    snapshot: Snapshot
    measured: Snapshot
    features: Features | None
    object_features: Mapping[str, Features | None]
    force: np.ndarray
    tau_ext: np.ndarray | None
    tracking: np.ndarray | None
    joint_tracking: np.ndarray | None
    snapshot_us: float


class Sensing:
    """The sensing stage of one run.

    Args:
        robot: the controller's model.
        frames: the frames the control snapshot carries.
        axis_mode: ``position`` (the axis PD tracks the command, Fig. 2b) or ``torque`` (Fig. 2a).
        force: ``observer`` (sensorless momentum observer, the paper's setting) or ``ideal``.
        camera: the camera pipeline of each scene object, by name (the first object's features
            are ``features``, every object's ``object_features``), or None.
        occluded: whether the scenario hides the object at a time [s].
        wrench: the ideal wrist sensor's wrench [N, N·m] (6,) (``force = "ideal"``).
        event: records an event (kind, detail).
        q0, qd0: the joint state at the start [rad, rad/s] (n,).
        period: control period [s].
    """

    def __init__(self, robot: RobotModel, frames: tuple[str, ...], axis_mode: str, force: str,
                 camera: Mapping[str, CameraPipeline] | None, occluded: Callable[[float], bool], wrench: Callable[[], np.ndarray],
                 event: Callable[[str, str], None], q0: np.ndarray, qd0: np.ndarray, period: float):
        self.robot, self.frames, self.axis_mode, self.force_source = robot, frames, axis_mode, force
        self.camera, self._occluded, self._wrench, self._event = camera, occluded, wrench, event
        self.period = period
        self.observer = MomentumObserver(robot)
        self.arm_frames = robot.spec.arm_frames
        self._carried: tuple | None = None  # the families whose frames ``carry`` added last
        self.qc, self.qdc = np.array(q0, float), np.array(qd0, float)
        self.force = np.zeros(3)
        self.features: Features | None = None
        #: each object's features, by name (None before its first detection); empty without a camera
        self.object_features: dict[str, Features | None] = {}
        self._hidden = False
        self._commanded = False
        self._tools: dict[str, object] = {}  # the tools the snapshots carry, by frame

    def use_tool(self, tool) -> None:
        """Carry ``tool``'s frame (a ``robot.tool.Tool``; None: nothing) in the snapshots from
        now on, next to the TCP and the elbow (its tracking error is measured like theirs); the
        model gets the frame, or the tool's new geometry, once."""
        if tool is None or self._tools.get(tool.frame) is tool:
            return
        self._tools[tool.frame] = tool
        self.robot.add_tool(tool)
        if tool.frame not in self.frames:
            n = len(self.arm_frames)
            self.arm_frames = self.arm_frames + (tool.frame,)
            self.frames = self.frames[:n] + (tool.frame,) + self.frames[n:]

    def carry(self, families: tuple) -> None:
        """Carry in the snapshots from now on every frame the constraint families ``families``
        read (their ``needs``: any link or frame of the robot's model) that they do not carry yet
        (cheap when ``families`` is the last call's)."""
        if families is self._carried:
            return
        self._carried = families
        extra = [f for c in families for f in getattr(c, "needs", ()) if f not in self.frames]
        if extra:
            self.frames = self.frames + tuple(dict.fromkeys(extra))

    def carried(self, sensed: Sensed, families: tuple) -> Sensed:
        """``sensed`` with every frame ``families`` read (``carry``): itself where its snapshot
        has them, else with the control snapshot taken again at the same joint state with the
        frames added (their tracking error zero, as every frame's beyond the arm's).  For a loop
        that senses before it knows the plan (``rl.Executor``): the plan's first cycle has its
        families' frames."""
        self.carry(families)
        snap = sensed.snapshot
        if snap.frame_names == self.frames:
            return sensed
        s0 = time.perf_counter()
        again = self.robot.snapshot(snap.q, snap.qd, self.frames)
        tracking = sensed.tracking
        if tracking is not None:
            tracking = np.zeros_like(again.pos)
            tracking[: len(sensed.tracking)] = sensed.tracking
        return replace(sensed, snapshot=again, tracking=tracking,
                       snapshot_us=sensed.snapshot_us + (time.perf_counter() - s0) * 1e6)

    def control_state(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The joint state Algorithm 1 runs on.

        In ``position`` mode (Fig. 2b) it is the commanded state integrated by eq. (9): the axis
        controller keeps the arm on it within its tracking error, which the robust bounds cover
        (the paper's 1 mm / 1 mm/s on walls "due to the discrete time implementation").  Planning
        from the encoder reading instead would leave the axis PD nothing to hold.  If the arm is
        nevertheless displaced far from the command (a collision), the state is re-synchronised to
        the measurement and an event logged.  In ``torque`` mode there is no inner loop: the
        measured state is used.
        """
        if self.axis_mode == "torque":
            return q, qd
        off = float(np.max(np.abs(q - self.qc)))
        if off > RESYNC_RAD:
            self._event("resync", f"arm {off:.3f} rad off its command; re-planning from the measured state")
            self.qc, self.qdc = q.copy(), qd.copy()
        return self.qc, self.qdc

    def commanded(self, q_next: np.ndarray, qd_next: np.ndarray) -> None:
        """The command sent for the next period (position mode plans from it)."""
        self.qc, self.qdc = q_next, qd_next
        self._commanded = True

    def sense(self, t: float, q_meas: np.ndarray, qd_meas: np.ndarray, tau_applied: np.ndarray,
              tau_ext: np.ndarray | None = None, features: Mapping[str, Features | None] | None = None) -> Sensed:
        """One cycle's sensing from the measured joint state.

        Args:
            t: time [s].
            q_meas, qd_meas: measured joint positions [rad] and velocities [rad/s] (n,).
            tau_applied: the motor torques the plant applied over the last period [N·m] (n,)
                (the observer's input).
            tau_ext: a measured external joint torque [N·m] (n,) to use instead of the observer's
                estimate (a joint torque sensor), or None.
            features: each object's features by name when they come from outside (no ``camera``
                pipeline), or None.
        """
        q, qd = self.control_state(q_meas, qd_meas)
        s0 = time.perf_counter()
        snap = self.robot.snapshot(q, qd, self.frames)
        snapshot_us = (time.perf_counter() - s0) * 1e6
        if self.camera:
            hidden = self._occluded(t)
            if hidden != self._hidden:
                self._hidden = hidden
                self._event("occlusion", "object hidden" if hidden else "object visible again")
            eye = snap.frame(self.robot.spec.camera.name)
            self.object_features = {name: cam.update(t, eye, hidden) for name, cam in self.camera.items()}
            self.features = next(iter(self.object_features.values()))
        else:
            self.object_features = features if features is not None else {}
            self.features = next(iter(self.object_features.values()), None)
        measured = snap
        tracking = joint_tracking = None
        if self.axis_mode == "position":
            n = len(self.arm_frames)
            measured = self.robot.snapshot(q_meas, qd_meas, frames=self.arm_frames)
            tracking = np.zeros_like(snap.pos)  # the camera's error is left to the feature bounds
            tracking[:n] = measured.pos - snap.pos[:n]
            joint_tracking = np.stack([q_meas - q, qd_meas - qd])
        tcp_jac = measured.frame(self.robot.spec.tcp).jac
        if tau_ext is not None:
            self.force = self.observer.wrench(tcp_jac, tau_ext)
        elif self.force_source == "ideal":
            wrench = self._wrench()
            self.force = wrench[:3]
            tau_ext = tcp_jac.T @ wrench
        elif self._commanded:  # from the first period with a command: before it no torque was applied
            tau_ext = self.observer.update(q_meas, qd_meas, tau_applied, measured.mass, measured.friction, self.period)
            self.force = self.observer.wrench(tcp_jac)
        if self.axis_mode != "torque":
            tau_ext = None  # position mode: the axis PD holds the arm; the estimate only feeds admittance
        return Sensed(snap, measured, self.features, self.object_features, self.force, tau_ext, tracking, joint_tracking, snapshot_us)
