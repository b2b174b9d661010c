"""Building a robot's two models from one MJCF or URDF file, and checking that they agree.

``build_mjspec(source, gripper)`` gives the robot-only MuJoCo model (``mujoco.MjSpec``): the file as
MuJoCo reads it (a URDF with its ``package://`` mesh paths resolved, its visual (DAE) meshes
dropped and its fixed links kept as bodies), the gripper's finger joints kept with their coupling
(the plant servos them, ``sim/world.plant_model``) or, for a held gripper, held at their opening
(the joint removed, the finger welded in place), plus the uniform frames: a site ``tcp`` at the
profile's TCP, a site ``elbow`` at the elbow body's origin, a camera ``eye`` at the profile's
camera mount.

``build_pinocchio(spec)`` gives the controller's model from the same file
(``buildModelFromUrdf``, or ``buildModelFromMJCF``), reduced by the same finger joints, with the
same frames added as ``pin.Frame`` at the poses the compiled MuJoCo model gives them.  Pinocchio's
MJCF parser does not compute inertia from geoms (MuJoCo's ``inertiafromgeom``): for an MJCF with
bodies that have no ``<inertial>``, it reads a copy of the file with MuJoCo's compiled inertials
made explicit (bodies, joints and inertials only).

``check_engines(spec, model)`` compares the two at a few random configurations and raises
``RobotError`` where they disagree (``TOLERANCES``).
"""

from __future__ import annotations

import difflib
import math
import os
import re
import tempfile
import time
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

from reactive_lang.mjgl import mujoco
import numpy as np
import pinocchio as pin

from reactive_lang.robot.spec import ELBOW, EYE, TCP, GripperSpec, ModelSource, RobotError, RobotSpec
from reactive_lang.robot.model import lock_fingers

#: Agreement required between pinocchio and MuJoCo (``check_engines``): mass matrix and bias
#: forces relative to their largest entry (plus an absolute floor), frame positions [m] and
#: rotation-matrix entries, joint armature [kg·m²] absolute.
TOLERANCES = {"mass": 1e-7, "bias": 1e-7, "floor": 1e-9, "pos_m": 1e-7, "rot": 1e-7, "armature": 1e-9}
#: Random configurations the check visits (fixed seed: the same ones every load).
CHECK_CONFIGS = 4


# ------------------------------------------------------------------ packages and files
def package_share(name: str) -> Path | None:
    """The installed share folder of a ROS-style package shipped on PyPI (cmeel layout), or None.

    ``example-robot-data`` installs its robots under ``<site-packages>/cmeel.prefix/share/example-robot-data``.
    """
    try:
        dist = metadata.distribution(name)
    except metadata.PackageNotFoundError:
        return None
    share = Path(str(dist.locate_file(f"cmeel.prefix/share/{name}")))
    return share if share.is_dir() else None


def resolve_package_path(uri: str, package_dirs: tuple[Path, ...], profile: Path | None, key: str) -> Path:
    """A ``package://NAME/rest`` path as a file: ``rest`` under ``NAME``'s folder in ``package_dirs``
    (each a folder holding package folders, or the package folder itself), else under the
    installed package ``NAME``.  Raises ``RobotError`` naming the package."""
    name, _, rest = uri[len("package://"):].partition("/")
    for d in package_dirs:
        for cand in (d / name / rest, d / rest if d.name == name else None):
            if cand is not None and cand.exists():
                return cand
    share = package_share(name)
    if share is not None and (share / rest).exists():
        return share / rest
    hint = (f"install it (pip install {name})" if share is None else f"{rest} is not in {share}")
    raise RobotError(f"cannot resolve {uri}: package '{name}' not found in package_dirs; {hint}", profile or "", key)


