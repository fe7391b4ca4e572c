"""Several arms in one cell: each arm's links as moving obstacles for the others, and the exact arm-arm check.

* :class:`ArmCapsules`: one Coal capsule per ellipsoid cover of an arm (axis the
  foci P1-P2 of eqs (8)-(9), radius the cover's minor semi-axis
  ``b = sqrt(a^2 - (L/2)^2)``, ``a = Kp L / 2``; the capsule contains D_min), as
  :class:`~vfplan_pin.model.obstacles.Obstacle` s that another arm's field takes
  as part of its scene.  :meth:`ArmCapsules.update` moves them in place (the
  Coal transforms, the SE3 placements, the world boxes: nothing is allocated
  per cycle but small numpy temporaries) from the arm's kinematics at (q, qd),
  and writes each capsule's twist (linear velocity at its centre, angular
  velocity, centre; from ``J qd`` at the link) for Er of eq (10).
* :class:`ArmArmChecker`: the exact clearance between every collision geometry
  of arm A and every one of arm B (Coal signed distances on the robots'
  collision geometry, meshes as their convex hulls, so conservative), the
  least pair exact: pairs are measured in ascending order of a bounding-sphere
  lower bound until the bound is no less than the least distance found.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from vfplan_pin.model.obstacles import Obstacle, ObstacleSpec, build_obstacle
from vfplan_pin.model.robot import Robot

__all__ = ["ArmCapsules", "ArmArmChecker", "ArmArmClearance", "rotation_z_to"]


def rotation_z_to(u: np.ndarray) -> np.ndarray:
    """A rotation taking the z axis onto the unit vector ``u`` (Rodrigues; ``u = -z``: a half turn about x)."""
    x, y, z = float(u[0]), float(u[1]), float(u[2])
    if z < -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    h = 1.0 / (1.0 + z)  # R = I + [k]x + [k]x^2 / (1 + z), k = z x u = (-y, x, 0)
    return np.array([[1.0 - h * x * x, -h * x * y, x],
                     [-h * x * y, 1.0 - h * y * y, y],
                     [-x, -y, z]])


class ArmCapsules:
    """The ellipsoid covers of one arm as capsule obstacles, moved in place (see the module docstring).

    Args:
        arm: The arm's name (the capsules are named ``<arm>:<ellipsoid>``).
        robot: The (placed) robot.
        q: The configuration they are first placed at [rad].

    Attributes:
        obstacles: One capsule obstacle per ellipsoid (static specs: they are moved by :meth:`update`).
        twists: (n_ellipsoids, 9): each capsule's linear velocity at its centre [m/s], angular
            velocity [rad/s] and centre [m], world frame, at the last :meth:`update`.
        radii, lengths: Each capsule's radius b [m] and segment length L [m].
    """

    def __init__(self, arm: str, robot: Robot, q: np.ndarray):
        self.arm = arm
        self.robot = robot
        foci = robot.ellipsoid_foci
        self.lengths = np.linalg.norm(foci[:, 1] - foci[:, 0], axis=1)
        kp = np.array([e.kp for e in robot.ellipsoids], float)
        a = 0.5 * kp * self.lengths
        self.radii = np.sqrt(np.maximum(a * a - 0.25 * self.lengths ** 2, 1e-12))
        self.obstacles: list[Obstacle] = [
            build_obstacle(ObstacleSpec(name=f"{arm}:{e.name}", type="capsule", radius=float(r),
                                        length=float(max(L, 1e-9))), "<arm>", f"arms.{arm}")
            for e, r, L in zip(robot.ellipsoids, self.radii, self.lengths, strict=True)]
        self.twists = np.zeros((len(self.obstacles), 9))
        self.data = robot.model.createData()
        self._frames = robot.ellipsoid_frame_ids
        self._joints = robot.ellipsoid_joint
        self.update(np.asarray(q, float), np.zeros(robot.nq))

    def update(self, q: np.ndarray, qd: np.ndarray) -> None:
        """Place every capsule on its ellipsoid's foci at (q [rad], qd [rad/s]) and record its twist."""
        model, data = self.robot.model, self.data
        pin.forwardKinematics(model, data, q, qd)
        pin.updateFramePlacements(model, data)
        oMf, oMi, vj = data.oMf, data.oMi, data.v
        for k, ob in enumerate(self.obstacles):
            f1, f2 = self._frames[k]
            p1 = oMf[f1].translation
            p2 = oMf[f2].translation
            c = 0.5 * (p1 + p2)
            L = self.lengths[k]
            R = rotation_z_to((p2 - p1) / L) if L > 1e-12 else np.eye(3)
            pl = ob.placements[0]
            pl.rotation = R
            pl.translation = c
            tf = ob.transforms[0]
            tf.setRotation(R)
            tf.setTranslation(c)
            r = self.radii[k]
            np.subtract(np.minimum(p1, p2), r, out=ob.aabb_min[0])
            np.add(np.maximum(p1, p2), r, out=ob.aabb_max[0])
            # the link's twist (J qd at the joint), as the velocity of the capsule's centre
            j = self._joints[k]
            M = oMi[j]
            v = vj[j]
            w = M.rotation @ v.angular
            tw = self.twists[k]
            tw[0:3] = M.rotation @ v.linear + np.cross(w, c - M.translation)
            tw[3:6] = w
            tw[6:9] = c


@dataclass(frozen=True)
class ArmArmClearance:
    """The closest pair of two arms' collision geometries.

    Attributes:
        distance: Signed distance [m] (negative: penetration depth).
        a, b: ``arm:link`` of each side.
    """

    distance: float
    a: str
    b: str


