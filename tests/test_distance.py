"""The Distance family (control/constraints/distance.py): its row against finite differences of
the real distance along a joint trajectory, and its invariance in closed loop."""

import numpy as np
import pytest

from reactive_lang.control.bounds import bound_kernel
from reactive_lang.control.constraints import RowContext
from reactive_lang.control.constraints.distance import Distance
from reactive_lang.control.qp import Block
from reactive_lang.robot.model import RobotModel


@pytest.fixture(scope="module")
def model():
    return RobotModel()


def row(family, snap, period=0.004, nominal=True):
    block = Block(np.zeros((1, snap.qd.shape[0])), np.zeros(1), np.zeros(1))
    ctx = RowContext(snap, period, np.zeros(snap.qd.shape[0]), nominal=nominal)
    ok = family.fill(ctx, block)
    return block, ctx, ok


@pytest.mark.parametrize("seed", range(5))
def test_the_row_is_the_second_derivative_of_the_distance(model, seed):
    """E u + (the row's drift) = d²/dt² |p(q(t)) - c| at t = 0 for q(t) = q + q̇ t + u t²/2,
    checked by central differences of the true TCP position: the normal, the J̇q̇ term and the
    curvature term (|ṗ|² - ṙ²)/r are all needed."""
    rng = np.random.default_rng(seed)
    n = model.nq
    q = np.array(model.spec.home) + rng.uniform(-0.3, 0.3, n)
    qd = rng.uniform(-0.8, 0.8, n)
    u = rng.uniform(-2.0, 2.0, n)
    center = model.frame_pose(q, model.spec.tcp)[0] + rng.uniform(-0.3, 0.3, 3)
    family = Distance(model.spec.tcp, center, radius=10.0)  # far: the bound is the free capability
    snap = model.snapshot(q, qd, (model.spec.tcp,))
    block, ctx, _ = row(family, snap)

    def r(t):
        return np.linalg.norm(model.frame_pose(q + qd * t + 0.5 * u * t * t, model.spec.tcp)[0] - center)

    h = 1e-4
    rdd = (r(h) - 2 * r(0.0) + r(-h)) / (h * h)
    # the row is  E u <= hi  with  hi = r̈_sup - drift: the drift is what E u lacks of r̈, and
    # r̈_sup is the one robust closed form at (r, ṙ), computed here on its own
    d = snap.pos[0] - center
    v = snap.jac[0, :3] @ qd
    r0, rdot = np.linalg.norm(d), (d / np.linalg.norm(d)) @ v
    sup = bound_kernel(r0, rdot, 10.0, 1.0, 0.004, 0.0, 0.0, 0.0, 0.0, 0.0, True, False, np.inf)[0]
    drift = sup - block.hi[0]
    assert float(block.E[0] @ u) + drift == pytest.approx(rdd, rel=1e-4, abs=1e-4)
    assert ctx.margins[family.name] == pytest.approx(10.0 - r(0.0))


def test_a_point_driven_outwards_by_the_worst_input_stays_inside():
    """Invariance (Section 5): a point mass p̈ = u, measured with errors up to the box (1 mm,
    1 mm/s, drawn at random each cycle), driven by the most outward acceleration the row allows
    (the QP's worst choice) plus 2 m/s² tangentially up to 1 m/s, never leaves the sphere: the
    curvature term pays for the tangential speed.  (The walls' default box makes their set the
    paper's, exact for measurement error, ``bounds.effective_variant``; persistent modelling error
    is the joint and wall tests' business, tests/test_bounds.py.)"""
    center, radius, T = np.zeros(3), 0.3, 0.004

    class Snap:  # the family reads a snapshot: a point whose Jacobian is the identity
        frame_names = ("p",)

        def __init__(self, p, v):
            self.pos, self.qd = p[None, :], v.copy()
            self.jac = np.concatenate([np.eye(3), np.zeros((3, 3))])[None, :, :]
            self.jdot_qdot = np.zeros((1, 6))

        def index(self, name):
            return 0

    family = Distance("p", center, radius, a_max=1.0, period=T)
    rng = np.random.default_rng(3)
    worst = -np.inf
    for trial in range(20):
        p = rng.normal(size=3)
        p *= 0.2 / np.linalg.norm(p)
        v = rng.normal(size=3)
        v *= 0.2 / np.linalg.norm(v)  # inside the invariant set: 0.2 m + (0.2 m/s)²/(2 · 1 m/s²) < 0.3 m
        for _ in range(1500):
            dp = rng.uniform(-1, 1, 3)
            dv = rng.uniform(-1, 1, 3)
            seen = Snap(p + 1e-3 * dp / max(np.abs(dp).max(), 1e-9) / np.sqrt(3),
                        v + 1e-3 * dv / max(np.abs(dv).max(), 1e-9) / np.sqrt(3))
            block, _, _ = row(family, seen, T, nominal=False)
            e = block.E[0]
            tangent = np.cross(e, [0.0, 0.0, 1.0])
            tangent = tangent / (np.linalg.norm(tangent) or 1.0)
            a = e * block.hi[0] / (e @ e) + (2.0 * tangent if np.linalg.norm(v) < 1.0 else 0.0)
            p = p + T * v + 0.5 * T * T * a
            v = v + T * a
            worst = max(worst, np.linalg.norm(p - center) - radius)
    assert -5e-3 < worst <= 1e-6, worst  # it was driven to the boundary, and not beyond
