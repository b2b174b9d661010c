"""A tool: a point and axes rigidly fixed to the robot's TCP (RAPID ``tooldata``, URScript's TCP).

A tool is one more frame of the robot: ``RobotModel.add_tool`` adds it to the kinematic model, so a
snapshot carries it like the TCP (position, rotation, Jacobian, J̇q̇) and every constraint family,
the trajectory generator and the admittance act on it by its name (``Tool.frame``).  Nothing else
special-cases it: a plan names the frame it controls (``control.plan.Plan.frame``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: The snapshot frame of a tool is named this prefix and the tool's name.
TOOL_PREFIX = "tool:"


@dataclass(frozen=True, eq=False)
class Tool:
    """A tool as declared by ``tool name = pose(x, y, z[, rx, ry, rz]);``.

    Attributes:
        name: the tool's name in the program.
        pos: its point in the TCP frame [m], shape (3,).
        rot: its axes in the TCP frame, tcp_R_tool, shape (3, 3).
    """

    name: str
    pos: np.ndarray
    rot: np.ndarray = field(default_factory=lambda: np.eye(3))

    @property
    def frame(self) -> str:
        """The tool's frame name in the kinematic model and the snapshots."""
        return TOOL_PREFIX + self.name

    def point(self, tcp_pos: np.ndarray, tcp_rot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The tool's pose in the world from the TCP's: (position [m] (3,), world_R_tool (3, 3))."""
        return tcp_pos + tcp_rot @ self.pos, tcp_rot @ self.rot

    def tcp_of(self, pos: np.ndarray, rot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The TCP pose that puts the tool at (pos [m] (3,), world_R_tool (3, 3)): the inverse of
        ``point``."""
        tcp_rot = rot @ self.rot.T
        return pos - tcp_rot @ self.pos, tcp_rot
