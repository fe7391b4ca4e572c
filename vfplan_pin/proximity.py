"""Obstacle points P_ob for the 3D-F2 field: one per (ellipsoid, obstacle).

The force on an ellipsoid comes from each obstacle's most-penetrating point, so
that sampling an obstacle more finely does not multiply the force:

* **Primitives and meshes**: Coal's exact nearest point between the link
  segment P1P2 and each convex part; the part whose point has the smallest Cx
  (eq (11)) represents the obstacle.  The Euclidean nearest point to the segment
  is not always the point of smallest Cx (they coincide for points abeam the
  segment); we accept this, it is exact where the field is strongest.
  When the segment itself penetrates a part, Coal's witness lies on the exit
  face, on the far side of the segment, where eq (13) would point the wrong
  way; we then also return Coal's separating direction (``-normal``) and the
  field pushes along it.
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
    """

    def __init__(self, obstacles: Sequence[Obstacle], segment_lengths: Sequence[float]):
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
        self._segments = [coal.Capsule(0.0, float(L)) for L in segment_lengths]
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
                tf_seg = coal.Transform3s(rot, mid)
                seg = self._segments[k]
                best: dict[int, tuple[np.ndarray, float, np.ndarray | None]] = {}
                req, res = self._req, self._res
                for i in near:
                    oi, shape, tf, _ = self._shape_parts[i]
                    res.clear()
                    d = coal.distance(seg, tf_seg, shape, tf, req, res)
                    p_ob = np.array(res.getNearestPoint2())
                    cx = (math.dist(p_ob, p1) + math.dist(p_ob, p2)) / L
                    push = -np.array(res.normal) if d < 0.0 else None
                    if push is not None:
                        cx = 1.0  # the segment itself is inside: deepest possible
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
