"""Sphere sets fitted to a robot's collision geometry: outer spheres that contain it, inner ones inside it.

A fast validity filter (:mod:`vfplan_pin.model.fast_validity`) may say "free"
only where the outer spheres prove it and "in collision" only where the inner
spheres prove it; the exact Coal query decides the rest.  So each set is built
to be *provably* sound for what :class:`~vfplan_pin.model.collision.CollisionChecker`
checks for that geometry:

* against the scene, and in self pairs without a mesh, Coal tests the solid
  convex geometry: a primitive (box, cylinder, capsule, sphere) or the convex
  hull that replaced a mesh (:func:`~vfplan_pin.model.robot.hull_geometries`);
* a self pair of which one side is mesh-backed is decided, when the hulls touch,
  on the meshes, and Coal's mesh test touches *triangles* only (a mesh wholly
  inside another is no collision for Coal).

Each set is a two-level tree (:class:`SphereTree`): coarse spheres, each over a
group of fine ones.

**Outer spheres of a convex solid K** (``solid``).  K is, or is inside, a
convex polytope P: the hull itself, the box, a prism of :data:`CYLINDER_SIDES`
tangent planes around a cylinder, :data:`CAPSULE_DIRECTIONS` tangent planes
around a capsule.  A k-d partition cuts P by boxes into convex pieces ``P ∩
box``; the vertices of such a piece are among P's vertices in the box, the box's
corners in P, and the crossings of P's edges with the box's faces and of the
box's edges with P's facets, all of which :meth:`_Solid.piece` lists.  **A ball
contains a convex polytope iff it contains its vertices**, so each fine sphere
(radius: its farthest piece vertex, plus :data:`ROUND_OFF`) contains its
piece, and each coarse sphere the union of its children's pieces (a node of
the partition).  The pieces cover P, hence K: no sampling gap, nothing to add
beyond round-off.  Centres are placed to make ``max_v |v - c| - depth(c)``
small, a proven bound of how far the sphere reaches beyond K; the piece with
the largest bound is split until every bound is within :data:`OUTER_TOLERANCE`
or there are :data:`MAX_SPHERES` pieces.

**Outer spheres of a mesh's triangles** (``surface``, mesh-backed geometries
only).  Every triangle is split into four until its longest edge is at most
:data:`TRIANGLE_EDGE`; each piece belongs to the half-open k-d cell holding its
centroid, and a sphere's radius is its farthest piece vertex (a ball contains a
triangle iff it contains its three vertices).  Every triangle lies in the union
of the fine spheres, and of their coarse parents.

**Inner spheres** (``inner`` radii, same centres).  The exact distance from the
centre to the boundary of the solid Coal tests (the smallest slack to the
hull's facet planes, the primitive's own formula), less :data:`ROUND_OFF`; 0 for
a centre outside.  An inner sphere is inside the solid, so an obstacle it
overlaps overlaps the solid.

Fits are cached (:func:`cache_dir`) in one file per robot, named by a hash of
the geometry and of the fitting parameters: the same geometry is never fitted
twice on a machine, and a changed one is fitted afresh.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import coal
import numpy as np
from scipy.spatial import ConvexHull, HalfspaceIntersection

from vfplan_pin._jit import njit
from vfplan_pin.model.robot import Robot

__all__ = ["SphereTree", "GeometrySpheres", "RobotSpheres", "robot_spheres", "fit_geometry", "cache_dir",
           "geometry_quality", "FIT_VERSION", "OUTER_TOLERANCE", "MAX_SPHERES", "COARSE_SPHERES", "TRIANGLE_EDGE",
           "ROUND_OFF", "SURFACE_FACTOR", "CAPSULE_DIRECTIONS", "CYLINDER_SIDES"]

#: Bumped whenever the fit changes: part of every cache key.
FIT_VERSION = 3
#: Fine spheres are split until each reaches no further than this beyond the solid [m] (a proven bound,
#: :func:`_best_centre`), or there are :data:`MAX_SPHERES` of them.
OUTER_TOLERANCE = 0.003
#: At most this many fine spheres per set (solid and surface sets alike).
MAX_SPHERES = 96
#: At most this many coarse spheres per set: each stands for a group of fine ones.
COARSE_SPHERES = 12
#: The sets over a mesh's triangles get this many times more spheres, coarse and fine: a self pair of
#: neighbouring links (the UR5's base and upper arm: 13-17 mm apart) is cleared only by thin shells.
SURFACE_FACTOR = 2.5
#: Longest edge of a triangle piece of the surface cover [m].
TRIANGLE_EDGE = 0.01
#: Added to every outer radius and taken from every inner one [m]: Qhull's and the arithmetic's round-off.
ROUND_OFF = 1e-7
#: Tangent planes of the prism circumscribing a cylinder (its radius grows by 1/cos(pi/N): 0.5 % at 32).
CYLINDER_SIDES = 32
#: Tangent planes of the polytope circumscribing a capsule.
CAPSULE_DIRECTIONS = 384
_SEED = 20240601


# ----------------------------------------------------------------------
# the fitted sets
@dataclass(frozen=True)
class SphereTree:
    """Two levels of spheres over one geometry, in its own frame [m].

    The fine spheres cover the geometry; each coarse sphere covers the part of the geometry that its
    fine spheres ``children[k, 0]:children[k, 1]`` cover (a test that clears a coarse sphere clears its
    children).  ``inner`` radii are of spheres inside the solid Coal tests (0: none; all 0 over a mesh's
    triangles).

    Attributes:
        coarse, coarse_outer, coarse_inner: (nc, 3), (nc,), (nc,).
        children: (nc, 2) ranges into the fine spheres.
        fine, fine_outer, fine_inner: (nf, 3), (nf,), (nf,).
    """

    coarse: np.ndarray
    coarse_outer: np.ndarray
    coarse_inner: np.ndarray
    children: np.ndarray
    fine: np.ndarray
    fine_outer: np.ndarray
    fine_inner: np.ndarray

    @property
    def nbytes(self) -> int:
        """Memory of the tree's arrays [bytes]."""
        return sum(getattr(self, f).nbytes for f in _TREE_FIELDS)

    @classmethod
    def empty(cls) -> SphereTree:
        """A tree with no spheres."""
        z3, z = np.zeros((0, 3)), np.zeros(0)
        return cls(z3, z, z, np.zeros((0, 2), dtype=np.int64), z3, z, z)


