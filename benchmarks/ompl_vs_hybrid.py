"""OMPL alone against the hybrid method (OMPL's certified path + the VF layer's band), same run.

On the paper's Task 1, Task 2 and Task 2 without its hand-placed goal, for
seeds 0..S-1, each method plans and we record: success (every target reached,
collision-free under a dense Coal re-check at <= 0.01 rad), planning time
(without the reported-clearance pass), joint-space and end-effector path
length, minimum exact clearance, the summed squared joint "jerk" of the path's
geometry (:func:`vfplan_pin.model.paths.summed_squared_jerk`, lower is
smoother), the Ruckig duration of the timed path, and the fraction of the
path the VF layer refined.  Medians over the seeds, and hybrid/ompl ratios per
seed.  Then, on each seed's ompl path, :func:`vfplan_pin.adapters.ompl.refine_path`
beside OMPL's own ``PathSimplifier`` shortcutting (``ropeShortcutPath`` in OMPL 2.0) and
``smoothBSpline``.

    .venv/bin/python benchmarks/ompl_vs_hybrid.py [--seeds 5]
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from vfplan_pin import CollisionChecker, TimingLimits, build_problem, load_scenario, make_planner, time_path  # noqa: E402
from vfplan_pin.adapters.ompl import densify, silence_leak_warnings  # noqa: E402
from vfplan_pin.model.paths import certify_path, summed_squared_jerk  # noqa: E402

SCENES = ("paper_task1", "paper_task2", "paper_task2_unseeded")
H = 0.01


jerk_measure = summed_squared_jerk


def run(name: str, method: str, seed: int) -> dict:
    sc = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
    sc = dataclasses.replace(sc, planner=sc.planner.replace(method=method, seed=seed))
    pb = build_problem(sc)
    pl = make_planner(pb)
    t0 = time.perf_counter()
    res = pl.plan(pb.start, pb.targets)
    wall = time.perf_counter() - t0 - res.check_time_s
    info = res.info.metrics() if res.info is not None else {}
    chk = CollisionChecker(pb.robot, pb.obstacles, sc.allowed_contacts)
    dense_min = float(np.min(chk.path_clearance(densify(res.path, H))))
    return {
        "success": bool(res.success and dense_min > 0.0),
        "time_s": wall,
        "ompl_time_s": float(info.get("ompl_time_s", 0.0)),
        "joint_length_rad": float(np.sum(np.linalg.norm(np.diff(res.path, axis=0), axis=1))),
        "ee_length_m": res.travel_distance_m,
        "min_clearance_m": dense_min,
        "jerk": jerk_measure(res.path),
        "replans": int(info.get("replans", 0)),
        "refined": float(info.get("vf_refined_fraction", 0.0)),
        "duration_s": float(time_path(res.path, TimingLimits.for_robot(pb.robot)).duration_s),
        "path": res.path, "problem": pb,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    args = ap.parse_args(argv)
    silence_leak_warnings()
    print(f"ompl (RRTConnect + simplification) against hybrid, seeds 0..{args.seeds - 1}; medians")
    hdr = (f"{'scenario':<22} {'method':<7} {'success':>7} {'time s':>7} {'joint rad':>9} {'ee m':>6} "
           f"{'clear mm':>8} {'jerk':>10} {'timed s':>7} {'refined':>7}")
    print(hdr)
    print("-" * len(hdr))
    for name in SCENES:
        rows = {m: [run(name, m, s) for s in range(args.seeds)] for m in ("ompl", "hybrid")}
        for m, rs in rows.items():
            ok = sum(r["success"] for r in rs)
            med = {k: statistics.median(r[k] for r in rs) for k in rs[0] if k not in ("success", "path", "problem")}
            print(f"{name:<22} {m:<7} {ok:>3}/{len(rs):<3} {med['time_s']:>7.3f} {med['joint_length_rad']:>9.2f} "
                  f"{med['ee_length_m']:>6.2f} {med['min_clearance_m'] * 1e3:>8.1f} {med['jerk']:>10.3g} "
                  f"{med['duration_s']:>7.2f} {med['refined'] * 100:>6.0f}%")

        def ratio(k: str, rows: dict[str, list[dict]] = rows) -> float:
            return statistics.median(h[k] / o[k] for h, o in zip(rows["hybrid"], rows["ompl"]) if o[k])

        print(f"{'':<22} hybrid/ompl per seed: time x{ratio('time_s'):.2f}, clearance x{ratio('min_clearance_m'):.2f}, "
              f"jerk x{ratio('jerk'):.3g}, joint length x{ratio('joint_length_rad'):.2f}, "
              f"timed duration x{ratio('duration_s'):.2f}")
        side_by_side(name, rows["ompl"])
    return 0


def side_by_side(name: str, runs: list[dict]) -> None:
    """refine_path against OMPL's PathSimplifier on the same certified ompl paths (medians over seeds)."""
    from ompl import geometric as og

    from vfplan_pin.adapters import ompl as vo

    # OMPL 2.0's PathSimplifier names its shortcutting ropeShortcutPath (and partialShortcutPath)
    shortcut = "shortcutPath" if hasattr(og.PathSimplifier, "shortcutPath") else "ropeShortcutPath"
    out: dict[str, list[tuple]] = {"input": [], "refine_path": [], shortcut: [], "smoothBSpline": []}
    for r in runs:
        if not r["success"]:
            continue
        pb, path = r["problem"], r["path"]
        chk = CollisionChecker(pb.robot, pb.obstacles, pb.scenario.allowed_contacts)
        si, _ = vo.space_information(pb.robot, pb.obstacles, pb.scenario.allowed_contacts, collision=chk)
        cands = {"input": path, "refine_path": vo.refine_path(pb.robot, pb.obstacles, path,
                                                              allowed_contacts=pb.scenario.allowed_contacts).path}
        for label in (shortcut, "smoothBSpline"):
            pg = vo.array_to_path(si, path)
            getattr(og.PathSimplifier(si), label)(pg)
            cands[label] = vo.path_to_array(pg, pb.robot.nq)
        for label, q in cands.items():
            valid = not certify_path(chk, q)
            clr = float(np.min(chk.path_distances(densify(q, H)).overall))
            out[label].append((valid, clr, float(np.sum(np.linalg.norm(np.diff(q, axis=0), axis=1))),
                               summed_squared_jerk(q)))
    for label, rs in out.items():
        if not rs:
            continue
        print(f"{'':<22} {label:<14} valid {sum(v for v, *_ in rs)}/{len(rs)}, clearance "
              f"{statistics.median(c for _, c, _, _ in rs) * 1e3:.1f} mm, length "
              f"{statistics.median(x for _, _, x, _ in rs):.2f} rad, jerk {statistics.median(j for *_, j in rs):.3g}")


if __name__ == "__main__":
    sys.exit(main())
