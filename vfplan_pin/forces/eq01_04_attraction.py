"""Attractive force on the end-effector, eqs (1)-(4) of the paper.

    S_t = |P_t - P_e|                                   (1)
    |F_att| = K_att / (1 + exp(-K_s S_t) / K_zero)      (2)
    F_att_unit = (P_t - P_e) / S_t                      (3)
    F_att = F_att_unit * |F_att|                        (4)

Units: positions [m], ``k_s`` [1/m], forces [N].  The paper's Ks = 10 is per
millimetre (see :mod:`vfplan_pin.config`), i.e. ``k_s = 1e4 / m``.
"""

from __future__ import annotations

import math

import numpy as np

from vfplan_pin.config import AttractionParams
from vfplan_pin.forces.base import PointForces, RobotState
from vfplan_pin.model.robot import Robot

__all__ = ["target_distance", "attraction_magnitude", "attractive_force", "AttractiveForce"]


def target_distance(p_target: np.ndarray, p_ee: np.ndarray) -> float:
    """Eq (1): distance S_t [m] from the end-effector to the target."""
    d = np.asarray(p_target, float) - np.asarray(p_ee, float)
    return math.sqrt(float(d @ d))


def attraction_magnitude(s_t: float, params: AttractionParams) -> float:
    """Eq (2): |F_att| [N] at distance ``s_t`` [m].

    Written as ``K_att * K_zero / (K_zero + exp(-K_s S_t))``, which equals eq (2)
    and never overflows.  It rises from ``K_att K_zero / (1 + K_zero)`` at the
    target to ``K_att`` far away; half of ``K_att`` is reached at
    ``S_t = ln(1/K_zero) / K_s`` (0.69 mm with the paper preset).
    """
    e = math.exp(-params.k_s * max(float(s_t), 0.0))
    return params.k_att * params.k_zero / (params.k_zero + e)


def attractive_force(p_target: np.ndarray, p_ee: np.ndarray, params: AttractionParams) -> np.ndarray:
    """Eqs (1), (3), (4): the attractive force vector [N] on the end-effector.

    At the target itself (S_t = 0) the direction of eq (3) is undefined; the
    force is then zero.
    """
    tx, ty, tz = p_target[0] - p_ee[0], p_target[1] - p_ee[1], p_target[2] - p_ee[2]
    s_t = math.sqrt(tx * tx + ty * ty + tz * tz)
    if s_t <= 1e-12:
        return np.zeros(3)
    s = attraction_magnitude(s_t, params) / s_t
    return np.array([tx * s, ty * s, tz * s])


class AttractiveForce:
    """Eqs (1)-(4) and (16): the pull on the end-effector towards a target point.

    A :class:`~vfplan_pin.forces.base.Force`: one point force, at the
    end-effector, on its body.
    """

    def __init__(self, robot: Robot, params: AttractionParams):
        self.robot = robot
        self.params = params
        self._joint = np.array([robot.ee_joint], dtype=np.int64)
        self._none = np.array([-1], dtype=np.int64)

    def force(self, state: RobotState, target: np.ndarray) -> np.ndarray:
        """F_att [N] at the state's end-effector position (eqs (1)-(4))."""
        return attractive_force(target, state.ee, self.params)

    def compute(self, state: RobotState, target: np.ndarray) -> PointForces:
        f = self.force(state, target)
        return PointForces(self._joint, state.ee.reshape(1, 3), f.reshape(1, 3), self._none, self._none,
                           "attraction")