_TREE_FIELDS = ("coarse", "coarse_outer", "coarse_inner", "children", "fine", "fine_outer", "fine_inner")


@dataclass(frozen=True)
class GeometrySpheres:
    """The sphere sets of one collision geometry, in the geometry's own frame [m].

    Attributes:
        kind: ``convex``, ``box``, ``cylinder``, ``capsule``, ``sphere``, or ``none`` (not fitted: a
            shape kind we do not know; the filter never decides a pair with it).
        solid: Spheres over the solid Coal tests against the scene (the primitive, or the hull).
        surface: Spheres over the triangles of the original mesh (mesh-backed geometries; else empty).
        stats: Volume, excess, overshoot and proof of the fit (for reports).
    """

    kind: str
    solid: SphereTree
    surface: SphereTree
    stats: dict = field(default_factory=dict)

    @property
    def fitted(self) -> bool:
        """Whether the geometry has sphere sets (a shape kind we know)."""
        return self.kind != "none"


@dataclass(frozen=True)
class RobotSpheres:
    """The sphere sets of every collision geometry of a robot, by geometry index.

    Attributes:
        geometries: One :class:`GeometrySpheres` per geometry of ``robot.collision_model``.
        key: The cache key (hash of the geometry and the fitting parameters).
        fit_time_s: Time the fit took [s] (0.0: read from the cache).
        cache_file: Where it is cached (``None``: no writable cache directory).
    """

    geometries: tuple[GeometrySpheres, ...]
    key: str
    fit_time_s: float = 0.0
    cache_file: Path | None = None

    @property
    def n_coarse(self) -> int:
        """Coarse spheres over every geometry, solids and surfaces."""
        return sum(len(g.solid.coarse_outer) + len(g.surface.coarse_outer) for g in self.geometries)

    @property
    def n_fine(self) -> int:
        """Fine spheres over every geometry, solids and surfaces."""
        return sum(len(g.solid.fine_outer) + len(g.surface.fine_outer) for g in self.geometries)

    @property
    def nbytes(self) -> int:
        """Memory of the sphere arrays [bytes]."""
        return sum(g.solid.nbytes + g.surface.nbytes for g in self.geometries)


