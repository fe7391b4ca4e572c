"""Compiled kernels of the force family: the per-iteration arithmetic, in numba.

Each kernel is plain numpy-on-arrays code, compiled once (``numba.njit``,
cached on disk) and called once per iteration with every (ellipsoid,
obstacle) pair at once, so that the Python interpreter is crossed a handful of
times per iteration instead of once per pair.  The same source runs
uncompiled through ``kernel.py_func``; ``benchmarks/iteration_cost.py``
measures both.  Set ``VFPLAN_JIT=0`` to run everything uncompiled (debugging).
``warm=`` gives the argument types the planners call a kernel with (numba's
notation: ``f8[:, ::1]`` a C-ordered 2-D float64 array, ``f8[::1, :]``
Fortran-ordered, as Pinocchio's ``data.J``); :func:`vfplan_pin._jit.warm_up`
compiles them before a planner starts its clock.

The equations are those of :mod:`vfplan_pin.forces.eq10_14_ellipsoid_field`
(the scalar reference implementation, tested against these kernels),
:mod:`vfplan_pin.forces.eq24_dmin_cancellation` and
:mod:`vfplan_pin.forces.eq17_21_torques`.

Conventions: ``J`` is Pinocchio's world-frame joint Jacobian ``data.J``
(6, nv), linear part first: column i is the spatial velocity of joint i's
motion at the world origin.  The velocity of a world point p carried by body
b is ``sum_{i in support(b)} (J_lin[:, i] + J_ang[:, i] x p) qd_i``, so a force
F at p gives ``tau_i = J_lin[:, i] . F + J_ang[:, i] . (p x F)`` for i in
support(b) and 0 elsewhere (eq (20)).  ``support`` is a (njoints, nv) 0/1
matrix.
"""

from __future__ import annotations

import math

import numpy as np

from vfplan_pin._jit import JIT, njit

__all__ = ["JIT", "kinematics", "cull", "relative_er", "approach_er", "field_forces", "scale_pushes",
           "accumulate_torques", "step_torques", "paper_step", "ER_MAGNITUDE", "ER_APPROACH"]

#: ``field_forces``'s ``relative`` argument: Er from the state (0, the paper's end-effector speed), from the
#: magnitude of the relative velocity (1, :func:`relative_er`; ``True`` reads as this), or from the approach
#: speed (2, :func:`approach_er`).
ER_MAGNITUDE = 1
ER_APPROACH = 2


_EPS_DIR = 1e-9


@njit(warm="(f8[:, :, ::1], f8[::1, :], f8[::1], f8[:, :, ::1], i8[::1], f8[:, :, ::1], f8[:, ::1], f8[::1], i8, "
            "i1[::1], f8, f8[:, :, ::1], f8[:, :, ::1], f8[:, ::1], f8[::1])")