def _urdf_for_mujoco(source: ModelSource) -> str:
    """The URDF's text as MuJoCo should read it: ``package://`` paths made absolute, ``<visual>``
    elements dropped (MuJoCo cannot decode their DAE meshes), fixed links kept as bodies."""
    text = source.path.read_text()
    base = source.path.parent

    def mesh(match: re.Match) -> str:
        file = match.group(2)
        if file.startswith("package://"):
            path = resolve_package_path(file, source.package_dirs, source.profile, "model")
        elif file.startswith("file://"):
            path = Path(file[len("file://"):])
        else:
            path = (base / file).resolve()
        if path.suffix.lower() not in (".stl", ".obj", ".msh"):
            raise RobotError(f"collision mesh {path.name}: MuJoCo reads STL and OBJ meshes, not "
                             f"{path.suffix}; give the link an STL collision mesh", source.path, "mesh")
        return f'{match.group(1)}"{path}"'

    text = re.sub(r"<visual\b.*?</visual>", "", text, flags=re.S)
    text = re.sub(r'(<mesh\s[^>]*?filename\s*=\s*)"([^"]*)"', mesh, text)
    extension = '<mujoco><compiler fusestatic="false" discardvisual="true" balanceinertia="false"/></mujoco>'
    text, count = re.subn(r"(<robot\b[^>]*>)", lambda m: m.group(1) + extension, text, count=1)
    if not count:
        raise RobotError("not a URDF: no <robot> element", source.path, "model")
    return text


# ------------------------------------------------------------------ MuJoCo
def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty(4)
    mujoco.mju_mulQuat(out, np.asarray(a, float), np.asarray(b, float))
    return out


def _quat_rot(quat) -> np.ndarray:
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, float))
    return mat.reshape(3, 3)


def _names(items) -> list[str]:
    return [x.name for x in items if x.name]


def _close(name: str, options: list[str]) -> str:
    near = difflib.get_close_matches(name, options, n=4, cutoff=0.4)
    listed = near or options[:8]
    return ("did you mean " if near else "have ") + ", ".join(f"'{n}'" for n in listed)


def _frame(spec: mujoco.MjSpec, name: str, source: ModelSource, key: str):
    """(body, pos (3,), quat (4,)) of a body/link or an MJCF site ``name``, in the body's frame."""
    body = spec.body(name)
    if body is not None and name != "world":
        return body, np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
    site = spec.site(name)
    if site is not None:
        return site.parent, np.array(site.pos, float), np.array(site.quat, float)
    options = [n for n in _names(spec.bodies) if n != "world"] + _names(spec.sites)
    raise RobotError(f"the model has no body, link or site '{name}'; {_close(name, options)}",
                     source.profile or source.path, key)


def _lock_joint(spec: mujoco.MjSpec, joint, value: float) -> None:
    """Remove a hinge/slide joint, leaving its body welded at the joint position ``value``."""
    body = joint.parent
    axis = np.array(joint.axis, float)
    axis /= np.linalg.norm(axis)
    v = value - float(joint.ref)
    R = _quat_rot(body.quat)
    if joint.type == mujoco.mjtJoint.mjJNT_SLIDE:
        body.pos = np.array(body.pos, float) + R @ (axis * v)
    else:
        rot = np.empty(4)
        mujoco.mju_axisAngle2Quat(rot, axis, v)
        p = np.array(joint.pos, float)
        body.pos = np.array(body.pos, float) + R @ (p - _quat_rot(rot) @ p)
        body.quat = _quat_mul(body.quat, rot)
    spec.delete(joint)


def fingers_welded(spec: RobotSpec, opening: tuple[float, ...] | None = None) -> mujoco.MjModel:
    """The robot-only MuJoCo model with an actuated gripper's fingers welded at ``opening`` (each
    finger joint's position [m or rad], default the spec's ``opening``) and their actuators removed:
    what is rigid with the hand at that opening (the camera's clear view, ``vision/view.py``) and the
    arm alone (mink's peer step, ``runtime/bench.py``).  A spec whose plant holds the fingers
    already (no actuated gripper) gives its ``mujoco_model()``."""
    g = spec.gripper
    if g is None or not g.actuated:
        return spec.mujoco_model()
    return fingers_welded_spec(spec, opening).compile()


