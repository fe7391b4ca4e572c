"""Obstacle points P_ob for the 3D-F2 field: one per (ellipsoid, obstacle).

The force on an ellipsoid comes from each obstacle's most-penetrating point, so
that sampling an obstacle more finely does not multiply the force:

* **Primitives and meshes**: Coal's witness point on each convex part for its
  distance to the ellipsoid D_min itself (GJK outside, EPA's deepest point when
  they overlap); the part whose witness has the smallest Cx (eq (11)) stands
  for the obstacle.  The Euclidean nearest point to D_min is not always the
  point of smallest Cx, but it is close (D_min is a level set of Cx), and
  inside D_min only Cx < Kp matters (the force is then within 0.7 % of Kf).
  We first used the nearest point to the *segment* P1P2: it misjudged oblique
  approaches so badly that a wrist hit the plate at Cx = 1.19 > Kp = 1.15.
  When the obstacle reaches across the link axis, the direction of eq (13)
  would pull the link into it; we then also return Coal's separating
  direction (``-normal``) and the field pushes along it.
* **Point clouds**: a KD-tree ball query around the ellipsoid centre, then the
  point of smallest Cx.

Only parts whose bounding box reaches the D_max ellipsoid's bounding sphere
(centre (P1+P2)/2, radius |L| (Kp + Er) / 2) are queried (one compiled cull,
:func:`~vfplan_pin.forces.kernels.cull`): beyond it the force is exactly zero,
so the cull changes nothing.  D_min is rigid in its link's frame, so each
ellipsoid's Coal placement is its joint's placement times a constant.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from vfplan_pin.forces import kernels
from vfplan_pin.model.obstacles import Obstacle

__all__ = ["ObstacleProximity", "Candidates"]

_EZ = np.array([0.0, 0.0, 1.0])


@dataclass
class Candidates:
    """P_ob of every (ellipsoid, obstacle) pair that may be inside D_max (rows), views into reused buffers.

    Attributes:
        k: (m,) ellipsoid index.
        point: (m, 3) P_ob [m].
        cx: (m,) its Cx, eq (11) [-].
        push: (m, 3) a unit separating direction when the obstacle reaches across the link axis, else NaN.
        fallback: (m, 3) the obstacle's centre (used only when P_ob lies on the link segment) [m].
        obstacle: (m,) obstacle index.
    """

    k: np.ndarray
    point: np.ndarray
    cx: np.ndarray
    push: np.ndarray
    fallback: np.ndarray
    obstacle: np.ndarray


class ObstacleProximity:
    """Finds P_ob for every ellipsoid against a fixed set of obstacles.

    Args:
        obstacles: The scene's obstacles (their Coal shapes stay referenced here).
        segment_lengths: |L| of each ellipsoid [m].
        kps: Kp of each ellipsoid [-].
        foci_local: (n_ell, 2, 3) foci in their joint frames [m] (for the ellipsoids' Coal placements).
    """

    def __init__(self, obstacles: Sequence[Obstacle], segment_lengths: Sequence[float], kps: Sequence[float],
                 foci_local: np.ndarray | None = None):
        self.obstacles = list(obstacles)
        self._shape_parts: list[tuple[int, object, coal.Transform3s]] = []
        lo, hi = [], []
        self._clouds: list[int] = []
        for oi, ob in enumerate(self.obstacles):
            if ob.points is not None:
                self._clouds.append(oi)
                continue
            for shape, tf in zip(ob.shapes, ob.transforms, strict=True):
                self._shape_parts.append((oi, shape, tf))
            lo.append(ob.aabb_min)
            hi.append(ob.aabb_max)
        lo_a = np.vstack(lo) if lo else np.zeros((0, 3))
        hi_a = np.vstack(hi) if hi else np.zeros((0, 3))
        self._centre = np.ascontiguousarray(0.5 * (lo_a + hi_a))
        self._half = np.ascontiguousarray(0.5 * (hi_a - lo_a))
        self._centres = np.array([np.mean([pl.translation for pl in ob.placements], axis=0) if ob.points is None
                                  else ob.points.mean(axis=0) for ob in self.obstacles]).reshape(-1, 3)
        n_ell = len(segment_lengths)
        self.n_ell = n_ell
        self.lengths = np.asarray(segment_lengths, float)
        # D_min as a Coal ellipsoid, major axis along local z: a = Kp L / 2, b = sqrt(a^2 - (L/2)^2)
        self._ellipsoids = []
        for L, kp in zip(segment_lengths, kps, strict=True):
            a = 0.5 * float(kp) * float(L)
            b = math.sqrt(max(a * a - 0.25 * float(L) ** 2, 1e-12))
            self._ellipsoids.append(coal.Ellipsoid(b, b, a))
        # each ellipsoid's placement in its joint frame: centre and a rotation taking z onto the axis
        self._local_R = np.zeros((n_ell, 3, 3))
        self._local_c = np.zeros((n_ell, 3))
        if foci_local is not None:
            for k in range(n_ell):
                p1, p2 = foci_local[k]
                self._local_c[k] = 0.5 * (p1 + p2)
                self._local_R[k] = pin.Quaternion.FromTwoVectors(_EZ, (p2 - p1) / np.linalg.norm(p2 - p1)).matrix()
        self._functors: dict[tuple[int, int], object] = {}
        self._tf = coal.Transform3s()
        self._req = coal.DistanceRequest()
        self._res = coal.DistanceResult()
        n_parts = len(self._shape_parts)
        cap = max(1, n_ell * (n_parts + len(self._clouds)))
        self._pairs = np.zeros((max(1, n_ell * n_parts), 2), dtype=np.int64)
        self._k = np.zeros(cap, dtype=np.int64)
        self._p = np.zeros((cap, 3))
        self._cx = np.zeros(cap)
        self._push = np.full((cap, 3), np.nan)
        self._fb = np.full((cap, 3), np.nan)
        self._ob = np.zeros(cap, dtype=np.int64)

    def candidates(self, foci: np.ndarray, reaches: np.ndarray, placements: np.ndarray | None = None,
                   slots: np.ndarray | None = None) -> Candidates:
        """P_ob of every obstacle that may be inside some D_max (see the module docstring).

        Args:
            foci: World foci, shape (n_ell, 2, 3) [m].
            reaches: Bounding radius of each D_max about its centre, shape (n_ell,) [m].
            placements, slots: The joints' world placements (n, 4, 4) and each
                ellipsoid's row in them; ``None``: placements from the foci.
        """
        m = 0
        if len(self._shape_parts):
            n_pairs = kernels.cull(foci, reaches, self._centre, self._half, self._pairs)
            best: dict[tuple[int, int], int] = {}
            last_k = -1
            tf_ell = self._tf
            req, res = self._req, self._res
            for r in range(n_pairs):
                k, i = int(self._pairs[r, 0]), int(self._pairs[r, 1])
                if k != last_k:
                    self._place(tf_ell, k, foci, placements, slots)
                    last_k = k
                    p1l, p2l = foci[k, 0].tolist(), foci[k, 1].tolist()
                    L = self.lengths[k]
                oi, shape, tf = self._shape_parts[i]
                f = self._functors.get((k, i))
                if f is None:
                    f = self._functors[(k, i)] = coal.ComputeDistance(self._ellipsoids[k], shape)
                res.clear()
                d = f(tf_ell, tf, req, res)
                p_ob = res.getNearestPoint2()
                pl = p_ob.tolist()
                cx = (math.dist(pl, p1l) + math.dist(pl, p2l)) / L
                j = best.get((k, oi))
                if j is not None and cx >= self._cx[j]:
                    continue
                if j is None:
                    j = best[(k, oi)] = m
                    m += 1
                self._k[j], self._cx[j], self._ob[j] = k, cx, oi
                self._p[j] = p_ob
                self._fb[j] = self._centres[oi]
                self._push[j] = np.nan
                if d < 0.0:
                    # eq (13) points from P_ob to its foot on the link segment; if Coal's
                    # separating direction disagrees, P_ob is across the axis: push along it
                    sep = -np.asarray(res.normal)
                    a = foci[k, 0]
                    u = (foci[k, 1] - a) / L
                    foot = a + min(max(float((p_ob - a) @ u), 0.0), L) * u
                    if float((foot - p_ob) @ sep) <= 0.0:
                        self._push[j] = sep
        for oi in self._clouds:
            ob = self.obstacles[oi]
            for k in range(self.n_ell):
                p1, p2 = foci[k, 0], foci[k, 1]
                idx = ob.kdtree.query_ball_point(0.5 * (p1 + p2), reaches[k])
                if not idx:
                    continue
                pts = ob.points[idx]
                cxs = (np.linalg.norm(pts - p1, axis=1) + np.linalg.norm(pts - p2, axis=1)) / self.lengths[k]
                j = int(np.argmin(cxs))
                self._k[m], self._cx[m], self._ob[m] = k, float(cxs[j]), oi
                self._p[m] = pts[j]
                self._push[m] = np.nan
                self._fb[m] = self._centres[oi]
                m += 1
        return Candidates(self._k[:m], self._p[:m], self._cx[:m], self._push[:m], self._fb[:m], self._ob[:m])

    def _place(self, tf: coal.Transform3s, k: int, foci: np.ndarray, placements, slots) -> None:
        if placements is not None and slots is not None:
            M = placements[slots[k]]
            R = M[:3, :3]
            tf.setRotation(R @ self._local_R[k])
            tf.setTranslation(R @ self._local_c[k] + M[:3, 3])
            return
        p1, p2 = foci[k, 0], foci[k, 1]
        u = (p2 - p1) / np.linalg.norm(p2 - p1)
        tf.setTranslation(0.5 * (p1 + p2))
        tf.setRotation(pin.Quaternion.FromTwoVectors(_EZ, u).matrix())

    def nearest(self, k: int, p1: np.ndarray, p2: np.ndarray,
                reach: float) -> list[tuple[int, np.ndarray, float, np.ndarray | None]]:
        """``(obstacle, P_ob, Cx, push)`` of every obstacle near ellipsoid ``k`` at foci (p1, p2) (for inspection)."""
        foci = np.full((self.n_ell, 2, 3), 1e9)  # far away: nothing near the other ellipsoids
        foci[:, 1, 0] += 1.0
        foci[k, 0], foci[k, 1] = p1, p2
        reaches = np.zeros(self.n_ell)
        reaches[k] = reach
        c = self.candidates(foci, reaches)
        return [(int(c.obstacle[j]), c.point[j].copy(), float(c.cx[j]),
                 None if np.isnan(c.push[j, 0]) else c.push[j].copy()) for j in range(len(c.k))]
