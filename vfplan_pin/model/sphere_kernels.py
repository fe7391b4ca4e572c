"""Compiled geometry kernels: sphere centres' kinematics, distances to primitives, a state's three-way answer.

The kinematics of sphere centres, point and sphere distances to primitives, and the three-way
validity answer of a state from the fitted spheres (:mod:`vfplan_pin.model.spheres`).

Everything here is numba-compiled (:func:`vfplan_pin._jit.njit`) and works on
plain arrays, built by :class:`vfplan_pin.model.fast_validity.FastValidity`.

**Kinematics** (:func:`forward_kinematics`).  The world placement of joint j
is ``oMi[j] = oMi[parent(j)] * M0[j] * Mj(q)``, with ``M0`` Pinocchio's
``jointPlacements[j]`` and ``Mj`` the joint's own motion: a rotation by q [rad]
about its axis (``RX``, ``RY``, ``RZ`` or an unaligned axis) or a translation by
q [m] along it; joint 0 is the world.  A point fixed on joint j at ``c`` is at
``R[j] c + p[j]`` [m].

**Distances** (``point_*``).  The signed distance [m] from a point to a
solid (negative inside: minus the depth), and the closest point of the solid's
surface (the witness), for a box (half extents), a sphere, a cylinder and a
capsule (radius and half length along local z), in the primitive's pose
``(R, t)``.  A sphere of radius r at ``p`` is ``d(p) - r`` away.  These are
the building blocks the virtual-force loop can reuse for primitive obstacles
(eqs (10)-(14): distances and witness points P_ob).

**The three-way answer** (:func:`classify`) of a state against the pairs that
the collision checker tests (robot geometry against obstacle part; self
pairs), for a clearance ``margin`` [m]:

* ``VALID`` (0): for every pair, the outer spheres of the robot geometry are
  more than ``margin + EPS`` from the obstacle part (or, for a self pair, from
  the other geometry's outer spheres; a mesh-backed self pair may also be
  cleared by the spheres over the meshes' triangles).  The outer spheres
  contain what Coal tests, so Coal finds no pair within ``margin``;
* ``INVALID`` (1): an inner sphere of a robot geometry penetrates a primitive
  obstacle part (or an inner sphere of the other geometry, in a self pair of
  solids) by more than ``EPS``: the solids Coal tests overlap;
* ``UNDECIDED`` (2): neither; the exact Coal query decides.

Tests go from coarse to fine and stop early: a joint's bounding sphere against
an obstacle part, then each geometry's, then its spheres.
"""

from __future__ import annotations

import math

import numpy as np

from vfplan_pin._jit import njit
from vfplan_pin.model import hull_check as hc

__all__ = ["VALID", "INVALID", "UNDECIDED", "EPS", "forward_kinematics", "point_box", "point_sphere",
           "point_cylinder", "point_capsule", "point_part", "classify", "classify_many", "classify_edge",
           "KIND_BOX", "KIND_SPHERE", "KIND_CYLINDER", "KIND_CAPSULE", "KIND_BALLS", "KIND_UNKNOWN"]

VALID, INVALID, UNDECIDED = 0, 1, 2
#: Slack of every sphere decision [m]: above Coal's GJK tolerances, far below any clearance we report.
EPS = 1e-5

# obstacle part kinds
KIND_BOX, KIND_SPHERE, KIND_CYLINDER, KIND_CAPSULE, KIND_BALLS, KIND_UNKNOWN = 0, 1, 2, 3, 4, 5

# joint kinds
J_FIXED, J_RX, J_RY, J_RZ, J_R, J_PX, J_PY, J_PZ, J_P = 0, 1, 2, 3, 4, 5, 6, 7, 8