def fingers_welded_spec(spec: RobotSpec, opening: tuple[float, ...] | None = None) -> mujoco.MjSpec:
    """``fingers_welded``'s model before it is compiled (an ``MjSpec`` to add to: mink's peer adds
    the scene's obstacles); the robot's own ``mjspec()`` where no gripper is actuated."""
    s = spec.mjspec()
    g = spec.gripper
    if g is not None and g.actuated:
        for act in list(s.actuators):
            if act.target in g.joints:
                s.delete(act)
        for eq in list(s.equalities):  # the fingers' coupling (a profile's hand)
            if eq.type == mujoco.mjtEq.mjEQ_JOINT and {eq.name1, eq.name2} - {""} <= set(g.joints):
                s.delete(eq)
        for name, value in zip(g.joints, opening or g.opening):
            _lock_joint(s, s.joint(name), value)
    return s


def _uniform_site(spec: mujoco.MjSpec, name: str, body, pos: np.ndarray, quat: np.ndarray, where, key: str,
                  size, rgba) -> None:
    """Add the site ``name`` on ``body`` at (pos, quat); a site of that name the model already has
    is kept where it is the same frame (same body, pose within 1e-9), refused otherwise."""
    have = spec.site(name)
    if have is None:
        body.add_site(name=name, pos=pos, quat=quat, size=size, rgba=rgba, group=3)
        return
    R = _quat_rot(quat)
    if (have.parent.name == body.name and np.allclose(np.array(have.pos, float), pos, atol=1e-9)
            and np.allclose(_quat_rot(have.quat), R, atol=1e-9)):
        return
    if have.parent.name != body.name:
        found = f"on '{have.parent.name}', not on the profile's {key} '{body.name}'"
    else:  # the right body: the pose differs (an offset, or another site of that body)
        off = 1e3 * float(np.linalg.norm(np.array(have.pos, float) - pos))
        turn = np.degrees(np.arccos(np.clip((np.trace(_quat_rot(have.quat).T @ R) - 1) / 2, -1.0, 1.0)))
        found = f"on '{body.name}' {off:.3g} mm and {turn:.3g} deg from where the profile's {key} puts it"
    raise RobotError(f"the model already has a site '{name}' {found}; make the profile give that frame, or "
                     "rename the model's site", where, key)


