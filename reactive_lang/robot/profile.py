"""Robot profiles: a TOML file that describes an arm given by an MJCF or URDF file.

``load_profile(path)`` reads one (the keys are in ``docs/robots.md``), builds both models from the
model file, checks pinocchio against MuJoCo (``loader.check_engines``) and returns the
``RobotSpec``; ``load_robot(name_or_path)`` also takes the name of a built-in robot
(``builtin_names()``: the profiles in ``robot/profiles/``, and ``rlang-arm``, the default).
Every error is a ``RobotError`` naming the file, the line, the key and what is allowed.
"""

from __future__ import annotations

import math
import re
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from reactive_lang.inputs import InputError, read_text
from reactive_lang.robot.spec import (
    ELBOW, EYE, TCP, CameraMount, CameraSpec, GripperSpec, JointLimits, ModelSource, RobotError, RobotSpec,
    default_spec,
)

if TYPE_CHECKING:  # the simulator's library, loaded where used: the language layer imports this module
    from reactive_lang.mjgl import mujoco

PROFILES = Path(__file__).resolve().parent / "profiles"
#: The default arm's name (``default_spec().name``), accepted by ``load_robot``.
DEFAULT_NAME = "rlang-arm"

_TOP = {"name", "model", "elbow", "home", "velocity_limits", "acceleration_limits", "torque_limits", "armature",
        "package_dirs", "description", "axis_bandwidth_hz", "tcp", "camera", "gripper", "friction"}
_TABLES = {
    "tcp": {"frame", "offset"},
    "camera": {"name", "frame", "pos", "quat", "rotation", "fovy", "resolution"},
    "gripper": {"joints", "opening", "range", "force", "held", "grip_depth"},
    "friction": {"damping", "frictionloss"},
}
_REQUIRED = ("name", "model", "elbow", "home", "tcp")
#: Hinge joints without a range get these position limits [rad].
UNLIMITED_RANGE = (-2 * math.pi, 2 * math.pi)
#: Default acceleration limit: this fraction of what the torque limit leaves after gravity at home,
#: over the joint's inertia there, capped at ``QDD_CAP`` [rad/s²].
QDD_FRACTION, QDD_CAP = 0.5, 20.0
#: Reach: random postures the search starts from, and the margin added to its maximum [m].
REACH_SAMPLES, REACH_STARTS, REACH_MARGIN_M = 256, 4, 0.005


class _Profile:
    """The parsed TOML with line lookup for located errors."""

    def __init__(self, path: Path):
        self.path = path
        try:
            self.text = read_text(path, "the profile")
        except InputError as exc:
            raise RobotError(f"cannot read the profile: {exc.reason}", path, line=exc.line or 0, column=exc.col or 0) from None
        import tomllib  # here: the default arm (a compile's) is read from no profile

        try:
            self.data = tomllib.loads(self.text)
        except tomllib.TOMLDecodeError as exc:
            line = getattr(exc, "lineno", 0) or int((re.search(r"line (\d+)", str(exc)) or [0, 0])[1])
            raise RobotError(f"not valid TOML: {str(exc).split(' (at')[0]}", path, line=line) from None

    def line(self, key: str) -> int:
        """The line of ``key`` (``table.key`` or ``table`` or a top-level key), 0 if not found."""
        table, _, name = key.rpartition(".")
        if not table and name in _TABLES:
            for i, text in enumerate(self.text.splitlines(), 1):
                if re.match(rf"\s*\[{re.escape(name)}\]", text):
                    return i
        current = ""
        for i, text in enumerate(self.text.splitlines(), 1):
            header = re.match(r"\s*\[([^\]]+)\]", text)
            if header:
                current = header.group(1).strip()
                continue
            if current == table and re.match(rf"\s*{re.escape(name)}\s*=", text):
                return i
        return self.line(table) if table else 0

    def error(self, key: str, message: str) -> RobotError:
        return RobotError(message, self.path, key, self.line(key))

    def get(self, key: str, default: Any = None) -> Any:
        table, _, name = key.rpartition(".")
        node = self.data.get(table, {}) if table else self.data
        return node.get(name, default)

    def string(self, key: str, required: bool = True) -> str | None:
        value = self.get(key)
        if value is None:
            if required:
                raise self.error(key, "missing required key (a string)")
            return None
        if not isinstance(value, str) or not value:
            raise self.error(key, f"must be a non-empty string, got {value!r}")
        return value

    def vector(self, key: str, n: int | None, what: str, required: bool = False,
               positive: bool = False) -> np.ndarray | None:
        value = self.get(key)
        if value is None:
            if required:
                raise self.error(key, f"missing required key ({what})")
            return None
        if not isinstance(value, list) or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                  for x in value):
            raise self.error(key, f"must be a list of numbers ({what}), got {value!r}")
        if n is not None and len(value) != n:
            raise self.error(key, f"has {len(value)} values; {what}: {n} expected")
        arr = np.array(value, float)
        if not np.all(np.isfinite(arr)):
            raise self.error(key, "values must be finite")
        if positive and not np.all(arr > 0):
            raise self.error(key, f"values must be positive ({what}), got {value}")
        return arr


