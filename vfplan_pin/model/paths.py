"""Joint-space paths: densifying, length, smoothness, and the dense exact check.

A path is an (N, nq) array of configurations [rad] joined by straight
joint-space segments.  :func:`check_path` tests every configuration at most
``resolution`` rad apart with Coal (and the joint limits).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.model.fast_validity import existing_fast_validity, fast_validity
from vfplan_pin.model.sphere_kernels import INVALID, VALID

__all__ = ["CHECK_RESOLUTION", "STRICT_RESOLUTION", "MOVEIT_SEGMENT_FRACTION", "densify", "path_length",
           "smoothness", "summed_squared_jerk", "corner_waypoints", "PathCheck", "check_path", "certify_path",
           "moveit_resolution"]

#: Dense-check spacing [rad]: consecutive checked configurations are at most this far apart (the
#: certification of every final path, :func:`certify_path`).
CHECK_RESOLUTION = 0.01
#: MoveIt's default motion-check spacing while planning: ``longest_valid_segment_fraction`` 0.005 of the
#: joint space's extent (0.067 rad for the Panda).  Paths planned at it are then certified at
#: :data:`CHECK_RESOLUTION`.
MOVEIT_SEGMENT_FRACTION = 0.005
#: A finer spacing [rad] (OMPL's Benchmark calls a 4x finer check "strict").  Simplified paths are
#: pulled against obstacles: we measured OMPL-simplified Task 1 paths that pass at 0.01 rad and
#: penetrate the plate by 0.1 mm at 0.0025 rad; certification is at 0.01 rad, as MoveIt users expect.
STRICT_RESOLUTION = 0.0025


# ----------------------------------------------------------------------
# dense checking with Coal
def densify(path, resolution: float = CHECK_RESOLUTION) -> np.ndarray:
    """Linear interpolation so consecutive rows are at most ``resolution`` [rad] apart (Euclidean)."""
    p = np.asarray(path, float)
    if len(p) < 2:
        return p.copy()
    out = [p[:1]]
    for a, b in zip(p[:-1], p[1:]):
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / resolution - 1e-9))
        t = np.arange(1, n + 1, dtype=float)[:, None] / n
        out.append(a + t * (b - a))
    return np.vstack(out)


def path_length(path) -> float:
    """Joint-space length [rad] (sum of Euclidean segment lengths)."""
    p = np.asarray(path, float)
    return float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1))) if len(p) > 1 else 0.0


def _resample(path: np.ndarray, h: float) -> np.ndarray:
    """Points evenly spaced along the joint-space arc length, at most ``h`` [rad] apart, both ends kept."""
    p = np.asarray(path, float)
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    keep = np.concatenate([[True], seg > 1e-12])
    p = p[keep]
    if len(p) < 2:
        return p
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    ts = np.linspace(0.0, s[-1], max(2, math.ceil(s[-1] / h - 1e-9) + 1))  # even spacing <= h
    return np.column_stack([np.interp(ts, s, p[:, j]) for j in range(p.shape[1])])


def smoothness(path, h: float = CHECK_RESOLUTION) -> float:
    """Sum of squared second differences [rad^2] of the path resampled evenly, <= ``h`` rad of arc length apart.

    Resampling at one fixed arc-length step makes paths with few waypoints
    (simplified OMPL paths) and dense ones (VF iterates) comparable; a straight
    line scores 0, a corner of angle theta about ``(2 h sin(theta/2))^2``.
    Lower is smoother.
    """
    r = _resample(np.asarray(path, float), h)
    if len(r) < 3:
        return 0.0
    d2 = r[2:] - 2.0 * r[1:-1] + r[:-2]
    return float(np.sum(d2 * d2))


def corner_waypoints(path, tol: float = 1e-4) -> np.ndarray:
    """The waypoints of a polyline that matter: Ramer-Douglas-Peucker with tolerance ``tol`` [rad].

    Every removed row lies within ``tol`` (Euclidean) of the straight segment that replaces it; both
    ends are kept.  A densified path comes back as its corners.
    """
    p = np.asarray(path, float)
    if len(p) < 3:
        return p.copy()
    keep = np.zeros(len(p), dtype=bool)
    keep[[0, -1]] = True
    stack = [(0, len(p) - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        d = p[b] - p[a]
        dd = float(d @ d)
        rel = p[a + 1:b] - p[a]
        if dd > 0.0:
            t_ = np.clip(rel @ d / dd, 0.0, 1.0)
            dist = np.linalg.norm(rel - t_[:, None] * d, axis=1)
        else:
            dist = np.linalg.norm(rel, axis=1)
        k = int(np.argmax(dist))
        if dist[k] > tol:
            keep[a + 1 + k] = True
            stack.extend([(a, a + 1 + k), (a + 1 + k, b)])
    return p[keep]


def summed_squared_jerk(path, h: float = CHECK_RESOLUTION) -> float:
    """Summed squared joint "jerk" of a path [rad^-3] (lower is smoother).

    Third differences of the path resampled every ``h`` rad of joint-space arc length, over h^3,
    squared, summed, times h.

    A geometric measure (no timing): a straight line scores 0, a corner of angle theta about
    ``2 (2 sin(theta/2))^2 / h^3``, so rounding a corner over a longer stretch lowers it.
    """
    p = densify(np.asarray(path, float), h)
    if len(p) < 2:
        return 0.0
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    if s[-1] < 4 * h:
        return 0.0
    grid = np.arange(0.0, s[-1], h)
    r = np.column_stack([np.interp(grid, s, p[:, j]) for j in range(p.shape[1])])
    d3 = np.diff(r, n=3, axis=0) / h**3
    return float(np.sum(d3 * d3) * h)


@dataclass
class PathCheck:
    """Dense exact check of a path.

    Attributes:
        valid: Every checked configuration has clearance > ``margin`` and is within the joint limits.
        min_clearance_m: Smallest exact Coal clearance over the checked configurations [m].
        n_checked: Configurations checked.
        bad_segments: Indices ``i`` of input segments (row i to row i+1) that fail.
        resolution: Spacing of the check [rad].
    """

    valid: bool
    min_clearance_m: float
    n_checked: int
    bad_segments: list[int] = field(default_factory=list)
    resolution: float = CHECK_RESOLUTION


def check_path(checker: CollisionChecker, path, resolution: float = CHECK_RESOLUTION,
               margin: float = 0.0) -> PathCheck:
    """Exact Coal clearance (and joint limits) along ``path`` (N, nq), interpolated every ``resolution`` rad or less."""
    p = np.asarray(path, float)
    if len(p) == 0:
        return PathCheck(False, -math.inf, 0, [], resolution)
    if len(p) == 1:
        c = float(checker.path_clearance(p)[0])
        ok = c > margin and checker.robot.within_limits(p[0])
        return PathCheck(bool(ok), c, 1, [] if ok else [0], resolution)
    rows, seg_of = [p[:1]], [0]
    for i, (a, b) in enumerate(zip(p[:-1], p[1:])):
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / resolution - 1e-9))
        t = np.arange(1, n + 1, dtype=float)[:, None] / n
        rows.append(a + t * (b - a))
        seg_of.extend([i] * n)
    dense = np.vstack(rows)
    clr = checker.path_clearance(dense)
    r = checker.robot
    inside = np.all((dense >= r.lower - 1e-9) & (dense <= r.upper + 1e-9), axis=1)
    bad = sorted({seg_of[k] for k in np.nonzero(~(clr > margin) | ~inside)[0]})
    return PathCheck(valid=not bad, min_clearance_m=float(np.min(clr)), n_checked=len(dense),
                     bad_segments=bad, resolution=resolution)




def moveit_resolution(lower: np.ndarray, upper: np.ndarray) -> float:
    """MoveIt's default planning resolution [rad]: :data:`MOVEIT_SEGMENT_FRACTION` of the joint space's extent."""
    return MOVEIT_SEGMENT_FRACTION * float(np.linalg.norm(np.asarray(upper, float) - np.asarray(lower, float)))


def certify_path(checker: CollisionChecker, path, resolution: float = CHECK_RESOLUTION,
                 stop_at_first: bool = False, margin: float = 0.0, spheres: bool | None = None) -> list[int]:
    """The segments of ``path`` (N, nq) that fail a boolean check every ``resolution`` rad or less.

    Every configuration of the path densified to at most ``resolution`` rad
    (Euclidean) is tested through the broad phase, self-collision included
    (:meth:`~vfplan_pin.model.collision.CollisionChecker.in_collision`, with ``margin`` [m]: a pass proves
    at least that clearance at every tested configuration), and against the
    joint limits.
    Returns the failing segment indices (row i to row i+1); empty: the path is
    certified.  A single configuration is segment 0.

    With the robot's fitted spheres (:class:`~vfplan_pin.model.fast_validity.FastValidity`), every densified
    configuration is first classified in one compiled call, at ``margin``: outer spheres clear by more than
    the margin (proven), an inner sphere in contact (proven), or left to the same Coal query, in order; the
    result is the same.  ``spheres``: ``True`` fits them (or reads their cache) if need be, ``False`` asks
    Coal alone, ``None`` (default) uses them where the checker has them already
    (:func:`~vfplan_pin.model.fast_validity.existing_fast_validity`).
    """
    p = np.asarray(path, float)
    r = checker.robot
    if len(p) == 0:
        return [0]
    fv = fast_validity(checker) if spheres else existing_fast_validity(checker) if spheres is None else None
    if fv is not None and not fv.supported:
        fv = None
    if len(p) == 1:
        if not r.within_limits(p[0]):
            return [0]
        return [0] if (fv.in_collision(p[0], margin) if fv is not None else checker.in_collision(p[0], margin)) else []
    rows, seg_of = [p[:1]], [0]
    for i, (a, b) in enumerate(zip(p[:-1], p[1:], strict=True)):
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / resolution - 1e-9))
        rows.append(a + (np.arange(1, n + 1, dtype=float)[:, None] / n) * (b - a))
        seg_of.extend([i] * n)
    dense = np.vstack(rows)
    ok = np.all((dense >= r.lower - 1e-9) & (dense <= r.upper + 1e-9), axis=1)
    if fv is not None and stop_at_first:
        # the states in order up to the first failure, no further: a configuration outside the limits fails
        # at once, the ones before it are classified and, where undecided, asked of Coal, in order
        out_of_limits = np.flatnonzero(~ok)
        end = int(out_of_limits[0]) if len(out_of_limits) else len(dense)
        first = fv.first_collision(dense, margin, end)
        return [seg_of[first]] if first < len(dense) else []
    if fv is not None:
        # one compiled call; with stop_at_first the scan may end at the first proven collision (what
        # follows it is never looked at)
        status = fv.classify_many(dense, margin, stop_at_invalid=stop_at_first)
        todo = np.flatnonzero(~ok | (status != VALID)).tolist()  # the proven-free states need nothing more
    else:
        status = None
        todo = range(len(dense))
    bad: list[int] = []
    for k in todo:
        s = seg_of[k]
        if bad and bad[-1] == s:
            continue  # this segment already failed
        if not ok[k]:
            hit = True
        elif fv is None or status is None:
            hit = checker.in_collision(dense[k], margin)
        elif status[k] == INVALID:
            hit = True
        else:
            hit = fv.exact_in_collision(dense[k], margin)
        if hit:
            bad.append(s)
            if stop_at_first:
                break
    return bad
