"""The force family's contract: point forces on bodies, for one robot state.

Every virtual force of the method, the attraction (eqs 1-4), the 3D-F2
ellipsoid field (eqs 10-14) and the exact-distance baseline field, implements
one contract (:class:`Force`)::

    compute(state: RobotState, target) -> ForceArrays

:class:`ForceArrays` are the forces [N] and their world application points
[m] as arrays, one row per force, each on one body (a Pinocchio joint id).  (One
labelled force as an object, for inspection, is a
:class:`~vfplan_pin.forces.eq17_21_torques.PointForce`.)  What the forces then do is
written once, elsewhere: eq (24) in :mod:`~vfplan_pin.forces.eq24_dmin_cancellation`,
the torques of eqs (17)-(21) in :mod:`~vfplan_pin.forces.eq17_21_torques`, and
:class:`~vfplan_pin.forces.assemble.ForceAssembly` puts them together.

Repulsive fields act on *carriers* (an ellipsoid for ``vf``, a link for
``vf-exact``) and also report, per carrier, what they did
(:class:`FieldActivity`): the per-link bookkeeping that eq (24), the trace and
the reports need, in one place.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import pinocchio as pin

from vfplan_pin.config import FieldParams
from vfplan_pin.errors import ConfigError
from vfplan_pin.forces import kernels
from vfplan_pin.forces.arguments import check_robot, index, vector
from vfplan_pin.model.robot import Robot

__all__ = [
    "RobotState",
    "Kinematics",
    "ForceArrays",
    "FieldActivity",
    "Force",
    "Field",
    "EllipsoidActivity",
    "support_velocity_indices",
    "support_matrix",
]


def support_velocity_indices(model: pin.Model, joint: int) -> tuple[int, ...]:
    """Velocity indices of the joints that carry ``joint``'s body (its support, the base excluded)."""
    joint = index(joint, model.njoints, "support_velocity_indices.joint", f"a joint id in [0, {model.njoints})")
    return tuple(model.joints[j].idx_v + i for j in model.supports[joint] if j > 0 for i in range(model.joints[j].nv))


def support_matrix(model: pin.Model) -> np.ndarray:
    """(njoints, nv) 0/1 matrix: row b marks the velocity indices that move body b."""
    S = np.zeros((model.njoints, model.nv), dtype=np.int8)
    for b in range(1, model.njoints):
        S[b, list(support_velocity_indices(model, b))] = 1
    return S


@dataclass
class RobotState:
    """Kinematic state of one step, computed once and shared by every force.

    Attributes:
        q, v: Joint positions [rad] and velocities [rad/s].
        data: Pinocchio data with ``computeJointJacobians`` done at ``q``.
        J: World-frame joint Jacobian ``data.J`` (6, nv), linear part first.
        ee: End-effector position [m].
        ee_velocity: End-effector linear velocity [m/s].
        er: Speed ratio Er of eq (10) [-].
        foci: World foci of every ellipsoid, (n_ell, 2, 3) [m] (eqs (8)-(9)).
        ellipsoid_rotation, ellipsoid_centre: Each D_min's world placement, (n_ell, 3, 3) and
            (n_ell, 3) [m]: its centre, and a rotation taking z onto the focal axis.
    """

    q: np.ndarray
    v: np.ndarray
    data: pin.Data
    J: np.ndarray
    ee: np.ndarray
    ee_velocity: np.ndarray
    er: float
    foci: np.ndarray
    ellipsoid_rotation: np.ndarray
    ellipsoid_centre: np.ndarray


