"""Proven lower bounds of the dampers' pair distances from the links' outer spheres: Coal asked less often.

A damper measures a pair with Coal only when the pair may be within its reach
(d_i plus the pair's largest margin; :func:`~vfplan_pin.engine.safety.rows.candidates`).
The temporal bound that decides it (the last distance, lowered by how far the
sides can have moved since) is loose when the arm moves fast: every joint's
speed times the longest lever.  At such cycles the Panda's 44 self pairs and
the scene's pairs were measured nearly all at once, none of the self pairs
within reach (about 190 us of a 0.8-1.2 ms cycle in the slowest 1 %).

Here each collision geometry carries the outer spheres of its solid
(:mod:`vfplan_pin.model.spheres`: the fine spheres cover the solid Coal tests,
each coarse sphere the part its fine children cover).  For a pair of geometries
A and B covered by spheres ``(c_i, r_i)`` and ``(c_j, r_j)``::

    d(A, B) >= min_ij ( |c_i - c_j| - r_i - r_j )

and against an obstacle part inside the world box ``[lo, hi]`` (its
``aabb_min``/``aabb_max``), ``d >= min_i ( dist(c_i, box) - r_i )``.  Coarse
pairs are tried first, and only those closer than the reach are refined on
their children (``max`` of the coarse and of the children's bound).  A pair
whose bound reaches its reach gives no row, as Coal's distance would show:
it is dropped, and its bound raises the temporal one.  So the rows are the
same, bit for bit, with fewer Coal queries (``tests/test_sphere_bounds.py``).

The spheres are the solids' only (``robot_spheres(..., surface=False)``, fitted
once per robot and machine, about 0.8 s for the Panda, then read from the cache);
a robot whose joints are not all one-coordinate revolute or prismatic, or a
geometry left unfitted, gets no bound (its pairs go to Coal as before).
"""

from __future__ import annotations

import math

import numpy as np

from vfplan_pin._jit import njit
from vfplan_pin.model import sphere_kernels as sk
from vfplan_pin.model.fast_validity import joint_chain
from vfplan_pin.model.robot import Robot
from vfplan_pin.model.spheres import RobotSpheres, robot_spheres

__all__ = ["SphereBounds", "LAYER_FINE_SPHERES", "LAYER_COARSE_SPHERES", "filter_candidates"]

#: The layer's fit: at most this many fine and coarse spheres per solid (0.76 s for the Panda's solids).
LAYER_FINE_SPHERES = 32
LAYER_COARSE_SPHERES = 8


class SphereBounds:
    """The outer spheres of an arm's collision solids, placed at the cycle's configuration.

    Args:
        robot: The arm.
        spheres: Its fitted spheres (default the layer's fit of the solids, cached).

    Attributes:
        supported: ``False``: no bound for this robot (see the module docstring).
        centres, radii: (n, 3) world centres [m] at the last :meth:`update`, (n,) radii [m]: every
            geometry's coarse spheres, then the fine ones.
        coarse: (n_geometries, 2) each geometry's range of coarse spheres (empty: no bound).
        children: (n, 2) each coarse sphere's range of fine spheres.
        joint_rotations, joint_positions: (njoints, 3, 3), (njoints, 3): every joint's world placement at
            the last :meth:`update` (the compiled kinematics, equal to Pinocchio's ``oMi`` to 1e-12).
    """

    def __init__(self, robot: Robot, spheres: RobotSpheres | None = None):
        chain = joint_chain(robot.model)
        self.supported = chain is not None
        geoms = robot.collision_model.geometryObjects
        n_geoms = len(geoms)
        self.coarse = np.zeros((n_geoms, 2), dtype=np.int64)
        self.children = np.zeros((0, 2), dtype=np.int64)
        self.centres = np.zeros((0, 3))
        self.radii = np.zeros(0)
        if chain is None:
            return
        self._chain = chain
        rs = spheres if spheres is not None else robot_spheres(
            robot, n_fine=LAYER_FINE_SPHERES, n_coarse=LAYER_COARSE_SPHERES, surface=False)
        coarse_c: list[np.ndarray] = []
        kids: list[np.ndarray] = []
        fine_c: list[np.ndarray] = []
        coarse_r: list[float] = []
        fine_r: list[float] = []
        coarse_j: list[int] = []
        fine_j: list[int] = []
        n_fine = 0
        for g, (go, gs) in enumerate(zip(geoms, rs.geometries, strict=True)):
            tree = gs.solid
            j, M = int(go.parentJoint), go.placement
            nc = len(tree.coarse_outer) if gs.fitted else 0
            start = len(coarse_r)
            self.coarse[g] = (start, start + nc)
            if nc == 0:
                continue
            coarse_c.append(tree.coarse @ M.rotation.T + M.translation)
            coarse_r.extend(np.asarray(tree.coarse_outer, float).tolist())
            coarse_j.extend([j] * nc)
            kids.append(np.asarray(tree.children, np.int64) + n_fine)
            fine_c.append(tree.fine @ M.rotation.T + M.translation)
            fine_r.extend(np.asarray(tree.fine_outer, float).tolist())
            fine_j.extend([j] * len(tree.fine_outer))
            n_fine += len(tree.fine_outer)
        n_c = len(coarse_r)
        self._local = np.vstack(coarse_c + fine_c) if n_c else np.zeros((0, 3))
        self._joint = np.array(coarse_j + fine_j, dtype=np.int64)
        self.radii = np.array(coarse_r + fine_r, float)
        self.children = (np.vstack(kids) + n_c) if kids else np.zeros((0, 2), dtype=np.int64)
        self.centres = np.zeros((len(self.radii), 3))
        nj = robot.model.njoints
        self._R = np.zeros((nj, 3, 3))
        self._p = np.zeros((nj, 3))
        self.joint_rotations, self.joint_positions = self._R, self._p

    def update(self, q: np.ndarray) -> None:
        """Place every sphere at configuration ``q`` [rad] (one compiled pass)."""
        if not self.supported or len(self.radii) == 0:
            return
        c = self._chain
        sk.sphere_centres(q, c["parent"], c["kind"], c["axis"], c["R0"], c["p0"], c["iq"], self._joint, self._local,
                          self._R, self._p, self.centres)


