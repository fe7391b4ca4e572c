""":func:`time_path`: a joint path timed by one of the methods, with the collision-aware retry.

The methods: :data:`~vfplan_pin.adapters.timing.timed_path.METHODS`.

The segment logic of each method (see the package docstring, :mod:`vfplan_pin.adapters.timing`):
``blend`` chains straight chords and closed-form corner blends (:mod:`vfplan_pin.adapters.blend`),
``rest-to-rest`` and ``waypoints`` chain rest-to-rest Ruckig moves.
"""

from __future__ import annotations

import math
import time

import numpy as np

from vfplan_pin.adapters.blend import blend_pieces, corner_geometry, corner_speeds, scurve_time
from vfplan_pin.adapters.timing.corners import _MERGE_TOL, _dedupe, chord_deviation, reduce_corners
from vfplan_pin.adapters.timing.limits import TimingLimits
from vfplan_pin.adapters.timing.segments import _evaluate, _grid, _peaks, _Segment, _Solver
from vfplan_pin.adapters.timing.trajectory import TimedTrajectory
from vfplan_pin.errors import InputError

__all__ = ["time_path", "METHODS", "DEFAULT_TOLERANCE", "DEFAULT_BLEND_SHARE", "RETRY_MIN_TOL"]

#: Default bound on the timed path's distance from the planned one [rad] (joint-space Euclidean, both ways).
DEFAULT_TOLERANCE = 0.01
#: ``"blend"``: the share of the tolerance kept for the corner blends at least (the corner reduction uses the
#: rest; each blend then gets what its two chords leave of the tolerance).
DEFAULT_BLEND_SHARE = 0.2
#: The timing methods: through the corners (``blend``, the default), stopping at each corner
#: (``rest-to-rest``), or stopping at every planned waypoint (``waypoints``).
METHODS = ("blend", "rest-to-rest", "waypoints")
#: With a checker, a colliding result is retried with half the tolerance while it is at least this [rad], then 0
RETRY_MIN_TOL = 1e-3


def _check_path(path, limits: TimingLimits) -> np.ndarray:
    try:
        p = np.array(path, dtype=float)
    except (TypeError, ValueError):
        raise InputError("<api>", "time_path.path", "an (N, nq) array of joint positions [rad]",
                         type(path).__name__) from None
    if p.ndim == 1 and limits.nq == 1:
        p = p[:, None]
    if p.ndim != 2 or p.shape[0] < 1 or p.shape[1] != limits.nq:
        raise InputError("<api>", "time_path.path",
                         f"an (N, {limits.nq}) array (one column per joint of the limits)", p.shape)
    if not np.all(np.isfinite(p)):
        raise InputError("<api>", "time_path.path", "finite joint positions")
    return p


def _time_rest(w: np.ndarray, solver: _Solver) -> list[_Segment]:
    return [solver.rest_to_rest(w[k], w[k + 1]) for k in range(len(w) - 1)]


