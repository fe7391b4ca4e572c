"""The exact-distance baseline field (``--method vf-exact``).

Same attraction and dynamics as ``vf``; the repulsion acts at Coal's witness
points on the real collision geometry instead of through the ellipsoids.

For every moving link and obstacle, Coal gives the signed distance ``d`` of
their closest pair, the witness point ``p`` on the link and the normal ``n``
(from the link to the obstacle).  The force is

    |F| = eq (12) evaluated at Cx_eq = Kp + (d - s) / l,
    F   = -n |F|,  applied at p  (tau = J_p^T F, as for every force)

**Matching the ellipsoid field's margins.**  On the ellipsoid field, the force
is Kf at the D_min surface (Cx = Kp) and falls to zero at D_max (Cx = Kp + Er).
Two lengths carry that over to distances, per link, from the link's cover:

* ``s``, the cover's slack: how far D_min stands off the link's surface at the
  cover's waist (semi-minor axis b minus the link's largest radial extent
  there).  ``d = s`` plays the role of the D_min surface.
* ``l``, how fast the confocal ellipsoids grow at the waist per unit of Cx:
  ``db/dCx = (|L|/2) Kp / sqrt(Kp^2 - 1)``.  D_max then stands ``Er l`` beyond
  D_min, just as on the ellipsoid at its waist.

So both fields switch on at the same distance abeam a covered link, with the
same speed dependence; the exact one also acts on links that have no cover
(with the robot's median ``s``, ``l`` and Kp) and does not over-reach near the
cover's tips.  Eq (24) inside ``d <= s`` is applied as for ``vf``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from vfplan_pin.config import FieldParams
from vfplan_pin.errors import ConfigError
from vfplan_pin.forces.arguments import check_robot, count
from vfplan_pin.forces.base import FieldActivity, ForceArrays, RobotState
from vfplan_pin.forces.eq10_14_ellipsoid_field import repulsion_magnitude
from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.model.covers import joint_link_name, link_surface_points
from vfplan_pin.model.obstacles import Obstacle
from vfplan_pin.model.robot import Robot

__all__ = ["ExactDistanceForce", "link_margins"]


def link_margins(robot: Robot, n: int = 2000) -> dict[int, tuple[float, float, float]]:
    """``{joint: (kp, s, l)}`` for every moving link with geometry (see the module docstring).

    ``n`` (>= 1) surface points are sampled per link.  Raises :class:`ConfigError` for a robot whose
    covers break eqs (10)-(11) (:func:`~vfplan_pin.forces.arguments.check_robot`: ``l`` divides by
    ``sqrt(Kp^2 - 1)`` and by ``|L|``).
    """
    check_robot(robot)
    n = count(n, "link_margins.n", "a whole number of surface points >= 1", low=1)
    per_joint: dict[int, tuple[float, float, float]] = {}
    for k, e in enumerate(robot.ellipsoids):
        j = robot.ellipsoid_joint[k]
        if j in per_joint:
            continue
        p1, p2 = robot.ellipsoid_foci[k]
        L = float(np.linalg.norm(p2 - p1))
        a = 0.5 * e.kp * L
        b = math.sqrt(max(a * a - 0.25 * L * L, 0.0))
        pts = link_surface_points(robot, j, n)
        u = (p2 - p1) / L
        rel = pts - 0.5 * (p1 + p2)
        x = rel @ u
        r = np.linalg.norm(rel - np.outer(x, u), axis=1)
        waist = np.abs(x) <= 0.25 * a
        r_max = float(r[waist].max()) if waist.any() else float(r.max(initial=0.0))
        s = min(max(b - r_max, 0.0), b)
        ell = 0.5 * L * e.kp / math.sqrt(e.kp * e.kp - 1.0)
        per_joint[j] = (e.kp, s, ell)
    if per_joint:
        kp_m, s_m, l_m = (float(np.median([v[i] for v in per_joint.values()])) for i in range(3))
    else:
        kp_m, s_m, l_m = 1.15, 0.02, 0.2
    for j in range(1, robot.model.njoints):
        if j not in per_joint and any(int(g.parentJoint) == j for g in robot.collision_model.geometryObjects):
            per_joint[j] = (kp_m, s_m, l_m)
    return per_joint


class ExactDistanceForce:
    """Repulsion from exact Coal distances, one force per (link, obstacle).

    A :class:`~vfplan_pin.forces.base.Field`, like
    :class:`~vfplan_pin.forces.ellipsoid_force.EllipsoidFieldForce`; one force
    *carrier* per moving link with collision geometry.
    """

    def __init__(self, robot: Robot, obstacles: Sequence[Obstacle], params: FieldParams,
                 allowed_contacts: Sequence[tuple[str, str]] = ()):
        if not isinstance(params, FieldParams):
            raise ConfigError("ExactDistanceForce.params", "a FieldParams", type(params).__name__)
        self.robot = robot
        self.params = params
        self.obstacles = list(obstacles)
        self.checker = CollisionChecker(robot, self.obstacles, allowed_contacts)
        margins = link_margins(robot)
        self.carrier_joints = tuple(j for j in self.checker.body_joints if j in margins)
        self.carrier_names = tuple(joint_link_name(robot, j) for j in self.carrier_joints)
        self._margins = [margins[j] for j in self.carrier_joints]
        self.carrier_kp = np.array([m[0] for m in self._margins], dtype=float)
        self.source_tag = "exact"
        # pairs grouped by (carrier, obstacle)
        pj, po = self.checker.pair_joint, self.checker.pair_obstacle
        self._groups: list[list[tuple[int, np.ndarray]]] = []
        for j in self.carrier_joints:
            groups = []
            for oi in range(len(self.obstacles)):
                idx = np.flatnonzero((pj == j) & (po == oi))
                if len(idx):
                    groups.append((oi, idx))
            self._groups.append(groups)
        self._nv = robot.model.nv

    def repulsion(self, state: RobotState) -> tuple[ForceArrays, FieldActivity]:
        """One force per (link, obstacle) at the closest pair's witness point, and each link's activity.

        ``state`` comes from this robot's :meth:`~vfplan_pin.forces.base.Kinematics.state` (checked
        there); a state of another robot raises :class:`ConfigError`.
        """
        if state.J.shape != (6, self._nv):
            raise ConfigError("ExactDistanceForce.repulsion.state", f"a state of {self.robot.name} (J (6, {self._nv}))",
                              f"J {state.J.shape}")
        chk = self.checker
        gm, gd = chk.geometry_model, chk.geometry_data
        pin.updateGeometryPlacements(self.robot.model, state.data, gm, gd)
        pin.computeDistances(gm, gd)
        results = gd.distanceResults
        d_all = np.fromiter((r.min_distance for r in results), float, count=chk.n_pairs)
        p = self.params
        er = state.er
        n = len(self.carrier_joints)
        act = FieldActivity.idle(n)
        deepest_cx = np.full(n, np.inf)
        joints, points, forces, carriers, obstacles = [], [], [], [], []
        for c, joint in enumerate(self.carrier_joints):
            kp, s, ell = self._margins[c]
            total = np.zeros(3)
            for oi, idx in self._groups[c]:
                k = int(idx[np.argmin(d_all[idx])])
                d = float(d_all[k])
                cx = kp + (d - s) / ell
                act.min_cx[c] = min(act.min_cx[c], cx)
                mag = repulsion_magnitude(cx, kp, er, p.k_f, p.er_epsilon)
                if mag <= 0.0:
                    continue
                res = results[k]
                point = np.array(res.getNearestPoint1())
                normal = np.array(res.normal)  # from the link (o1) to the obstacle (o2)
                nn = float(np.linalg.norm(normal))
                if not nn > 1e-12:
                    continue
                f = normal * (-mag / nn)
                total += f
                joints.append(joint)
                points.append(point)
                forces.append(f)
                carriers.append(c)
                obstacles.append(oi)
                act.in_dmax[c] = True
                if cx < deepest_cx[c]:
                    deepest_cx[c] = cx
                    act.deepest_point[c] = point
            act.force[c] = float(np.linalg.norm(total))
        act.in_dmin[:] = deepest_cx <= self.carrier_kp
        if not joints:
            return ForceArrays.empty("exact"), act
        return ForceArrays(np.array(joints, np.int64), np.array(points), np.array(forces), np.array(carriers, np.int64),
                           np.array(obstacles, np.int64), "exact"), act

    def compute(self, state: RobotState, target: np.ndarray) -> ForceArrays:
        """The repulsions of :meth:`repulsion` (``target`` is not used)."""
        return self.repulsion(state)[0]
