"""Attractive force on the end-effector, eqs (1)-(4) of the paper.

    S_t = |P_t - P_e|                                   (1)
    |F_att| = K_att / (1 + exp(-K_s S_t) / K_zero)      (2)
    F_att_unit = (P_t - P_e) / S_t                      (3)
    F_att = F_att_unit * |F_att|                        (4)

Units: positions [m], ``k_s`` [1/m], forces [N].  The paper's Ks = 10 is per
millimetre (see :mod:`vfplan_pin.config`), i.e. ``k_s = 1e4 / m``.

Every public function here returns finite values for finite input and raises
:class:`~vfplan_pin.errors.ConfigError` for a NaN, an infinity or a wrong shape
(:mod:`vfplan_pin.forces.arguments`).
"""

from __future__ import annotations

import math

import numpy as np

from vfplan_pin.config import AttractionParams
from vfplan_pin.errors import ConfigError
from vfplan_pin.forces.arguments import point
from vfplan_pin.forces.base import ForceArrays, RobotState
from vfplan_pin.model.robot import Robot

__all__ = ["target_distance", "attraction_magnitude", "attractive_force", "capture_damping", "damping_radius",
           "AttractiveForce"]


def target_distance(p_target: np.ndarray, p_ee: np.ndarray) -> float:
    """Eq (1): distance S_t [m] from the end-effector to the target."""
    d = point(p_target, "target_distance.p_target") - point(p_ee, "target_distance.p_ee")
    return math.hypot(*d.tolist())


def attraction_magnitude(s_t: float, params: AttractionParams) -> float:
    """Eq (2): |F_att| [N] at distance ``s_t`` [m].

    Written as ``K_att * K_zero / (K_zero + exp(-K_s S_t))``, which equals eq (2)
    and never overflows.  It rises from ``K_att K_zero / (1 + K_zero)`` at the
    target to ``K_att`` far away; half of ``K_att`` is reached at
    ``S_t = ln(1/K_zero) / K_s`` (0.69 mm with the paper preset).  Within
    ``params.capture_radius_m`` of the target it is scaled by ``S_t / capture_radius_m``
    (:class:`~vfplan_pin.config.AttractionParams`).  A negative
    ``s_t`` counts as 0, ``+inf`` gives ``K_att``; NaN raises :class:`ConfigError`.
    """
    s = float(s_t)
    if math.isnan(s):
        raise ConfigError("attraction_magnitude.s_t", "a distance [m] (not NaN)", s)
    return _magnitude(s, params)


def _magnitude(s_t: float, params: AttractionParams) -> float:
    s = max(s_t, 0.0)
    e = math.exp(-params.k_s * s)
    m = params.k_att * params.k_zero / (params.k_zero + e)
    r = params.capture_radius_m
    return m * (s / r) if s < r else m  # inside the capture radius: linear to zero at the target


def attractive_force(p_target: np.ndarray, p_ee: np.ndarray, params: AttractionParams) -> np.ndarray:
    """Eqs (1), (3), (4): the attractive force vector [N] on the end-effector.

    At the target itself (S_t = 0) the direction of eq (3) is undefined; the
    force is then zero.  Raises :class:`ConfigError` unless both points are 3
    finite coordinates.
    """
    return _attractive_force(point(p_target, "attractive_force.p_target"), point(p_ee, "attractive_force.p_ee"),
                             params)


def _attractive_force(p_target: np.ndarray, p_ee: np.ndarray, params: AttractionParams,
                      v_ee: np.ndarray | None = None) -> np.ndarray:
    """:func:`attractive_force` without the argument checks (the VF loop's call: its own finite points).

    With ``v_ee`` [m/s] and a ``capture_damping_n_s_m`` c > 0, within :func:`damping_radius` the
    force also has ``-c v_ee``, its magnitude capped at ``k_att`` (:func:`capture_damping`).
    """
    (ax, ay, az), (bx, by, bz) = p_target.tolist(), p_ee.tolist()  # Python floats: overflow gives inf, silently
    tx, ty, tz = ax - bx, ay - by, az - bz
    s_t = math.sqrt(tx * tx + ty * ty + tz * tz)
    if s_t <= 1e-12:
        f = np.zeros(3)  # at the target eq (3)'s direction is undefined: no pull
    elif not math.isfinite(s_t):  # |P_t - P_e| beyond 1e154 m: the squares (or, past 1e308 m, the difference)
        tx, ty, tz = 0.5 * ax - 0.5 * bx, 0.5 * ay - 0.5 * by, 0.5 * az - 0.5 * bz
        h = math.hypot(tx, ty, tz)  # half the distance: finite for finite points; there |F_att| = K_att
        return np.array([tx / h, ty / h, tz / h]) * params.k_att
    else:
        s = _magnitude(s_t, params) / s_t
        f = np.array([tx * s, ty * s, tz * s])
    if v_ee is not None and params.capture_damping_n_s_m > 0.0 and s_t < damping_radius(params):
        f += capture_damping(v_ee, params)
    return f


def damping_radius(params: AttractionParams) -> float:
    """Where the capture damping acts [m]: the larger of its own radius and the capture radius."""
    return max(params.capture_damping_radius_m, params.capture_radius_m)


def capture_damping(v_ee: np.ndarray, params: AttractionParams) -> np.ndarray:
    """The capture zone's damping force ``-c v_ee`` [N], its magnitude capped at ``k_att``.

    ``v_ee`` is the end-effector's velocity [m/s] (finite); c is ``params.capture_damping_n_s_m``
    [N s/m].  The cap keeps the term bounded whatever the speed (a fast arm entering the zone is
    braked by at most the pull's own limit).
    """
    d = -params.capture_damping_n_s_m * np.asarray(v_ee, float)
    m = float(np.linalg.norm(d))
    if m > params.k_att:
        d *= params.k_att / m
    return d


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
        """F_att [N] at the state's end-effector position (eqs (1)-(4)).

        Raises :class:`ConfigError` unless ``target`` is 3 finite coordinates [m].
        """
        return _attractive_force(point(target, "AttractiveForce.target"), state.ee, self.params, state.ee_velocity)

    def compute(self, state: RobotState, target: np.ndarray) -> ForceArrays:
        """The pull as one point force on the end-effector's body (see :meth:`force`)."""
        f = self.force(state, target)
        return ForceArrays(self._joint, state.ee.reshape(1, 3), f.reshape(1, 3), self._none, self._none,
                           "attraction")
