"""Point-feature image model of the eye-in-hand camera (Section 6.1, eqs. 30-31).

Pixel convention of the paper: e = -λ x_C/z_C + e_max/2, f = -λ y_C/z_C + f_max/2, with z_C > 0 in
front of the camera.  MuJoCo cameras look along their -z with y up, so the paper's frame C is
MuJoCo's camera frame turned half a turn about y: x_C = -x_mj, y_C = y_mj, z_C = -z_mj.  Then e grows
to the right and f downwards in the rendered image (row 0 at the top), as OpenCV indexes it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from reactive_lang.jit import njit
from reactive_lang.linalg import cross3
from reactive_lang.robot.spec import EYE

if TYPE_CHECKING:
    from reactive_lang.robot.model import FrameState
    from reactive_lang.vision.view import ClearView

#: MuJoCo camera frame -> paper camera frame C.
R_MJ_C = np.diag([-1.0, 1.0, -1.0])


@dataclass(frozen=True)
class CameraModel:
    """Intrinsics: image size [px] and focal length λ [px] (from the vertical field of view), and
    what of the image the camera's own hand leaves clear (``vision/view.py``; None: all of it).

    Attributes:
        frame: the camera's frame in the robot's models and snapshots (``RobotSpec.camera.name``;
            ``robot_camera`` sets it from the spec).
    """

    width: int = 320
    height: int = 240
    fovy_deg: float = 60.0
    frame: str = EYE
    view: ClearView | None = field(default=None, compare=False, repr=False)

    @cached_property
    def _clear_view(self) -> ClearView:
        if self.view is not None:
            return self.view
        from reactive_lang.vision.view import ClearView  # (view.py builds on this module)

        return ClearView.unobstructed(self.width, self.height)

    @cached_property
    def clear(self) -> tuple[np.ndarray, np.ndarray]:
        """The clear rectangle (lo, hi) in (e, f) [px], pixel edges, each (2,), read-only."""
        return self._clear_view.lo, self._clear_view.hi

    @cached_property
    def rim_index(self) -> np.ndarray:
        """Flat indices of the pixels where a blob may be cut off: the image border and, with a
        view, the pixels next to the hand's silhouette."""
        return np.flatnonzero(self._clear_view.rim)

    @cached_property
    def focal(self) -> float:
        return 0.5 * self.height / math.tan(math.radians(self.fovy_deg) / 2)

    @cached_property
    def center(self) -> np.ndarray:
        """Image centre (e_max/2, f_max/2) [px], shape (2,), read-only."""
        c = np.array([0.5 * self.width, 0.5 * self.height])
        c.flags.writeable = False
        return c


def camera_rotation(eye: FrameState) -> np.ndarray:
    """world_R_C of the paper's camera frame."""
    return eye.rot @ R_MJ_C


def to_camera(pos: np.ndarray, rot: np.ndarray, point_w: np.ndarray) -> np.ndarray:
    """A world point's coordinates in the paper's camera frame C [m], shape (3,), for a camera at
    ``pos`` [m] with MuJoCo orientation ``rot`` (world_R_camera, looking along -z)."""
    return (rot @ R_MJ_C).T @ (point_w - pos)


def project(cam: CameraModel, eye: FrameState, point_w: np.ndarray) -> tuple[np.ndarray, float]:
    """Exact projection of a world point: (ξ = (e, f) [px], depth z_C [m])."""
    p = to_camera(eye.pos, eye.rot, point_w)
    return cam.center - cam.focal * p[:2] / p[2], float(p[2])


