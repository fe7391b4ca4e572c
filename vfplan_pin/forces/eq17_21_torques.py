"""Forces to joint torques, eqs (16)-(21) of the paper.

The paper propagates each force down the chain link by link (eqs (17)-(19))
and notes the result is ``tau = J^T F`` (eq (20)).  We compute that same
quantity exactly with Pinocchio: for a force ``F`` [N] applied at a world point
``p`` [m] of the body of joint ``j``,

    tau = J_p(q)^T F,   J_p = J_v - [p - o_j]x J_w

where ``J = [J_v; J_w]`` is the joint's Jacobian in ``LOCAL_WORLD_ALIGNED``
(``o_j`` its origin).  Equivalently ``tau = J^T [F; (p - o_j) x F]``, which is
what we evaluate: forces on the same body are first summed into one wrench
about the joint origin, so each body costs one Jacobian product.

Requires ``pin.computeJointJacobians(model, data, q)`` for the current ``q``.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from vfplan_pin.forces import kernels
from vfplan_pin.forces.base import PointForces

__all__ = ["PointForce", "point_jacobian", "joint_torques", "torques"]


@dataclass(frozen=True)
class PointForce:
    """A force [N] in the world frame applied at a world point [m] of a body.

    Attributes:
        joint: Pinocchio joint id of the body the point is fixed to.
        point: Application point in the world [m].
        force: Force vector in the world [N].
        source: What produced it (``"attraction"``, ``"field:<ellipsoid>:<obstacle>"``).
        only: If given, the velocity indices whose torque this force may change;
            the others ignore it (used by eq (24), see ``forces.py``).
    """

    joint: int
    point: np.ndarray
    force: np.ndarray
    source: str = ""
    only: tuple[int, ...] | None = None


def point_jacobian(model: pin.Model, data: pin.Data, joint: int, point: np.ndarray) -> np.ndarray:
    """Translational Jacobian (3, nv) of a world point fixed to ``joint``'s body."""
    J = pin.getJointJacobian(model, data, joint, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    r = np.asarray(point, float) - data.oMi[joint].translation
    skew = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
    return J[:3] - skew @ J[3:]


def joint_torques(model: pin.Model, data: pin.Data, forces: Iterable[PointForce]) -> np.ndarray:
    """Eq (20)/(21): ``tau = sum_k J_k(q)^T F_k`` [N m] over point forces."""
    # plain floats: for a handful of 3-vectors this is several times faster than numpy
    wrenches: dict[int, list[float]] = {}
    tau = np.zeros(model.nv)
    for pf in forces:
        if pf.joint <= 0:
            continue  # a force on the fixed base produces no joint torque
        if pf.only is not None:
            r = pf.point - data.oMi[pf.joint].translation
            wrench = np.concatenate([pf.force, np.cross(r, pf.force)])
            t = pin.getJointJacobian(model, data, pf.joint, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).T @ wrench
            idx = list(pf.only)
            tau[idx] += t[idx]
            continue
        px, py, pz = (pf.point - data.oMi[pf.joint].translation).tolist()
        fx, fy, fz = pf.force.tolist()
        w = wrenches.get(pf.joint)
        if w is None:
            w = wrenches[pf.joint] = [0.0] * 6
        w[0] += fx
        w[1] += fy
        w[2] += fz
        w[3] += py * fz - pz * fy
        w[4] += pz * fx - px * fz
        w[5] += px * fy - py * fx
    for j, wj in wrenches.items():
        tau += pin.getJointJacobian(model, data, j, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).T @ np.array(wj)
    return tau


_NO_MASK = np.array([-1], dtype=np.int8)


def torques(J: np.ndarray, support: np.ndarray, groups: Iterable[tuple[PointForces, np.ndarray | None]],
            nv: int) -> np.ndarray:
    """Eq (20)/(21) for arrays of point forces: ``tau = sum_k J_k(q)^T F_k`` [N m].

    The same quantity as :func:`joint_torques`, from the world-frame Jacobian
    ``data.J`` (one compiled pass, see :mod:`vfplan_pin.forces.kernels`).

    Args:
        J: ``data.J`` after ``computeJointJacobians`` (6, nv).
        support: (njoints, nv) 0/1 support matrix (:func:`~vfplan_pin.forces.base.support_matrix`).
        groups: ``(forces, mask)`` pairs; ``mask`` (nv,) 0/1 limits the joints
            that group may move (eq (24), ``support`` reading), ``None`` for all.
        nv: Number of joint velocities.
    """
    tau = np.zeros(nv)
    for pf, mask in groups:
        if len(pf):
            kernels.accumulate_torques(J, support, pf.joint, pf.point, pf.force, _NO_MASK if mask is None else mask,
                                       tau)
    return tau