# ----------------------------------------------------------------------
# kinematics
@njit(group="spheres", inline="always")
def forward_kinematics(q, parent, kind, axis, R0, p0, iq, R, p):
    """World placements ``R[j], p[j]`` of every joint at configuration ``q`` (in place; joint 0: the world).

    Args:
        q: (nq,) configuration [rad, m].
        parent, kind, iq: (nj,) parent joint, joint kind (``J_*``), index of its coordinate in q.
        axis: (nj, 3) unit axis of unaligned joints.
        R0, p0: (nj, 3, 3), (nj, 3) Pinocchio's ``jointPlacements``.
        R, p: (nj, 3, 3), (nj, 3) outputs.
    """
    R[0, :, :] = 0.0
    R[0, 0, 0] = R[0, 1, 1] = R[0, 2, 2] = 1.0
    p[0, :] = 0.0
    Rl = np.empty((3, 3))
    for j in range(1, parent.shape[0]):
        a = parent[j]
        k = kind[j]
        # the joint's frame before its motion: oMi[a] * M0[j]
        for r in range(3):
            for c in range(3):
                Rl[r, c] = R[a, r, 0] * R0[j, 0, c] + R[a, r, 1] * R0[j, 1, c] + R[a, r, 2] * R0[j, 2, c]
        for r in range(3):
            p[j, r] = R[a, r, 0] * p0[j, 0] + R[a, r, 1] * p0[j, 1] + R[a, r, 2] * p0[j, 2] + p[a, r]
        if k == J_FIXED:
            R[j] = Rl
            continue
        x = q[iq[j]]
        if k >= J_PX:  # prismatic: a translation along the axis, the frame's rotation unchanged
            ux, uy, uz = axis[j, 0], axis[j, 1], axis[j, 2]
            if k == J_PX:
                ux, uy, uz = 1.0, 0.0, 0.0
            elif k == J_PY:
                ux, uy, uz = 0.0, 1.0, 0.0
            elif k == J_PZ:
                ux, uy, uz = 0.0, 0.0, 1.0
            for r in range(3):
                p[j, r] += x * (Rl[r, 0] * ux + Rl[r, 1] * uy + Rl[r, 2] * uz)
            R[j] = Rl
            continue
        s, c = math.sin(x), math.cos(x)
        if k == J_RX:
            for r in range(3):
                R[j, r, 0] = Rl[r, 0]
                R[j, r, 1] = Rl[r, 1] * c + Rl[r, 2] * s
                R[j, r, 2] = -Rl[r, 1] * s + Rl[r, 2] * c
        elif k == J_RY:
            for r in range(3):
                R[j, r, 0] = Rl[r, 0] * c - Rl[r, 2] * s
                R[j, r, 1] = Rl[r, 1]
                R[j, r, 2] = Rl[r, 0] * s + Rl[r, 2] * c
        elif k == J_RZ:
            for r in range(3):
                R[j, r, 0] = Rl[r, 0] * c + Rl[r, 1] * s
                R[j, r, 1] = -Rl[r, 0] * s + Rl[r, 1] * c
                R[j, r, 2] = Rl[r, 2]
        else:  # an unaligned axis: Rodrigues
            ux, uy, uz = axis[j, 0], axis[j, 1], axis[j, 2]
            t = 1.0 - c
            M = np.empty((3, 3))
            M[0, 0] = c + t * ux * ux
            M[0, 1] = t * ux * uy - s * uz
            M[0, 2] = t * ux * uz + s * uy
            M[1, 0] = t * ux * uy + s * uz
            M[1, 1] = c + t * uy * uy
            M[1, 2] = t * uy * uz - s * ux
            M[2, 0] = t * ux * uz - s * uy
            M[2, 1] = t * uy * uz + s * ux
            M[2, 2] = c + t * uz * uz
            for r in range(3):
                for cc in range(3):
                    R[j, r, cc] = Rl[r, 0] * M[0, cc] + Rl[r, 1] * M[1, cc] + Rl[r, 2] * M[2, cc]


@njit(group="spheres", inline="always")
def _place(R, p, j, c, out):
    """``out = R[j] c + p[j]``: a point fixed on joint j, in the world [m]."""
    for r in range(3):
        out[r] = R[j, r, 0] * c[0] + R[j, r, 1] * c[1] + R[j, r, 2] * c[2] + p[j, r]


@njit(group="spheres")
def sphere_centres(q, parent, kind, axis, R0, p0, iq, joint_of, local, R, p, out):
    """World centres (n, 3) [m] of points ``local`` (n, 3) fixed on joints ``joint_of`` (n,), at ``q``."""
    forward_kinematics(q, parent, kind, axis, R0, p0, iq, R, p)
    for s in range(local.shape[0]):
        _place(R, p, joint_of[s], local[s], out[s])


# ----------------------------------------------------------------------
# distances from a point to a primitive: signed distance [m] and the closest surface point (witness)
@njit(group="spheres")
def point_box(x, R, t, h, w):
    """Signed distance from ``x`` to the box of half extents ``h`` at ``(R, t)``; ``w``: closest surface point."""
    lx = (x[0] - t[0]) * R[0, 0] + (x[1] - t[1]) * R[1, 0] + (x[2] - t[2]) * R[2, 0]
    ly = (x[0] - t[0]) * R[0, 1] + (x[1] - t[1]) * R[1, 1] + (x[2] - t[2]) * R[2, 1]
    lz = (x[0] - t[0]) * R[0, 2] + (x[1] - t[1]) * R[1, 2] + (x[2] - t[2]) * R[2, 2]
    qx, qy, qz = abs(lx) - h[0], abs(ly) - h[1], abs(lz) - h[2]
    cx, cy, cz = min(max(lx, -h[0]), h[0]), min(max(ly, -h[1]), h[1]), min(max(lz, -h[2]), h[2])
    if qx > 0.0 or qy > 0.0 or qz > 0.0:
        ox, oy, oz = max(qx, 0.0), max(qy, 0.0), max(qz, 0.0)
        d = math.sqrt(ox * ox + oy * oy + oz * oz)
    else:  # inside: the nearest face
        d = max(qx, max(qy, qz))
        if qx >= qy and qx >= qz:
            cx = h[0] if lx >= 0.0 else -h[0]
        elif qy >= qz:
            cy = h[1] if ly >= 0.0 else -h[1]
        else:
            cz = h[2] if lz >= 0.0 else -h[2]
    for r in range(3):
        w[r] = R[r, 0] * cx + R[r, 1] * cy + R[r, 2] * cz + t[r]
    return d