def _check_keys(prof: _Profile) -> None:
    for key, value in prof.data.items():
        if key not in _TOP:
            raise prof.error(key, f"unknown key; allowed: {', '.join(sorted(_TOP))}")
        if key in _TABLES:
            if not isinstance(value, dict):
                raise prof.error(key, f"must be a table ([{key}])")
            for sub in value:
                if sub not in _TABLES[key]:
                    raise prof.error(f"{key}.{sub}", f"unknown key in [{key}]; allowed: "
                                                      f"{', '.join(sorted(_TABLES[key]))}")
    for key in _REQUIRED:
        if key not in prof.data:
            raise prof.error(key, "missing required key" + (" (the [tcp] table with frame and offset)"
                                                            if key == "tcp" else ""))


def _resolve_model(prof: _Profile, dirs: tuple[Path, ...]) -> Path:
    from reactive_lang.robot.loader import resolve_package_path

    model = prof.string("model")
    if model.startswith("package://"):
        return resolve_package_path(model, dirs, prof.path, "model")
    path = (prof.path.parent / model).resolve()
    if not path.is_file():
        raise prof.error("model", f"model file {path} does not exist (paths are relative to the profile)")
    if path.suffix.lower() not in (".xml", ".urdf", ".mjcf"):
        raise prof.error("model", f"model file must be an MJCF (.xml) or a URDF (.urdf), got '{path.suffix}'")
    return path


def _camera(prof: _Profile) -> CameraMount | None:
    from reactive_lang.mjgl import mujoco

    table = prof.get("camera")
    if table is None:
        return None
    name, frame = prof.get("camera.name"), prof.get("camera.frame")
    if (name is None) == (frame is None):
        raise prof.error("camera", "give exactly one of name = \"<a camera of the model>\" or "
                                   "frame = \"<body>\" with pos = [x, y, z]")
    fovy = prof.get("camera.fovy", 60.0)
    if not isinstance(fovy, (int, float)) or not 1.0 <= fovy <= 179.0:
        raise prof.error("camera.fovy", f"vertical field of view in degrees, 1 to 179, got {fovy!r}")
    res = prof.get("camera.resolution", [320, 240])
    if (not isinstance(res, list) or len(res) != 2 or not all(isinstance(x, int) and 16 <= x <= 4096 for x in res)):
        raise prof.error("camera.resolution", f"[width, height] in pixels (16 to 4096), got {res!r}")
    if name is not None:
        prof.string("camera.name")
        for key in ("pos", "quat", "rotation"):
            if prof.get(f"camera.{key}") is not None:
                raise prof.error(f"camera.{key}", "only with frame = ...; a model camera keeps its own pose")
        return CameraMount(model_camera=name, fovy_deg=float(fovy), width=res[0], height=res[1])
    prof.string("camera.frame")
    pos = prof.vector("camera.pos", 3, "position in the frame [m]", required=True)
    quat = prof.vector("camera.quat", 4, "orientation (w, x, y, z) in the frame")
    rpy = prof.vector("camera.rotation", 3, "roll, pitch, yaw about the frame's x, y, z [deg]")
    if quat is not None and rpy is not None:
        raise prof.error("camera.rotation", "give quat or rotation, not both")
    if rpy is not None:
        quat = np.empty(4)
        mujoco.mju_euler2Quat(quat, np.radians(rpy), "XYZ")
    if quat is None:  # looking along the frame's +z (MuJoCo cameras look along their -z)
        quat = np.array([0.0, 1.0, 0.0, 0.0])
    if np.linalg.norm(quat) < 1e-9:
        raise prof.error("camera.quat", "must be a non-zero quaternion")
    return CameraMount(frame=frame, pos=tuple(pos), quat=tuple(quat / np.linalg.norm(quat)), fovy_deg=float(fovy),
                       width=res[0], height=res[1])


