"""A circular arc of the TCP (``MoveC``): its geometry by arc length, and the limits of its
progress.

The arc runs from the start through the via point to the target on their circle; the
orientation turns from the start's to the target's at a constant rate about one world axis
(``R(s) = exp((s/L) Θ w) R0`` with ``Θ w = log(R1 R0ᵀ)``).  The controller plans the progress
along it, the arc length s in [0, L], with a one-coordinate trajectory generator
(``Controller._arc_reference``), so the speed and acceleration limits hold along the curve: its
speed within the path speed, the orientation's rate within the angular speed, and the
acceleration's norm (along the path and towards the centre, ṡ²/ρ) within the acceleration limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from reactive_lang.control.otg import MotionLimits

#: Three points whose via point lies nearer than this to the line through the other two (or any
#: two of which are this near) span no circle [m].
COLLINEAR_M = 1e-3
#: The share of the acceleration limit the centripetal acceleration ṡ²/ρ may take at the arc's
#: cruising speed; the progress's own acceleration gets the rest of the norm.
CENTRIPETAL_SHARE = 0.5


def collinear_error(start: np.ndarray, via: np.ndarray, target: np.ndarray) -> str | None:
    """Why the three points [m] (3,) span no arc (two coincide, or the via point lies on the line
    through the others, within ``COLLINEAR_M``), or None."""
    p0, p1, p2 = (np.asarray(p, float) for p in (start, via, target))
    for (a, b), what in (((p0, p2), "the start and the target"), ((p0, p1), "the start and the via point"),
                         ((p1, p2), "the via point and the target")):
        if np.linalg.norm(b - a) < COLLINEAR_M:
            return f"{what} coincide ({1e3 * np.linalg.norm(b - a):.1f} mm apart): they span no circle"
    chord = p2 - p0
    u = chord / np.linalg.norm(chord)
    rel = p1 - p0
    off = float(np.linalg.norm(rel - (rel @ u) * u))
    if off < COLLINEAR_M:
        return (f"the via point lies {1e3 * off:.2f} mm from the line through the start and the target: "
                "the three points are collinear and span no circle")
    return None


@dataclass(frozen=True)
class Arc:
    """The arc from ``point(0)`` (the start) through the via point to ``point(length)``.

    Attributes:
        center: the circle's centre [m] (3,); radius: its radius ρ [m].
        e1, e2: unit vectors of its plane [m/m] (3,): e1 towards the start, e2 = n × e1 (the
            direction of travel at the start).
        sweep: the angle the arc turns about the centre [rad], in (0, 2π).
        rot0: the orientation at the start, world_R_tcp (3, 3).
        turn: the orientation's rotation vector from the start to the target, world frame Θ w [rad] (3,).
    """

    center: np.ndarray
    radius: float
    e1: np.ndarray
    e2: np.ndarray
    sweep: float
    rot0: np.ndarray
    turn: np.ndarray

    @classmethod
    def through(cls, start: np.ndarray, via: np.ndarray, target: np.ndarray, rot0: np.ndarray,
                rot1: np.ndarray) -> "Arc":
        """The arc from ``start`` through ``via`` to ``target`` [m] (3,), turning from ``rot0`` to
        ``rot1`` (3, 3).

        Raises:
            ValueError: the points span no circle (``collinear_error``).
        """
        why = collinear_error(start, via, target)
        if why is not None:
            raise ValueError(why)
        p0, p1, p2 = (np.asarray(p, float) for p in (start, via, target))
        a, b = p0 - p2, p1 - p2
        axb = np.cross(a, b)
        center = p2 + np.cross((a @ a) * b - (b @ b) * a, axb) / (2.0 * (axb @ axb))
        n = np.cross(p1 - p0, p2 - p0)  # the travel p0 → p1 → p2 turns positively about n
        n /= np.linalg.norm(n)
        radius = float(np.linalg.norm(p0 - center))
        e1 = (p0 - center) / radius
        e2 = np.cross(n, e1)
        import pinocchio as pin  # here, not at the top: the compiler builds arcs and loads no kinematics

        rot0 = np.array(rot0, float)
        arc = cls(center, radius, e1, e2, 0.0, rot0, pin.log3(np.asarray(rot1, float) @ rot0.T))
        object.__setattr__(arc, "sweep", arc._angle(p2) or 2.0 * math.pi)
        return arc

    @property
    def length(self) -> float:
        """L = ρ · sweep [m]."""
        return self.radius * self.sweep

    @property
    def angle(self) -> float:
        """How far the orientation turns along the arc, Θ [rad]."""
        return float(np.linalg.norm(self.turn))

    def _angle(self, p: np.ndarray) -> float:
        """The angle of ``p``'s projection on the plane about the centre from the start, in [0, 2π)."""
        r = np.asarray(p, float) - self.center
        phi = math.atan2(float(r @ self.e2), float(r @ self.e1))
        return phi if phi >= 0.0 else phi + 2.0 * math.pi

    def point(self, s: float) -> np.ndarray:
        """The point at arc length ``s`` [m], shape (3,)."""
        phi = s / self.radius
        return self.center + self.radius * (math.cos(phi) * self.e1 + math.sin(phi) * self.e2)

    def tangent(self, s: float) -> np.ndarray:
        """The unit direction of travel at ``s``, shape (3,)."""
        phi = s / self.radius
        return -math.sin(phi) * self.e1 + math.cos(phi) * self.e2

    def rot(self, s: float) -> np.ndarray:
        """The orientation at ``s``, world_R_tcp (3, 3)."""
        import pinocchio as pin

        return pin.exp3(self.turn * (s / self.length)) @ self.rot0

    def project(self, p: np.ndarray) -> float:
        """The arc length [m] of the arc's point nearest ``p`` [m] (3,) (beyond the ends: the
        nearer end), in [0, L]."""
        phi = self._angle(p)
        if phi <= self.sweep:
            return phi * self.radius
        return self.length if phi - self.sweep < 2.0 * math.pi - phi else 0.0

    def distance(self, p: np.ndarray) -> float:
        """The distance [m] of ``p`` (3,) from the arc."""
        return float(np.linalg.norm(np.asarray(p, float) - self.point(self.project(p))))

    def remaining(self, p: np.ndarray) -> float:
        """How far ``p`` [m] (3,) is from the arc's end along it: the arc length left from its
        nearest point, plus its distance from the arc [m] (a move's progress, which the straight
        distance to the target is not on an arc of more than half a turn)."""
        s = self.project(p)
        return self.length - s + float(np.linalg.norm(np.asarray(p, float) - self.point(s)))

    def progress_limits(self, limits: MotionLimits) -> MotionLimits:
        """The limits of the progress s [m] under a Cartesian plan's ``limits`` (position group
        first, orientation second, ``plan.cartesian_limits``): the speed within the path speed,
        the angular speed (Θ/L ṡ) and what the centripetal share of the acceleration allows at
        this radius (ṡ²/ρ <= ``CENTRIPETAL_SHARE`` a); the acceleration within the rest of the
        norm and the angular acceleration; the jerk the position's."""
        v, a, j = float(limits.v_max[0]), float(limits.a_max[0]), float(limits.j_max[0])
        per_length = self.angle / self.length  # rad of orientation per m of progress
        speed = min(v, math.sqrt(CENTRIPETAL_SHARE * a * self.radius))
        accel = math.sqrt(1.0 - CENTRIPETAL_SHARE ** 2) * a
        if per_length > 1e-9:
            speed = min(speed, float(limits.v_max[3]) / per_length)
            accel = min(accel, float(limits.a_max[3]) / per_length)
            j = min(j, float(limits.j_max[3]) / per_length)
        return MotionLimits(np.array([speed]), np.array([accel]), np.array([j]))