def build_mjspec(source: ModelSource, gripper: GripperSpec | None = None) -> mujoco.MjSpec:
    """The robot-only ``MjSpec`` with the gripper's fingers (an actuated gripper's joints and
    their coupling kept; a held one's welded at its opening) and the uniform frames added.

    Raises:
        RobotError: the file does not load, has a floating base, a ball joint or a closed chain
            (a coupling of joints other than the gripper's fingers), a finger joint that is not in
            it, or a frame of the profile does not exist.
    """
    where = source.profile or source.path
    try:
        if source.format == "urdf":
            spec = mujoco.MjSpec.from_string(_urdf_for_mujoco(source))
        else:
            spec = mujoco.MjSpec.from_file(str(source.path))
    except RobotError:
        raise
    except Exception as exc:  # MuJoCo's parser/compiler error, one line
        raise RobotError(f"MuJoCo cannot load {source.path}: {str(exc).strip().splitlines()[0]}", where, "model") from None
    # the topology the controller needs: one fixed-base serial tree of hinge/slide joints
    for joint in spec.joints:
        if joint.type == mujoco.mjtJoint.mjJNT_FREE:
            raise RobotError(f"the model has a floating base (free joint '{joint.name or joint.parent.name}'); "
                             "only fixed-base arms are supported: remove the free joint", where, "model")
        if joint.type == mujoco.mjtJoint.mjJNT_BALL:
            raise RobotError(f"joint '{joint.name}' is a ball joint; only hinge and slide joints are supported",
                             where, "model")
    roots = [b for b in spec.worldbody.bodies if b.joints or b.bodies]
    if len(roots) > 1:
        raise RobotError(f"the model has {len(roots)} body trees ({', '.join(b.name for b in roots)}); "
                         "a robot file must hold the robot alone", where, "model")
    fingers = set(gripper.joints) if gripper else set()
    for name in sorted(fingers):
        if spec.joint(name) is None:
            raise RobotError(f"the model has no joint '{name}'; {_close(name, _names(spec.joints))}",
                             where, "gripper.joints")
    held = gripper is not None and not gripper.actuated
    for eq in list(spec.equalities):
        names = {eq.name1, eq.name2} - {""}
        if eq.type == mujoco.mjtEq.mjEQ_JOINT and names and names <= fingers:
            if held:
                spec.delete(eq)  # the fingers' mimic coupling: both are held
            continue  # actuated: the fingers' coupling (a URDF mimic), kept in the plant
        if eq.type == mujoco.mjtEq.mjEQ_JOINT and len(names) == 2:
            a, b = sorted(names)
            raise RobotError(f"joints '{a}' and '{b}' are coupled (a joint equality, or a URDF <mimic>): an "
                             "arm's joints must be independent; a gripper's coupled fingers are named together "
                             "in [gripper] joints", where, "gripper.joints" if gripper else "model")
        kind = str(eq.type).split(".")[-1].replace("mjEQ_", "").lower()
        raise RobotError(f"the model has a closed chain ({kind} equality {eq.name or ''} between "
                         f"{' and '.join(sorted(names))}); only serial arms are supported", where, "model")
    for tendon in list(spec.tendons):
        raise RobotError(f"the model has a tendon ('{tendon.name}'); only joint-driven serial arms are "
                         "supported", where, "model")
    if held:
        for act in list(spec.actuators):
            if act.target in fingers:
                spec.delete(act)
        for name, value in zip(gripper.joints, gripper.opening):
            _lock_joint(spec, spec.joint(name), value)
    if source.damping is not None:
        for joint, value in zip(_arm_joints(spec), source.damping):
            joint.damping = [value, 0.0, 0.0]  # (MuJoCo 4: the linear term of the damping polynomial)
    if source.frictionloss is not None:
        for joint, value in zip(_arm_joints(spec), source.frictionloss):
            joint.frictionloss = value
    if source.armature is not None:
        for joint, value in zip(_arm_joints(spec), source.armature):
            joint.armature = value
    # the uniform frames
    body, pos, quat = _frame(spec, source.tcp_frame, source, "tcp.frame")
    tcp_pos = pos + _quat_rot(quat) @ np.asarray(source.tcp_offset, float)
    _uniform_site(spec, TCP, body, tcp_pos, quat, where, "tcp.frame", [0.01, 0, 0], [0.1, 0.1, 0.9, 1])
    elbow, epos, _ = _frame(spec, source.elbow_frame, source, "elbow")
    _uniform_site(spec, ELBOW, elbow, epos, np.array([1.0, 0, 0, 0]), where, "elbow", [0.02, 0, 0], [0.1, 0.8, 0.1, 1])
    cam = source.camera
    if cam is not None:
        if cam.model_camera is not None:
            model_cam = spec.camera(cam.model_camera)
            if model_cam is None:
                raise RobotError(f"the model has no camera '{cam.model_camera}'; "
                                 f"{_close(cam.model_camera, _names(spec.cameras)) if spec.cameras else 'it has none'}"
                                 "; or mount one: frame = \"...\", pos = [x, y, z]", where, "camera.name")
            if cam.model_camera != EYE:
                if spec.camera(EYE) is not None:
                    raise RobotError(f"the model has another camera named '{EYE}'", where, "camera.name")
                model_cam.name = EYE
        else:
            if spec.camera(EYE) is not None:
                raise RobotError(f"the model already has a camera '{EYE}'; name it: [camera] name = \"{EYE}\"",
                                 where, "camera.frame")
            cbody, cpos, cquat = _frame(spec, cam.frame, source, "camera.frame")
            R = _quat_rot(cquat)
            cbody.add_camera(name=EYE, pos=cpos + R @ np.asarray(cam.pos, float),
                             quat=_quat_mul(cquat, np.asarray(cam.quat, float) / np.linalg.norm(cam.quat)),
                             fovy=cam.fovy_deg, resolution=[cam.width, cam.height])
    return spec