def _urdf_limits(path: Path) -> dict[str, tuple[float, float]]:
    """(effort [N·m], velocity [rad/s]) of each URDF joint with a <limit>."""
    import xml.etree.ElementTree as ET

    out = {}
    for joint in ET.parse(path).getroot().iter("joint"):
        lim = joint.find("limit")
        if lim is not None:
            out[joint.get("name")] = (float(lim.get("effort", "nan")), float(lim.get("velocity", "nan")))
    return out


def _zero_range_joints(path: Path) -> list[str]:
    """The MJCF joints written with ``range="0 0"`` (and no ``limited="true"``, which MuJoCo
    itself refuses with an empty range)."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError):  # MuJoCo has read it already; an include it resolves is not ours to parse
        return []
    out = []
    for joint in root.iter("joint"):
        values = (joint.get("range") or "").split()
        if values and all(re.fullmatch(r"[+-]?0*\.?0*(e[+-]?\d+)?", v, re.I) for v in values):
            out.append(joint.get("name") or "(unnamed)")
    return out


def _numeric(model: mujoco.MjModel, name: str) -> np.ndarray | None:
    from reactive_lang.mjgl import mujoco

    idx = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, name)
    if idx < 0:
        return None
    adr, size = model.numeric_adr[idx], model.numeric_size[idx]
    return model.numeric_data[adr: adr + size].copy()


def _actuator_torques(model: mujoco.MjModel, n: int) -> np.ndarray:
    """Each joint's torque limit from the actuators that drive it [N·m] (NaN where none)."""
    from reactive_lang.mjgl import mujoco

    tau = np.full(n, np.nan)
    for a in range(model.nu):
        if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
            continue
        j = int(model.actuator_trnid[a, 0])
        if j >= n:
            continue
        gear = abs(float(model.actuator_gear[a, 0]))
        if model.actuator_forcelimited[a]:
            tau[j] = float(np.abs(model.actuator_forcerange[a]).max())
        elif model.actuator_ctrllimited[a] and model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE:
            tau[j] = float(np.abs(model.actuator_ctrlrange[a]).max()) * gear
    return tau


def _reach(model: mujoco.MjModel, q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, float]:
    """The shoulder (joint 2's anchor projected onto joint 1's axis) [m] (3,) and the reach [m]:
    the largest distance of the TCP from the shoulder within the joint limits.

    It is found by gradient ascent on |tcp - shoulder| from the ``REACH_STARTS`` best of
    ``REACH_SAMPLES`` random postures (fixed seed) and capped by the chain bound, the sum of the distances between
    consecutive joint anchors from the shoulder to the TCP (constant: consecutive anchors are fixed
    in one link).  ``REACH_MARGIN_M`` is added for what the ascent may miss.
    """
    from reactive_lang.mjgl import mujoco

    n = len(q)
    d = mujoco.MjData(model)
    tcp_id = model.site(TCP).id

    def tcp_at(x: np.ndarray) -> np.ndarray:
        from reactive_lang.mjgl import mujoco

        d.qpos[:n] = x
        mujoco.mj_kinematics(model, d)
        return d.site_xpos[tcp_id]

    tcp_at(q)
    anchors = d.xanchor[:n].copy()  # the arm's (a gripper's finger joints come after them)
    tcp = d.site_xpos[tcp_id].copy()
    if n < 2:
        return anchors[0].copy(), float(np.linalg.norm(tcp - anchors[0]))
    a1, axis = anchors[0], d.xaxis[0].copy()
    shoulder = a1 + axis * float((anchors[1] - a1) @ axis)
    points = np.vstack([shoulder, anchors[1:], tcp])
    bound = float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())
    rng = np.random.default_rng(0)
    lo_f, hi_f = np.maximum(lo, -math.pi), np.minimum(hi, math.pi)
    samples = rng.uniform(lo_f, hi_f, (REACH_SAMPLES, n))
    dist = np.array([float(np.linalg.norm(tcp_at(x) - shoulder)) for x in samples])
    jac = np.zeros((3, model.nv))
    best = 0.0
    for start in np.argsort(dist)[-REACH_STARTS:]:
        x, step = samples[start].copy(), 0.2
        for _ in range(150):
            p = tcp_at(x) - shoulder
            mujoco.mj_comPos(model, d)
            mujoco.mj_jacSite(model, d, jac, None, tcp_id)
            grad = jac[:, :n].T @ p
            trial = np.clip(x + step * grad / max(np.linalg.norm(grad), 1e-12), lo, hi)
            if np.linalg.norm(tcp_at(trial) - shoulder) > np.linalg.norm(p):
                x = trial
            else:
                step *= 0.5
                if step < 1e-5:
                    break
        best = max(best, float(np.linalg.norm(tcp_at(x) - shoulder)))
    return shoulder, min(best + REACH_MARGIN_M, bound)


