"""Distances between convex shapes in one compiled call: GJK on the shapes' cores, Coal for the rest.

The safety layer's dampers need, for each pair of shapes in range, the distance and
its witness points.  Asking Coal pair by pair costs a Python call and the reading of
its result (about 7-10 us a pair in the online cycle, for a 2-3 us query).  Here the
pairs of shapes whose geometry is a convex polytope, a box, a sphere or a capsule are
measured together in one compiled pass:

* each shape is a *core* (a polytope given by its vertices, a box, a point, a segment)
  inflated by a radius (0, or the sphere's or the capsule's radius);
* the distance between two cores is found by the GJK algorithm (Gilbert, Johnson and
  Keerthi 1988: the point of the cores' Minkowski difference nearest the origin, by
  support points and the closest point of a simplex of at most four of them; here the
  closest point of the simplex is found as in Johnson's distance sub-algorithm, over
  every face of the simplex, the nearest one whose barycentric coordinates are
  positive), warm-started from the pair's last direction (the shapes move little
  between two control cycles);
* the distance is the cores' less the two radii, and the witness points are moved by the
  radii along the normal.

GJK stops when the gap between its upper bound ``|v|`` and its lower bound
``v . w / |v|`` is below :data:`GAP_M` (the cores are polytopes: it ends in finitely
many steps).  A pair is left to Coal (:data:`COAL`) when its shapes are of another kind,
when the shapes touch or overlap (the distance is at most :data:`TOUCH_M`: Coal's
signed distance and normal are needed there) or when GJK does not end within
:data:`MAX_ITERATIONS`.  ``tests/test_gjk.py`` checks the distances and witness
points against Coal's on the robots' links and the scene's shapes.
"""

from __future__ import annotations

import math

import coal
import numpy as np

from vfplan_pin._jit import njit

__all__ = ["ShapeTable", "pair_distances", "place_shapes", "K_NONE", "K_POLYTOPE", "K_BOX",
           "K_POINT", "K_SEGMENT", "OK", "COAL", "GAP_M", "TOUCH_M", "MAX_ITERATIONS"]

#: Shape kinds: left to Coal, a convex polytope (its vertices), a box (half sides), a point (a sphere's
#: centre), a segment along the local z axis (a capsule's, half length).
K_NONE, K_POLYTOPE, K_BOX, K_POINT, K_SEGMENT = -1, 0, 1, 2, 3
#: A pair's status: measured here, or to be asked of Coal.
OK, COAL = 0, 1
#: GJK's stopping gap between its upper and lower bounds of the cores' distance [m].
GAP_M = 1e-9
#: At or below this distance [m] a pair is left to Coal (touching or overlapping shapes).
TOUCH_M = 1e-5
#: Most GJK iterations before a pair is left to Coal.
MAX_ITERATIONS = 64