def kinematics(placements, J, v, foci_local, foci_slot, ell_R_local, ell_c_local, ee_local, ee_slot, ee_support,
               vmax, foci, ell_R, ell_t, ee_out):
    """Foci (eqs (8)-(9)), end-effector position and speed ratio Er (eq (10)).

    Args:
        placements: (n_read, 4, 4) world placements of the joints read.
        J: (6, nv) world Jacobian.
        v: (nv,) joint velocities [rad/s].
        foci_local: (n_ell, 2, 3) foci in their joint frames [m].
        foci_slot: (n_ell,) index into ``placements`` of each ellipsoid's joint.
        ee_local: (3,) end-effector point in its joint frame; ``ee_slot`` its placement index.
        ee_support: (nv,) 0/1, the joints carrying the end-effector.
        vmax: Vmax [m/s].
        ell_R_local, ell_c_local: (n_ell, 3, 3), (n_ell, 3): each D_min's placement in its joint frame
            (rotation taking z onto the focal axis, centre).
        foci: (n_ell, 2, 3) output, world foci [m].
        ell_R, ell_t: (n_ell, 3, 3), (n_ell, 3) output, each D_min's world placement.
        ee_out: (6,) output, end-effector position [m] and velocity [m/s].

    Returns:
        Er, clamped to [0, 1].
    """
    for k in range(foci_local.shape[0]):
        M = placements[foci_slot[k]]
        for e in range(2):
            for r in range(3):
                foci[k, e, r] = (M[r, 0] * foci_local[k, e, 0] + M[r, 1] * foci_local[k, e, 1]
                                 + M[r, 2] * foci_local[k, e, 2] + M[r, 3])
        for r in range(3):
            ell_t[k, r] = (M[r, 0] * ell_c_local[k, 0] + M[r, 1] * ell_c_local[k, 1] + M[r, 2] * ell_c_local[k, 2]
                           + M[r, 3])
            for c in range(3):
                ell_R[k, r, c] = (M[r, 0] * ell_R_local[k, 0, c] + M[r, 1] * ell_R_local[k, 1, c]
                                  + M[r, 2] * ell_R_local[k, 2, c])
    M = placements[ee_slot]
    px = M[0, 0] * ee_local[0] + M[0, 1] * ee_local[1] + M[0, 2] * ee_local[2] + M[0, 3]
    py = M[1, 0] * ee_local[0] + M[1, 1] * ee_local[1] + M[1, 2] * ee_local[2] + M[1, 3]
    pz = M[2, 0] * ee_local[0] + M[2, 1] * ee_local[1] + M[2, 2] * ee_local[2] + M[2, 3]
    vx = vy = vz = 0.0
    for i in range(J.shape[1]):
        if ee_support[i] == 0 or v[i] == 0.0:
            continue
        wx, wy, wz = J[3, i], J[4, i], J[5, i]
        vx += (J[0, i] + wy * pz - wz * py) * v[i]
        vy += (J[1, i] + wz * px - wx * pz) * v[i]
        vz += (J[2, i] + wx * py - wy * px) * v[i]
    ee_out[0], ee_out[1], ee_out[2] = px, py, pz
    ee_out[3], ee_out[4], ee_out[5] = vx, vy, vz
    er = math.sqrt(vx * vx + vy * vy + vz * vz) / vmax
    if not er > 0.0:
        return 0.0
    return min(er, 1.0)


@njit(warm="(f8[:, ::1], i8[::1], i8[::1], f8[::1], f8[::1])")
def scale_pushes(forces, carrier, obstacle, scale, carrier_force):
    """Each push times its obstacle's factor (Kf per obstacle, eq (12)), in place [N].

    ``forces`` (m, 3) rows of :func:`field_forces`, ``carrier``/``obstacle`` their ellipsoid and
    obstacle, ``scale`` one factor per obstacle; ``carrier_force`` (one per ellipsoid) receives the
    norm of each ellipsoid's summed pushes anew [N].
    """
    n = carrier_force.shape[0]
    sums = np.zeros((n, 3))
    for r in range(forces.shape[0]):
        f = scale[obstacle[r]]
        k = carrier[r]
        for j in range(3):
            forces[r, j] *= f
            sums[k, j] += forces[r, j]
    for k in range(n):
        carrier_force[k] = math.sqrt(sums[k, 0] * sums[k, 0] + sums[k, 1] * sums[k, 1] + sums[k, 2] * sums[k, 2])


@njit(warm="(f8[:, :, ::1], f8[::1], f8[:, ::1], f8[:, ::1], i8[:, ::1])")
def cull(foci, reach, centres, halves, out):
    """The (ellipsoid, obstacle part) pairs whose part's box reaches the D_max bounding sphere.

    ``reach[k]`` is the radius |L| (Kp + Er) / 2 of D_max's bounding sphere about
    the centre of ellipsoid k; a part whose axis-aligned box is further away
    gets exactly zero force from it, so culling changes nothing.  Writes the
    pairs as rows (k, part) of ``out`` and returns how many.
    """
    n = 0
    for k in range(foci.shape[0]):
        cx = 0.5 * (foci[k, 0, 0] + foci[k, 1, 0])
        cy = 0.5 * (foci[k, 0, 1] + foci[k, 1, 1])
        cz = 0.5 * (foci[k, 0, 2] + foci[k, 1, 2])
        r2 = reach[k] * reach[k]
        for i in range(centres.shape[0]):
            gx = max(abs(cx - centres[i, 0]) - halves[i, 0], 0.0)
            gy = max(abs(cy - centres[i, 1]) - halves[i, 1], 0.0)
            gz = max(abs(cz - centres[i, 2]) - halves[i, 2], 0.0)
            if gx * gx + gy * gy + gz * gz <= r2:
                out[n, 0] = k
                out[n, 1] = i
                n += 1
    return n


