"""The controller's robot model: pinocchio built from the same file that MuJoCo simulates.

One file (``sim/assets/arm.xml``, or a profile's MJCF/URDF, ``robot/loader.py``), two engines: MuJoCo integrates the plant, pinocchio gives the
controller kinematics and dynamics.  ``tests/test_model.py`` checks that they agree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from reactive_lang.jit import njit
from reactive_lang.robot.friction import TAU_F, TAU_F_MAX, TAU_F_MIN, FrictionModel, bounds_into
from reactive_lang.robot.spec import JointLimits, RobotSpec, default_spec

__all__ = ["DEFAULT_FRAMES", "FrameState", "JointLimits", "RobotModel", "Snapshot", "plant_friction"]

#: The default arm's TCP, elbow and eye-in-hand camera frames (``RobotSpec.frames`` in general).
DEFAULT_FRAMES = ("tcp", "elbow", "eye")


@dataclass(slots=True)
class FrameState:
    """Kinematics of one frame, world-aligned (pinocchio LOCAL_WORLD_ALIGNED).

    Attributes:
        pos: origin position in the world [m], shape (3,).
        rot: orientation, world_R_frame, shape (3, 3).
        jac: Jacobian [linear; angular] of the origin, shape (6, n).
        jdot_qdot: J̇q̇ [linear (classical) m/s^2; angular rad/s^2], shape (6,).
    """

    pos: np.ndarray
    rot: np.ndarray
    jac: np.ndarray
    jdot_qdot: np.ndarray


@dataclass(slots=True)
class Snapshot:
    """Everything the controller needs about the robot at one cycle, computed once.

    The frames' quantities are stored stacked (one row per frame, in ``frame_names`` order) so
    constraint kernels read them in one call; ``frames``/``frame(name)`` give per-frame views.

    Attributes:
        q, qd: joint positions [rad] and velocities [rad/s], shape (n,).
        frame_names: the frames carried, in stacking order.
        pos: frame origins in the world [m], shape (F, 3).
        rot: world_R_frame, shape (F, 3, 3).
        jac: Jacobians [linear; angular], LOCAL_WORLD_ALIGNED, shape (F, 6, n).
        jdot_qdot: J̇q̇ [m/s², rad/s²], shape (F, 6).
        mass: inertia matrix B(q) [kg·m^2], shape (n, n), symmetric.
        bias: h(q, qd), Coriolis/centrifugal and gravity torques [N·m], shape (n,).
        friction: modelled friction tau_f(q, qd) [N·m], shape (n,).
        friction_min, friction_max: its variability bounds (eq. 28) [N·m], shape (n,).
    """

    q: np.ndarray
    qd: np.ndarray
    frame_names: tuple[str, ...]
    pos: np.ndarray
    rot: np.ndarray
    jac: np.ndarray
    jdot_qdot: np.ndarray
    mass: np.ndarray
    bias: np.ndarray
    friction: np.ndarray
    friction_min: np.ndarray
    friction_max: np.ndarray

    def frame(self, name: str) -> FrameState:
        """The named frame's state (views of the stacked arrays); ``KeyError`` lists the frames."""
        try:
            k = self.frame_names.index(name)
        except ValueError:
            raise KeyError(f"frame {name!r} not in snapshot; have {sorted(self.frame_names)}") from None
        return FrameState(self.pos[k], self.rot[k], self.jac[k], self.jdot_qdot[k])

    def index(self, name: str) -> int:
        """Row of ``name`` in the stacked arrays; ``KeyError`` lists the frames."""
        try:
            return self.frame_names.index(name)
        except ValueError:
            raise KeyError(f"frame {name!r} not in snapshot; have {sorted(self.frame_names)}") from None


