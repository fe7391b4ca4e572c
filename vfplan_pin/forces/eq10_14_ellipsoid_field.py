"""The 3D-F2 ellipsoid force field, eqs (10)-(14) and (24) of the paper.

A link is covered by the ellipsoid D_min with foci P1, P2 and major axis
``Kp |L|`` (L = P2 - P1).  For an obstacle point P_ob:

    Er = V_i / V_max                                         (10)
    Cx = (|R1| + |R2|) / |L|,  R_k = P_ob - P_k               (11)
    |F_rep| = Kf - Kf / (1 + exp(-10 (Cx - Kp - 0.5 Er) / Er)) (12)
    F_rep_unit = perpendicular from P_ob to the line P1P2     (13)
    F_rep = F_rep_unit |F_rep|                               (14)
    F'_rep = F_rep          if Cx < Kp + Er  (inside D_max)   (24)
           = F_rep - F_att  if Cx <= Kp      (inside D_min)

Readings of the paper we took (each is tested):

* **Er -> 0.**  Eq (12) divides by Er.  Below ``er_epsilon`` we use its limit,
  a step at Cx = Kp: Kf inside D_min, Kf/2 on its surface, 0 outside.  Above
  it eq (12) is evaluated in an overflow-free logistic form.
* **Outside D_max the force is exactly zero**; eq (24) defines F'_rep only for
  Cx < Kp + Er.  (Eq (12) itself is still 0.67 % of Kf there.)
* **The two cases of eq (24) overlap**; inside D_min the second wins.
* **Direction.**  Eq (13) is the unit vector from P_ob to its foot on the line
  P1P2.  Where P_ob lies on that line the direction is undefined; we then take
  the perpendicular from the obstacle's reference point (see
  :func:`repulsion_direction`), or failing that a fixed axis perpendicular to L.
* **Application point.**  The force acts at the foot of the perpendicular from
  P_ob onto the link segment P1P2 (clamped to the segment).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "speed_ratio",
    "distance_ratio",
    "repulsion_magnitude",
    "repulsion_direction",
    "application_point",
]


def speed_ratio(speed: float, vmax: float) -> float:
    """Eq (10): Er = V_i / V_max, clamped to [0, 1] (the paper states 0 <= Er <= 1)."""
    if not vmax > 0:
        raise ValueError(f"vmax: expected > 0, got {vmax!r}")
    er = float(speed) / float(vmax)
    if not er > 0.0:  # also catches NaN
        return 0.0
    return min(er, 1.0)


def distance_ratio(p_ob: np.ndarray, p1: np.ndarray, p2: np.ndarray) -> np.ndarray | float:
    """Eq (11): Cx = (|R1| + |R2|) / |L| for one point (3,) or many (N, 3)."""
    p_ob = np.asarray(p_ob, float)
    L = float(np.linalg.norm(np.asarray(p2, float) - np.asarray(p1, float)))
    r1 = np.linalg.norm(p_ob - p1, axis=-1)
    r2 = np.linalg.norm(p_ob - p2, axis=-1)
    cx = (r1 + r2) / L
    return float(cx) if np.ndim(cx) == 0 else cx


def repulsion_magnitude(cx: float, kp: float, er: float, kf: float, er_epsilon: float = 1e-6) -> float:
    """Eqs (12) and (24): |F_rep| [N] at distance ratio ``cx``.

    Zero outside D_max (``cx >= kp + er``); for ``er < er_epsilon`` the Er -> 0
    limit of eq (12) (a step at Cx = Kp).
    """
    if er < er_epsilon:
        if cx < kp:
            return kf
        return 0.5 * kf if cx == kp else 0.0
    if cx >= kp + er:
        return 0.0
    # eq (12): Kf - Kf / (1 + e^x) = Kf * e^x / (1 + e^x),  x = -10 (Cx - Kp - Er/2) / Er
    x = -10.0 * (cx - kp - 0.5 * er) / er
    if x >= 0.0:
        return kf / (1.0 + math.exp(-x))
    ex = math.exp(x)
    return kf * ex / (1.0 + ex)


def repulsion_direction(
    p_ob: np.ndarray,
    p1: np.ndarray,
    p2: np.ndarray,
    fallback_from: np.ndarray | None = None,
) -> np.ndarray:
    """Eq (13): unit vector from P_ob perpendicular onto the line P1P2.

    ``R1 - (R1 . L^) L^`` with ``R1 = P1 - P_ob`` (the vector from the point
    towards the link), normalised.  When P_ob is on the line, the same
    construction is applied to ``fallback_from`` (e.g. the obstacle's centre),
    and if that is degenerate too, to a fixed axis.
    """
    u = np.asarray(p2, float) - np.asarray(p1, float)
    u = u / math.sqrt(float(u @ u))
    candidates = [np.asarray(p_ob, float)]
    if fallback_from is not None:
        candidates.append(np.asarray(fallback_from, float))
    for c in candidates:
        r1 = np.asarray(p1, float) - c
        perp = r1 - float(r1 @ u) * u
        n = math.sqrt(float(perp @ perp))
        if n > 1e-9:
            return perp / n
    axis = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    perp = axis - float(axis @ u) * u
    return perp / math.sqrt(float(perp @ perp))


def application_point(p_ob: np.ndarray, p1: np.ndarray, p2: np.ndarray) -> np.ndarray:
    """Foot of the perpendicular from P_ob onto the segment P1P2 (clamped), [m]."""
    p1 = np.asarray(p1, float)
    d = np.asarray(p2, float) - p1
    t = float((np.asarray(p_ob, float) - p1) @ d) / float(d @ d)
    t = min(max(t, 0.0), 1.0)
    return p1 + t * d
