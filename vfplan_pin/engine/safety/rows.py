"""Compiled arithmetic of the velocity dampers: broad phase, the distance's rate per joint velocity, margins.

Two calls per member and cycle (which pairs need a distance, then the rows of
every pair Coal measured), so that Python is crossed a few times per member
rather than many times per pair.  ``VFPLAN_JIT=0`` runs the same source uncompiled.

For a pair (a, b) at signed distance d with unit normal n from b's witness point
to a's (``n = -normal`` of Coal's ``DistanceResult`` with a as ``o1``), the
distance changes at ``d_dot = n . (v_a(p_a) - v_b(p_b))``; ``v_a`` is the arm's
link point, ``J_a(p_a) qd``; ``v_b`` is another link point of the same arm
(``J_b(p_b) qd``, a self pair) or a velocity known this cycle (an obstacle's,
from its twist, or another arm's link, ``J_o(p_b) qd_o``).  The damper of
:class:`~vfplan_pin.engine.safety.base.DamperParams` is then the row
``-g qd <= xi (d - d_s - m) / (d_i - d_s) - n . v_b`` with ``g = n^T (J_a - J_b)``.
"""

from __future__ import annotations

import math

import numpy as np

from vfplan_pin._jit import njit
from vfplan_pin.engine.safety import braking  # kernels called as braking.x: the dispatchers, once compiled
from vfplan_pin.model import gjk

__all__ = ["point_rate", "point_velocity", "unit_normal", "candidates", "convex_measure", "damper_rows",
           "NORMAL_FROM_POINTS"]

#: Above this distance [m] the normal is taken from the witness points, at or below it from Coal.
NORMAL_FROM_POINTS = 1e-6


@njit
def point_rate(J, support, body, p, n, sign, out):
    """``out += sign * n^T J_p``: the rate [m/rad] at which the joints move world point ``p`` of ``body`` along n."""
    if body <= 0:
        return
    px, py, pz = p[0], p[1], p[2]
    # n . (J_lin + J_ang x p) = n . J_lin + J_ang . (p x n)
    cx = py * n[2] - pz * n[1]
    cy = pz * n[0] - px * n[2]
    cz = px * n[1] - py * n[0]
    for i in range(J.shape[1]):
        if support[body, i] == 0:
            continue
        out[i] += sign * (n[0] * J[0, i] + n[1] * J[1, i] + n[2] * J[2, i] + cx * J[3, i] + cy * J[4, i]
                          + cz * J[5, i])


@njit
def point_velocity(J, support, body, p, qd, out):
    """``out = J_p qd``: the world velocity [m/s] of world point ``p`` carried by ``body``."""
    out[0] = out[1] = out[2] = 0.0
    if body <= 0:
        return
    px, py, pz = p[0], p[1], p[2]
    for i in range(J.shape[1]):
        if support[body, i] == 0 or qd[i] == 0.0:
            continue
        wx, wy, wz = J[3, i], J[4, i], J[5, i]
        out[0] += (J[0, i] + wy * pz - wz * py) * qd[i]
        out[1] += (J[1, i] + wz * px - wx * pz) * qd[i]
        out[2] += (J[2, i] + wx * py - wy * px) * qd[i]


@njit
def unit_normal(pa, pb, coal_normal, d, out):
    """Write into ``out`` the unit normal from b's witness point to a's.

    From the points when ``d`` > NORMAL_FROM_POINTS [m], else minus Coal's normal (which points
    from the link, Coal's ``o1``, to the other side).
    """
    if d > NORMAL_FROM_POINTS:
        x, y, z = pa[0] - pb[0], pa[1] - pb[1], pa[2] - pb[2]
        s = math.sqrt(x * x + y * y + z * z)
        if s > 0.0:
            out[0], out[1], out[2] = x / s, y / s, z / s
            return
    out[0], out[1], out[2] = -coal_normal[0], -coal_normal[1], -coal_normal[2]


