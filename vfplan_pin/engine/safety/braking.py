"""How far the arm travels before it can stop: jerk-limited braking, per joint and at a witness point.

The command of ``vfplan run`` goes through Ruckig's online update (velocity
interface, :mod:`~vfplan_pin.adapters.online_filter`), which cannot stop the
arm at once: from a joint velocity v [rad/s] and acceleration a [rad/s^2] it
brakes to rest within the joint's acceleration and jerk limits A, J.  With
Ruckig's synchronisation off (each joint on its own time-optimal profile; the
filter's ``synchronization="none"``), that profile is, for v_0 = v + a |a| / (2 J)
> 0 (the velocity reached by taking the acceleration to 0 at once), the one of
Ruckig's velocity interface:

* jerk -J until the acceleration is -a_p,
* a_p held for t_2,
* jerk +J back to a = 0, v = 0,

with ``a_p = min(A, sqrt(J v + a^2 / 2))`` and ``t_2 = (v + a^2 / (2 J) - a_p^2 / J) / a_p``
(v_0 < 0 is its mirror; it also covers the overshoot, a strong deceleration that
takes the velocity past 0 before it comes back).  The joint's displacement over
the profile is integrated exactly, piece by piece (constant jerk), and its
extremes kept (:func:`braking_extremes`; tested against Ruckig itself).

Latency: before the brake takes effect the joint may still follow its previous
command for ``latency`` seconds (one control period).  Any jerk in [-J, J] is
possible then; the upper extreme assumes +J throughout the latency, the lower
one -J, each followed by the brake (the acceleration clipped at +-A).

A witness point p on a body moves, while the joints travel by delta, by
``J_p delta + r`` with ``|r| <= rho (sum_i |delta_i|)^2`` (the second
derivatives of a point carried by revolute joints are bounded by twice its
largest lever ``rho``, half of which the Taylor remainder keeps), so its
travel towards an obstacle along the unit normal n (the distance's decrease) is at
most :func:`approach_travel`: the per-joint worst extreme of ``-(n^T J_p)_i
delta_i`` summed, plus the remainder bound.
"""

from __future__ import annotations

import math

import numpy as np

from vfplan_pin._jit import njit

__all__ = ["braking_extremes", "brake_profile", "approach_travel", "catch_up_distance", "stop_speed"]


@njit
def _segments(v, a, amax, jmax, out):
    """The time-optimal jerk-limited brake of one joint from (v, a) to rest: rows (jerk, duration) into ``out``.

    Returns the number of rows written (at most 3).
    """
    v_zero = v + a * abs(a) / (2.0 * jmax)  # the velocity reached by taking a to 0 at once
    if v_zero == 0.0:
        if a == 0.0:
            return 0
        out[0, 0] = -jmax if a > 0.0 else jmax
        out[0, 1] = abs(a) / jmax
        return 1
    s = 1.0 if v_zero > 0.0 else -1.0  # mirror so that the velocity must come down
    vs, as_ = s * v, s * a
    w = vs + as_ * as_ / (2.0 * jmax)
    ap = math.sqrt(max(jmax * vs + 0.5 * as_ * as_, 0.0))  # the peak deceleration without a plateau
    t2 = 0.0
    if ap > amax:
        ap = amax
        t2 = max((w - amax * amax / jmax) / amax, 0.0)
    out[0, 0] = -s * jmax
    out[0, 1] = max((as_ + ap) / jmax, 0.0)
    out[1, 0] = 0.0
    out[1, 1] = t2
    out[2, 0] = s * jmax
    out[2, 1] = ap / jmax
    return 3


@njit
def _integrate(x, v, a, j, d, lo, hi):
    """Constant jerk ``j`` for ``d`` seconds from (x, v, a): the new state and the extremes of x on the way."""
    # interior extremes where v(t) = v + a t + j t^2 / 2 = 0
    if j != 0.0:
        disc = a * a - 2.0 * j * v
        if disc >= 0.0:
            r = math.sqrt(disc)
            for t in ((-a + r) / j, (-a - r) / j):
                if 0.0 < t < d:
                    xt = x + v * t + 0.5 * a * t * t + j * t * t * t / 6.0
                    lo = min(lo, xt)
                    hi = max(hi, xt)
    elif a != 0.0:
        t = -v / a
        if 0.0 < t < d:
            xt = x + v * t + 0.5 * a * t * t
            lo = min(lo, xt)
            hi = max(hi, xt)
    x1 = x + v * d + 0.5 * a * d * d + j * d * d * d / 6.0
    v1 = v + a * d + 0.5 * j * d * d
    a1 = a + j * d
    return x1, v1, a1, min(lo, x1), max(hi, x1)