@njit
def _magnitude(cx, kp, er, kf, er_eps):
    """Eqs (12), (24): |F_rep| (see :func:`~vfplan_pin.forces.eq10_14_ellipsoid_field.repulsion_magnitude`)."""
    if not cx == cx:  # NaN: no force from an undefined ratio (never produced by the callers)
        return 0.0
    if er < er_eps or er <= 0.0:  # the Er -> 0+ limit of eq (12): a step at Cx = Kp
        if cx < kp:
            return kf
        if cx == kp:
            return kf / (1.0 + math.exp(-5.0))  # = Kf e^5 / (1 + e^5)
        return 0.0
    if cx >= kp + er:
        return 0.0
    x = -10.0 * ((cx - kp) / er - 0.5)  # divide first: no overflow for a huge Er
    if x >= 0.0:
        return kf / (1.0 + math.exp(-x))
    ex = math.exp(x)
    return kf * ex / (1.0 + ex)


@njit
def _relative_velocity(J, v, support, body, fx, fy, fz, twist, px, py, pz):
    """``V_link(f) - V_ob(P_ob)`` [m/s], the relative velocity of eq (10)'s Er.

    The link point f's velocity (``J``, joint velocities ``v``, the joints carrying ``body``) less the
    obstacle point P_ob's, from its ``twist`` (linear velocity at its centre, angular velocity, centre;
    world frame).
    """
    vx = vy = vz = 0.0
    for i in range(J.shape[1]):
        if support[body, i] == 0 or v[i] == 0.0:
            continue
        wx, wy, wz = J[3, i], J[4, i], J[5, i]
        vx += (J[0, i] + wy * fz - wz * fy) * v[i]
        vy += (J[1, i] + wz * fx - wx * fz) * v[i]
        vz += (J[2, i] + wx * fy - wy * fx) * v[i]
    rx, ry, rz = px - twist[6], py - twist[7], pz - twist[8]
    ox = twist[0] + twist[4] * rz - twist[5] * ry
    oy = twist[1] + twist[5] * rx - twist[3] * rz
    oz = twist[2] + twist[3] * ry - twist[4] * rx
    return vx - ox, vy - oy, vz - oz


@njit
def relative_er(J, v, support, body, fx, fy, fz, twist, px, py, pz, vmax):
    """Eq (10) with the velocity relative to a moving obstacle: Er = |V_link(f) - V_ob(P_ob)| / V_max in [0, 1].

    ``V_link(f)`` is the velocity [m/s] of the link point f carried by ``body``
    (from ``J`` and the joint velocities ``v``); ``V_ob(P_ob)`` that of the
    obstacle point P_ob, from its ``twist`` (linear velocity at its centre,
    angular velocity, centre: 9 values, world frame).
    """
    dx, dy, dz = _relative_velocity(J, v, support, body, fx, fy, fz, twist, px, py, pz)
    er = math.sqrt(dx * dx + dy * dy + dz * dz) / vmax
    if not er > 0.0:
        return 0.0
    return min(er, 1.0)


