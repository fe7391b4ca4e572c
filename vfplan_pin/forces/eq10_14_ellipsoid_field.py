"""The 3D-F2 ellipsoid force field, eqs (10)-(14) and (24) of the paper.

A link is covered by the ellipsoid D_min with foci P1, P2 and major axis
``Kp |L|`` (L = P2 - P1).  For an obstacle point P_ob::

    Er = V_i / V_max                                         (10)
    Cx = (|R1| + |R2|) / |L|,  R_k = P_ob - P_k               (11)
    |F_rep| = Kf - Kf / (1 + exp(-10 (Cx - Kp - 0.5 Er) / Er)) (12)
    F_rep_unit = from P_ob perpendicularly to the link        (13)
    F_rep = F_rep_unit |F_rep|                               (14)
    F'_rep = F_rep          if Cx < Kp + Er  (inside D_max)   (24)
           = F_rep - F_att  if Cx <= Kp      (inside D_min)

Readings of the paper we took (each is tested, in ``tests/test_ellipsoid_field.py``
and ``tests/test_field_corrections.py``):

* **Er -> 0.**  Eq (12) divides by Er.  For ``Er < er_epsilon`` (and for any
  Er <= 0) we use its one-sided limit Er -> 0+, a step at Cx = Kp: Kf inside
  D_min (Cx < Kp), **Kf e^5 / (1 + e^5) = 0.99331 Kf on its surface**
  (Cx = Kp: the exponent of eq (12) there is exactly 5 for every Er > 0), and 0
  outside.  For ``Er >= er_epsilon`` eq (12) is evaluated in an overflow-free
  logistic form; the two agree at Cx = Kp to the last bit.
* **Outside D_max the force is exactly zero**; eq (24) defines F'_rep only for
  Cx < Kp + Er.  (Eq (12) itself is still 0.67 % of Kf there.)  The one
  exception is the limit value above at Er = 0, Cx = Kp, where D_max = D_min.
* **The two cases of eq (24) overlap**; inside D_min the second wins.
* **Direction, eq (13).**  The paper's text: "the unit vector that points from
  P_ob to the link perpendicularly".  Its formula is the perpendicular from
  P_ob onto the infinite LINE P1P2.  We take the unit vector from P_ob to the
  nearest point of the link SEGMENT (the perpendicular's foot clamped to
  [P1, P2]).  Abeam the segment (foot between P1 and P2) this is eq (13)
  exactly; beyond an end it points from P_ob to that end.  Why: for an
  obstacle straight ahead of a link's end, inside D_max, the line's
  perpendicular has zero length (the direction is numerical noise) and 1 mm
  to either side of the axis it points sideways in opposite directions; the
  segment's is continuous in P_ob and pushes the link away from the obstacle.
  Where P_ob lies on the segment itself the direction is undefined; we then
  apply the same construction to the obstacle's reference point (see
  :func:`repulsion_direction`), or failing that use a fixed axis perpendicular
  to L.
* **Application point.**  The force acts at the same clamped foot, the point
  of the segment P1P2 nearest to P_ob.
* **Degenerate links** (P1 == P2, L = 0): the "ellipsoid" is the point P1.
  Cx = +inf for P_ob != P1 (no force) and Cx = 1 at P_ob = P1 (the value on
  any segment); the direction points from P_ob to P1; the application point
  is P1.

No function here returns NaN or raises ZeroDivisionError on finite input
(coordinates below ~1e307 m in magnitude, so that differences do not
overflow); NaN input, and a point that is not 3 numbers, raises
:class:`~vfplan_pin.errors.ConfigError` (a ``ValueError``).
"""

from __future__ import annotations

import math

import numpy as np

from vfplan_pin.errors import ConfigError
from vfplan_pin.forces.arguments import real_array

__all__ = [
    "speed_ratio",
    "distance_ratio",
    "repulsion_magnitude",
    "repulsion_direction",
    "application_point",
]

#: P_ob closer than this to the link segment [m]: eq (13) has no direction, use the fallbacks.
ON_LINK_TOLERANCE = 1e-9

#: e^-5: the Er -> 0+ limit of eq (12) at Cx = Kp is Kf e^5 / (1 + e^5) = Kf / (1 + e^-5) (= 0.99331 Kf).
_EXP_M5 = math.exp(-5.0)