class ShapeTable:
    """The shapes of Coal geometries ``shapes`` as the compiled kernels read them (Box, Sphere, Capsule, Convex).

    Attributes:
        kind: (n,) :data:`K_POLYTOPE`, :data:`K_BOX`, :data:`K_POINT`, :data:`K_SEGMENT` or :data:`K_NONE`.
        vrange: (n, 2) a polytope's rows of ``vertices``.
        size: (n, 3) a box's half sides, a segment's half length (first entry) [m].
        radius: (n,) the core's inflation [m] (a sphere's or a capsule's radius, else 0).
        vertices: (v, 3) the polytopes' vertices in their shapes' frames [m].
        centre: (n, 3) a point inside each core, in its shape's frame [m] (GJK's first direction).
        adjacency, neighbours: the polytopes' vertex graph (Coal's ``neighbors``; a vertex v's are
            ``neighbours[adjacency[v]:adjacency[v + 1]]``, rows of ``vertices``): the support point is
            found by climbing it from the pair's last one (a vertex no neighbour of which is further
            along a direction is the furthest of a convex polytope); empty for a polytope without it.
    """

    def __init__(self, shapes: list):
        n = len(shapes)
        self.kind = np.full(n, K_NONE, dtype=np.int64)
        self.vrange = np.zeros((n, 2), dtype=np.int64)
        self.size = np.zeros((n, 3))
        self.radius = np.zeros(n)
        self.centre = np.zeros((n, 3))
        verts: list[np.ndarray] = []
        adj: list[int] = [0]
        nbs: list[int] = []
        nv = 0
        for i, g in enumerate(shapes):
            swept = float(g.getSweptSphereRadius()) if hasattr(g, "getSweptSphereRadius") else 0.0
            if swept != 0.0:
                continue
            if isinstance(g, coal.Box):
                self.kind[i] = K_BOX
                self.size[i] = np.asarray(g.halfSide, float)
            elif isinstance(g, coal.Sphere):
                self.kind[i] = K_POINT
                self.radius[i] = float(g.radius)
            elif isinstance(g, coal.Capsule):
                self.kind[i] = K_SEGMENT
                self.size[i, 0] = float(g.halfLength)
                self.radius[i] = float(g.radius)
            elif isinstance(g, coal.ConvexBase) and g.num_points > 0:
                v = np.asarray(g.points(), float).reshape(-1, 3)
                self.kind[i] = K_POLYTOPE
                self.vrange[i] = (nv, nv + len(v))
                self.centre[i] = v.mean(axis=0)
                verts.append(v)
                graph = [list(g.neighbors(k)) for k in range(len(v))]
                if any(len(x) == 0 for x in graph):
                    graph = [[] for _ in range(len(v))]  # no graph: every vertex is tried
                for x in graph:
                    nbs.extend(int(u) + nv for u in x)
                    adj.append(len(nbs))
                nv += len(v)
        self.vertices = np.vstack(verts) if verts else np.zeros((0, 3))
        self.adjacency = np.array(adj, dtype=np.int64)
        self.neighbours = np.array(nbs, dtype=np.int64)


@njit(warm="(i8[::1], f8[:, :, ::1], f8[:, ::1], i8[::1], f8[:, :, ::1], f8[:, ::1], f8[:, :, ::1], f8[:, ::1])")
def place_shapes(index, R_local, t_local, joint, R_joint, p_joint, R_world, t_world):
    """World placements of shapes ``index`` on joints: ``R_world = R_joint R_local``, ``t = R_joint t_local + p``."""
    for k in range(index.shape[0]):
        s = index[k]
        j = joint[k]
        for r in range(3):
            for c in range(3):
                R_world[s, r, c] = (R_joint[j, r, 0] * R_local[k, 0, c] + R_joint[j, r, 1] * R_local[k, 1, c]
                                    + R_joint[j, r, 2] * R_local[k, 2, c])
            t_world[s, r] = (R_joint[j, r, 0] * t_local[k, 0] + R_joint[j, r, 1] * t_local[k, 1]
                             + R_joint[j, r, 2] * t_local[k, 2] + p_joint[j, r])


@njit(inline="always")
def _support(s, dx, dy, dz, kind, vrange, size, vertices, adjacency, neighbours, R, t, out, hint, hp, hs):
    """The point of shape ``s``'s core furthest along (dx, dy, dz), in the world, into ``out``.

    A polytope's vertex is climbed to from ``hint[hp, hs]`` (a row of ``vertices``, or -1), and left there.
    """
    # the direction in the shape's frame
    lx = R[s, 0, 0] * dx + R[s, 1, 0] * dy + R[s, 2, 0] * dz
    ly = R[s, 0, 1] * dx + R[s, 1, 1] * dy + R[s, 2, 1] * dz
    lz = R[s, 0, 2] * dx + R[s, 1, 2] * dy + R[s, 2, 2] * dz
    k = kind[s]
    px = py = pz = 0.0
    if k == K_POLYTOPE:
        v0, v1 = vrange[s, 0], vrange[s, 1]
        h = hint[hp, hs]
        if adjacency[v0 + 1] > adjacency[v0]:  # climb the vertex graph
            if h < v0 or h >= v1:
                h = v0
            best = lx * vertices[h, 0] + ly * vertices[h, 1] + lz * vertices[h, 2]
            moved = True
            while moved:
                moved = False
                for a in range(adjacency[h], adjacency[h + 1]):
                    u = neighbours[a]
                    e = lx * vertices[u, 0] + ly * vertices[u, 1] + lz * vertices[u, 2]
                    if e > best:
                        best = e
                        h = u
                        moved = True
        else:
            best = -np.inf
            for v in range(v0, v1):
                e = lx * vertices[v, 0] + ly * vertices[v, 1] + lz * vertices[v, 2]
                if e > best:
                    best = e
                    h = v
        hint[hp, hs] = h
        px, py, pz = vertices[h, 0], vertices[h, 1], vertices[h, 2]
    elif k == K_BOX:
        px = size[s, 0] if lx >= 0.0 else -size[s, 0]
        py = size[s, 1] if ly >= 0.0 else -size[s, 1]
        pz = size[s, 2] if lz >= 0.0 else -size[s, 2]
    elif k == K_SEGMENT:
        pz = size[s, 0] if lz >= 0.0 else -size[s, 0]
    for r in range(3):
        out[r] = R[s, r, 0] * px + R[s, r, 1] * py + R[s, r, 2] * pz + t[s, r]