@njit(group="spheres")
def point_sphere(x, t, radius, w):
    """Signed distance from ``x`` to the ball of ``radius`` at ``t``; ``w``: closest surface point."""
    dx, dy, dz = x[0] - t[0], x[1] - t[1], x[2] - t[2]
    n = math.sqrt(dx * dx + dy * dy + dz * dz)
    if n > 0.0:
        w[0], w[1], w[2] = t[0] + radius * dx / n, t[1] + radius * dy / n, t[2] + radius * dz / n
    else:
        w[0], w[1], w[2] = t[0] + radius, t[1], t[2]
    return n - radius


@njit(group="spheres")
def point_cylinder(x, R, t, radius, hl, w):
    """Signed distance from ``x`` to the cylinder (radius, half length ``hl`` along local z) at ``(R, t)``."""
    lx = (x[0] - t[0]) * R[0, 0] + (x[1] - t[1]) * R[1, 0] + (x[2] - t[2]) * R[2, 0]
    ly = (x[0] - t[0]) * R[0, 1] + (x[1] - t[1]) * R[1, 1] + (x[2] - t[2]) * R[2, 1]
    lz = (x[0] - t[0]) * R[0, 2] + (x[1] - t[1]) * R[1, 2] + (x[2] - t[2]) * R[2, 2]
    rho = math.sqrt(lx * lx + ly * ly)
    ux, uy = (lx / rho, ly / rho) if rho > 0.0 else (1.0, 0.0)
    dr, dz = rho - radius, abs(lz) - hl
    if dr > 0.0 or dz > 0.0:
        a, b = max(dr, 0.0), max(dz, 0.0)
        d = math.sqrt(a * a + b * b)
        cr, cz = min(rho, radius), min(max(lz, -hl), hl)
    elif dr >= dz:  # inside, nearer the side
        d = dr
        cr, cz = radius, lz
    else:  # inside, nearer a cap
        d = dz
        cr, cz = rho, hl if lz >= 0.0 else -hl
    cx, cy = cr * ux, cr * uy
    for r in range(3):
        w[r] = R[r, 0] * cx + R[r, 1] * cy + R[r, 2] * cz + t[r]
    return d


@njit(group="spheres")
def point_capsule(x, R, t, radius, hl, w):
    """Signed distance from ``x`` to the capsule (radius, segment of half length ``hl`` along local z)."""
    lz = (x[0] - t[0]) * R[0, 2] + (x[1] - t[1]) * R[1, 2] + (x[2] - t[2]) * R[2, 2]
    z = min(max(lz, -hl), hl)
    a = np.empty(3)
    for r in range(3):
        a[r] = t[r] + R[r, 2] * z
    return point_sphere(x, a, radius, w)


@njit(group="spheres")
def _balls_bound(x, thr, b0, b1, bc, br):
    """A lower bound of the distance from ``x`` to a geometry covered by balls ``b0:b1`` (early: <= thr)."""
    best = np.inf
    for b in range(b0, b1):
        dx, dy, dz = x[0] - bc[b, 0], x[1] - bc[b, 1], x[2] - bc[b, 2]
        d = math.sqrt(dx * dx + dy * dy + dz * dz) - br[b]
        if d < best:
            best = d
            if best <= thr:
                return best
    return best


@njit(group="spheres")
def point_part(x, o, pk, pR, pt, pp, pb, bc, br, thr, w):
    """Signed distance [m] from ``x`` to obstacle part ``o`` (a lower bound for ball-covered parts).

    Exact for primitives (kinds box, sphere, cylinder, capsule); for meshes and point clouds (``KIND_BALLS``)
    the distance to the balls covering them, early once at most ``thr``; ``-inf`` for a kind unknown here.
    """
    k = pk[o]
    if k == KIND_BOX:
        return point_box(x, pR[o], pt[o], pp[o], w)
    if k == KIND_SPHERE:
        return point_sphere(x, pt[o], pp[o, 0], w)
    if k == KIND_CYLINDER:
        return point_cylinder(x, pR[o], pt[o], pp[o, 0], pp[o, 1], w)
    if k == KIND_CAPSULE:
        return point_capsule(x, pR[o], pt[o], pp[o, 0], pp[o, 1], w)
    if k == KIND_BALLS:
        return _balls_bound(x, thr, pb[o, 0], pb[o, 1], bc, br)
    return -np.inf


