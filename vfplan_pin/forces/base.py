"""The force family: every virtual force is a list of :class:`PointForce`.

Each family has one contract, ``compute(state) -> list[PointForce]``: the
forces and their application points for one robot state.  The equations live in
:mod:`vfplan_pin.attraction` (eqs 1-4) and :mod:`vfplan_pin.ellipsoid_field`
(eqs 10-14, 24); :mod:`vfplan_pin.torque` maps the result to joint torques.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from vfplan_pin.forces.eq01_04_attraction import attraction_magnitude
from vfplan_pin.config import AttractionParams, FieldParams
from vfplan_pin.forces.eq10_14_ellipsoid_field import repulsion_direction, repulsion_magnitude, speed_ratio
from vfplan_pin.model.obstacles import Obstacle
from vfplan_pin.forces.proximity import ObstacleProximity
from vfplan_pin.model.robot import Robot
from vfplan_pin.forces.eq17_21_torques import PointForce

__all__ = ["RobotState", "EllipsoidActivity", "AttractiveForce", "EllipsoidFieldForce", "robot_state",
           "dmin_cancellations", "support_velocity_indices"]


@dataclass
class RobotState:
    """Kinematic state of one step, computed once and shared by every force.

    Attributes:
        q, v: Joint positions [rad] and velocities [rad/s].
        data: Pinocchio data with ``computeJointJacobians`` done at ``q``.
        ee: End-effector position [m].
        ee_velocity: End-effector linear velocity [m/s].
        er: Speed ratio Er of eq (10) [-].
    """

    q: np.ndarray
    v: np.ndarray
    data: pin.Data
    ee: np.ndarray
    ee_velocity: np.ndarray
    er: float


def robot_state(robot: Robot, data: pin.Data, q: np.ndarray, v: np.ndarray) -> RobotState:
    """Kinematics, frame placements and Jacobians at ``q``."""
    pin.computeJointJacobians(robot.model, data, q)
    pin.updateFramePlacements(robot.model, data)
    ee = data.oMf[robot.ee_frame_id].translation
    rx, ry, rz = (ee - data.oMi[robot.ee_joint].translation).tolist()
    vx, vy, vz, wx, wy, wz = (
        pin.getJointJacobian(robot.model, data, robot.ee_joint, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED) @ v
    ).tolist()
    ee_vel = np.array([vx + wy * rz - wz * ry, vy + wz * rx - wx * rz, vz + wx * ry - wy * rx])
    speed = math.sqrt(float(ee_vel @ ee_vel))
    return RobotState(q=q, v=v, data=data, ee=ee, ee_velocity=ee_vel, er=speed_ratio(speed, robot.vmax))


class AttractiveForce:
    """Eqs (1)-(4) and (16): the pull on the end-effector towards a target point."""

    def __init__(self, robot: Robot, params: AttractionParams):
        self.robot = robot
        self.params = params

    def force(self, state: RobotState, target: np.ndarray) -> np.ndarray:
        d = target - state.ee
        s_t = math.sqrt(float(d @ d))
        if s_t <= 1e-12:
            return np.zeros(3)
        return d * (attraction_magnitude(s_t, self.params) / s_t)

    def compute(self, state: RobotState, target: np.ndarray) -> list[PointForce]:
        return [PointForce(self.robot.ee_joint, state.ee, self.force(state, target), "attraction")]


@dataclass
class EllipsoidActivity:
    """What the field did on one ellipsoid in one step.

    Attributes:
        min_cx: Smallest Cx over the obstacles near it (``inf`` if none) [-].
        force: Norm of the summed repulsive force on it [N].
        in_dmax: Some obstacle point is inside D_max.
        in_dmin: Some obstacle point is inside D_min (eq (24) second case).
    """

    min_cx: float = math.inf
    force: float = 0.0
    in_dmax: bool = False
    in_dmin: bool = False
    contributions: list[tuple[str, float, float]] = field(default_factory=list)


def support_velocity_indices(model: pin.Model, joint: int) -> tuple[int, ...]:
    """Velocity indices of the joints that carry ``joint``'s body (its support, the base excluded)."""
    return tuple(model.joints[j].idx_v + i for j in model.supports[joint] if j > 0 for i in range(model.joints[j].nv))


def dmin_cancellations(mode: bool | str, f_att: np.ndarray, hits: list[tuple[str, int, np.ndarray, tuple[int, ...]]],
                       ee_joint: int, ee: np.ndarray) -> list[PointForce]:
    """Eq (24), second case, for the links whose D_min is hit (see :class:`EllipsoidFieldForce`).

    Args:
        mode: ``FieldParams.cancel_attraction`` (``True``, ``"support"`` or ``False``).
        f_att: The attraction [N].
        hits: ``(label, joint, point, support)`` per hit link: its deepest
            repulsion's application point and the velocity indices carrying it.
        ee_joint, ee: The end-effector's joint and position (``support`` mode).
    """
    if not hits or not mode:
        return []
    if mode == "support":
        carried = sorted({i for *_, sup in hits for i in sup})
        return [PointForce(ee_joint, ee, -f_att, "cancel", only=tuple(carried))]
    return [PointForce(joint, point, -f_att, f"cancel:{label}") for label, joint, point, _ in hits]


