"""Corrections to the 3D-F2 field (eqs 10-14, 24) and the eq (15) integrator's stability statement.

Each block is one defect found by an independent re-derivation:

1. eq (13) for an obstacle straight ahead of a link's end (beyond the segment
   on its axis): the perpendicular onto the infinite LINE is undefined there,
   and 1 mm to either side of the axis it points sideways in opposite
   directions.  The foot is now clamped to the link SEGMENT.
2. the Er -> 0 limit of eq (12) at Cx = Kp is Kf e^5 / (1 + e^5), not Kf / 2.
3. degenerate input (zero-length link, non-finite Cx, er_epsilon <= 0, tiny
   links whose squared length underflows): no NaN, no ZeroDivisionError.
4. the backward-Euler step of eq (15): spectral radius < 1 for k > 0 and any
   dt > 0; exactly 1 for k = 0 (a free joint drifts).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from vfplan_pin.config import DynamicsParams
from vfplan_pin.engine import eq15_dynamics
from vfplan_pin.engine.eq15_dynamics import SpringDamperDynamics
from vfplan_pin.forces.eq10_14_ellipsoid_field import (
    application_point,
    distance_ratio,
    repulsion_direction,
    repulsion_magnitude,
)

HYP = settings(derandomize=True, max_examples=400, database=None, deadline=None)

# the head-on example of the brief: a 0.3 m link along x, a box face 40 mm beyond its tip
P1 = np.array([0.0, 0.0, 0.0])
P2 = np.array([0.3, 0.0, 0.0])
KP, ER, KF = 1.15, 0.3, 100.0
AHEAD = np.array([0.34, 0.0, 0.0])
LIMIT_AT_KP = math.exp(5.0) / (1.0 + math.exp(5.0))  # 0.99330714907...


def angle(a: np.ndarray, b: np.ndarray) -> float:
    return math.acos(max(-1.0, min(1.0, float(a @ b) / (np.linalg.norm(a) * np.linalg.norm(b)))))


def random_links(rng: np.random.Generator, n: int):
    """``n`` draws of a link (P1, P2) in the unit cube, those shorter than 1 cm left out."""
    for _ in range(n):
        p1, p2 = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
        if np.linalg.norm(p2 - p1) >= 1e-2:
            yield p1, p2


def clamped_foot(p_ob, p1, p2):
    d = p2 - p1
    t = min(max(float((p_ob - p1) @ d) / float(d @ d), 0.0), 1.0)
    return p1 + t * d


# ---------------------------------------------------------------- 1. head-on obstacles, eq (13)


def test_head_on_example_is_in_the_field():
    """The case matters: the box face is between D_min and D_max, so the force is large."""
    cx = distance_ratio(AHEAD, P1, P2)
    assert cx == pytest.approx((0.34 + 0.04) / 0.3, rel=1e-12)
    assert KP < cx < KP + ER
    assert repulsion_magnitude(cx, KP, ER, KF) > 0.5 * KF


def test_head_on_direction_is_continuous_across_the_axis():
    """Moving the obstacle 1 mm in y turns the direction by ~1.4 degrees, it does not flip."""
    d0 = repulsion_direction(AHEAD, P1, P2)
    for dy in (1e-3, -1e-3):
        d = repulsion_direction(AHEAD + np.array([0.0, dy, 0.0]), P1, P2)
        assert angle(d, d0) < math.radians(2.0)
    up = repulsion_direction(AHEAD + np.array([0.0, 1e-3, 0.0]), P1, P2)
    down = repulsion_direction(AHEAD + np.array([0.0, -1e-3, 0.0]), P1, P2)
    assert angle(up, down) == pytest.approx(2.0 * math.atan2(1e-3, 0.04), rel=1e-9)  # 2.86 degrees
    # a fine sweep across the axis, in y and in z: no jump anywhere
    for axis in (1, 2):
        prev = None
        for s in np.linspace(-5e-3, 5e-3, 101):
            p = AHEAD.copy()
            p[axis] += s
            d = repulsion_direction(p, P1, P2)
            if prev is not None:
                assert angle(d, prev) < math.radians(0.5)
            prev = d


def test_head_on_direction_opposes_the_approach():
    """Ahead of the tip the push points from the obstacle to the link: -x here (and +x behind P1)."""
    np.testing.assert_allclose(repulsion_direction(AHEAD, P1, P2), [-1.0, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(repulsion_direction(np.array([-0.04, 0.0, 0.0]), P1, P2), [1.0, 0.0, 0.0],
                               atol=1e-15)
    for dy, dz in ((1e-3, 0.0), (-1e-3, 0.0), (0.0, 2e-3), (0.01, -0.01)):
        p = AHEAD + np.array([0.0, dy, dz])
        d = repulsion_direction(p, P1, P2)
        assert d[0] < -0.9
        # exactly the unit vector from P_ob to the nearest end of the link
        np.testing.assert_allclose(d, (P2 - p) / np.linalg.norm(P2 - p), atol=1e-15)


def test_direction_in_the_end_caps_points_to_the_nearest_end():
    rng = np.random.default_rng(11)
    for p1, p2 in random_links(rng, 200):
        L = p2 - p1
        p_ob = p1 + rng.uniform(-1.0, 2.0) * L + rng.normal(size=3) * 0.3
        d = repulsion_direction(p_ob, p1, p2)
        foot = clamped_foot(p_ob, p1, p2)
        assert np.linalg.norm(d) == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(d, (foot - p_ob) / np.linalg.norm(foot - p_ob), atol=1e-9)
        # it points from the obstacle to the link: moving along it brings P_ob nearer the segment
        assert float(d @ (foot - p_ob)) > 0.0


def test_direction_equals_eq13_abeam_the_segment():
    """Inside the segment's slab (foot between P1 and P2) it is the paper's eq (13)."""
    rng = np.random.default_rng(12)
    for p1, p2 in random_links(rng, 300):
        L = p2 - p1
        w = rng.normal(size=3)
        w -= (w @ L) / (L @ L) * L
        p_ob = p1 + rng.uniform(0.0, 1.0) * L + rng.uniform(1e-3, 2.0) * w / np.linalg.norm(w)
        # eq (13) with R1 taken from P_ob to P1 (the force points from P_ob to the link)
        Lh = L / np.linalg.norm(L)
        r1 = p1 - p_ob
        e13 = r1 - (r1 @ Lh) * Lh
        e13 /= np.linalg.norm(e13)
        d = repulsion_direction(p_ob, p1, p2)
        np.testing.assert_allclose(d, e13, atol=1e-9)
        assert abs(float(d @ Lh)) < 1e-9


def test_direction_continuous_across_the_slab_boundary():
    """Crossing the plane through P2 perpendicular to L (eq 13 -> end cap) does not jump."""
    prev = None
    for x in np.linspace(0.29, 0.31, 201):
        d = repulsion_direction(np.array([x, 0.02, 0.01]), P1, P2)
        if prev is not None:
            assert angle(d, prev) < math.radians(0.5)
        prev = d


def test_direction_fallbacks_on_the_segment():
    """P_ob on the segment itself: the obstacle-centre fallback (same construction), then a fixed axis."""
    for t in (0.0, 0.25, 1.0):
        p_ob = P1 + t * (P2 - P1)
        centre = np.array([0.1, 0.0, -0.5])  # abeam: its clamped foot is (0.1, 0, 0) -> +z
        np.testing.assert_allclose(repulsion_direction(p_ob, P1, P2, fallback_from=centre), [0, 0, 1], atol=1e-15)
        centre = np.array([0.5, 0.0, 0.0])  # ahead of the tip: -x
        np.testing.assert_allclose(repulsion_direction(p_ob, P1, P2, fallback_from=centre), [-1, 0, 0], atol=1e-15)
        # no usable fallback: a fixed unit axis perpendicular to L (e_y for a link along x)
        for fb in (None, P1 + 0.7 * (P2 - P1)):
            d = repulsion_direction(p_ob, P1, P2, fallback_from=fb)
            np.testing.assert_allclose(d, [0.0, 1.0, 0.0], atol=1e-15)


def test_direction_zero_length_link():
    """P1 == P2: the link is a point; the push points from P_ob to it, and never NaN."""
    p = np.array([0.2, -0.1, 0.3])
    d = repulsion_direction(np.array([1.2, -0.1, 0.3]), p, p)
    np.testing.assert_allclose(d, [-1.0, 0.0, 0.0], atol=1e-15)
    d = repulsion_direction(p, p, p, fallback_from=p + np.array([0.0, 0.0, 2.0]))
    np.testing.assert_allclose(d, [0.0, 0.0, -1.0], atol=1e-15)
    d = repulsion_direction(p, p, p)
    np.testing.assert_allclose(d, [1.0, 0.0, 0.0], atol=0.0)


def test_direction_tiny_link_whose_squared_length_underflows():
    p1 = np.zeros(3)
    p2 = np.array([1e-170, 0.0, 0.0])  # |L|^2 = 1e-340 underflows to 0
    d = repulsion_direction(np.array([1e-170 / 2, 1.0, 0.0]), p1, p2)
    np.testing.assert_allclose(d, [0.0, -1.0, 0.0], atol=1e-15)


# ---------------------------------------------------------------- 2. Er -> 0 at Cx = Kp


@pytest.mark.parametrize("kp", [1.05, 1.15, 2.0])
def test_er_to_zero_limit_on_the_dmin_surface(kp):
    """At Cx = Kp the exponent of eq (12) is 5 for every Er > 0, so the Er -> 0+ limit is Kf e^5/(1+e^5)."""
    kf = 10.0
    from_above = [repulsion_magnitude(kp, kp, er, kf) for er in (1e-2, 1e-3, 1e-5, 1e-6)]
    for f in from_above:
        assert f == pytest.approx(kf * LIMIT_AT_KP, rel=1e-14)
    for er in (0.0, 1e-12, 9.99e-7):
        f = repulsion_magnitude(kp, kp, er, kf)
        assert f == pytest.approx(kf * LIMIT_AT_KP, rel=1e-15)
        assert f == from_above[-1]  # continuous across er_epsilon
    assert kf * LIMIT_AT_KP == pytest.approx(9.933071490757153, rel=1e-15)
    # the rest of the step is unchanged: Kf inside, 0 outside
    assert repulsion_magnitude(kp - 1e-9, kp, 0.0, kf) == kf
    assert repulsion_magnitude(kp + 1e-9, kp, 0.0, kf) == 0.0


def test_module_docstring_states_the_corrected_limit():
    from vfplan_pin.forces import eq10_14_ellipsoid_field as m

    assert "Kf/2 on its surface" not in m.__doc__
    assert "e^5" in m.__doc__
    assert "e^5" in m.repulsion_magnitude.__doc__


# ---------------------------------------------------------------- 3. degenerate input


def test_application_point_zero_length_link_is_p1():
    p = np.array([0.1, 0.2, 0.3])
    a = application_point(np.array([5.0, 5.0, 5.0]), p, p.copy())
    np.testing.assert_array_equal(a, p)
    a = application_point(p, p, p)
    np.testing.assert_array_equal(a, p)


def test_application_point_tiny_link():
    p1 = np.zeros(3)
    p2 = np.array([0.0, 1e-170, 0.0])
    np.testing.assert_array_equal(application_point(np.array([0.0, 1.0, 0.0]), p1, p2), p2)
    np.testing.assert_array_equal(application_point(np.array([0.0, -1.0, 0.0]), p1, p2), p1)


def test_distance_ratio_zero_length_link():
    """L = 0: Cx = +inf off the point P1 (outside every field), 1.0 at it (the value on any segment)."""
    p = np.array([0.1, 0.2, 0.3])
    assert distance_ratio(np.array([0.1, 0.2, 0.31]), p, p) == math.inf
    assert distance_ratio(p, p, p) == 1.0
    pts = np.array([p, p + 1.0, p - 1e-3])
    np.testing.assert_array_equal(distance_ratio(pts, p, p), [1.0, math.inf, math.inf])
    z = np.zeros(3)
    assert distance_ratio(np.array([0.0, 1e-300, 0.0]), z, z) == math.inf
    # so the field is zero off the point and Kf at it, for every Kp > 1 and Er
    assert repulsion_magnitude(distance_ratio(p + 1.0, p, p), 1.15, 0.3, 100.0) == 0.0
    assert repulsion_magnitude(distance_ratio(p, p, p), 1.15, 0.3, 100.0) > 99.0


def test_distance_ratio_tiny_link_whose_squared_length_underflows():
    p1 = np.zeros(3)
    p2 = np.array([0.0, 0.0, 1e-170])
    assert distance_ratio(np.array([0.0, 0.0, 0.5e-170]), p1, p2) == pytest.approx(1.0, rel=1e-15)
    assert distance_ratio(np.array([0.0, 0.0, 3e-170]), p1, p2) == pytest.approx(5.0, rel=1e-15)


def test_distance_ratio_rejects_non_finite_points():
    with pytest.raises(ValueError, match="p_ob"):
        distance_ratio(np.array([np.nan, 0.0, 0.0]), P1, P2)
    with pytest.raises(ValueError, match="p2"):
        distance_ratio(AHEAD, P1, np.array([np.inf, 0.0, 0.0]))


def test_magnitude_non_finite_cx():
    assert repulsion_magnitude(math.inf, KP, ER, KF) == 0.0
    assert repulsion_magnitude(math.inf, KP, 0.0, KF) == 0.0
    assert repulsion_magnitude(-math.inf, KP, ER, KF) == KF
    assert repulsion_magnitude(-math.inf, KP, 0.0, KF) == KF
    for er in (0.0, ER):
        with pytest.raises(ValueError, match="cx"):
            repulsion_magnitude(math.nan, KP, er, KF)


@pytest.mark.parametrize("name", ["kp", "er", "kf", "er_epsilon"])
def test_magnitude_rejects_nan_parameters(name):
    args = dict(cx=1.2, kp=KP, er=ER, kf=KF, er_epsilon=1e-6)
    args[name] = math.nan
    with pytest.raises(ValueError, match=name):
        repulsion_magnitude(**args)


def test_magnitude_er_epsilon_zero_and_negative_er():
    """er_epsilon <= 0 with Er = 0 divided by zero; Er <= 0 always takes the Er -> 0 limit."""
    for eps in (0.0, -1.0):
        assert repulsion_magnitude(1.0, KP, 0.0, KF, er_epsilon=eps) == KF
        assert repulsion_magnitude(KP, KP, 0.0, KF, er_epsilon=eps) == pytest.approx(KF * LIMIT_AT_KP, rel=1e-15)
        assert repulsion_magnitude(1.2, KP, 0.0, KF, er_epsilon=eps) == 0.0
    assert repulsion_magnitude(1.0, KP, -0.5, KF) == KF
    assert repulsion_magnitude(1.2, KP, -0.5, KF) == 0.0


def test_magnitude_huge_er_uses_eq12_not_an_overflowed_exponent():
    # x = -10 ((Cx - Kp) / Er - 0.5) = -10 (1.5/1.7 - 0.5) = -3.8235; -10 (Cx - Kp - Er/2) overflows to -inf
    er, cx = 1.7e308, 1.5e308
    x = -10.0 * (1.5 / 1.7 - 0.5)
    assert repulsion_magnitude(cx, KP, er, KF) == pytest.approx(KF * math.exp(x) / (1 + math.exp(x)), rel=1e-12)


finite = st.floats(allow_nan=False, allow_infinity=False)


@HYP
@given(cx_a=finite, cx_b=finite, kp=finite, er=finite, kf=st.floats(min_value=0.0, max_value=1e300),
       er_epsilon=st.one_of(st.just(1e-6), finite))
def test_magnitude_total_on_finite_input(cx_a, cx_b, kp, er, kf, er_epsilon):
    """Any finite input: a float in [0, Kf], no exception, 0 outside D_max, non-increasing in Cx."""
    lo, hi = min(cx_a, cx_b), max(cx_a, cx_b)
    f_lo = repulsion_magnitude(lo, kp, er, kf, er_epsilon)
    f_hi = repulsion_magnitude(hi, kp, er, kf, er_epsilon)
    for f in (f_lo, f_hi):
        assert isinstance(f, float)
        assert not math.isnan(f)
        assert 0.0 <= f <= kf
    assert f_lo >= f_hi * (1.0 - 1e-15)
    step = er < er_epsilon or er <= 0.0  # the Er -> 0 limit: D_max shrinks to D_min
    for cx, f in ((lo, f_lo), (hi, f_hi)):
        if step:
            if cx > kp:
                assert f == 0.0
            elif cx == kp:
                assert f == pytest.approx(kf * LIMIT_AT_KP, rel=1e-15)
        elif cx >= kp + er:  # outside D_max
            assert f == 0.0
        if cx < kp and (step or cx <= kp - 100.0 * er):
            assert f == pytest.approx(kf, rel=1e-12)


@HYP
@given(p=st.lists(st.floats(min_value=-1e100, max_value=1e100), min_size=9, max_size=9),
       zero_length=st.booleans())
def test_geometry_total_on_finite_input(p, zero_length):
    p_ob, p1, p2 = np.array(p[:3]), np.array(p[3:6]), np.array(p[6:])
    if zero_length:
        p2 = p1.copy()
    cx = distance_ratio(p_ob, p1, p2)
    assert not math.isnan(cx) and cx >= 1.0 - 1e-12
    d = repulsion_direction(p_ob, p1, p2)
    assert np.all(np.isfinite(d)) and np.linalg.norm(d) == pytest.approx(1.0, abs=1e-12)
    a = application_point(p_ob, p1, p2)
    assert np.all(np.isfinite(a))
    f = repulsion_magnitude(cx, 1.15, 0.3, 100.0)
    assert 0.0 <= f <= 100.0


@HYP
@given(x=st.floats(min_value=-0.1, max_value=0.5), y=st.floats(min_value=-0.1, max_value=0.1),
       z=st.floats(min_value=-0.1, max_value=0.1))
def test_direction_is_the_clamped_foot_direction(x, y, z):
    p_ob = np.array([x, y, z])
    foot = clamped_foot(p_ob, P1, P2)
    n = np.linalg.norm(foot - p_ob)
    assume(n > 1e-6)
    np.testing.assert_allclose(repulsion_direction(p_ob, P1, P2), (foot - p_ob) / n, atol=1e-9)


# ---------------------------------------------------------------- 4. stability of the eq (15) step


def update_matrix(inertia: float, beta: float, k: float, dt: float) -> np.ndarray:
    """[q; qd]+ = A [q; qd] (tau = 0, q_rest = 0) of the backward-Euler step, from its two lines."""
    D = inertia + dt * beta + dt * dt * k
    # qd+ = (I qd - dt k q) / D,  q+ = q + dt qd+
    return np.array([[1.0 - dt * dt * k / D, dt * inertia / D],
                     [-dt * k / D, inertia / D]])


def closed_form_eigenvalues(inertia, beta, k, dt):
    """Roots of D lam^2 - (2 I + dt beta) lam + I = 0."""
    D = inertia + dt * beta + dt * dt * k
    disc = complex(beta * beta - 4.0 * inertia * k)
    r = dt * disc ** 0.5
    return np.array([(2 * inertia + dt * beta + r) / (2 * D), (2 * inertia + dt * beta - r) / (2 * D)])


CASES = [(inertia, beta, k, dt)
         for inertia in (1.0, 200.0)
         for beta in (0.0, 0.5, 10.0, 2000.0)
         for k in (0.0, 0.001, 0.5, 50.0)
         for dt in (1e-3, 0.1, 1.0, 100.0)]


@pytest.mark.parametrize("inertia, beta, k, dt", CASES)
def test_update_matrix_eigenvalues(inertia, beta, k, dt):
    A = update_matrix(inertia, beta, k, dt)
    lam = np.linalg.eigvals(A)
    expected = closed_form_eigenvalues(inertia, beta, k, dt)
    np.testing.assert_allclose(sorted(lam, key=lambda z: (z.real, z.imag)),
                               sorted(expected, key=lambda z: (z.real, z.imag)), atol=1e-7)
    D = inertia + dt * beta + dt * dt * k
    assert np.linalg.det(A) == pytest.approx(inertia / D, rel=1e-9)  # product of the eigenvalues
    rho = max(abs(lam))
    if k > 0:
        assert rho < 1.0
        # complex pair: |lam| = sqrt(I / D); real pair: both in (0, 1)
        if beta * beta < 4 * inertia * k:
            assert rho == pytest.approx(math.sqrt(inertia / D), rel=1e-9)
        else:
            assert np.all(np.abs(lam.imag) < 1e-12) and np.all(lam.real > 0)
    else:
        # a free joint: one eigenvalue exactly 1 (position marginally stable), the other I / (I + dt beta)
        assert np.any(np.abs(lam - 1.0) < 1e-12)
        other = lam[np.argmax(np.abs(lam - 1.0))] if beta > 0 else 1.0
        assert other == pytest.approx(inertia / (inertia + dt * beta), rel=1e-9)
        assert rho == pytest.approx(1.0, abs=1e-12)
        # the eigenvector of 1 is (q, qd) = (1, 0): a displaced free joint at rest stays where it is
        np.testing.assert_allclose(A @ [1.0, 0.0], [1.0, 0.0], atol=0.0)


def test_update_matrix_is_what_the_integrator_does(denso):
    """Build A column by column from SpringDamperDynamics.step (paper mode, decoupled joints)."""
    n = denso.model.nv
    inertia = np.array([200.0, 200.0, 200.0, 100.0, 100.0, 1.0])
    stiffness = np.array([0.5, 0.0, 50.0, 0.001, 0.0, 0.5])
    damping = np.array([0.0, 0.0, 10.0, 2000.0, 3.0, 1.0])
    for dt in (0.1, 1.0):
        params = DynamicsParams(mode="paper", dt=dt, inertia=tuple(inertia), stiffness=tuple(stiffness),
                                damping=tuple(damping))
        dyn = SpringDamperDynamics(denso.model, params, np.zeros(n), np.full(n, -1e9), np.full(n, 1e9))
        for j in range(n):
            cols = []
            for q0, v0 in ((1.0, 0.0), (0.0, 1.0)):
                q, v = np.zeros(n), np.zeros(n)
                q[j], v[j] = q0, v0
                q_new, v_new = dyn.step(q, v, np.zeros(n))
                cols.append([q_new[j], v_new[j]])
            A = np.array(cols).T
            np.testing.assert_allclose(A, update_matrix(inertia[j], damping[j], stiffness[j], dt),
                                       rtol=1e-12, atol=1e-15)
            rho = max(abs(np.linalg.eigvals(A)))
            if stiffness[j] > 0:
                assert rho < 1.0
            else:
                assert rho == pytest.approx(1.0, abs=1e-12)


def test_coupled_update_matrix_rigid_body_form():
    """With a full SPD inertia M (rigid_body mode, M frozen over the step) the same holds per mode:
    rho < 1 when every k_sp > 0, and an eigenvalue exactly 1 when some k_sp = 0."""
    rng = np.random.default_rng(40)
    n = 4
    for trial in range(30):
        G = rng.normal(size=(n, n))
        M = G @ G.T + 0.1 * np.eye(n)
        beta = rng.uniform(0.0, 20.0, n)
        k = rng.uniform(1e-3, 5.0, n)
        if trial % 2:
            k[rng.integers(n)] = 0.0
        dt = float(rng.choice([0.01, 0.1, 1.0, 10.0]))
        D = M + dt * np.diag(beta) + dt * dt * np.diag(k)
        Dinv = np.linalg.inv(D)
        # qd+ = D^-1 (M qd - dt K q),  q+ = q + dt qd+
        B_v = np.hstack([-dt * Dinv @ np.diag(k), Dinv @ M])
        B_q = np.hstack([np.eye(n), np.zeros((n, n))]) + dt * B_v
        A = np.vstack([B_q, B_v])
        rho = max(abs(np.linalg.eigvals(A)))
        if np.all(k > 0):
            assert rho < 1.0
        else:
            assert rho == pytest.approx(1.0, abs=1e-9)


def test_dynamics_docstring_states_the_marginal_case():
    doc = eq15_dynamics.__doc__
    assert "spectral radius below 1 for any dt, so any beta >= 0 is stable" not in doc
    assert "exactly 1" in doc
    assert "I / (I + dt beta)" in doc
