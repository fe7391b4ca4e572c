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

from vfplan_pin.errors import ConfigError
from vfplan_pin.forces import kernels
from vfplan_pin.forces.arguments import index, int_array, point, real_array
from vfplan_pin.forces.base import ForceArrays

__all__ = ["PointForce", "point_jacobian", "joint_torques", "torques"]


@dataclass(frozen=True)
class PointForce:
    """One force [N] in the world frame applied at a world point [m] of a body, labelled.

    The inspection form (:attr:`~vfplan_pin.forces.assemble.StepForces.forces`, and the
    reference :func:`joint_torques`); the force family itself returns
    :class:`~vfplan_pin.forces.base.ForceArrays` (rows of forces).

    Attributes:
        joint: Pinocchio joint id of the body the point is fixed to.
        point: Application point in the world [m].
        force: Force vector in the world [N].
        source: What produced it (``"attraction"``, ``"field:<ellipsoid>:<obstacle>"``).
        only: If given, the velocity indices whose torque this force may change;
            the others ignore it (used by eq (24), see
            :mod:`~vfplan_pin.forces.eq24_dmin_cancellation`).
    """

    joint: int
    point: np.ndarray
    force: np.ndarray
    source: str = ""
    only: tuple[int, ...] | None = None


def _joint(model: pin.Model, joint: object, key: str) -> int:
    return index(joint, model.njoints, key, f"a joint id of the model, in [0, {model.njoints})")


def point_jacobian(model: pin.Model, data: pin.Data, joint: int, point: np.ndarray) -> np.ndarray:
    """Translational Jacobian (3, nv) of a world point fixed to ``joint``'s body.

    Raises :class:`ConfigError` for a joint id outside the model (Pinocchio would read out of
    bounds) or a point that is not 3 finite coordinates [m].
    """
    joint = _joint(model, joint, "point_jacobian.joint")
    p = _point(point, "point_jacobian.point")
    J = pin.getJointJacobian(model, data, joint, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    r = p - data.oMi[joint].translation
    skew = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
    return J[:3] - skew @ J[3:]


_point = point  # the module-level name: ``point`` is also an argument of point_jacobian


def joint_torques(model: pin.Model, data: pin.Data, forces: Iterable[PointForce]) -> np.ndarray:
    """Eq (20)/(21): ``tau = sum_k J_k(q)^T F_k`` [N m] over point forces.

    Raises :class:`ConfigError` for a force on a joint outside the model, a point or force that is
    not 3 finite numbers, or ``only`` indices outside ``[0, nv)``.
    """
    # plain floats: for a handful of 3-vectors this is several times faster than numpy
    wrenches: dict[int, list[float]] = {}
    tau = np.zeros(model.nv)
    checked = []
    for k, pf in enumerate(forces):
        key = f"joint_torques.forces[{k}]"
        j = _joint(model, pf.joint, f"{key}.joint")
        p, f = _point(pf.point, f"{key}.point"), _point(pf.force, f"{key}.force")
        if pf.only is not None and not all(isinstance(i, int) and 0 <= i < model.nv for i in pf.only):
            raise ConfigError(f"{key}.only", f"velocity indices in [0, {model.nv})", pf.only)
        checked.append(PointForce(j, p, f, pf.source, pf.only))
    for pf in checked:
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


def torques(J: np.ndarray, support: np.ndarray, groups: Iterable[tuple[ForceArrays, np.ndarray | None]],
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

    Raises:
        ConfigError: arrays of other shapes (the kernel reads them unchecked), a body outside
            ``support``, or a point or force that is not finite.
    """
    J = real_array(J, "torques.J", (6, nv), f"a finite Jacobian of shape (6, {nv})")
    support = int_array(support, "torques.support", (None, nv), f"a 0/1 support matrix of shape (njoints, {nv})",
                        np.int8)
    tau = np.zeros(nv)
    for g, (pf, mask) in enumerate(groups):
        if not len(pf):
            continue
        key, m = f"torques.groups[{g}]", len(pf)
        joint = int_array(pf.joint, f"{key}.joint", (m,), f"{m} body ids", np.int64)
        if joint.size and (joint.min() < 0 or joint.max() >= support.shape[0]):
            raise ConfigError(f"{key}.joint", f"body ids in [0, {support.shape[0]})", joint.tolist())
        pts = real_array(pf.point, f"{key}.point", (m, 3), f"finite points [m], shape ({m}, 3)")
        fs = real_array(pf.force, f"{key}.force", (m, 3), f"finite forces [N], shape ({m}, 3)")
        mask = _NO_MASK if mask is None else int_array(mask, f"{key}.mask", (nv,), f"{nv} 0/1 joint flags", np.int8)
        kernels.accumulate_torques(J, support, joint, pts, fs, mask, tau)
    return tau

