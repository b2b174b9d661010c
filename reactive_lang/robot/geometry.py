"""The robot's links as capsules, for the line-of-sight rows (``control/constraints/sight.py``).

``sight_capsules(spec)`` returns the capsules (and cylinders, as capsules) of the robot's sight
links (the line-of-sight rows' geometry).  A link given by a mesh
(the URDF robots) gets the capsule MuJoCo fits to the mesh's bounding box (a geom of capsule
type with the mesh's name, ``compiler fitaabb``), which encloses it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from reactive_lang.robot.spec import RobotSpec

if TYPE_CHECKING:  # the simulator's library, loaded where used: the language layer imports this module
    import mujoco


def _fitted_model(spec: RobotSpec) -> mujoco.MjModel:
    """The robot-only model with every mesh geom of the sight links replaced by its fitted capsule."""
    import mujoco

    s = spec.mjspec()
    links = set(spec.sight_links)
    changed = False
    for geom in s.geoms:
        if geom.type == mujoco.mjtGeom.mjGEOM_MESH and geom.parent.name in links:
            geom.type = mujoco.mjtGeom.mjGEOM_CAPSULE
            changed = True
    if not changed:
        return spec.mujoco_model()
    s.compiler.fitaabb = True
    return s.compile()


def sight_capsules(spec: RobotSpec):
    """The capsules of ``spec.sight_links`` (cached on the spec).

    Returns:
        (names (k,), body index into ``spec.sight_links`` (k,) int, axis ends a, b in the body
        frame (k, 3) each [m], radii (k,) [m]).
    """
    import mujoco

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