def compile_robot(spec: mujoco.MjSpec, source: ModelSource) -> mujoco.MjModel:
    """Compile a robot's ``MjSpec``; MuJoCo's error (a mesh it cannot read, a bad attribute) as a
    ``RobotError`` on the profile's ``model`` key."""
    try:
        return spec.compile()
    except Exception as exc:
        raise RobotError(f"MuJoCo cannot load {source.path}: {str(exc).strip().splitlines()[0]}",
                         source.profile or source.path, "model") from None


def _arm_joints(spec: mujoco.MjSpec) -> list:
    return [j for j in spec.joints if j.type in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)]


# ------------------------------------------------------------------ pinocchio
def _explicit_inertia_mjcf(source: ModelSource, gripper: GripperSpec | None) -> Path:
    """An MJCF of the file's compiled model with every inertial explicit (bodies, joints and
    inertials only, written at full precision), for pinocchio's parser, which does not compute
    inertia from geoms.  (``MjSpec.to_xml`` rounds to 6 digits: 3e-6 N·m of bias force.)"""
    model = mujoco.MjSpec.from_file(str(source.path)).compile()

    def vec(a) -> str:
        return " ".join(repr(float(x)) for x in a)

    children: dict[int, list[int]] = {}
    for b in range(1, model.nbody):
        children.setdefault(int(model.body_parentid[b]), []).append(b)
    kinds = {int(mujoco.mjtJoint.mjJNT_HINGE): "hinge", int(mujoco.mjtJoint.mjJNT_SLIDE): "slide"}
    lines = ['<mujoco model="pinocchio-input">', '  <compiler angle="radian"/>', "  <worldbody>"]

    def body(b: int, depth: int) -> None:
        pad = "  " * depth
        lines.append(f'{pad}<body name="{model.body(b).name}" pos="{vec(model.body_pos[b])}" '
                     f'quat="{vec(model.body_quat[b])}">')
        lines.append(f'{pad}  <inertial pos="{vec(model.body_ipos[b])}" quat="{vec(model.body_iquat[b])}" '
                     f'mass="{float(model.body_mass[b])!r}" diaginertia="{vec(model.body_inertia[b])}"/>')
        for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]):
            kind = kinds.get(int(model.jnt_type[j]))
            if kind is None:
                continue  # refused by build_mjspec
            dof = int(model.jnt_dofadr[j])
            limit = (f' range="{vec(model.jnt_range[j])}" limited="true"' if model.jnt_limited[j]
                     else ' limited="false"')
            lines.append(f'{pad}  <joint name="{model.joint(j).name}" type="{kind}" pos="{vec(model.jnt_pos[j])}" '
                         f'axis="{vec(model.jnt_axis[j])}"{limit} armature="{float(model.dof_armature[dof])!r}" '
                         f'damping="{float(model.dof_damping[dof])!r}" '
                         f'frictionloss="{float(model.dof_frictionloss[dof])!r}"/>')
        for c in children.get(b, []):
            body(c, depth + 1)
        lines.append(f"{pad}</body>")

    for root in children.get(0, []):
        body(root, 2)
    lines += ["  </worldbody>", "</mujoco>"]
    fd, name = tempfile.mkstemp(suffix=".xml", prefix="rlang-pin-")
    with os.fdopen(fd, "w") as fh:
        fh.write("\n".join(lines))
    return Path(name)


def _has_explicit_inertia(path: Path) -> bool:
    spec = mujoco.MjSpec.from_file(str(path))
    return all(b.explicitinertial for b in spec.bodies if b.name != "world" and (b.joints or b.geoms))