# ----------------------------------------------------------------------
# the three-way answer, on two flat buffers (one numba dispatch costs ~1 us for a few arrays, ~4 us for a
# tuple of twenty): ``F`` (float64) and ``Ib`` (int64); ``Ib[:N_HEADER]`` holds the offset of every segment,
# then the sizes.  :class:`vfplan_pin.model.fast_validity.FastValidity` lays them out.
SEGMENTS_F = ("R0", "p0", "axis", "sph_c", "sph_r", "sph_i", "pR", "pt", "pp", "pball", "bc", "br",
              "R", "p", "world", "w", "q")
SEGMENTS_I = ("parent", "kind", "iq", "sph_joint", "sph_child", "g_solid", "g_surf", "g_ball", "body_ball",
              "body_geoms", "body_order", "pk", "pb", "active", "body_active", "self_pairs", "stamp", "tick", "cand")
SIZES = ("nj", "ns", "ng", "np", "nb", "nsp", "nq")
N_HEADER = len(SEGMENTS_F) + len(SEGMENTS_I) + len(SIZES)
_F = {n: i for i, n in enumerate(SEGMENTS_F)}
_I = {n: len(SEGMENTS_F) + i for i, n in enumerate(SEGMENTS_I)}
_S = {n: len(SEGMENTS_F) + len(SEGMENTS_I) + i for i, n in enumerate(SIZES)}
# header slots as plain constants (numba folds them)
(F_R0, F_P0, F_AXIS, F_SPH_C, F_SPH_R, F_SPH_I, F_PR, F_PT, F_PP, F_PBALL, F_BC, F_BR, F_R, F_P, F_WORLD, F_W,
 F_Q) = range(len(SEGMENTS_F))
(I_PARENT, I_KIND, I_IQ, I_SPH_JOINT, I_SPH_CHILD, I_G_SOLID, I_G_SURF, I_G_BALL, I_BODY_BALL, I_BODY_GEOMS,
 I_BODY_ORDER, I_PK, I_PB, I_ACTIVE, I_BODY_ACTIVE, I_SELF_PAIRS, I_STAMP, I_TICK, I_CAND) = range(len(SEGMENTS_F),
                                                                                           len(SEGMENTS_F)
                                                                                           + len(SEGMENTS_I))
S_NJ, S_NS, S_NG, S_NP, S_NB, S_NSP, S_NQ = range(len(SEGMENTS_F) + len(SEGMENTS_I), N_HEADER)


@njit(group="spheres", inline="always")
def _fv(F, Ib, slot, n):
    o = Ib[slot]
    return F[o:o + n]


@njit(group="spheres", inline="always")
def _iv(Ib, slot, n):
    o = Ib[slot]
    return Ib[o:o + n]


@njit(group="spheres", inline="always")
def _group(s0, s1, stamp, t, R, p, sph_joint, sph_c, world):
    """Make ``world[s0:s1]`` the world centres of spheres ``s0:s1`` at this state (once: ``stamp[s0] == t``)."""
    if stamp[s0] == t:
        return
    stamp[s0] = t
    for s in range(s0, s1):
        j = sph_joint[s]
        cx, cy, cz = sph_c[s, 0], sph_c[s, 1], sph_c[s, 2]
        world[s, 0] = R[j, 0, 0] * cx + R[j, 0, 1] * cy + R[j, 0, 2] * cz + p[j, 0]
        world[s, 1] = R[j, 1, 0] * cx + R[j, 1, 1] * cy + R[j, 1, 2] * cz + p[j, 1]
        world[s, 2] = R[j, 2, 0] * cx + R[j, 2, 1] * cy + R[j, 2, 2] * cz + p[j, 2]


@njit(group="spheres", inline="always")
def _d2(world, a, b):
    """Squared distance between the world centres of spheres ``a`` and ``b`` [m^2]."""
    dx, dy, dz = world[a, 0] - world[b, 0], world[a, 1] - world[b, 1], world[a, 2] - world[b, 2]
    return dx * dx + dy * dy + dz * dz


@njit(group="spheres", inline="always")
def _apart(world, a, b, r):
    """Are spheres' centres ``a``, ``b`` more than ``r`` apart (``r`` may be negative)?"""
    return r < 0.0 or _d2(world, a, b) > r * r


@njit(group="spheres", inline="always")
def _overlap(world, a, b, r):
    """Are the centres less than ``r`` apart?"""
    return r > 0.0 and _d2(world, a, b) < r * r