@njit(inline="always")
def _affine_weights(W, idx, m, mu, e, g, b):
    """Weights ``mu`` (m - 1) of the point of the affine hull of ``W[idx[:m]]`` nearest the origin.

    The point is ``W[idx[0]] + sum_j mu_j (W[idx[j + 1]] - W[idx[0]])`` (rows of ``e``); ``False`` when the
    points are (nearly) affinely dependent.  ``e``, ``g`` (3, 3), ``b`` (3,): scratch.
    """
    p0 = idx[0]
    x0, y0, z0 = W[p0, 0], W[p0, 1], W[p0, 2]
    for j in range(1, m):  # E rows: W[idx[j]] - W[p0]; Gram G = E E^T, b = -E p0
        q = idx[j]
        e[j - 1, 0], e[j - 1, 1], e[j - 1, 2] = W[q, 0] - x0, W[q, 1] - y0, W[q, 2] - z0
    for a in range(m - 1):
        b[a] = -(e[a, 0] * x0 + e[a, 1] * y0 + e[a, 2] * z0)
        for c in range(m - 1):
            g[a, c] = e[a, 0] * e[c, 0] + e[a, 1] * e[c, 1] + e[a, 2] * e[c, 2]
    if m == 2:
        if g[0, 0] <= 1e-30:
            return False
        mu[0] = b[0] / g[0, 0]
        return True
    if m == 3:
        det = g[0, 0] * g[1, 1] - g[0, 1] * g[1, 0]
        if det <= 1e-12 * g[0, 0] * g[1, 1] or det <= 1e-60:
            return False
        mu[0] = (b[0] * g[1, 1] - g[0, 1] * b[1]) / det
        mu[1] = (g[0, 0] * b[1] - g[1, 0] * b[0]) / det
        return True
    c00 = g[1, 1] * g[2, 2] - g[1, 2] * g[2, 1]
    c01 = g[1, 2] * g[2, 0] - g[1, 0] * g[2, 2]
    c02 = g[1, 0] * g[2, 1] - g[1, 1] * g[2, 0]
    det = g[0, 0] * c00 + g[0, 1] * c01 + g[0, 2] * c02
    if det <= 1e-12 * g[0, 0] * g[1, 1] * g[2, 2] or det <= 1e-90:
        return False
    c10 = g[0, 2] * g[2, 1] - g[0, 1] * g[2, 2]
    c11 = g[0, 0] * g[2, 2] - g[0, 2] * g[2, 0]
    c12 = g[0, 1] * g[2, 0] - g[0, 0] * g[2, 1]
    c20 = g[0, 1] * g[1, 2] - g[0, 2] * g[1, 1]
    c21 = g[0, 2] * g[1, 0] - g[0, 0] * g[1, 2]
    c22 = g[0, 0] * g[1, 1] - g[0, 1] * g[1, 0]
    mu[0] = (c00 * b[0] + c10 * b[1] + c20 * b[2]) / det
    mu[1] = (c01 * b[0] + c11 * b[1] + c21 * b[2]) / det
    mu[2] = (c02 * b[0] + c12 * b[1] + c22 * b[2]) / det
    return True


