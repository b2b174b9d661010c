"""The simulated world: MuJoCo physics of the arm and the scene's objects, the axis controller, pushes.

The scene's objects (``Scenario.scene_objects``) are bodies named as in the scenario, each with one
geom of the same name: a fixed one (the ball) is welded to the world and collides with nothing, a
free one has a free joint (after the arm's joints in the state) and collides with the table, the
arm and the other objects (``ROBOT_CONTACT_BIT``).

The plant is the robot's own model plus the scene (``plant_model``): ``scene.xml`` for the default
arm, the robot's ``MjSpec`` with the scene parts, one torque motor per joint and the TCP's
force/torque sensors for any other ``RobotSpec``.

Physics runs at ``physics_dt`` (1 ms), the controller at ``control_dt`` (4 ms).  Two axis-controller
modes as in Fig. 2 of the paper:

* ``torque``: the controller's tau_k is applied directly (Fig. 2a);
* ``position``: a joint PD tracks the commanded q(k+1), qd(k+1), with tau_k as feed-forward
  (Fig. 2b, the common industrial case).  Within a control period the reference follows the
  constant-acceleration segment that ends at the command, so the PD sees a smooth reference.

Motor torques saturate at the actuators' ``ctrlrange`` (the torque limits).  The plant has joint
damping and dry friction (``arm.xml``, scaled by the scenario's ``friction_scale``) that the
controller's model does not know.

The PD lives in the actuators (MuJoCo's affine bias, force = ctrl - kp q - kd q̇, clamped to the
torque limits), so the ``implicitfast`` integrator treats its damping implicitly.  Computed by hand
and applied as a plain torque it was explicit, and the gains set from the mass matrix's diagonal
were too stiff for the arm's low-inertia self-motion (joints 1 and 3 counter-rotating near q2 = 0):
a 500 Hz limit cycle grew there until joint 3 saturated at ±87 N·m every millisecond, which the
period's mean torque hid and which showed as "joint velocity limit exceeded" in the campaigns.
"""

from __future__ import annotations

import math
from concurrent.futures import Future
from dataclasses import dataclass
from typing import Callable

from reactive_lang.mjgl import mujoco
import numpy as np

from reactive_lang.jit import njit
from reactive_lang.linalg import cross3
from reactive_lang.paths import ASSETS, SCENE_XML
from reactive_lang.robot.spec import GripperCommand, RobotSpec, default_spec
from reactive_lang.sim.render import RenderThread
from reactive_lang.sim.scenario import COLORS, SceneObject, Scenario, ScenarioError


#: The scene around a profile's robot (the parts of ``scene.xml`` other than the arm).
SCENE_PARTS_XML = ASSETS / "scene_parts.xml"
_PARTS_PREFIX = "scene-parts/"
#: Contact bit of the robot's geoms (their ``contype``; ``conaffinity`` 0; ``arm.xml``'s default
#: class for the default arm): they meet the table, whose ``conaffinity`` has this bit
#: (``scene.xml``), and not each other or the ball.
ROBOT_CONTACT_BIT = 2