# ----------------------------------------------------------------------
# solids: a polytope (vertices, facets, edges) that is or circumscribes the solid, and its exact depth
class _Solid:
    """A convex solid: the polytope ``V`` (its hull: facets ``A x <= b``, edges) and the solid's exact depth."""

    def __init__(self, kind: str, V: np.ndarray, volume: float, params: tuple = ()):
        h = ConvexHull(V)
        self.kind, self.params, self.volume = kind, params, volume
        self.V = V[h.vertices]
        self.A, self.b = np.ascontiguousarray(h.equations[:, :3]), np.ascontiguousarray(-h.equations[:, 3])
        e = np.sort(np.vstack([h.simplices[:, [0, 1]], h.simplices[:, [1, 2]], h.simplices[:, [0, 2]]]), axis=1)
        e = np.unique(e, axis=0)
        self.E0, self.E1 = V[e[:, 0]], V[e[:, 1]]
        self.lo, self.hi = V.min(axis=0), V.max(axis=0)

    def depth(self, x: np.ndarray) -> np.ndarray:
        """Exact distance from each point of ``x`` (n, 3) to the boundary of the solid; negative outside."""
        if self.kind == "cylinder":
            r, hl = self.params
            return np.minimum(r - np.hypot(x[:, 0], x[:, 1]), hl - np.abs(x[:, 2]))
        if self.kind == "capsule":
            r, hl = self.params
            z = np.clip(x[:, 2], -hl, hl)
            return r - np.sqrt(x[:, 0] ** 2 + x[:, 1] ** 2 + (x[:, 2] - z) ** 2)
        return np.min(self.b[None, :] - x @ self.A.T, axis=1)

    def contains(self, x: np.ndarray) -> np.ndarray:
        return self.depth(x) >= 0.0

    def outside_distance(self, x: np.ndarray) -> np.ndarray:
        """A lower bound of each point's distance outside the solid [m] (0 inside; exact off a face)."""
        return np.maximum(-self.depth(x), 0.0) if self.kind in ("cylinder", "capsule") else \
            np.maximum(np.max(x @ self.A.T - self.b[None, :], axis=1), 0.0)

    def piece(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Points of the polytope cut by the box ``[lo, hi]`` that include every vertex of the cut [m].

        The vertices of the intersection of two convex polytopes are among: the vertices of each inside
        the other, and the points where an edge of one crosses a facet of the other.  Points are kept with a
        tolerance that errs on the side of keeping (a kept point outside the cut only makes a ball larger).
        """
        tol = 1e-9
        inbox = lambda x: np.all((x >= lo - tol) & (x <= hi + tol), axis=1)  # noqa: E731
        out = [self.V[inbox(self.V)]]
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        out.append(corners[np.all(corners @ self.A.T <= self.b + tol, axis=1)])
        d = self.E1 - self.E0
        for ax in range(3):  # the polytope's edges through the box's faces
            with np.errstate(divide="ignore", invalid="ignore"):
                for plane in (lo[ax], hi[ax]):
                    t = (plane - self.E0[:, ax]) / d[:, ax]
                    ok = np.isfinite(t) & (t >= 0.0) & (t <= 1.0)
                    x = self.E0[ok] + t[ok, None] * d[ok]
                    out.append(x[inbox(x)])
        # the box's edges through the polytope's facets: clip each edge to the polytope
        for ax in range(3):
            o1, o2 = [a for a in range(3) if a != ax]
            for u in (lo[o1], hi[o1]):
                for v in (lo[o2], hi[o2]):
                    p0 = np.empty(3)
                    p0[ax], p0[o1], p0[o2] = lo[ax], u, v
                    dd = np.zeros(3)
                    dd[ax] = hi[ax] - lo[ax]
                    num, den = self.b - self.A @ p0, self.A @ dd
                    t0, t1 = 0.0, 1.0
                    with np.errstate(divide="ignore", invalid="ignore"):
                        tt = num / den
                    if np.any((den == 0) & (num < -tol)):
                        continue
                    if np.any(den > 0):
                        t1 = min(t1, float(np.min(tt[den > 0])))
                    if np.any(den < 0):
                        t0 = max(t0, float(np.max(tt[den < 0])))
                    if t0 <= t1 + tol:
                        out.append(np.array([p0 + t0 * dd, p0 + min(t1, 1.0) * dd]))
        return np.vstack(out)

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` uniform points of the solid (rejection from its bounding box)."""
        out, have = [], 0
        for _ in range(200):
            x = rng.uniform(self.lo, self.hi, (max(4 * n, 1000), 3))
            x = x[self.depth(x) > 0.0]
            out.append(x)
            have += len(x)
            if have >= n:
                break
        return np.vstack(out)[:n]


def _box(half: np.ndarray) -> _Solid:
    V = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float) * half
    return _Solid("box", V, float(np.prod(2 * half)))


def _cylinder(r: float, hl: float) -> _Solid:
    t = 2 * np.pi * (np.arange(CYLINDER_SIDES) + 0.5) / CYLINDER_SIDES
    R = r / math.cos(math.pi / CYLINDER_SIDES)  # the prism of tangent planes at angles k 2 pi / N
    ring = np.column_stack([R * np.cos(t), R * np.sin(t)])
    V = np.vstack([np.column_stack([ring, np.full(len(ring), z)]) for z in (-hl, hl)])
    return _Solid("cylinder", V, math.pi * r * r * 2 * hl, (r, hl))