@njit
def approach_er(J, v, support, body, fx, fy, fz, twist, px, py, pz, vmax):
    """Eq (10) from the approach speed: Er = max(0, (V_link(f) - V_ob(P_ob)) . u) / V_max in [0, 1].

    ``u`` is the unit direction from the link point f to the obstacle point P_ob: the
    relative velocity's component that closes the gap.  An obstacle moving away (or a
    link moving away from it) gives Er = 0, one spinning in place about P_ob's normal
    nothing either; velocities as in :func:`relative_er`.  When P_ob lies on f (within
    1e-9 m) the direction is undefined and the magnitude is used (:func:`relative_er`).
    """
    ux, uy, uz = px - fx, py - fy, pz - fz
    nu = math.sqrt(ux * ux + uy * uy + uz * uz)
    if not nu > _EPS_DIR:
        return relative_er(J, v, support, body, fx, fy, fz, twist, px, py, pz, vmax)
    dx, dy, dz = _relative_velocity(J, v, support, body, fx, fy, fz, twist, px, py, pz)
    closing = (dx * ux + dy * uy + dz * uz) / nu
    er = closing / vmax
    if not er > 0.0:
        return 0.0
    return min(er, 1.0)


@njit(warm="(f8[:, :, ::1], f8[::1], i8[::1], f8, f8, f8, i8[::1], i8[::1], f8[:, ::1], f8[::1], f8[:, ::1], "
            "f8[:, ::1], i8[::1], f8[:, ::1], f8[:, ::1], f8[::1], f8[::1], f8[::1], b1[::1], f8[::1], f8[:, ::1], i8, "
            "f8[::1, :], f8[::1], i1[:, ::1], f8[:, ::1], f8, f8[::1])")
