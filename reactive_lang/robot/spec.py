"""The robot description: every fact about an arm that the layers above the model rely on.

One ``RobotSpec`` is loaded next to the model and passed down: the compiler checks reach and
joint limits against it, the runtime picks the snapshot's frames and the start posture from it,
the constraint families read the sight links and the camera from it, the simulator builds its
plant and axis controllers from it.  No other module names a frame, a link or a limit of a
particular arm, and every shape follows ``nq``.

The project's own arm (``sim/assets/arm.xml``) is ``default_spec()``; other arms come from a
TOML profile (``robot/profile.py``: ``load_robot(name_or_path)``, the built-ins in ``profiles/``).
Whatever the model calls its frames, the models built from a spec (``spec.mujoco_model()``,
``RobotModel(spec)``) carry the uniform frames ``spec.tcp`` (``"tcp"``), ``spec.elbow``
(``"elbow"``) and the camera ``spec.camera.name`` (``"eye"``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from reactive_lang.errors import RobotError as _PublicRobotError
from reactive_lang.paths import ARM_XML

if TYPE_CHECKING:  # the simulator's library, loaded where used: the language layer imports this module
    from reactive_lang.mjgl import mujoco
TCP, ELBOW, EYE = "tcp", "elbow", "eye"


class RobotError(_PublicRobotError, ValueError):
    """A robot profile or model cannot be used; the message names the file, the key and what is
    allowed (``file:line: key: message``).

    Attributes:
        file: the profile or model file ("" when unknown).
        key: the offending key ("" when the file as a whole is at fault).
        line: its line in the file (1-based; 0 when unknown).
        column: its column in that line (1-based; 0 when unknown).
    """

    def __init__(self, message: str, file: str | Path = "", key: str = "", line: int = 0, column: int = 0) -> None:
        self.file, self.key, self.line, self.column, self.detail = str(file), key, line, column, message
        where = self.file + (f":{line}" if line else "") + (f":{column}" if line and column else "")
        super().__init__(": ".join(x for x in (where, f"'{key}'" if key else "", message) if x))


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits, each shape (n,).

    Attributes:
        q_min, q_max: position limits [rad].
        qd_max: velocity limits [rad/s].
        qdd_max: acceleration (deceleration) capability [rad/s^2].
        tau_max: torque limits [N·m].
    """

    q_min: np.ndarray
    q_max: np.ndarray
    qd_max: np.ndarray
    qdd_max: np.ndarray
    tau_max: np.ndarray


@dataclass(frozen=True)
class CameraSpec:
    """An eye-in-hand camera of the robot's model.

    Attributes:
        name: the camera's name in the MJCF, which is also its frame's name in the pinocchio
            model (MuJoCo's convention: it looks along its -z axis, y up).
        width, height: image size [px].
        fovy_deg: vertical field of view [deg].
    """

    name: str
    width: int
    height: int
    fovy_deg: float


@dataclass(frozen=True)
class CameraMount:
    """Where a profile's eye-in-hand camera is: a camera of the model, or a mount on a frame.

    Attributes:
        model_camera: the model's camera to use (renamed ``eye`` in the loaded models), or None.
        frame: the body/link (or MJCF site) the camera is fixed to, when ``model_camera`` is None.
        pos: its position in that frame [m], shape (3,).
        quat: its orientation in that frame (w, x, y, z), MuJoCo's camera convention (looks along
            -z, y up), shape (4,).
        fovy_deg: vertical field of view [deg]; width, height: resolution [px].
    """

    model_camera: str | None = None
    frame: str | None = None
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    fovy_deg: float = 60.0
    width: int = 320
    height: int = 240


@dataclass(frozen=True)
class GripperSpec:
    """A gripper's finger joints (not part of the arm's ``nq``: the controller's model holds them
    at ``opening``).

    Attributes:
        joints: the finger joints' names in the model.
        lower, upper: each finger joint's range [m or rad], shape (k,).
        opening: the position they start at (and where the controller's model holds them) [m or
            rad], shape (k,).
        actuators: the plant's position actuators of the fingers, one per joint, or () when the
            plant holds the fingers welded at ``opening`` (a profile's ``[gripper] held = true``).
        force_max: the largest grip force per finger [N].
        stiffness, damping: the finger servos' gains [N/m, N·s/m] where the plant builds them (a
            profile's hand; the default arm's are ``arm.xml``'s, the same values).
        grip_depth: ``Grasp`` closes the fingers with the object's centre this far above the TCP
            [m] (the tool pointing down): where the pads hold it best.  The default arm's pads
            reach 3.6 mm below its TCP and 50 mm above it (0.015: gripped at the TCP, a ball slid
            off their tips); a profile's TCP is between the fingertips' pads (0 by default).
    """

    joints: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    opening: tuple[float, ...]
    actuators: tuple[str, ...] = ()
    force_max: float = 70.0
    stiffness: float = 2000.0
    damping: float = 40.0
    grip_depth: float = 0.015

    @property
    def actuated(self) -> bool:
        """The plant moves the fingers (``Open``, ``Close``, ``Grasp`` work)."""
        return bool(self.actuators)

    @property
    def max_width(self) -> float:
        """The widest opening between the pads [m] (the fingers' upper limits summed)."""
        return float(sum(self.upper))