class Kinematics:
    """Builds :class:`RobotState` s of one robot: one Pinocchio pass and one kernel call per state.

    Reads, per state, the Jacobian ``data.J`` and the placements of the joints
    that carry an ellipsoid or the end-effector; nothing else crosses from
    Pinocchio.  That is also the kinematic floor ``benchmarks/iteration_cost.py``
    compares an iteration with (:meth:`floor`).

    Raises:
        ConfigError: a robot whose Vmax or covers break eqs (10)-(11)
            (:func:`~vfplan_pin.forces.arguments.check_robot`: Vmax <= 0, coincident foci, Kp <= 1).
    """

    def __init__(self, robot: Robot):
        check_robot(robot)
        self.robot = robot
        model = robot.model
        self.model = model
        joints = sorted(set(robot.ellipsoid_joint) | {robot.ee_joint})
        self.read_joints = tuple(joints)
        slot = {j: i for i, j in enumerate(joints)}
        self.foci_local = np.ascontiguousarray(robot.ellipsoid_foci, dtype=float).reshape(-1, 2, 3)
        self.foci_slot = np.array([slot[j] for j in robot.ellipsoid_joint], dtype=np.int64)
        n_ell = len(self.foci_slot)
        self.ell_R_local = np.zeros((n_ell, 3, 3))
        self.ell_c_local = np.zeros((n_ell, 3))
        for k in range(n_ell):
            p1, p2 = self.foci_local[k]
            self.ell_c_local[k] = 0.5 * (p1 + p2)
            self.ell_R_local[k] = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]),
                                                                (p2 - p1) / np.linalg.norm(p2 - p1)).matrix()
        self.ee_local = np.asarray(robot.ee_offset, dtype=float).copy()
        self.ee_slot = slot[robot.ee_joint]
        self.support = support_matrix(model)
        self.ee_support = self.support[robot.ee_joint].copy()
        self.vmax = float(robot.vmax)
        self._foci = np.empty_like(self.foci_local)
        self._R = np.empty_like(self.ell_R_local)
        self._c = np.empty_like(self.ell_c_local)
        self._placements = np.zeros((len(joints), 4, 4))
        self._nq, self._nv = model.nq, model.nv
        self._J_shape = (6, model.nv)
        self._q_says = f"{model.nq} finite joint positions [rad]"
        self._v_says = f"{model.nv} finite joint velocities [rad/s]"

    def _check(self, data: pin.Data, q: np.ndarray, v: np.ndarray | None, func: str):
        if not isinstance(data, pin.Data) or data.J.shape != self._J_shape:
            raise ConfigError(f"{func}.data", "a pinocchio.Data of the robot's model "
                                                          "(robot.model.createData())", type(data).__name__)
        q = vector(q, self._nq, func + ".q", self._q_says)
        if v is not None:
            v = vector(v, self._nv, func + ".v", self._v_says)
        return q, v

    def state(self, data: pin.Data, q: np.ndarray, v: np.ndarray) -> RobotState:
        """Kinematics, Jacobians, foci, end-effector position and velocity, Er at (q, v).

        The state's ``foci`` and ellipsoid placements are buffers of this object, overwritten by the
        next call (the engine uses one state per step); ``ee`` and ``ee_velocity`` are its own.

        Raises:
            ConfigError: ``q`` or ``v`` not ``nq`` finite numbers, or ``data`` not a ``pinocchio.Data``.
        """
        q, v = self._check(data, q, v, "Kinematics.state")
        return self._state(data, q, v)

    def _state(self, data: pin.Data, q: np.ndarray, v: np.ndarray) -> RobotState:
        """:meth:`state` without the argument checks (the loops' per-iteration call: q, v are theirs)."""
        J = self._floor(data, q)
        P = self._placements
        foci, R, c = self._foci, self._R, self._c  # reused: a state is valid until the next one
        ee6 = np.empty(6)
        er = kernels.kinematics(P, J, v, self.foci_local, self.foci_slot, self.ell_R_local, self.ell_c_local,
                                self.ee_local, self.ee_slot, self.ee_support, self.vmax, foci, R, c, ee6)
        return RobotState(q=q, v=v, data=data, J=J, ee=ee6[:3], ee_velocity=ee6[3:], er=er, foci=foci,
                          ellipsoid_rotation=R, ellipsoid_centre=c)

    def floor(self, data: pin.Data, q: np.ndarray) -> np.ndarray:
        """The Pinocchio work alone: ``computeJointJacobians``, the placements the forces need, and ``data.J``.

        The placements are read into a buffer of this object; ``data.J`` is returned.

        Raises:
            ConfigError: ``q`` not ``nq`` finite numbers, or ``data`` not a ``pinocchio.Data``.
        """
        q, _ = self._check(data, q, None, "Kinematics.floor")
        return self._floor(data, q)

    def _floor(self, data: pin.Data, q: np.ndarray) -> np.ndarray:
        """:meth:`floor` without the argument checks."""
        pin.computeJointJacobians(self.model, data, q)
        P = self._placements
        oMi = data.oMi
        for i, j in enumerate(self.read_joints):
            P[i] = oMi[j].homogeneous
        return data.J


