"""Timed, jerk-limited joint trajectories from any joint path, with offline Ruckig.

The planner's output is geometric: joint angles per iteration of a pseudo-time
step.  A controller needs positions, velocities and accelerations at its own
rate, within the arm's velocity, acceleration and jerk limits.
:func:`~vfplan_pin.adapters.timing.timed_path.time_path` turns any joint path (an
``(N, nq)`` array: a :class:`~vfplan_pin.engine.result.PlanResult`'s ``path``, an
OMPL path, ...) into a :class:`~vfplan_pin.adapters.timing.trajectory.TimedTrajectory`
that starts and ends at rest on the path's first and last waypoints, within the
:class:`~vfplan_pin.adapters.timing.limits.TimingLimits`, and within ``tolerance``
[rad, joint-space Euclidean, both ways] of the planned path.

**Methods** (``METHODS``; measured against each other and against a TOPP-RA
reference, :mod:`vfplan_pin.adapters.toppra_ref`, in ``benchmarks/timing.py``):

* ``"blend"`` (the default): through the corners without stopping.  Corner
  reduction (Ramer-Douglas-Peucker,
  :func:`~vfplan_pin.adapters.timing.corners.reduce_corners`) at
  ``(1 - blend_share) * tolerance``; each chord between kept corners is one
  Ruckig degree of freedom, the arc length along it, with the chord's scaled
  limits (time-optimal and exactly on the chord); at each corner the two chords
  are joined by a jerk-limited blend in closed form
  (:mod:`vfplan_pin.adapters.blend`) that passes the corner within what its two
  chords leave of the tolerance.  Where a slow blend round a sharp corner would
  take longer than stopping on it, the trajectory stops on that corner instead.
* ``"rest-to-rest"``: corner reduction at ``tolerance``, then one phase-synchronized
  rest-to-rest Ruckig solve per pair of consecutive corners: one scalar profile
  scaled per joint, so the arm moves along the straight chord.  When Ruckig falls
  back to time synchronization (which leaves the chord; it happens when the joints'
  limits are not proportional to the move), the segment is solved instead as one
  degree of freedom along the chord with the limits ``min_i(limit_i / |dq_i|)``.
* ``"waypoints"``: rest-to-rest at every planned waypoint (no reduction).

**Collision-aware retry.**  With a ``checker`` (and ``retry``), the timed samples
are checked with Coal at the control rate (boolean queries with the
``clearance_margin``, self-collision included).  A colliding result is timed again
with half the tolerance, down to ``RETRY_MIN_TOL``, and finally rest-to-rest on
the planned waypoints themselves (tolerance 0, the method then named
``"rest-to-rest (fallback from blend)"``).  The tolerance used and those tried are
reported; a result that still collides is reported, never raised.

**Checks.**  A timed trajectory carries the exact per-joint peaks of its
piecewise-cubic profiles; ``limit_check`` re-checks every limit at 1 kHz
independently of the output samples (the evaluated derivatives, and finite
differences of the positions), and ``path_deviation`` measures the distance to
the planned path both ways.

Only the **offline** community Ruckig is used: ``Ruckig(dofs).calculate`` per
segment.  Ruckig's intermediate-waypoint feature calls a cloud service in the
community version; this package never uses it (a test checks every module).

The modules, by job: :mod:`~vfplan_pin.adapters.timing.limits` (the limits),
:mod:`~vfplan_pin.adapters.timing.segments` (the Ruckig calls, exact peaks,
sampling), :mod:`~vfplan_pin.adapters.timing.corners` (corner reduction and
joint-space distances), :mod:`~vfplan_pin.adapters.timing.trajectory` (the result
and its checks) and :mod:`~vfplan_pin.adapters.timing.timed_path` (``time_path``:
the methods' segment logic and the retry).  Every public name is importable from
``vfplan_pin.adapters.timing``.
"""

from __future__ import annotations

from vfplan_pin.adapters.timing.corners import chord_deviation, reduce_corners
from vfplan_pin.adapters.timing.limits import FALLBACK_ACCELERATION_TIME_S, FALLBACK_JERK_TIME_S, TimingLimits
from vfplan_pin.adapters.timing.timed_path import (
    DEFAULT_BLEND_SHARE,
    DEFAULT_TOLERANCE,
    METHODS,
    RETRY_MIN_TOL,
    time_path,
)
from vfplan_pin.adapters.timing.trajectory import LIMIT_CHECK_RATE_HZ, TimedTrajectory, limit_check, path_deviation

__all__ = [
    "TimingLimits",
    "TimedTrajectory",
    "time_path",
    "reduce_corners",
    "chord_deviation",
    "limit_check",
    "path_deviation",
    "FALLBACK_ACCELERATION_TIME_S",
    "FALLBACK_JERK_TIME_S",
    "DEFAULT_TOLERANCE",
    "DEFAULT_BLEND_SHARE",
    "LIMIT_CHECK_RATE_HZ",
    "RETRY_MIN_TOL",
    "METHODS",
]