def _sight_links(model: mujoco.MjModel, camera: str) -> tuple[str, ...]:
    """The bodies from the base to the camera's body that are not rigid with the camera."""
    cam_body = int(model.cam_bodyid[model.camera(camera).id])
    weld = model.body_weldid[cam_body]
    chain = []
    b = cam_body
    while b > 0:
        if model.body_weldid[b] != weld:
            chain.append(model.body(b).name)
        b = int(model.body_parentid[b])
    return tuple(reversed(chain))


def load_profile(path: str | Path) -> RobotSpec:
    """Read a robot profile, build and check both models, return the robot's spec.

    Args:
        path: the profile (TOML); the model file is relative to it.

    Returns:
        The ``RobotSpec``; its pinocchio model, the engine check and the load time are kept on it
        (``spec.cached("pinocchio")``, ``spec.model_check``, ``spec.cached("load_s")`` [s]).

    Raises:
        RobotError: located at the profile's file, line and key.
    """
    t0 = time.perf_counter()
    path = Path(path).resolve()
    prof = _Profile(path)
    _check_keys(prof)
    name = prof.string("name")
    dirs_raw = prof.get("package_dirs", [])
    if not isinstance(dirs_raw, list) or not all(isinstance(x, str) for x in dirs_raw):
        raise prof.error("package_dirs", "must be a list of folders (strings), relative to the profile")
    dirs = tuple((path.parent / d).resolve() for d in dirs_raw)
    model_path = _resolve_model(prof, dirs)
    fmt = "urdf" if model_path.suffix.lower() == ".urdf" else "mjcf"
    tcp_frame = prof.string("tcp.frame")
    offset = prof.vector("tcp.offset", 3, "the TCP's offset in the frame [m]")
    gripper = _gripper(prof)
    damping = prof.vector("friction.damping", None, "viscous friction [N·m·s/rad] per joint")
    frictionloss = prof.vector("friction.frictionloss", None, "dry friction [N·m] per joint")
    armature = prof.vector("armature", None, "rotor inertia [kg·m²] per joint")
    if armature is not None and np.any(armature < 0):
        raise prof.error("armature", "values must be >= 0 [kg·m²]")
    source = ModelSource(path=model_path, format=fmt, package_dirs=dirs, tcp_frame=tcp_frame,
                         tcp_offset=tuple(offset) if offset is not None else (0.0, 0.0, 0.0),
                         elbow_frame=prof.string("elbow"), camera=_camera(prof), damping=None,
                         frictionloss=None, profile=path)
    from reactive_lang.robot.loader import build_mjspec, build_pinocchio, check_engines, compile_robot

    try:
        mjspec = build_mjspec(source, gripper)
        _model_camera(prof, source, mjspec)
        model = compile_robot(mjspec, source)
    except RobotError as exc:
        raise prof.error(exc.key, exc.detail) if exc.file == str(path) and not exc.line else exc from None
    fingers = set(gripper.joints) if gripper is not None and gripper.actuated else set()
    joints = tuple(model.joint(j).name for j in range(model.njnt) if model.joint(j).name not in fingers)
    n = len(joints)
    if n == 0:
        raise prof.error("model", "the model has no joints")
    if any(not j for j in joints):
        raise prof.error("model", "every joint of the arm needs a name")
    count = f"the model's arm has {n} joints ({joints[0]} .. {joints[-1]})"
    gripper = _check_gripper(prof, model, gripper, n, _urdf_limits(model_path) if fmt == "urdf" else {})
    zero = [j for j in (_zero_range_joints(model_path) if fmt == "mjcf" else ()) if j in joints]
    if zero:
        raise prof.error("model", f"joint '{zero[0]}' has range=\"0 0\": to MuJoCo that is no range at all (an "
                                  "unlimited joint, as limited=\"false\"), not a joint held at 0; give its range, "
                                  "or drop the attribute for a joint that turns freely (its limits are then "
                                  f"±2π, {UNLIMITED_RANGE[1]:.4f} rad)")
    for key, arr in (("friction.damping", damping), ("friction.frictionloss", frictionloss), ("armature", armature)):
        if arr is not None and len(arr) != n:
            raise prof.error(key, f"has {len(arr)} values; {count}")
    if damping is not None or frictionloss is not None or armature is not None:
        source = ModelSource(**{**source.__dict__, "damping": None if damping is None else tuple(damping),
                                "frictionloss": None if frictionloss is None else tuple(frictionloss),
                                "armature": None if armature is None else tuple(armature)})
        mjspec = build_mjspec(source, gripper)
        _model_camera(prof, source, mjspec)
        model = compile_robot(mjspec, source)
    home = prof.vector("home", n, count, required=True)
    rng = np.array([model.jnt_range[j] if model.jnt_limited[j] else UNLIMITED_RANGE for j in range(n)], float)
    bad = [i for i in range(n) if not rng[i, 0] <= home[i] <= rng[i, 1]]
    if bad:
        i = bad[0]
        raise prof.error("home", f"{joints[i]} = {home[i]:.4f} rad is outside its range "
                                 f"[{rng[i, 0]:.4f}, {rng[i, 1]:.4f}]")
    urdf = _urdf_limits(model_path) if fmt == "urdf" else {}
    qd = prof.vector("velocity_limits", n, count, positive=True)
    if qd is None:
        qd = np.array([urdf.get(j, (math.nan, math.nan))[1] for j in joints]) if urdf else _numeric(model, "qd_max")
        if qd is None or len(qd) != n or not np.all(np.isfinite(qd) & (qd > 0)):
            raise prof.error("velocity_limits", f"missing: the model gives no velocity limits; {count}, "
                                                "give one per joint [rad/s]")
    tau = prof.vector("torque_limits", n, count, positive=True)
    if tau is None:
        tau = _actuator_torques(model, n)
        if urdf:
            tau = np.where(np.isfinite(tau), tau, [urdf.get(j, (math.nan,))[0] for j in joints])
        if not np.all(np.isfinite(tau) & (tau > 0)):
            missing = [joints[i] for i in range(n) if not (np.isfinite(tau[i]) and tau[i] > 0)]
            raise prof.error("torque_limits", f"missing: the model gives no torque limit for {', '.join(missing)} "
                                              f"(no actuator ctrlrange or URDF effort); {count}, give one per "
                                              "joint [N·m]")
    qdd = prof.vector("acceleration_limits", n, count, positive=True)
    if qdd is None:
        qdd = _numeric(model, "qdd_max")
        if qdd is None or len(qdd) != n:
            qdd = _default_accel(model, home, tau, gripper)
    bw = prof.get("axis_bandwidth_hz", 20.0)
    if not isinstance(bw, (int, float)) or not 0.5 <= bw <= 200:
        raise prof.error("axis_bandwidth_hz", f"the simulated axis controller's bandwidth in Hz, 0.5 to 200, got {bw!r}")
    camera = None
    if source.camera is not None:
        k = model.camera(EYE).id
        w, h = (int(x) for x in model.cam_resolution[k])
        camera = CameraSpec(EYE, w, h, float(model.cam_fovy[k]))
    shoulder, reach = _reach(model, home, rng[:, 0], rng[:, 1])
    spec = RobotSpec(
        name=name, model_path=model_path, joint_names=joints, tcp=TCP, elbow=ELBOW, camera=camera,
        sight_links=_sight_links(model, EYE) if camera else (), home=home,
        limits=JointLimits(q_min=rng[:, 0].copy(), q_max=rng[:, 1].copy(), qd_max=qd, qdd_max=qdd, tau_max=tau),
        shoulder=shoulder, reach_m=reach, axis_bandwidth=2 * math.pi * float(bw), source=source,
        gripper=gripper, profile_path=path)
    spec.keep("mjspec", mjspec)
    spec.keep("mjmodel", model)
    try:
        pin_model = build_pinocchio(spec)
        check = check_engines(spec, pin_model)
    except RobotError as exc:
        raise prof.error(exc.key, exc.detail) if exc.file == str(path) and not exc.line else exc from None
    spec.keep("pinocchio", pin_model)
    spec.keep("check", check)
    spec.keep("load_s", time.perf_counter() - t0)
    return spec


