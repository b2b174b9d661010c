"""The arm as the browser draws it: one triangle mesh per body of the robot's own MuJoCo model
(meshes and primitive geoms alike, in the body's frame, with their colours), and the bodies' poses
for a joint configuration by MuJoCo's forward kinematics.

Any robot profile works: the meshes come from the compiled plant model (``sim.world.plant_model``),
so what the browser shows is what was simulated.  ``RobotScene.eye_image`` renders the robot's
eye camera offscreen from the same model (``sim.render.RenderThread``, EGL) at a logged state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from reactive_lang.mjgl import mujoco
import numpy as np

from reactive_lang.robot.spec import RobotSpec
from reactive_lang.sim.render import RenderThread
from reactive_lang.sim.world import plant_model

#: Geom groups drawn (MuJoCo's viewer shows 0-2 by default; 3+ hold collision copies).
VISIBLE_GROUPS = 2


@dataclass(frozen=True)
class BodyMesh:
    """One body's visual geometry, in the body's frame.

    Attributes:
        name: the body's name in the model.
        body_id: its index in the model.
        vertices: (V, 3) [m]; faces: (F, 3) vertex indices; colors: (V, 4) RGBA in 0..255.
    """

    name: str
    body_id: int
    vertices: np.ndarray
    faces: np.ndarray
    colors: np.ndarray


def _primitive(kind: int, size: np.ndarray):
    """A MuJoCo primitive geom as a trimesh (None for planes and unsupported types)."""
    import trimesh

    g = mujoco.mjtGeom
    if kind == g.mjGEOM_BOX:
        return trimesh.creation.box(extents=2 * size[:3])
    if kind == g.mjGEOM_SPHERE:
        return trimesh.creation.icosphere(subdivisions=2, radius=size[0])
    if kind == g.mjGEOM_ELLIPSOID:
        m = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
        m.apply_scale(size[:3])
        return m
    if kind == g.mjGEOM_CAPSULE:
        return trimesh.creation.capsule(height=2 * size[1], radius=size[0], count=[16, 8])
    if kind == g.mjGEOM_CYLINDER:
        return trimesh.creation.cylinder(radius=size[0], height=2 * size[1], sections=24)
    return None


def _rgba(model: mujoco.MjModel, geom: int) -> np.ndarray:
    mat = model.geom_matid[geom]
    rgba = model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[geom]
    return np.clip(np.asarray(rgba) * 255, 0, 255).astype(np.uint8)


def _quat_matrix(quat: np.ndarray) -> np.ndarray:
    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, np.asarray(quat, dtype=float))
    return m.reshape(3, 3)


class RobotScene:
    """The robot's visual geometry and its forward kinematics.

    Args:
        spec: the robot (``load_robot``).
    """

    def __init__(self, spec: RobotSpec):
        self.spec = spec
        self.model = plant_model(spec)
        self.data = mujoco.MjData(self.model)
        self._qpos_adr = np.array([self.model.jnt_qposadr[mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, j)]
                                   for j in spec.joint_names])
        g = spec.gripper
        #: the finger joints' qpos addresses (an actuated gripper's), empty without one
        self._fingers = np.array([self.model.joint(j).qposadr[0] for j in g.joints], int) if (
            g is not None and g.actuated) else np.zeros(0, int)
        if len(self._fingers):  # the fingers at their start opening (the plant's, sim/world.py)
            self.data.qpos[self._fingers] = g.opening
        self.bodies = self._body_meshes()
        self._ball = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "ball")
        self._render: RenderThread | None = None
        # the eye camera is a sensor: it sees geoms, not the sites drawn as markers (as sim/world.py)
        self._eye_option = mujoco.MjvOption()
        self._eye_option.sitegroup[:] = 0

    def _body_meshes(self) -> list[BodyMesh]:
        import trimesh

        m = self.model
        ball = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "ball")
        parts: dict[int, list] = {}
        for geom in range(m.ngeom):
            body = int(m.geom_bodyid[geom])
            if body == 0 or body == ball or m.geom_group[geom] > VISIBLE_GROUPS or m.geom_rgba[geom][3] == 0:
                continue
            kind = m.geom_type[geom]
            if kind == mujoco.mjtGeom.mjGEOM_MESH:
                mesh_id = m.geom_dataid[geom]
                v0, nv = m.mesh_vertadr[mesh_id], m.mesh_vertnum[mesh_id]
                f0, nf = m.mesh_faceadr[mesh_id], m.mesh_facenum[mesh_id]
                mesh = trimesh.Trimesh(m.mesh_vert[v0:v0 + nv].copy(), m.mesh_face[f0:f0 + nf].copy(), process=False)
            else:
                mesh = _primitive(kind, m.geom_size[geom])
                if mesh is None:
                    continue
            transform = np.eye(4)
            transform[:3, :3] = _quat_matrix(m.geom_quat[geom])
            transform[:3, 3] = m.geom_pos[geom]
            mesh.apply_transform(transform)
            parts.setdefault(body, []).append((mesh, _rgba(m, geom)))
        out = []
        for body, items in sorted(parts.items()):
            verts, faces, colors, offset = [], [], [], 0
            for mesh, rgba in items:
                verts.append(np.asarray(mesh.vertices, dtype=np.float32))
                faces.append(np.asarray(mesh.faces, dtype=np.uint32) + offset)
                colors.append(np.tile(rgba, (len(mesh.vertices), 1)))
                offset += len(mesh.vertices)
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, body) or f"body{body}"
            out.append(BodyMesh(name, body, np.concatenate(verts), np.concatenate(faces), np.concatenate(colors)))
        return out

    def poses(self, q: np.ndarray, gripper_width: float = math.nan) -> tuple[np.ndarray, np.ndarray]:
        """The bodies' world poses at the joint configuration ``q`` (n,) [rad], the fingers at
        ``gripper_width`` [m] (the log's, the finger joints' sum, shared equally; NaN: where
        they were last).

        Returns:
            (positions (B, 3) [m], orientations (B, 4) as w, x, y, z), in the order of ``bodies``.
        """
        self.data.qpos[self._qpos_adr] = q
        if len(self._fingers) and math.isfinite(gripper_width):
            self.data.qpos[self._fingers] = gripper_width / len(self._fingers)
        mujoco.mj_kinematics(self.model, self.data)
        ids = [b.body_id for b in self.bodies]
        return self.data.xpos[ids].copy(), self.data.xquat[ids].copy()

    def eye_image(self, q: np.ndarray, ball_pos: np.ndarray, width: int = 320, height: int = 240,
                  ball_radius: float | None = None) -> np.ndarray | None:
        """The robot's eye camera's image with the arm at ``q`` and the ball at ``ball_pos``.

        Args:
            q: joint configuration (n,) [rad].
            ball_pos: the ball's centre (3,) [m] (NaN: the ball where the model puts it).
            width, height: image size [px].
            ball_radius: the ball's radius [m] (None: the model's).

        Returns:
            RGB (height, width, 3) uint8, rows top to bottom; None when the robot has no camera.
        """
        if self.spec.camera is None:
            return None
        if self._render is None:
            self._render = RenderThread(self.model)
        if self._ball >= 0 and np.all(np.isfinite(ball_pos)):
            self.model.body_pos[self._ball] = ball_pos
            if ball_radius is not None:
                self.model.geom_size[self.model.geom("ball").id, 0] = ball_radius
        self.data.qpos[self._qpos_adr] = q
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)  # the camera's pose (mj_kinematics leaves it)
        return self._render.submit(self.data, self.spec.camera.name, width, height,
                                   option=self._eye_option).result()

    def close(self) -> None:
        """Release the offscreen renderer (its GL context); idempotent."""
        if self._render is not None:
            self._render.close()
            self._render = None