class EllipsoidFieldForce:
    """Eqs (10)-(14) and (24): repulsion of the 3D-F2 field on every covered link.

    One force per (ellipsoid, obstacle), from the obstacle's most-penetrating
    point (see :mod:`vfplan_pin.proximity`).

    **Eq (24), second case** (``F_rep - F_att`` inside D_min).  Two readings,
    chosen by :attr:`FieldParams.cancel_attraction`:

    * ``True`` (default, literal): ``-F_att`` acts on the link, at the point of
      its deepest repulsion, through that point's exact Jacobian, once per link.
      The attraction's pull through the link is reduced by the lever-arm
      difference only, ``(p_ee - p_link) x F_att`` remains.
    * ``"support"``: in the paper's own recursion, eqs (17)-(19), each joint's
      torque is its link vector times the force transmitted from outboard, so
      subtracting F_att at a link removes the attraction from every joint
      inboard of it.  This mode removes the attraction's torque on the joints
      that carry a hit link (their union, once).

    Measured (UR5, fitted covers): the literal mode solves every shipped
    scenario, and lets the wrist hit a small wall across its way (status
    ``collision``); ``support`` avoids that collision but stalls the UR5 box
    scenario, because its upper-arm cover always holds the bench it is
    mounted on, which then switches off the shoulder joints' attraction.
    """

    def __init__(self, robot: Robot, obstacles: Sequence[Obstacle], params: FieldParams):
        self.robot = robot
        self.params = params
        self.obstacles = list(obstacles)
        self.kp = np.array([e.kp for e in robot.ellipsoids], dtype=float)
        self.lengths = np.linalg.norm(robot.ellipsoid_foci[:, 1] - robot.ellipsoid_foci[:, 0], axis=1)
        self.proximity = ObstacleProximity(self.obstacles, self.lengths, self.kp)
        self.carrier_joints = tuple(robot.ellipsoid_joint)
        self.carrier_names = tuple(e.name for e in robot.ellipsoids)
        self._support_v = [support_velocity_indices(robot.model, j) for j in robot.ellipsoid_joint]
        self._centres = [
            np.mean([pl.translation for pl in ob.placements], axis=0) if ob.points is None
            else ob.points.mean(axis=0) for ob in self.obstacles
        ]

    def world_foci(self, data: pin.Data, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Eqs (8)-(9): the foci of ellipsoid ``k`` in the world [m] (frames placed)."""
        a, b = self.robot.ellipsoid_frame_ids[k]
        return data.oMf[a].translation.copy(), data.oMf[b].translation.copy()

    def all_world_foci(self, data: pin.Data) -> np.ndarray:
        """Eqs (8)-(9) for every ellipsoid: world foci, shape (n_ell, 2, 3) [m]."""
        oMf = data.oMf
        return np.array([[oMf[a].translation, oMf[b].translation] for a, b in self.robot.ellipsoid_frame_ids])

    def compute(self, state: RobotState, f_att: np.ndarray,
                activity: list[EllipsoidActivity] | None = None) -> list[PointForce]:
        out: list[PointForce] = []
        p = self.params
        er = state.er
        foci = self.all_world_foci(state.data)
        reaches = 0.5 * self.lengths * (self.kp + er)
        candidates = self.proximity.nearest_all(foci, reaches)
        hits: list[tuple[str, int, np.ndarray, tuple[int, ...]]] = []
        for k, joint in enumerate(self.robot.ellipsoid_joint):
            cands = candidates[k]
            act = EllipsoidActivity() if activity is not None else None
            if not cands:
                if act is not None:
                    activity.append(act)
                continue
            p1, p2 = foci[k, 0], foci[k, 1]
            kp = float(self.kp[k])
            L = float(self.lengths[k])
            x1, y1, z1 = p1.tolist()
            dx, dy, dz = ((p2 - p1) / L).tolist()  # unit axis L^
            deepest: tuple[float, np.ndarray] | None = None
            tx = ty = tz = 0.0
            for oi, p_ob, cx, push in cands:
                if act is not None and cx < act.min_cx:
                    act.min_cx = cx
                mag = repulsion_magnitude(cx, kp, er, p.k_f, p.er_epsilon)
                if mag <= 0.0:
                    continue
                ox, oy, oz = p_ob.tolist()
                # foot of the perpendicular from P_ob on the axis, clamped to the segment
                t = (ox - x1) * dx + (oy - y1) * dy + (oz - z1) * dz
                tc = min(max(t, 0.0), L)
                point = np.array([x1 + tc * dx, y1 + tc * dy, z1 + tc * dz])
                if push is not None:
                    f = push * mag
                else:
                    # eq (13): from P_ob to its foot on the line P1P2
                    rx, ry, rz = x1 + t * dx - ox, y1 + t * dy - oy, z1 + t * dz - oz
                    n = math.sqrt(rx * rx + ry * ry + rz * rz)
                    if n > 1e-9:
                        f = np.array([rx, ry, rz]) * (mag / n)
                    else:  # P_ob on the axis: the documented fallbacks of eq (13)
                        f = repulsion_direction(p_ob, p1, p2, self._centres[oi]) * mag
                fx, fy, fz = f.tolist()
                tx += fx
                ty += fy
                tz += fz
                out.append(PointForce(joint, point, f, f"field:{k}:{oi}"))
                if deepest is None or cx < deepest[0]:
                    deepest = (cx, point)
                if act is not None:
                    act.in_dmax = True
                    act.contributions.append((self.obstacles[oi].name, cx, mag))
            if deepest is not None and deepest[0] <= kp:
                if act is not None:
                    act.in_dmin = True
                hits.append((str(k), joint, deepest[1], self._support_v[k]))
            if act is not None:
                act.force = math.sqrt(tx * tx + ty * ty + tz * tz)
                activity.append(act)
        out += dmin_cancellations(p.cancel_attraction, f_att, hits, self.robot.ee_joint, state.ee)
        return out