#: The MuJoCo geom type of each object shape.
_GEOM_TYPES = {"sphere": mujoco.mjtGeom.mjGEOM_SPHERE, "box": mujoco.mjtGeom.mjGEOM_BOX,
               "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER}
#: A free object's friction (sliding, torsional, rolling; MuJoCo takes the larger of the two geoms'
#: values): with the finger pads' 1.2, two pads at 20 N hold 48 N, a 50 g ball's weight 100 times.
GRASP_FRICTION = (1.0, 0.01, 0.0001)
#: A free object's contact stiffness (solref: stiffness, damping), as stiff as the finger pads
#: (arm.xml): with MuJoCo's default the pads sank 12 mm into a 50 g ball.
GRASP_SOLREF = (-30000.0, -300.0)

#: Colour of the obstacles in the plant (RGBA): a grey blue, far from any colour the camera looks for.
OBSTACLE_RGBA = (0.35, 0.45, 0.6, 1.0)


def add_obstacles(s: mujoco.MjSpec, obstacles) -> None:
    """The scenario's obstacles (``robot.geometry.Obstacle``) as static geoms of the world body,
    named ``obstacle:<name>``: they collide with the robot's geoms (``conaffinity`` =
    ``ROBOT_CONTACT_BIT``) and with nothing else.  A capsule's axis is world z (MuJoCo's size: its
    radius and half-length, as the scenario's)."""
    types = {"box": mujoco.mjtGeom.mjGEOM_BOX, "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
             "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE}
    for o in obstacles:
        size = list(o.size) + [0.0] * (3 - len(o.size))
        s.worldbody.add_geom(name=f"obstacle:{o.name}", type=types[o.shape], size=size, pos=list(o.pos),
                             rgba=list(OBSTACLE_RGBA), contype=0, conaffinity=ROBOT_CONTACT_BIT)


def plant_model(spec: RobotSpec, objects: tuple[SceneObject, ...] | None = None, obstacles=()) -> mujoco.MjModel:
    """The simulated world for a robot: the default arm's ``scene.xml``, or a profile's robot
    (``spec.mjspec()``) with the scene parts, ``scene.xml``'s options and visual settings, one
    torque motor per arm joint (the robot's own actuators removed; ``ctrlrange`` = the torque
    limits), an actuated gripper's force-limited position servo per finger after them
    (``GripperSpec``: ``actuators``, ``stiffness``, ``damping``, ``force_max``) and the force/torque
    sensors at ``tcp``.  The robot's geoms collide with the table, the obstacles and the free
    objects, not with each other (``ROBOT_CONTACT_BIT``), the plant's friction is the model's joint damping and
    frictionloss (or the profile's ``[friction]`` table, already in ``spec.mjspec()``); and the
    scenario's ``obstacles`` (``add_obstacles``).

    ``objects`` None keeps the scene files' one ``ball`` (its position and radius are the caller's
    to set); otherwise the ball is replaced by these objects (``add_objects``).
    """
    if spec.source is None:
        if objects is None and not obstacles:
            return mujoco.MjModel.from_xml_path(str(SCENE_XML))  # arm.xml's geoms: ROBOT_CONTACT_BIT
        s = mujoco.MjSpec.from_file(str(SCENE_XML))
        if objects is not None:
            add_objects(s, objects)
        add_obstacles(s, obstacles)
        return s.compile()
    s = spec.mjspec()
    scene = mujoco.MjSpec.from_file(str(SCENE_XML))
    s.option.timestep, s.option.integrator = scene.option.timestep, scene.option.integrator
    s.option.gravity = scene.option.gravity
    g, q = s.visual.global_, s.visual.quality
    g.offwidth, g.offheight = max(g.offwidth, scene.visual.global_.offwidth), max(g.offheight, scene.visual.global_.offheight)
    for key in ("shadowsize", "offsamples", "numslices", "numstacks"):
        setattr(q, key, getattr(scene.visual.quality, key))
    s.compiler.discardvisual = False  # (a URDF's setting) it would discard the non-colliding geoms
    for geom in s.geoms:
        geom.contype, geom.conaffinity = ROBOT_CONTACT_BIT, 0
    for act in list(s.actuators):
        s.delete(act)
    for sensor in list(s.sensors):
        s.delete(sensor)
    for joint, tau in zip(spec.joint_names, spec.limits.tau_max):
        s.add_actuator(name=f"motor_{joint}", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT,
                       ctrllimited=True, ctrlrange=[-tau, tau])
    g = spec.gripper
    if g is not None and g.actuated:  # a force-limited position servo per finger, after the motors
        for name, joint, lo, hi in zip(g.actuators, g.joints, g.lower, g.upper):
            act = s.add_actuator(name=name, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT, ctrllimited=True,
                                 ctrlrange=[lo, hi], forcelimited=True, forcerange=[-g.force_max, g.force_max])
            act.set_to_position(kp=g.stiffness, kv=g.damping)
    parts = mujoco.MjSpec.from_file(str(SCENE_PARTS_XML))
    frame = s.worldbody.add_frame()
    for body in parts.worldbody.bodies:
        frame.attach_body(body, _PARTS_PREFIX, "")
    for kind in (s.bodies, s.geoms, s.lights, s.cameras, s.sites):
        for item in kind:
            if item.name.startswith(_PARTS_PREFIX):
                item.name = item.name[len(_PARTS_PREFIX):]
    for name, kind in (("ft_force", mujoco.mjtSensor.mjSENS_FORCE), ("ft_torque", mujoco.mjtSensor.mjSENS_TORQUE)):
        s.add_sensor(name=name, type=kind, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=spec.tcp)
    if objects is not None:
        add_objects(s, objects)
    add_obstacles(s, obstacles)
    return s.compile()


def add_objects(s: mujoco.MjSpec, objects: tuple[SceneObject, ...]) -> None:
    """Replace the scene's ``ball`` body by ``objects``: a body and a geom named for each, at its
    position and yaw; a free one gets a free joint, its mass and contacts with the table, the arm
    and the other objects (``ROBOT_CONTACT_BIT``: the table's ``conaffinity`` and the arm's
    ``contype``), torsional friction too (``condim`` 4) and the grip's friction and stiffness
    (``GRASP_FRICTION``, ``GRASP_SOLREF``), for a grasp; a fixed one is welded and
    collides with nothing."""
    s.delete(s.body("ball"))
    for o in objects:
        half = 0.5 * o.yaw
        body = s.worldbody.add_body(name=o.name, pos=list(o.pos), quat=[math.cos(half), 0.0, 0.0, math.sin(half)])
        size = list(o.size) + [0.0] * (3 - len(o.size))
        contact = 0 if o.fixed else ROBOT_CONTACT_BIT
        geom = body.add_geom(name=o.name, type=_GEOM_TYPES[o.shape], size=size, rgba=[*COLORS[o.color], 1.0],
                             mass=o.mass, contype=contact, conaffinity=contact, condim=1 if o.fixed else 4)
        if not o.fixed:  # graspable: held by the finger pads' friction (no weld)
            geom.friction, geom.solref = list(GRASP_FRICTION), list(GRASP_SOLREF)
            body.add_freejoint(name=f"{o.name}_free")
            body.mass, body.inertia, body.explicitinertial = o.mass, _inertia(o), True
            body.ipos, body.iquat = [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]  # at its centre


def _inertia(o: SceneObject) -> list[float]:
    """The principal moments of inertia [kg m²] of a solid object (3,), about its centre (the
    scene's compiler does not take them from the geoms)."""
    m = o.mass
    if o.shape == "sphere":
        return [0.4 * m * o.size[0] ** 2] * 3
    if o.shape == "box":
        a, b, c = o.size
        return [m * (b * b + c * c) / 3, m * (a * a + c * c) / 3, m * (a * a + b * b) / 3]
    r, h = o.size
    side = m * (3 * r * r + 4 * h * h) / 12
    return [side, side, 0.5 * m * r * r]


class WorldError(RuntimeError):
    """The simulation cannot continue (diverged physics, bad command)."""


@dataclass(slots=True)
class WorldState:
    """Measured robot state and ground truth at the start of a control cycle.

    Attributes:
        t: simulated time [s].
        q, qd: joint positions [rad] and velocities [rad/s], shape (n,).
        tau_applied: motor torques applied over the last period [N·m], shape (n,).
        f_ext_true: true external wrench at the TCP [N, N·m], shape (6,) (force; torque about the TCP):
            the pushes and the table's contact forces on the robot.
        tcp_pos, elbow_pos: true site positions [m], shape (3,); tcp_rot: TCP orientation (3, 3).
        ball_pos: true position of the object ``ball`` [m], shape (3,); NaN when the scene has none.
        eye_pos, eye_rot: true pose of the ``eye`` camera (MuJoCo convention: looks along -z),
            position [m] (3,) and world_R_camera (3, 3); NaN for a robot without a camera.
        ball_occluded: the line of sight from the camera to the first object's centre meets
            another geom first (the arm hiding it from its own camera).
        object_pos: true positions of the scene's objects [m], shape (n_objects, 3)
            (``World.objects`` order).
        object_quat: their orientations, unit quaternions (w, x, y, z), shape (n_objects, 4).
        object_occluded: the line of sight to each object's centre meets another geom first,
            shape (n_objects,) bool.
        gripper_width: the opening between the finger pads [m] (the finger joints' sum), NaN
            without an actuated gripper.
        gripper_force: the fingers' servo force, their mean magnitude [N] (what a gripper reports
            of its grip), NaN without an actuated gripper.
    """

    t: float
    q: np.ndarray
    qd: np.ndarray
    tau_applied: np.ndarray
    f_ext_true: np.ndarray
    tcp_pos: np.ndarray
    elbow_pos: np.ndarray
    ball_pos: np.ndarray
    tcp_rot: np.ndarray
    eye_pos: np.ndarray
    eye_rot: np.ndarray
    ball_occluded: bool = False
    object_pos: np.ndarray | None = None
    object_quat: np.ndarray | None = None
    object_occluded: np.ndarray | None = None
    gripper_width: float = math.nan
    gripper_force: float = math.nan


@dataclass(slots=True)
class StepBounds:
    """Where the arm went within one control period, at every physics step: over its states at
    the substeps' starts (the period's first state, the cycle's measurement, included; the next
    period's first excluded).

    Attributes:
        frames: lowest and highest world coordinates [m] of the TCP (rows 0, 1) and of the elbow
            (rows 2, 3), shape (4, 3).
        joints: lowest q [rad], highest q [rad] and largest |q̇| [rad/s] of each joint (rows 0-2),
            shape (3, n).
    """

    frames: np.ndarray
    joints: np.ndarray


class World:
    """MuJoCo world for one scenario.

    Args:
        scenario: the validated scenario.
        spec: the robot (default: the project's arm, simulated in ``scene.xml``; any other is
            built by ``plant_model``); its joints come first in the plant's state, its axis
            controller's bandwidth sets the PD.
    """

    def __init__(self, scenario: Scenario, spec: RobotSpec | None = None) -> None:
        self.scenario = scenario
        self.spec = spec = spec or default_spec()
        #: the scene's objects, in the order of ``WorldState.object_pos``
        self.objects = scenario.scene_objects
        # the scene files' own ball, welded: the default scene exactly as its files are
        only_ball = scenario.ball and not scenario.objects and not scenario.ball_free
        self.model = plant_model(spec, None if only_ball else self.objects, scenario.obstacles)
        self.model.opt.timestep = scenario.physics_dt
        self.model.dof_damping[:] *= scenario.friction_scale
        self.model.dof_frictionloss[:] *= scenario.friction_scale
        if only_ball:
            self.model.body_pos[self.model.body("ball").id] = scenario.ball_pos
            self.model.geom_size[self.model.geom("ball").id, 0] = scenario.ball_radius
        self._bodies = np.array([self.model.body(o.name).id for o in self.objects], int)
        self._geoms = np.array([self.model.geom(o.name).id for o in self.objects], int)
        #: index of ``ball`` in ``objects``, -1 when the scene has none
        self._ball = next((i for i, o in enumerate(self.objects) if o.name == "ball"), -1)
        self.data = mujoco.MjData(self.model)
        self.nq = spec.nq
        self.substeps = int(round(scenario.control_dt / scenario.physics_dt))
        self.tau_max = self.model.actuator_ctrlrange[: self.nq, 1].copy()
        # the motors as affine actuators: ctrl is the torque before the PD's state feedback, the
        # total is clamped to the torque limits (forcerange), ctrl itself is not
        self.model.actuator_ctrllimited[: self.nq] = 0
        self.model.actuator_forcelimited[: self.nq] = 1
        self.model.actuator_forcerange[: self.nq] = np.stack([-self.tau_max, self.tau_max], 1)
        self.model.actuator_biastype[: self.nq] = mujoco.mjtBias.mjBIAS_AFFINE
        self._mode: str | None = None
        self._tcp = self.model.site(spec.tcp).id
        self._elbow = self.model.site(spec.elbow).id
        self._eye = self.model.camera(spec.camera.name).id if spec.camera else -1
        self._ray_hit = np.zeros(1, np.int32)
        self._contact = np.zeros(6)  # one contact's force and torque, contact frame (mj_contactForce)
        self._floor = self.model.geom("floor").id
        # the robot's geoms: those of the bodies under the TCP's root body (its contacts are the
        # external wrench; an object's on the table are not)
        root = int(self.model.body_rootid[self.model.site_bodyid[self._tcp]])
        self._robot_geom = self.model.body_rootid[self.model.geom_bodyid] == root
        # the eye camera is a sensor: it sees geoms, not the sites drawn as markers for people
        self._eye_option = mujoco.MjvOption()
        self._eye_option.sitegroup[:] = 0
        self._ft_force = int(self.model.sensor("ft_force").adr[0])
        self._ft_torque = int(self.model.sensor("ft_torque").adr[0])
        # the sensor sits between the TCP's body (the default arm's "hand") and its parent: it
        # carries that body's subtree (the moving fingers, or a held gripper's welded ones)
        self._hand = int(self.model.site_bodyid[self._tcp])
        self._hand_mass = float(self.model.body_subtreemass[self._hand])
        # the geoms of the robot (its body tree), for the contacts the robot feels
        self._robot_geom = self.model.body_rootid[self.model.geom_bodyid] == self.model.body_rootid[self._hand]
        # an actuated gripper: its joints' qpos addresses, its actuators, the servo's reference
        # per finger [m] moving to the target at the commanded speed (World.command_gripper)
        g = spec.gripper
        self.gripper = g if g is not None and g.actuated else None
        if self.gripper is not None:
            self._fingers = np.array([self.model.joint(j).qposadr[0] for j in g.joints])
            self._finger_act = np.array([self.model.actuator(a).id for a in g.actuators])
            self._finger_lo, self._finger_hi = np.array(g.lower), np.array(g.upper)
        self._render: RenderThread | None = None
        self._tau_applied = np.zeros(self.nq)
        #: the last period's bounds at its physics steps (``step``); NaN before the first
        self.step_bounds = StepBounds(np.full((4, 3), np.nan), np.full((3, self.nq), np.nan))
        # each push resolved once: (push, site id or -1, body id, force (3,), torque (3,))
        self._pushes = []
        for i, push in enumerate(scenario.pushes):
            try:
                if push.site is not None:
                    sid = self.model.site(push.site).id
                    bid = int(self.model.site_bodyid[sid])
                else:
                    sid, bid = -1, self.model.body(push.body).id
            except KeyError:
                what, name = ("site", push.site) if push.site is not None else ("body", push.body)
                names = [getattr(self.model, what)(k).name for k in range(getattr(self.model, f"n{what}"))]
                raise ScenarioError(f"{scenario.source}: push [{i}]: the plant of {spec.name} has no {what} "
                                    f"{name!r}; allowed: {', '.join(n for n in names if n)}") from None
            self._pushes.append((push, sid, bid, np.asarray(push.force, float), np.asarray(push.torque, float)))
        self._pushing = False
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self, q0: np.ndarray | None = None) -> None:
        """Put the arm at rest at ``q0`` (default: the scenario's) and time 0."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[: self.nq] = self.scenario.start_posture(self.spec.home) if q0 is None else q0
        mujoco.mj_forward(self.model, self.data)
        mass = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, self.data, mass)
        diag = np.diag(mass)[: self.nq]
        self.kp = diag * self.spec.axis_bandwidth**2
        self.kd = diag * 2 * self.spec.axis_damping * self.spec.axis_bandwidth
        self._mode = None  # the actuators' feedback is set for the first step's mode
        self._tau_applied[:] = 0.0
        self.step_bounds.frames[:], self.step_bounds.joints[:] = np.nan, np.nan
        self.data.xfrc_applied[:] = 0.0
        self._pushing = False
        if self.gripper is not None:
            opening = np.array(self.gripper.opening)
            self.data.qpos[self._fingers] = opening
            self.command_gripper(GripperCommand(float(opening.sum()), self.gripper.force_max, 0.1))
            self.data.ctrl[self._finger_act] = opening
            mujoco.mj_forward(self.model, self.data)

    def command_gripper(self, cmd: GripperCommand) -> None:
        """Set the fingers' goal: each finger goes to half the width (within its range) at half
        the speed, pushing with at most ``cmd.force`` (the servo's force limit).  Without an
        actuated gripper: nothing."""
        if self.gripper is None:
            return
        k = len(self._fingers)
        # the reference starts where the fingers are (a finger stopped by a gripped object has its
        # reference beyond it: opening from there would push on for a while)
        self._finger_ref = np.clip(self.data.qpos[self._fingers], self._finger_lo, self._finger_hi)
        self._finger_goal = np.clip(np.full(k, cmd.width / k), self._finger_lo, self._finger_hi)
        self._finger_step = cmd.speed / k * self.model.opt.timestep
        # a finger's joint grows as it opens: closing is its servo's negative force, limited to
        # the commanded grip; opening keeps the full force
        force = min(max(cmd.force, 0.0), self.gripper.force_max)
        self.model.actuator_forcerange[self._finger_act] = (-force, self.gripper.force_max)

    def _move_fingers(self) -> None:
        """One physics step of the fingers' reference towards their goal; closing pushes with at
        most the commanded force (the servo's force limit, ``command_gripper``)."""
        ref = self._finger_ref
        ref += np.clip(self._finger_goal - ref, -self._finger_step, self._finger_step)
        self.data.ctrl[self._finger_act] = ref

    @property
    def t(self) -> float:
        return float(self.data.time)

    def state(self) -> WorldState:
        """The measured state (exact joint encoders) and the ground truth for logging.

        ``mj_step`` leaves the poses (sites, bodies, cameras) at the *start* of its last substep;
        they are recomputed here for the integrated joint state (0.26 mm stale at 1 rad/s without).
        """
        d = self.data
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_camlight(self.model, d)
        pos = d.xpos[self._bodies]
        occluded = np.zeros(len(self._bodies), bool)
        if self._eye >= 0:  # (no camera: nothing to hide an object from)
            eye = d.cam_xpos[self._eye]
            for i, geom in enumerate(self._geoms):
                mujoco.mj_ray(self.model, d, eye, pos[i] - eye, None, 1, -1, self._ray_hit)
                occluded[i] = self._ray_hit[0] != geom
        return WorldState(
            t=self.t,
            q=d.qpos[: self.nq].copy(),
            qd=d.qvel[: self.nq].copy(),
            tau_applied=self._tau_applied.copy(),
            f_ext_true=self.external_wrench_at_tcp(self.t),
            tcp_pos=d.site_xpos[self._tcp].copy(),
            elbow_pos=d.site_xpos[self._elbow].copy(),
            ball_pos=pos[self._ball].copy() if self._ball >= 0 else np.full(3, np.nan),
            tcp_rot=d.site_xmat[self._tcp].reshape(3, 3).copy(),
            eye_pos=d.cam_xpos[self._eye].copy() if self._eye >= 0 else np.full(3, np.nan),
            eye_rot=d.cam_xmat[self._eye].reshape(3, 3).copy() if self._eye >= 0 else np.full((3, 3), np.nan),
            ball_occluded=bool(occluded[0]) if len(occluded) else False,
            object_pos=pos,
            object_quat=d.xquat[self._bodies],
            object_occluded=occluded,
            gripper_width=float(d.qpos[self._fingers].sum()) if self.gripper is not None else math.nan,
            gripper_force=(float(np.abs(d.actuator_force[self._finger_act]).mean()) if self.gripper is not None
                           else math.nan),
        )

    # ------------------------------------------------------------------ pushes
    def _push_point(self, site: int, body: int) -> np.ndarray:
        """Where a push acts: its site, or its body's centre of mass [m] (3,)."""
        return self.data.site_xpos[site] if site >= 0 else self.data.xipos[body]

    def external_wrench_at_tcp(self, t: float) -> np.ndarray:
        """The pushes active at t and the table's and obstacles' contact forces on the robot, as one wrench at
        the TCP [N; N·m], shape (6,)."""
        wrench = np.zeros(6)
        tcp = self.data.site_xpos[self._tcp]
        for push, site, body, force, torque in self._pushes:
            if push.active(t):
                wrench[:3] += force
                wrench[3:] += torque + cross3(self._push_point(site, body) - tcp, force)
        d = self.data
        robot = self._robot_geom
        for i in range(d.ncon):  # the table's or an object's on a robot geom (not an object's on the table,
            c = d.contact[i]     # nor a finger's on the other finger)
            if robot[c.geom1] == robot[c.geom2]:
                continue
            mujoco.mj_contactForce(self.model, d, i, self._contact)
            # the contact force, in the contact frame, is geom1's on geom2
            force = (1.0 if robot[c.geom2] else -1.0) * (c.frame.reshape(3, 3).T @ self._contact[:3])
            wrench[:3] += force
            wrench[3:] += cross3(c.pos - tcp, force)
        return wrench

    def _apply_pushes(self) -> None:
        """Active pushes as Cartesian body wrenches (``xfrc_applied``, at each body's centre of mass),
        so that force/torque sensors see them as a real contact would load the structure."""
        xfrc, t = self.data.xfrc_applied, self.t
        active = [p for p in self._pushes if p[0].active(t)]
        if not active and not self._pushing:
            return
        xfrc[:] = 0.0
        for _, site, body, force, torque in active:
            xfrc[body, :3] += force
            xfrc[body, 3:] += torque + cross3(self._push_point(site, body) - self.data.xipos[body], force)
        self._pushing = bool(active)

    def sensor_wrench(self) -> np.ndarray:
        """The "ideal" force/torque sensor between link7 and the hand (the TCP's body and the
        bodies below it: the fingers, moving or held), as the external wrench
        on the hand at the TCP [N; N·m] (6,), world frame: the reading with the hand's own weight
        removed (its inertial forces are neglected; the default arm's hand and fingers weigh 0.13 kg).
        A held object is a load on the fingers: the reading carries its weight."""
        m, d = self.model, self.data
        R = d.site_xmat[self._tcp].reshape(3, 3)
        f = R @ d.sensordata[self._ft_force : self._ft_force + 3]
        t = R @ d.sensordata[self._ft_torque : self._ft_torque + 3]
        hand = self._hand
        weight = self._hand_mass * m.opt.gravity
        lever = d.subtree_com[hand] - d.site_xpos[self._tcp]
        # the sensor reports the hand's load on link7 with the opposite sign of the external load
        return np.concatenate([-f - weight, -t - cross3(lever, weight)])

    # ------------------------------------------------------------------ stepping
    def step(self, q_next: np.ndarray, qd_next: np.ndarray, qdd: np.ndarray, tau_ff: np.ndarray,
             mode: str | None = None) -> WorldState:
        """Advance one control period under the axis controller.

        Args:
            q_next, qd_next: commanded joint position [rad] and velocity [rad/s] at k+1, shape (n,).
            qdd: the commanded acceleration u_k over the period [rad/s^2], shape (n,).
            tau_ff: the controller's torque tau_k [N·m], shape (n,).
            mode: ``position`` or ``torque``; default the scenario's.

        Returns:
            The state at the start of the next cycle.

        Raises:
            WorldError: a non-finite command or diverged physics.
        """
        mode = mode or self.scenario.axis_mode
        if not math.isfinite(q_next.sum() + qd_next.sum() + qdd.sum() + tau_ff.sum()):  # finite iff all terms are
            raise WorldError("non-finite command sent to the axis controller")
        d, n, h = self.data, self.nq, self.model.opt.timestep
        period = self.substeps * h
        position = mode == "position"
        if mode != self._mode:
            self._mode = mode
            self.model.actuator_biasprm[:n, 1] = -self.kp if position else 0.0
            self.model.actuator_biasprm[:n, 2] = -self.kd if position else 0.0
        applied = np.zeros(n)
        q0, qd0 = np.empty(n), np.empty(n)
        bounds = self.step_bounds
        for j in range(self.substeps):
            # time left to the end of the period at this substep's start
            _axis_ctrl(q_next, qd_next, qdd, tau_ff, period - j * h, self.kp, self.kd, position, d.ctrl)
            self._apply_pushes()
            if self.gripper is not None:
                self._move_fingers()
            q0[:], qd0[:] = d.qpos[:n], d.qvel[:n]
            mujoco.mj_step(self.model, d)
            _add_applied(d.ctrl, self.kp, self.kd, q0, d.qvel, d.actuator_force, self.tau_max, position, applied)
            # mj_step left the sites at this substep's start, the state (q0, qd0)
            _track_steps(d.site_xpos, self._tcp, self._elbow, q0, qd0, j == 0, bounds.frames, bounds.joints)
        if not math.isfinite(d.qpos.sum() + d.qvel.sum()):
            raise WorldError(f"physics diverged at t = {self.t:.3f} s")
        self._tau_applied = applied / self.substeps
        return self.state()

    # ------------------------------------------------------------------ rendering
    def _posed(self, q: np.ndarray, width: np.ndarray | None, object_pos: np.ndarray | None = None,
               object_quat: np.ndarray | None = None):
        """A copy of the plant's data at each row of the arm's joints ``q`` (K, n) [rad], its
        kinematics computed (``mj_kinematics``), as ``(k, data)``: each finger joint at an equal
        share of the row's opening ``width`` (K,) [m] (NaN rows, or None: as they are now), each
        free object at its pose ``object_pos`` (K, n, 3) [m], ``object_quat`` (K, n, 4) where
        given and finite; the plant's other joints as they are now (the data is reused)."""
        m = self.model
        data = mujoco.MjData(m)
        data.qpos[:] = self.data.qpos
        fingers = self._fingers if self.gripper is not None and width is not None else None
        free = [int(m.jnt_qposadr[m.body_jntadr[b]]) if m.body_jntnum[b] and
                m.jnt_type[m.body_jntadr[b]] == mujoco.mjtJoint.mjJNT_FREE else -1 for b in self._bodies]
        posed = object_pos is not None and object_quat is not None
        for k, row in enumerate(np.asarray(q, float).reshape(-1, self.nq)):
            data.qpos[: self.nq] = row
            if fingers is not None and np.isfinite(width[k]):
                data.qpos[fingers] = np.clip(width[k] / len(fingers), self._finger_lo, self._finger_hi)
            for i, adr in enumerate(free if posed else ()):
                if adr >= 0 and np.all(np.isfinite(object_pos[k, i])):
                    data.qpos[adr: adr + 3], data.qpos[adr + 3: adr + 7] = object_pos[k, i], object_quat[k, i]
            mujoco.mj_kinematics(m, data)
            yield k, data

    def frame_poses(self, q: np.ndarray, frames: tuple[str, ...],
                    width: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo's world poses of the plant's sites, bodies or cameras ``frames`` (each looked up
        in that order: ``tcp``, ``elbow``; any link; ``eye``) at each row of the arm's joints
        ``q`` (K, n) [rad], the fingers at the rows' opening ``width`` (K,) [m] (the log's
        ``gripper_width``; ``_posed``): the ground truth of a frame the log has no column of, or
        of its rotation (``runtime.recorder.LogTruth``), from MuJoCo's own kinematics.

        Returns:
            positions [m] (K, F, 3) and rotation matrices (K, F, 3, 3), world from frame.

        Raises:
            KeyError: the plant has no site, body or camera of one of the names.
        """
        where = []
        for frame in frames:
            for kind in ("site", "body", "camera"):
                try:
                    where.append((kind, getattr(self.model, kind)(frame).id))
                    break
                except KeyError:
                    continue
            else:
                raise KeyError(f"the plant of {self.spec.name} has no site, body or camera {frame!r}")
        camera = any(kind == "camera" for kind, _ in where)
        q = np.asarray(q, float).reshape(-1, self.nq)
        pos, rot = np.empty((len(q), len(where), 3)), np.empty((len(q), len(where), 3, 3))
        for k, data in self._posed(q, width):
            if camera:
                mujoco.mj_camlight(self.model, data)
            arrays = {"site": (data.site_xpos, data.site_xmat), "body": (data.xpos, data.xmat),
                      "camera": (data.cam_xpos, data.cam_xmat)}
            for f, (kind, index) in enumerate(where):
                p, r = arrays[kind]
                pos[k, f], rot[k, f] = p[index], r[index].reshape(3, 3)
        return pos, rot

    def geom_gaps(self, q: np.ndarray, width: np.ndarray | None, object_pos: np.ndarray | None,
                  object_quat: np.ndarray | None, part: str, other: str, reach: float) -> np.ndarray:
        """MuJoCo's own distance [m] (K,) between the surfaces of ``part`` and ``other`` at each
        row of the arm's joints ``q`` (K, n) [rad] (``mj_geomDistance``, the least over
        ``part``'s colliding geoms; negative: they overlap by that much; ``reach`` where they
        are farther than ``reach`` [m] apart), the fingers at the rows' opening ``width`` (K,)
        [m] and the free objects at their true poses ``object_pos`` (K, n, 3) [m],
        ``object_quat`` (K, n, 4) (the log's columns; ``_posed``): the ground truth of the
        obstacle rows (``runtime.recorder.LogTruth``).

        Args:
            part: a body of the robot (its geoms that collide), or ``held(<object>)``: the
                object's geom.
            other: an obstacle's name (the geom ``obstacle:<name>``) or ``table`` (the ``floor``).

        Raises:
            KeyError: the plant has no such body (or none of its geoms collides), object or obstacle.
        """
        m = self.model
        if part.startswith("held(") and part.endswith(")"):
            geoms = [m.geom(part[5:-1]).id]
        else:
            body = m.body(part).id
            geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == body
                     and (m.geom_contype[g] != 0 or m.geom_conaffinity[g] != 0)]
            if not geoms:
                raise KeyError(f"no geom of the plant's body {part!r} collides")
        target = m.geom("floor" if other == "table" else f"obstacle:{other}").id
        out = np.empty(len(np.asarray(q).reshape(-1, self.nq)))
        for k, data in self._posed(q, width, object_pos, object_quat):
            out[k] = min(mujoco.mj_geomDistance(m, data, g, target, reach, None) for g in geoms)
        return out

    def render_async(self, camera: "str | mujoco.MjvCamera" = "eye", width: int = 320, height: int = 240,
                     then: Callable[[np.ndarray], object] | None = None, sites: bool | None = None) -> Future:
        """Capture the current state from a camera; the image (or ``then(image)``) arrives as a
        future from the render thread (``sim/render.py``).

        Args:
            camera: the camera's name, or a free ``mujoco.MjvCamera`` (the video's close-up);
                width, height: image size [px].
            then: optional function applied to the image on the render thread.
            sites: draw the site markers (MuJoCo's default option); None: not for the robot's
                camera (``RobotSpec.camera``, ``eye`` on the default arm), which is a sensor and
                sees geoms only, drawn for any other camera.
        """
        if self._render is None:
            self._render = RenderThread(self.model)
        if sites is None:  # the robot's own camera is a sensor, whatever its name
            sites = self.spec.camera is None or not isinstance(camera, str) or camera != self.spec.camera.name
        option = None if sites else self._eye_option
        return self._render.submit(self.data, camera, width, height, then, option)

    def render(self, camera: "str | mujoco.MjvCamera" = "eye", width: int = 320, height: int = 240,
               sites: bool | None = None) -> np.ndarray:
        """RGB image (height, width, 3) uint8 from a camera, rows top to bottom; ``sites`` as for
        ``render_async``."""
        return self.render_async(camera, width, height, sites=sites).result()

    def close(self) -> None:
        if self._render is not None:
            self._render.close()
            self._render = None


@njit(cache=True)
def _axis_ctrl(q_next, qd_next, qdd, tau_ff, rem, kp, kd, position, ctrl):
    """The actuators' input at one substep: τ_ff, plus in ``position`` mode the PD's reference part
    kp q_ref + kd q̇_ref on the commanded segment (q_ref, q̇_ref at ``rem`` before its end); the
    actuators subtract kp q + kd q̇ (their affine bias) and clamp the sum to the torque limits.
    All arrays (n,); rem [s]; position: bool; ctrl: out."""
    for i in range(tau_ff.shape[0]):
        u = tau_ff[i]
        if position:
            q_ref = q_next[i] - qd_next[i] * rem + 0.5 * qdd[i] * rem * rem
            qd_ref = qd_next[i] - qdd[i] * rem
            u += kp[i] * q_ref + kd[i] * qd_ref
        ctrl[i] = u


@njit(cache=True)
def _track_steps(site_xpos, tcp, elbow, q, qd, first, frames, joints):
    """Widen one period's ``StepBounds`` by a physics state (reset to it when ``first``):
    site_xpos (nsite, 3) [m] with the TCP's and the elbow's rows ``tcp``, ``elbow``; q, qd (n,)
    [rad, rad/s]; frames (4, 3) and joints (3, n): in/out."""
    for a in range(3):
        for row, site in ((0, tcp), (2, elbow)):
            x = site_xpos[site, a]
            if first or x < frames[row, a]:
                frames[row, a] = x
            if first or x > frames[row + 1, a]:
                frames[row + 1, a] = x
    for i in range(q.shape[0]):
        if first or q[i] < joints[0, i]:
            joints[0, i] = q[i]
        if first or q[i] > joints[1, i]:
            joints[1, i] = q[i]
        v = abs(qd[i])
        if first or v > joints[2, i]:
            joints[2, i] = v


@njit(cache=True)
def _add_applied(ctrl, kp, kd, q0, qvel, force, tau_max, position, applied):
    """Add the torque a substep applied: ``implicitfast`` integrates the actuators' damping
    implicitly, i.e. with the velocity at the end of the substep, so the torque the arm felt is
    ctrl - kp q0 - kd q̇1 (clamped), not the ``actuator_force`` MuJoCo reports at its start; an
    actuator clamped at the start contributes no derivative and applied its limit.  ctrl, kp, kd,
    tau_max (n,); q0 (n,) the arm's position at the substep's start; qvel the velocity at its end
    and force MuJoCo's actuator force, their first n entries read; position: bool; applied (n,):
    in/out, the sum over the substeps."""
    for i in range(applied.shape[0]):
        tau = force[i]
        if position and abs(force[i]) < tau_max[i]:
            tau = min(max(ctrl[i] - kp[i] * q0[i] - kd[i] * qvel[i], -tau_max[i]), tau_max[i])
        applied[i] += tau