@njit(group="spheres", inline="always")
def _part_sd(x, y, z, o, pk, pR, pt, pp, pb, bc, br, thr):
    """Signed distance [m] from point (x, y, z) to obstacle part ``o``, scalar form of :func:`point_part`."""
    k = pk[o]
    dx, dy, dz = x - pt[o, 0], y - pt[o, 1], z - pt[o, 2]
    if k == KIND_SPHERE:
        return math.sqrt(dx * dx + dy * dy + dz * dz) - pp[o, 0]
    if k == KIND_BALLS:
        best = np.inf
        for b in range(pb[o, 0], pb[o, 1]):
            ex, ey, ez = x - bc[b, 0], y - bc[b, 1], z - bc[b, 2]
            d = math.sqrt(ex * ex + ey * ey + ez * ez) - br[b]
            if d < best:
                best = d
                if best <= thr:
                    return best
        return best
    if k == KIND_UNKNOWN:
        return -np.inf
    lx = dx * pR[o, 0, 0] + dy * pR[o, 1, 0] + dz * pR[o, 2, 0]
    ly = dx * pR[o, 0, 1] + dy * pR[o, 1, 1] + dz * pR[o, 2, 1]
    lz = dx * pR[o, 0, 2] + dy * pR[o, 1, 2] + dz * pR[o, 2, 2]
    if k == KIND_BOX:
        qx, qy, qz = abs(lx) - pp[o, 0], abs(ly) - pp[o, 1], abs(lz) - pp[o, 2]
        if qx > 0.0 or qy > 0.0 or qz > 0.0:
            ox, oy, oz = max(qx, 0.0), max(qy, 0.0), max(qz, 0.0)
            return math.sqrt(ox * ox + oy * oy + oz * oz)
        return max(qx, max(qy, qz))
    if k == KIND_CYLINDER:
        dr, dzz = math.sqrt(lx * lx + ly * ly) - pp[o, 0], abs(lz) - pp[o, 1]
        if dr > 0.0 or dzz > 0.0:
            a, b = max(dr, 0.0), max(dzz, 0.0)
            return math.sqrt(a * a + b * b)
        return max(dr, dzz)
    # capsule
    zz = min(max(lz, -pp[o, 1]), pp[o, 1])
    return math.sqrt(lx * lx + ly * ly + (lz - zz) * (lz - zz)) - pp[o, 0]


@njit(group="spheres")
def _trees(a0, a1, b0, b1, sa, sb, gap, inner, stamp, t, R, p, sph_joint, sph_c, sph_r, sph_i, sph_child, world,
           cand):
    """Two sphere trees against each other: valid, invalid or undecided.

    Coarse ranges ``a0:a1`` and ``b0:b1``; ``sa, sb``: their bounding balls.  ``VALID`` (every fine
    pair more than ``gap`` apart), ``INVALID`` (``inner``: two inner spheres overlap by more than
    :data:`EPS`), else ``UNDECIDED``.  ``cand``: scratch of at least ``b1 - b0`` ints.
    """
    _group(b0, b1, stamp, t, R, p, sph_joint, sph_c, world)
    nc = 0
    for kb in range(b0, b1):  # the second tree's coarse spheres near the first's bounding ball
        if not _apart(world, kb, sa, sph_r[kb] + sph_r[sa] + gap):
            cand[nc] = kb
            nc += 1
    if nc == 0:
        return VALID
    _group(a0, a1, stamp, t, R, p, sph_joint, sph_c, world)
    res = VALID
    for ka in range(a0, a1):
        if _apart(world, ka, sb, sph_r[ka] + sph_r[sb] + gap):
            continue
        for ci in range(nc):
            kb = cand[ci]
            if _apart(world, ka, kb, sph_r[ka] + sph_r[kb] + gap):
                continue
            if inner and _overlap(world, ka, kb, sph_i[ka] + sph_i[kb] - EPS):
                return INVALID
            fa0, fa1, fb0, fb1 = sph_child[ka, 0], sph_child[ka, 1], sph_child[kb, 0], sph_child[kb, 1]
            _group(fa0, fa1, stamp, t, R, p, sph_joint, sph_c, world)
            _group(fb0, fb1, stamp, t, R, p, sph_joint, sph_c, world)
            for fa in range(fa0, fa1):
                if _apart(world, fa, kb, sph_r[fa] + sph_r[kb] + gap):
                    continue
                for fb in range(fb0, fb1):
                    if _apart(world, fa, fb, sph_r[fa] + sph_r[fb] + gap):
                        continue
                    if not inner:
                        return UNDECIDED  # nothing more to learn
                    if _overlap(world, fa, fb, sph_i[fa] + sph_i[fb] - EPS):
                        return INVALID
                    res = UNDECIDED
    return res


