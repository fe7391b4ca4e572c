"""Ruckig segments: the offline solves, their exact peaks, and sampling a chain of them.

``_Solver`` holds one offline Ruckig per path (``Ruckig(dofs).calculate`` only: no control
cycle, never intermediate waypoints): a phase-synchronized rest-to-rest move between two
waypoints (or, when Ruckig leaves phase synchronization, one degree of freedom along the chord),
and a straight line along a chord between two speeds (the ``blend`` method's chords).  A
``_Segment`` is one such trajectory, or a corner blend given as constant-jerk pieces, with
its pieces kept for exact peaks (``_peaks``) and fast sampling (``_evaluate``).
"""

from __future__ import annotations

import math
import time

import numpy as np
import ruckig as _ruckig

from vfplan_pin.adapters.blend import change_distance
from vfplan_pin.adapters.timing.limits import TimingLimits

_PHASE_RTOL = 1e-9  # phase-synchronized: per-joint phase durations agree to this fraction of the duration
_SHRINK = (0.0, 1e-9, 1e-7, 1e-5, 1e-3)  # relative limit reductions tried when Ruckig fails
_END_MERGE = 1e-3  # a grid sample closer than this many periods to the final time is replaced by it


def _piece_peaks(t, j, a0, v0) -> np.ndarray:
    """Exact peak |v|, |a|, |j| over constant-jerk pieces, rows = DOFs, shape (3, n).

    A piece of duration t starts at (v0, a0) and has constant jerk j: its
    acceleration is linear (peaks at the ends), its velocity quadratic (peaks at
    the ends or where the acceleration crosses zero inside the piece).
    """
    live = t > 0.0
    a1 = a0 + j * t
    v1 = v0 + a0 * t + 0.5 * j * t * t
    jn = np.where(j != 0.0, j, 1.0)
    tau = np.where(j != 0.0, -a0 / jn, -1.0)
    vmid = np.where((tau > 0.0) & (tau < t), np.abs(v0 - 0.5 * a0 * a0 / jn), 0.0)
    pv = np.where(live, np.maximum(np.maximum(np.abs(v0), np.abs(v1)), vmid), 0.0).max(axis=1)
    pa = np.where(live, np.maximum(np.abs(a0), np.abs(a1)), 0.0).max(axis=1)
    pj = np.where(live, np.abs(j), 0.0).max(axis=1)
    return np.array([pv, pa, pj])