@njit
def candidates(d_lb, lever, rho_a, rho_o, pair_part, part_speed, moving, elapsed, qd, alim, lo, hi, extent, speed_o,
               pair_params, reach, cand):
    """The pairs that may be within reach now, from a lower bound of each pair's distance (temporal coherence).

    ``d_lb[k]`` is a lower bound of pair k's distance at the last cycle [m] (``-inf``: unknown);
    since then, ``elapsed`` seconds ago, this arm's joints have changed it at most at
    ``sum_i lever[k, i] (|qd_i| + alim_i elapsed)`` (``lever``: :func:`~vfplan_pin.engine.safety.base.pair_levers`,
    the pair's rate per joint velocity; a joint's speed over the interval is at most its speed now
    plus what its acceleration limit adds), a moving obstacle part at ``part_speed[pair_part[k]]``
    (``pair_part[k] < 0``: none) and another arm's side at ``rho_o[k] * speed_o``, so ``d_lb`` is
    lowered by as much times ``elapsed`` (in place).  ``reach[k]`` receives d_i plus the largest
    margin the pair may have: its braking travel, at most ``sum_i lever[k, i] max(-lo_i, hi_i)``
    (the first-order travel of :func:`~vfplan_pin.engine.safety.braking.approach_travel`, each
    joint at its worst braking extreme) plus its remainder ``c rho e^2`` (e the braking ``extent``,
    c the curvature share), at most ``max_brake_margin``, plus ``max_margin`` when the other side
    moves on its own (``moving[k]``: the catch-up distance); the pairs whose bound is below their
    reach are written to ``cand``, the others need no distance.  ``pair_params``: (n, 7) each pair's
    d_i, d_s, xi, max_margin, brake, curvature, max_brake_margin.  Returns how many.
    """
    n = 0
    nv = qd.shape[0]
    for k in range(d_lb.shape[0]):
        dec = rho_o[k] * speed_o
        travel = 0.0
        for i in range(nv):
            li = lever[k, i]
            if li != 0.0:
                dec += li * (abs(qd[i]) + alim[i] * elapsed)
                travel += li * max(-lo[i], hi[i])
        p = pair_part[k]
        if p >= 0:
            dec += part_speed[p]
        d_lb[k] -= dec * elapsed
        r = pair_params[k, 0]
        if pair_params[k, 4] > 0.5:
            r += min(travel + pair_params[k, 5] * rho_a[k] * extent * extent, pair_params[k, 6])
            if moving[k]:
                r += pair_params[k, 3]
        reach[k] = r
        if d_lb[k] < r:
            cand[n] = k
            n += 1
    return n