def sphere_extent(cam: CameraModel, center_c: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray] | None:
    """Exact bounding box of a sphere's image: (lo (2,), hi (2,)) in (e, f) [px], or None when the
    camera is inside it or it is not wholly in front of the camera.

    Args:
        center_c: the sphere's centre in C [m] (``to_camera``); radius: its radius [m].

    Off-axis the silhouette is an ellipse stretched radially by 1/cos θ, so a circle of radius
    λR/z around the centre's projection understates it near the border (by ~20 % at the image
    corner).  The extreme rays are the tangent planes through the optical centre that contain an
    image axis: for the e-extent, s = x/z with (X - sZ)² = R²(1 + s²), i.e.
    s = (XZ ± R √(X² + Z² - R²)) / (Z² - R²); likewise for f with Y.
    """
    X, Y, Z = center_c
    if Z <= radius or Z * Z - radius * radius <= 0:
        return None
    lo, hi = np.empty(2), np.empty(2)
    out = np.empty((2, 6))
    for i, a in enumerate((X, Y)):
        silhouette_edges(float(a), float(Z), radius, cam.focal, out)
        lo[i], hi[i] = out[0, 0], out[1, 0]
    return lo + cam.center, hi + cam.center


@njit(cache=True)
def silhouette_edges(a, Z, R, lam, out):
    """The exact image edges of a sphere along one image axis and their derivatives.

    For the sphere's centre at (a, Z) in C (a = X for the e axis, Y for f) the two tangent planes
    through the optical centre containing the other image axis give s± = (aZ ± R q) / D with
    q = √(a² + Z² - R²), D = Z² - R² (see ``sphere_extent``); the edges, relative to the image
    centre, are lo = -λ s+ and hi = -λ s-.

    Args:
        a, Z: the centre's coordinate along the axis and its depth [m] (Z > R).
        R: sphere radius [m]; lam: focal length λ [px].
        out: (2, 6) filled per edge (lo, hi) with: value [px], ∂/∂a, ∂/∂Z [px/m],
            ∂²/∂a², ∂²/∂a∂Z, ∂²/∂Z² [px/m²].
    """
    D = Z * Z - R * R
    q = math.sqrt(max(a * a + D, 1e-18))
    q3 = q * q * q
    q_a, q_Z = a / q, Z / q
    q_aa, q_aZ, q_ZZ = D / q3, -a * Z / q3, (a * a - R * R) / q3
    for k in range(2):
        sg = 1.0 if k == 0 else -1.0  # s+ gives the lower edge
        N = a * Z + sg * R * q
        N_a, N_Z = Z + sg * R * q_a, a + sg * R * q_Z
        N_aa, N_aZ, N_ZZ = sg * R * q_aa, 1.0 + sg * R * q_aZ, sg * R * q_ZZ
        s = N / D
        s_a = N_a / D
        s_Z = (N_Z * D - 2.0 * Z * N) / (D * D)
        s_aa = N_aa / D
        s_aZ = (N_aZ * D - 2.0 * Z * N_a) / (D * D)
        s_ZZ = ((N_ZZ * D - 2.0 * N) * D - 4.0 * Z * (N_Z * D - 2.0 * Z * N)) / (D * D * D)
        out[k, 0], out[k, 1], out[k, 2] = -lam * s, -lam * s_a, -lam * s_Z
        out[k, 3], out[k, 4], out[k, 5] = -lam * s_aa, -lam * s_aZ, -lam * s_ZZ


@njit(cache=True)
def _interaction(x, y, z, lam):
    """L at normalised coordinates (x, y) = (x_C, y_C)/z_C and depth z for ξ = -λ (x, y) + centre."""
    return -lam * np.array([[-1 / z, 0.0, x / z, x * y, -(1 + x * x), y],
                            [0.0, -1 / z, y / z, 1 + y * y, -x * y, -x]])


@dataclass(slots=True)
class FeatureKinematics:
    """ξ̇ = P q̇ and ξ̈ = Ṗq̇ + P u for one point feature.

    Attributes:
        P: feature Jacobian L J_C [px/rad], shape (2, n).
        pdot_qdot: Ṗq̇, the feature acceleration at u = 0 [px/s²], shape (2,).
        rate: P q̇ [px/s], shape (2,).
        Pz: Jacobian of the point's depth z_C [m/rad], shape (n,): ż = Pz q̇.
        depth_rate, depth_acc: ż [m/s] and z̈ at u = 0 [m/s²].
    """

    P: np.ndarray
    pdot_qdot: np.ndarray
    rate: np.ndarray
    Pz: np.ndarray
    depth_rate: float
    depth_acc: float