class ArmArmChecker:
    """Exact clearance between the collision geometries of several arms, every pair of arms.

    Args:
        names: The arms' names.
        robots: The placed robots (each gets its own Data and GeometryData here).
    """

    def __init__(self, names: Sequence[str], robots: Sequence[Robot]):
        self.names = list(names)
        self.robots = list(robots)
        self._data = [r.model.createData() for r in self.robots]
        self._gdata = [pin.GeometryData(r.collision_model) for r in self.robots]
        self._tf: list[list[coal.Transform3s]] = []
        self._local_centre: list[np.ndarray] = []
        self._radius: list[np.ndarray] = []
        for r in self.robots:
            geoms = r.collision_model.geometryObjects
            self._tf.append([coal.Transform3s() for _ in geoms])
            cs, rs = [], []
            for g in geoms:
                g.geometry.computeLocalAABB()
                cs.append(np.asarray(g.geometry.aabb_center, float))
                rs.append(float(g.geometry.aabb_radius))
            self._local_centre.append(np.array(cs).reshape(-1, 3))
            self._radius.append(np.array(rs))
        offsets = np.cumsum([0] + [len(c) for c in self._local_centre])
        self._offset = offsets[:-1].tolist()
        #: every geometry's bounding-sphere centre in the world [m] (arm by arm) and radius [m]
        self._centres = np.zeros((int(offsets[-1]), 3))
        self._radii = np.concatenate(self._radius) if self._radius else np.zeros(0)
        # every (arm a, geometry i, arm b, geometry j), a < b, with its cached Coal distance functor
        rows = []
        self._functors = []
        self.pair_names: list[tuple[str, str]] = []
        for a in range(len(self.robots)):
            for b in range(a + 1, len(self.robots)):
                ga, gb = self.robots[a].collision_model.geometryObjects, self.robots[b].collision_model.geometryObjects
                for i, gi in enumerate(ga):
                    for j, gj in enumerate(gb):
                        rows.append((a, i, b, j))
                        self._functors.append(coal.ComputeDistance(gi.geometry, gj.geometry))
                        self.pair_names.append((f"{self.names[a]}:{self.robots[a].geometry_link[i]}",
                                                f"{self.names[b]}:{self.robots[b].geometry_link[j]}"))
        self._rows = np.array(rows, dtype=np.int64).reshape(-1, 4)
        self._gi = np.array([self._offset[a] + i for a, i, _, _ in rows], dtype=np.int64)
        self._gj = np.array([self._offset[b] + j for _, _, b, j in rows], dtype=np.int64)
        self._rsum = self._radii[self._gi] + self._radii[self._gj] if rows else np.zeros(0)
        self._req = coal.DistanceRequest()
        self._req.enable_signed_distance = True
        self._res = coal.DistanceResult()
        #: how many exact distances the last :meth:`clearance` computed
        self.exact_queries = 0

    @property
    def n_pairs(self) -> int:
        """Number of arm-arm geometry pairs checked."""
        return len(self._functors)

    def _place(self, qs: Sequence[np.ndarray]) -> None:
        for a, (r, q) in enumerate(zip(self.robots, qs, strict=True)):
            data, gd = self._data[a], self._gdata[a]
            pin.forwardKinematics(r.model, data, np.asarray(q, float))
            pin.updateGeometryPlacements(r.model, data, r.collision_model, gd)
            cen, off, loc = self._centres, self._offset[a], self._local_centre[a]
            for i, (M, tf) in enumerate(zip(gd.oMg, self._tf[a])):
                R, t = M.rotation, M.translation
                tf.setRotation(R)
                tf.setTranslation(t)
                cen[off + i] = R @ loc[i] + t

    def clearance(self, qs: Sequence[np.ndarray]) -> ArmArmClearance:
        """The least signed distance [m] between two arms at configurations ``qs`` (one per arm), exact."""
        return self.pair_bounds(qs)[0]

    def pair_bounds(self, qs: Sequence[np.ndarray]) -> tuple[ArmArmClearance, np.ndarray]:
        """:meth:`clearance` at ``qs`` and a lower bound [m] of every pair's distance.

        Exact for each pair measured; its bounding spheres' gap for the others, which is no less than the
        least distance.
        """
        if not self._functors:
            return ArmArmClearance(math.inf, "", ""), np.zeros(0)
        self._place(qs)
        rows = self._rows
        C = self._centres
        lb = np.linalg.norm(C[self._gi] - C[self._gj], axis=1) - self._rsum  # a lower bound per pair [m]
        best, best_n = math.inf, 0
        count = 0
        for n in np.argsort(lb, kind="stable").tolist():
            if lb[n] >= best:
                break
            a, i, b, j = rows[n].tolist()
            self._res.clear()
            d = float(self._functors[n](self._tf[a][i], self._tf[b][j], self._req, self._res))
            lb[n] = d
            count += 1
            if d < best:
                best, best_n = d, n
        self.exact_queries = count
        na, nb = self.pair_names[best_n]
        return ArmArmClearance(best, na, nb), lb

    @property
    def pair_rows(self) -> np.ndarray:
        """(n_pairs, 4): each pair's ``(arm a, geometry i of a, arm b, geometry j of b)``."""
        return self._rows

    def pair_distances(self, qs: Sequence[np.ndarray]) -> list[tuple[str, str, float]]:
        """Every pair's exact signed distance [m] at ``qs`` (for tests and inspection)."""
        self._place(qs)
        out = []
        for n, (a, i, b, j) in enumerate(self._rows.tolist()):
            self._res.clear()
            d = float(self._functors[n](self._tf[a][i], self._tf[b][j], self._req, self._res))
            out.append((*self.pair_names[n], d))
        return out
