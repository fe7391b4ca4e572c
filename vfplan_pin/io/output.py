"""Result files: ``metrics.json`` and ``trajectory.csv`` (the folders they go in: :mod:`vfplan_pin.io.result_dir`)."""

from __future__ import annotations

import io
import json
import math

import numpy as np

from vfplan_pin.engine.checks import ellipsoid_check
from vfplan_pin.engine.result import PlanResult
from vfplan_pin.errors import OutputError
from vfplan_pin.io.result_dir import (
    MARKER,
    atomic_write_text,
    check_out_file,
    check_out_path,
    check_result_dir,
    is_replaceable_result_dir,
    out_path_arg,
    result_files,
    set_command,
    write_result_dir,
    write_temp_beside,
)
from vfplan_pin.model.robot import Robot

__all__ = ["OutputError", "metrics_dict", "trajectory_csv", "metrics_json",
           # the result folders (vfplan_pin.io.result_dir), here too for the callers of old
           "write_result_dir", "check_result_dir", "atomic_write_text", "check_out_path", "check_out_file",
           "write_temp_beside", "out_path_arg", "is_replaceable_result_dir", "result_files", "set_command", "MARKER"]


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def metrics_dict(scenario_name: str, robot: Robot, result: PlanResult,
                 paper_reference: dict | None = None, extra: dict | None = None) -> dict:
    """The ``metrics.json`` content of one run (JSON-safe: no NaN or inf).

    Everything comes from the result (the method's own measurements are its
    :attr:`~vfplan_pin.engine.result.PlanResult.info`); ``extra`` adds what was
    measured about it afterwards (its timing).
    """
    m = {
        "scenario": scenario_name,
        "robot": robot.name,
        "method": result.method,
        "status": str(result.status),
        "success": result.success,
        "message": result.message,
        "iterations": int(result.iterations),
        "targets_reached": int(result.targets_reached),
        "targets": int(result.n_targets),
        "target_iterations": [int(s) for s in result.target_steps],
        "compute_time_s": float(result.compute_time_s),
        "time_per_iteration_us": result.time_per_iteration_us,
        "clearance_check_time_s": float(result.check_time_s),
        "travel_distance_m": float(result.travel_distance_m),
        "final_error_m": float(result.final_error_m),
        "min_clearance_m": _finite(result.min_clearance_m),
        "collision_free": bool(result.collision_free),
        "min_self_clearance_m": _finite(result.min_self_clearance_m),
        "self_collision_pairs": [list(p) for p in result.self_pairs],
        "ellipsoid_check": ellipsoid_check(result),
        "collision_iteration": result.collision_step,
        "max_er": float(np.max(result.er)) if len(result.er) else 0.0,
        "field_active_iterations": int(np.sum(np.any(result.ellipsoid_force_n > 0, axis=1)))
        if result.ellipsoid_force_n.size else 0,
    }
    if result.info is not None:
        m.update({k: (_finite(v) if isinstance(v, float) else v) for k, v in result.info.metrics().items()})
    if extra:
        m.update({k: (_finite(v) if isinstance(v, float) else v) for k, v in extra.items()})
    if paper_reference:
        m["paper_reference"] = dict(paper_reference)
    return m


def trajectory_csv(robot: Robot, result: PlanResult) -> str:
    """``step``, one column per joint [rad], ``ee_x, ee_y, ee_z`` [m]; one row per step."""
    buf = io.StringIO()
    buf.write(",".join(["step", *robot.joint_names, "ee_x", "ee_y", "ee_z"]) + "\n")
    for k, (q, ee) in enumerate(zip(result.path, result.ee_path)):
        buf.write(",".join([str(k), *(f"{x:.10g}" for x in q), *(f"{x:.10g}" for x in ee)]) + "\n")
    return buf.getvalue()


def metrics_json(metrics: dict) -> str:
    """``metrics.json``'s text (no NaN or inf: those are ``null``)."""
    return json.dumps(metrics, indent=2, allow_nan=False) + "\n"