@njit
def damper_rows(J, support, m, which, d, pa, pb, nrm, pair_body_a, pair_body_b, pair_rho, pair_ob, twists,
                J_o, support_o, qd_o, pair_body_o, lim, latency, pair_params, G, h, margin, vb, kept_pairs):
    """The damper rows of the ``m`` pairs Coal measured, kept rows written first.

    Args:
        J, support: This arm's world Jacobian and support matrix.
        m: Rows measured.
        which: (m,) each row's pair index.
        d, pa, pb, nrm: (m,), (m, 3) x 3: signed distances [m], witness points on the arm and on the
            other side [m], Coal's normals (read where ``d <= NORMAL_FROM_POINTS``).
        pair_body_a: Per pair, the arm's body (joint id) carrying its side.
        pair_body_b: Per pair, the other side's body on the same arm (a self pair), else -1.
        pair_rho: Per pair, the remainder lever [m] (both sides' for a self pair).
        pair_ob: Per pair, the twist row of a moving obstacle (``twists``, (n_ob, 9): linear velocity
            at its centre [m/s], angular velocity [rad/s], centre [m]), else -1.
        J_o, support_o, qd_o, pair_body_o: Another arm's Jacobian, support, joint velocity [rad/s]
            and per pair its body (-1: no other arm).
        lim: (5, nv) this arm's braking extremes lo, hi [rad] and limits v [rad/s], a [rad/s^2], j [rad/s^3].
        latency: [s].
        pair_params: (n_pairs, 7) each pair's d_i, d_s, xi, max_margin (the cap of the catch-up
            distance), brake (0/1), curvature (the share of the remainder bound kept in the margin,
            :func:`~vfplan_pin.engine.safety.braking.approach_travel`), max_brake_margin (the cap of
            the braking travel).
        G, h, margin, vb, kept_pairs: Outputs: the kept rows ``G qd <= h`` first; every measured row's
            margin [m] and ``n . v_b`` [m/s] (in measured order); the kept rows' pair indices.

    A row the joints cannot meet within their speed limits (``h < -0.9 sum_i |g_i| v_i``) is
    relaxed: to 90 % of what they can do when the other side closes in (flee as fast as the arm
    can along n), to ``h = 0`` (approach no further) otherwise; rows the joints cannot change at
    all (less than 1e-6 m/s at full speed) are left out.

    Returns:
        ``(rows kept, rows whose margin hit a cap, rows relaxed or left out as unmeetable)``.
    """
    nv = J.shape[1]
    lo, hi, vlim, amax, jmax = lim[0], lim[1], lim[2], lim[3], lim[4]
    g = np.zeros(nv)
    n = np.zeros(3)
    v = np.zeros(3)
    capped = 0
    unchangeable = 0
    kept = 0
    for r in range(m):
        k = which[r]
        di, ds, xi, max_margin = pair_params[k, 0], pair_params[k, 1], pair_params[k, 2], pair_params[k, 3]
        brake = pair_params[k, 4] > 0.5
        curvature = pair_params[k, 5]
        max_brake = pair_params[k, 6]
        unit_normal(pa[r], pb[r], nrm[r], d[r], n)
        nrm[r, 0], nrm[r, 1], nrm[r, 2] = n[0], n[1], n[2]
        w = 0.0  # n . v_b of a side that moves on its own
        ob = pair_ob[k]
        if ob >= 0:
            t = twists[ob]
            rx, ry, rz = pb[r, 0] - t[6], pb[r, 1] - t[7], pb[r, 2] - t[8]
            w = (n[0] * (t[0] + t[4] * rz - t[5] * ry) + n[1] * (t[1] + t[5] * rx - t[3] * rz)
                 + n[2] * (t[2] + t[3] * ry - t[4] * rx))
        bo = pair_body_o[k]
        if bo > 0:
            point_velocity(J_o, support_o, bo, pb[r], qd_o, v)
            w = n[0] * v[0] + n[1] * v[1] + n[2] * v[2]
        vb[r] = w
        for i in range(nv):
            g[i] = 0.0
        point_rate(J, support, pair_body_a[k], pa[r], n, 1.0, g)
        if pair_body_b[k] > 0:
            point_rate(J, support, pair_body_b[k], pb[r], n, -1.0, g)
        mk = 0.0
        if brake:
            mk = braking.approach_travel(g, lo, hi, curvature * pair_rho[k])
            if mk > max_brake:
                mk = max_brake
                capped += 1
            if w > 0.0:
                mc = braking.catch_up_distance(w, g, amax, jmax, latency)
                if not mc <= max_margin:  # also inf
                    mc = max_margin
                    capped += 1
                mk += mc
        margin[r] = mk
        if d[r] >= di + mk:
            continue
        hk = xi * (d[r] - ds - mk) / (di - ds) - w
        cap = 0.0
        for i in range(nv):
            cap += abs(g[i]) * vlim[i]
        if cap < 1e-6:  # the joints cannot change this distance: no row (counted when it asks for motion)
            if hk < 0.0:
                unchangeable += 1
            continue
        if hk < -0.9 * cap:  # more than the joints can do: flee at 90 % when chased, else approach no further
            hk = -0.9 * cap if w > 0.0 else 0.0
            unchangeable += 1
        for i in range(nv):
            G[kept, i] = -g[i]
        h[kept] = hk
        kept_pairs[kept] = k
        kept += 1
    return kept, capped, unchangeable


@njit
def convex_measure(cand, n, shape_a, shape_b, kind, vrange, size, radius, vertices, adjacency, neighbours, centre,
                   robot_shapes, R_local, t_local, geometry_joint, R_joint, p_joint, R, t, warm, hint, gd, gpa, gpb,
                   status, d_lb, reach, d, which, pa, pb, coal_pairs):
    """The candidate pairs ``cand[:n]`` whose shapes are convex, measured in one pass (:func:`gjk.pair_distances`).

    The arm's shapes (rows ``robot_shapes`` of the table) are placed first
    (:func:`gjk.place_shapes`, from the joints' world placements ``R_joint``, ``p_joint``: the cycle's
    compiled kinematics) into ``R``, ``t``, whose other rows the caller keeps.  Each pair measured here
    has its distance as its bound ``d_lb``, and when it is within ``reach`` it becomes row ``m``
    (``d``, ``which``, ``pa``, ``pb``), as Coal's would.  The pairs left to Coal are written to
    ``coal_pairs``.

    Returns:
        ``(m, k)``: ``m`` rows written, ``k`` pairs left to Coal.
    """
    gjk.place_shapes(robot_shapes, R_local, t_local, geometry_joint, R_joint, p_joint, R, t)
    gjk.pair_distances(cand, n, shape_a, shape_b, kind, vrange, size, radius, vertices, adjacency, neighbours,
                       centre, R, t, warm, hint, gd, gpa, gpb, status)
    m = 0
    k = 0
    for c in range(n):
        i = cand[c]
        if status[c] != gjk.OK:
            coal_pairs[k] = i
            k += 1
            continue
        d_lb[i] = gd[c]
        if gd[c] < reach[i]:
            d[m] = gd[c]
            which[m] = i
            for r in range(3):
                pa[m, r] = gpa[c, r]
                pb[m, r] = gpb[c, r]
            m += 1
    return m, k