@njit
def _latency_then_brake(v, a, amax, jmax, latency, jerk_sign, seg):
    """Jerk ``jerk_sign * J`` for ``latency`` (the acceleration clipped at +-A), then the brake: extremes, time."""
    x, lo, hi, t = 0.0, 0.0, 0.0, 0.0
    if latency > 0.0:
        j = jerk_sign * jmax
        a_end = a + j * latency
        if abs(a_end) > amax:  # the acceleration saturates within the latency
            t1 = max((jerk_sign * amax - a) / j, 0.0)
            x, v, a, lo, hi = _integrate(x, v, a, j, t1, lo, hi)
            a = jerk_sign * amax
            x, v, a, lo, hi = _integrate(x, v, a, 0.0, latency - t1, lo, hi)
        else:
            x, v, a, lo, hi = _integrate(x, v, a, j, latency, lo, hi)
        t = latency
    n = _segments(v, a, amax, jmax, seg)
    for k in range(n):
        x, v, a, lo, hi = _integrate(x, v, a, seg[k, 0], seg[k, 1], lo, hi)
        t += seg[k, 1]
    return lo, hi, t


@njit
def braking_extremes(v, a, amax, jmax, latency, lo, hi, t_stop):
    """Per joint: the least and largest displacement [rad] on the way to rest, and the time it takes [s].

    Args:
        v, a: (n,) joint velocities [rad/s] and accelerations [rad/s^2] now.
        amax, jmax: (n,) the acceleration [rad/s^2] and jerk [rad/s^3] limits.
        latency: Time [s] before the brake acts (any jerk within the limit meanwhile).
        lo, hi, t_stop: (n,) outputs; ``lo <= 0 <= hi``.
    """
    seg = np.zeros((3, 2))
    for i in range(v.shape[0]):
        lo_a, hi_a, t_a = _latency_then_brake(v[i], a[i], amax[i], jmax[i], latency, 1.0, seg)
        lo_b, hi_b, t_b = _latency_then_brake(v[i], a[i], amax[i], jmax[i], latency, -1.0, seg)
        lo[i] = min(lo_a, lo_b, 0.0)
        hi[i] = max(hi_a, hi_b, 0.0)
        t_stop[i] = max(t_a, t_b)


def brake_profile(v: float, a: float, amax: float, jmax: float) -> list[tuple[float, float]]:
    """The time-optimal brake of one joint from (v [rad/s], a [rad/s^2]) to rest: ``[(jerk, duration), ...]``."""
    out = np.zeros((3, 2))
    n = _segments(float(v), float(a), float(amax), float(jmax), out)
    return [(float(out[k, 0]), float(out[k, 1])) for k in range(n)]


@njit
def approach_travel(g, lo, hi, rho):
    """How far a witness point can travel towards an obstacle while the joints brake [m].

    ``g = n^T J_p`` (nv,) is the rate of the distance per joint velocity [m/rad] (n from the
    obstacle to the point); the point approaches by ``-g . delta`` to first order.  Each joint's
    worst extreme is summed (the joints' timings are not assumed), plus the remainder
    ``rho (sum_i max(|lo_i|, hi_i))^2`` of a point whose largest lever is ``rho`` [m].
    """
    s = 0.0
    tot = 0.0
    for i in range(g.shape[0]):
        s += max(-g[i] * hi[i], -g[i] * lo[i], 0.0)
        tot += max(hi[i], -lo[i])
    return s + rho * tot * tot


@njit
def catch_up_distance(w, g, amax, jmax, latency):
    """The distance [m] an obstacle closing at ``w`` [m/s] gains while the point speeds up to match it.

    The point's best acceleration along the normal is ``sum_i |g_i| A_i`` (each joint at its
    limit towards the escape), its jerk ``sum_i |g_i| J_i``: from rest it takes the jerk-limited
    profile of a velocity change of ``w``, during which the gap closes by that profile's
    :func:`braking_extremes` distance, plus ``w * latency``.  ``inf`` when the joints cannot move
    the point along the normal.
    """
    if w <= 0.0:
        return 0.0
    ap = 0.0
    jp = 0.0
    for i in range(g.shape[0]):
        ap += abs(g[i]) * amax[i]
        jp += abs(g[i]) * jmax[i]
    if ap <= 1e-12 or jp <= 1e-12:
        return math.inf
    seg = np.zeros((3, 2))
    lo, hi, t = _latency_then_brake(w, 0.0, ap, jp, 0.0, 1.0, seg)
    return hi + w * latency


@njit
def stop_speed(room, amax, jmax):
    """The largest speed [rad/s] from which a joint at rest acceleration can stop within ``room`` [rad].

    The inverse of the brake's distance from (v, 0): ``v^(3/2) / sqrt(J)`` while v <= A^2 / J,
    ``v^2 / (2 A) + v A / (2 J)`` beyond.
    """
    if room <= 0.0:
        return 0.0
    v_knee = amax * amax / jmax
    if room <= v_knee ** 1.5 / math.sqrt(jmax):
        return (room * room * jmax) ** (1.0 / 3.0)
    c = amax * amax / (2.0 * jmax)
    return -c + math.sqrt(c * c + 2.0 * amax * room)
