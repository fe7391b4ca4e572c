"""Attractive force, eqs (1)-(4) of the paper.

Expected values are computed here from the paper's own form of eq (2),

    |F_att| = Katt / (1 + exp(-Ks S) / Kzero),

not from the module's (algebraically equal) overflow-free rewrite.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vfplan_pin.config import AttractionParams
from vfplan_pin.forces.eq01_04_attraction import attraction_magnitude, attractive_force, target_distance

K_ATT, K_S, K_ZERO = 200.0, 1.0e4, 1.0e-3
PARAMS = AttractionParams(k_att=K_ATT, k_s=K_S, k_zero=K_ZERO)


def paper_eq2(s: float, k_att: float = K_ATT, k_s: float = K_S, k_zero: float = K_ZERO) -> float:
    """Eq (2) exactly as printed in the paper (only used where exp does not overflow)."""
    return k_att / (1.0 + math.exp(-k_s * s) / k_zero)


# ---------------------------------------------------------------- eq (2)


@pytest.mark.parametrize("s", [0.0, 0.0005, 0.00069, 0.001, 0.01, 1.0])
def test_eq2_matches_paper_form(s):
    assert attraction_magnitude(s, PARAMS) == pytest.approx(paper_eq2(s), rel=1e-12, abs=0.0)


def test_eq2_hand_values():
    # S = 0: Katt / (1 + 1/Kzero) = 200 / 1001
    assert attraction_magnitude(0.0, PARAMS) == pytest.approx(200.0 / 1001.0, rel=1e-12)
    # S = 0.5 mm: Ks S = 5, e^-5 = 0.006737947 -> 200 / (1 + 6.737947) = 25.8467
    assert attraction_magnitude(0.0005, PARAMS) == pytest.approx(25.8467, rel=1e-5)
    # S = 0.69 mm: e^-6.9 = 0.00100779 -> 200 / 2.00779 = 99.612
    assert attraction_magnitude(0.00069, PARAMS) == pytest.approx(99.612, rel=1e-4)
    # S = 1 mm: e^-10 = 4.53999e-5 -> 200 / 1.0454 = 191.315
    assert attraction_magnitude(0.001, PARAMS) == pytest.approx(191.315, rel=1e-5)
    # S = 1 cm: e^-100 / 1e-3 = 3.7e-41, i.e. Katt to double precision
    assert attraction_magnitude(0.01, PARAMS) == pytest.approx(200.0, rel=1e-14)
    assert attraction_magnitude(1.0, PARAMS) == pytest.approx(200.0, rel=1e-15)


def test_half_force_distance():
    s_half = math.log(1.0 / K_ZERO) / K_S  # 0.6908 mm
    assert s_half == pytest.approx(6.907755e-4, rel=1e-6)
    assert attraction_magnitude(s_half, PARAMS) == pytest.approx(K_ATT / 2.0, rel=1e-12)
    # just below / above the half-force distance the force is below / above Katt/2
    assert attraction_magnitude(0.9 * s_half, PARAMS) < K_ATT / 2.0 < attraction_magnitude(1.1 * s_half, PARAMS)


@pytest.mark.parametrize(
    "params",
    [PARAMS, AttractionParams(k_att=3.0, k_s=10.0, k_zero=0.05), AttractionParams(k_att=1e3, k_s=1e6, k_zero=1e-8)],
)
def test_half_force_distance_other_params(params):
    s_half = math.log(1.0 / params.k_zero) / params.k_s
    assert attraction_magnitude(s_half, params) == pytest.approx(params.k_att / 2.0, rel=1e-12)


def test_monotone_increasing_and_bounded():
    s = np.concatenate([np.linspace(0.0, 0.003, 3001), np.geomspace(1e-9, 1e6, 400)])
    s.sort()
    f = np.array([attraction_magnitude(float(x), PARAMS) for x in s])
    assert np.all(np.isfinite(f))
    assert np.all(np.diff(f) >= 0.0)
    # strictly increasing where it is not yet saturated at Katt in double precision
    unsat = f < K_ATT * (1 - 1e-12)
    assert np.all(np.diff(f[unsat]) > 0.0)
    assert np.all(f > 0.0)
    assert np.all(f <= K_ATT)
    # lower bound: the value at the target, Katt Kzero / (1 + Kzero)
    assert f.min() == pytest.approx(K_ATT * K_ZERO / (1 + K_ZERO), rel=1e-12)


@pytest.mark.parametrize("s", [0.0, 1e-300, 1e-3, 1e2, 1e4, 1e6, float(np.finfo(float).max)])
def test_no_overflow_or_nan(s):
    with np.errstate(all="raise"):
        f = attraction_magnitude(s, PARAMS)
    assert math.isfinite(f)
    assert 0.0 < f <= K_ATT


def test_accepts_numpy_scalar():
    assert attraction_magnitude(np.float64(0.001), PARAMS) == pytest.approx(paper_eq2(0.001), rel=1e-12)


# ---------------------------------------------------------------- eqs (1), (3), (4)


def test_target_distance_eq1():
    assert target_distance(np.array([1.0, 2.0, 2.0]), np.zeros(3)) == pytest.approx(3.0, rel=1e-15)
    assert target_distance([0.1, -0.2, 0.3], [0.4, 0.2, 0.3]) == pytest.approx(0.5, rel=1e-14)
    rng = np.random.default_rng(1)
    for _ in range(20):
        a, b = rng.normal(size=3), rng.normal(size=3)
        assert target_distance(a, b) == pytest.approx(math.dist(a, b), rel=1e-14)
        assert target_distance(a, a) == 0.0


def test_attractive_force_direction_and_norm():
    rng = np.random.default_rng(2)
    for scale in (1e-4, 5e-4, 1e-3, 0.05, 1.0, 30.0):
        for _ in range(10):
            pe = rng.uniform(-1, 1, 3)
            d = rng.normal(size=3)
            d *= scale / np.linalg.norm(d)
            pt = pe + d
            f = attractive_force(pt, pe, PARAMS)
            s = math.sqrt(sum(float(x) ** 2 for x in (pt - pe)))
            unit = (pt - pe) / s
            assert f.shape == (3,)
            # eq (4): norm is eq (2) at S = |Pt - Pe|
            assert np.linalg.norm(f) == pytest.approx(paper_eq2(s), rel=1e-9)
            # eq (3): direction is the unit vector from Pe to Pt
            np.testing.assert_allclose(f / np.linalg.norm(f), unit, rtol=0, atol=1e-9)
            assert float(f @ unit) > 0.0


def test_attractive_force_hand_example():
    # Pe at origin, Pt 1 mm along +y: F = (0, 191.315, 0)
    f = attractive_force(np.array([0.0, 0.001, 0.0]), np.zeros(3), PARAMS)
    np.testing.assert_allclose(f, [0.0, paper_eq2(0.001), 0.0], rtol=1e-12, atol=1e-12)
    assert f[1] == pytest.approx(191.315, rel=1e-5)
    # Pt at (3, 4, 0) m from Pe: saturated Katt along (0.6, 0.8, 0)
    f = attractive_force(np.array([4.0, 5.0, 1.0]), np.array([1.0, 1.0, 1.0]), PARAMS)
    np.testing.assert_allclose(f, [120.0, 160.0, 0.0], rtol=1e-12)


def test_attractive_force_zero_at_target():
    p = np.array([0.3, -0.1, 0.7])
    f = attractive_force(p, p.copy(), PARAMS)
    assert f.shape == (3,)
    assert np.all(f == 0.0)
    assert np.all(np.isfinite(f))


def test_attractive_force_near_target_is_finite_and_small():
    pe = np.array([0.3, -0.1, 0.7])
    pt = pe + np.array([1e-9, 0.0, 0.0])
    f = attractive_force(pt, pe, PARAMS)
    assert np.all(np.isfinite(f))
    # |F| ~ Katt Kzero / (1 + Kzero) ~ 0.2 N there, pointing along +x
    assert np.linalg.norm(f) == pytest.approx(paper_eq2(1e-9), rel=1e-6)
    assert f[0] > 0 and abs(f[1]) == 0.0 and abs(f[2]) == 0.0


# ---------------------------------------------------------------- units note


def test_units_ks_per_metre_would_stall():
    """With Ks = 10 read as per metre, the pull 0.2 m from the target is tiny.

    Hand value: 200 / (1 + e^-2 / 1e-3) = 200 / (1 + 135.335) = 1.4670 N (< 1 % of Katt),
    and half force would only be reached at ln(1000)/10 = 0.69 m.  With the
    per-millimetre reading (Ks = 1e4 / m) the same distance gives Katt.
    """
    per_metre = AttractionParams(k_att=K_ATT, k_s=10.0, k_zero=K_ZERO)
    f = attraction_magnitude(0.2, per_metre)
    assert f == pytest.approx(200.0 / (1.0 + math.exp(-2.0) / 1e-3), rel=1e-12)
    assert f == pytest.approx(1.4670, rel=1e-4)
    assert f < 0.01 * K_ATT
    assert math.log(1 / K_ZERO) / 10.0 == pytest.approx(0.6908, rel=1e-4)
    assert attraction_magnitude(0.2, PARAMS) == pytest.approx(K_ATT, rel=1e-12)
