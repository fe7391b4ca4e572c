"""Timed trajectories for the paper's Tasks 1 and 2: Ruckig (offline) against TOPP-RA.

Run from the repository root (no ``PYTHONPATH`` needed)::

    .venv/bin/python benchmarks/timing.py                 # 7 repeats, about 10 s
    .venv/bin/python benchmarks/timing.py --repeats 3 --json results/timing.json

For each task (``scenarios/paper_task1.yaml``, ``paper_task2.yaml``) the path
is planned once, then timed with the robot's limits
(:meth:`vfplan_pin.timing.TimingLimits.for_robot`: URDF velocity, robot-file
acceleration and jerk or the documented fallback) by:

* ``ruckig corners``: :func:`vfplan_pin.timing.time_path` as shipped
  (``method="auto"``: corner reduction at ``--corner-tol``, rest-to-rest
  phase-synchronized Ruckig segments; with the task's Coal checker, so a
  colliding corner cut would be retried with a smaller tolerance);
* ``ruckig waypoints``: stop at every planner waypoint;
* ``ruckig through``: the corners passed with velocity (time-synchronized
  segments; leaves the path);
* ``toppra all`` (if ``toppra`` is installed): TOPP-RA, joint velocity and
  acceleration constraints (no jerk: TOPP-RA's second-order method cannot bound
  it), on a cubic spline (``toppra.SplineInterpolator``, chord-length
  parameter) through **all** the planner's waypoints;
* ``toppra corners``: the same on a cubic spline through the **corners** that
  ``ruckig corners`` used.

Columns: duration [s]; compute time [ms], median over ``--repeats`` runs
(``time_path``'s ``compute_time_s``: corner reduction, Ruckig, sampling, no
collision check; for TOPP-RA: spline, solve and ``compute_trajectory``);
``ruckig`` [ms]: the time spent inside Ruckig's ``calculate`` alone; the
largest deviation from the planner's path [rad, joint space]; the largest
|qd|/v_max, |qdd|/a_max and |qddd|/j_max over samples at ``--rate`` Hz (jerk by
finite differences of qdd; for Ruckig, also the exact peaks of its profiles);
the smallest exact Coal clearance at those samples [mm]; and ``/toppra``, the
duration over the ``toppra all`` one of the same run.  TOPP-RA enforces its
constraints only at its grid points, so its acceleration ratio can exceed 1
between them, and its acceleration is discontinuous, so its jerk ratio is
large.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import gc  # noqa: E402
import json  # noqa: E402
import logging  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # works without the editable install too
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from vfplan_pin import CollisionChecker, build_problem, load_scenario, make_planner  # noqa: E402
from vfplan_pin.adapters.timing import DEFAULT_CORNER_TOL, TimingLimits, _polyline_distance, time_path  # noqa: E402

TASKS = ("paper_task1", "paper_task2")
RUCKIG_METHODS = (("ruckig corners", "auto"), ("ruckig waypoints", "waypoints"), ("ruckig through", "through"))


def load_toppra():
    """The toppra modules, or None (with the reason) when it is not installed."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import toppra as ta
            import toppra.algorithm as algo
            import toppra.constraint as constraint
    except ImportError as exc:
        return None, str(exc)
    logging.getLogger("toppra").setLevel(logging.ERROR)
    return (ta, algo, constraint), ""


def toppra_time(mods, waypoints: np.ndarray, lim: TimingLimits, rate_hz: float):
    """TOPP-RA on a cubic spline through ``waypoints``; returns (duration, compute s, t, q, qd, qdd)."""
    ta, algo, constraint = mods
    t0 = time.perf_counter()
    d = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(waypoints, axis=0), axis=1))])
    ss = d / d[-1]
    path = ta.SplineInterpolator(ss, waypoints)
    cons = [constraint.JointVelocityConstraint(np.asarray(lim.velocity)),
            constraint.JointAccelerationConstraint(np.asarray(lim.acceleration))]
    inst = algo.TOPPRA(cons, path, parametrizer="ParametrizeConstAccel")
    traj = inst.compute_trajectory(0.0, 0.0)
    compute = time.perf_counter() - t0
    if traj is None:
        return math.nan, compute, None, None, None, None
    T = float(traj.duration)
    t = np.append(np.arange(int(math.floor(T * rate_hz)) + 1) / rate_hz, T)
    t = np.unique(np.clip(t, 0.0, T))
    return T, compute, t, traj(t), traj(t, 1), traj(t, 2)


def sample_ratios(t, qd, qdd, lim: TimingLimits) -> dict:
    v, a, j = (np.asarray(x) for x in (lim.velocity, lim.acceleration, lim.jerk))
    dt = np.diff(t)
    ok = dt > 1e-9
    fd = np.abs(np.diff(qdd, axis=0)[ok]) / dt[ok, None]
    return {"max_velocity_ratio": float(np.max(np.abs(qd) / v)),
            "max_acceleration_ratio": float(np.max(np.abs(qdd) / a)),
            "max_jerk_ratio": float(np.max(fd / j)) if len(fd) else 0.0}