class _Segment:
    """One Ruckig trajectory, either over all joints or over s in [0, 1] along a chord (``scalar``).

    ``pieces``: the constant-jerk pieces of every joint, ``(t, p, v, a, j)``,
    each of shape (nq, 7): durations, and position, velocity, acceleration at
    each piece's start and its jerk (joint space, a scalar segment mapped onto
    its chord); None when a Ruckig profile has a brake or accel phase (never for
    the inputs of :func:`~vfplan_pin.adapters.timing.timed_path.time_path`, which start within the limits): then
    samples come from Ruckig's ``at_time``.
    """

    __slots__ = ("traj", "duration", "q0", "delta", "scalar", "pieces", "_extra_peaks")

    def __init__(self, traj, q0: np.ndarray, delta: np.ndarray, scalar: bool, end: float | None = None):
        self.traj = traj
        self.duration = float(traj.duration)
        self.q0 = q0
        self.delta = delta
        self.scalar = scalar
        self._extra_peaks = None
        sections = traj.profiles
        section = sections[0]
        simple = len(sections) == 1 and all(p.brake.duration == 0.0 and p.accel.duration == 0.0 for p in section)
        if not simple:
            self.pieces = None
            self._extra_peaks = _slow_peaks(sections)
            if scalar:
                self._extra_peaks = self._extra_peaks[:, :1] * np.abs(delta)
            return
        t = np.array([p.t for p in section], dtype=float)
        j = np.array([p.j for p in section], dtype=float)
        pp = np.array([p.p for p in section], dtype=float)[:, :7]
        v = np.array([p.v for p in section], dtype=float)[:, :7]
        a = np.array([p.a for p in section], dtype=float)[:, :7]
        if scalar:
            if end is not None:
                # Ruckig reaches its target position to ~1e-10; scaled so that the chord ends exactly at
                # ``end`` (the next segment's start), a change of that relative size in every limit
                h = t[0]
                last = pp[0, 6] + h[6] * (v[0, 6] + h[6] * (a[0, 6] / 2.0 + h[6] * j[0, 6] / 6.0))
                if last > 0.0 and end > 0.0:
                    f = end / last
                    pp, v, a, j = pp * f, v * f, a * f, j * f
            d = delta[:, None]
            t, pp, v, a, j = np.repeat(t, len(delta), axis=0), q0[:, None] + pp * d, v * d, a * d, j * d
        self.pieces = (t, pp, v, a, j)

    @classmethod
    def from_pieces(cls, pieces, q0: np.ndarray) -> _Segment:
        """A segment given directly as constant-jerk pieces (a corner blend), no Ruckig trajectory."""
        seg = cls.__new__(cls)
        seg.traj, seg.q0, seg.delta, seg.scalar, seg._extra_peaks = None, q0, np.zeros_like(q0), False, None
        t, P, V, A, J = (np.asarray(x, dtype=float) for x in pieces)
        seg.pieces = (t, P, V, A, J)
        seg.duration = float(t[0].sum())
        return seg

    def at(self, tau: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, qd, qdd) at segment time ``tau``, from Ruckig's ``at_time`` (or the pieces of a blend)."""
        if self.traj is None:  # a blend: its pieces
            q, qd, qdd = _evaluate([self], np.array([0.0, self.duration]), np.array([float(tau)]), self.q0)
            return q[0], qd[0], qdd[0]
        p, v, a = self.traj.at_time(min(max(float(tau), 0.0), self.duration))
        p, v, a = np.asarray(p, float), np.asarray(v, float), np.asarray(a, float)
        if self.scalar:
            return self.q0 + p[0] * self.delta, v[0] * self.delta, a[0] * self.delta
        return p, v, a


def _slow_peaks(sections) -> np.ndarray:
    """Peaks of Ruckig profiles with brake / accel phases, shape (3, dofs)."""
    out: np.ndarray | None = None
    for section in sections:
        rows_t, rows_j, rows_a, rows_v, owner = [], [], [], [], []
        for i, p in enumerate(section):
            rows_t.append(list(p.t))
            rows_j.append(list(p.j))
            rows_a.append(list(p.a[:7]))
            rows_v.append(list(p.v[:7]))
            owner.append(i)
            for br in (p.brake, p.accel):
                if br.duration > 0.0:
                    rows_t.append(list(br.t) + [0.0] * 5)
                    rows_j.append(list(br.j) + [0.0] * 5)
                    rows_a.append(list(br.a) + [0.0] * 5)
                    rows_v.append(list(br.v) + [0.0] * 5)
                    owner.append(i)
        pk = _piece_peaks(*(np.array(x, dtype=float) for x in (rows_t, rows_j, rows_a, rows_v)))
        res = np.zeros((3, len(section)))
        for r, i in enumerate(owner):
            res[:, i] = np.maximum(res[:, i], pk[:, r])
        out = res if out is None else np.maximum(out, res)
    if out is None:
        raise ValueError("a Ruckig trajectory without profile sections")
    return out


def _peaks(segments: list[_Segment], nq: int) -> np.ndarray:
    """Exact peak |qd|, |qdd|, |qddd| per joint over all segments, shape (3, nq)."""
    out = np.zeros((3, nq))
    simple = [s.pieces for s in segments if s.pieces is not None]
    if simple:
        t, _, v, a, j = (np.concatenate([pc[k] for pc in simple]) for k in range(5))
        out = np.maximum(out, _piece_peaks(t, j, a, v).reshape(3, len(simple), nq).max(axis=1))
    for s in segments:
        if s._extra_peaks is not None:
            out = np.maximum(out, s._extra_peaks)
    return out