@njit(inline="always")
def _sphere_gap(X, r, i, j):
    dx, dy, dz = X[i, 0] - X[j, 0], X[i, 1] - X[j, 1], X[i, 2] - X[j, 2]
    return math.sqrt(dx * dx + dy * dy + dz * dz) - r[i] - r[j]


@njit(inline="always")
def _box_gap(X, r, i, lo, hi):
    s = 0.0
    for a in range(3):
        x = X[i, a]
        e = lo[a] - x if x < lo[a] else (x - hi[a] if x > hi[a] else 0.0)
        s += e * e
    return math.sqrt(s) - r[i]


@njit
def _spheres_spheres(a0, a1, b0, b1, child, X, r, limit):
    """A lower bound of the distance between two covered solids [m] (stops once it is below ``limit``)."""
    best = np.inf
    for i in range(a0, a1):
        for j in range(b0, b1):
            dc = _sphere_gap(X, r, i, j)
            if dc < limit:
                fm = np.inf
                for u in range(child[i, 0], child[i, 1]):
                    for v in range(child[j, 0], child[j, 1]):
                        fm = min(fm, _sphere_gap(X, r, u, v))
                dc = max(dc, fm)
                if dc < limit:
                    return dc
            best = min(best, dc)
    return best


@njit
def _spheres_box(a0, a1, child, X, r, lo, hi, limit):
    """A lower bound of the distance between a covered solid and anything inside the box ``[lo, hi]`` [m]."""
    best = np.inf
    for i in range(a0, a1):
        dc = _box_gap(X, r, i, lo, hi)
        if dc < limit:
            fm = np.inf
            for u in range(child[i, 0], child[i, 1]):
                fm = min(fm, _box_gap(X, r, u, lo, hi))
            dc = max(dc, fm)
            if dc < limit:
                return dc
        best = min(best, dc)
    return best


@njit
def filter_candidates(cand, n, geom_a, geom_b, part, coarse, child, X, r, box_lo, box_hi, reach, d_lb):
    """Drop from ``cand[:n]`` the pairs the spheres prove beyond their reach; returns how many are left.

    Pair k is geometry ``geom_a[k]`` against geometry ``geom_b[k]`` of the same arm (a self pair), or,
    when ``geom_b[k] < 0``, against the box ``box_lo[part[k]], box_hi[part[k]]`` of an obstacle part.
    A geometry with no spheres gives no bound.  A dropped pair's ``d_lb[k]`` is raised to its bound.
    """
    m = 0
    for t in range(n):
        k = cand[t]
        a = geom_a[k]
        a0, a1 = coarse[a, 0], coarse[a, 1]
        lb = -np.inf
        if a1 > a0:
            b = geom_b[k]
            if b >= 0:
                b0, b1 = coarse[b, 0], coarse[b, 1]
                if b1 > b0:
                    lb = _spheres_spheres(a0, a1, b0, b1, child, X, r, reach[k])
            else:
                p = part[k]
                lb = _spheres_box(a0, a1, child, X, r, box_lo[p], box_hi[p], reach[k])
        if lb >= reach[k]:
            if lb > d_lb[k]:
                d_lb[k] = lb
        else:
            cand[m] = k
            m += 1
    return m