def _model_camera(prof: _Profile, source: ModelSource, mjspec: mujoco.MjSpec) -> None:
    """A model camera takes the profile's resolution and fovy where given (and 320×240 where the
    model gives none)."""
    if source.camera is None or source.camera.model_camera is None:
        return
    cam = mjspec.camera(EYE)
    if prof.get("camera.resolution") is not None or cam.resolution[0] <= 1:
        cam.resolution = [source.camera.width, source.camera.height]
    if prof.get("camera.fovy") is not None:
        cam.fovy = source.camera.fovy_deg


def _gripper(prof: _Profile) -> GripperSpec | None:
    """The ``[gripper]`` table as written (the model's checks: ``_check_gripper``); an actuated
    gripper's ``force_max`` is NaN where the profile gives no ``force`` (the model's, filled in by
    ``_check_gripper``)."""
    if prof.get("gripper") is None:
        return None
    joints = prof.get("gripper.joints")
    if not isinstance(joints, list) or not joints or not all(isinstance(j, str) and j for j in joints):
        raise prof.error("gripper.joints", "the finger joints' names, a non-empty list of strings")
    if len(set(joints)) != len(joints):
        twice = next(j for j in joints if joints.count(j) > 1)
        raise prof.error("gripper.joints", f"joint '{twice}' is named twice")
    k = len(joints)
    rng = prof.get("gripper.range")
    if (not isinstance(rng, list) or len(rng) != 2 or
            not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in rng) or rng[0] >= rng[1]):
        raise prof.error("gripper.range", f"[closed, open] finger position [m or rad], closed < open, got {rng!r}")
    opening = prof.vector("gripper.opening", k, f"one per finger joint ({k})")
    if opening is None:
        opening = np.full(k, float(rng[1]))
    if not np.all((opening >= rng[0]) & (opening <= rng[1])):
        raise prof.error("gripper.opening", f"must lie in the range {rng}")
    held = prof.get("gripper.held", False)
    if not isinstance(held, bool):
        raise prof.error("gripper.held", f"true (the fingers welded at `opening`) or false (actuated), got {held!r}")
    force = prof.get("gripper.force")
    if force is not None and (isinstance(force, bool) or not isinstance(force, (int, float))
                              or not 0 < force <= 1e4):
        raise prof.error("gripper.force", f"the largest grip force per finger [N], 0 to 10000, got {force!r}")
    depth = prof.get("gripper.grip_depth", 0.0)
    if isinstance(depth, bool) or not isinstance(depth, (int, float)) or not -0.1 <= depth <= 0.1:
        raise prof.error("gripper.grip_depth", f"the gripped object's centre above the TCP [m], -0.1 to 0.1, "
                                               f"got {depth!r}")
    for key in ("force", "grip_depth"):
        if held and prof.get(f"gripper.{key}") is not None:
            raise prof.error(f"gripper.{key}", f"a held gripper (held = true) does not move: drop `{key}` or `held`")
    return GripperSpec(tuple(joints), (float(rng[0]),) * k, (float(rng[1]),) * k, tuple(float(x) for x in opening),
                       actuators=() if held else tuple(f"finger{i + 1}" for i in range(k)),
                       force_max=math.nan if force is None else float(force), grip_depth=float(depth))