@njit(group="spheres")
def _unpack(F, Ib):
    """Views of every segment of the buffers, once per batch (each view costs some 20 ns)."""
    nj, ns, ng, n_parts, nb, nsp = Ib[S_NJ], Ib[S_NS], Ib[S_NG], Ib[S_NP], Ib[S_NB], Ib[S_NSP]
    parent, kind, iq = _iv(Ib, I_PARENT, nj), _iv(Ib, I_KIND, nj), _iv(Ib, I_IQ, nj)
    R0, p0 = _fv(F, Ib, F_R0, nj * 9).reshape((nj, 3, 3)), _fv(F, Ib, F_P0, nj * 3).reshape((nj, 3))
    axis = _fv(F, Ib, F_AXIS, nj * 3).reshape((nj, 3))
    sph_c, sph_r, sph_i = _fv(F, Ib, F_SPH_C, ns * 3).reshape((ns, 3)), _fv(F, Ib, F_SPH_R, ns), _fv(F, Ib, F_SPH_I, ns)
    sph_joint, sph_child = _iv(Ib, I_SPH_JOINT, ns), _iv(Ib, I_SPH_CHILD, ns * 2).reshape((ns, 2))
    g_solid, g_surf = _iv(Ib, I_G_SOLID, ng * 2).reshape((ng, 2)), _iv(Ib, I_G_SURF, ng * 2).reshape((ng, 2))
    g_ball, body_ball = _iv(Ib, I_G_BALL, ng), _iv(Ib, I_BODY_BALL, nj)
    body_geoms, body_order = _iv(Ib, I_BODY_GEOMS, nj * 2).reshape((nj, 2)), _iv(Ib, I_BODY_ORDER, ng)
    pk, pb = _iv(Ib, I_PK, n_parts), _iv(Ib, I_PB, n_parts * 2).reshape((n_parts, 2))
    pR, pt = _fv(F, Ib, F_PR, n_parts * 9).reshape((n_parts, 3, 3)), _fv(F, Ib, F_PT, n_parts * 3).reshape((n_parts, 3))
    pp = _fv(F, Ib, F_PP, n_parts * 3).reshape((n_parts, 3))
    pball = _fv(F, Ib, F_PBALL, n_parts * 4).reshape((n_parts, 4))
    bc, br = _fv(F, Ib, F_BC, nb * 3).reshape((nb, 3)), _fv(F, Ib, F_BR, nb)
    active = _iv(Ib, I_ACTIVE, ng * n_parts).reshape((ng, n_parts))
    body_active = _iv(Ib, I_BODY_ACTIVE, nj * n_parts).reshape((nj, n_parts))
    self_pairs = _iv(Ib, I_SELF_PAIRS, nsp * 3).reshape((nsp, 3))
    R, p = _fv(F, Ib, F_R, nj * 9).reshape((nj, 3, 3)), _fv(F, Ib, F_P, nj * 3).reshape((nj, 3))
    world = _fv(F, Ib, F_WORLD, ns * 3).reshape((ns, 3))
    stamp, tick, cand = _iv(Ib, I_STAMP, ns), _iv(Ib, I_TICK, 1), _iv(Ib, I_CAND, ns)
    return (nj, ns, ng, n_parts, nb, nsp, parent, kind, iq, R0, p0, axis, sph_c, sph_r, sph_i, sph_joint,
            sph_child, g_solid, g_surf, g_ball, body_ball, body_geoms, body_order, pk, pb, pR, pt, pp, pball,
            bc, br, active, body_active, self_pairs, R, p, world, stamp, tick, cand)


@njit(group="spheres", warm="(f8[::1], f8, b1, f8[::1], i8[::1], f8[::1], i8[::1])")
def classify(q, margin, scene_only, F, Ib, HF, HI):
    """The three-way answer (``VALID``, ``INVALID``, ``UNDECIDED``) of configuration ``q`` [rad].

    Args:
        q: (nq,) configuration.
        margin: Clearance required of a valid state [m] (0: no contact).
        scene_only: Leave the self pairs out.
        F, Ib: The buffers (see the segment names above): kinematics, spheres (coarse ones hold the range of
            their fine children, ``sph_child``), per geometry its solid and surface trees (coarse ranges)
            and bounding ball, per joint the ball over its geometries, the obstacle parts, the pairs.
    """
    return _classify(q, margin, scene_only, _unpack(F, Ib), hc.unpack(HF, HI))


