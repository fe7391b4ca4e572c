"""Ruckig in online mode: the command filter of ``vfplan run``, one ``update`` per control cycle.

Each cycle the virtual-force step asks for a joint velocity
(:class:`~vfplan_pin.engine.online.OnlineStepper`); Ruckig's real-time
trajectory generation (velocity interface) moves the command towards it from
the current commanded position, velocity and acceleration, within the
acceleration and jerk limits, in one control period.  The target velocity is
within the velocity limits, and Ruckig's velocity profile moves monotonically
between the current and the target velocity, so the command keeps every
limit whatever the forces ask.

Only the offline library is used: Ruckig's ``update`` and its ``Trajectory``
(``at_time`` gives the command between two cycles, which the 1 kHz
space-time check samples).  ``intermediate_positions`` (Ruckig's cloud
service) is never set.
"""

from __future__ import annotations

import math

import numpy as np
from ruckig import ControlInterface, InputParameter, OutputParameter, Result, Ruckig, Synchronization, Trajectory

from vfplan_pin.adapters.timing import TimingLimits
from vfplan_pin.errors import ConfigError

__all__ = ["OnlineFilter", "RuckigTrack", "SYNCHRONIZATIONS"]

#: Ruckig's synchronisation of the joints, by name: ``"time"`` (Ruckig's default: every joint reaches its
#: target velocity at the same time), ``"phase"`` (and on a straight line in velocity space, when it can),
#: ``"none"`` (each joint on its own time-optimal profile: the braking of
#: :mod:`vfplan_pin.engine.safety.braking`, which the safety layer's stopping distances assume).
SYNCHRONIZATIONS = {"time": Synchronization.Time, "phase": Synchronization.Phase, "none": Synchronization.No}


def _velocity_input(limits: TimingLimits, synchronization: str) -> InputParameter:
    """Ruckig's input for the velocity interface: ``limits``' velocity, acceleration and jerk limits, synchronized."""
    inp = InputParameter(limits.nq)
    inp.control_interface = ControlInterface.Velocity
    inp.synchronization = SYNCHRONIZATIONS[synchronization]
    inp.max_velocity = list(limits.velocity)
    inp.max_acceleration = list(limits.acceleration)
    inp.max_jerk = list(limits.jerk)
    return inp


