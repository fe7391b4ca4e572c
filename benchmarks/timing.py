"""Timed trajectories: corner blends and rest-to-rest (both jerk-limited, Ruckig) against TOPP-RA.

Run from the repository root (no ``PYTHONPATH`` needed)::

    .venv/bin/python benchmarks/timing.py                       # about 2 minutes
    .venv/bin/python benchmarks/timing.py --problems 20 --json benchmarks/results/timing.json

Paths, each planned once in this run:

* the shipped scenes ``paper_task1``, ``paper_task2``, ``ur5_box``, ``panda_box``
  (their own method, ``vf``);
* ``--problems`` MotionBenchMaker problems per robot (Panda, UR5; the first
  valid ones of problem numbers 1, 2, 3, ... across the seven families), each
  planned by ``hybrid`` and by ``ompl`` (the bench's settings and seeds).
  Skipped, with a line saying so, when the data is not there.

Each path is timed with the robot's limits (URDF velocity; robot-file
acceleration and jerk, or the documented fallback) by:

* ``blend``: :func:`vfplan_pin.adapters.timing.time_path` as shipped (the
  default: corners passed in jerk-limited blends, tolerance 0.01 rad, samples
  re-checked with Coal, a tighter retry on a collision);
* ``rest``: the same with ``method="rest-to-rest"`` (stops at each corner);
* ``topp-ra``: TOPP-RA on a cubic spline through the path densified at
  0.02 rad (:mod:`vfplan_pin.adapters.toppra_ref`), velocity and acceleration
  only: the lower bound without jerk.  TOPP-RA holds its constraints at its
  grid points only; its largest acceleration ratio between them is printed.

Columns: duration [s]; the ratio to TOPP-RA's duration on the same path; the
limit check at 1 kHz (velocity, acceleration, jerk; :func:`limit_check`):
violations counted over every sample; the path deviation at 1 kHz, both ways
[rad]; the timing's compute time (``compute_time_s``: corner reduction,
Ruckig, blends, sampling at 250 Hz; the Coal re-check of the samples,
boolean queries through the broad phase, is counted apart, as ``check``), and
its ratio to the planning time of the same path.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import gc  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # works without the editable install too
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from vfplan_pin import CollisionChecker, build_problem, load_scenario, make_planner  # noqa: E402
from vfplan_pin.adapters.timing import TimingLimits, time_path  # noqa: E402
from vfplan_pin.adapters.toppra_ref import TOPPRA_MISSING, toppra_available, toppra_reference  # noqa: E402

SCENES = ("paper_task1", "paper_task2", "ur5_box", "panda_box")
MBM_METHODS = ("hybrid", "ompl")


def scene_paths():
    """(group, name, path, limits, checker, planning time [s]) for the shipped scenes."""
    warm = build_problem(load_scenario(ROOT / "scenarios" / f"{SCENES[0]}.yaml"))
    make_planner(warm).plan(warm.start, warm.targets)  # the compiled kernels load once, before any timing
    for name in SCENES:
        problem = build_problem(load_scenario(ROOT / "scenarios" / f"{name}.yaml"))
        planner = make_planner(problem)
        t0 = time.perf_counter()
        res = planner.plan(problem.start, problem.targets)
        plan_s = time.perf_counter() - t0 - res.check_time_s
        checker = CollisionChecker(problem.robot, problem.obstacles, problem.scenario.allowed_contacts)
        yield name, name, res.path, TimingLimits.for_robot(problem.robot), checker, plan_s


def mbm_paths(robot: str, problems: int):
    """The same for ``problems`` MotionBenchMaker problems of ``robot``, hybrid and ompl each."""
    from vfplan_pin.bench import mbm
    from vfplan_pin.io.moveit import problem_archive, resolve_data_dir

    try:
        data = str(resolve_data_dir(None, robot))
        families = problem_archive(robot, data).families()
    except Exception as exc:  # no data here: say so and go on
        print(f"MotionBenchMaker {robot}: skipped ({exc})", file=sys.stderr)
        return
    settings = mbm.BenchSettings(robot=robot, data_dir=data, methods=MBM_METHODS)
    n, index = 0, 1
    while n < problems and index < 100:
        for fam in families:
            if n >= problems:
                break
            problem, _, validity, checker = mbm.load_mbm_problem(robot, fam, index, data)
            if not validity["valid"]:
                continue
            n += 1
            seed = mbm.problem_seed(0, robot, fam, index)
            for method in MBM_METHODS:
                path, rec = mbm.run_own(problem, method, seed, settings)
                if path is None or len(path) < 2 or not rec.get("reported_success"):
                    continue
                yield f"{robot}/{method}", f"{fam}/{index}", np.asarray(path), \
                    TimingLimits.for_robot(problem.robot), checker, float(rec["time_s"])
        index += 1


def measure(path, lim, checker, plan_s: float, with_toppra: bool) -> dict:
    row: dict = {"plan_s": plan_s, "waypoints": int(len(path))}
    for label, method in (("blend", "blend"), ("rest", "rest-to-rest")):
        gc.collect()
        tt = time_path(path, lim, checker=checker, method=method, measure_clearance=False)
        check = tt.limit_check(lim)
        row[label] = {"duration_s": tt.duration_s, "method": tt.method, "corners": tt.waypoints_used,
                      "tolerance": tt.tolerance, "compute_s": tt.compute_time_s, "check_s": tt.check_time_s,
                      "violations": check["violations"], "samples_1khz": check["samples"],
                      "max_velocity_ratio": check["max_velocity_ratio"],
                      "max_acceleration_ratio": check["max_acceleration_ratio"],
                      "max_jerk_ratio": check["max_jerk_ratio"], "deviation_rad": tt.path_deviation(path),
                      "collides": bool(tt.collides)}
    if with_toppra:
        ref = toppra_reference(path, lim)
        row["topp_ra"] = {"duration_s": ref.duration_s, "compute_s": ref.compute_time_s}
        if ref.trajectory is not None:
            _, _, _, qdd = ref.sample(1000.0)
            row["topp_ra"]["max_acceleration_ratio"] = float(np.max(np.abs(qdd) / np.asarray(lim.acceleration)))
        for label in ("blend", "rest"):
            row[label]["over_topp_ra"] = row[label]["duration_s"] / ref.duration_s
    return row


def summarize(rows: list[dict]) -> dict:
    def med(xs):
        return float(np.median(xs)) if xs else math.nan

    out: dict = {"paths": len(rows)}
    for label in ("blend", "rest"):
        r = [x[label].get("over_topp_ra", math.nan) for x in rows]
        out[label] = {"ratio_median": med(r), "ratio_worst": float(np.max(r)) if r else math.nan,
                      "violations": int(sum(x[label]["violations"] for x in rows)),
                      "samples_1khz": int(sum(x[label]["samples_1khz"] for x in rows)),
                      "deviation_max_rad": float(max(x[label]["deviation_rad"] for x in rows)),
                      "compute_ms_median": med([x[label]["compute_s"] * 1e3 for x in rows]),
                      "check_ms_median": med([x[label]["check_s"] * 1e3 for x in rows]),
                      "compute_over_plan_median": med([x[label]["compute_s"] / x["plan_s"] for x in rows]),
                      "collisions": int(sum(x[label]["collides"] for x in rows)),
                      "fallbacks": int(sum("fallback" in x[label]["method"] for x in rows))}
    out["plan_ms_median"] = med([x["plan_s"] * 1e3 for x in rows])
    out["topp_ra_max_acceleration_ratio"] = float(max((x.get("topp_ra", {}).get("max_acceleration_ratio", math.nan)
                                                       for x in rows), default=math.nan))
    return out


def fmt(x, spec: str, width: int) -> str:
    missing = x is None or (isinstance(x, float) and math.isnan(x))
    return ("-" if missing else format(x, spec)).rjust(width)


def print_summary(groups: dict) -> None:
    head = (f"{'paths':<14}{'n':>3} {'method':<6}{'ratio med':>10}{'worst':>7}{'viol@1kHz':>10}{'samples':>9}"
            f"{'dev max':>8}{'timing ms':>10}{'check ms':>9}{'plan ms':>9}{'timing/plan':>12}{'coll':>5}"
            f"{'fallb':>6}")
    print(head)
    for g, s in groups.items():
        for label in ("blend", "rest"):
            r = s[label]
            print(f"{g:<14}{s['paths']:>3} {label:<6}{fmt(r['ratio_median'], '.2f', 10)}"
                  f"{fmt(r['ratio_worst'], '.2f', 7)}"
                  f"{r['violations']:>10d}{r['samples_1khz']:>9d}{fmt(r['deviation_max_rad'], '.4f', 8)}"
                  f"{fmt(r['compute_ms_median'], '.2f', 10)}{fmt(r['check_ms_median'], '.1f', 9)}"
                  f"{fmt(s['plan_ms_median'], '.1f', 9)}{fmt(r['compute_over_plan_median'], '.3f', 12)}"
                  f"{r['collisions']:>5d}{r['fallbacks']:>6d}")
    print()
    print("ratio: duration over TOPP-RA's on the same path (same run), median and worst; viol@1kHz: samples where a "
          "velocity, acceleration or jerk limit is exceeded, of 'samples'; dev: path deviation at 1 kHz, both ways "
          "[rad]; timing ms: compute time of the timing (median), check ms: its Coal re-check (median), plan ms: "
          "the planning time (median); timing/plan: median of the per-path ratio; coll: timed paths colliding at "
          "the samples; fallb: results that fell back to rest-to-rest on the planned waypoints.")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--problems", type=int, default=20, help="MotionBenchMaker problems per robot (default 20)")
    ap.add_argument("--json", type=Path, help="also write every path's numbers here")
    args = ap.parse_args(argv)
    with_toppra = toppra_available()
    if not with_toppra:
        print(TOPPRA_MISSING + ": no ratios.")
    sources = [scene_paths()] + [mbm_paths(r, args.problems) for r in ("panda", "ur5")]
    rows: dict[str, list[dict]] = {}
    for src in sources:
        for group, name, path, lim, checker, plan_s in src:
            row = measure(path, lim, checker, plan_s, with_toppra)
            row["name"] = name
            rows.setdefault(group, []).append(row)
            if group in SCENES:
                b, r = row["blend"], row["rest"]
                ref = row.get("topp_ra", {})
                print(f"{name:<12} blend {b['duration_s']:.2f} s ({b['corners']} corners), rest-to-rest "
                      f"{r['duration_s']:.2f} s, TOPP-RA {ref.get('duration_s', math.nan):.2f} s "
                      f"(its acceleration up to {ref.get('max_acceleration_ratio', math.nan):.2f}x the limit)")
    print()
    groups = {g: summarize(v) for g, v in rows.items()}
    allrows = [x for v in rows.values() for x in v]
    groups["all"] = summarize(allrows)
    print_summary(groups)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"groups": groups, "paths": rows}, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