@njit(cache=True)
def _finish(poses, joint_jac, support, upper, qd, viscous, coulomb, band_const, band_visc, v_eps, pos, rot, jac, mass,
            friction):
    """The snapshot's numerics in one call: frame positions pos (F, 3) and rotations rot
    (F, 3, 3) from their homogeneous poses (F, 4, 4); the frames' Jacobians jac (F, 6, n),
    LOCAL_WORLD_ALIGNED, from the joints' world Jacobian ``joint_jac`` (6, n) (pinocchio's
    ``data.J``): on each column of a joint that supports frame k (``support`` (F, n) bool),
    [v - p × ω; ω] with p the frame's origin, zero elsewhere, the arithmetic of pinocchio's
    ``getFrameJacobian`` (the same to the bit, tests/test_model.py); the full symmetric B(q) mass
    (n, n) from the upper triangle of ``upper`` (n, n) that pinocchio fills; and the friction
    bounds (``FrictionModel.bounds``: qd (n,), the model's viscous .. band_visc (n,) and v_eps)
    into friction (3, 1, n), rows ``friction.TAU_F``, ``TAU_F_MIN``, ``TAU_F_MAX``."""
    for k in range(poses.shape[0]):
        for i in range(3):
            pos[k, i] = poses[k, i, 3]
            for j in range(3):
                rot[k, i, j] = poses[k, i, j]
        px, py, pz = poses[k, 0, 3], poses[k, 1, 3], poses[k, 2, 3]
        for c in range(joint_jac.shape[1]):
            if support[k, c]:
                wx, wy, wz = joint_jac[3, c], joint_jac[4, c], joint_jac[5, c]
                jac[k, 0, c] = joint_jac[0, c] - (py * wz - pz * wy)
                jac[k, 1, c] = joint_jac[1, c] - (pz * wx - px * wz)
                jac[k, 2, c] = joint_jac[2, c] - (px * wy - py * wx)
                jac[k, 3, c], jac[k, 4, c], jac[k, 5, c] = wx, wy, wz
            else:
                for i in range(6):
                    jac[k, i, c] = 0.0
    n = upper.shape[0]
    for i in range(n):
        for j in range(i, n):
            mass[i, j] = mass[j, i] = upper[i, j]
    bounds_into(qd.reshape(1, n), viscous, coulomb, band_const, band_visc, v_eps, friction)


#: A profile robot's controller friction (``plant_friction``): the variability band's constant
#: part covers this multiple of the model's dry friction (static friction at rest, where the smooth
#: Coulomb term is zero, and the sweep's ±20 % friction scale) plus a floor [N·m]; its viscous
#: part this fraction of the model's damping plus a floor [N·m·s/rad].
BAND_CONST_SCALE, BAND_CONST_FLOOR = 1.5, 0.05
BAND_VISC_SCALE, BAND_VISC_FLOOR = 0.5, 0.05


def plant_friction(spec: RobotSpec) -> FrictionModel:
    """The controller's default friction model for a profile's robot, from its model's joint
    damping (viscous) and frictionloss (Coulomb) — the profile's ``[friction]`` table where it has
    one — with the robust variability bands built on them (``BAND_*``).  (The default arm keeps
    ``FrictionModel()``'s datasheet guess; ``rlang identify`` replaces either.)"""
    mj = spec.mujoco_model()
    dofs = [int(mj.jnt_dofadr[mj.joint(name).id]) for name in spec.joint_names]
    damping, dry = mj.dof_damping[dofs].copy(), mj.dof_frictionloss[dofs].copy()
    return FrictionModel(viscous=damping, coulomb=dry, band_const=BAND_CONST_SCALE * dry + BAND_CONST_FLOOR,
                         band_visc=BAND_VISC_SCALE * damping + BAND_VISC_FLOOR)


def lock_fingers(model: pin.Model, spec: RobotSpec) -> pin.Model:
    """``model`` without the gripper's finger joints, each locked at its ``opening``
    (``pinocchio.buildReducedModel``): the controller's model has the arm's joints only; the
    fingers' mass stays, at the start opening (15 g moving by 2 cm on the default arm)."""
    if spec.gripper is None:
        return model
    q = pin.neutral(model)
    ids = []
    for name, value in zip(spec.gripper.joints, spec.gripper.opening):
        jid = model.getJointId(name)
        ids.append(jid)
        q[model.joints[jid].idx_q] = value
    return pin.buildReducedModel(model, ids, q)


