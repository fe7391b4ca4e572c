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
(centre (P1+P2)/2, radius |L| (Kp + Er) / 2) are queried: beyond it the force is
exactly zero, so the cull changes nothing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import coal
import numpy as np
import pinocchio as pin

from .obstacles import Obstacle

__all__ = ["ObstacleProximity"]

_EZ = np.array([0.0, 0.0, 1.0])


class ObstacleProximity:
    """Finds P_ob for a link segment against a fixed set of obstacles.

    Args:
        obstacles: The scene's obstacles (their Coal shapes stay referenced here).
        segment_lengths: |L| of each ellipsoid [m].
        kps: Kp of each ellipsoid [-].
    """

    def __init__(self, obstacles: Sequence[Obstacle], segment_lengths: Sequence[float], kps: Sequence[float]):
        self.obstacles = list(obstacles)
        self._shape_parts: list[tuple[int, object, coal.Transform3s, np.ndarray]] = []
        lo, hi, owner = [], [], []
        self._clouds: list[int] = []
        for oi, ob in enumerate(self.obstacles):
            if ob.points is not None:
                self._clouds.append(oi)
                continue
            for shape, tf, pl in zip(ob.shapes, ob.transforms, ob.placements):
                self._shape_parts.append((oi, shape, tf, np.asarray(pl.translation)))
            lo.append(ob.aabb_min)
            hi.append(ob.aabb_max)
            owner.extend([oi] * ob.n_parts)
        self._lo = np.vstack(lo) if lo else np.zeros((0, 3))
        self._hi = np.vstack(hi) if hi else np.zeros((0, 3))
        self._owner = np.array(owner, dtype=int)
        # D_min as a Coal ellipsoid, major axis along local z: a = Kp L / 2, b = sqrt(a^2 - (L/2)^2)
        self._ellipsoids = []
        for L, kp in zip(segment_lengths, kps):
            a = 0.5 * float(kp) * float(L)
            b = math.sqrt(max(a * a - 0.25 * float(L) ** 2, 1e-12))
            self._ellipsoids.append(coal.Ellipsoid(b, b, a))
        self._req = coal.DistanceRequest()
        self._res = coal.DistanceResult()

    def nearest(self, k: int, p1: np.ndarray, p2: np.ndarray, reach: float) -> list[tuple[int, np.ndarray, float, np.ndarray | None]]:
        """The most-penetrating point of every obstacle within ``reach`` of the segment centre.

        Args:
            k: Ellipsoid index (selects the pre-built Coal segment).
            p1, p2: World foci [m].
            reach: Bounding radius of D_max about the centre [m].

        Returns:
            ``(obstacle_index, P_ob, Cx, push)`` per obstacle that may be inside
            D_max; ``push`` is a unit separating direction when the segment
            penetrates the obstacle, else ``None``.
        """
        mid = 0.5 * (p1 + p2)
        axis = p2 - p1
        L = math.sqrt(float(axis @ axis))
        out: list[tuple[int, np.ndarray, float, np.ndarray | None]] = []
        if len(self._owner):
            gap = np.maximum(np.maximum(self._lo - mid, mid - self._hi), 0.0)
            near = np.flatnonzero(np.einsum("ij,ij->i", gap, gap) <= reach * reach)
            if len(near):
                rot = pin.Quaternion.FromTwoVectors(_EZ, axis / L).matrix()
                tf_ell = coal.Transform3s(rot, mid)
                ell = self._ellipsoids[k]
                u = axis / L
                best: dict[int, tuple[np.ndarray, float, np.ndarray | None]] = {}
                req, res = self._req, self._res
                for i in near:
                    oi, shape, tf, _ = self._shape_parts[i]
                    res.clear()
                    d = coal.distance(ell, tf_ell, shape, tf, req, res)
                    p_ob = np.array(res.getNearestPoint2())
                    cx = (math.dist(p_ob, p1) + math.dist(p_ob, p2)) / L
                    push = None
                    if d < 0.0:
                        # eq (13) points from P_ob to the axis; if Coal's separating
                        # direction disagrees, P_ob is across the axis: push along it
                        sep = -np.array(res.normal)
                        r1 = p1 - p_ob
                        perp = r1 - float(r1 @ u) * u
                        if float(perp @ sep) <= 0.0:
                            push = sep
                    if oi not in best or cx < best[oi][1]:
                        best[oi] = (p_ob, cx, push)
                out.extend((oi, p, cx, push) for oi, (p, cx, push) in best.items())
        for oi in self._clouds:
            ob = self.obstacles[oi]
            idx = ob.kdtree.query_ball_point(mid, reach)
            if not idx:
                continue
            pts = ob.points[idx]
            cx = (np.linalg.norm(pts - p1, axis=1) + np.linalg.norm(pts - p2, axis=1)) / L
            j = int(np.argmin(cx))
            out.append((oi, pts[j].copy(), float(cx[j]), None))
        return out
