"""Line of sight through the robot's own geometry: does the arm hide a point from its camera?

The visibility constraint keeps the object inside the clear image (``vision/view.py``) but not out
of the arm's shadow: a push that turns the hand back towards the base can put the arm's links
between the camera and the object.  When visibility is lost, this says whether that is why, from
the robot description at the measured joint positions and the object's estimated position (no
ground truth), so the run's reason can name the link.
"""

from __future__ import annotations

from reactive_lang.mjgl import mujoco
import numpy as np

from reactive_lang.robot.spec import RobotSpec, default_spec


class LineOfSight:
    """Ray casts against the arm's geoms (the robot's own model, nothing else).

    Args:
        spec: the robot description (default: the project's arm); it must have a camera.
    """

    def __init__(self, spec: RobotSpec | None = None):
        spec = spec or default_spec()
        self.model = spec.mujoco_model()  # shared, read only
        self.data = mujoco.MjData(self.model)
        self._camera = self.model.camera(spec.camera.name).id
        self._hit = np.zeros(1, np.int32)

    def blocker(self, q: np.ndarray, point: np.ndarray, radius: float = 0.0) -> str | None:
        """The name of the body whose geom cuts the segment from the camera to the object, or None.

        Args:
            q: joint positions [rad], shape (n,).
            point: the object's centre [m], shape (3,).
            radius: the object's radius [m]: a hit beyond its near surface does not count.
        """
        self.data.qpos[: len(q)] = q
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)
        eye = self.data.cam_xpos[self._camera].copy()
        d = np.asarray(point, float) - eye
        dist = float(np.linalg.norm(d))
        look = -self.data.cam_xmat[self._camera].reshape(3, 3)[:, 2]  # MuJoCo cameras look along -z
        if dist <= radius or d @ look <= 0.0:  # inside the object, or behind the camera: not a matter of sight
            return None
        at = mujoco.mj_ray(self.model, self.data, eye, d / dist, None, 1, -1, self._hit)
        if self._hit[0] < 0 or at < 0 or at > dist - radius:
            return None
        return self.model.body(int(self.model.geom_bodyid[self._hit[0]])).name
