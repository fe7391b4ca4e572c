"""The space-time judge of a run: the robot at t against the obstacles at t, sound between its samples.

A run is checked at the times of a grid (``vfplan run``: 1 kHz) with Coal's exact
signed distances (self-collision included).  A sampled check alone can miss a
contact between two samples (an obstacle faster than the grid), so the judge
also bounds how fast any distance can change:

* a point of the arm moves at most ``s_arm = sum_j r_j |qd_j|`` [m/s]
  (:func:`~vfplan_pin.model.collision.joint_reach`: ``r_j`` is how far any
  point of the geometry is from joint j), with ``|qd_j|`` bounded over the
  interval by the arm's :class:`Track` (from its samples and its acceleration
  limit);
* a point of an obstacle moves at most ``|v| + |w| R`` [m/s] (its motion's
  peak speeds, :meth:`~vfplan_pin.model.motion.Motion.peak_speeds`, and its
  radius ``R`` about its centre:
  :meth:`~vfplan_pin.model.scene_motion.MovingScene.point_speed_bounds`);

so the least signed distance ``d(t)`` over every pair changes at most at the
rate ``s = s_arm + max(s_arm, s_obstacle)`` (a self pair: two points of the arm),
and on an interval ``[a, b]`` it is at least ``(d(a) + d(b) - s (b - a)) / 2``.
Wherever that bound is not above 0, the interval is bisected: the arm's state at
the midpoint comes from its track (``vfplan run``: Ruckig's own trajectory of
that cycle), the obstacles are placed where they are at that exact time, and the
midpoint is checked exactly, until either every piece is proven clear or a
contact is found (its time and pair).  Then the pieces whose bound is more than
:data:`CLEARANCE_TOLERANCE_M` below the least exact distance are bisected too,
so that the reported least clearance is a proven lower bound over the
continuum, within that tolerance of the least distance actually measured.

Refinement happens only where a distance is small for the speeds at hand: an
ordinary scene costs a few extra checks per near approach.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

__all__ = ["SpaceTime", "Track", "PiecewiseLinearTrack", "space_time", "judge", "space_time_check",
           "CLEARANCE_TOLERANCE_M", "MIN_INTERVAL_S", "MAX_TIGHTENING"]

#: How far [m] the reported least clearance (a proven lower bound) may be below the least exact distance.
CLEARANCE_TOLERANCE_M = 5e-4
#: Shortest interval bisected [s]: a piece this short that is still not proven clear counts as a contact
#: (its distance is then below ``s * MIN_INTERVAL_S / 2``, a fraction of a micrometre at arm speeds).
MIN_INTERVAL_S = 1e-7
#: Most extra exact checks spent tightening the lower bound (never on finding contacts); the bound stays
#: sound when they run out, only less tight.
MAX_TIGHTENING = 20_000

Pair = tuple[str, str]


@dataclass
class SpaceTime:
    """The space-time check of a run: the robot at t against the obstacles at t.

    Attributes:
        samples: How many grid times were checked.
        min_clearance_m: Without a contact: a proven lower bound [m] of the least signed
            distance over every checked pair and every time of the run, continuous time (when
            :attr:`sound`; else the least sampled distance).  With a contact: the least distance
            evaluated (<= 0).
        min_time_s: When the least exact distance was measured [s]; ``min_pair``: between what.
        collision_time_s: The first time found where something touches (signed distance <= 0), or ``None``.
        collision_pair: What touches then.
        clearance_m: The exact signed distance at each grid time [m].
        min_sampled_m: The least exact signed distance measured (grid and refined times) [m].
        refined: How many exact checks were made between the grid times.
        sound: The judge bounded the motion between the samples (:func:`judge`): "no contact"
            holds in continuous time.  ``False``: the samples only (:func:`space_time`).
    """

    samples: int
    min_clearance_m: float
    min_time_s: float
    min_pair: Pair
    collision_time_s: float | None = None
    collision_pair: Pair | None = None
    clearance_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    min_sampled_m: float = math.inf
    refined: int = 0
    sound: bool = False


def space_time(times: np.ndarray, samples: Iterable[tuple[float, Pair]]) -> SpaceTime:
    """The :class:`SpaceTime` of clearance samples alone: ``(signed distance [m], (a, b))`` at each ``times[i]`` [s].

    Sampled only (``sound`` is ``False``): nothing is said of the times between the samples.
    """
    best, best_t, best_pair = math.inf, 0.0, ("", "")
    hit_t: float | None = None
    hit_pair: Pair | None = None
    clr = np.empty(len(times))
    for i, (t, (d, pair)) in enumerate(zip(times, samples, strict=True)):
        clr[i] = d
        if d < best:
            best, best_t, best_pair = d, float(t), pair
        if d <= 0.0 and hit_t is None:
            hit_t, hit_pair = float(t), pair
    return SpaceTime(samples=len(times), min_clearance_m=best, min_time_s=best_t, min_pair=best_pair,
                     collision_time_s=hit_t, collision_pair=hit_pair, clearance_m=clr, min_sampled_m=best)


class Track(Protocol):
    """A robot's motion that the judge can evaluate at any time of the run."""

    def state(self, t: float, i: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(q [rad], qd [rad/s])`` at time ``t`` [s]; ``i``: ``t`` is grid time ``i`` (a stored sample)."""
        ...

    def velocity_bound(self, a: float, b: float, qd_a: np.ndarray, qd_b: np.ndarray) -> np.ndarray:
        """Per joint, a bound [rad/s] on ``|qd|`` over ``[a, b]`` (inside one grid interval), from its ends."""
        ...


class PiecewiseLinearTrack:
    """The motion through the samples ``qs`` at ``times``, straight in joint space between them.

    What a sampled trajectory says when nothing else is known of it (e.g. another method's
    commands at the check rate): its velocity on a segment is ``(q[i+1] - q[i]) / (t[i+1] - t[i])``.
    """

    def __init__(self, times: np.ndarray, qs: np.ndarray):
        self.times = np.asarray(times, float)
        self.qs = np.asarray(qs, float)
        n = len(self.times)
        dt = np.diff(self.times) if n > 1 else np.ones(0)
        self.vel = np.diff(self.qs, axis=0) / dt[:, None] if n > 1 else np.zeros((0, self.qs.shape[1]))

    def _segment(self, t: float) -> int:
        i = int(np.searchsorted(self.times, t, side="right")) - 1
        return min(max(i, 0), max(len(self.times) - 2, 0))

    def state(self, t: float, i: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """See :meth:`Track.state`."""
        k = self._segment(t) if i is None else min(i, max(len(self.times) - 2, 0))
        if i is not None:
            return self.qs[i], (self.vel[k] if len(self.vel) else np.zeros(self.qs.shape[1]))
        s = (t - self.times[k]) / (self.times[k + 1] - self.times[k])
        return self.qs[k] + s * (self.qs[k + 1] - self.qs[k]), self.vel[k]

    def velocity_bound(self, a: float, b: float, qd_a: np.ndarray, qd_b: np.ndarray) -> np.ndarray:
        """See :meth:`Track.velocity_bound`."""
        return np.abs(self.vel[self._segment(0.5 * (a + b))])


def judge(times: Sequence[float] | np.ndarray,
          evaluate: Callable[[float, int | None, bool], tuple[float, Pair, np.ndarray | None, object]],
          rates: Callable[[float, object, float, object], np.ndarray],
          tolerance: float = CLEARANCE_TOLERANCE_M, max_tightening: int = MAX_TIGHTENING) -> SpaceTime:
    """The sound space-time check (see the module docstring).

    Each pair's distance ``d_p`` changes at most at its own rate ``L_p`` (the speeds of the two bodies
    it is between), so on ``[a, b]`` every pair, hence the least distance, is at least
    ``min_p (d_p(a) + d_p(b) - L_p (b - a)) / 2``, and at least ``(d(a) + d(b) - max_p L_p (b - a)) / 2``
    with the least distances alone.  The grid is checked first with the least distances (as cheap as
    a sampled check); only the intervals that bound does not settle are looked at pair by pair, then
    bisected.

    Args:
        times: The grid [s], increasing.
        evaluate: ``(t, i, pairs)`` -> ``(least signed distance [m], its pair, D, aux)`` of the exact
            check at time ``t`` (``i``: grid index of ``t``, or ``None`` between the grid times); with
            ``pairs``, ``D`` bounds each pair's distance from below (exact where it matters: no entry
            below the least is inexact), else ``None``; ``aux`` is handed to ``rates``.
        rates: ``(a, aux_a, b, aux_b)`` -> per pair, a bound [m/s] on how fast its distance can change
            on ``[a, b]`` (inside one grid interval).
        tolerance: How far the reported lower bound may be below the least measured distance [m].
        max_tightening: Most exact checks spent on tightening the bound.
    """
    ts = np.asarray(times, float)
    m = len(ts)
    if m == 0:
        return SpaceTime(samples=0, min_clearance_m=math.inf, min_time_s=0.0, min_pair=("", ""), sound=True)
    best: list = [math.inf, 0.0, ("", "")]
    refined = 0

    def check(t: float, i: int | None, pairs: bool):
        nonlocal refined
        if i is None:
            refined += 1
        e = evaluate(t, i, pairs)
        if e[0] < best[0]:
            best[:] = [e[0], t, e[1]]
        return e

    def bound(a, ea, b, eb) -> float:
        """The proven bound on ``[a, b]``, pair by pair (``ea``, ``eb`` evaluated with the pairs)."""
        Da, Db = ea[2], eb[2]
        if Da is None or not len(Da):
            return min(ea[0], eb[0])
        L = rates(a, ea[3], b, eb[3])
        return float(np.min(np.minimum(np.minimum(Da, Db), 0.5 * (Da + Db - L * (b - a)))))

    # the grid, with the least distances only
    grid = [check(float(ts[i]), i, False) for i in range(m)]
    clr = np.array([e[0] for e in grid], float)
    lbs = np.empty(max(m - 1, 0))
    for i in range(m - 1):
        a, b = float(ts[i]), float(ts[i + 1])
        rate = rates(a, grid[i][3], b, grid[i + 1][3])
        top = float(np.max(rate)) if np.size(rate) else 0.0
        lbs[i] = min(clr[i], clr[i + 1], 0.5 * (clr[i] + clr[i + 1] - top * (b - a)))
    full: dict[int, tuple] = {}

    def at(i: int):
        """Grid time ``i`` again, with its pairs."""
        if i not in full:
            full[i] = evaluate(float(ts[i]), i, True)
        return full[i]

    def prove(a, b, ea, eb):
        """Bisect ``[a, b]`` until proven clear or a contact is found.

        Returns ``(contact time, pair)``, or ``(None, the least proven bound)``.
        """
        low = math.inf
        stack = [(a, b, ea, eb)]
        while stack:
            u, v, eu, ev = stack.pop()
            lb = bound(u, eu, v, ev)
            if lb > 0.0:
                low = min(low, lb)
                continue
            if v - u <= MIN_INTERVAL_S:  # not provable at any finer scale: touching, to within a micrometre
                return (u, eu[1]) if eu[0] <= ev[0] else (v, ev[1])
            t_m = 0.5 * (u + v)
            em = check(t_m, None, True)
            if em[0] <= 0.0:
                return t_m, em[1]
            stack.append((t_m, v, em, ev))  # the left half first: the earliest contact
            stack.append((u, t_m, eu, em))
        return None, low

    # 1. in time order, up to the first sampled contact: every interval the grid does not settle,
    # proven clear pair by pair or bisected down to a contact
    sampled = np.flatnonzero(clr <= 0.0)
    first = int(sampled[0]) if len(sampled) else m - 1
    hit: tuple[float, Pair] | None = (float(ts[first]), grid[first][1]) if len(sampled) else None
    for i in np.flatnonzero(lbs[:first] <= 0.0).tolist():
        t_hit, what = prove(float(ts[i]), float(ts[i + 1]), at(i), at(i + 1))
        if t_hit is not None:
            hit = (t_hit, what)
            break
        lbs[i] = what
    if hit is not None:
        return SpaceTime(samples=m, min_clearance_m=min(best[0], 0.0), min_time_s=best[1], min_pair=best[2],
                         collision_time_s=hit[0], collision_pair=hit[1], clearance_m=clr, min_sampled_m=best[0],
                         refined=refined, sound=True)
    # 2. no contact: tighten the bound where it is more than the tolerance below the least distance
    low = _tighten(ts, lbs, best, at, check, bound, tolerance, max_tightening)
    return SpaceTime(samples=m, min_clearance_m=low, min_time_s=best[1], min_pair=best[2], clearance_m=clr,
                     min_sampled_m=best[0], refined=refined, sound=True)


def _tighten(ts: np.ndarray, lbs: np.ndarray, best: list, at: Callable, check: Callable, bound: Callable,
             tolerance: float, max_tightening: int) -> float:
    """Step 2 of :func:`judge`: raise the proven bound where it is more than ``tolerance`` below the least distance.

    The grid intervals whose bound (``lbs``, from the least distances) is too low are bounded again
    pair by pair; those still too low are bisected, lowest bound first, until the lowest is within
    the tolerance, an interval is :data:`MIN_INTERVAL_S` short or ``max_tightening`` exact checks are
    spent.

    Args:
        ts: The grid [s].
        lbs: Each grid interval's bound [m] (updated in place).
        best: ``[least distance [m], its time [s], its pair]`` so far, lowered by ``check`` as it goes.
        at, check, bound: :func:`judge`'s grid time with its pairs, exact check, and pair-by-pair bound.
        tolerance: How far the reported bound may be below the least measured distance [m].
        max_tightening: Most exact checks spent.

    Returns:
        The proven lower bound of the clearance over the whole run [m].
    """
    heap: list = []
    spent = 0
    for i in np.flatnonzero(lbs < best[0] - tolerance).tolist():
        if spent >= max_tightening:
            break
        ea, eb = at(i), at(i + 1)
        spent += 1
        lbs[i] = bound(float(ts[i]), ea, float(ts[i + 1]), eb)
        if lbs[i] < best[0] - tolerance:
            heap.append((lbs[i], i, float(ts[i]), float(ts[i + 1]), ea, eb))
            lbs[i] = math.inf  # its pieces are in the heap now
    heapq.heapify(heap)
    counter = len(ts)
    while heap and heap[0][0] < best[0] - tolerance and spent < max_tightening:
        lb, _, a, b, ea, eb = heap[0]
        if b - a <= MIN_INTERVAL_S:
            break
        heapq.heappop(heap)
        t_m = 0.5 * (a + b)
        em = check(t_m, None, True)
        spent += 1
        for u, v, eu, ev in ((a, t_m, ea, em), (t_m, b, em, eb)):
            heapq.heappush(heap, (bound(u, eu, v, ev), counter, u, v, eu, ev))
            counter += 1
    return min([best[0], float(lbs.min()) if len(lbs) else math.inf] + ([heap[0][0]] if heap else []))


def space_time_check(checker, scene, times: np.ndarray, qs: np.ndarray, track: Track | None = None,
                     tolerance: float = CLEARANCE_TOLERANCE_M) -> SpaceTime:
    """Coal's exact clearance of the robot against the scene at every time of the run, sound between samples.

    A pair of a robot geometry g and an obstacle o changes its distance at most at
    ``R[g] . |qd| + s_o`` (:func:`~vfplan_pin.model.collision.geometry_reach`, the obstacle's
    :meth:`~vfplan_pin.model.scene_motion.MovingScene.point_speed_bounds`); a self pair at
    ``(R[g] + R[h]) . |qd|``; ``|qd|`` bounded by the track over each interval.

    Args:
        checker: The robot's :class:`~vfplan_pin.model.collision.CollisionChecker` over the scene's
            obstacles (self-collision included).
        scene: A :class:`~vfplan_pin.model.scene_motion.MovingScene` that moves ``checker``'s obstacles
            (``scene.attach(checker)``) and looks no time ahead.
        times: The grid [s]; ``qs``: the configurations at those times [rad].
        track: The robot's motion between the samples (default: straight between them,
            :class:`PiecewiseLinearTrack`).
        tolerance: See :func:`judge`.
    """
    from vfplan_pin.model.collision import geometry_reach

    qs = np.asarray(qs, float)
    tr: Track = track if track is not None else PiecewiseLinearTrack(times, qs)
    reach = geometry_reach(checker.robot)
    first, second = checker.pair_geometries()
    R = reach[first] + np.where(second[:, None] >= 0, reach[np.maximum(second, 0)], 0.0) if len(first) \
        else np.zeros((0, checker.robot.model.nv))
    s_obs = scene.point_speed_bounds()
    obstacle_rate = np.where(checker.pair_obstacle >= 0, s_obs[np.maximum(checker.pair_obstacle, 0)], 0.0) \
        if len(first) and len(s_obs) else np.zeros(len(first))

    def evaluate(t: float, i: int | None, pairs: bool):
        q, qd = tr.state(t, i)
        scene.update(t)
        if pairs:
            c, D = checker.pair_bounds(q)
            return c.distance, (c.link, c.obstacle), D, qd
        c = checker.clearance(q)
        return c.distance, (c.link, c.obstacle), None, qd

    def rates(a: float, xa, b: float, xb) -> np.ndarray:
        return R @ tr.velocity_bound(a, b, xa, xb) + obstacle_rate

    return judge(times, evaluate, rates, tolerance)
