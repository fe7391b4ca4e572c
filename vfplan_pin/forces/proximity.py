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
so the cull changes nothing.  This module only asks Coal; choosing each
obstacle's part of smallest Cx and the direction is the field kernel's
(:func:`~vfplan_pin.forces.kernels.field_forces`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from vfplan_pin.errors import ConfigError
from vfplan_pin.forces import kernels
from vfplan_pin.forces.arguments import MIN_FOCAL_DISTANCE_M, index, number, point, real_array
from vfplan_pin.model.obstacles import Obstacle

__all__ = ["ObstacleProximity", "Candidates"]

_EZ = np.array([0.0, 0.0, 1.0])


@dataclass
class Candidates:
    """Coal's witness points for the (ellipsoid, obstacle part) pairs that may be inside D_max (rows).

    Views into buffers reused by the next call.

    Attributes:
        k: (m,) ellipsoid index.
        obstacle: (m,) obstacle index (several rows of one obstacle compete: the smallest Cx acts).
        point: (m, 3) the witness point P_ob on the obstacle [m].
        distance: (m,) Coal's signed distance from D_min [m] (negative: overlapping); +1 for clouds.
        separation: (m, 3) Coal's separating direction for the ellipsoid (-normal) [-].
    """

    k: np.ndarray
    obstacle: np.ndarray
    point: np.ndarray
    distance: np.ndarray
    separation: np.ndarray

    def __len__(self) -> int:
        return len(self.k)


class ObstacleProximity:
    """Finds P_ob candidates for every ellipsoid against a fixed set of obstacles.

    Args:
        obstacles: The scene's obstacles (their Coal shapes stay referenced here).
        segment_lengths: |L| of each ellipsoid [m], each at least
            :data:`~vfplan_pin.forces.arguments.MIN_FOCAL_DISTANCE_M`.
        kps: Kp of each ellipsoid [-], each > 1.
        skip: Indices of ``obstacles`` never reported (no parts, no witness points; their
            centres are kept, so the indices stay the scene's).

    Raises:
        ConfigError: lengths or Kps of another count, not finite, or out of range.
    """

    def __init__(self, obstacles: Sequence[Obstacle], segment_lengths: Sequence[float] | np.ndarray,
                 kps: Sequence[float] | np.ndarray, skip: Sequence[int] = ()):
        lengths = real_array(segment_lengths, "ObstacleProximity.segment_lengths", (None,),
                             "finite focal distances |L| [m], one per ellipsoid")
        kps = real_array(kps, "ObstacleProximity.kps", (len(lengths),), f"{len(lengths)} finite Kp (one per length)")
        if np.any(lengths < MIN_FOCAL_DISTANCE_M):
            raise ConfigError("ObstacleProximity.segment_lengths", f"focal distances >= {MIN_FOCAL_DISTANCE_M:g} m "
                              "(a zero-length cover repels nothing)", lengths.tolist())
        if np.any(kps <= 1.0):
            raise ConfigError("ObstacleProximity.kps", "Kp > 1 for every ellipsoid", kps.tolist())
        self.obstacles = list(obstacles)
        parts: list[tuple[int, object, coal.Transform3s]] = []
        lo, hi = [], []
        self._clouds: list[int] = []
        self.skipped = frozenset(int(i) for i in skip)
        for oi, ob in enumerate(self.obstacles):
            if oi in self.skipped:
                continue  # kept in the list (its index, its centre) but never near: no witness points
            if ob.points is not None:
                self._clouds.append(oi)
                continue
            for shape, tf in zip(ob.shapes, ob.transforms, strict=True):
                parts.append((oi, shape, tf))
            lo.append(ob.aabb_min)
            hi.append(ob.aabb_max)
        lo_a = np.vstack(lo) if lo else np.zeros((0, 3))
        hi_a = np.vstack(hi) if hi else np.zeros((0, 3))
        self._centre = np.ascontiguousarray(0.5 * (lo_a + hi_a))
        self._half = np.ascontiguousarray(0.5 * (hi_a - lo_a))
        self._part_obstacle = [oi for oi, _, _ in parts]
        obstacle_rows: dict[int, list[int]] = {}  # per obstacle: its rows in the part boxes (consecutive)
        for r, oi in enumerate(self._part_obstacle):
            obstacle_rows.setdefault(oi, []).append(r)
        self._part_tf = [tf for _, _, tf in parts]
        #: each obstacle's centre (where eq (13) looks from when P_ob lies on the link segment) [m]
        self.centres = np.array([np.mean([pl.translation for pl in ob.placements], axis=0) if ob.points is None
                                  else ob.points.mean(axis=0) for ob in self.obstacles]).reshape(-1, 3)
        #: per obstacle with parts: what :meth:`obstacles_moved` refreshes, in place (views of its rows of the
        #: part boxes and of its centre) and from what (its world boxes and placements)
        self._moved_plans = {oi: (self._centre[rows[0]:rows[-1] + 1], self._half[rows[0]:rows[-1] + 1],
                                  self.obstacles[oi].aabb_min, self.obstacles[oi].aabb_max,
                                  self.obstacles[oi].placements, self.centres[oi])
                             for oi, rows in obstacle_rows.items()}
        self.n_ell = n_ell = len(lengths)
        self.lengths = lengths
        # D_min as a Coal ellipsoid, major axis along local z: a = Kp L / 2, b = sqrt(a^2 - (L/2)^2)
        self._ellipsoids = []
        for L, kp in zip(lengths, kps, strict=True):
            a = 0.5 * float(kp) * float(L)
            b = math.sqrt(max(a * a - 0.25 * float(L) ** 2, 1e-12))
            self._ellipsoids.append(coal.Ellipsoid(b, b, a))
        # one cached distance functor per (ellipsoid, part)
        self._functors = [[coal.ComputeDistance(ell, shape) for _, shape, _ in parts] for ell in self._ellipsoids]
        self._tf = coal.Transform3s()
        self._req = coal.DistanceRequest()
        self._res = coal.DistanceResult()
        n_parts = len(parts)
        cap = max(1, n_ell * (n_parts + len(self._clouds)))
        self._pairs = np.zeros((max(1, n_ell * n_parts), 2), dtype=np.int64)
        self._k = np.zeros(cap, dtype=np.int64)
        self._ob = np.zeros(cap, dtype=np.int64)
        self._p = np.zeros((cap, 3))
        self._d = np.ones(cap)
        self._sep = np.zeros((cap, 3))
        #: wall time spent in :meth:`candidates` so far [s] (the distances' share of a cycle)
        self.seconds = 0.0

    def obstacles_moved(self, indices: Sequence[int]) -> None:
        """Refresh the part boxes and centres of obstacles ``indices`` from their current placements.

        The parts' Coal transforms are the obstacles' own (moved in place by a
        :class:`~vfplan_pin.model.scene_motion.MovingScene`); the culling boxes and the centres
        are copies, refreshed here.
        """
        n = len(self.obstacles)
        self._obstacles_moved([index(oi, n, "ObstacleProximity.obstacles_moved.indices",
                                     f"obstacle indices in [0, {n})") for oi in indices])

    def _obstacles_moved(self, indices: Sequence[int]) -> None:
        """:meth:`obstacles_moved` without the argument checks (the online loop's call, its own indices)."""
        plans = self._moved_plans
        for oi in indices:
            plan = plans.get(oi)
            if plan is None:  # no parts (skipped, or a point cloud)
                continue
            centre, half, lo, hi, placements, c = plan
            np.add(lo, hi, out=centre)  # 0.5 (lo + hi) and 0.5 (hi - lo), in place
            centre *= 0.5
            np.subtract(hi, lo, out=half)
            half *= 0.5
            if len(placements) == 1:
                c[:] = placements[0].translation
            else:
                c[:] = 0.0
                for pl in placements:
                    c += pl.translation
                c /= len(placements)

    def candidates(self, foci: np.ndarray, reaches: np.ndarray, rotations: np.ndarray,
                   centres: np.ndarray) -> Candidates:
        """Coal's witness points of every part that may be inside some D_max (see the module docstring).

        Args:
            foci: World foci, shape (n_ell, 2, 3) [m].
            reaches: Bounding radius of each D_max about its centre, shape (n_ell,) [m].
            rotations, centres: Each D_min's world placement, (n_ell, 3, 3) and (n_ell, 3).

        Raises:
            ConfigError: an argument of another shape, or not finite.
        """
        n, key = self.n_ell, "ObstacleProximity.candidates"
        foci = real_array(foci, f"{key}.foci", (n, 2, 3), f"finite foci [m], shape ({n}, 2, 3)")
        reaches = real_array(reaches, f"{key}.reaches", (n,), f"{n} finite radii [m]")
        rotations = real_array(rotations, f"{key}.rotations", (n, 3, 3), f"finite rotations, shape ({n}, 3, 3)")
        centres = real_array(centres, f"{key}.centres", (n, 3), f"finite centres [m], shape ({n}, 3)")
        return self._candidates(foci, reaches, rotations, centres)

    def _candidates(self, foci: np.ndarray, reaches: np.ndarray, rotations: np.ndarray,
                    centres: np.ndarray) -> Candidates:
        """:meth:`candidates` without the argument checks (the field's per-iteration call)."""
        t_start = time.perf_counter()
        m = 0
        if self._part_tf:
            n_pairs = kernels.cull(foci, reaches, self._centre, self._half, self._pairs)
            last_k = -1
            tf_ell = self._tf
            req, res = self._req, self._res
            pairs = self._pairs
            P, D, S, K, OB = self._p, self._d, self._sep, self._k, self._ob
            for r in range(n_pairs):
                k, i = int(pairs[r, 0]), int(pairs[r, 1])
                if k != last_k:
                    tf_ell.setRotation(rotations[k])
                    tf_ell.setTranslation(centres[k])
                    functors = self._functors[k]
                    last_k = k
                res.clear()
                d = functors[i](tf_ell, self._part_tf[i], req, res)
                oi = self._part_obstacle[i]
                K[m], OB[m], D[m] = k, oi, d
                P[m] = res.getNearestPoint2()
                if d < 0.0:
                    S[m] = res.normal
                    S[m] *= -1.0
                m += 1
        for oi in self._clouds:
            ob = self.obstacles[oi]
            tree, cloud = ob.kdtree, ob.points
            if tree is None or cloud is None:
                continue
            for k in range(self.n_ell):
                p1, p2 = foci[k, 0], foci[k, 1]
                idx = tree.query_ball_point(0.5 * (p1 + p2), reaches[k])
                if not idx:
                    continue
                pts = cloud[idx]
                cxs = np.linalg.norm(pts - p1, axis=1) + np.linalg.norm(pts - p2, axis=1)
                self._k[m], self._ob[m], self._d[m] = k, oi, 1.0
                self._p[m] = pts[int(np.argmin(cxs))]
                m += 1
        self.seconds += time.perf_counter() - t_start
        return Candidates(self._k[:m], self._ob[:m], self._p[:m], self._d[:m], self._sep[:m])

    def nearest(self, k: int, p1: np.ndarray, p2: np.ndarray,
                reach: float) -> list[tuple[int, np.ndarray, float]]:
        """``(obstacle, P_ob, Cx)`` of every obstacle near ellipsoid ``k`` at foci (p1, p2): its part of smallest Cx.

        For inspection and tests (the field kernel makes the same choice).

        Raises:
            ConfigError: ``k`` out of range, a focus not 3 finite coordinates, foci closer than
                :data:`~vfplan_pin.forces.arguments.MIN_FOCAL_DISTANCE_M`, or ``reach`` not finite >= 0.
        """
        key = "ObstacleProximity.nearest"
        k = index(k, self.n_ell, f"{key}.k", f"an ellipsoid index in [0, {self.n_ell})")
        p1, p2 = point(p1, f"{key}.p1"), point(p2, f"{key}.p2")
        if not float(np.linalg.norm(p2 - p1)) >= MIN_FOCAL_DISTANCE_M:
            raise ConfigError(f"{key}.p2", f"a focus at least {MIN_FOCAL_DISTANCE_M:g} m from p1", p2.tolist())
        reach = number(reach, f"{key}.reach", "a finite radius >= 0 [m]", low=0.0)
        foci = np.full((self.n_ell, 2, 3), 1e9)  # far away: nothing near the other ellipsoids
        foci[:, 1, 0] += 1.0
        foci[k, 0], foci[k, 1] = p1, p2
        reaches = np.zeros(self.n_ell)
        reaches[k] = reach
        u = (p2 - p1) / np.linalg.norm(p2 - p1)
        R = np.tile(np.eye(3), (self.n_ell, 1, 1))
        R[k] = pin.Quaternion.FromTwoVectors(_EZ, u).matrix()
        c = np.zeros((self.n_ell, 3))
        c[k] = 0.5 * (p1 + p2)
        cand = self._candidates(foci, reaches, R, c)
        L = float(np.linalg.norm(p2 - p1))
        best: dict[int, tuple[int, np.ndarray, float]] = {}
        for j in range(len(cand)):
            pt = cand.point[j].copy()
            cx = float((np.linalg.norm(pt - p1) + np.linalg.norm(pt - p2)) / L)
            oi = int(cand.obstacle[j])
            if oi not in best or cx < best[oi][2]:
                best[oi] = (oi, pt, cx)
        return list(best.values())