class RobotModel:
    """Pinocchio model of the arm plus its limits and friction model.

    Args:
        spec: the robot description (default: the project's own arm).
        friction: the controller's friction model (default: ``FrictionModel()`` for the default
            arm, ``plant_friction(spec)`` for a profile's robot).

    Raises:
        ValueError: a friction model for another number of joints.
    """

    @classmethod
    def kinematics_of(cls, spec: RobotSpec) -> "RobotModel":
        """The kinematic model the compiler checks ``spec``'s postures with (start poses, joint
        goals), built once and kept with the spec (``RobotSpec.keep("start_model")``: a check in
        the language server builds no model per keystroke).  Single-threaded use only: it keeps
        pinocchio's working data."""
        return spec.cached("start_model") or spec.keep("start_model", cls(spec))

    def __init__(self, spec: RobotSpec | None = None, friction: FrictionModel | None = None) -> None:
        self.spec = spec or default_spec()
        if self.spec.source is None:  # the default arm: its MJCF, the fingers locked at their opening
            self.model = lock_fingers(pin.buildModelFromMJCF(str(self.spec.model_path)), self.spec)
            self._add_cameras(self.spec.mujoco_model())
        else:  # a profile's robot: built (and checked against MuJoCo) by the loader
            from reactive_lang.robot.loader import pinocchio_model

            self.model = pinocchio_model(self.spec)
        self.data = self.model.createData()
        self.nq = self.model.nq
        self.friction_model = friction or (FrictionModel() if self.spec.source is None else plant_friction(self.spec))
        if self.friction_model.viscous.shape != (self.nq,):
            raise ValueError(f"friction model for {self.friction_model.viscous.shape[0]} joints, "
                             f"robot '{self.spec.name}' has {self.nq}")
        self.joint_names = tuple(self.model.names[i] for i in range(1, self.model.njoints))
        self.limits = self.spec.limits
        self._frame_ids = {f.name: i for i, f in enumerate(self.model.frames)}
        self._ids: dict[tuple[str, ...], tuple[tuple[int, ...], np.ndarray]] = {}  # (``_layout``)
        self._bare_inertia: pin.Inertia | None = None  # the TCP link's own, while a payload is set
        #: the payload carried now [kg] (``set_payload``)
        self.payload_kg = 0.0

    # ------------------------------------------------------------------ construction
    def _add_cameras(self, mj) -> None:
        """Add every MJCF camera of ``mj`` (a ``mujoco.MjModel``) as a pinocchio frame (the parser
        skips cameras).

        The frame keeps MuJoCo's camera convention: it looks along its -z axis, y up.
        """
        from reactive_lang.mjgl import mujoco

        for cam in range(mj.ncam):
            name = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_CAMERA, cam)
            body = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_BODY, int(mj.cam_bodyid[cam]))
            parent = self.model.frames[self.model.getFrameId(body)]
            w, x, y, z = mj.cam_quat[cam]
            local = pin.SE3(pin.Quaternion(w, x, y, z).matrix(), mj.cam_pos[cam].copy())
            self.model.addFrame(
                pin.Frame(name, parent.parentJoint, self.model.getFrameId(body),
                          parent.placement * local, pin.FrameType.OP_FRAME)
            )
        self.data = self.model.createData()

    # ------------------------------------------------------------------ payload
    def set_payload(self, mass: float, pos: np.ndarray | None = None, radius: float = 0.0) -> None:
        """Carry a payload from now on (a held object): ``mass`` [kg], a solid sphere of ``radius``
        [m] centred at ``pos`` [m] (3,) in the TCP frame (default: at the TCP), added to the
        inertia of the TCP's link, so that B(q), h(q, q̇), the torque limits' rows and the force
        observer include it.  ``mass`` 0 removes it (the link's own inertia back)."""
        fid = self.frame_id(self.spec.tcp)
        frame = self.model.frames[fid]
        joint = frame.parentJoint
        if self._bare_inertia is None:
            self._bare_inertia = self.model.inertias[joint].copy()
        inertia = self._bare_inertia.copy()
        if mass > 0.0:
            lever = frame.placement.act(np.zeros(3) if pos is None else np.asarray(pos, float))
            inertia = inertia + pin.Inertia(float(mass), lever, np.eye(3) * (0.4 * mass * radius * radius))
        self.model.inertias[joint] = inertia
        self.payload_kg = max(float(mass), 0.0)

    def add_tool(self, tool) -> str:
        """Add ``tool`` (a ``robot.tool.Tool``) as a frame fixed to the TCP and return its frame
        name; a tool of that name already in the model takes the new geometry (a REPL session that
        declares it again)."""
        name = tool.frame
        tcp_id = self.frame_id(self.spec.tcp)
        tcp = self.model.frames[tcp_id]
        placement = tcp.placement * pin.SE3(np.array(tool.rot, float), np.array(tool.pos, float))
        if name in self._frame_ids:
            self.model.frames[self._frame_ids[name]].placement = placement
            return name
        self.model.addFrame(pin.Frame(name, tcp.parentJoint, tcp_id, placement, pin.FrameType.OP_FRAME))
        self.data = self.model.createData()
        self._frame_ids[name] = self.model.getFrameId(name)
        return name

    # ------------------------------------------------------------------ queries
    def frame_id(self, name: str) -> int:
        """Pinocchio frame index of ``name``; ``KeyError`` if the MJCF has no such site/camera."""
        try:
            return self._frame_ids[name]
        except KeyError:
            raise KeyError(f"robot has no frame {name!r}") from None

    def _layout(self, frames: tuple[str, ...]) -> tuple[tuple[int, ...], np.ndarray]:
        """The frames' pinocchio indices and which velocity coordinates move each of them: (F,)
        and (F, nv) bool (a frame's parent joint and that joint's ancestors)."""
        ids = tuple(self.frame_id(name) for name in frames)
        support = np.zeros((len(ids), self.model.nv), np.bool_)
        for k, fid in enumerate(ids):
            for joint in self.model.supports[self.model.frames[fid].parentJoint]:
                if joint > 0:
                    jm = self.model.joints[joint]
                    support[k, jm.idx_v:jm.idx_v + jm.nv] = True
        return ids, support

    def snapshot(self, q: np.ndarray, qd: np.ndarray, frames: tuple[str, ...] | None = None) -> Snapshot:
        """Compute the cycle's kinematic and dynamic quantities at (q, qd).

        Args:
            q: joint positions [rad], shape (n,).
            qd: joint velocities [rad/s], shape (n,).
            frames: names of the frames to include (default: TCP, elbow and camera,
                ``DEFAULT_FRAMES``; TCP and elbow for a robot without a camera).

        Returns:
            A Snapshot whose arrays are owned by it (safe to keep across cycles).
        """
        if frames is None:
            frames = DEFAULT_FRAMES if self.spec.camera is not None else self.spec.arm_frames
        m, d, n = self.model, self.data, self.nq
        q = np.array(q, dtype=float)
        qd = np.array(qd, dtype=float)
        # One pass gives the joint placements, velocities and accelerations at q̈ = 0 (their frame
        # values are J̇q̇, checked against finite differences in tests/test_model.py), the joint
        # Jacobians, M (upper triangle) and nle: cheaper than the four separate calls
        pin.computeAllTerms(m, d, q, qd)
        layout = self._ids.get(frames)
        if layout is None:
            layout = self._ids[frames] = self._layout(frames)
        ids, support = layout
        count = len(ids)
        poses, jdqd = np.empty((count, 4, 4)), np.empty((count, 6))
        world, update, accel = pin.LOCAL_WORLD_ALIGNED, pin.updateFramePlacement, pin.getFrameClassicalAcceleration
        for k in range(count):
            fid = ids[k]
            poses[k] = update(m, d, fid).homogeneous
            jdqd[k] = accel(m, d, fid, world).vector
        pos, rot, jac = np.empty((count, 3)), np.empty((count, 3, 3)), np.empty((count, 6, n))
        mass, friction = np.empty((n, n)), np.empty((3, 1, n))
        fm = self.friction_model
        _finish(poses, d.J, support, d.M, qd, fm.viscous, fm.coulomb, fm.band_const, fm.band_visc, fm.v_eps, pos, rot,
                jac, mass, friction)
        return Snapshot(q, qd, frames, pos, rot, jac, jdqd, mass, d.nle.copy(), friction[TAU_F, 0],
                        friction[TAU_F_MIN, 0], friction[TAU_F_MAX, 0])

    def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """RNEA torques B(q) qdd + h(q, qd) [N·m], shape (n,), without friction."""
        return pin.rnea(self.model, self.data, q, qd, qdd).copy()

    def inverse_kinematics(self, pos: np.ndarray, rot: np.ndarray, seed: np.ndarray, frame: str = "tcp",
                           margin: float = 0.05, iterations: int = 300) -> np.ndarray | None:
        """Joint positions putting ``frame`` at (pos [m] (3,), rot (3, 3)), from ``seed`` (n,).

        Damped least squares on the frame's error (position, rotation vector in the world), each
        iterate clamped ``margin`` [rad] inside the joint limits, so the solution stays in the
        seed's posture family.  Returns None unless it converges to 0.1 mm and 1 mrad.
        """
        m, d = self.model, self.data
        fid = self.frame_id(frame)
        lo, hi = self.limits.q_min + margin, self.limits.q_max - margin
        q = np.clip(np.array(seed, dtype=float), lo, hi)
        err = np.empty(6)
        for _ in range(iterations):
            pin.forwardKinematics(m, d, q)
            oMf = pin.updateFramePlacement(m, d, fid)
            err[:3] = pos - oMf.translation
            err[3:] = pin.log3(rot @ oMf.rotation.T)
            if np.linalg.norm(err[:3]) < 1e-4 and np.linalg.norm(err[3:]) < 1e-3:
                return q
            J = pin.computeFrameJacobian(m, d, q, fid, pin.LOCAL_WORLD_ALIGNED)
            step = J.T @ np.linalg.solve(J @ J.T + 1e-4 * np.eye(6), err)
            q = np.clip(q + step, lo, hi)
        return None

    def frame_pose(self, q: np.ndarray, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(position [m] (3,), rotation (3, 3)) of a frame at q."""
        pin.framesForwardKinematics(self.model, self.data, q)
        oMf = self.data.oMf[self.frame_id(name)]
        return oMf.translation.copy(), oMf.rotation.copy()

    def lowest_point(self, q: np.ndarray) -> tuple[str, float]:
        """(name, height [m]) of the lowest of the moving joints' origins and the TCP at q: where
        the arm goes lowest in that posture, by its kinematic chain (a link reaches from one joint
        to the next)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        points = [(self.model.names[j], float(self.data.oMi[j].translation[2])) for j in range(2, self.model.njoints)]
        points.append(("tcp", float(self.data.oMf[self.frame_id(self.spec.tcp)].translation[2])))
        return min(points, key=lambda p: p[1])
