"""Joint limits as members of the safety layer: velocity limits, and position limits with room to brake.

* :class:`VelocityLimit`: ``-v_i <= qd_i <= v_i`` (the command filter refuses more).
* :class:`AccelerationLimit`: ``|qd_i - qd_i(now)| <= a_i tau``: a command the filter reaches
  within the horizon tau.  The filter moves towards any target at most at a_i; a target
  further away is not followed any faster, and a QP free to jump between far targets from
  one cycle to the next (dampers whose escape direction turns) leaves the arm dithering
  instead of escaping.  With these rows the projection picks what the arm can do now.
* :class:`PositionLimit`: a joint heading for its position limit may go no faster
  than it can stop within the room left, under its acceleration and jerk limits
  (:func:`~vfplan_pin.engine.safety.braking.stop_speed`), after the latency at
  its present speed: ``qd_i <= s(upper_i - q_i - margin - |qd_i| T)`` and the
  mirror for the lower limit.  Only joints closer to a limit than they need to
  stop from full speed get a row.
"""

from __future__ import annotations

import numpy as np

from vfplan_pin._jit import njit
from vfplan_pin.engine.safety import braking
from vfplan_pin.engine.safety.base import Constraint, SafetyCycle
from vfplan_pin.errors import ConfigError

__all__ = ["VelocityLimit", "AccelerationLimit", "PositionLimit"]


class VelocityLimit:
    """``|qd_i| <= fraction * v_i`` for every joint.

    Args:
        fraction: The share of the cycle's velocity limit the command may use, (0, 1].
    """

    name = "velocity"
    soft = False

    def __init__(self, fraction: float = 1.0):
        if not 0.0 < float(fraction) <= 1.0:
            raise ConfigError("VelocityLimit.fraction", "a number in (0, 1]", fraction)
        self.fraction = float(fraction)
        self._rows: tuple[SafetyCycle, Constraint] | None = None  # the cycle they were made for (its limits are fixed)

    def compute_qp_inequalities(self, cycle: SafetyCycle, dt: float) -> Constraint:
        """``-f vmax <= qd <= f vmax`` per joint [rad/s] (``f``: ``fraction``); the same rows every cycle."""
        if self._rows is None or self._rows[0] is not cycle:
            nv = cycle.model.nv
            v = self.fraction * cycle.vlim
            self._rows = (cycle, Constraint(np.vstack([np.eye(nv), -np.eye(nv)]), np.concatenate([v, v])))
        return self._rows[1]


class AccelerationLimit:
    """``qd_i(now) - a_i tau <= qd_i <= qd_i(now) + a_i tau`` for every joint (see the module docstring).

    Args:
        horizon_s: tau [s].
    """

    name = "acceleration"
    soft = False

    def __init__(self, horizon_s: float = 0.1):
        if not float(horizon_s) > 0.0:
            raise ConfigError("AccelerationLimit.horizon_s", "a horizon > 0 [s]", horizon_s)
        self.horizon = float(horizon_s)
        self._G: np.ndarray | None = None
        self._h = np.zeros(0)

    def compute_qp_inequalities(self, cycle: SafetyCycle, dt: float) -> Constraint:
        """``qd(now) - a tau <= qd <= qd(now) + a tau`` per joint [rad/s] (``tau``: ``horizon`` [s])."""
        nv = cycle.model.nv
        if self._G is None or self._G.shape[1] != nv:
            self._G = np.vstack([np.eye(nv), -np.eye(nv)])
            self._h = np.zeros(2 * nv)
        _acceleration_rows(cycle.qd, cycle.alim, self.horizon, self._h)
        return Constraint(self._G, self._h.copy())


class PositionLimit:
    """A joint near a position limit keeps the speed it can still stop from (see the module docstring).

    Args:
        lower, upper: Position limits [rad] (default the robot's).
        margin_rad: Room kept short of each limit [rad].
    """

    name = "position"
    soft = False

    def __init__(self, lower: np.ndarray | None = None, upper: np.ndarray | None = None, margin_rad: float = 0.0):
        self.lower = None if lower is None else np.asarray(lower, float)
        self.upper = None if upper is None else np.asarray(upper, float)
        if not float(margin_rad) >= 0.0:
            raise ConfigError("PositionLimit.margin_rad", "a margin >= 0 [rad]", margin_rad)
        self.margin = float(margin_rad)
        self._G: np.ndarray | None = None
        self._h = np.zeros(0)

    def compute_qp_inequalities(self, cycle: SafetyCycle, dt: float) -> Constraint:
        """Rows that keep each joint to a speed it can still stop from before its limits, less the margin [rad/s]."""
        robot = cycle.robot
        lower = robot.lower if self.lower is None else self.lower
        upper = robot.upper if self.upper is None else self.upper
        nv = cycle.model.nv
        if self._G is None or self._G.shape[1] != nv:
            self._G = np.zeros((2 * nv, nv))
            self._h = np.zeros(2 * nv)
        m = _position_rows(cycle.q, cycle.qd, lower, upper, cycle.vlim, cycle.alim, cycle.jlim, cycle.latency,
                           self.margin, self._G, self._h)
        return Constraint(self._G[:m].copy(), self._h[:m].copy())


@njit
def _acceleration_rows(qd, alim, horizon, h):
    """The right-hand sides of :class:`AccelerationLimit` into ``h``: ``qd + a tau``, then ``a tau - qd`` [rad/s]."""
    nv = qd.shape[0]
    for i in range(nv):
        step = alim[i] * horizon
        h[i] = qd[i] + step
        h[nv + i] = step - qd[i]


@njit
def _position_rows(q, qd, lower, upper, vlim, amax, jmax, latency, margin, G, h):
    """The rows of :class:`PositionLimit` into ``G``, ``h``: how many."""
    m = 0
    for i in range(q.shape[0]):
        late = abs(qd[i]) * latency + margin
        need = vlim[i] * (vlim[i] / (2.0 * amax[i]) + amax[i] / (2.0 * jmax[i]))  # to stop from full speed
        for sign in (1.0, -1.0):
            room = (upper[i] - q[i] if sign > 0.0 else q[i] - lower[i]) - late
            if not room < need:  # also an infinite limit
                continue
            for j in range(q.shape[0]):
                G[m, j] = 0.0
            G[m, i] = sign
            h[m] = braking.stop_speed(room, amax[i], jmax[i])
            m += 1
    return m