@njit(group="spheres")
def _classify(q, margin, scene_only, U, H):  # noqa: C901 (one compiled pass over the pairs: a call per step costs)
    """:func:`classify` on the unpacked buffers ``U`` (:func:`_unpack`) and the exact tier's ``H``.

    A pair the spheres leave undecided is noted (:func:`vfplan_pin.model.hull_check.record`) and measured
    on the shapes at the end (:func:`~vfplan_pin.model.hull_check.decide_recorded`); ``undecided`` is set
    only by a pair that cannot be measured there (a mesh, a cylinder, an unfitted geometry on a
    non-convex shape), after which only proofs of contact are looked for, as before.
    """
    (nj, ns, ng, n_parts, nb, nsp, parent, kind, iq, R0, p0, axis, sph_c, sph_r, sph_i, sph_joint, sph_child,
     g_solid, g_surf, g_ball, body_ball, body_geoms, body_order, pk, pb, pR, pt, pp, pball, bc, br, active,
     body_active, self_pairs, R, p, world, stamp, tick, cand) = U
    tick[0] += 1
    t = tick[0]
    forward_kinematics(q, parent, kind, axis, R0, p0, iq, R, p)
    # every bounding ball (geometries', then joints'), at once: they are the last spheres
    _group(g_ball[0], ns, stamp, t, R, p, sph_joint, sph_c, world)
    gap = margin + EPS
    undecided = False
    n_rec = 0  # pairs noted for the exact tier
    n_robot = H[0]
    for j in range(nj):
        bs = body_ball[j]
        if bs < 0:
            continue
        bx, by, bz = world[bs, 0], world[bs, 1], world[bs, 2]
        brad = sph_r[bs] + gap
        for o in range(n_parts):
            if body_active[j, o] == 0:
                continue
            ex, ey, ez = bx - pball[o, 0], by - pball[o, 1], bz - pball[o, 2]
            rr = brad + pball[o, 3]
            if ex * ex + ey * ey + ez * ez > rr * rr:
                continue
            inner_ok = pk[o] <= KIND_CAPSULE
            if undecided and not inner_ok:
                continue  # only a proven collision can change the answer now
            if _part_sd(bx, by, bz, o, pk, pR, pt, pp, pb, bc, br, brad) > brad:
                continue
            for gi in range(body_geoms[j, 0], body_geoms[j, 1]):
                g = body_order[gi]
                if active[g, o] == 0:
                    continue
                gs = g_ball[g]
                thr = sph_r[gs] + gap
                if _part_sd(world[gs, 0], world[gs, 1], world[gs, 2], o, pk, pR, pt, pp, pb, bc, br, thr) > thr:
                    continue
                k0, k1 = g_solid[g, 0], g_solid[g, 1]
                slot = g * n_parts + o
                if k1 <= k0:  # not fitted: the shape itself, or Coal
                    n_rec = hc.record(H, n_rec, slot, g, n_robot + o) if n_rec >= 0 else n_rec
                    undecided = undecided or n_rec < 0
                    continue
                pending = False
                _group(k0, k1, stamp, t, R, p, sph_joint, sph_c, world)
                for k in range(k0, k1):
                    thr = sph_r[k] + gap
                    d = _part_sd(world[k, 0], world[k, 1], world[k, 2], o, pk, pR, pt, pp, pb, bc, br, thr)
                    if d > thr:
                        continue
                    if inner_ok and d < sph_i[k] - EPS:
                        return INVALID
                    f0, f1 = sph_child[k, 0], sph_child[k, 1]
                    _group(f0, f1, stamp, t, R, p, sph_joint, sph_c, world)
                    for f in range(f0, f1):
                        thr = sph_r[f] + gap
                        e = _part_sd(world[f, 0], world[f, 1], world[f, 2], o, pk, pR, pt, pp, pb, bc, br, thr)
                        if e > thr:
                            continue
                        if inner_ok and e < sph_i[f] - EPS:
                            return INVALID
                        pending = True
                if pending:  # the spheres leave (g, o) undecided: the shapes themselves, or Coal
                    n_rec = hc.record(H, n_rec, slot, g, n_robot + o) if n_rec >= 0 else n_rec
                    undecided = undecided or n_rec < 0
    if scene_only:
        return _settle(H, n_rec, self_pairs, margin, R, p, undecided)
    for k in range(nsp):
        a, b, mesh = self_pairs[k, 0], self_pairs[k, 1], self_pairs[k, 2]
        if undecided and mesh:
            continue  # no proven collision from a mesh-backed pair: the answer stays undecided
        sa, sb = g_ball[a], g_ball[b]
        if _apart(world, sa, sb, sph_r[sa] + sph_r[sb] + gap):
            continue
        slot = n_robot * n_parts + k
        if g_solid[a, 1] <= g_solid[a, 0] or g_solid[b, 1] <= g_solid[b, 0]:
            n_rec = hc.record(H, n_rec, slot, a, b) if n_rec >= 0 else n_rec
            undecided = undecided or n_rec < 0
            continue
        r = _trees(g_solid[a, 0], g_solid[a, 1], g_solid[b, 0], g_solid[b, 1], sa, sb, gap, mesh == 0, stamp, t,
                   R, p, sph_joint, sph_c, sph_r, sph_i, sph_child, world, cand)
        if r == INVALID:
            return INVALID
        if r == VALID:
            continue
        if mesh:
            # Coal decides a mesh-backed pair on the meshes when the hulls touch: the spheres over the
            # triangles (the solid's, for a primitive side) may clear it
            a0, a1 = (g_surf[a, 0], g_surf[a, 1]) if g_surf[a, 1] > g_surf[a, 0] else (g_solid[a, 0], g_solid[a, 1])
            b0, b1 = (g_surf[b, 0], g_surf[b, 1]) if g_surf[b, 1] > g_surf[b, 0] else (g_solid[b, 0], g_solid[b, 1])
            if _trees(a0, a1, b0, b1, sa, sb, gap, False, stamp, t, R, p, sph_joint, sph_c, sph_r, sph_i, sph_child,
                      world, cand) == VALID:
                continue
        n_rec = hc.record(H, n_rec, slot, a, b) if n_rec >= 0 else n_rec
        undecided = undecided or n_rec < 0
    return _settle(H, n_rec, self_pairs, margin, R, p, undecided)


