"""The 3D-F2 ellipsoid field on a robot: eqs (10)-(14) applied to every covered link.

The equations themselves are in :mod:`~vfplan_pin.forces.eq10_14_ellipsoid_field`
(scalar, the reference) and :mod:`~vfplan_pin.forces.kernels` (compiled, all
pairs at once; tested against the reference).  This class finds the obstacle
points (:mod:`~vfplan_pin.forces.proximity`) and hands them to the kernel.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from vfplan_pin.config import FieldParams
from vfplan_pin.forces import kernels
from vfplan_pin.forces.base import FieldActivity, Kinematics, PointForces, RobotState
from vfplan_pin.forces.proximity import ObstacleProximity
from vfplan_pin.model.obstacles import Obstacle
from vfplan_pin.model.robot import Robot

__all__ = ["EllipsoidFieldForce"]


class EllipsoidFieldForce:
    """Eqs (10)-(14): repulsion of the 3D-F2 field, one force per (ellipsoid, obstacle).

    A :class:`~vfplan_pin.forces.base.Field` whose carriers are the robot's
    ellipsoids.  Each force comes from the obstacle's most-penetrating point
    (see :mod:`vfplan_pin.forces.proximity`) and acts at the foot of its
    perpendicular on the link segment.  Eq (24) is applied by the assembler
    (:mod:`vfplan_pin.forces.eq24_dmin_cancellation`) from the activity this
    field reports.

    Args:
        robot: The robot and its covers.
        obstacles: The scene.
        params: Kf, the Er -> 0 threshold.
        kinematics: The robot's :class:`Kinematics` (for the ellipsoids' placements).
    """

    def __init__(self, robot: Robot, obstacles: Sequence[Obstacle], params: FieldParams,
                 kinematics: Kinematics | None = None):
        self.robot = robot
        self.params = params
        self.obstacles = list(obstacles)
        self.kinematics = kinematics or Kinematics(robot)
        self.kp = np.array([e.kp for e in robot.ellipsoids], dtype=float)
        self.carrier_kp = self.kp
        self.lengths = np.linalg.norm(robot.ellipsoid_foci[:, 1] - robot.ellipsoid_foci[:, 0], axis=1)
        self.proximity = ObstacleProximity(self.obstacles, self.lengths, self.kp, robot.ellipsoid_foci)
        self.carrier_joints = tuple(robot.ellipsoid_joint)
        self.carrier_names = tuple(e.name for e in robot.ellipsoids)
        self._joints = np.array(self.carrier_joints, dtype=np.int64)

    def world_foci(self, data: pin.Data, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Eqs (8)-(9): the foci of ellipsoid ``k`` in the world [m] (frames placed)."""
        a, b = self.robot.ellipsoid_frame_ids[k]
        return data.oMf[a].translation.copy(), data.oMf[b].translation.copy()

    def repulsion(self, state: RobotState) -> tuple[PointForces, FieldActivity]:
        """Every repulsion at ``state`` and what the field did on each ellipsoid."""
        foci = state.foci
        n = len(self.carrier_joints)
        if n == 0:
            return PointForces.empty("field"), FieldActivity.idle(0)
        reaches = 0.5 * self.lengths * (self.kp + state.er)
        kin = self.kinematics
        c = self.proximity.candidates(foci, reaches, kin._placements, kin.foci_slot)
        m = len(c.k)
        points = np.empty((m, 3))
        forces = np.empty((m, 3))
        mags = np.empty(m)
        min_cx, force_norm, in_dmax, deepest_cx, deepest = (np.empty(n), np.empty(n), np.empty(n, bool),
                                                            np.empty(n), np.zeros((n, 3)))
        p = self.params
        kernels.field_forces(foci, self.kp, state.er, p.k_f, p.er_epsilon, c.k, c.point, c.cx, c.push, c.fallback,
                             points, forces, mags, min_cx, force_norm, in_dmax, deepest_cx, deepest)
        on = mags > 0.0
        k = c.k[on]
        pf = PointForces(self._joints[k], points[on], forces[on], k.copy(), c.obstacle[on].copy(), "field")
        act = FieldActivity(min_cx=min_cx, force=force_norm, in_dmax=in_dmax, in_dmin=deepest_cx <= self.kp,
                            deepest_point=deepest)
        return pf, act

    def compute(self, state: RobotState, target: np.ndarray) -> PointForces:
        return self.repulsion(state)[0]