class _Solver:
    """Offline Ruckig, reused for every segment of one path."""

    def __init__(self, limits: TimingLimits):
        self.nq = limits.nq
        self.vmax = np.array(limits.velocity)
        self.amax = np.array(limits.acceleration)
        self.jmax = np.array(limits.jerk)
        self.otg = _ruckig.Ruckig(self.nq)  # no control cycle: offline calculate() only
        self.inp = _ruckig.InputParameter(self.nq)
        self.limits = (self.vmax.tolist(), self.amax.tolist(), self.jmax.tolist())
        self.inp.max_velocity, self.inp.max_acceleration, self.inp.max_jerk = self.limits
        self.otg1 = _ruckig.Ruckig(1)
        self.inp1 = _ruckig.InputParameter(1)
        self.fallbacks = 0  # segments where Ruckig left phase synchronization
        self.ruckig_time = 0.0  # wall time inside Ruckig's calculate [s]
        self.shrunk = 0  # Ruckig solves retried with slightly smaller limits

    def _solve(self, otg, inp, dofs: int, limits: tuple[list, list, list]):
        """Ruckig's offline ``calculate``; on a failure, again with the limits shrunk a little.

        Ruckig 0.19 can fail ("error in step 1") on inputs exactly at a boundary
        between two profile types (e.g. a rest-to-rest move whose length is, to
        the last bit, the one that just reaches the acceleration limit with no
        constant-acceleration phase); slightly smaller limits move it off the
        boundary and stay within the original ones.
        """
        traj = _ruckig.Trajectory(dofs)
        ok = (_ruckig.Result.Working, _ruckig.Result.Finished)
        for k, eps in enumerate(_SHRINK):
            if k:
                inp.max_velocity, inp.max_acceleration, inp.max_jerk = ([x * (1.0 - eps) for x in lim]
                                                                        for lim in limits)
                self.shrunk += 1
            t0 = time.perf_counter()
            try:
                res = otg.calculate(inp, traj)
            except _ruckig.RuckigError:
                res = None
            self.ruckig_time += time.perf_counter() - t0
            if res in ok:
                break
        else:
            raise RuntimeError(f"Ruckig failed ({res}) on {inp}")
        if k:
            inp.max_velocity, inp.max_acceleration, inp.max_jerk = limits
        return traj

    def rest_to_rest(self, q0: np.ndarray, q1: np.ndarray) -> _Segment:
        """Straight-line motion from rest at ``q0`` to rest at ``q1``."""
        inp, z = self.inp, [0.0] * self.nq
        inp.current_position, inp.current_velocity, inp.current_acceleration = q0.tolist(), z, z
        inp.target_position, inp.target_velocity, inp.target_acceleration = q1.tolist(), z, z
        inp.synchronization = _ruckig.Synchronization.Phase
        traj = self._solve(self.otg, inp, self.nq, self.limits)
        delta = q1 - q0
        # joints moving less than 1e-12 rad do not constrain the chord (and would overflow the limits below)
        moving = np.abs(delta) > 1e-12
        ts = np.array([p.t for p in traj.profiles[0]])[moving]
        if not moving.any() or np.all(np.abs(ts - ts[0]) <= _PHASE_RTOL * max(float(traj.duration), 1e-300)):
            return _Segment(traj, q0, delta, scalar=False)
        # Ruckig fell back to time synchronization: solve along the chord instead
        self.fallbacks += 1
        ad = np.abs(delta[moving])
        i1 = self.inp1
        i1.current_position, i1.current_velocity, i1.current_acceleration = [0.0], [0.0], [0.0]
        i1.target_position, i1.target_velocity, i1.target_acceleration = [1.0], [0.0], [0.0]
        vmax1, amax1, jmax1 = ([float(np.min(x[moving] / ad))] for x in (self.vmax, self.amax, self.jmax))
        lim1 = (vmax1, amax1, jmax1)
        i1.max_velocity, i1.max_acceleration, i1.max_jerk = lim1
        return _Segment(self._solve(self.otg1, i1, 1, lim1), q0, delta, scalar=True)

    def line(self, q0: np.ndarray, u: np.ndarray, length: float, v0: float, v1: float,
             scaled: tuple[float, float, float]) -> _Segment:
        """Straight motion from ``q0`` along the unit direction ``u`` over ``length`` [rad], as one Ruckig DOF.

        From speed ``v0`` to ``v1`` [rad/s] (zero acceleration at both ends): the arc length along the
        chord, with the chord's scaled limits ``scaled`` = (V, A, J) (exactly on the chord, time-optimal).
        """
        i1 = self.inp1
        i1.current_position, i1.current_velocity, i1.current_acceleration = [0.0], [float(v0)], [0.0]
        i1.target_position, i1.target_velocity, i1.target_acceleration = [float(length)], [float(v1)], [0.0]
        lim1 = ([float(scaled[0])], [float(scaled[1])], [float(scaled[2])])
        i1.max_velocity, i1.max_acceleration, i1.max_jerk = lim1
        return _Segment(self._solve(self.otg1, i1, 1, lim1), q0, u, scalar=True, end=float(length))

    def line_time(self, length: float, v0: float, v1: float, scaled: tuple[float, float, float]) -> float:
        """Duration [s] of :meth:`line` (inf when the speed change does not fit in ``length``)."""
        if length < -1e-12:
            return math.inf
        if change_distance(v0, v1, scaled[1], scaled[2]) > max(length, 0.0) * (1.0 + 1e-9):
            return math.inf
        if length <= 1e-12:
            return 0.0
        i1 = self.inp1
        i1.current_position, i1.current_velocity, i1.current_acceleration = [0.0], [float(v0)], [0.0]
        i1.target_position, i1.target_velocity, i1.target_acceleration = [float(length)], [float(v1)], [0.0]
        lim1 = ([float(scaled[0])], [float(scaled[1])], [float(scaled[2])])
        i1.max_velocity, i1.max_acceleration, i1.max_jerk = lim1
        return float(self._solve(self.otg1, i1, 1, lim1).duration)