class OnlineFilter:
    """Jerk-limited velocity tracking, one Ruckig ``update`` per control cycle.

    Args:
        limits: Velocity [rad/s], acceleration [rad/s^2] and jerk [rad/s^3] limits per joint.
        period_s: The control period [s].
        q0: The start configuration [rad] (at rest).
        synchronization: One of :data:`SYNCHRONIZATIONS`.

    Attributes:
        q, qd, qdd: The command after the last :meth:`update` [rad, rad/s, rad/s^2].
    """

    def __init__(self, limits: TimingLimits, period_s: float, q0: np.ndarray, synchronization: str = "time"):
        if synchronization not in SYNCHRONIZATIONS:
            raise ConfigError("OnlineFilter.synchronization", f"one of {', '.join(SYNCHRONIZATIONS)}",
                              synchronization)
        n = limits.nq
        self.n = n
        self.period = float(period_s)
        self.otg = Ruckig(n, self.period)
        self.inp = _velocity_input(limits, synchronization)
        self.out = OutputParameter(n)
        inp = self.inp
        inp.current_position = [float(x) for x in q0]
        inp.current_velocity = [0.0] * n
        inp.current_acceleration = [0.0] * n
        inp.target_velocity = [0.0] * n
        inp.target_acceleration = [0.0] * n
        self.q = np.array(q0, dtype=float)
        self.qd = np.zeros(n)
        self.qdd = np.zeros(n)
        self._t_start = 0.0

    def update(self, qd_target: np.ndarray) -> None:
        """One cycle towards the joint velocity ``qd_target`` [rad/s]; sets :attr:`q`, :attr:`qd`, :attr:`qdd`.

        Raises:
            ConfigError: Ruckig refused the input (a target outside the limits, or not finite).
        """
        inp, out = self.inp, self.out
        inp.target_velocity = qd_target.tolist()
        res = self.otg.update(inp, out)
        if res not in (Result.Working, Result.Finished):
            raise ConfigError("OnlineFilter.qd_target", f"finite velocities within the limits (Ruckig: {res})",
                              qd_target.tolist())
        self._t_start = out.time - self.period  # the trajectory's time at the start of this cycle
        self.q[:] = out.new_position
        self.qd[:] = out.new_velocity
        self.qdd[:] = out.new_acceleration
        out.pass_to_input(inp)

    def within_cycle(self, tau: float) -> np.ndarray:
        """The command's position [rad] ``tau`` seconds after the start of the last cycle (0 < tau <= period)."""
        pos, _, _ = self.out.trajectory.at_time(self._t_start + float(tau))
        return np.asarray(pos, dtype=float)

    def within_cycle_state(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """The command's position [rad] and velocity [rad/s] ``tau`` seconds after the start of the last cycle."""
        pos, vel, _ = self.out.trajectory.at_time(self._t_start + float(tau))
        return np.asarray(pos, dtype=float), np.asarray(vel, dtype=float)


class RuckigTrack:
    """An online run's command at any time, for the space-time judge.

    A :class:`~vfplan_pin.model.space_time.Track`.

    At a grid time, the samples the loop recorded; between them, Ruckig's trajectory of that
    cycle computed again offline (``calculate``) from the cycle's start state and target
    velocity, which is the trajectory ``update`` followed (the same input; equal to 1e-16 rad
    here).  Over an interval, ``|qd_j|`` is at most the mean of its ends plus
    ``a_max,j (b - a) / 2`` (the acceleration limit holds within the cycle).

    Args:
        limits: The filter's limits.
        period_s: The control period [s].
        starts: ``(q, qd, qdd)`` at the start of each cycle, each (n_cycles, nq).
        targets: The target velocity of each cycle, (n_cycles, nq) [rad/s].
        grid_q, grid_qd: The samples at the grid times ``k * period_s / sub``.
        synchronization: The filter's (:data:`SYNCHRONIZATIONS`): the trajectory computed again is the one
            the filter followed only with the same.
    """

    def __init__(self, limits: TimingLimits, period_s: float, starts: tuple[np.ndarray, np.ndarray, np.ndarray],
                 targets: np.ndarray, grid_q: np.ndarray, grid_qd: np.ndarray, synchronization: str = "time"):
        self.limits = limits
        self.period = float(period_s)
        self.q0, self.qd0, self.qdd0 = (np.asarray(x, float) for x in starts)
        self.targets = np.asarray(targets, float)
        self.grid_q = grid_q
        self.grid_qd = grid_qd
        self.amax = np.asarray(limits.acceleration, float)
        n = limits.nq
        self._otg = Ruckig(n)
        self._inp = _velocity_input(limits, synchronization)
        self._traj = Trajectory(n)
        inp = self._inp
        inp.target_acceleration = [0.0] * n
        self._cycle = -1

    def state(self, t: float, i: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """See :meth:`~vfplan_pin.model.space_time.Track.state` (between grid times, Ruckig's cycle recomputed)."""
        if i is not None:
            return self.grid_q[i], self.grid_qd[i]
        n = len(self.targets)
        k = min(max(int(math.floor(t / self.period + 1e-9)), 0), n - 1)
        if k != self._cycle:
            inp = self._inp
            inp.current_position = self.q0[k].tolist()
            inp.current_velocity = self.qd0[k].tolist()
            inp.current_acceleration = self.qdd0[k].tolist()
            inp.target_velocity = self.targets[k].tolist()
            res = self._otg.calculate(inp, self._traj)
            if res not in (Result.Working, Result.Finished):  # pragma: no cover - the loop's update accepted it
                raise ConfigError("RuckigTrack.targets", f"the cycle's Ruckig input again (Ruckig: {res})", k)
            self._cycle = k
        pos, vel, _ = self._traj.at_time(min(max(t - k * self.period, 0.0), self.period))
        return np.asarray(pos, dtype=float), np.asarray(vel, dtype=float)

    def velocity_bound(self, a: float, b: float, qd_a: np.ndarray, qd_b: np.ndarray) -> np.ndarray:
        """See :meth:`~vfplan_pin.model.space_time.Track.velocity_bound`: the ends' mean plus ``amax (b - a) / 2``."""
        return 0.5 * (np.abs(qd_a) + np.abs(qd_b) + self.amax * (b - a))
