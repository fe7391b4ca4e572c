"""The 3D-F2 ellipsoid field, eqs (10)-(14) and (24) of the paper.

Expected magnitudes come from the paper's printed form of eq (12),

    |F_rep| = Kf - Kf / (1 + exp(-10 (Cx - Kp - 0.5 Er) / Er)),

evaluated here directly (only where exp cannot overflow), with Kf = 10 and
Kp = 1.05 as in the paper's Fig. 3.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from vfplan_pin.forces.eq10_14_ellipsoid_field import (
    application_point,
    distance_ratio,
    repulsion_direction,
    repulsion_magnitude,
    speed_ratio,
)

KF, KP = 10.0, 1.05
HYP = settings(derandomize=True, max_examples=300, database=None, deadline=None)


def paper_eq12(cx: float, kp: float, er: float, kf: float) -> float:
    return kf - kf / (1.0 + math.exp(-10.0 * (cx - kp - 0.5 * er) / er))


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def unit_perpendicular(u: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    w = rng.normal(size=3)
    w -= (w @ u) / (u @ u) * u
    return w / np.linalg.norm(w)


# ---------------------------------------------------------------- eq (10)


def test_speed_ratio_values():
    assert speed_ratio(0.5, 2.0) == pytest.approx(0.25, rel=1e-15)
    assert speed_ratio(0.0, 1.0) == 0.0
    assert speed_ratio(1.0, 1.0) == 1.0
    assert speed_ratio(0.3, 0.6) == pytest.approx(0.5, rel=1e-15)
    # clamped to [0, 1]
    assert speed_ratio(3.0, 1.0) == 1.0
    assert speed_ratio(float("inf"), 1.0) == 1.0
    assert speed_ratio(-0.2, 1.0) == 0.0
    assert speed_ratio(float("-inf"), 1.0) == 0.0
    # NaN speed -> 0
    assert speed_ratio(float("nan"), 1.0) == 0.0
    assert isinstance(speed_ratio(np.float64(0.5), 1.0), float)


@pytest.mark.parametrize("vmax", [0.0, -1.0, -1e-12, float("nan")])
def test_speed_ratio_rejects_bad_vmax(vmax):
    with pytest.raises(ValueError):
        speed_ratio(0.5, vmax)


@HYP
@given(speed=st.floats(min_value=-1e6, max_value=1e6), vmax=st.floats(min_value=1e-6, max_value=1e6))
def test_speed_ratio_in_unit_interval(speed, vmax):
    er = speed_ratio(speed, vmax)
    assert 0.0 <= er <= 1.0
    expected = min(max(speed / vmax, 0.0), 1.0)
    assert er == pytest.approx(expected, rel=1e-15, abs=0.0)


# ---------------------------------------------------------------- eq (11)


def test_distance_ratio_hand_values():
    p1, p2 = np.zeros(3), np.array([2.0, 0.0, 0.0])
    # above the midpoint: R1 = R2 = sqrt(2), L = 2
    assert distance_ratio(np.array([1.0, 1.0, 0.0]), p1, p2) == pytest.approx(math.sqrt(2.0), rel=1e-15)
    # on the axis beyond P2: R1 = 3, R2 = 1
    assert distance_ratio(np.array([3.0, 0.0, 0.0]), p1, p2) == pytest.approx(2.0, rel=1e-15)
    # (0, 0, 2): R1 = 2, R2 = sqrt(8)
    assert distance_ratio(np.array([0.0, 0.0, 2.0]), p1, p2) == pytest.approx((2 + math.sqrt(8)) / 2, rel=1e-15)
    assert isinstance(distance_ratio(np.array([1.0, 1.0, 0.0]), p1, p2), float)


def test_distance_ratio_on_segment_is_one():
    rng = np.random.default_rng(3)
    for _ in range(20):
        p1, p2 = rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 3)
        for t in np.linspace(0.0, 1.0, 11):
            assert distance_ratio(p1 + t * (p2 - p1), p1, p2) == pytest.approx(1.0, abs=1e-12)


def test_distance_ratio_array_matches_single_points():
    rng = np.random.default_rng(4)
    p1, p2 = rng.normal(size=3), rng.normal(size=3)
    pts = rng.normal(size=(50, 3)) * 3.0
    cx = distance_ratio(pts, p1, p2)
    assert isinstance(cx, np.ndarray) and cx.shape == (50,)
    L = np.linalg.norm(p2 - p1)
    expected = [(math.dist(p, p1) + math.dist(p, p2)) / L for p in pts]
    np.testing.assert_allclose(cx, expected, rtol=1e-13)
    for i in range(50):
        assert distance_ratio(pts[i], p1, p2) == pytest.approx(cx[i], rel=1e-15)
    assert np.all(cx >= 1.0 - 1e-12)  # triangle inequality


@pytest.mark.parametrize("kp", [1.05, 1.15, 1.5, 3.0])
def test_distance_ratio_on_dmin_surface_equals_kp(kp):
    """A point on the ellipsoid with foci P1, P2 and major axis Kp L has Cx = Kp."""
    rng = np.random.default_rng(int(kp * 100))
    for _ in range(30):
        R = random_rotation(rng)
        centre = rng.uniform(-1, 1, 3)
        L = rng.uniform(0.05, 2.0)
        c = L / 2.0
        a = kp * L / 2.0
        b = math.sqrt(a * a - c * c)
        theta, phi = rng.uniform(0, math.pi), rng.uniform(0, 2 * math.pi)
        local = np.array([a * math.cos(theta), b * math.sin(theta) * math.cos(phi),
                          b * math.sin(theta) * math.sin(phi)])
        p_ob = centre + R @ local
        p1 = centre - c * R[:, 0]
        p2 = centre + c * R[:, 0]
        assert distance_ratio(p_ob, p1, p2) == pytest.approx(kp, abs=1e-12)
        # the ends of the major axis and the minor-axis circle too
        for loc in ([a, 0, 0], [-a, 0, 0], [0, b, 0], [0, 0, -b]):
            assert distance_ratio(centre + R @ np.array(loc), p1, p2) == pytest.approx(kp, abs=1e-12)
        # a bit inside / outside
        assert distance_ratio(centre + R @ (0.99 * local), p1, p2) < kp
        assert distance_ratio(centre + R @ (1.01 * local), p1, p2) > kp


# ---------------------------------------------------------------- eq (12), (24)


@pytest.mark.parametrize(
    "cx, er",
    [
        (1.0, 0.5),
        (1.05, 0.5),
        (1.2, 0.5),
        (1.3, 0.5),
        (1.5, 0.5),
        (1.54, 0.5),
        (1.06, 0.1),
        (1.1, 0.1),
        (1.14, 0.1),
        (1.5, 1.0),
        (2.0, 1.0),
        (1.0, 0.05),
        (1.09, 0.05),
    ],
)
def test_eq12_matches_paper_form_inside_dmax(cx, er):
    assert cx < KP + er  # inside D_max
    assert repulsion_magnitude(cx, KP, er, KF) == pytest.approx(paper_eq12(cx, KP, er, KF), rel=1e-12, abs=1e-13)


def test_eq12_hand_values():
    # Cx = Kp + Er/2: exponent 0 -> Kf / 2
    for er in (0.01, 0.1, 0.5, 1.0):
        assert repulsion_magnitude(KP + 0.5 * er, KP, er, KF) == pytest.approx(5.0, rel=1e-12)
    # Cx = Kp: exponent 5 -> Kf e^5 / (1 + e^5) = 0.993307 Kf
    for er in (0.01, 0.1, 0.5, 1.0):
        assert repulsion_magnitude(KP, KP, er, KF) == pytest.approx(9.93307, rel=1e-6)
    # Er = 0.5, Cx = 1 (on the link): exponent 6 -> 10 e^6 / (1 + e^6) = 9.975274
    assert repulsion_magnitude(1.0, KP, 0.5, KF) == pytest.approx(9.975274, rel=1e-6)
    # Er = 0.5, Cx = 1.5: exponent -10 (0.2)/0.5 = -4 -> 10 e^-4 / (1 + e^-4) = 0.179862
    assert repulsion_magnitude(1.5, KP, 0.5, KF) == pytest.approx(0.179862, rel=1e-5)


def test_eq24_zero_outside_dmax():
    for er in (0.01, 0.1, 0.5, 1.0):
        edge = KP + er
        assert repulsion_magnitude(edge, KP, er, KF) == 0.0
        assert repulsion_magnitude(edge + 1e-9, KP, er, KF) == 0.0
        assert repulsion_magnitude(edge + 10.0, KP, er, KF) == 0.0
        # just inside D_max eq (12) is still Kf e^-5 / (1 + e^-5) = 0.669 % of Kf
        inside = repulsion_magnitude(edge - 1e-9, KP, er, KF)
        assert inside == pytest.approx(KF * math.exp(-5) / (1 + math.exp(-5)), rel=1e-6)
        assert inside == pytest.approx(0.0669285, rel=1e-5)


def test_step_below_er_epsilon():
    for er in (0.0, 1e-9, 9.99e-7):
        assert repulsion_magnitude(KP - 1e-3, KP, er, KF) == KF
        assert repulsion_magnitude(0.0, KP, er, KF) == KF
        # on the D_min surface: the Er -> 0+ limit of eq (12), Kf e^5 / (1 + e^5) (was Kf / 2)
        assert repulsion_magnitude(KP, KP, er, KF) == pytest.approx(KF * math.exp(5) / (1 + math.exp(5)), rel=1e-15)
        assert repulsion_magnitude(KP + 1e-12, KP, er, KF) == 0.0
        assert repulsion_magnitude(KP + 5.0, KP, er, KF) == 0.0
    # a custom epsilon
    assert repulsion_magnitude(1.0, KP, 0.01, KF, er_epsilon=0.1) == KF
    assert repulsion_magnitude(1.07, KP, 0.01, KF, er_epsilon=0.1) == 0.0
    # at er == er_epsilon eq (12) is used, and is already at the limit
    assert repulsion_magnitude(KP - 1e-3, KP, 1e-6, KF) == pytest.approx(KF, rel=1e-15)
    assert repulsion_magnitude(KP + 1e-3, KP, 1e-6, KF) == 0.0


def test_er_to_zero_limit_inside_dmin():
    # Cx = Kp - 0.001 with Er = 1e-3: the exponent is -10 (-0.001 - 0.0005) / 0.001 = 15,
    # so F = Kf / (1 + e^-15) = (1 - 3.06e-7) Kf.
    for kp in (1.05, 1.15, 2.0):
        cx = kp - 0.001
        f = repulsion_magnitude(cx, kp, 1e-3, KF)
        assert f == pytest.approx(KF / (1 + math.exp(-15.0)), rel=1e-9)
        assert f > 0.99 * KF
        assert f > 0.9999996 * KF
        # monotone approach to Kf as Er decreases
        ers = [1.0, 0.3, 0.1, 0.03, 0.01, 3e-3, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 0.0]
        fs = [repulsion_magnitude(cx, kp, er, KF) for er in ers]
        assert all(b >= a for a, b in zip(fs, fs[1:]))
        assert fs[-1] == KF
        assert abs(fs[-3] - KF) < 1e-12 * KF


def test_er_to_zero_limit_outside_dmin():
    cx = KP + 0.01
    ers = [1.0, 0.5, 0.1, 0.05, 0.03, 0.02, 0.015, 0.0101, 0.01, 1e-3, 1e-6, 0.0]
    fs = [repulsion_magnitude(cx, KP, er, KF) for er in ers]
    assert all(b <= a for a, b in zip(fs, fs[1:]))
    # Er = 0.02: exponent 0 -> Kf/2; Er = 0.05: exponent -10 (0.01 - 0.025)/0.05 = 3 -> Kf e^3/(1+e^3)
    assert fs[ers.index(0.02)] == pytest.approx(KF / 2, rel=1e-12)
    assert fs[ers.index(0.05)] == pytest.approx(KF * math.exp(3) / (1 + math.exp(3)), rel=1e-12)
    # once Er <= Cx - Kp the point is outside D_max: exactly 0
    assert fs[ers.index(1e-3)] == 0.0
    assert fs[-1] == 0.0


FIELD_ARGS = dict(
    cx=st.floats(min_value=0.0, max_value=100.0, allow_nan=False),
    kp=st.floats(min_value=1.0, max_value=3.0, exclude_min=True),
    er=st.floats(min_value=0.0, max_value=1.0),
    kf=st.floats(min_value=0.0, max_value=1e4, exclude_min=True),
)


@HYP
@given(**FIELD_ARGS)
def test_magnitude_finite_and_bounded(cx, kp, er, kf):
    f = repulsion_magnitude(cx, kp, er, kf)
    assert isinstance(f, float)
    assert math.isfinite(f)
    assert 0.0 <= f <= kf


@HYP
@given(**FIELD_ARGS)
def test_magnitude_zero_outside_dmax(cx, kp, er, kf):
    assume(cx >= kp + er)
    assume(not (er < 1e-6 and cx == kp))  # the documented Kf e^5/(1+e^5) of the Er -> 0 step at Cx = Kp
    assert repulsion_magnitude(cx, kp, er, kf) == 0.0


@HYP
@given(
    w=st.floats(min_value=-5.0, max_value=1.0, exclude_max=True),
    kp=FIELD_ARGS["kp"],
    er=st.floats(min_value=1e-6, max_value=1.0),
    kf=FIELD_ARGS["kf"],
)
def test_magnitude_matches_paper_form_inside_dmax(w, kp, er, kf):
    # Cx = Kp + w Er with w < 1 is inside D_max; w in [-5, 1) spans the whole sigmoid
    cx = max(kp + w * er, 0.0)
    assume(cx < kp + er)
    z = -10.0 * (cx - kp - 0.5 * er) / er
    assume(abs(z) < 600.0)  # the printed form overflows beyond that
    expected = kf - kf / (1.0 + math.exp(z))
    assert repulsion_magnitude(cx, kp, er, kf) == pytest.approx(expected, rel=1e-9, abs=1e-12 * kf)


@HYP
@given(
    cx_a=st.floats(min_value=0.0, max_value=100.0),
    cx_b=st.floats(min_value=0.0, max_value=100.0),
    kp=FIELD_ARGS["kp"],
    er=FIELD_ARGS["er"],
    kf=FIELD_ARGS["kf"],
)
def test_magnitude_non_increasing_in_cx(cx_a, cx_b, kp, er, kf):
    lo, hi = min(cx_a, cx_b), max(cx_a, cx_b)
    # a few ulps of slack for the rounding of the logistic
    assert repulsion_magnitude(lo, kp, er, kf) >= repulsion_magnitude(hi, kp, er, kf) - 1e-13 * kf


@pytest.mark.parametrize("er", [0.0, 1e-7, 1e-6, 1e-3, 0.05, 0.5, 1.0])
def test_magnitude_non_increasing_dense_grid(er):
    # a grid that straddles Kp, Kp + Er/2 (the branch switch) and Kp + Er (the D_max cut)
    cx = np.unique(np.concatenate([
        np.linspace(0.0, 3.0, 3001),
        KP + 0.5 * er + np.linspace(-1e-6, 1e-6, 201),
        KP + er + np.linspace(-1e-6, 1e-6, 201),
        [KP],
    ]))
    f = np.array([repulsion_magnitude(float(c), KP, er, KF) for c in cx])
    assert np.all(np.isfinite(f))
    assert np.all(np.diff(f) <= 1e-13 * KF)
    assert f[0] == pytest.approx(KF, rel=1e-2)  # Cx = 0 is deep inside D_min
    assert f[-1] == 0.0


# ---------------------------------------------------------------- eq (13)


def _foot_on_segment(p_ob, p1, p2):
    L = np.linalg.norm(p2 - p1)
    u = (p2 - p1) / L
    return p1 + min(max(float((p_ob - p1) @ u), 0.0), L) * u


def test_direction_hand_example():
    p1, p2 = np.zeros(3), np.array([0.0, 0.0, 1.0])
    # obstacle at (2, 0, 0.5): the force on the link points from it to the z axis, i.e. -x
    d = repulsion_direction(np.array([2.0, 0.0, 0.5]), p1, p2)
    np.testing.assert_allclose(d, [-1.0, 0.0, 0.0], atol=1e-15)
    # beyond the end of the segment: from P_ob to the nearest end, P2 (the foot is clamped to the segment;
    # it was perpendicular to the LINE, (0, 1, 0), before)
    d = repulsion_direction(np.array([0.0, -3.0, 7.0]), p1, p2)
    np.testing.assert_allclose(d, np.array([0.0, 3.0, -6.0]) / math.sqrt(45.0), atol=1e-15)


def test_direction_properties_random():
    rng = np.random.default_rng(5)
    for _ in range(300):
        p1, p2 = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
        if np.linalg.norm(p2 - p1) < 1e-3:
            continue
        p_ob = rng.uniform(-2, 2, 3)
        d = repulsion_direction(p_ob, p1, p2)
        L = p2 - p1
        foot = _foot_on_segment(p_ob, p1, p2)
        t = float((p_ob - p1) @ L) / float(L @ L)
        assert d.shape == (3,)
        assert np.all(np.isfinite(d))
        assert np.linalg.norm(d) == pytest.approx(1.0, abs=1e-12)
        if 0.0 <= t <= 1.0:  # abeam the segment: perpendicular to L (eq 13); beyond its ends it points to an end
            assert abs(float(d @ L)) / np.linalg.norm(L) < 1e-12
        assert float(d @ (foot - p_ob)) > 0.0
        np.testing.assert_allclose(d, (foot - p_ob) / np.linalg.norm(foot - p_ob), atol=1e-9)


#: link segments (p1, p2) along each axis and one oblique, for the direction tests on the axis
_AXIS_SEGMENTS = [
    ([0.0, 0.0, 0.0], [1.0, 0.0, 0.0]),  # along x
    ([0.0, 0.0, 0.0], [0.0, 0.0, 2.0]),  # along z
    ([0.1, -0.2, 0.3], [0.5, 0.4, -0.3]),  # oblique
    ([0.0, 1.0, 0.0], [0.0, -1.0, 0.0]),  # along -y
]


@pytest.mark.parametrize("p1, p2", _AXIS_SEGMENTS)
@pytest.mark.parametrize("t", [-0.5, 2.0])
def test_direction_on_the_line_beyond_the_segment(p1, p2, t):
    """On the axis beyond an end: along the axis, towards the link (no fallback needed any more)."""
    p1, p2 = np.array(p1), np.array(p2)
    L = p2 - p1
    u = L / np.linalg.norm(L)
    centre = p1 + 0.4 * L + 0.25 * unit_perpendicular(L, np.random.default_rng(6))
    d = repulsion_direction(p1 + t * L, p1, p2, fallback_from=centre)  # the centre is not used
    np.testing.assert_allclose(d, u if t < 0 else -u, atol=1e-12)


@pytest.mark.parametrize("p1, p2", _AXIS_SEGMENTS)
@pytest.mark.parametrize("t", [0.0, 0.3, 1.0])
def test_direction_fallback_on_the_segment(p1, p2, t):
    # (was test_direction_fallback_on_the_line, with t = -0.5 and 2.0 too: those are now regular points)
    p1, p2 = np.array(p1), np.array(p2)
    L = p2 - p1
    p_ob = p1 + t * L
    d1 = repulsion_direction(p_ob, p1, p2)
    d2 = repulsion_direction(p_ob.copy(), p1.copy(), p2.copy())
    assert np.all(np.isfinite(d1))
    assert np.linalg.norm(d1) == pytest.approx(1.0, abs=1e-12)
    assert abs(float(d1 @ L)) / np.linalg.norm(L) < 1e-12
    np.testing.assert_array_equal(d1, d2)  # deterministic

    # with a reference point off the line, the perpendicular from that point is used
    rng = np.random.default_rng(6)
    n = unit_perpendicular(L, rng)
    centre = p1 + 0.4 * L + 0.25 * n
    d = repulsion_direction(p_ob, p1, p2, fallback_from=centre)
    np.testing.assert_allclose(d, -n, atol=1e-12)
    # a reference point that is also on the line still gives a unit perpendicular
    d = repulsion_direction(p_ob, p1, p2, fallback_from=p1 + 0.7 * L)
    assert np.linalg.norm(d) == pytest.approx(1.0, abs=1e-12)
    assert abs(float(d @ L)) / np.linalg.norm(L) < 1e-12


def test_direction_ignores_fallback_when_not_degenerate():
    p1, p2 = np.zeros(3), np.array([1.0, 0.0, 0.0])
    d = repulsion_direction(np.array([0.5, 0.0, -1.0]), p1, p2, fallback_from=np.array([0.5, 3.0, 0.0]))
    np.testing.assert_allclose(d, [0.0, 0.0, 1.0], atol=1e-15)


# ---------------------------------------------------------------- application point


def test_application_point_clamped_foot():
    rng = np.random.default_rng(7)
    for _ in range(100):
        p1, p2 = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
        L = p2 - p1
        if np.linalg.norm(L) < 1e-3:
            continue
        t = rng.uniform(-1.0, 2.0)
        h = rng.uniform(0.0, 1.0)
        p_ob = p1 + t * L + h * unit_perpendicular(L, rng)
        expected = p1 + min(max(t, 0.0), 1.0) * L
        a = application_point(p_ob, p1, p2)
        assert a.shape == (3,)
        np.testing.assert_allclose(a, expected, atol=1e-12)


def test_application_point_hand_values():
    p1, p2 = np.array([0.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(application_point([1.0, 2.0, 0.25], p1, p2), [0.0, 0.0, 0.25])
    np.testing.assert_allclose(application_point([1.0, 2.0, -3.0], p1, p2), p1)
    np.testing.assert_allclose(application_point([1.0, 2.0, 3.0], p1, p2), p2)
    np.testing.assert_allclose(application_point(p2, p1, p2), p2)