def field_forces(foci, kp, carrier_joint, er, kf, er_eps, cand_k, cand_ob, cand_p, cand_d, cand_sep, centres,
                 bodies, points, forces, mags, min_cx, force_norm, in_dmax, deepest_cx, deepest_point,
                 relative, J, v, support, twists, vmax, row_er):
    """Eqs (11)-(14): one repulsion per (ellipsoid, obstacle), from the obstacle's most-penetrating point.

    Candidates are rows (ellipsoid k, obstacle, P_ob, signed distance d, Coal's
    separating direction); several rows of one obstacle (its convex parts)
    compete, and only the one of smallest Cx (eq (11)) acts.

    Direction: from P_ob to the foot of its perpendicular on the link SEGMENT
    P1P2 (clamped), i.e. eq (13) abeam the segment and, in its end caps,
    towards the nearest end (the head-on reading; see
    :func:`~vfplan_pin.forces.eq10_14_ellipsoid_field.repulsion_direction`).
    When the obstacle overlaps D_min (d < 0) and Coal's separating direction
    disagrees with it, P_ob lies across the link axis and the force pushes
    along the separating direction instead.  The force acts at the clamped
    foot, on ``bodies[j] = carrier_joint[k]``; rows that lose the competition
    or lie outside D_max get zero force.  Per ellipsoid it accumulates the
    smallest Cx, the norm of the summed force, whether something is inside
    D_max, and the deepest repulsion's Cx and application point (for eq (24)).

    ``relative``: Er of each acting row is the link's speed relative to its
    obstacle at the application point (1 or ``True``: its magnitude, :func:`relative_er`;
    2: its approach speed, :func:`approach_er`; from ``J``, ``v``, ``support``, the
    obstacles' ``twists`` and ``vmax``) instead of the one ``er`` of the state (0 or
    ``False``); ``row_er[j]`` receives the Er used by row j.
    """
    n_ell = foci.shape[0]
    m = cand_k.shape[0]
    sx = np.zeros(n_ell)
    sy = np.zeros(n_ell)
    sz = np.zeros(n_ell)
    cxs = np.empty(m)
    n_obstacles = centres.shape[0]
    best = np.full(n_ell * n_obstacles, -1)
    for k in range(n_ell):
        min_cx[k] = np.inf
        deepest_cx[k] = np.inf
        in_dmax[k] = False
    for j in range(m):
        k = cand_k[j]
        a0, a1, a2 = foci[k, 0, 0], foci[k, 0, 1], foci[k, 0, 2]
        b0, b1, b2 = foci[k, 1, 0], foci[k, 1, 1], foci[k, 1, 2]
        L = math.sqrt((b0 - a0) ** 2 + (b1 - a1) ** 2 + (b2 - a2) ** 2)
        p0, p1, p2 = cand_p[j, 0], cand_p[j, 1], cand_p[j, 2]
        r1 = math.sqrt((p0 - a0) ** 2 + (p1 - a1) ** 2 + (p2 - a2) ** 2)
        r2 = math.sqrt((p0 - b0) ** 2 + (p1 - b1) ** 2 + (p2 - b2) ** 2)
        cx = (r1 + r2) / L if L > 0.0 else np.inf
        cxs[j] = cx
        slot = k * n_obstacles + cand_ob[j]
        if best[slot] < 0 or cx < cxs[best[slot]]:
            best[slot] = j
        if cx < min_cx[k]:
            min_cx[k] = cx
    for j in range(m):
        k = cand_k[j]
        bodies[j] = carrier_joint[k]
        cx = cxs[j]
        x1, y1, z1 = foci[k, 0, 0], foci[k, 0, 1], foci[k, 0, 2]
        ax, ay, az = foci[k, 1, 0] - x1, foci[k, 1, 1] - y1, foci[k, 1, 2] - z1
        L = math.sqrt(ax * ax + ay * ay + az * az)
        ox, oy, oz = cand_p[j, 0], cand_p[j, 1], cand_p[j, 2]
        t = 0.0
        if L > 0.0:
            ax, ay, az = ax / L, ay / L, az / L
            t = min(max((ox - x1) * ax + (oy - y1) * ay + (oz - z1) * az, 0.0), L)
        fx, fy, fz = x1 + t * ax, y1 + t * ay, z1 + t * az  # clamped foot: the application point
        points[j, 0], points[j, 1], points[j, 2] = fx, fy, fz
        mag = 0.0
        er_j = er
        if best[k * n_obstacles + cand_ob[j]] == j:
            if relative == ER_APPROACH:
                er_j = approach_er(J, v, support, carrier_joint[k], fx, fy, fz, twists[cand_ob[j]], ox, oy, oz,
                                   vmax)
            elif relative:
                er_j = relative_er(J, v, support, carrier_joint[k], fx, fy, fz, twists[cand_ob[j]], ox, oy, oz,
                                   vmax)
            mag = _magnitude(cx, kp[k], er_j, kf, er_eps)
        row_er[j] = er_j
        mags[j] = mag
        if mag <= 0.0:
            forces[j, 0] = forces[j, 1] = forces[j, 2] = 0.0
            continue
        dx, dy, dz = fx - ox, fy - oy, fz - oz
        n = math.sqrt(dx * dx + dy * dy + dz * dz)
        if n > _EPS_DIR:
            dx, dy, dz = dx / n, dy / n, dz / n
        else:  # P_ob on the segment: the fallbacks of eq (13)
            dx, dy, dz = _fallback_direction(centres[cand_ob[j]], x1, y1, z1, ax, ay, az, L, t)
        if cand_d[j] < 0.0:
            s0, s1, s2 = cand_sep[j, 0], cand_sep[j, 1], cand_sep[j, 2]
            if dx * s0 + dy * s1 + dz * s2 <= 0.0:  # across the axis: push along Coal's separating direction
                dx, dy, dz = s0, s1, s2
        forces[j, 0], forces[j, 1], forces[j, 2] = dx * mag, dy * mag, dz * mag
        sx[k] += dx * mag
        sy[k] += dy * mag
        sz[k] += dz * mag
        in_dmax[k] = True
        if cx < deepest_cx[k]:
            deepest_cx[k] = cx
            deepest_point[k, 0], deepest_point[k, 1], deepest_point[k, 2] = fx, fy, fz
    for k in range(n_ell):
        force_norm[k] = math.sqrt(sx[k] * sx[k] + sy[k] * sy[k] + sz[k] * sz[k])