def speed_ratio(speed: float, vmax: float) -> float:
    """Eq (10): Er = V_i / V_max, clamped to [0, 1] (the paper states 0 <= Er <= 1).

    A NaN or negative speed gives 0.  Raises :class:`ConfigError` unless vmax > 0.
    """
    if not vmax > 0:
        raise ConfigError("speed_ratio.vmax", "a value > 0", vmax)
    er = float(speed) / float(vmax)
    if not er > 0.0:  # also catches NaN (inf / inf)
        return 0.0
    return min(er, 1.0)


def _point(p: np.ndarray, name: str, func: str, many: bool = False) -> np.ndarray:
    """3 finite coordinates [m] (``many``: also an (N, 3) array of points)."""
    if many and np.ndim(p) == 2:
        return real_array(p, f"{func}.{name}", (None, 3), "finite coordinates [m]: 3 numbers or an (N, 3) array")
    return real_array(p, f"{func}.{name}", (3,), "finite coordinates [m]: 3 numbers" +
                      (" or an (N, 3) array" if many else ""))


def _axis(p1: np.ndarray, p2: np.ndarray, func: str) -> tuple[float, np.ndarray | None]:
    """|L| (overflow/underflow safe) and the unit axis L^ (``None`` when P1 == P2)."""
    d = p2 - p1
    length = math.hypot(*d.tolist())
    if not math.isfinite(length):
        raise ConfigError(f"{func}.p2", "a point whose distance to p1 is finite", (p2 - p1).tolist())
    return length, (d / length if length > 0.0 else None)


def _row_norm(d: np.ndarray) -> np.ndarray:
    """|d| over the last axis without overflow or underflow of the squares."""
    return np.hypot(np.hypot(d[..., 0], d[..., 1]), d[..., 2])


def _clamped_foot(c: np.ndarray, p1: np.ndarray, p2: np.ndarray, length: float, u: np.ndarray | None) -> np.ndarray:
    """The point of the segment P1P2 nearest to ``c``: the perpendicular's foot clamped to [P1, P2]."""
    if u is None:
        return p1
    s = float((c - p1) @ u)  # [m] along L^ from P1
    if s <= 0.0:
        return p1
    if s >= length:
        return p2
    return p1 + s * u


def distance_ratio(p_ob: np.ndarray, p1: np.ndarray, p2: np.ndarray) -> np.ndarray | float:
    """Eq (11): Cx = (|R1| + |R2|) / |L| for one point (3,) or many (N, 3).

    Cx >= 1 always (triangle inequality), = 1 on the segment.  For a zero-length
    link (P1 == P2) the limit of eq (11): ``inf`` for P_ob != P1 (outside every
    field) and 1.0 for P_ob == P1.  Raises :class:`ConfigError` for non-finite
    coordinates.
    """
    p_ob = _point(p_ob, "p_ob", "distance_ratio", many=True)
    p1 = _point(p1, "p1", "distance_ratio")
    p2 = _point(p2, "p2", "distance_ratio")
    length, _ = _axis(p1, p2, "distance_ratio")
    with np.errstate(over="ignore"):
        r = _row_norm(p_ob - p1) + _row_norm(p_ob - p2)
        cx = r / length if length > 0.0 else np.where(r > 0.0, math.inf, 1.0)
    return float(cx) if np.ndim(cx) == 0 else cx