def _fibonacci(n: int) -> np.ndarray:
    i = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * i / n)
    th = np.pi * (1 + 5 ** 0.5) * i
    return np.column_stack([np.cos(th) * np.sin(phi), np.sin(th) * np.sin(phi), np.cos(phi)])


def _capsule(r: float, hl: float) -> _Solid:
    u = np.vstack([_fibonacci(CAPSULE_DIRECTIONS), np.eye(3), -np.eye(3)])
    b = np.abs(u[:, 2]) * hl + r  # the capsule's support function: its tangent planes
    V = HalfspaceIntersection(np.column_stack([u, -b]), np.zeros(3)).intersections
    vol = math.pi * r * r * 2 * hl + 4.0 / 3.0 * math.pi * r ** 3
    return _Solid("capsule", V, vol, (r, hl))


def _solid_of(geom) -> _Solid | None:
    if isinstance(geom, coal.Box):
        return _box(np.asarray(geom.halfSide, float))
    if isinstance(geom, coal.Cylinder):
        return _cylinder(float(geom.radius), float(geom.halfLength))
    if isinstance(geom, coal.Capsule):
        return _capsule(float(geom.radius), float(geom.halfLength))
    if isinstance(geom, coal.ConvexBase):
        pts = np.asarray(geom.points(), float)
        return _Solid("convex", pts, float(ConvexHull(pts).volume))
    return None


# ----------------------------------------------------------------------
# fitting: a k-d partition, one ball per cell over the geometry's part in it
@njit(group="spheres", warm="(f8[:, ::1], f8[:, ::1], f8[::1], i8, f8, f8, i8)")
def _centre_search(pts, A, b, kind, r0, hl, rounds):
    """A shrinking pattern search for a small ``f(c) = max_v |v - c| - depth(c)``; returns ``(c, f)``.

    ``depth`` is the solid's: ``min(b - A c)`` for a polytope (kind 0), the exact depth of a cylinder
    (kind 1) or a capsule (kind 2) of radius ``r0`` and half length ``hl`` along z.
    """
    lo = np.empty(3)
    hi = np.empty(3)
    for k in range(3):
        lo[k] = pts[:, k].min()
        hi[k] = pts[:, k].max()
    c = 0.5 * (lo + hi)
    step = 0.5 * np.max(hi - lo) + 1e-9
    best = _f_centre(c[0], c[1], c[2], pts, A, b, kind, r0, hl)
    for _ in range(rounds):
        moved = False
        bx, by, bz = c[0], c[1], c[2]
        for dx in (-1.0, 0.0, 1.0):
            for dy in (-1.0, 0.0, 1.0):
                for dz in (-1.0, 0.0, 1.0):
                    x, y, z = c[0] + step * dx, c[1] + step * dy, c[2] + step * dz
                    f = _f_centre(x, y, z, pts, A, b, kind, r0, hl)
                    if f < best - 1e-12:
                        best, bx, by, bz, moved = f, x, y, z, True
        if moved:
            c[0], c[1], c[2] = bx, by, bz
        else:
            step *= 0.5
    return c, best


@njit(group="spheres")
def _f_centre(x, y, z, pts, A, b, kind, r0, hl):
    r2 = 0.0
    for i in range(pts.shape[0]):
        dx, dy, dz = pts[i, 0] - x, pts[i, 1] - y, pts[i, 2] - z
        d = dx * dx + dy * dy + dz * dz
        if d > r2:
            r2 = d
    if kind == 1:
        depth = min(r0 - math.sqrt(x * x + y * y), hl - abs(z))
    elif kind == 2:
        zz = min(max(z, -hl), hl)
        depth = r0 - math.sqrt(x * x + y * y + (z - zz) ** 2)
    else:
        depth = np.inf
        for i in range(A.shape[0]):
            s = b[i] - (A[i, 0] * x + A[i, 1] * y + A[i, 2] * z)
            if s < depth:
                depth = s
    return math.sqrt(r2) - depth


def _best_centre(pts: np.ndarray, solid: _Solid) -> tuple[np.ndarray, float, float]:
    """A centre for the ball over ``pts``: small ``f(c) = max_v |v - c| - depth(c)``; ``(c, radius, f)``.

    ``f`` bounds how far the ball reaches outside the solid (the segment from ``c`` to any point of the ball
    leaves the solid at least ``depth(c)`` from ``c``), and is convex (a maximum of norms less a concave
    depth).  The radius is recomputed from the points, so the ball holds them whatever the search found.
    """
    kind = {"cylinder": 1, "capsule": 2}.get(solid.kind, 0)
    r0, hl = solid.params if kind else (0.0, 0.0)
    c, f = _centre_search(np.ascontiguousarray(pts, float), solid.A, solid.b, kind, float(r0), float(hl), 24)
    r = float(np.sqrt(np.max(np.sum((pts - c) ** 2, axis=1))))
    return c, r, float(f)


