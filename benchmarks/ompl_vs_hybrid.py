"""OMPL alone against the hybrid method (OMPL intermediate goals + the VF layer), same run.

On the paper's Task 1, Task 2 and Task 2 without its hand-placed goal, for
seeds 0..S-1, each method plans and we record: success (every target reached,
collision-free under a dense Coal re-check at <= 0.01 rad), planning time,
joint-space and end-effector path length, minimum exact clearance, and a
smoothness measure: the summed squared joint "jerk" (third differences of the
path resampled every 0.01 rad of joint-space arc length, divided by h^3),
lower is smoother.  Medians over the seeds, and hybrid/ompl ratios per seed.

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

from vfplan_pin import CollisionChecker, build_problem, load_scenario, make_planner  # noqa: E402
from vfplan_pin.adapters.ompl import densify, silence_leak_warnings  # noqa: E402

SCENES = ("paper_task1", "paper_task2", "paper_task2_unseeded")
H = 0.01


def jerk_measure(path: np.ndarray) -> float:
    """Summed squared third differences of the arc-length-resampled path [rad^2 / rad^6 * rad]."""
    p = densify(path, H)
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] < 4 * H:
        return 0.0
    grid = np.arange(0.0, s[-1], H)
    r = np.column_stack([np.interp(grid, s, p[:, j]) for j in range(p.shape[1])])
    d3 = np.diff(r, n=3, axis=0) / H**3
    return float(np.sum(d3 * d3) * H)


def run(name: str, method: str, seed: int) -> dict:
    sc = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
    sc = dataclasses.replace(sc, planner=sc.planner.replace(method=method, seed=seed))
    pb = build_problem(sc)
    pl = make_planner(pb)
    t0 = time.perf_counter()
    res = pl.plan(pb.start, pb.targets)
    wall = time.perf_counter() - t0
    chk = CollisionChecker(pb.robot, pb.obstacles, sc.allowed_contacts)
    dense_min = float(np.min(chk.path_clearance(densify(res.path, H))))
    return {
        "success": bool(res.success and dense_min > 0.0),
        "time_s": wall,
        "ompl_time_s": float(pl.info.get("ompl_time_s", 0.0)),
        "joint_length_rad": float(np.sum(np.linalg.norm(np.diff(res.path, axis=0), axis=1))),
        "ee_length_m": res.travel_distance_m,
        "min_clearance_m": dense_min,
        "jerk": jerk_measure(res.path),
        "replans": int(pl.info.get("replans", 0)),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    args = ap.parse_args(argv)
    silence_leak_warnings()
    print(f"ompl (RRTConnect + simplification) against hybrid, seeds 0..{args.seeds - 1}; medians")
    hdr = (f"{'scenario':<22} {'method':<7} {'success':>7} {'time s':>7} {'joint rad':>9} {'ee m':>6} "
           f"{'clear mm':>8} {'jerk':>10} {'replans':>7}")
    print(hdr)
    print("-" * len(hdr))
    for name in SCENES:
        rows = {m: [run(name, m, s) for s in range(args.seeds)] for m in ("ompl", "hybrid")}
        for m, rs in rows.items():
            ok = sum(r["success"] for r in rs)
            med = {k: statistics.median(r[k] for r in rs) for k in rs[0] if k != "success"}
            print(f"{name:<22} {m:<7} {ok:>3}/{len(rs):<3} {med['time_s']:>7.2f} {med['joint_length_rad']:>9.2f} "
                  f"{med['ee_length_m']:>6.2f} {med['min_clearance_m'] * 1e3:>8.1f} {med['jerk']:>10.3g} "
                  f"{med['replans']:>7.0f}")

        def ratio(k: str, rows: dict[str, list[dict]] = rows) -> float:
            return statistics.median(h[k] / o[k] for h, o in zip(rows["hybrid"], rows["ompl"]) if o[k])

        print(f"{'':<22} hybrid/ompl per seed: time x{ratio('time_s'):.2f}, clearance x{ratio('min_clearance_m'):.2f}, "
              f"jerk x{ratio('jerk'):.3g}, joint length x{ratio('joint_length_rad'):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