@njit(group="spheres", inline="always")
def _settle(H, n_rec, self_pairs, margin, R, p, undecided):
    """The answer once the spheres are done: the noted pairs measured on the shapes (none noted: as it is)."""
    if n_rec <= 0:
        return UNDECIDED if undecided else VALID
    return hc.decide_recorded(H, n_rec, self_pairs, margin, R, p, undecided)


@njit(group="spheres", warm="(f8[:, ::1], f8, b1, f8[::1], i8[::1], f8[::1], i8[::1], i8[::1], b1)")
def classify_many(Q, margin, scene_only, F, Ib, HF, HI, out, stop_at_invalid):
    """:func:`classify` for every row of ``Q`` (n, nq) into ``out`` (n,); returns the rows done.

    With ``stop_at_invalid``, stops after the first ``INVALID`` row (the rest of ``out`` is untouched).
    """
    U = _unpack(F, Ib)
    H = hc.unpack(HF, HI)
    for i in range(Q.shape[0]):
        out[i] = _classify(Q[i], margin, scene_only, U, H)
        if stop_at_invalid and out[i] == INVALID:
            return i + 1
    return Q.shape[0]


@njit(group="spheres", warm="(f8[::1], f8[::1], i8, i8[::1], i8, f8, f8[::1], i8[::1], f8[::1], i8[::1])")
def classify_edge(q1, q2, nd, order, start, margin, F, Ib, HF, HI):
    """Scan the states OMPL's discrete motion check tests on the edge ``q1 -> q2``: the first not proven free.

    The states are ``q1 + (q2 - q1) * (i / nd)`` for ``i = 1 .. nd - 1`` and ``q2`` itself (OMPL's
    ``DiscreteMotionValidator``; ``q1`` is valid by assumption), taken in ``order`` (a permutation of
    ``1 .. nd``: OMPL's own) from position ``start``.  Returns ``-1`` when every one is ``VALID``, else
    ``2 k + 1`` when the state at position k is ``INVALID`` and ``2 k`` when it is ``UNDECIDED`` (the caller
    asks Coal about it and goes on from ``k + 1``): the states are decided in OMPL's order, with its early
    exit.
    """
    q = _fv(F, Ib, F_Q, q1.shape[0])
    U = _unpack(F, Ib)
    H = hc.unpack(HF, HI)
    for k in range(start, order.shape[0]):
        i = order[k]
        if i == nd:
            q[:] = q2
        else:
            f = i / nd
            for c in range(q1.shape[0]):
                q[c] = q1[c] + (q2[c] - q1[c]) * f
        r = _classify(q, margin, False, U, H)
        if r != VALID:
            return 2 * k + (1 if r == INVALID else 0)
    return -1


@njit(group="spheres", warm="(f8[:, ::1], i8, i8, f8, f8[::1], i8[::1], f8[::1], i8[::1])")
def first_unproven(Q, start, end, margin, F, Ib, HF, HI):
    """Scan the rows of ``Q`` (n, nq) from ``start`` up to ``end`` (excluded), in order: the first not proven free.

    Returns ``-1`` when every one is ``VALID``, else ``2 i + 1`` when row i is ``INVALID`` and ``2 i`` when
    it is ``UNDECIDED`` (the caller asks Coal about it and goes on from ``i + 1``): a path's states are
    decided in order, up to its first collision, and no further.
    """
    U = _unpack(F, Ib)
    H = hc.unpack(HF, HI)
    for i in range(start, end):
        r = _classify(Q[i], margin, False, U, H)
        if r != VALID:
            return 2 * i + (1 if r == INVALID else 0)
    return -1


@njit(group="spheres", warm="(f8[::1], f8[::1], i8, f8, f8[::1], i8[::1], f8[::1], i8[::1])")
def first_unproven_piece(qa, qb, n_sub, piece, F, Ib, HF, HI):
    """The first of the ``n_sub`` equal pieces of the motion ``qa -> qb`` whose end is not proven free (1-based).

    A piece's end is ``qa + s ((qb - qa) / n_sub)`` (``qb`` for the last), classified at margin ``piece``
    [m] (how far any point moves along a piece: its end clear by that much proves the whole piece free,
    :meth:`~vfplan_pin.model.collision.CollisionChecker.segment_in_collision`).  Returns 0 when every
    piece is proven free.
    """
    q = _fv(F, Ib, F_Q, qa.shape[0])
    U = _unpack(F, Ib)
    H = hc.unpack(HF, HI)
    for s in range(1, n_sub + 1):
        if s == n_sub:
            q[:] = qb
        else:
            for c in range(qa.shape[0]):
                q[c] = qa[c] + s * ((qb[c] - qa[c]) / n_sub)
        if _classify(q, piece, False, U, H) != VALID:
            return s
    return 0
