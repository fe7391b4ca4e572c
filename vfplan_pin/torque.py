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

__all__ = ["PointForce", "point_jacobian", "joint_torques"]


@dataclass(frozen=True)
class PointForce:
    """A force [N] in the world frame applied at a world point [m] of a body.

    Attributes:
        joint: Pinocchio joint id of the body the point is fixed to.
        point: Application point in the world [m].
        force: Force vector in the world [N].
        source: What produced it (``"attraction"``, ``"field:<ellipsoid>:<obstacle>"``).
    """

    joint: int
    point: np.ndarray
    force: np.ndarray
    source: str = ""


def point_jacobian(model: pin.Model, data: pin.Data, joint: int, point: np.ndarray) -> np.ndarray:
    """Translational Jacobian (3, nv) of a world point fixed to ``joint``'s body."""
    J = pin.getJointJacobian(model, data, joint, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    r = np.asarray(point, float) - data.oMi[joint].translation
    skew = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
    return J[:3] - skew @ J[3:]


def joint_torques(model: pin.Model, data: pin.Data, forces: Iterable[PointForce]) -> np.ndarray:
    """Eq (20)/(21): ``tau = sum_k J_k(q)^T F_k`` [N m] over point forces."""
    wrenches: dict[int, np.ndarray] = {}
    for pf in forces:
        r = pf.point - data.oMi[pf.joint].translation
        f = pf.force
        w = wrenches.get(pf.joint)
        if w is None:
            w = wrenches[pf.joint] = np.zeros(6)
        w[0] += f[0]
        w[1] += f[1]
        w[2] += f[2]
        w[3] += r[1] * f[2] - r[2] * f[1]
        w[4] += r[2] * f[0] - r[0] * f[2]
        w[5] += r[0] * f[1] - r[1] * f[0]
    tau = np.zeros(model.nv)
    for j, w in wrenches.items():
        if j <= 0:
            continue  # a force on the fixed base produces no joint torque
        tau += pin.getJointJacobian(model, data, j, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).T @ w
    return tau
