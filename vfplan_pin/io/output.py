"""Result files: ``metrics.json`` and ``trajectory.csv``, written atomically.

The whole result folder is first written next to its destination under a
temporary name, then renamed into place, so an interrupted run leaves either
the complete previous folder, the complete new one, or none.
"""

from __future__ import annotations

import io
import json
import math
import os
import shutil
import tempfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from vfplan_pin.engine.checks import ellipsoid_check
from vfplan_pin.engine.result import PlanResult
from vfplan_pin.errors import OutputError
from vfplan_pin.model.robot import Robot

__all__ = ["OutputError", "metrics_dict", "trajectory_csv", "write_result_dir", "check_result_dir",
           "atomic_write_text"]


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


def atomic_write_text(path: Path, text: str) -> None:
    """Write a file through a temporary file in the same folder and rename it into place."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_result_dir(out_dir: Path, files: Mapping[str, str | bytes]) -> None:
    """Write a whole result folder atomically (temp folder, then rename)."""
    out_dir = Path(out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    check_result_dir(out_dir)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.tmp-", dir=out_dir.parent))
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o777 & ~umask)
    old = None
    try:
        for name, content in files.items():
            if isinstance(content, bytes):
                with open(tmp / name, "wb") as fb:
                    fb.write(content)
            else:
                with open(tmp / name, "w", encoding="utf-8") as ft:
                    ft.write(content)
        if out_dir.exists():
            old = out_dir.with_name(f".{out_dir.name}.old-{os.getpid()}")
            os.replace(out_dir, old)
        os.replace(tmp, out_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        if old is not None and old.exists() and not out_dir.exists():
            os.replace(old, out_dir)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def check_result_dir(out_dir: Path) -> None:
    """Refuse, before anything is planned or written, a result folder :func:`write_result_dir` would refuse.

    Raises:
        OutputError: ``out_dir`` exists and is neither empty nor a previous vfplan result folder.
    """
    out_dir = Path(out_dir)
    if out_dir.exists() and not is_replaceable_result_dir(out_dir):
        raise OutputError("<command line>", "--out", "a new folder, an empty one, or a previous vfplan result "
                          "folder (one with metrics.json, compare.json or results.json); refusing to replace it",
                          str(out_dir))


def is_replaceable_result_dir(path: Path) -> bool:
    """An existing folder we may replace: empty, or a previous vfplan result
    (``metrics.json`` from plan, ``compare.json`` from compare, ``results.json`` from bench)."""
    p = Path(path)
    if not p.is_dir():
        return False
    return any((p / n).is_file() for n in RESULT_MARKERS) or not any(p.iterdir())


RESULT_MARKERS = ("metrics.json", "compare.json", "results.json")


def metrics_json(metrics: dict) -> str:
    return json.dumps(metrics, indent=2, allow_nan=False) + "\n"