@dataclass(frozen=True, slots=True)
class GripperCommand:
    """What the fingers are asked to do (a runner's ``Drive``, the plant's ``command_gripper``).

    Attributes:
        width: the opening between the pads to go to [m].
        force: the largest force each finger may close with [N].
        speed: how fast the opening changes [m/s].
    """

    width: float
    force: float
    speed: float


@dataclass(frozen=True)
class ModelSource:
    """How a profile's models are built from its model file (``robot/loader.py``).

    Attributes:
        path: the MJCF (``.xml``) or URDF (``.urdf``) file.
        format: ``"mjcf"`` or ``"urdf"``.
        package_dirs: folders that ``package://NAME/...`` paths resolve against (URDF meshes).
        tcp_frame: the body/link (or MJCF site) the TCP is fixed to; tcp_offset: in it [m] (3,).
        elbow_frame: the body/link whose origin is the elbow.
        camera: the camera mount, or None.
        damping, frictionloss: the plant's joint friction [N·m·s/rad, N·m] (n,), or None for the
            model's own.
        armature: the joints' rotor inertia reflected through the gears [kg·m²] (n,), in both
            engines, or None for the model's own.
        profile: the profile file (for error messages).
    """

    path: Path
    format: str
    package_dirs: tuple[Path, ...]
    tcp_frame: str
    tcp_offset: tuple[float, float, float]
    elbow_frame: str
    camera: CameraMount | None = None
    damping: tuple[float, ...] | None = None
    frictionloss: tuple[float, ...] | None = None
    profile: Path | None = None
    armature: tuple[float, ...] | None = None