def build_pinocchio(spec: RobotSpec) -> pin.Model:
    """The controller's pinocchio model of a profile's robot, with the uniform frames.

    Raises:
        RobotError: pinocchio cannot read the file, or its joints differ from MuJoCo's.
    """
    source = spec.source
    where = source.profile or source.path
    mj = spec.mujoco_model()
    tmp = None
    try:
        if source.format == "urdf":
            model = pin.buildModelFromUrdf(str(source.path))
        else:
            path = source.path
            if not _has_explicit_inertia(path):
                path = tmp = _explicit_inertia_mjcf(source, spec.gripper)
            model = pin.buildModelFromMJCF(str(path))
    except RobotError:
        raise
    except Exception as exc:
        raise RobotError(f"pinocchio cannot load {source.path}: {str(exc).strip().splitlines()[0]}", where,
                         "model") from None
    finally:
        if tmp is not None:
            tmp.unlink(missing_ok=True)
    model = lock_fingers(model, spec)
    if source.armature is not None and len(source.armature) == model.nv:
        model.armature = np.array(source.armature, float)
    pin_joints = tuple(model.names[i] for i in range(1, model.njoints))
    if model.nq != model.nv:
        raise RobotError("the model has a continuous (unbounded) joint, which pinocchio represents by "
                         "cos/sin; give every joint a <limit lower upper>", where, "model")
    if pin_joints != spec.joint_names:
        raise RobotError(f"pinocchio reads the joints {pin_joints}, MuJoCo {spec.joint_names}", where, "model")
    names = {f.name for f in model.frames}

    def add(name: str, body_id: int, pos: np.ndarray, quat: np.ndarray) -> None:
        body = mj.body(body_id).name
        if body == "world" or not model.existFrame(body):
            raise RobotError(f"frame '{name}' hangs on '{body}', which pinocchio does not know", where, "model")
        parent_id = model.getFrameId(body)
        parent = model.frames[parent_id]
        w, x, y, z = quat
        local = pin.SE3(pin.Quaternion(w, x, y, z).normalized().matrix(), np.array(pos, float))
        model.addFrame(pin.Frame(name, parent.parentJoint, parent_id, parent.placement * local,
                                 pin.FrameType.OP_FRAME))

    for name in (TCP, ELBOW):
        if name not in names:
            sid = mj.site(name).id
            add(name, int(mj.site_bodyid[sid]), mj.site_pos[sid], mj.site_quat[sid])
    for cam in range(mj.ncam):
        name = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_CAMERA, cam)
        if name and name not in names:
            add(name, int(mj.cam_bodyid[cam]), mj.cam_pos[cam], mj.cam_quat[cam])
    return model


def pinocchio_model(spec: RobotSpec) -> pin.Model:
    """A copy of the spec's pinocchio model (built and checked at load, ``load_profile``; built
    and checked here for a spec made otherwise)."""
    model = spec.cached("pinocchio")
    if model is None:
        model = build_pinocchio(spec)
        spec.keep("check", check_engines(spec, model))
        spec.keep("pinocchio", model)
    return pin.Model(model)


# ------------------------------------------------------------------ the check
@dataclass(frozen=True)
class EngineCheck:
    """What ``check_engines`` measured: the largest disagreement of each quantity and the time.

    Attributes:
        mass, bias: max |pinocchio - MuJoCo| of B(q) [kg·m²] and h(q, q̇) [N·m].
        pos_m, rot: worst frame position [m] and rotation-entry difference over the common frames.
        armature: max |armature difference| [kg·m²].
        frames: how many frames were compared; configs: at how many configurations.
        seconds: wall time of the check [s].
    """

    mass: float
    bias: float
    pos_m: float
    rot: float
    armature: float
    frames: int
    configs: int
    seconds: float