def _time_blend(w: np.ndarray, solver: _Solver, deviation) -> list[_Segment]:
    """Straight Ruckig segments along the chords, joined by jerk-limited corner blends (``adapters.blend``).

    ``deviation``: how far each blend may pass from its corner [rad] (a number or one per corner).
    """
    if len(w) < 3:
        return _time_rest(w, solver)
    geo = corner_geometry(w, solver.vmax, solver.amax, solver.jmax)
    v, d = corner_speeds(geo, deviation)
    n = len(w)
    # a slow blend round a sharp corner can take longer than stopping on it: stop where that is faster,
    # comparing the two chords and the blend with the corner passed at its speed and at rest
    stops = set()
    for k in range(1, n - 1):
        if v[k] <= 0.0:
            continue
        A, J = geo.blend_limits[k]
        if not math.isfinite(A):
            continue
        lim0, lim1 = tuple(geo.line_limits[k - 1]), tuple(geo.line_limits[k])
        a0 = float(geo.length[k - 1] - d[k - 1] - d[k])
        a1 = float(geo.length[k] - d[k] - d[k + 1])
        blend_t = (solver.line_time(a0, v[k - 1], v[k], lim0) + scurve_time(float(v[k]), float(A), float(J))
                   + solver.line_time(a1, v[k], v[k + 1], lim1))
        stop_t = solver.line_time(a0 + d[k], v[k - 1], 0.0, lim0) + solver.line_time(a1 + d[k], 0.0, v[k + 1], lim1)
        if stop_t < blend_t:
            stops.add(k)
    if stops:
        v, d = corner_speeds(geo, deviation, stops=stops)
    segments: list[_Segment] = []
    for k in range(n - 1):
        a = w[k] + d[k] * geo.u[k]
        free = float(geo.length[k] - d[k] - d[k + 1])
        if free > 1e-12 or (k == 0 and n == 2):
            segments.append(solver.line(a, geo.u[k], free, v[k], v[k + 1], tuple(geo.line_limits[k])))
        if k + 1 < n - 1:
            A, J = geo.blend_limits[k + 1]
            start = w[k + 1] - d[k + 1] * geo.u[k]
            if v[k + 1] > 0.0 and math.isfinite(A):
                segments.append(_Segment.from_pieces(blend_pieces(start, geo.u[k], geo.b[k + 1], float(v[k + 1]),
                                                                  float(A), float(J)), start))
    return segments


def _sample(segments: list[_Segment], w: np.ndarray, rate_hz: float):
    """Samples at multiples of 1 / rate_hz, then the exact final time; both ends exact, at rest."""
    knots = np.concatenate([[0.0], np.cumsum([s.duration for s in segments])])
    t = _grid(float(knots[-1]), rate_hz)
    q, qd, qdd = _evaluate(segments, knots, t, w[0])
    # both ends exact: the path's first and last waypoints, at rest
    q[0], q[-1] = w[0], w[-1]
    qd[0] = qd[-1] = qdd[0] = qdd[-1] = 0.0
    return t, q, qd, qdd, knots


def _clearance(checker, q: np.ndarray, margin: float, stop_early: bool) -> float:
    """Smallest exact clearance over the samples (stops at the first one <= margin if ``stop_early``)."""
    m = math.inf
    for x in q:
        m = min(m, checker.clearance(x).distance)
        if stop_early and m <= margin:
            break
    return m


def _collides(checker, q: np.ndarray, margin: float) -> bool:
    """Does any sample come within ``margin`` [m] (touch, for 0)?

    Coal's boolean queries through the broad phase when the checker has them
    (:meth:`~vfplan_pin.model.collision.CollisionChecker.in_collision`), distances otherwise.
    """
    test = getattr(checker, "in_collision", None)
    if test is None:
        return _clearance(checker, q, margin, stop_early=True) <= margin
    return any(test(x, margin) for x in q)


def _attempts(method: str, tolerance: float, retry: bool) -> list[tuple[str, float]]:
    """(segment kind, tolerance) to try in order: halved after a collision, then the planned polyline itself."""
    if method == "waypoints":
        return [("waypoints", 0.0)]
    if not retry:
        return [(method, tolerance)]
    out, tol = [], tolerance
    while tol >= RETRY_MIN_TOL:
        out.append((method, tol))
        tol /= 2.0
    out.append(("rest-to-rest", 0.0))
    return out