def feature_kinematics(cam: CameraModel, eye: FrameState, qd: np.ndarray, point_c: np.ndarray) -> FeatureKinematics:
    """P, Ṗq̇ and ξ̇ for a static point at ``point_c`` (coordinates in C [m]).

    P = L J_C with J_C the camera twist Jacobian in C.  Ṗq̇ is the exact second derivative of the
    projection along q̈ = 0: with ω, v the camera's angular and linear velocity and a, ω̇ their
    accelerations at q̈ = 0 (J̇q̇), all in C, the point moves as ṗ = -v - ω×p and
    p̈ = -a + ω×v - ω̇×p - ω×ṗ; ë and f̈ follow from the quotient rule.
    """
    P, Pz = np.empty((2, len(qd))), np.empty(len(qd))
    pdq, rate, depth = np.empty(2), np.empty(2), np.empty(2)
    feature_kernel(eye.rot, eye.jac, eye.jdot_qdot, qd, np.asarray(point_c, float), cam.focal, P, pdq, rate, Pz,
                   depth)
    return FeatureKinematics(P, pdq, rate, Pz, float(depth[0]), float(depth[1]))


@njit(cache=True)
def feature_kernel(rot_mj, jac, jdqd, qd, p, lam, P, pdot_qdot, rate, Pz, depth, M=None, pd_out=None,
                   pdd_out=None):
    """``feature_kinematics`` into P (2, n), Ṗq̇ (2,), ξ̇ (2,), Pz (n,) and depth = (ż, z̈ at u = 0);
    optionally the point's own kinematics in C: M (3, n) with ṗ = M q̇, and ṗ, p̈ at u = 0 (3,);
    callable from other kernels.

    rot_mj is MuJoCo's world_R_camera; C is it turned half a turn about y (``R_MJ_C``).
    """
    n = qd.shape[0]
    Rt = np.ascontiguousarray((rot_mj @ R_MJ_C).T)  # C_R_world
    Jc = np.zeros((6, n))
    for i in range(3):
        for k in range(3):
            for j in range(n):
                Jc[i, j] += Rt[i, k] * jac[k, j]
                Jc[3 + i, j] += Rt[i, k] * jac[3 + k, j]
    z = p[2]
    P[:, :] = _interaction(p[0] / z, p[1] / z, z, lam) @ Jc
    tw = Jc @ qd
    v, w = tw[:3], tw[3:]
    a = Rt @ jdqd[:3]
    wd = Rt @ jdqd[3:]
    pd = -v - cross3(w, p)
    pdd = -a + cross3(w, v) - cross3(wd, p) - cross3(w, pd)
    zd, zdd = pd[2], pdd[2]
    for j in range(n):  # ż = (-v - ω×p)_z = -v_z - ω_x p_y + ω_y p_x
        Pz[j] = -Jc[2, j] - p[1] * Jc[3, j] + p[0] * Jc[4, j]
    depth[0], depth[1] = zd, zdd
    if M is not None:  # ṗ = (-J_v + [p]× J_ω) q̇
        for j in range(n):
            M[0, j] = -Jc[0, j] + p[1] * Jc[5, j] - p[2] * Jc[4, j]
            M[1, j] = -Jc[1, j] + p[2] * Jc[3, j] - p[0] * Jc[5, j]
            M[2, j] = Pz[j]
        for i in range(3):
            pd_out[i], pdd_out[i] = pd[i], pdd[i]
    for r in range(2):
        first = (pd[r] * z - p[r] * zd) / (z * z)
        second = (pdd[r] * z - p[r] * zdd) / (z * z) - 2 * zd * first / z
        rate[r] = -lam * first
        pdot_qdot[r] = -lam * second