@njit
def _fallback_direction(c, x1, y1, z1, ax, ay, az, L, t):
    """Direction when P_ob lies on the segment: from the obstacle's centre ``c`` to the segment, else a fixed axis."""
    if c[0] == c[0]:
        # perpendicular from the centre onto the segment
        tc = 0.0
        if L > 0.0:
            tc = min(max((c[0] - x1) * ax + (c[1] - y1) * ay + (c[2] - z1) * az, 0.0), L)
        dx, dy, dz = x1 + tc * ax - c[0], y1 + tc * ay - c[1], z1 + tc * az - c[2]
        n = math.sqrt(dx * dx + dy * dy + dz * dz)
        if n > _EPS_DIR:
            return dx / n, dy / n, dz / n
    # a fixed axis perpendicular to L
    if abs(ax) < 0.9:
        bx, by, bz = 1.0, 0.0, 0.0
    else:
        bx, by, bz = 0.0, 1.0, 0.0
    d = bx * ax + by * ay + bz * az
    bx, by, bz = bx - d * ax, by - d * ay, bz - d * az
    n = math.sqrt(bx * bx + by * by + bz * bz)
    return bx / n, by / n, bz / n


@njit(warm="(f8[::1, :], i1[:, ::1], i8[::1], f8[:, ::1], f8[:, ::1], i1[::1], f8[::1])")
def accumulate_torques(J, support, joints, points, forces, mask, tau):
    """Eq (20)/(21): ``tau += sum_k J_k^T F_k`` over point forces (rows of ``points``/``forces``).

    ``joints[k]`` is the body (joint id) force k acts on; ``mask`` (nv,) 0/1
    limits which joints a force may move when ``mask[0] >= 0`` (eq (24),
    ``support`` reading); pass ``mask[0] = -1`` for none.
    """
    nv = J.shape[1]
    for k in range(joints.shape[0]):
        b = joints[k]
        if b <= 0:
            continue  # a force on the fixed base makes no joint torque
        Fx, Fy, Fz = forces[k, 0], forces[k, 1], forces[k, 2]
        if Fx == 0.0 and Fy == 0.0 and Fz == 0.0:
            continue
        px, py, pz = points[k, 0], points[k, 1], points[k, 2]
        mx, my, mz = py * Fz - pz * Fy, pz * Fx - px * Fz, px * Fy - py * Fx  # p x F
        for i in range(nv):
            if support[b, i] == 0 or (mask[0] >= 0 and mask[i] == 0):
                continue
            tau[i] += J[0, i] * Fx + J[1, i] * Fy + J[2, i] * Fz + J[3, i] * mx + J[4, i] * my + J[5, i] * mz


@njit(warm="(f8[::1], f8[::1], f8[::1], f8[::1], f8[::1], f8[::1], f8[::1], f8[::1], f8, "
            "f8[::1], f8[::1], f8[::1], f8[::1])")
def paper_step(q, v, tau, inertia, damping, stiffness, q_rest, lhs, dt, lower, upper, q_out, v_out):
    """Eq (15) with a diagonal I, one implicit step (see :mod:`vfplan_pin.engine.eq15_dynamics`)."""
    for i in range(q.shape[0]):
        vn = (inertia[i] * v[i] + dt * (tau[i] - stiffness[i] * (q[i] - q_rest[i]))) / lhs[i]
        _store_clamped(i, q[i] + dt * vn, vn, lower, upper, q_out, v_out)


@njit
def _store_clamped(i, qn, vn, lower, upper, q_out, v_out):
    """Joint limits (not in the paper): a joint past its limit stops there, with zero velocity."""
    if qn < lower[i]:
        qn, vn = lower[i], 0.0
    elif qn > upper[i]:
        qn, vn = upper[i], 0.0
    q_out[i] = qn
    v_out[i] = vn


@njit
def _add_point_force(J, support, b, px, py, pz, Fx, Fy, Fz, mask, tau):
    if b <= 0 or (Fx == 0.0 and Fy == 0.0 and Fz == 0.0):
        return
    mx, my, mz = py * Fz - pz * Fy, pz * Fx - px * Fz, px * Fy - py * Fx  # p x F
    for i in range(J.shape[1]):
        if support[b, i] == 0 or (mask[0] >= 0 and mask[i] == 0):
            continue
        tau[i] += J[0, i] * Fx + J[1, i] * Fy + J[2, i] * Fz + J[3, i] * mx + J[4, i] * my + J[5, i] * mz


