"""The robot's links as capsules: for the line-of-sight rows (``control/constraints/sight.py``) and
the obstacle rows (``control/constraints/obstacle.py``, ``link_capsules``), and the scene's obstacles.

``sight_capsules(spec)`` returns the capsules (and cylinders, as capsules) of the robot's sight
links (the line-of-sight rows' geometry).  A link given by a mesh
(the URDF robots) gets the capsule MuJoCo fits to the mesh's bounding box (a geom of capsule
type with the mesh's name, ``compiler fitaabb``), which encloses it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from reactive_lang.robot.spec import RobotSpec

if TYPE_CHECKING:  # the simulator's library, loaded where used: the language layer imports this module
    from reactive_lang.mjgl import mujoco


def _meshes_as_capsules(spec: RobotSpec, links: set[str] | None = None) -> mujoco.MjModel:
    """The robot-only model with every mesh geom (of ``links``' bodies; None: of every body)
    replaced by the capsule MuJoCo fits to the mesh's bounding box (``compiler fitaabb``); the
    model itself where there is no such mesh."""
    from reactive_lang.mjgl import mujoco

    s = spec.mjspec()
    changed = False
    for geom in s.geoms:
        if geom.type == mujoco.mjtGeom.mjGEOM_MESH and (links is None or geom.parent.name in links):
            geom.type = mujoco.mjtGeom.mjGEOM_CAPSULE
            changed = True
    if not changed:
        return spec.mujoco_model()
    s.compiler.fitaabb = True
    return s.compile()


def _fitted_model(spec: RobotSpec) -> mujoco.MjModel:
    """The robot-only model with every mesh geom of the sight links replaced by its fitted capsule."""
    return _meshes_as_capsules(spec, set(spec.sight_links))


def sight_capsules(spec: RobotSpec):
    """The capsules of ``spec.sight_links`` (cached on the spec).

    Returns:
        (names (k,), body index into ``spec.sight_links`` (k,) int, axis ends a, b in the body
        frame (k, 3) each [m], radii (k,) [m]).
    """
    from reactive_lang.mjgl import mujoco

    cached = spec.cached("sight_capsules")
    if cached is not None:
        return cached
    model = _fitted_model(spec) if spec.source is not None else spec.mujoco_model()
    bodies = spec.sight_links
    names, index, a, b, r = [], [], [], [], []
    for g in range(model.ngeom):
        body = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.geom_bodyid[g]))
        if body not in bodies or int(model.geom_type[g]) not in (int(mujoco.mjtGeom.mjGEOM_CAPSULE),
                                                                 int(mujoco.mjtGeom.mjGEOM_CYLINDER)):
            continue
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, model.geom_quat[g])
        axis = rot.reshape(3, 3)[:, 2] * model.geom_size[g, 1]
        names.append(f"sight_{body}_{len([n for n in names if n.startswith(f'sight_{body}_')])}")
        index.append(bodies.index(body))
        a.append(model.geom_pos[g] - axis)
        b.append(model.geom_pos[g] + axis)
        r.append(model.geom_size[g, 0])
    out = (tuple(names), np.array(index, np.int64), np.array(a).reshape(-1, 3), np.array(b).reshape(-1, 3),
           np.array(r))
    return spec.keep("sight_capsules", out)


# --------------------------------------------------------------------------- obstacles and link capsules
#: Obstacle shapes (``[[obstacle]] shape``) and the number of ``size`` values each takes: a sphere's
#: radius, a box's half-sizes (x, y, z; axis-aligned), a capsule's radius and half-length (its axis
#: along world z).
OBSTACLE_SHAPES = {"sphere": 1, "box": 3, "capsule": 2}


@dataclass(frozen=True)
class Obstacle:
    """A static obstacle of the scene (``[[obstacle]]``), world frame.

    Attributes:
        name: its name (``obstacle_<i>`` when the scenario gives none); the plant's geom is
            ``obstacle:<name>``.
        shape: ``sphere``, ``box`` or ``capsule``.
        size: radius | half-sizes (x, y, z) | (radius, half-length) [m].
        pos: centre [m], shape (3,).
    """

    name: str
    shape: str
    size: tuple[float, ...]
    pos: tuple[float, float, float]

    @property
    def radius(self) -> float:
        """The radius around its core [m]: a point (sphere), a segment (capsule), the box itself (0)."""
        return 0.0 if self.shape == "box" else float(self.size[0])

    @property
    def half_extent(self) -> np.ndarray:
        """Half-sizes of its core along x, y, z [m] (3,): the box's half-sizes, a capsule's axis
        half-length along z, zeros for a sphere."""
        if self.shape == "box":
            return np.array(self.size, float)
        if self.shape == "capsule":
            return np.array([0.0, 0.0, self.size[1]])
        return np.zeros(3)

    @property
    def bounding_radius(self) -> float:
        """Radius of the sphere about ``pos`` that encloses it [m]."""
        return float(np.linalg.norm(self.half_extent)) + self.radius


@dataclass(frozen=True)
class LinkCapsules:
    """The arm's collision geometry as capsules on the controller's link frames.

    Attributes:
        names: one label per capsule, ``<body>/<geom>`` (k,).
        links: the pinocchio frames (bodies) the capsules ride on, distinct, in kinematic order.
        body: for each capsule, its link's index into ``links`` (k,) int.
        a, b: the capsule's axis ends in its link's frame [m] (k, 3) each.
        radius: the radii [m] (k,).
    """

    names: tuple[str, ...]
    links: tuple[str, ...]
    body: np.ndarray
    a: np.ndarray
    b: np.ndarray
    radius: np.ndarray


def _enclosing_capsule(gtype: int, size: np.ndarray) -> tuple[np.ndarray, float] | None:
    """(axis half-vector in the geom's frame (3,), radius) of a capsule that encloses a geom of
    type ``gtype`` and ``size``, or None for a plane/height field.  A capsule or cylinder is its
    own (a cylinder's rim is inside the capsule of its radius); a box's capsule runs along its
    longest half-size a with radius sqrt(b² + c²) (its corners on the capsule's surface); a
    sphere is a capsule of length 0; an ellipsoid, a box of its half-axes."""
    from reactive_lang.mjgl import mujoco

    G = mujoco.mjtGeom
    if gtype in (int(G.mjGEOM_CAPSULE), int(G.mjGEOM_CYLINDER)):
        return np.array([0.0, 0.0, size[1]]), float(size[0])
    if gtype == int(G.mjGEOM_SPHERE):
        return np.zeros(3), float(size[0])
    if gtype in (int(G.mjGEOM_BOX), int(G.mjGEOM_ELLIPSOID)):
        k = int(np.argmax(size[:3]))
        axis = np.zeros(3)
        axis[k] = size[k]
        rest = np.delete(size[:3], k)
        return axis, float(np.sqrt(rest @ rest))
    return None


def _collision_model(spec: RobotSpec) -> mujoco.MjModel:
    """The robot-only model with every mesh geom replaced by the capsule MuJoCo fits to the mesh's
    bounding box (``compiler fitaabb``, as the line-of-sight capsules): a link's mesh is round
    about its long axis, so the capsule of the box's larger half-width holds it (the box's own
    enclosing capsule, sqrt(b² + c²), put the UR5's upper arm 5.6 cm into the table at its home)."""
    if spec.source is None:
        return spec.mujoco_model()
    return _meshes_as_capsules(spec)


def _posed_collision_model(spec: RobotSpec) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """``_collision_model`` with its data posed at the model's reference configuration
    (``mj_kinematics``), for reading the geoms' and bodies' frames."""
    from reactive_lang.mjgl import mujoco

    model = _collision_model(spec)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    return model, data


@dataclass(frozen=True)
class HeldObject:
    """An object in the gripper, as the obstacle rows keep it clear: the sphere about its centre
    that holds it, fixed in the TCP frame while it is held.

    Attributes:
        name: the object's name (the rows' labels: ``obstacle:post/held/ball``).
        centre: its centre in the TCP frame [m] (3,).
        radius: the sphere's radius [m].
    """

    name: str
    centre: np.ndarray
    radius: float


def link_capsules(spec: RobotSpec) -> LinkCapsules:
    """The capsules enclosing the robot's colliding geoms (``contype`` or ``conaffinity`` non-zero,
    or any geom of a profile's robot, whose plant makes them all collide) on moving bodies, each
    in its body's frame (every body is a frame of the controller's pinocchio model, MJCF or URDF),
    cached on the spec.  A held object's geometry is not here: it joins the obstacle rows as a
    sphere on the TCP (``HeldObject``, ``Obstacles(held=...)``).
    """
    from reactive_lang.mjgl import mujoco

    cached = spec.cached("link_capsules")
    if cached is not None:
        return cached
    model, data = _posed_collision_model(spec)
    names, links, body, a, b, r = [], [], [], [], [], []
    for g in range(model.ngeom):
        bid = int(model.geom_bodyid[g])
        if int(model.body_weldid[bid]) == 0:  # welded to the world: its distances never change
            continue
        if spec.source is None and model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0:
            continue  # the default arm's visual-only geoms
        fit = _enclosing_capsule(int(model.geom_type[g]), model.geom_size[g])
        if fit is None:
            continue
        host = bid
        axis, radius = fit
        R = data.geom_xmat[g].reshape(3, 3)
        Rb, pb = data.xmat[host].reshape(3, 3), data.xpos[host]
        ends = [Rb.T @ (data.geom_xpos[g] + sign * (R @ axis) - pb) for sign in (-1.0, 1.0)]
        link = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, host)
        if link not in links:
            links.append(link)
        geom = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}"
        names.append(f"{mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, bid)}/{geom}")
        body.append(links.index(link))
        a.append(ends[0])
        b.append(ends[1])
        r.append(radius)
    out = LinkCapsules(tuple(names), tuple(links), np.array(body, np.int64), np.array(a).reshape(-1, 3),
                       np.array(b).reshape(-1, 3), np.array(r, float))
    return spec.keep("link_capsules", out)


def finger_links(spec: RobotSpec) -> tuple[str, ...]:
    """The bodies an actuated gripper's finger joints move (their link frames), () without one."""
    g = spec.gripper
    if g is None or not g.actuated:
        return ()
    m = spec.mujoco_model()
    return tuple(m.body(int(m.joint(j).bodyid[0])).name for j in g.joints)


def level_links(spec: RobotSpec) -> tuple[str, ...]:
    """The moving bodies whose height no joint changes (every joint between them and the world a
    hinge about the vertical, as the default arm's first link): their distance to a table is the
    robot's build, which no row can keep and no motion break (``Obstacles``: no table pair).
    Cached on the spec."""
    from reactive_lang.mjgl import mujoco

    cached = spec.cached("level_links")
    if cached is not None:
        return cached
    model, data = _posed_collision_model(spec)
    out = []
    for b in range(1, model.nbody):
        chain, body = [], b
        while body != 0:
            chain += range(model.body_jntadr[body], model.body_jntadr[body] + model.body_jntnum[body])
            body = model.body_parentid[body]
        if chain and all(model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE and abs(data.xaxis[j, 2]) > 1 - 1e-9
                         for j in chain):
            out.append(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b))
    return spec.keep("level_links", tuple(out))