class _Node:
    """A cell of the k-d partition ``[lo, hi]``, the points of the geometry's part in it, its ball."""

    def __init__(self, lo: np.ndarray, hi: np.ndarray, pts: np.ndarray, solid: _Solid, payload=None):
        self.lo, self.hi, self.payload = lo, hi, payload
        if len(pts) > 48:
            try:
                pts = pts[ConvexHull(pts).vertices]  # the farthest point of a set is a vertex of its hull
            except Exception:  # flat or degenerate: all the points
                pass
        self.pts = pts
        self.c, self.r, self.over = _best_centre(pts, solid)
        self.kids: list[_Node] = []


def _split(node: _Node, make) -> list[_Node]:
    ext = node.pts.max(axis=0) - node.pts.min(axis=0)
    ax = int(np.argmax(ext))
    cut = 0.5 * (node.pts[:, ax].min() + node.pts[:, ax].max())
    hi1, lo2 = node.hi.copy(), node.lo.copy()
    hi1[ax] = lo2[ax] = cut
    return [k for k in (make(node.lo, hi1, node), make(lo2, node.hi, node)) if k is not None]


def _tree(make, lo: np.ndarray, hi: np.ndarray, tol: float, n_fine: int, n_coarse: int) -> SphereTree:
    """Split the worst leaf until every leaf's overshoot bound is within ``tol`` [m] (or ``n_fine`` leaves).

    The coarse level is a cut of the tree into at most ``n_coarse`` nodes (widest first).
    """
    root = make(lo, hi, None)
    if root is None:
        return SphereTree.empty()
    leaves = [root]
    done: set[int] = set()  # leaves no split improves (everything on one side of the cut)
    while len(leaves) < n_fine:
        open_ = [i for i in range(len(leaves)) if id(leaves[i]) not in done]
        if not open_:
            break
        k = max(open_, key=lambda i: leaves[i].over)
        if leaves[k].over <= tol:
            break
        kids = _split(leaves[k], make)
        if len(kids) < 2:
            done.add(id(leaves[k]))
            continue
        leaves[k].kids = kids
        leaves[k:k + 1] = kids
    cut = [root]
    while len(cut) < n_coarse:
        inner_nodes = [i for i, n in enumerate(cut) if n.kids]
        if not inner_nodes:
            break
        k = max(inner_nodes, key=lambda i: cut[i].r)
        if len(cut) - 1 + len(cut[k].kids) > n_coarse:
            break
        cut[k:k + 1] = cut[k].kids
    fine: list[_Node] = []
    children: list[tuple[int, int]] = []
    for n in cut:
        stack, mine = [n], []
        while stack:
            m = stack.pop()
            if m.kids:
                stack.extend(m.kids)
            else:
                mine.append(m)
        children.append((len(fine), len(fine) + len(mine)))
        fine.extend(mine)
    tree = SphereTree(np.array([n.c for n in cut]), np.array([n.r for n in cut]) + ROUND_OFF, np.zeros(len(cut)),
                      np.array(children, dtype=np.int64), np.array([n.c for n in fine]),
                      np.array([n.r for n in fine]) + ROUND_OFF, np.zeros(len(fine)))
    _BOUND[id(tree)] = float(max(n.over for n in fine))
    return tree


#: the proven overshoot bound of the trees just built (read once by :func:`fit_geometry`)
_BOUND: dict[int, float] = {}


def _with_inner(t: SphereTree, solid: _Solid) -> SphereTree:
    """The tree with the exact inner radius (depth of the centre in the solid, less round-off) of every sphere."""
    ci = np.maximum(solid.depth(t.coarse) - ROUND_OFF, 0.0) if len(t.coarse) else t.coarse_inner
    fi = np.maximum(solid.depth(t.fine) - ROUND_OFF, 0.0) if len(t.fine) else t.fine_inner
    out = SphereTree(t.coarse, t.coarse_outer, ci, t.children, t.fine, t.fine_outer, fi)
    _BOUND[id(out)] = _BOUND.pop(id(t), math.nan)
    return out


def _fit_solid(solid: _Solid, tol: float, n_fine: int, n_coarse: int) -> SphereTree:
    def make(lo, hi, parent):
        pts = solid.piece(lo, hi)
        return _Node(lo, hi, pts, solid) if len(pts) else None

    pad = 1e-3 + 1e-3 * float(np.max(solid.hi - solid.lo))
    return _with_inner(_tree(make, solid.lo - pad, solid.hi + pad, tol, n_fine, n_coarse), solid)