@dataclass(frozen=True)
class RobotSpec:
    """What the controller, the compiler and the simulator know of one arm.

    Attributes:
        name: the robot's name (``rlang robots``, summaries).
        model_path: the robot-only model file (MJCF) both engines are built from.
        joint_names: the actuated joints, in the model's order, shape (n,).
        tcp: the tool centre point's frame (a site of the model) [the tool's z axis is its z].
        elbow: the frame the elbow walls act on.
        camera: the eye-in-hand camera, or None.
        sight_links: bodies whose capsules can come between the camera and the object.
        home: the default start posture [rad], shape (n,).
        limits: joint position, velocity, acceleration and torque limits.
        shoulder: centre of the reachable sphere [m], shape (3,).
        reach_m: its radius [m]: Cartesian targets farther from ``shoulder`` are refused.
        axis_bandwidth: bandwidth of the simulated position-mode axis controller [rad/s].
        axis_damping: its damping ratio.
        tool_down: the default tool orientation world_R_tcp (pointing down), shape (3, 3).
        source: how the models are built (None: ``model_path`` is read as it is, the default arm).
        gripper: the gripper's finger joints, or None.
        profile_path: the profile the spec was loaded from, or None.
    """

    name: str
    model_path: Path
    joint_names: tuple[str, ...]
    tcp: str
    elbow: str
    camera: CameraSpec | None
    sight_links: tuple[str, ...]
    home: np.ndarray
    limits: JointLimits
    shoulder: np.ndarray
    reach_m: float
    axis_bandwidth: float = 2 * math.pi * 20.0
    axis_damping: float = 1.0
    tool_down: np.ndarray = field(default_factory=lambda: np.diag([1.0, -1.0, -1.0]))
    source: ModelSource | None = None
    gripper: GripperSpec | None = None
    profile_path: Path | None = None
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __getstate__(self) -> dict:
        """Pickled without the built models (sweep workers rebuild them on first use)."""
        state = dict(self.__dict__)
        state["_cache"] = {}
        return state

    def __setstate__(self, state: dict) -> None:
        for key, value in state.items():
            object.__setattr__(self, key, value)

    # ------------------------------------------------------------------ the models
    def mjspec(self) -> mujoco.MjSpec:
        """A fresh ``MjSpec`` of the robot alone, with the uniform frames (``tcp``, ``elbow``,
        camera ``eye``) and the gripper's fingers (joints after the arm's, or welded where held):
        what ``World`` builds its plant around."""
        from reactive_lang.mjgl import mujoco

        if self.source is None:
            return mujoco.MjSpec.from_file(str(self.model_path))
        from reactive_lang.robot.loader import build_mjspec

        master = self._cache.get("mjspec")
        if master is None:
            master = self._cache["mjspec"] = build_mjspec(self.source, self.gripper)
        return master.copy()

    def mujoco_model(self) -> mujoco.MjModel:
        """The robot-only MuJoCo model (compiled ``mjspec()``), built once per spec and shared:
        read it, do not modify it (``World`` compiles its own)."""
        model = self._cache.get("mjmodel")
        if model is None:
            if self.source is None:
                from reactive_lang.mjgl import mujoco

                model = mujoco.MjModel.from_xml_path(str(self.model_path))
            else:
                model = self.mjspec().compile()
            self._cache["mjmodel"] = model
        return model

    # ------------------------------------------------------------------ what is built once per spec
    def cached(self, key: str, default=None):
        """What was built for this spec and kept under ``key``, or ``default``.

        The keys in use: ``"mjspec"``, ``"mjmodel"`` (the models above), ``"pinocchio"``
        (``robot/loader.pinocchio_model``), ``"check"`` (``model_check``), ``"load_s"`` (a
        profile's load time [s]), ``"sight_capsules"``, ``"camera_model"``, ``"start_model"`` (the
        kinematic model ``rl.compile`` checks start poses with), ``"home_frames"`` (the TCP's and
        the elbow's positions at ``home``, {"tcp", "elbow"} -> (3,) [m]).  What is kept is not
        pickled: a copy in another process builds its own on first use.
        """
        return self._cache.get(key, default)

    def keep(self, key: str, value):
        """Keep ``value`` as what was built for this spec under ``key`` (see ``cached``); returns it."""
        self._cache[key] = value
        return value

    @property
    def built(self) -> tuple[str, ...]:
        """The keys of what is kept (``cached``), in the order it was built; () for a fresh spec or
        one just unpickled."""
        return tuple(self._cache)

    @property
    def model_check(self):
        """The load-time check of the pinocchio model against MuJoCo's (a ``robot/loader.EngineCheck``:
        the largest disagreements found), or None before the pinocchio model is built
        (``load_profile`` builds and checks it; ``RobotModel(spec)`` for a spec made otherwise)."""
        return self._cache.get("check")

    @property
    def nq(self) -> int:
        """Number of actuated joints."""
        return len(self.joint_names)

    @property
    def arm_frames(self) -> tuple[str, ...]:
        """The frames the walls act on: TCP first, then the elbow."""
        return (self.tcp, self.elbow)

    @property
    def named_frames(self) -> dict[str, str]:
        """The frames programs name (a wall's ``links=``, the start checks) -> the model's frames:
        ``tcp`` and ``elbow``; the one place the vocabulary is written out (a tool adds ``tool``,
        ``lang.modifiers.TOOL_POINT``, where it is active)."""
        return {"tcp": self.tcp, "elbow": self.elbow}

    def frame_positions(self, snapshot) -> dict[str, np.ndarray]:
        """``named_frames``' positions [m] (3,) in ``snapshot`` (a ``robot.model.Snapshot``), copies."""
        return {name: snapshot.frame(frame).pos.copy() for name, frame in self.named_frames.items()}

    @property
    def frames(self) -> tuple[str, ...]:
        """The frames a snapshot carries with the camera on: TCP, elbow, camera, sight links."""
        if self.camera is None:
            return self.arm_frames
        return self.arm_frames + (self.camera.name,) + self.sight_links

    def reach_error(self, target: np.ndarray) -> str | None:
        """Why a Cartesian target [m] (3,) cannot be reached by the TCP, or None if it may be."""
        d = float(np.linalg.norm(np.asarray(target) - self.shoulder))
        if d > self.reach_m:
            return (f"target ({target[0]:.3f}, {target[1]:.3f}, {target[2]:.3f}) m is out of reach "
                    f"({d:.2f} m from the shoulder, reach {self.reach_m:.2f} m)")
        return None

    def joint_limit_error(self, q: np.ndarray) -> str | None:
        """Why a joint goal [rad] (n,) is outside the joint limits, or None."""
        lim = self.limits
        bad = [i for i in range(self.nq) if not lim.q_min[i] <= q[i] <= lim.q_max[i]]
        if not bad:
            return None
        return "joint goal outside the joint limits (" + ", ".join(
            f"{self.joint_names[i]} = {q[i]:.3f} rad, allowed [{lim.q_min[i]:.3f}, {lim.q_max[i]:.3f}]"
            for i in bad) + ")"


