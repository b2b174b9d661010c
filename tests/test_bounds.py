"""Robust invariant bounds (Section 5): invariance by worst-case simulation, tightness, recovery.

The *true* state follows eq. (20); the controller sees true - Delta with Delta anywhere in its box
(adversarial corners and random); the input is any value the bounds admit.
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from reactive_lang.control.bounds import (
    NOMINAL,
    JointLimitBounds,
    Uncertainty,
    lower_bound,
    position_bounds,
    tightening,
    torque_bounds,
    upper_bound,
    velocity_bounds,
)

REL = 1e-12
#: Deterministic in CI: ``derandomize`` draws the examples from a fixed sequence (varied within a run,
#: the same on every run), and no example database carries failures from one run to the next.
SETTINGS = dict(max_examples=120, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow])


def offset(v, a_max, T, unc, variant):
    """psi(v) of the set the bound keeps, written here from docs/robust-bounds.md (not the kernel):
    v²/(2 p̈max) (paper) or max(v²/(2A_e) + kappa v, the square (v + s)²/(2A_e) continued below
    its tangent point A_e T - s by the tangent) (tightened); 0 for v <= 0."""
    if variant == "paper":
        a_dec, s = a_max, 0.0
    else:
        a_dec, s, _ = tightening(a_max, T, unc)
    v_m = a_dec * T - s
    square = np.where(v >= v_m, (v + s) ** 2 / (2 * a_dec), 0.5 * a_dec * T * T + T * (v - v_m))
    psi = np.maximum(v**2 / (2 * a_dec) + s / a_dec * v, square)
    return np.where(v > 0, psi, 0.0)


def set_value(p, v, p_max, a_max, T, unc, variant):
    """phi of the set the bound keeps (<= 0 inside): I (paper) or I_r (tightened)."""
    return p + offset(v, a_max, T, unc, variant) - p_max


def worst_next(p, v, u, T, unc):
    """The next state at the corner that increases both p and v (+Delta, +nu, +delta)."""
    vw = v + unc.dv
    a = u + unc.da
    return p + unc.dp + T * vw + 0.5 * T * T * a + unc.nu_p, vw + T * a + unc.nu_v


@st.composite
def problems(draw, with_model_error=True):
    T = draw(st.floats(0.001, 0.01))
    a_max = draw(st.floats(0.5, 30.0))
    scale = draw(st.floats(0.01, 2.0))
    p_max = draw(st.floats(-1.0, 1.0))
    dp = draw(st.floats(0.0, 0.01 * scale))
    dv = draw(st.floats(0.0, 0.25 * T * a_max))
    if with_model_error:
        da = draw(st.floats(0.0, 0.2 * a_max))
        nu_p = draw(st.floats(0.0, 0.9 * 0.5 * T * T * (a_max - da)))
        nu_v = draw(st.floats(0.0, 0.5 * T * (a_max - da)))
    else:
        da = nu_p = nu_v = 0.0
    unc = Uncertainty(dp=dp, dv=dv, nu_p=nu_p, nu_v=nu_v, da=da)
    seed = draw(st.integers(0, 2**32 - 1))
    return T, a_max, scale, p_max, unc, seed


def simulate_upper(T, a_max, scale, p_max, unc, seed, variant, steps=200, n=64, bound_unc=None,
                   model_error=True):
    """Worst-case simulation of n trajectories; returns max over time of (p - p_max)."""
    rng = np.random.default_rng(seed)
    bound_unc = unc if bound_unc is None else bound_unc
    v = rng.uniform(-3, 3, n) * scale
    p = p_max - offset(v, a_max, T, unc, variant) - rng.uniform(0, 1, n) ** 3 * scale
    worst = -np.inf
    for _ in range(steps):
        corner = rng.random(n) < 0.7  # adversarial corner (true ahead of measured) or random
        sp = np.where(corner, 1.0, rng.uniform(-1, 1, n))
        sv = np.where(corner, 1.0, rng.uniform(-1, 1, n))
        pm, vm = p - sp * unc.dp, v - sv * unc.dv
        hi = upper_bound(pm, vm, p_max, a_max, T, bound_unc, variant)
        lo = np.maximum(-a_max, np.minimum(hi.value, -a_max + rng.uniform(0, 2 * a_max, n)))
        pick = rng.random(n)
        u = np.where(pick < 0.5, hi.value, np.where(pick < 0.6, -a_max, rng.uniform(lo, hi.value)))
        delta = np.where(rng.random(n) < 0.7, unc.da, rng.uniform(-1, 1, n) * unc.da)
        nsign = np.where(rng.random(n) < 0.8, 1.0, rng.uniform(-1, 1, n)) if model_error else 0.0
        a = u + delta
        p, v = p + T * v + 0.5 * T * T * a + nsign * unc.nu_p, v + T * a + nsign * unc.nu_v
        worst = max(worst, float(np.max(p - p_max)))
    return worst


def tol(p_max, scale):
    return REL * max(1.0, abs(p_max), scale)


@settings(**SETTINGS)
@given(problems(with_model_error=False), st.sampled_from(["paper", "tightened"]))
def test_invariance_under_measurement_error(prob, variant):
    T, a_max, scale, p_max, unc, seed = prob
    assert simulate_upper(T, a_max, scale, p_max, unc, seed, variant) <= tol(p_max, scale)


@settings(**SETTINGS)
@given(problems(with_model_error=True))
def test_tightened_set_invariant_under_persistent_model_error(prob):
    T, a_max, scale, p_max, unc, seed = prob
    assert simulate_upper(T, a_max, scale, p_max, unc, seed, "tightened") <= tol(p_max, scale)


def test_nominal_bound_is_exceeded_by_measurement_error():
    """Why Section 5 exists: the nominal bound on a measured state 1 mm / 1 mm/s behind the truth."""
    unc = Uncertainty(dp=1e-3, dv=1e-3)
    worst = max(simulate_upper(0.004, 5.0, 1.0, 0.0, unc, seed, "paper", bound_unc=NOMINAL)
                for seed in range(4))
    assert worst > 0.9e-3  # about 1.1 mm past the limit
    assert simulate_upper(0.004, 5.0, 1.0, 0.0, unc, 0, "paper") <= 1e-12


@pytest.mark.parametrize("v0, expected_mm", [(0.1, 0.13), (1.0, 1.0), (2.0, 3.0)])
def test_paper_variant_excursion_under_model_error_is_reported(v0, expected_mm):
    """The paper's (22) with nu = 10 µm, 0.1 mm/s every step, input at its bound: excursions as in
    the issue; the tightened set, same run: none."""
    T, a, unc = 0.004, 5.0, Uncertainty(nu_p=1e-5, nu_v=1e-4)
    out = {}
    for variant in ("paper", "tightened"):
        p, v, worst = -v0**2 / (2 * a) - 0.01, v0, -np.inf
        for _ in range(3000):
            u = float(upper_bound(p, v, 0.0, a, T, unc, variant).value)
            p, v = p + T * v + 0.5 * T * T * u + unc.nu_p, v + T * u + unc.nu_v
            worst = max(worst, p)
        out[variant] = worst
    assert out["paper"] * 1e3 == pytest.approx(expected_mm, rel=0.1)
    assert out["tightened"] <= 1e-15


def test_unshifted_tightened_set_is_not_invariant_at_low_speed():
    """The set p + v²/(2A_e) + kappa v <= p_max (without the constant A_e kappa²/2 of I_r) leaks:
    on its boundary at v just below T·A_e, maximum braking under +nu ends past the limit by up to
    nu_p²/(2 T² A_e) (nu_v = 0).  This is why I_r carries the offset s = A_e kappa."""
    T, a, nu_p = 0.004, 5.0, 1e-5
    kappa = nu_p / (T * a)
    v = a * (T - kappa)  # the maximiser of the leak
    p = -(v**2 / (2 * a) + kappa * v)
    p_next = p + T * v - 0.5 * T * T * a + nu_p
    assert p_next == pytest.approx(nu_p**2 / (2 * T * T * a), rel=1e-6)
    # I_r excludes that state: the bound there is unrecoverable or keeps it inside
    b = upper_bound(p, v, 0.0, a, T, Uncertainty(nu_p=nu_p))
    assert not b.inside


def test_tightened_set_is_continuous_and_one_step_invariant():
    """I_r's offset psi is continuous (psi(0+) = 0: no jump of s²/(2 A_e) at v = 0, whose knife edge
    the old set had) and nondecreasing, and from its boundary at low speed, where the constant of the
    first version was replaced by the tangent line, maximum braking under the worst nu and actuation
    error ends inside (steps 1-2 of docs/robust-bounds.md, checked on a grid, not by the kernel)."""
    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(200):
        T, a_max = rng.uniform(0.001, 0.01), rng.uniform(0.5, 30.0)
        da = rng.uniform(0, 0.2 * a_max)
        nu_p = rng.uniform(0.0, 0.9 * 0.5 * T * T * (a_max - da))
        nu_v = rng.uniform(0.0, 0.5 * T * (a_max - da)) * (rng.random() < 0.7)
        unc = Uncertainty(nu_p=nu_p, nu_v=nu_v, da=da)
        a_e, s, valid = tightening(a_max, T, unc)
        assert valid
        v = np.concatenate([np.geomspace(1e-15, 1e-3, 50) * T * a_e, np.linspace(1e-3, 3.0, 400) * T * a_e])
        psi = offset(v, a_max, T, unc, "tightened")
        assert psi[0] <= 1e-12 * T * T * a_max and np.all(np.diff(psi) >= -1e-18)
        p = -psi  # on the boundary, p_max = 0
        a = -a_max + da  # maximum braking, the worst actuation error
        pn, vn = p + T * v + 0.5 * T * T * a + nu_p, v + T * a + nu_v
        assert np.all(set_value(pn, vn, 0.0, a_max, T, unc, "tightened") <= 1e-12 * T * T * a_max)
        checked += int(s > 0)
    assert checked > 100  # the offset s (kappa > 0) was exercised


#: How many of test_bound_is_tight's generated cases took each branch (filled by the property).
_TIGHT_CASES = {"recoverable": 0, "active": 0, "unrecoverable": 0}


@settings(**SETTINGS)
@given(problems(), st.sampled_from(["paper", "tightened"]), st.floats(-3, 3), st.floats(0, 1))
@example(  # found by hypothesis: at rest, 13 µm inside, the bound that stops the worst next velocity
    # exactly (v+ = 0) left v+ = 4e-19 after rounding, where I_r's old jump of s²/(2 A_e) put the
    # state 9.6e-8 outside; the set is now continuous at v = 0 (docs/robust-bounds.md)
    (0.005336440939552463, 2.0, 0.01, 0.0,
     Uncertainty(dp=0.0, dv=0.0013225455513592344, nu_p=1.4087634318205494e-05, nu_v=0.001953125, da=0.125), 0),
    "tightened", 0.0, 0.0013225455513592344)
def _bound_is_tight(prob, variant, v_frac, p_frac):
    """value keeps the worst next state inside; value + eps does not (the bound is the largest);
    from an unrecoverable state the value is maximum braking and even that leaves the set."""
    T, a_max, scale, p_max, unc, _ = prob
    if variant == "paper":
        unc = Uncertainty(dp=unc.dp, dv=unc.dv, da=unc.da)
    v = v_frac * scale
    p = p_max - p_frac * scale
    b = upper_bound(p, v, p_max, a_max, T, unc, variant)
    u = float(b.value)
    pn, vn = worst_next(p, v, u, T, unc)
    if b.recoverable:
        _TIGHT_CASES["recoverable"] += 1
        assert -a_max <= u <= a_max
        assert set_value(pn, vn, p_max, a_max, T, unc, variant) <= tol(p_max, scale)
        if b.active:
            _TIGHT_CASES["active"] += 1
            eps = 1e-6 * a_max
            pn, vn = worst_next(p, v, u + eps, T, unc)
            assert set_value(pn, vn, p_max, a_max, T, unc, variant) > 0
    else:
        # no input >= -a_max keeps the worst next state inside: the bound brakes at the maximum,
        # and the worst next state under maximum braking is outside the set (up to rounding)
        _TIGHT_CASES["unrecoverable"] += 1
        assert u == -a_max and not b.inside
        assert set_value(pn, vn, p_max, a_max, T, unc, variant) > -tol(p_max, scale)


def test_bound_is_tight():
    """The property over the generated cases, counted: each branch was exercised, the recoverable
    one (the bound proper, and its tightness where it is active) on most of them."""
    for k in _TIGHT_CASES:
        _TIGHT_CASES[k] = 0
    _bound_is_tight()
    n = sum(_TIGHT_CASES[k] for k in ("recoverable", "unrecoverable"))
    assert n >= SETTINGS["max_examples"] // 2, _TIGHT_CASES
    assert _TIGHT_CASES["recoverable"] >= n // 2, _TIGHT_CASES
    assert _TIGHT_CASES["active"] >= 10 and _TIGHT_CASES["unrecoverable"] >= 5, _TIGHT_CASES


def test_nominal_case_equals_paper_condition():
    rng = np.random.default_rng(0)
    T, a = 0.004, 5.0
    v = rng.uniform(-2, 2, 2000)
    p = -np.maximum(v, 0) ** 2 / (2 * a) - rng.uniform(0, 0.02, 2000)  # near the boundary of I
    tight = upper_bound(p, v, 0.0, a, T, NOMINAL, "tightened")
    paper = upper_bound(p, v, 0.0, a, T, NOMINAL, "paper")
    # both against an independent computation: the largest u in [-a, a] whose nominal next state
    # satisfies (18), by bisection on the set's own definition (not on the closed form)
    def phi_next(u):
        pn, vn = p + T * v + 0.5 * T * T * u, v + T * u
        return pn + np.where(vn > 0, vn**2 / (2 * a), 0.0)
    lo_u, hi_u = np.full_like(p, -a), np.full_like(p, a)
    for _ in range(80):
        mid = 0.5 * (lo_u + hi_u)
        ok = phi_next(mid) <= 0.0
        lo_u, hi_u = np.where(ok, mid, lo_u), np.where(ok, hi_u, mid)
    feasible = phi_next(np.full_like(p, -a)) <= 0.0
    expected = np.where(feasible, lo_u, -a)
    np.testing.assert_allclose(tight.value, expected, atol=1e-7 * a)
    np.testing.assert_allclose(paper.value, expected, atol=1e-7 * a)
    # (17)-(18) on the nominal next state A pi + B u: zero where the bound is active
    pn, vn = p + T * v + 0.5 * T * T * tight.value, v + T * tight.value
    phi = pn + np.where(vn > 0, vn**2 / (2 * a), 0.0)
    act = tight.active & tight.recoverable
    assert act.sum() > 300
    np.testing.assert_allclose(phi[act], 0.0, atol=1e-12)
    assert np.all(phi <= 1e-12)


def test_recovery_from_outside_is_maximum_braking():
    T, a = 0.004, 5.0
    for p, v in [(0.01, 0.0), (0.0, 2.0), (-0.001, 1.0)]:
        b = upper_bound(p, v, 0.0, a, T, Uncertainty.symmetric(1e-3, 1e-3))
        assert float(b.value) == -a and not b.recoverable and not b.inside
    lo = lower_bound(-0.01, 0.0, 0.0, a, T)
    assert float(lo.value) == a and not lo.recoverable


def test_no_nan_for_infinite_or_extreme_inputs():
    lo, hi = position_bounds(np.array([0.0, 1e6, -1e6]), np.array([0.0, 1e6, -1e6]), -np.inf, np.inf,
                             5.0, 0.004, Uncertainty.symmetric(1e-3, 1e-3))
    assert np.all(np.isfinite(lo.value)) and np.all(np.isfinite(hi.value))
    assert np.all(lo.value <= hi.value)


def test_velocity_bounds_are_robust():
    rng = np.random.default_rng(1)
    T, a, vmax = 0.004, 10.0, 2.0
    unc = Uncertainty(dv=0.01, nu_v=0.005, da=0.5)
    v = rng.uniform(-vmax, vmax, 500)
    for _ in range(300):
        vm = v - rng.uniform(-1, 1, 500) * unc.dv
        lo, hi = velocity_bounds(vm, vmax, a, T, unc)
        assert np.all(lo <= hi)
        u = rng.uniform(lo, hi) + rng.uniform(-1, 1, 500) * unc.da
        v = v + T * u + rng.choice([-1.0, 1.0], 500) * unc.nu_v
        assert np.all(np.abs(v) <= vmax * (1 + REL))


def test_torque_bounds_eq29_hold_for_every_friction_in_the_band():
    rng = np.random.default_rng(2)
    tau_max = np.array([87.0, 12.0])
    f_min, f_max = np.array([-1.0, 0.2]), np.array([1.5, 0.5])
    lo, hi = torque_bounds(tau_max, f_min, f_max)
    np.testing.assert_allclose(lo, [-86.0, -12.2])
    np.testing.assert_allclose(hi, [85.5, 11.5])
    for _ in range(1000):  # any B u + h in [lo, hi] plus any friction in the band is within limits
        bu_h = rng.uniform(lo, hi)
        tau = bu_h + rng.uniform(f_min, f_max)
        assert np.all(np.abs(tau) <= tau_max + 1e-12)


@settings(**SETTINGS)
@given(st.integers(0, 2**32 - 1), st.sampled_from(["paper", "tightened"]), st.booleans())
def test_joint_space_bounds_keep_all_limits(robot, seed, variant, model_error):
    """7 joints, 200 steps, random admissible inputs: positions and velocities never exceeded and
    the interval never empty (Del Prete's discrete-time incompatibility does not arise)."""
    rng = np.random.default_rng(seed)
    lim, T = robot.limits, 0.004
    # the paper's set is exact for measurement error only: under nu or an actuation error its
    # braking assumption no longer holds (shown above), so it gets Delta alone
    model_error = model_error and variant == "tightened"
    nu = (1e-6, 1e-4, 0.05) if model_error else (0.0, 0.0, 0.0)
    unc = Uncertainty(dp=1e-4, dv=1e-3, nu_p=nu[0], nu_v=nu[1], da=nu[2])
    jb = JointLimitBounds(lim.q_min, lim.q_max, lim.qd_max, lim.qdd_max, T, unc, variant=variant)
    q = rng.uniform(lim.q_min + 0.3, lim.q_max - 0.3)
    qd = rng.uniform(-0.9, 0.9, 7) * lim.qd_max
    # start inside the position sets
    room_hi = lim.q_max - q - np.maximum(qd, 0) ** 2 / (2 * 0.9 * lim.qdd_max)
    room_lo = q - lim.q_min - np.maximum(-qd, 0) ** 2 / (2 * 0.9 * lim.qdd_max)
    qd = np.where((room_hi < 0.01) | (room_lo < 0.01), 0.0, qd)
    for _ in range(200):
        qm = q - rng.uniform(-1, 1, 7) * unc.dp
        qdm = qd - rng.uniform(-1, 1, 7) * unc.dv
        b = jb(qm, qdm)
        assert np.all(b.lo <= b.hi) and np.all(b.velocity_ok)
        u = np.where(rng.random(7) < 0.5, np.where(rng.random(7) < 0.5, b.lo, b.hi), rng.uniform(b.lo, b.hi))
        a = u + rng.uniform(-1, 1, 7) * unc.da
        sign = rng.choice([-1.0, 1.0], 7)
        q, qd = q + T * qd + 0.5 * T * T * a + sign * unc.nu_p, qd + T * a + sign * unc.nu_v
        assert np.all(q <= lim.q_max + REL * 4) and np.all(q >= lim.q_min - REL * 4)
        assert np.all(np.abs(qd) <= lim.qd_max * (1 + REL))


def test_unknown_variant_is_a_clear_error():
    with pytest.raises(ValueError, match="unknown variant"):
        upper_bound(0.0, 0.0, 1.0, 1.0, 0.004, variant="loose")


def test_tracked_joint_bounds_hold_at_the_commanded_and_the_real_state(robot):
    """into_tracked: without tracking error it is into; with one, the interval lies inside the real
    state's, its upper end inside the one at q̇ + gain·|e_q| and its lower end inside the one at
    q̇ - gain·|e_q|, and inside the commanded state's wherever the two meet."""
    rng = np.random.default_rng(3)
    lim, T = robot.limits, 0.004
    jb = JointLimitBounds(lim.q_min, lim.q_max, lim.qd_max, lim.qdd_max, T, Uncertainty.symmetric(1e-4, 1e-2))
    gain = 125.7 / np.e
    for _ in range(50):
        q = rng.uniform(lim.q_min + 0.05, lim.q_max - 0.05)
        qd = rng.uniform(-0.95, 0.95, 7) * lim.qd_max
        lo, hi = np.empty(7), np.empty(7)
        jb.into_tracked(q, qd, np.zeros((2, 7)), gain, lo, hi)
        ref = jb(q, qd)
        np.testing.assert_array_equal(lo, ref.lo)
        np.testing.assert_array_equal(hi, ref.hi)
        err = np.stack([rng.uniform(-5e-3, 5e-3, 7), rng.uniform(-0.05, 0.05, 7)])
        jb.into_tracked(q, qd, err, gain, lo, hi)
        extra = gain * np.abs(err[0])
        up, down, cmd = jb(q + err[0], qd + err[1] + extra), jb(q + err[0], qd + err[1] - extra), jb(q, qd)
        meet = np.maximum(cmd.lo, down.lo) <= np.minimum(cmd.hi, up.hi)
        np.testing.assert_allclose(hi, np.where(meet, np.minimum(cmd.hi, up.hi), up.hi))
        np.testing.assert_allclose(lo, np.where(meet, np.maximum(cmd.lo, down.lo), down.lo))