@njit(inline="always")
def _closest_on_simplex(W, k, lam, idx, mu, e, g, b):
    """The point of conv(W[:k]) nearest the origin (Johnson's sub-algorithm); its barycentric weights in ``lam``.

    Every face (subset) of the simplex is tried: the point of its affine hull nearest the origin,
    kept when its barycentric weights are all positive; the nearest kept one is the answer (a
    singleton is always kept).  Returns its squared norm.  ``idx`` (4,), ``mu`` (3,), ``e``, ``g`` (3, 3) and
    ``b`` (3,): scratch.
    """
    best = np.inf
    for r in range(4):
        lam[r] = 0.0
    for mask in range(1, 1 << k):
        m = 0
        for i in range(k):
            if mask & (1 << i):
                idx[m] = i
                m += 1
        p0 = idx[0]
        x, y, z = W[p0, 0], W[p0, 1], W[p0, 2]
        l0 = 1.0
        if m > 1:
            if not _affine_weights(W, idx, m, mu, e, g, b):
                continue
            ok = True
            for j in range(m - 1):
                l0 -= mu[j]
                ok = ok and mu[j] > 0.0
                x += mu[j] * e[j, 0]
                y += mu[j] * e[j, 1]
                z += mu[j] * e[j, 2]
            if not ok or l0 <= 0.0:
                continue
        nrm = x * x + y * y + z * z
        if nrm < best:
            best = nrm
            for r in range(4):
                lam[r] = 0.0
            lam[p0] = l0
            for j in range(m - 1):
                lam[idx[j + 1]] = mu[j]
    return best


@njit(inline="always")
def _gjk(sa, sb, kind, vrange, size, vertices, adjacency, neighbours, centre, R, t, warm, hint, p, out_a, out_b,
         W, A, B, lam, pa, pb, idx, mu, e, g, b):
    """The distance [m] between the cores of shapes ``sa`` and ``sb``, their nearest points into ``out_a/b``.

    ``warm[p]``: the first direction (``a - b``; updated to the last one); ``hint[p]``: each side's last
    support vertex (updated).  Returns ``-1`` when the cores touch or overlap or GJK did not end (the pair
    is then Coal's).  ``W``, ``A``, ``B`` (4, 3), ``lam`` (4,), ``pa``, ``pb``, ``mu`` (3,), ``idx`` (4,),
    ``e``, ``g`` (3, 3), ``b`` (3,): scratch.
    """
    vx, vy, vz = warm[p, 0], warm[p, 1], warm[p, 2]
    if vx * vx + vy * vy + vz * vz < 1e-20:
        for r in range(3):
            ca = R[sa, r, 0] * centre[sa, 0] + R[sa, r, 1] * centre[sa, 1] + R[sa, r, 2] * centre[sa, 2] + t[sa, r]
            cb = R[sb, r, 0] * centre[sb, 0] + R[sb, r, 1] * centre[sb, 1] + R[sb, r, 2] * centre[sb, 2] + t[sb, r]
            pa[r] = ca - cb
        vx, vy, vz = pa[0], pa[1], pa[2]
        if vx * vx + vy * vy + vz * vz < 1e-20:
            vx, vy, vz = 1.0, 0.0, 0.0
    k = 0
    vv_last = np.inf
    ended = False
    for _ in range(MAX_ITERATIONS):
        _support(sa, -vx, -vy, -vz, kind, vrange, size, vertices, adjacency, neighbours, R, t, pa, hint, p, 0)
        _support(sb, vx, vy, vz, kind, vrange, size, vertices, adjacency, neighbours, R, t, pb, hint, p, 1)
        wx, wy, wz = pa[0] - pb[0], pa[1] - pb[1], pa[2] - pb[2]
        vv = vx * vx + vy * vy + vz * vz
        if k > 0:
            gap = vv - (vx * wx + vy * wy + vz * wz)
            if gap <= GAP_M * math.sqrt(vv):
                ended = True
                break  # |v| - d <= gap / |v|
            dup = False
            for i in range(k):
                dx, dy, dz = W[i, 0] - wx, W[i, 1] - wy, W[i, 2] - wz
                if dx * dx + dy * dy + dz * dz <= 1e-28:
                    dup = True
            if dup:
                ended = True
                break  # the support point is already in the simplex: v is the nearest point
        W[k, 0], W[k, 1], W[k, 2] = wx, wy, wz
        A[k, 0], A[k, 1], A[k, 2] = pa[0], pa[1], pa[2]
        B[k, 0], B[k, 1], B[k, 2] = pb[0], pb[1], pb[2]
        k += 1
        nrm = _closest_on_simplex(W, k, lam, idx, mu, e, g, b)
        # keep the simplex's vertices with a positive weight
        m = 0
        for i in range(k):
            if lam[i] > 0.0:
                for r in range(3):
                    W[m, r], A[m, r], B[m, r] = W[i, r], A[i, r], B[i, r]
                lam[m] = lam[i]
                m += 1
        k = m
        vx = vy = vz = 0.0
        for i in range(k):
            vx += lam[i] * W[i, 0]
            vy += lam[i] * W[i, 1]
            vz += lam[i] * W[i, 2]
        if k == 4 or nrm <= 1e-20:
            return -1.0  # the origin is in the simplex: the cores overlap or touch
        if nrm >= vv_last:
            ended = True
            break  # no more progress (rounding): v is as near as it gets
        vv_last = nrm
    if not ended:
        return -1.0
    for r in range(3):
        out_a[r] = 0.0
        out_b[r] = 0.0
        for i in range(k):
            out_a[r] += lam[i] * A[i, r]
            out_b[r] += lam[i] * B[i, r]
    warm[p, 0], warm[p, 1], warm[p, 2] = vx, vy, vz
    return math.sqrt(vx * vx + vy * vy + vz * vz)