def run(repeats: int, rate_hz: float, corner_tol: float) -> dict:
    mods, why = load_toppra()
    out = {"rate_hz": rate_hz, "corner_tol": corner_tol, "repeats": repeats, "toppra": mods is not None,
           "toppra_missing_reason": why, "tasks": {}}
    for task in TASKS:
        problem = build_problem(load_scenario(ROOT / "scenarios" / f"{task}.yaml"))
        res = make_planner(problem).plan(problem.start, problem.targets)
        path = res.path
        lim = TimingLimits.for_robot(problem.robot)
        checker = CollisionChecker(problem.robot, problem.obstacles, problem.scenario.allowed_contacts)
        rows: dict[str, dict] = {}
        runs: dict[str, list] = {}
        corners = None
        for rep in range(repeats):
            for label, method in RUCKIG_METHODS:
                gc.collect()
                tt = time_path(path, lim, rate_hz=rate_hz, method=method, corner_tol=corner_tol,
                               checker=checker if label == "ruckig corners" else None)
                runs.setdefault(label, []).append((tt.compute_time_s, tt.ruckig_time_s))
                if rep == 0:
                    if label == "ruckig corners":
                        corners = tt.waypoints
                    clear = tt.min_clearance_m if tt.min_clearance_m is not None else \
                        float(np.min(checker.path_clearance(tt.q)))
                    rows[label] = {"waypoints": tt.waypoints_used, "duration_s": tt.duration_s,
                                   "corner_tol": tt.corner_tol, "deviation_rad": tt.path_deviation(path),
                                   "min_clearance_m": clear, **tt.max_ratios(lim)}
            if mods is not None:
                for label, wp in (("toppra all", path), ("toppra corners", corners)):
                    gc.collect()
                    T, comp, t, q, qd, qdd = toppra_time(mods, wp, lim, rate_hz)
                    runs.setdefault(label, []).append((comp, math.nan))
                    if rep == 0:
                        row = {"waypoints": len(wp), "duration_s": T, "corner_tol": math.nan}
                        if q is not None:
                            row.update(deviation_rad=float(np.max(_polyline_distance(q, path))),
                                       min_clearance_m=float(np.min(checker.path_clearance(q))),
                                       **sample_ratios(t, qd, qdd, lim))
                        rows[label] = row
        for label, rr in runs.items():
            rows[label]["compute_ms"] = float(np.median([r[0] for r in rr])) * 1e3
            rows[label]["ruckig_ms"] = float(np.median([r[1] for r in rr])) * 1e3 if label.startswith("ruckig") \
                else math.nan
        ref = rows.get("toppra all", {}).get("duration_s", math.nan)
        for row in rows.values():
            row["over_toppra"] = row["duration_s"] / ref if ref == ref else math.nan
        out["tasks"][task] = {"robot": problem.robot.name, "path_waypoints": len(path), "limits": lim.source,
                              "plan_iterations": res.iterations, "rows": rows}
    return out


def fmt(x, spec: str, width: int, unit: str = "") -> str:
    """``x`` formatted and right-aligned in ``width`` characters, ``-`` when missing."""
    missing = x is None or (isinstance(x, float) and math.isnan(x))
    return ("-" if missing else format(x, spec) + unit).rjust(width)


def print_table(out: dict) -> None:
    print(f"timed trajectories at {out['rate_hz']:g} Hz, corner_tol {out['corner_tol']:g} rad, "
          f"compute times: median of {out['repeats']} runs")
    if not out["toppra"]:
        print(f"toppra is not installed ({out['toppra_missing_reason']}): no TOPP-RA rows. "
              f"Install it with `.venv/bin/pip install toppra` to compare.")
    cols = (("method", 17), ("wps", 4), ("duration", 9), ("compute", 9), ("ruckig", 8), ("dev", 7),
            ("v/vmax", 7), ("a/amax", 7), ("j/jmax", 8), ("clear", 7), ("/toppra", 7))
    head = " ".join(name.ljust(w) if i == 0 else name.rjust(w) for i, (name, w) in enumerate(cols))
    for task, d in out["tasks"].items():
        print()
        print(f"{task} ({d['robot']}, {d['path_waypoints']} waypoints planned; limits: {d['limits']})")
        print(head)
        for label, r in d["rows"].items():
            cells = [label.ljust(17), fmt(r["waypoints"], "d", 4), fmt(r["duration_s"], ".2f", 9, " s"),
                     fmt(r["compute_ms"], ".2f", 9, " ms"), fmt(r["ruckig_ms"], ".2f", 8, " ms"),
                     fmt(r.get("deviation_rad"), ".4f", 7), fmt(r.get("max_velocity_ratio"), ".3f", 7),
                     fmt(r.get("max_acceleration_ratio"), ".3f", 7), fmt(r.get("max_jerk_ratio"), ".3g", 8),
                     fmt(r.get("min_clearance_m", math.nan) * 1e3, ".1f", 7, " mm"),
                     fmt(r["over_toppra"], ".2f", 7)]
            print(" ".join(cells))
    print()
    print("dev: largest joint-space distance from a sample to the planned path [rad]; clear: smallest exact Coal "
          "clearance at the samples; /toppra: duration over 'toppra all' (same run).")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--rate", type=float, default=250.0, help="sample rate [Hz]")
    ap.add_argument("--corner-tol", type=float, default=DEFAULT_CORNER_TOL, help="corner tolerance [rad]")
    ap.add_argument("--json", type=Path, help="also write the numbers here")
    args = ap.parse_args(argv)
    out = run(max(1, args.repeats), args.rate, args.corner_tol)
    print_table(out)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=2, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
