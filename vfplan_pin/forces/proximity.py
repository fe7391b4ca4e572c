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

from vfplan_pin.model.obstacles import Obstacle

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
        lo_a = np.vstack(lo) if lo else np.zeros((0, 3))
        hi_a = np.vstack(hi) if hi else np.zeros((0, 3))
        self._centre = 0.5 * (lo_a + hi_a)
        self._half = 0.5 * (hi_a - lo_a)
        self._owner = np.array(owner, dtype=int)
        # D_min as a Coal ellipsoid, major axis along local z: a = Kp L / 2, b = sqrt(a^2 - (L/2)^2)
        self._ellipsoids = []
        for L, kp in zip(segment_lengths, kps):
            a = 0.5 * float(kp) * float(L)
            b = math.sqrt(max(a * a - 0.25 * float(L) ** 2, 1e-12))
            self._ellipsoids.append(coal.Ellipsoid(b, b, a))
        self._tf = coal.Transform3s()
        self._req = coal.DistanceRequest()
        self._res = coal.DistanceResult()

    def nearest_all(self, foci: np.ndarray, reaches: np.ndarray) -> list[list[tuple[int, np.ndarray, float, np.ndarray | None]]]:
        """The most-penetrating point of every obstacle near every ellipsoid.

        Args:
            foci: World foci, shape (n_ell, 2, 3) [m].
            reaches: Bounding radius of each D_max about its centre, shape (n_ell,) [m].

        Returns:
            Per ellipsoid, ``(obstacle_index, P_ob, Cx, push)`` for every
            obstacle that may be inside its D_max; ``push`` is a unit separating
            direction when the obstacle reaches across the link axis, else ``None``.
        """
        n_ell = len(foci)
        mids = 0.5 * (foci[:, 0] + foci[:, 1])
        out: list[list[tuple[int, np.ndarray, float, np.ndarray | None]]] = [[] for _ in range(n_ell)]
        if len(self._owner):
            # one vectorised AABB cull for all (ellipsoid, part) pairs
            gap = np.abs(mids[:, None] - self._centre[None])
            gap -= self._half[None]
            np.maximum(gap, 0.0, out=gap)
            near = np.einsum("kij,kij->ki", gap, gap) <= (reaches * reaches)[:, None]
            for k, i in zip(*np.nonzero(near)):
                out[k].append(int(i))  # type: ignore[arg-type]
            for k in range(n_ell):
                parts = out[k]
                if not parts:
                    continue
                out[k] = self._shape_candidates(k, foci[k, 0], foci[k, 1], mids[k], parts)  # type: ignore[arg-type]
        for oi in self._clouds:
            ob = self.obstacles[oi]
            for k in range(n_ell):
                p1, p2 = foci[k, 0], foci[k, 1]
                idx = ob.kdtree.query_ball_point(mids[k], reaches[k])
                if not idx:
                    continue
                pts = ob.points[idx]
                L = math.dist(p1, p2)
                cx = (np.linalg.norm(pts - p1, axis=1) + np.linalg.norm(pts - p2, axis=1)) / L
                j = int(np.argmin(cx))
                out[k].append((oi, pts[j].copy(), float(cx[j]), None))
        return out

    def nearest(self, k: int, p1: np.ndarray, p2: np.ndarray, reach: float) -> list[tuple[int, np.ndarray, float, np.ndarray | None]]:
        """:meth:`nearest_all` for one ellipsoid ``k`` (for inspection and tests)."""
        foci = np.zeros((len(self._ellipsoids), 2, 3))
        foci[:] = 1e9  # far away: nothing near the other ellipsoids
        foci[k, 0], foci[k, 1] = p1, p2
        reaches = np.zeros(len(self._ellipsoids))
        reaches[k] = reach
        return self.nearest_all(foci, reaches)[k]

    def _shape_candidates(self, k: int, p1: np.ndarray, p2: np.ndarray, mid: np.ndarray,
                          parts: list[int]) -> list[tuple[int, np.ndarray, float, np.ndarray | None]]:
        axis = p2 - p1
        L = math.sqrt(float(axis @ axis))
        u = axis / L
        tf_ell = self._tf
        tf_ell.setTranslation(mid)
        tf_ell.setRotation(pin.Quaternion.FromTwoVectors(_EZ, u).matrix())
        ell = self._ellipsoids[k]
        req, res = self._req, self._res
        p1l, p2l = p1.tolist(), p2.tolist()
        best: dict[int, tuple[np.ndarray, float, np.ndarray | None]] = {}
        for i in parts:
            oi, shape, tf, _ = self._shape_parts[i]
            res.clear()
            d = coal.distance(ell, tf_ell, shape, tf, req, res)
            p_ob = res.getNearestPoint2()
            pl = p_ob.tolist()
            cx = (math.dist(pl, p1l) + math.dist(pl, p2l)) / L
            push = None
            if d < 0.0:
                # eq (13) points from P_ob to the axis; if Coal's separating
                # direction disagrees, P_ob is across the axis: push along it
                sep = -res.normal
                r1 = p1 - p_ob
                perp = r1 - float(r1 @ u) * u
                if float(perp @ sep) <= 0.0:
                    push = sep
            if oi not in best or cx < best[oi][1]:
                best[oi] = (p_ob, cx, push)
        return [(oi, p, cx, push) for oi, (p, cx, push) in best.items()]