def _check_gripper(prof: _Profile, model: mujoco.MjModel, gripper: GripperSpec | None, n: int,
                   urdf: dict[str, tuple[float, float]]) -> GripperSpec | None:
    """An actuated gripper against the compiled robot model (``n`` arm joints): each finger joint a
    slide joint with a range that holds ``range``, after the arm's joints; its force the profile's,
    else the URDF's ``<limit effort>`` or the force range of the model's actuators on the fingers."""
    if gripper is None or not gripper.actuated:
        return gripper
    from reactive_lang.mjgl import mujoco

    forces = []
    for name, lo, hi in zip(gripper.joints, gripper.lower, gripper.upper):
        j = model.joint(name).id
        if model.jnt_type[j] != mujoco.mjtJoint.mjJNT_SLIDE:
            kind = str(mujoco.mjtJoint(model.jnt_type[j])).split(".")[-1].replace("mjJNT_", "").lower()
            raise prof.error("gripper.joints", f"finger joint '{name}' is a {kind} joint; an actuated finger "
                                               "moves on a slide (prismatic) joint, in m (or hold it: held = true)")
        if int(model.jnt_dofadr[j]) < n:
            raise prof.error("gripper.joints", f"finger joint '{name}' comes before the arm's last joint; the "
                                               "fingers must be on the bodies after the arm's joints")
        if model.jnt_limited[j]:
            a, b = (float(x) for x in model.jnt_range[j])
            if lo < a - 1e-9 or hi > b + 1e-9:
                raise prof.error("gripper.range", f"[{lo:g}, {hi:g}] m is outside finger joint '{name}''s "
                                                  f"range in the model [{a:g}, {b:g}] m")
        force = urdf.get(name, (math.nan,))[0]
        for a in range(model.nu):
            if (model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT and model.actuator_trnid[a, 0] == j
                    and model.actuator_forcelimited[a]):
                force = float(np.abs(model.actuator_forcerange[a]).max())
        forces.append(force)
    if math.isnan(gripper.force_max):
        force = min(forces)
        if not (math.isfinite(force) and force > 0):
            raise prof.error("gripper", "missing: the model gives no finger force (no URDF effort or actuator "
                                        "forcerange on the finger joints); give force = <N per finger>")
        gripper = GripperSpec(**{**gripper.__dict__, "force_max": force})
    return gripper


