"""The result, :class:`TimedTrajectory`, and its independent checks.

The checks: :func:`~vfplan_pin.adapters.timing.trajectory.limit_check` and
:func:`~vfplan_pin.adapters.timing.trajectory.path_deviation`.

A trajectory keeps its Ruckig segments, so that it can be evaluated at any time
(:meth:`TimedTrajectory.state_at`) and re-checked at 1 kHz independently of its output samples.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from vfplan_pin.adapters.timing.corners import _dedupe, _polyline_distance
from vfplan_pin.adapters.timing.limits import TimingLimits
from vfplan_pin.adapters.timing.segments import _evaluate, _grid
from vfplan_pin.errors import ConfigError

__all__ = ["TimedTrajectory", "limit_check", "path_deviation", "LIMIT_CHECK_RATE_HZ"]

#: Rate of the independent limit and deviation checks [Hz].
LIMIT_CHECK_RATE_HZ = 1000.0


@dataclass
class TimedTrajectory:
    """A trajectory sampled at the control rate.

    Attributes:
        t: Sample times [s], shape (M,): multiples of 1 / rate_hz, then the
            exact final time.
        q, qd, qdd: Joint positions [rad], velocities [rad/s], accelerations
            [rad/s^2] at the samples, shape (M, nq).
        duration_s: Final time [s].
        compute_time_s: Wall time of :func:`~vfplan_pin.adapters.timing.timed_path.time_path` [s] (corner reduction,
            Ruckig, sampling, every retry; collision checks not included).
        waypoints_used: How many waypoints the trajectory stops at or passes
            (start and end included).
        tolerance: Path tolerance used [rad] (0: the planned waypoints themselves).
        method: The method that made it: ``"blend"``, ``"rest-to-rest"``,
            ``"waypoints"``, or ``"rest-to-rest (fallback from blend)"``.
        waypoints: The waypoints used, shape (waypoints_used, nq).
        waypoint_times_s: When each is reached [s] (the segment joins).
        peak_velocity, peak_acceleration, peak_jerk: Exact per-joint maxima of
            |qd|, |qdd|, |qddd| over the whole trajectory, from Ruckig's
            piecewise-cubic profiles (not only at the samples), shape (nq,).
        phase_fallbacks: Segments where Ruckig's phase synchronization was not
            possible and the segment was solved along its chord instead.
        tolerances_tried: Every tolerance timed (with a checker and ``retry``).
        check_time_s: Wall time of the collision checks [s].
        min_clearance_m: Smallest exact Coal clearance over the samples [m]
            (None: not checked).
        message: One human line.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    duration_s: float
    compute_time_s: float
    waypoints_used: int
    tolerance: float
    method: str
    waypoints: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    waypoint_times_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    peak_velocity: np.ndarray | None = None
    peak_acceleration: np.ndarray | None = None
    peak_jerk: np.ndarray | None = None
    solve_time_s: float = 0.0  #: corner reduction + Ruckig solves of the result returned [s] (no sampling)
    ruckig_time_s: float = 0.0  #: time inside Ruckig's ``calculate`` for the result returned [s]
    phase_fallbacks: int = 0
    tolerances_tried: tuple[float, ...] = ()
    check_time_s: float = 0.0
    min_clearance_m: float | None = None
    message: str = ""
    collides: bool | None = None  #: a sample touches the scene (Coal; None: not checked)
    _segments: list = field(default_factory=list, repr=False, compare=False)
    _knots: np.ndarray = field(default_factory=lambda: np.zeros(1), repr=False, compare=False)

    @property
    def nq(self) -> int:
        """Number of joints."""
        return int(self.q.shape[1])

    @property
    def collision_free(self) -> bool | None:
        """True/False when checked with Coal at the samples, None when not checked."""
        if self.min_clearance_m is not None:
            return self.min_clearance_m > 0.0
        return None if self.collides is None else not self.collides

    def state_at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, qd, qdd) at any time ``t`` [s] (clipped to [0, duration_s]), from Ruckig."""
        if not self._segments:
            i = int(np.clip(np.searchsorted(self.t, t), 0, len(self.t) - 1))
            return self.q[i].copy(), self.qd[i].copy(), self.qdd[i].copy()
        starts = self._knots[:-1]
        k = int(np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(self._segments) - 1))
        return self._segments[k].at(float(t) - float(starts[k]))

    def max_ratios(self, limits: TimingLimits) -> dict[str, float]:
        """Largest |qd|/v_max, |qdd|/a_max, |qddd|/j_max over all joints.

        From the samples, and from the exact profile peaks when known; jerk
        from finite differences of qdd between samples (by the mean-value
        theorem never above the true peak) and the exact peaks.
        """
        v, a, j = (np.asarray(x, float) for x in (limits.velocity, limits.acceleration, limits.jerk))
        rv = float(np.max(np.abs(self.qd) / v)) if len(self.t) else 0.0
        ra = float(np.max(np.abs(self.qdd) / a)) if len(self.t) else 0.0
        rj = 0.0
        if len(self.t) > 1:
            dt = np.diff(self.t)
            ok = dt > 0
            if ok.any():
                fd = np.abs(np.diff(self.qdd, axis=0)[ok]) / dt[ok, None]
                rj = float(np.max(fd / j))
        if self.peak_velocity is not None:
            rv = max(rv, float(np.max(self.peak_velocity / v)))
            ra = max(ra, float(np.max(self.peak_acceleration / a)))
            rj = max(rj, float(np.max(self.peak_jerk / j)))
        return {"max_velocity_ratio": rv, "max_acceleration_ratio": ra, "max_jerk_ratio": rj}

    def path_deviation(self, path: np.ndarray, rate_hz: float = 0.0) -> float:
        """Distance [rad] between this trajectory and the polyline of ``path``, both ways (:func:`path_deviation`).

        Sampled at ``rate_hz`` (default :data:`LIMIT_CHECK_RATE_HZ`).
        """
        return path_deviation(self, path, rate_hz or LIMIT_CHECK_RATE_HZ)

    def limit_check(self, limits: TimingLimits, rate_hz: float = 0.0) -> dict:
        """Every limit re-checked at ``rate_hz`` (default :data:`LIMIT_CHECK_RATE_HZ`): :func:`limit_check`."""
        return limit_check(self, limits, rate_hz or LIMIT_CHECK_RATE_HZ)

    def csv(self, joint_names: Sequence[str] | None = None) -> str:
        """CSV text: header ``t,q_<joint>...,qd_<joint>...,qdd_<joint>...``, one row per sample."""
        names = list(joint_names) if joint_names is not None else [f"j{i + 1}" for i in range(self.nq)]
        if len(names) != self.nq:
            raise ConfigError("TimedTrajectory.csv.joint_names", f"{self.nq} joint names", len(names))
        header = ["t"] + [f"{p}_{n}" for p in ("q", "qd", "qdd") for n in names]
        data = np.column_stack([self.t, self.q, self.qd, self.qdd])
        rows = [",".join(header)]
        rows += [",".join(f"{x:.10g}" for x in row) for row in data]
        return "\n".join(rows) + "\n"


def limit_check(traj: TimedTrajectory, limits: TimingLimits, rate_hz: float = LIMIT_CHECK_RATE_HZ) -> dict:
    """Every limit re-checked at ``rate_hz`` (1 kHz), independently of the output samples.

    The trajectory is evaluated at multiples of 1 / rate_hz (and its end).
    Velocity and acceleration are checked at each sample, jerk as the finite
    difference of the acceleration between samples; and, independent of the
    evaluated derivatives, the first, second and third finite differences of
    the positions against the velocity, acceleration and jerk limits (by the
    mean-value theorem none of these exceeds the true peak, so a value above
    the limit is a real violation; each difference is first reduced by its
    own rounding bound, 16 * 2^order |q| machine epsilons: each evaluated
    position carries a few epsilons of its own).  A sample counts as a violation when a
    ratio exceeds 1 + 1e-6.

    Returns:
        ``{"rate_hz", "samples", "max_velocity_ratio", "max_acceleration_ratio",
        "max_jerk_ratio", "violations"}``.
    """
    v, a, j = (np.asarray(x, float) for x in (limits.velocity, limits.acceleration, limits.jerk))
    t = _grid(traj.duration_s, rate_hz)
    if traj._segments:
        q, qd, qdd = _evaluate(traj._segments, traj._knots, t, traj.q[0])
    else:
        q, qd, qdd = traj.q, traj.qd, traj.qdd
        t = traj.t
    ok = 1.0 + 1e-6
    rv = np.max(np.abs(qd) / v, axis=1)
    ra = np.max(np.abs(qdd) / a, axis=1)
    rj = np.zeros(len(t))
    if len(t) > 1:
        dt = np.diff(t)
        live = dt > 1e-9
        fj = np.zeros((len(t) - 1, len(v)))
        fj[live] = np.abs(np.diff(qdd, axis=0)[live]) / dt[live, None]
        rj[1:] = np.max(fj / j, axis=1)
        h = 1.0 / rate_hz
        m = len(t) if abs(t[-1] - (len(t) - 1) * h) <= 1e-12 else len(t) - 1  # the uniform part of the grid
        qu = q[:m]
        if m >= 4:  # positions only: mean-value bounds of the velocity, acceleration and jerk
            # less the rounding of the differences themselves (2^order terms, each a few |q| epsilons)
            noise = 16.0 * 2.0 ** np.arange(1, 4) * np.finfo(float).eps * max(float(np.max(np.abs(qu))), 1.0)
            for order, lim, out in ((1, v, rv), (2, a, ra), (3, j, rj)):
                diff = np.maximum(np.abs(np.diff(qu, order, axis=0)) - noise[order - 1], 0.0)
                fd = np.max(diff / h ** order / lim, axis=1)
                out[order:m] = np.maximum(out[order:m], fd)
    bad = (rv > ok) | (ra > ok) | (rj > ok)
    return {"rate_hz": float(rate_hz), "samples": int(len(t)), "max_velocity_ratio": float(rv.max(initial=0.0)),
            "max_acceleration_ratio": float(ra.max(initial=0.0)), "max_jerk_ratio": float(rj.max(initial=0.0)),
            "violations": int(bad.sum())}


def path_deviation(traj: TimedTrajectory, path, rate_hz: float = LIMIT_CHECK_RATE_HZ) -> float:
    """Distance [rad, joint space] between the timed path, sampled at ``rate_hz``, and the planned ``path``.

    Both ways: the largest of a sample's distance to the planned polyline and a planned waypoint's to the
    samples.
    """
    path = _dedupe(np.asarray(path, dtype=float))
    t = np.union1d(_grid(traj.duration_s, rate_hz), np.concatenate([traj._knots, traj.waypoint_times_s])
                   if traj._segments else [])  # and the joins and the corners
    q = _evaluate(traj._segments, traj._knots, t, traj.q[0])[0] if traj._segments else traj.q
    if len(q) == 0:
        return 0.0
    return max(float(np.max(_polyline_distance(q, path))), float(np.max(_polyline_distance(path, q))))