def _evaluate(segments: list[_Segment], knots: np.ndarray, t: np.ndarray, q_start: np.ndarray):
    """(q, qd, qdd) of the chained segments at the times ``t`` (inside [0, knots[-1]])."""
    durations = np.diff(knots)
    nq = len(q_start)
    q, qd, qdd = np.tile(q_start, (len(t), 1)), np.zeros((len(t), nq)), np.zeros((len(t), nq))
    if not segments:
        return q, qd, qdd
    seg = np.clip(np.searchsorted(knots[:-1], t, side="right") - 1, 0, len(segments) - 1)
    tau = np.clip(t - knots[seg], 0.0, durations[seg])
    simple = np.array([s.pieces is not None for s in segments])
    if simple.any():
        # every simple segment's pieces stacked, (S, nq, 7); samples gathered in one pass
        rank = np.cumsum(simple) - 1
        T, P, V, A, J = (np.stack([s.pieces[k] for s in segments if s.pieces is not None]) for k in range(5))
        ends = np.cumsum(T, axis=2)
        sel = np.flatnonzero(simple[seg])
        r, ts = rank[seg[sel]], tau[sel]
        # piece index per (sample, joint): the pieces ended by then (the last runs to the end)
        k = np.minimum((ts[:, None, None] >= ends[r]).sum(axis=2), 6)
        rr, jj = r[:, None], np.arange(k.shape[1])[None, :]

        def g(X):
            return X[rr, jj, k]

        dt = ts[:, None] - (g(ends) - g(T))
        jk, ak, vk = g(J), g(A), g(V)
        q[sel] = g(P) + dt * (vk + dt * (ak / 2.0 + dt * jk / 6.0))
        qd[sel] = vk + dt * (ak + dt * jk / 2.0)
        qdd[sel] = ak + dt * jk
    for i in np.flatnonzero(~simple[seg]):
        q[i], qd[i], qdd[i] = segments[seg[i]].at(tau[i])
    return q, qd, qdd


def _grid(total: float, rate_hz: float) -> np.ndarray:
    """Multiples of 1 / rate_hz, then the exact final time (a multiple within 1e-3 periods of it merged)."""
    n = int(math.floor(total * rate_hz + 1e-9)) + 1
    t = np.arange(n) / rate_hz
    t = t[(t == 0.0) | (t < total - _END_MERGE / rate_hz)]
    return np.append(t, total) if total > 0.0 else t