def _default_accel(model: mujoco.MjModel, home: np.ndarray, tau: np.ndarray,
                   gripper: GripperSpec | None = None) -> np.ndarray:
    """Acceleration limits where neither profile nor model give them [rad/s²] (n,):
    ``QDD_FRACTION`` of (tau_max - |gravity torque|) / B_ii at home (an actuated gripper's fingers
    at their opening, where the controller's model holds them), capped at ``QDD_CAP``."""
    from reactive_lang.mjgl import mujoco

    n = len(home)
    d = mujoco.MjData(model)
    d.qpos[:n] = home
    for name, value in zip(gripper.joints, gripper.opening) if gripper is not None and gripper.actuated else ():
        d.qpos[model.joint(name).qposadr[0]] = value
    mujoco.mj_forward(model, d)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, d, full)
    spare = np.maximum(tau - np.abs(d.qfrc_bias[:n]), 0.1 * tau)
    return np.minimum(QDD_FRACTION * spare / np.diag(full)[:n], QDD_CAP)


# ------------------------------------------------------------------ built-ins
def builtin_names() -> tuple[str, ...]:
    """The built-in robots: the default arm first, then the profiles shipped in ``robot/profiles/``."""
    return (DEFAULT_NAME,) + tuple(sorted(p.stem for p in PROFILES.glob("*.toml")))


_LOADED: dict[str, RobotSpec] = {}


def load_robot(name_or_path: str | Path | None = None) -> RobotSpec:
    """A built-in robot by name, or the robot of a profile file; None gives ``default_spec()``.

    Built-ins are loaded once per process (and checked then).

    Raises:
        RobotError: an unknown name (the message lists the built-ins), or a bad profile.
    """
    if name_or_path is None or name_or_path == DEFAULT_NAME:
        return default_spec()
    text = str(name_or_path)
    if text in _LOADED:
        return _LOADED[text]
    if text.endswith(".toml") or "/" in text or Path(text).is_file():
        return load_profile(text)
    names = builtin_names()
    if text not in names:
        import difflib

        near = difflib.get_close_matches(text, names, n=1)
        hint = f"; did you mean '{near[0]}'?" if near else ""
        raise RobotError(f"unknown robot '{text}'; the built-in robots are {', '.join(names)} "
                         f"(or give a profile .toml){hint}", "", "robot")
    spec = _LOADED[text] = load_profile(PROFILES / f"{text}.toml")
    return spec
