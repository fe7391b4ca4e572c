"""A plan timed for the robot (Ruckig), with the metrics of the timed trajectory: what ``vfplan plan`` reports."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vfplan_pin.adapters.timing import TimedTrajectory, TimingLimits, time_path
from vfplan_pin.adapters.toppra_ref import toppra_available, toppra_reference
from vfplan_pin.config import TimingOptions
from vfplan_pin.engine.problem import Problem
from vfplan_pin.engine.result import PlanResult
from vfplan_pin.model.collision import CollisionChecker

__all__ = ["time_plan"]


def time_plan(problem: Problem, result: PlanResult, timing: TimingOptions) -> tuple[TimedTrajectory | None,
                                                                                     dict[str, Any]]:
    """Time a plan's path with Ruckig; ``(the timed trajectory or None, its metrics.json keys)``.

    A path that does not move has no trajectory (``duration_s`` 0).  The limits
    are checked at 1 kHz, whatever the output rate; with TOPP-RA installed its
    time-optimal duration on the same path (velocity and acceleration only, no
    jerk limit) is the lower bound reported beside.
    """
    if len(result.path) < 2 or float(np.max(np.abs(np.ptp(result.path, axis=0)))) == 0.0:
        return None, {"duration_s": 0.0}
    limits = TimingLimits.for_robot(problem.robot, timing.velocity_scale, timing.acceleration_scale)
    checker = CollisionChecker(problem.robot, problem.obstacles, problem.allowed_contacts)
    timed = time_path(result.path, limits, rate_hz=timing.rate_hz, checker=checker, method=timing.method,
                      tolerance=timing.tolerance)
    check = timed.limit_check(limits)  # 1 kHz, independent of the output rate
    out: dict[str, Any] = {
        "duration_s": float(timed.duration_s),
        "timing_method": timed.method,
        "timing_tolerance_rad": float(timed.tolerance),
        **{k: round(float(check[k]), 9) for k in ("max_velocity_ratio", "max_acceleration_ratio",
                                                  "max_jerk_ratio")},  # float noise above 1 is below 1e-9
        "limit_check_rate_hz": check["rate_hz"],
        "limit_violations": check["violations"],
        "path_deviation_rad": float(timed.path_deviation(result.path)),
        "timed_min_clearance_m": None if timed.min_clearance_m is None else float(timed.min_clearance_m),
        "timing_compute_time_s": float(timed.compute_time_s),
        "velocity_scale": timing.velocity_scale,
        "acceleration_scale": timing.acceleration_scale,
        "rate_hz": timing.rate_hz,
    }
    if toppra_available():  # the lower bound (velocity and acceleration only) on the same path
        ref = toppra_reference(result.path, limits)
        out["duration_topp_ra_s"] = ref.duration_s if math.isfinite(ref.duration_s) else None
    return timed, out
