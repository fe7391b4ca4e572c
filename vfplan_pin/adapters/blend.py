"""Corner blends for timing a polyline without stopping: geometry and speeds, in closed form.

An industrial controller passes a programmed corner inside a "zone" instead of
stopping on it.  Here the zone is a jerk-limited velocity change: the arm comes
in along the incoming chord at speed ``v`` (unit direction ``u_in``), and
leaves along the outgoing chord at the same speed (``u_out``).  With
``b = u_out - u_in`` the joint velocity during the blend is

    qd(t) = v u_in + b g(t),        g: 0 -> v, a symmetric S-curve (trapezoidal acceleration),

so every joint's acceleration and jerk are ``b_i g'(t)`` and ``b_i g''(t)``:
the limits ``a_i, j_i`` hold when the scalar profile ``g`` is bounded by

    A = min_i a_i / |b_i|  [rad/s^2],        J = min_i j_i / |b_i|  [rad/s^3],

and the velocity limits hold because ``qd`` moves monotonically between its two
end values, both within the limits.  The S-curve takes ``T = v / A + A / J``
(``2 sqrt(v / J)`` when it never reaches ``A``) and, being symmetric, the blend
starts ``d = v T / 2`` before the corner on the incoming chord and ends ``d``
after it on the outgoing one.  At mid-blend the arm is at ``p_c + b G(T/2)``
(``G`` the integral of ``g``), so the blend passes the corner at the distance

    e = |b| G(T/2) = 2 sin(theta / 2) G(T/2)  [rad],

theta the turn angle.  ``e`` bounds the distance between the blend and the
corner polyline both ways (a Hausdorff bound): the corner itself is ``e`` from
the blend, and every blend point lies in the triangle of the corner and the
blend's end points, no farther from the polyline than the midpoint.

:func:`blend_speed_for_deviation` inverts ``e(v)`` in closed form,
:func:`blend_speed_for_reach` inverts ``d(v)``, and :func:`corner_speeds`
combines them with the straight segments between the blends: a segment of
free length ``l`` can change the speed from ``v0`` to ``v1`` only if ``l`` is
at least the distance of the fastest (jerk-limited) velocity change,
``(v0 + v1) / 2 * T(|v1 - v0|)`` (:func:`change_distance`); forward and
backward passes, as in time-optimal path parameterization, lower the corner
speeds until every segment is feasible.

Pure NumPy; no solver.  :mod:`vfplan_pin.adapters.timing.timed_path` builds the timed
segments (Ruckig along the straight parts, :func:`blend_pieces` in the zones).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["BlendGeometry", "corner_geometry", "scurve_time", "scurve_half_integral", "blend_speed_for_deviation",
           "blend_speed_for_reach", "change_distance", "corner_speeds", "blend_pieces"]


def scurve_time(v: float, A: float, J: float) -> float:
    """Duration [s] of the fastest velocity change by ``v`` [rad/s].

    From rest acceleration to rest acceleration, with |acceleration| <= ``A`` and |jerk| <= ``J``.
    """
    v = abs(v)
    if v <= 0.0:
        return 0.0
    if v >= A * A / J:
        return v / A + A / J
    return 2.0 * math.sqrt(v / J)


def _phases(v: float, A: float, J: float) -> tuple[float, float]:
    """(jerk-phase time, constant-acceleration time) of the S-curve changing the speed by ``v``."""
    if v >= A * A / J:
        return A / J, v / A - A / J
    return math.sqrt(v / J), 0.0


def scurve_half_integral(v: float, A: float, J: float) -> float:
    """G(T/2) [rad]: the integral of the S-curve g (0 -> ``v``) over its first half."""
    tj, ta = _phases(v, A, J)
    x = ta / 2.0
    a = J * tj  # the acceleration reached
    return J * tj ** 3 / 6.0 + a * tj / 2.0 * x + a * x * x / 2.0


def blend_speed_for_deviation(e: float, bn: float, A: float, J: float) -> float:
    """The blend speed [rad/s] whose corner distance ``|b| G(T/2)`` equals ``e`` [rad] (``bn = |b|``)."""
    if bn <= 0.0:
        return math.inf
    g = e / bn
    v = (6.0 * math.sqrt(J) * g) ** (2.0 / 3.0)  # never reaching A: G = v^1.5 / (6 sqrt(J))
    if v <= A * A / J:
        return v
    # reaching A: G = A^3 / (6 J^2) + A^2 / (2 J) x + A x^2 / 2, x = ta / 2
    c = A ** 3 / (6.0 * J * J) - g
    x = (-A * A / (2.0 * J) + math.sqrt(max(A ** 4 / (4.0 * J * J) - 2.0 * A * c, 0.0))) / A
    return A * 2.0 * x + A * A / J


def blend_speed_for_reach(d: float, A: float, J: float) -> float:
    """The blend speed [rad/s] whose reach ``d = v T / 2`` along each chord equals ``d`` [rad]."""
    if d <= 0.0:
        return 0.0
    v = (d * math.sqrt(J)) ** (2.0 / 3.0)  # never reaching A: d = v * sqrt(v / J)
    if v <= A * A / J:
        return v
    r = A / J  # reaching A: v^2 / A + r v - 2 d = 0
    return (-r + math.sqrt(r * r + 8.0 * d / A)) * A / 2.0


def change_distance(v0: float, v1: float, A: float, J: float) -> float:
    """Shortest distance [rad] over which a straight motion changes its speed from ``v0`` to ``v1`` [rad/s].

    With zero acceleration at both ends: the symmetric S-curve's mean speed times its duration.
    """
    return 0.5 * (v0 + v1) * scurve_time(v1 - v0, A, J)


@dataclass(frozen=True)
class BlendGeometry:
    """The polyline's chords and, per interior corner, the blend's scaled limits.

    Attributes:
        w: Corners, shape (n, nq) [rad]; the first and last are the path's ends.
        u: Unit chord directions, shape (n - 1, nq).
        length: Chord lengths [rad], shape (n - 1,).
        line_limits: Per chord, (V, A, J) along it: min_i of limit_i / |u_i|, shape (n - 1, 3).
        b: Per corner, u_out - u_in, shape (n, nq) (zero rows at the ends).
        blend_limits: Per corner, (A, J) of the blend's scalar profile, shape (n, 2).
    """

    w: np.ndarray
    u: np.ndarray
    length: np.ndarray
    line_limits: np.ndarray
    b: np.ndarray
    blend_limits: np.ndarray


def _scaled(limit: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """min_i limit_i / |direction_i| per row (inf where a row is zero)."""
    ad = np.abs(direction)
    with np.errstate(divide="ignore"):
        r = np.where(ad > 1e-15, limit[None, :] / np.where(ad > 1e-15, ad, 1.0), np.inf)
    return r.min(axis=1)


def corner_geometry(w: np.ndarray, vmax: np.ndarray, amax: np.ndarray, jmax: np.ndarray) -> BlendGeometry:
    """Chords, directions and scaled limits of the polyline ``w`` (consecutive corners distinct)."""
    w = np.asarray(w, dtype=float)
    dq = np.diff(w, axis=0)
    length = np.linalg.norm(dq, axis=1)
    u = dq / length[:, None]
    line = np.column_stack([_scaled(vmax, u), _scaled(amax, u), _scaled(jmax, u)])
    b = np.zeros_like(w)
    b[1:-1] = u[1:] - u[:-1]
    bl = np.full((len(w), 2), np.inf)
    if len(w) > 2:
        bl[1:-1, 0] = _scaled(amax, b[1:-1])
        bl[1:-1, 1] = _scaled(jmax, b[1:-1])
    return BlendGeometry(w=w, u=u, length=length, line_limits=line, b=b, blend_limits=bl)


def _reach(v: float, A: float, J: float) -> float:
    return 0.5 * v * scurve_time(v, A, J) if math.isfinite(A) else 0.0


def corner_speeds(geo: BlendGeometry, deviation, stops=(), max_passes: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Speeds [rad/s] through each corner and the blends' reach ``d`` [rad] (zero at the ends).

    Each interior corner's speed is the largest that keeps (1) its blend within
    ``deviation`` of the corner (a number [rad], or one per corner), (2) both ends' velocities within the joint
    limits (the chords' V), (3) the reach within half of each neighbouring
    chord, and (4) every straight part between blends long enough for its
    speed change (forward and backward passes).  The corners in ``stops`` are
    passed at rest (no blend).
    """
    n = len(geo.w)
    v = np.zeros(n)
    if n <= 2:
        return v, np.zeros(n)
    L, V = geo.length, geo.line_limits[:, 0]
    bn = np.linalg.norm(geo.b, axis=1)
    dev = np.broadcast_to(np.asarray(deviation, dtype=float), (n,))
    for k in range(1, n - 1):
        A, J = geo.blend_limits[k]
        if k in stops:
            continue
        if not math.isfinite(A):  # collinear: no blend needed (only the chords' limits)
            v[k] = min(V[k - 1], V[k])
            continue
        v[k] = min(V[k - 1], V[k], blend_speed_for_deviation(float(dev[k]), bn[k], A, J),
                   blend_speed_for_reach(0.5 * (1.0 - 1e-9) * min(L[k - 1], L[k]), A, J))

    def free(k: int, vk0: float, vk1: float) -> float:
        """Free length of chord k when corner k has speed vk0 and corner k + 1 has vk1."""
        d0 = _reach(vk0, *geo.blend_limits[k]) if 0 < k else 0.0
        d1 = _reach(vk1, *geo.blend_limits[k + 1]) if k + 1 < n - 1 else 0.0
        return L[k] - d0 - d1

    def ok(k: int, vk0: float, vk1: float) -> bool:
        _, A, J = geo.line_limits[k]
        return free(k, vk0, vk1) >= change_distance(vk0, vk1, A, J) * (1.0 + 1e-9)

    def lower(k: int, hi: float, other: float, first: bool) -> float:
        """Largest speed in [other, hi] for the faster end of chord k that makes it feasible (bisection)."""
        lo = other
        f = (lambda x: ok(k, x, other)) if first else (lambda x: ok(k, other, x))
        if not f(lo):  # not even the other end's speed fits (never with the reach caps above): try down to rest
            lo = 0.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if f(mid):
                lo = mid
            else:
                hi = mid
            if hi - lo <= 1e-9 * max(hi, 1e-12):
                break
        return lo

    for _ in range(max_passes):
        changed = False
        for k in range(n - 2, -1, -1):  # backward: brake in time
            if v[k] > v[k + 1] and not ok(k, v[k], v[k + 1]):
                v[k] = lower(k, v[k], v[k + 1], first=True)
                changed = True
        for k in range(n - 1):  # forward: accelerate in time
            if v[k + 1] > v[k] and not ok(k, v[k], v[k + 1]):
                v[k + 1] = lower(k, v[k + 1], v[k], first=False)
                changed = True
        if not changed:
            break
    v[0] = v[-1] = 0.0
    d = np.array([_reach(v[k], *geo.blend_limits[k]) if 0 < k < n - 1 else 0.0 for k in range(n)])
    bad = [k for k in range(n - 1) if not ok(k, v[k], v[k + 1])]
    if bad:
        raise ValueError(f"corner speeds: chord(s) {bad} cannot hold their speed change")
    return v, d