def time_path(path, limits: TimingLimits, *, rate_hz: float = 250.0, checker=None, method: str = "blend",
              tolerance: float = DEFAULT_TOLERANCE, clearance_margin: float = 0.0, retry: bool = True,
              blend_share: float = DEFAULT_BLEND_SHARE, measure_clearance: bool = True) -> TimedTrajectory:
    """Time a joint path into a jerk-limited trajectory (offline Ruckig, corner blends in closed form).

    Args:
        path: Joint positions, shape (N, nq) [rad]; ours (``PlanResult.path``)
            or any other planner's (e.g. an OMPL path as an array).  Starts and
            ends at rest, on the path's first and last waypoints exactly.
            Consecutive waypoints within 1e-12 rad (every joint) count as one.
        limits: Per-joint velocity, acceleration and jerk limits
            (:meth:`~vfplan_pin.adapters.timing.limits.TimingLimits.for_robot`).
        rate_hz: Sample rate of the result [Hz]; the exact final time is
            always the last sample.
        checker: A :class:`~vfplan_pin.model.collision.CollisionChecker`: the samples are
            checked with Coal (``min_clearance_m``); with ``retry`` a colliding
            result is timed again with half the tolerance (down to
            :data:`RETRY_MIN_TOL`), and finally rest-to-rest on the planned
            waypoints themselves.
        method: ``"blend"`` (the default: through the corners without stopping),
            ``"rest-to-rest"`` (stop at each corner) or ``"waypoints"`` (stop at
            every waypoint, no reduction).  See :data:`METHODS`.
        tolerance: Bound [rad, joint-space Euclidean] on the distance between
            the timed path and the planned one, both ways: corner reduction at
            ``(1 - blend_share) * tolerance``, blends within
            ``blend_share * tolerance`` of their corner (``"blend"``); corner
            reduction at ``tolerance`` (``"rest-to-rest"``).
        clearance_margin: With a checker: a trajectory is accepted when its
            smallest clearance over the samples exceeds this [m].
        retry: With a checker, retry a colliding result (see ``checker``).
        measure_clearance: With a checker, also measure the result's smallest
            exact clearance over the samples (``min_clearance_m``; Coal
            distances, the costly part of the check); otherwise only the
            boolean queries decide (``collides``).
        blend_share: ``"blend"``: the share of ``tolerance`` given to the
            blends, in (0, 1).

    Returns:
        A :class:`~vfplan_pin.adapters.timing.trajectory.TimedTrajectory`; a colliding result is reported
        (``collision_free`` False, ``message``), never raised.

    Raises:
        InputError: a path of the wrong shape or with non-finite values, an
            unknown method, a bad rate or tolerance.
    """
    t_start = time.perf_counter()
    p = _check_path(path, limits)
    if method not in METHODS:
        raise InputError("<api>", "time_path.method", f"one of {', '.join(METHODS)}", method)
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise InputError("<api>", "time_path.rate_hz", "a finite rate > 0 [Hz]", rate_hz)
    if not (math.isfinite(tolerance) and tolerance >= 0):
        raise InputError("<api>", "time_path.tolerance", "a finite tolerance >= 0 [rad]", tolerance)
    if not (math.isfinite(clearance_margin) and clearance_margin >= 0):
        raise InputError("<api>", "time_path.clearance_margin", "a finite margin >= 0 [m]", clearance_margin)
    if not (math.isfinite(blend_share) and 0 < blend_share < 1):
        raise InputError("<api>", "time_path.blend_share", "a number in (0, 1)", blend_share)
    p = _dedupe(p)
    solver = _Solver(limits)
    attempts = _attempts(method, tolerance, retry and checker is not None)
    tried: list[float] = []
    check = 0.0
    prev = None
    for attempt, (kind, tol) in enumerate(attempts):
        last = attempt == len(attempts) - 1
        solver.fallbacks, solver.ruckig_time, solver.shrunk = 0, 0.0, 0
        t0 = time.perf_counter()
        reduce_tol = tol * (1.0 - blend_share) if kind == "blend" else tol
        idx = np.arange(len(p)) if kind == "waypoints" else reduce_corners(p, reduce_tol)
        # a path that comes back to a corner could make two kept corners equal: one of them goes
        idx = idx[np.concatenate([[True], np.max(np.abs(np.diff(p[idx], axis=0)), axis=1) > _MERGE_TOL])]
        if idx[-1] != len(p) - 1:
            idx[-1] = len(p) - 1
        key = (kind, idx.tobytes())
        if prev is not None and not last and key == prev and kind != "blend":
            tried.append(tol)  # same corners as the colliding attempt before: same result
            continue
        prev = key
        w = p[idx]
        if kind == "blend":
            # each blend gets what its two chords leave of the tolerance: a sample on a chord is within the
            # chord's own deviation of the planned path, a blend sample within its corner distance of a chord
            # point near the corner (see the module docstring)
            cd = chord_deviation(p, idx)
            side = np.maximum(np.concatenate([[0.0], cd]), np.concatenate([cd, [0.0]]))
            segments = _time_blend(w, solver, np.maximum(tol - side, 0.0) * (1.0 - 1e-6))
        else:
            segments = _time_rest(w, solver)
        solve_time = time.perf_counter() - t0
        t, q, qd, qdd, knots = _sample(segments, w, rate_hz)
        tried.append(tol)
        if checker is None:
            clearance = None
            break
        t1 = time.perf_counter()
        collides = _collides(checker, q, clearance_margin)
        check += time.perf_counter() - t1
        if not collides or last:
            break
    clearance = None
    if checker is not None and measure_clearance:
        t1 = time.perf_counter()
        clearance = _clearance(checker, q, clearance_margin, stop_early=False)
        check += time.perf_counter() - t1
    peaks = _peaks(segments, p.shape[1])
    name = kind if kind == method or method == "waypoints" else f"{kind} (fallback from {method})"
    msg = f"{name}: {len(w)} waypoints (tolerance {tol:g} rad), {t[-1]:.3f} s"
    if clearance is not None:
        msg += (f", collision-free at the samples (min clearance {clearance * 1000:.1f} mm)" if clearance > 0
                else f", COLLIDES at the samples (clearance {clearance * 1000:.1f} mm)")
    elif checker is not None:
        msg += ", COLLIDES at the samples" if collides else ", collision-free at the samples"
    if solver.shrunk:
        msg += f"; {solver.shrunk} Ruckig solve(s) retried with limits shrunk by <= 0.1 %"
    if solver.fallbacks:
        msg += f"; {solver.fallbacks} segment(s) solved along the chord (no phase synchronization)"
    compute_time = time.perf_counter() - t_start - check
    return TimedTrajectory(
        t=t, q=q, qd=qd, qdd=qdd, duration_s=float(t[-1]), compute_time_s=compute_time,
        waypoints_used=len(w), tolerance=float(tol), method=name, waypoints=w.copy(), solve_time_s=solve_time,
        ruckig_time_s=solver.ruckig_time,
        waypoint_times_s=_waypoint_times(segments, knots, kind, len(w)), peak_velocity=peaks[0],
        peak_acceleration=peaks[1], peak_jerk=peaks[2],
        phase_fallbacks=solver.fallbacks, tolerances_tried=tuple(tried), check_time_s=check,
        min_clearance_m=None if clearance is None else float(clearance), message=msg, _segments=segments,
        collides=None if checker is None else bool(collides if clearance is None else clearance <= 0.0),
        _knots=knots,
    )


def _waypoint_times(segments: list[_Segment], knots: np.ndarray, kind: str, n: int) -> np.ndarray:
    """When each waypoint is reached.

    Rest-to-rest: the segment joins; a blend: the middle of its blend (a corner passed at rest, where two
    chords meet).
    """
    if kind != "blend" or n < 3:
        return knots.copy()
    out = [0.0]
    for k, s in enumerate(segments):
        if s.traj is None:  # a blend
            out.append(0.5 * (knots[k] + knots[k + 1]))
        elif k > 0 and segments[k - 1].traj is not None:  # two chords meeting: a stop on the corner
            out.append(float(knots[k]))
    out.append(float(knots[-1]))
    return np.array(out) if len(out) == n else knots.copy()