@dataclass
class ForceArrays:
    """Point forces as arrays: forces [N] at world points [m], each on one body; one row per force.

    What every :class:`Force` returns (one labelled force as an object:
    :class:`~vfplan_pin.forces.eq17_21_torques.PointForce`).

    Attributes:
        joint: (n,) Pinocchio joint id of each force's body (0: the fixed base, no torque).
        point: (n, 3) application points [m].
        force: (n, 3) forces [N].
        carrier: (n,) the carrier index of a field force (-1 for the attraction).
        obstacle: (n,) the obstacle index of a field force (-1 for the attraction).
        source: What produced them (``"attraction"``, ``"field"``, ``"exact"``).
    """

    joint: np.ndarray
    point: np.ndarray
    force: np.ndarray
    carrier: np.ndarray
    obstacle: np.ndarray
    source: str

    @classmethod
    def empty(cls, source: str) -> ForceArrays:
        """No force (zero rows)."""
        return cls(np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, np.int64),
                   np.zeros(0, np.int64), source)

    def __len__(self) -> int:
        return len(self.joint)

    @property
    def total(self) -> np.ndarray:
        """Sum of the forces [N]."""
        return self.force.sum(axis=0) if len(self.joint) else np.zeros(3)


@dataclass
class FieldActivity:
    """What a repulsive field did on each of its carriers in one state (arrays over carriers).

    Attributes:
        min_cx: Smallest Cx of a nearby obstacle point (``inf`` if none) [-].
        force: Norm of the summed repulsion on the carrier [N].
        in_dmax: Some obstacle point is inside D_max (the field pushes).
        in_dmin: Some obstacle point is inside D_min (Cx <= Kp: eq (24), second case).
        deepest_point: Application point [m] of the carrier's deepest repulsion (where eq (24) acts).
    """

    min_cx: np.ndarray
    force: np.ndarray
    in_dmax: np.ndarray
    in_dmin: np.ndarray
    deepest_point: np.ndarray

    @classmethod
    def idle(cls, n: int) -> FieldActivity:
        """``n`` carriers with nothing near (``min_cx`` = inf, no force)."""
        return cls(np.full(n, np.inf), np.zeros(n), np.zeros(n, bool), np.zeros(n, bool), np.zeros((n, 3)))


class Force(Protocol):
    """A virtual force: point forces on bodies for one robot state (``target``: the attraction's goal [m])."""

    def compute(self, state: RobotState, target: np.ndarray) -> ForceArrays:
        """The point forces [N] on the bodies at ``state``, towards ``target`` [m] for the attraction."""
        ...


class Field(Force, Protocol):
    """A repulsive field: a :class:`Force` with carriers, reporting their :class:`FieldActivity`."""

    carrier_joints: tuple[int, ...]
    carrier_names: tuple[str, ...]
    carrier_kp: np.ndarray
    params: FieldParams

    def repulsion(self, state: RobotState) -> tuple[ForceArrays, FieldActivity]:
        """The field's point forces [N] at ``state``, and which carriers were active."""
        ...


@dataclass
class EllipsoidActivity:
    """One carrier's :class:`FieldActivity`, as an object (for :class:`~vfplan_pin.forces.assemble.StepForces`).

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