def _numeric(model: mujoco.MjModel, name: str) -> np.ndarray:
    from reactive_lang.mjgl import mujoco

    idx = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, name)
    if idx < 0:
        raise ValueError(f"robot MJCF lacks <numeric name='{name}'>")
    adr, size = model.numeric_adr[idx], model.numeric_size[idx]
    return model.numeric_data[adr: adr + size].copy()


def limits_from_mjcf(model: mujoco.MjModel, joints: tuple[str, ...]) -> JointLimits:
    """Joint limits of ``joints`` from an MJCF: ranges, motor ``ctrlrange`` and the
    ``<numeric name="qd_max"/"qdd_max">`` entries."""
    ids = [model.joint(j).id for j in joints]
    dof = {int(model.jnt_dofadr[j]): k for k, j in enumerate(ids)}
    tau = np.zeros(len(joints))
    for a in range(model.nu):
        k = dof.get(int(model.jnt_dofadr[model.actuator_trnid[a, 0]]))
        if k is not None:
            tau[k] = model.actuator_ctrlrange[a, 1]
    rng = np.array([model.jnt_range[j] for j in ids])
    return JointLimits(q_min=rng[:, 0].copy(), q_max=rng[:, 1].copy(), qd_max=_numeric(model, "qd_max"),
                       qdd_max=_numeric(model, "qdd_max"), tau_max=tau)


def camera_from_mjcf(model: mujoco.MjModel, name: str) -> CameraSpec:
    """The camera ``name`` of an MJCF: its resolution and vertical field of view."""
    k = model.camera(name).id
    width, height = (int(x) for x in model.cam_resolution[k])
    return CameraSpec(name, width, height, float(model.cam_fovy[k]))


@lru_cache(maxsize=1)
def default_spec() -> RobotSpec:
    """The project's own 7-DOF arm (``sim/assets/arm.xml``, Panda-like; ``shared/data/panda.md``).

    Its reach is the Panda's from joint 2 (0.855 m) plus the hand (0.107 m) and the TCP offset
    (0.1034 m); the home posture is the Panda's ready pose.  Read from the MJCF once, then from
    the disk cache (``robot/disk_cache.py``: compiling loads no MuJoCo), with the TCP and elbow
    positions at home kept as ``cached("home_frames")``.
    """
    from reactive_lang.robot import disk_cache

    here = Path(__file__).resolve()
    spec, home_frames = disk_cache.load("default-spec", (ARM_XML, here, here.with_name("model.py")),
                                        _build_default_spec)
    spec.keep("home_frames", home_frames)
    return spec


def _build_default_spec() -> tuple[RobotSpec, dict[str, np.ndarray]]:
    """``default_spec`` read from the MJCF, and its frames at home: {"tcp", "elbow"} -> [m] (3,)."""
    from reactive_lang.mjgl import mujoco

    from reactive_lang.robot.model import RobotModel

    model = mujoco.MjModel.from_xml_path(str(ARM_XML))
    joints = tuple(f"joint{i}" for i in range(1, 8))
    spec = RobotSpec(
        name="rlang-arm",
        model_path=ARM_XML,
        joint_names=joints,
        tcp="tcp",
        elbow="elbow",
        camera=camera_from_mjcf(model, "eye"),
        sight_links=tuple(f"link{i}" for i in range(7)),
        home=np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]),
        limits=limits_from_mjcf(model, joints),
        shoulder=np.array([0.0, 0.0, 0.333]),
        reach_m=0.855 + 0.107 + 0.1034,
        gripper=GripperSpec(("finger_joint1", "finger_joint2"), (0.0, 0.0), (0.04, 0.04), (0.022, 0.022),
                            ("finger1", "finger2"), force_max=70.0, grip_depth=0.015),
    )
    kinematics = RobotModel(spec)
    frames = {name: kinematics.frame_pose(spec.home, frame)[0] for name, frame in spec.named_frames.items()}
    return spec, frames