def blend_pieces(p_start: np.ndarray, u_in: np.ndarray, b: np.ndarray, v: float, A: float, J: float):
    """The blend as constant-jerk pieces per joint: ``(t, p, v, a, j)``, each of shape (nq, 7).

    Durations (three live pieces: jerk +J, 0, -J on the scalar profile; four
    empty ones), and each piece's starting position [rad], velocity [rad/s],
    acceleration [rad/s^2], and its jerk [rad/s^3], per joint.
    """
    nq = len(p_start)
    tj, ta = _phases(v, A, J)
    jg = J if tj > 0 else 0.0
    dur = np.array([tj, ta, tj, 0.0, 0.0, 0.0, 0.0])
    jerk_s = np.array([jg, 0.0, -jg, 0.0, 0.0, 0.0, 0.0])
    t = np.tile(dur, (nq, 1))
    j = b[:, None] * jerk_s[None, :]
    P, Vv, Aa = np.empty((nq, 7)), np.empty((nq, 7)), np.empty((nq, 7))
    p, vel, acc = p_start.astype(float).copy(), v * u_in.astype(float), np.zeros(nq)
    for k in range(7):
        P[:, k], Vv[:, k], Aa[:, k] = p, vel, acc
        h, jk = dur[k], j[:, k]
        p = p + h * (vel + h * (acc / 2.0 + h * jk / 6.0))
        vel = vel + h * (acc + h * jk / 2.0)
        acc = acc + h * jk
    return t, P, Vv, Aa, j