@njit(inline="always")
def _face_distance(sa, sb, kind, vrange, size, vertices, adjacency, neighbours, R, t, warm, hint, p, out_a, out_b,
                   pa):
    """The distance [m] of core ``sa`` to box ``sb`` when it is across one face's plane, nearest inside the face.

    The face is the one whose normal is nearest the pair's last direction (``warm[p]``, from b to a).  If
    the point of ``sa`` deepest towards the face (its support along minus the normal) is above the
    face's plane and projects inside the face, the plane's distance is the box's, attained there
    (exact); else ``-1`` (GJK decides).
    """
    vx, vy, vz = warm[p, 0], warm[p, 1], warm[p, 2]
    if vx * vx + vy * vy + vz * vz < 1e-20:
        return -1.0
    best, ax = -1.0, 0
    for a in range(3):  # the face normal most along v (box frame)
        c = abs(R[sb, 0, a] * vx + R[sb, 1, a] * vy + R[sb, 2, a] * vz)
        if c > best:
            best, ax = c, a
    sg = 1.0 if R[sb, 0, ax] * vx + R[sb, 1, ax] * vy + R[sb, 2, ax] * vz >= 0.0 else -1.0
    nx, ny, nz = sg * R[sb, 0, ax], sg * R[sb, 1, ax], sg * R[sb, 2, ax]
    _support(sa, -nx, -ny, -nz, kind, vrange, size, vertices, adjacency, neighbours, R, t, pa, hint, p, 0)
    # the point in the box's frame
    ex, ey, ez = pa[0] - t[sb, 0], pa[1] - t[sb, 1], pa[2] - t[sb, 2]
    dist = 0.0
    for a in range(3):
        la = R[sb, 0, a] * ex + R[sb, 1, a] * ey + R[sb, 2, a] * ez
        if a == ax:
            dist = sg * la - size[sb, a]
        elif abs(la) > size[sb, a]:
            return -1.0  # beside the face: GJK decides
    if dist <= 0.0:
        return -1.0
    for r in range(3):
        out_a[r] = pa[r]
    out_b[0], out_b[1], out_b[2] = pa[0] - dist * nx, pa[1] - dist * ny, pa[2] - dist * nz
    warm[p, 0], warm[p, 1], warm[p, 2] = dist * nx, dist * ny, dist * nz
    return dist


