"""TOPP-RA as the reference duration: the velocity- and acceleration-optimal timing, no jerk.

``toppra`` (Pham and Pham's reachability-analysis TOPP) is an optional
dependency (``pip install vfplan-pin[toppra]``).  :func:`toppra_reference` times
the same path the planner returned: a cubic spline
(``toppra.SplineInterpolator``, chord-length parameter) through the path's
waypoints, densified first so that no two are more than ``spacing`` [rad]
apart (a spline through a few far-apart OMPL waypoints would swing wide of the
path; through dense ones it follows the polyline, rounding each corner within
about a tenth of ``spacing``).  Joint velocity and acceleration constraints
only: TOPP-RA's second-order method cannot bound jerk, and it enforces its
constraints at its grid points only, so its acceleration can exceed the limit
between them.  It is therefore a lower bound for a jerk-limited trajectory on
that path, not a trajectory to execute.
"""

from __future__ import annotations

import logging
import math
import time
import warnings
from dataclasses import dataclass

import numpy as np

from vfplan_pin.model.paths import densify

__all__ = ["ToppraReference", "toppra_available", "toppra_reference", "TOPPRA_MISSING", "DEFAULT_SPACING"]

#: The message when toppra is not installed.
TOPPRA_MISSING = "toppra is not installed (pip install vfplan-pin[toppra]): no TOPP-RA reference"
#: Largest waypoint spacing of the spline [rad].
DEFAULT_SPACING = 0.02


def _modules():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import toppra as ta
        import toppra.algorithm as algo
        import toppra.constraint as constraint
    logging.getLogger("toppra").setLevel(logging.ERROR)
    return ta, algo, constraint


def toppra_available() -> bool:
    """True when ``toppra`` imports."""
    try:
        _modules()
    except ImportError:
        return False
    return True


@dataclass(frozen=True)
class ToppraReference:
    """TOPP-RA's timing of a path.

    Attributes:
        duration_s: Its duration [s] (NaN when TOPP-RA found no parameterization).
        compute_time_s: Wall time of the spline, the solve and the trajectory [s].
        trajectory: toppra's trajectory object (``traj(t)``, ``traj(t, 1)``, ``traj(t, 2)``), or None.
    """

    duration_s: float
    compute_time_s: float
    trajectory: object | None = None

    def sample(self, rate_hz: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(t, q, qd, qdd) at multiples of 1 / rate_hz and the end."""
        if self.trajectory is None:
            raise ValueError("no TOPP-RA trajectory to sample")
        T = self.duration_s
        t = np.unique(np.clip(np.append(np.arange(int(math.floor(T * rate_hz)) + 1) / rate_hz, T), 0.0, T))
        tr = self.trajectory
        return t, tr(t), tr(t, 1), tr(t, 2)  # type: ignore[operator]


def toppra_reference(path, limits, spacing: float = DEFAULT_SPACING) -> ToppraReference:
    """TOPP-RA on a spline through ``path`` densified at ``spacing`` [rad].

    Under ``limits``' velocity and acceleration (a :class:`~vfplan_pin.adapters.timing.limits.TimingLimits`).

    Raises:
        ImportError: toppra is not installed (:data:`TOPPRA_MISSING`).
    """
    ta, algo, constraint = _modules()
    t0 = time.perf_counter()
    wp = densify(np.asarray(path, dtype=float), spacing)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(wp, axis=0), axis=1) > 1e-12])
    wp = wp[keep]
    if len(wp) < 2:
        return ToppraReference(0.0, time.perf_counter() - t0, None)
    d = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(wp, axis=0), axis=1))])
    spline = ta.SplineInterpolator(d / d[-1], wp)
    cons = [constraint.JointVelocityConstraint(np.asarray(limits.velocity)),
            constraint.JointAccelerationConstraint(np.asarray(limits.acceleration))]
    traj = algo.TOPPRA(cons, spline, parametrizer="ParametrizeConstAccel").compute_trajectory(0.0, 0.0)
    compute = time.perf_counter() - t0
    if traj is None:
        return ToppraReference(math.nan, compute, None)
    return ToppraReference(float(traj.duration), compute, traj)