@njit(warm="(f8[::1, :], i1[:, ::1], i8, f8[::1], f8[::1], i8[::1], f8[:, ::1], f8[:, ::1], b1[::1], i8[::1], "
            "f8[:, ::1], i8, i1[::1], f8[::1])")
def step_torques(J, support, ee_joint, ee, f_att, bodies, points, forces, in_dmin, carrier_joint, deepest_point,
                 cancel_mode, mask, tau):
    """Eqs (20), (21) and (24) of one state in one pass: ``tau = J^T (F_att + F_rep + eq (24))``.

    The attraction at the end-effector, every field force, and eq (24)'s
    second case for each carrier with ``in_dmin``: ``cancel_mode`` 1 (literal)
    puts ``-F_att`` at the carrier's deepest application point, 2 (``support``)
    removes the attraction's torque from the joints carrying a hit carrier, 0
    skips it (see :mod:`vfplan_pin.forces.eq24_dmin_cancellation`, the
    reference).  ``mask`` is a (nv,) work array.
    """
    nv = J.shape[1]
    for i in range(nv):
        tau[i] = 0.0
        mask[i] = 0
    none = np.full(1, -1, np.int8)
    _add_point_force(J, support, ee_joint, ee[0], ee[1], ee[2], f_att[0], f_att[1], f_att[2], none, tau)
    for j in range(bodies.shape[0]):
        _add_point_force(J, support, bodies[j], points[j, 0], points[j, 1], points[j, 2], forces[j, 0],
                         forces[j, 1], forces[j, 2], none, tau)
    if cancel_mode == 0:
        return
    any_hit = False
    for k in range(in_dmin.shape[0]):
        if not in_dmin[k]:
            continue
        any_hit = True
        if cancel_mode == 1:
            _add_point_force(J, support, carrier_joint[k], deepest_point[k, 0], deepest_point[k, 1],
                             deepest_point[k, 2], -f_att[0], -f_att[1], -f_att[2], none, tau)
        else:
            for i in range(nv):
                if support[carrier_joint[k], i]:
                    mask[i] = 1
    if cancel_mode == 2 and any_hit:
        _add_point_force(J, support, ee_joint, ee[0], ee[1], ee[2], -f_att[0], -f_att[1], -f_att[2], mask, tau)


@njit(warm="(f8[:, ::1], f8, f8[::1], f8[::1], f8[::1], f8[::1], f8[::1], f8[::1], f8, "
            "f8[::1], f8[::1], f8[::1], f8[::1])")
def rigid_step(M, scale, extra_diag, q, v, tau, stiffness, q_rest, dt, lower, upper, q_out, v_out):
    """Eq (15) with I = scale M(q), one implicit step (see :mod:`vfplan_pin.engine.eq15_dynamics`).

    Solves ``(s M + dt beta + dt^2 k) qd+ = s M qd + dt (tau - k (q - q_rest))`` by
    Cholesky; only the upper triangle of ``M`` (Pinocchio's CRBA) is read.
    """
    n = q.shape[0]
    A = np.empty((n, n))
    b = np.empty(n)
    for i in range(n):
        for j in range(n):
            A[i, j] = scale * (M[i, j] if i <= j else M[j, i])
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += A[i, j] * v[j]
        b[i] = s + dt * (tau[i] - stiffness[i] * (q[i] - q_rest[i]))
    for i in range(n):
        A[i, i] += extra_diag[i]
    # Cholesky A = L L^T, in place in the lower triangle
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        A[j, j] = math.sqrt(s)
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / A[j, j]
    for i in range(n):  # L y = b
        s = b[i]
        for k in range(i):
            s -= A[i, k] * b[k]
        b[i] = s / A[i, i]
    for i in range(n - 1, -1, -1):  # L^T x = y
        s = b[i]
        for k in range(i + 1, n):
            s -= A[k, i] * b[k]
        b[i] = s / A[i, i]
    for i in range(n):
        _store_clamped(i, q[i] + dt * b[i], b[i], lower, upper, q_out, v_out)