@njit(inline="always")
def core_distance(a, b, kind, vrange, size, vertices, adjacency, neighbours, centre, R, t, warm, hint, p, wa, wb,
                  W, A, B, lam, pa_, pb_, idx, mu, e, g, b3):
    """The distance [m] between the cores of shapes ``a`` and ``b`` (a box's face first, else GJK), or -1.

    The nearest points into ``wa``, ``wb``; ``warm``, ``hint`` and the scratch as :func:`_gjk`'s (for the
    compiled callers: :func:`pair_distances`, :func:`vfplan_pin.model.hull_check.decide_recorded`).
    """
    core = -1.0
    if kind[b] == K_BOX:
        core = _face_distance(a, b, kind, vrange, size, vertices, adjacency, neighbours, R, t, warm, hint, p,
                              wa, wb, pa_)
    if core < 0.0:
        core = _gjk(a, b, kind, vrange, size, vertices, adjacency, neighbours, centre, R, t, warm, hint, p, wa,
                    wb, W, A, B, lam, pa_, pb_, idx, mu, e, g, b3)
    return core


@njit(warm="(i8[::1], i8, i8[::1], i8[::1], i8[::1], i8[:, ::1], f8[:, ::1], f8[::1], f8[:, ::1], i8[::1], "
           "i8[::1], f8[:, ::1], f8[:, :, ::1], f8[:, ::1], f8[:, ::1], i8[:, ::1], f8[::1], f8[:, ::1], f8[:, ::1], "
           "i8[::1])")
def pair_distances(cand, n, shape_a, shape_b, kind, vrange, size, radius, vertices, adjacency, neighbours, centre,
                   R, t, warm, hint, d, pa, pb, status):
    """Distances of the pairs ``cand[:n]`` (pair p: shapes ``shape_a[p]``, ``shape_b[p]``) and their witness points.

    For the c-th candidate: ``d[c]`` [m], ``pa[c]``, ``pb[c]`` (world, on a and on b) and ``status[c]``
    (:data:`OK`, or :data:`COAL`: another kind of shape, touching or overlapping, or GJK did not end).
    ``warm`` (pairs, 3), ``hint`` (pairs, 2): each pair's last direction and support vertices (read and
    updated; zeros and -1 at first).  Returns how many are Coal's.
    """
    left = 0
    wa = np.zeros(3)
    wb = np.zeros(3)
    W, A, B = np.zeros((4, 3)), np.zeros((4, 3)), np.zeros((4, 3))
    lam, pa_, pb_, mu = np.zeros(4), np.zeros(3), np.zeros(3), np.zeros(3)
    e, g, b3 = np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(3)
    idx = np.zeros(4, dtype=np.int64)
    for c in range(n):
        p = cand[c]
        a, b = shape_a[p], shape_b[p]
        if kind[a] == K_NONE or kind[b] == K_NONE:
            status[c] = COAL
            left += 1
            continue
        core = core_distance(a, b, kind, vrange, size, vertices, adjacency, neighbours, centre, R, t, warm, hint, p,
                             wa, wb, W, A, B, lam, pa_, pb_, idx, mu, e, g, b3)
        ra, rb = radius[a], radius[b]
        dist = core - ra - rb
        if core < 0.0 or dist <= TOUCH_M:
            status[c] = COAL
            warm[p, 0] = warm[p, 1] = warm[p, 2] = 0.0
            left += 1
            continue
        status[c] = OK
        d[c] = dist
        nx, ny, nz = (wa[0] - wb[0]) / core, (wa[1] - wb[1]) / core, (wa[2] - wb[2]) / core
        pa[c, 0], pa[c, 1], pa[c, 2] = wa[0] - ra * nx, wa[1] - ra * ny, wa[2] - ra * nz
        pb[c, 0], pb[c, 1], pb[c, 2] = wb[0] + rb * nx, wb[1] + rb * ny, wb[2] + rb * nz
    return left