def repulsion_magnitude(cx: float, kp: float, er: float, kf: float, er_epsilon: float = 1e-6) -> float:
    """Eqs (12) and (24): |F_rep| [N] at distance ratio ``cx``.

    * ``er >= er_epsilon`` and ``er > 0``: eq (12) inside D_max (``cx < kp + er``),
      exactly 0 outside it (``cx >= kp + er``).
    * ``er < er_epsilon`` or ``er <= 0``: the Er -> 0+ limit of eq (12), a step:
      ``kf`` for ``cx < kp``, ``kf e^5 / (1 + e^5)`` (= 0.99331 kf) at ``cx == kp``,
      0 for ``cx > kp``.

    Total on finite input: a float in [0, kf] for kf >= 0, non-increasing in
    ``cx``; ``cx = +inf`` gives 0, ``cx = -inf`` gives kf.  Raises
    :class:`ConfigError` if ``cx`` or ``er_epsilon`` is NaN or ``kp``, ``er``,
    ``kf`` is not finite.
    """
    cx, kp, er, kf, er_epsilon = float(cx), float(kp), float(er), float(kf), float(er_epsilon)
    if math.isnan(cx):
        raise ConfigError("repulsion_magnitude.cx", "a number (not NaN)", cx)
    if not (math.isfinite(kp) and math.isfinite(er) and math.isfinite(kf)) or math.isnan(er_epsilon):
        for name, v in (("kp", kp), ("er", er), ("kf", kf)):
            if not math.isfinite(v):
                raise ConfigError(f"repulsion_magnitude.{name}", "a finite number", v)
        raise ConfigError("repulsion_magnitude.er_epsilon", "a number (not NaN)", er_epsilon)
    if er < er_epsilon or er <= 0.0:
        if cx < kp:
            return kf
        # at Cx = Kp: the value eq (12) gives for every Er > 0 (x = 5), computed the same way, to the bit
        return kf / (1.0 + _EXP_M5) if cx == kp else 0.0
    if cx >= kp + er:
        return 0.0
    # eq (12): Kf - Kf / (1 + e^x) = Kf e^x / (1 + e^x),  x = -10 (Cx - Kp - Er/2) / Er,
    # written -10 ((Cx - Kp) / Er - 1/2) so that a huge Er cannot overflow the product
    x = -10.0 * ((cx - kp) / er - 0.5)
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
    """Eq (13), segment reading: unit vector from P_ob to the nearest point of the link segment.

    With ``L^ = (P2 - P1) / |L|``, ``s = (P_ob - P1) . L^`` and the clamped foot
    ``F = P1 + clamp(s, 0, |L|) L^``, the direction is ``(F - P_ob) / |F - P_ob|``.

    * Abeam the segment (0 <= s <= |L|) this is the paper's eq (13),
      ``R1 - (R1 . L^) L^`` normalised with ``R1 = P1 - P_ob`` (towards the link).
    * Beyond an end (s < 0 or s > |L|) it points from P_ob to that end (P1 or
      P2), i.e. away from the obstacle, and is continuous in P_ob; the literal
      eq (13) (the infinite line) is undefined on the axis there and flips sign
      across it.
    * Fallbacks, when P_ob is within 1e-9 m of the segment (no direction): the
      same construction from ``fallback_from`` (e.g. the obstacle's centre);
      if that is also on the segment, or not given, a fixed unit axis
      perpendicular to L: ``e_x - (e_x . L^) L^`` normalised if ``|L^_x| < 0.9``,
      else the same with ``e_y``; for a zero-length link ``e_x``.

    Raises :class:`ConfigError` for non-finite coordinates.
    """
    func = "repulsion_direction"
    p1 = _point(p1, "p1", func)
    p2 = _point(p2, "p2", func)
    length, u = _axis(p1, p2, func)
    candidates = [("p_ob", p_ob)]
    if fallback_from is not None:
        candidates.append(("fallback_from", fallback_from))
    for name, c in candidates:
        c = _point(c, name, func)
        r = _clamped_foot(c, p1, p2, length, u) - c
        n = math.hypot(*r.tolist())
        if not math.isfinite(n):
            raise ConfigError(f"{func}.{name}", "a point at a finite distance from the link", c.tolist())
        if n > ON_LINK_TOLERANCE:
            return r / n
    if u is None:
        return np.array([1.0, 0.0, 0.0])
    axis = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    perp = axis - float(axis @ u) * u
    return perp / math.hypot(*perp.tolist())


def application_point(p_ob: np.ndarray, p1: np.ndarray, p2: np.ndarray) -> np.ndarray:
    """The point of the segment P1P2 nearest to P_ob (the perpendicular's foot, clamped) [m].

    ``P1 + clamp((P_ob - P1) . L^, 0, |L|) L^``, exactly P1 or P2 when clamped.
    For a zero-length link (P1 == P2) it is P1.  Raises :class:`ConfigError` for
    non-finite coordinates.
    """
    func = "application_point"
    p_ob = _point(p_ob, "p_ob", func)
    p1 = _point(p1, "p1", func)
    p2 = _point(p2, "p2", func)
    length, u = _axis(p1, p2, func)
    return _clamped_foot(p_ob, p1, p2, length, u).copy()