def check_engines(spec: RobotSpec, model: pin.Model, configs: int = CHECK_CONFIGS) -> EngineCheck:
    """Compare pinocchio with MuJoCo on the robot: armature, mass matrix, bias forces and the poses
    of every frame both know (bodies, ``tcp``, ``elbow``, ``eye``) at ``configs`` random
    configurations within the joint limits (and random velocities within the velocity limits).

    Raises:
        RobotError: naming the quantity, the disagreement and the tolerance (``TOLERANCES``).
    """
    t0 = time.perf_counter()
    where = spec.profile_path or spec.model_path
    mj = spec.mujoco_model()
    d = mujoco.MjData(mj)
    data = model.createData()
    n = spec.nq
    tol = TOLERANCES
    arm = float(np.abs(np.asarray(model.armature) - mj.dof_armature[:n]).max()) if n else 0.0
    if arm > tol["armature"]:
        raise RobotError(f"pinocchio and MuJoCo disagree on the joint armature by {arm:.3g} kg·m² "
                         f"(pinocchio {np.round(model.armature, 6).tolist()}, MuJoCo "
                         f"{np.round(mj.dof_armature[:n], 6).tolist()})", where, "model")
    frames = []  # (pinocchio frame id, kind, MuJoCo id)
    for k in range(1, mj.nbody):
        name = mj.body(k).name
        if model.existFrame(name):
            frames.append((model.getFrameId(name), "body", k))
    for name in (TCP, ELBOW):
        frames.append((model.getFrameId(name), "site", mj.site(name).id))
    for cam in range(mj.ncam):
        name = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_CAMERA, cam)
        if model.existFrame(name):
            frames.append((model.getFrameId(name), "camera", cam))
    lim = spec.limits
    lo = np.where(np.isfinite(lim.q_min), lim.q_min, -math.pi)
    hi = np.where(np.isfinite(lim.q_max), lim.q_max, math.pi)
    rng = np.random.default_rng(0)
    full = np.zeros((mj.nv, mj.nv))
    worst = {"mass": 0.0, "bias": 0.0, "pos_m": 0.0, "rot": 0.0}
    g = spec.gripper
    if g is not None and g.actuated:  # MuJoCo's fingers where pinocchio's are locked (lock_fingers)
        for name, value in zip(g.joints, g.opening):
            d.qpos[mj.joint(name).qposadr[0]] = value
    for _ in range(configs):
        q = rng.uniform(lo, hi)
        qd = rng.uniform(-1.0, 1.0, n) * np.minimum(lim.qd_max, 3.0)
        d.qpos[:n], d.qvel[:n] = q, qd
        mujoco.mj_forward(mj, d)
        mujoco.mj_fullM(mj, d, full)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        h = pin.nonLinearEffects(model, data, q, qd)
        pin.framesForwardKinematics(model, data, q)
        checks = {"mass": (M, full[:n, :n]), "bias": (h, d.qfrc_bias[:n])}
        for key, (a, b) in checks.items():
            err = float(np.abs(a - b).max())
            worst[key] = max(worst[key], err)
            bound = tol[key] * max(1.0, float(np.abs(b).max())) + tol["floor"]
            if err > bound:
                what = "mass matrix B(q)" if key == "mass" else "bias forces h(q, q̇)"
                raise RobotError(f"pinocchio and MuJoCo disagree on the {what} by {err:.3g} "
                                 f"(allowed {bound:.3g}) at q = {np.round(q, 3).tolist()}", where, "model")
        for fid, kind, k in frames:
            oMf = data.oMf[fid]
            if kind == "body":
                pos, rot = d.xpos[k], d.xmat[k].reshape(3, 3)
            elif kind == "site":
                pos, rot = d.site_xpos[k], d.site_xmat[k].reshape(3, 3)
            else:
                pos, rot = d.cam_xpos[k], d.cam_xmat[k].reshape(3, 3)
            ep = float(np.abs(oMf.translation - pos).max())
            er = float(np.abs(oMf.rotation - rot).max())
            worst["pos_m"], worst["rot"] = max(worst["pos_m"], ep), max(worst["rot"], er)
            if ep > tol["pos_m"] or er > tol["rot"]:
                raise RobotError(f"pinocchio and MuJoCo disagree on the pose of frame '{model.frames[fid].name}' "
                                 f"by {ep:.3g} m / {er:.3g} (allowed {tol['pos_m']:.0e} m / {tol['rot']:.0e}) "
                                 f"at q = {np.round(q, 3).tolist()}", where, "model")
    return EngineCheck(worst["mass"], worst["bias"], worst["pos_m"], worst["rot"], arm, len(frames), configs,
                       time.perf_counter() - t0)