def _mesh_triangles(mesh) -> np.ndarray:
    """(n, 3, 3) triangle vertices of a Coal BVH mesh [m]."""
    V = np.asarray(mesh.vertices(), float)
    T = np.array([[t[0], t[1], t[2]] for t in (mesh.tri_indices(i) for i in range(mesh.num_tris))], dtype=np.int64)
    return V[T]


def _split_triangles(tris: np.ndarray, edge: float) -> np.ndarray:
    """Triangles split into four until every edge is at most ``edge`` [m]."""
    done = []
    while len(tris):
        e = np.max(np.linalg.norm(tris - np.roll(tris, 1, axis=1), axis=2), axis=1)
        small = e <= edge
        done.append(tris[small])
        t = tris[~small]
        a, b, c = t[:, 0], t[:, 1], t[:, 2]
        ab, bc, ca = (a + b) / 2, (b + c) / 2, (c + a) / 2
        tris = np.concatenate([np.stack(s, axis=1) for s in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))])
    return np.concatenate(done) if done else np.zeros((0, 3, 3))


def _fit_surface(mesh, hull: _Solid, tol: float, n_fine: int, n_coarse: int) -> tuple[SphereTree, int, int]:
    """Spheres over a mesh's triangles.

    A triangle piece belongs to the (half-open) cell holding its centroid, and the ball of a cell
    holds every vertex of its pieces.
    """
    tris = _mesh_triangles(mesh)
    pieces = _split_triangles(tris, TRIANGLE_EDGE)
    g = pieces.mean(axis=1)

    def make(lo, hi, parent):
        idx = parent.payload if parent is not None else np.arange(len(g))
        mine = idx[np.all((g[idx] >= lo) & (g[idx] < hi), axis=1)]
        if not len(mine):
            return None
        return _Node(lo, hi, pieces[mine].reshape(-1, 3), hull, payload=mine)

    lo, hi = g.min(axis=0), g.max(axis=0)
    pad = 1e-6 + 1e-6 * float(np.max(hi - lo))
    return _tree(make, lo - pad, hi + pad, tol, n_fine, n_coarse), len(tris), len(pieces)


def _boundary_points(centres: np.ndarray, radii: np.ndarray, per: int = 128) -> np.ndarray:
    """Points of the boundary of a union of balls (each sphere's points not strictly inside another)."""
    u = _fibonacci(per)
    pts = (centres[:, None, :] + radii[:, None, None] * u[None, :, :]).reshape(-1, 3)
    keep = np.ones(len(pts), bool)
    own = np.repeat(np.arange(len(centres)), per)
    for j, (c, r) in enumerate(zip(centres, radii)):
        keep &= (own == j) | (np.sum((pts - c) ** 2, axis=1) >= r * r)
    return pts[keep]


def _overshoot(solid: _Solid, centres: np.ndarray, radii: np.ndarray) -> float:
    """How far the union of the balls reaches beyond the solid, estimated on its boundary [m]."""
    b = _boundary_points(centres, radii)
    return float(np.max(solid.outside_distance(b))) if len(b) else 0.0


def _union_volume(centres: np.ndarray, radii: np.ndarray, solid: _Solid, rng: np.random.Generator,
                  n: int = 40_000) -> tuple[float, float]:
    """Monte Carlo: (volume of the union of balls, volume of the union outside the solid) [m^3]."""
    lo = np.min(centres - radii[:, None], axis=0)
    hi = np.max(centres + radii[:, None], axis=0)
    x = rng.uniform(lo, hi, (n, 3))
    inside = np.zeros(n, bool)
    for c, r in zip(centres, radii):
        inside |= np.sum((x - c) ** 2, axis=1) <= r * r
    box = float(np.prod(hi - lo))
    return box * inside.mean(), box * (inside & ~solid.contains(x)).mean()


def fit_geometry(geom, mesh=None, *, tol: float = OUTER_TOLERANCE, n_fine: int = MAX_SPHERES,
                 n_coarse: int = COARSE_SPHERES) -> GeometrySpheres:
    """The sphere sets of one Coal geometry (and of its original mesh, if it replaced one), in its frame [m].

    Args:
        geom: The shape Coal tests against the scene (a primitive or the hull).
        mesh: The original BVH mesh the hull stands for (mesh-backed geometries), else ``None``.
        tol: Outer tolerance of the fine spheres [m] (:data:`OUTER_TOLERANCE`).
        n_fine, n_coarse: Largest number of fine and of coarse spheres per set.

    The fit is deterministic (no random numbers).
    """
    swept = float(geom.getSweptSphereRadius()) if hasattr(geom, "getSweptSphereRadius") else 0.0
    t0 = time.perf_counter()
    if isinstance(geom, coal.Sphere):
        r = float(geom.radius)
        one = np.zeros((1, 3))
        ro, ri = np.array([r + swept + ROUND_OFF]), np.array([max(r - ROUND_OFF, 0.0)])
        tree = SphereTree(one, ro, ri, np.array([[0, 1]], dtype=np.int64), one, ro, ri)
        stats = {"volume_m3": 4 / 3 * math.pi * r ** 3, "overshoot_bound_m": swept, "proof": "the sphere itself"}
        return GeometrySpheres("sphere", tree, SphereTree.empty(), stats)
    solid = _solid_of(geom)
    if solid is None:
        return GeometrySpheres("none", SphereTree.empty(), SphereTree.empty(),
                               {"proof": f"not fitted: {type(geom).__name__} is not a shape we know"})
    tree = _fit_solid(solid, tol, n_fine, n_coarse)
    bound = _BOUND.pop(id(tree), math.nan)
    if swept:
        tree = dataclasses.replace(tree, coarse_outer=tree.coarse_outer + swept, fine_outer=tree.fine_outer + swept)
    what = {"convex": "hull", "box": "box"}.get(solid.kind, f"polytope circumscribing the {solid.kind}")
    stats = {"volume_m3": solid.volume, "overshoot_bound_m": bound + swept,
             "proof": f"the {what} is cut by boxes into convex pieces; each fine sphere holds every vertex of its "
                      "piece, each coarse sphere every vertex of the union of its children's pieces (a ball contains"
                      " a convex polytope iff it holds its vertices); inner radius = exact depth of the centre"}
    surface = SphereTree.empty()
    if mesh is not None:
        surface, n_tris, n_pieces = _fit_surface(mesh, solid, tol, int(SURFACE_FACTOR * n_fine),
                                                 int(round(SURFACE_FACTOR ** 0.5 * n_coarse)))
        stats.update({"surface_overshoot_bound_m": _BOUND.pop(id(surface), math.nan),
                      "surface_triangles": int(n_tris), "surface_pieces": int(n_pieces),
                      "surface_proof": f"every mesh triangle split into pieces of edges <= {TRIANGLE_EDGE * 1e3:g} mm,"
                                       " each piece inside the fine sphere (and its coarse parent) holding its "
                                       "three vertices"})
    stats["fit_time_s"] = time.perf_counter() - t0
    return GeometrySpheres(solid.kind, tree, surface, stats)


def geometry_quality(gs: GeometrySpheres, geom, *, n: int = 40_000, seed: int = 0) -> dict:
    """Measured quality of a fit (for reports): excess volume, overshoot, inner volume [-, m].

    ``excess_volume``: the volume of the union of the fine outer spheres outside the solid, over the
    solid's volume (Monte Carlo, ``n`` seeded points); ``overshoot_m``: how far that union reaches
    beyond the solid (on points of its boundary; at most the proven bound); ``inner_volume_fraction``:
    the share of the solid the inner spheres fill.
    """
    solid = _solid_of(geom)
    t = gs.solid
    if solid is None or not len(t.fine_outer):
        return {}
    rng = np.random.default_rng(_SEED + seed)
    _, excess = _union_volume(t.fine, t.fine_outer, solid, rng, n)
    ri = t.fine_inner
    ivol, _ = _union_volume(t.fine[ri > 0], ri[ri > 0], solid, rng, n) if np.any(ri > 0) else (0.0, 0.0)
    # a check of the proof: every vertex of the polytope, and seeded points of the solid, in a fine sphere
    x = np.vstack([solid.V, solid.sample(2000, rng)])
    inside = np.zeros(len(x), bool)
    for c, r in zip(t.fine, t.fine_outer):
        inside |= np.sum((x - c) ** 2, axis=1) <= r * r
    return {"points_checked": int(len(x)), "points_inside": int(inside.sum()),
            "excess_volume": excess / solid.volume, "overshoot_m": _overshoot(solid, t.fine, t.fine_outer),
            "coarse_overshoot_m": _overshoot(solid, t.coarse, t.coarse_outer),
            "inner_volume_fraction": min(ivol / solid.volume, 1.0)}


# ----------------------------------------------------------------------
# the cache
def cache_dir() -> Path | None:
    """Where fits are cached: ``$VFPLAN_CACHE``, else ``$XDG_CACHE_HOME/vfplan-pin``, else ``~/.cache/vfplan-pin``.

    Returns ``None`` when it cannot be created or written (the fit is then kept in memory only).
    """
    env = os.environ.get("VFPLAN_CACHE")
    if env:
        base = Path(env)
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        base = (Path(xdg) if xdg else Path.home() / ".cache") / "vfplan-pin"
    d = base / "spheres"
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return d if os.access(d, os.W_OK) else None


def _geometry_bytes(geom, mesh) -> bytes:
    h = hashlib.sha256(type(geom).__name__.encode())
    if isinstance(geom, coal.Box):
        h.update(np.asarray(geom.halfSide, float).tobytes())
    elif isinstance(geom, (coal.Cylinder, coal.Capsule)):
        h.update(np.array([geom.radius, geom.halfLength], float).tobytes())
    elif isinstance(geom, coal.Sphere):
        h.update(np.array([geom.radius], float).tobytes())
    elif isinstance(geom, coal.ConvexBase):
        h.update(np.asarray(geom.points(), float).tobytes())
    if hasattr(geom, "getSweptSphereRadius"):
        h.update(np.array([geom.getSweptSphereRadius()], float).tobytes())
    if mesh is not None:
        h.update(np.asarray(mesh.vertices(), float).tobytes())
        h.update(np.int64(mesh.num_tris).tobytes())
    return h.digest()


def _key(robot: Robot, tol: float, n_fine: int, n_coarse: int, surface: bool = True) -> str:
    params: list = [FIT_VERSION, tol, n_fine, n_coarse, SURFACE_FACTOR, TRIANGLE_EDGE, CYLINDER_SIDES,
                    CAPSULE_DIRECTIONS, ROUND_OFF]
    if not surface:  # (the surface sets' key as before: their cached fits stay valid)
        params.append("solids only")
    h = hashlib.sha256(json.dumps(params).encode())
    for i, g in enumerate(robot.collision_model.geometryObjects):
        h.update(_geometry_bytes(g.geometry, robot.meshes.get(i)))
    return h.hexdigest()[:24]


def _save(path: Path, geoms: tuple[GeometrySpheres, ...]) -> None:
    arrays: dict[str, np.ndarray] = {}
    meta = []
    for i, g in enumerate(geoms):
        for which in ("solid", "surface"):
            tree = getattr(g, which)
            for name in _TREE_FIELDS:
                arrays[f"{i}_{which}_{name}"] = getattr(tree, name)
        meta.append({"kind": g.kind, "stats": g.stats})
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **arrays)  # type: ignore[arg-type]
        os.replace(tmp, path)
    except OSError:
        Path(tmp).unlink(missing_ok=True)


def _load(path: Path, n: int) -> tuple[GeometrySpheres, ...] | None:
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(bytes(z["meta"]).decode())
            if len(meta) != n:
                return None
            def tree(i: int, w: str) -> SphereTree:
                return SphereTree(*(z[f"{i}_{w}_{f}"] for f in _TREE_FIELDS))

            return tuple(GeometrySpheres(m["kind"], tree(i, "solid"), tree(i, "surface"), m["stats"])
                         for i, m in enumerate(meta))
    except (OSError, ValueError, KeyError):
        return None


_MEMORY: dict[str, RobotSpheres] = {}


def robot_spheres(robot: Robot, *, tol: float = OUTER_TOLERANCE, n_fine: int = MAX_SPHERES,
                  n_coarse: int = COARSE_SPHERES, surface: bool = True, use_cache: bool = True) -> RobotSpheres:
    """The fitted sphere sets of every collision geometry of ``robot`` (from the cache, or fitted and cached).

    Args:
        robot: The robot (its collision geometries and, for mesh-backed ones, ``robot.meshes``).
        tol: Outer tolerance [m].
        n_fine, n_coarse: Largest number of fine and coarse spheres per set.
        surface: Fit the sets over the meshes' triangles too (``False``: the solids only, every
            ``surface`` tree empty; what a bound on the solids' distances needs, in a fraction of the time).
        use_cache: Read and write the cache file (memory and disk); ``False`` always fits afresh.
    """
    key = _key(robot, tol, n_fine, n_coarse, surface)
    if use_cache and key in _MEMORY:
        return _MEMORY[key]
    d = cache_dir() if use_cache else None
    path = d / f"{_safe(robot.name)}-{key}.npz" if d is not None else None
    geoms = _load(path, len(robot.collision_model.geometryObjects)) if path is not None and path.is_file() else None
    t_fit = 0.0
    if geoms is None:
        t0 = time.perf_counter()
        geoms = tuple(fit_geometry(g.geometry, robot.meshes.get(i) if surface else None, tol=tol, n_fine=n_fine,
                                   n_coarse=n_coarse)
                      for i, g in enumerate(robot.collision_model.geometryObjects))
        t_fit = time.perf_counter() - t0
        if path is not None:
            _save(path, geoms)
    out = RobotSpheres(geoms, key, t_fit, path)
    if use_cache:
        _MEMORY[key] = out
    return out


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name)[:60] or "robot"
