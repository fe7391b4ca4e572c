"""One entry point for vfplan-pin's benchmarks.

    .venv/bin/python -m benchmarks iteration [...]   # time per iteration, point clouds (iteration_cost.py)
    .venv/bin/python -m benchmarks paper [...]       # the paper's Tasks 1 and 2 beside the paper's numbers
    .venv/bin/python -m benchmarks dof [...]         # per-iteration cost against the DOF: 6 (UR5, Denso) vs 7 (Panda)
    .venv/bin/python -m benchmarks mbm [...]         # MotionBenchMaker, every method (= vfplan bench mbm)
    .venv/bin/python -m benchmarks arena DIR... --out PNG  # Planner Arena's plot of mbm results (= vfplan bench arena)
    .venv/bin/python -m benchmarks points [...]      # clearance to point clouds (points_distance.py)
    .venv/bin/python -m benchmarks timing [...]      # Ruckig timing against TOPP-RA (timing.py)
    .venv/bin/python -m benchmarks ompl [...]        # OMPL alone against hybrid (ompl_vs_hybrid.py)
    .venv/bin/python -m benchmarks collision [...]   # validity check cost against the broad phase (collision.py)
    .venv/bin/python -m benchmarks dynamic [...]     # moving obstacles: vf online, plan-once, OMPL replanning, NEO
    .venv/bin/python -m benchmarks startup [...]     # start-up time against `import numpy`; --compile (startup.py)
    .venv/bin/python -m benchmarks qp [...]          # the safety layer's QP solvers on recorded cycles (qp_solvers.py)
    .venv/bin/python -m benchmarks safety [...]      # vf with and without the safety layer, and NEO (safety_layer.py)
    .venv/bin/python -m benchmarks tune [...]        # the online defaults, tuned on seed-1 problems (tune_online.py)

Run from the repository root.  Everything after the benchmark's name goes to
that benchmark (``python -m benchmarks mbm --help``).
"""

from __future__ import annotations

import os

# One core per process: keep BLAS / OpenMP single-threaded (before numpy is imported).
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import importlib  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:  # works without the editable install too
    sys.path.insert(0, str(ROOT))

SCRIPTS = {
    "iteration": ("iteration_cost", "time per planner iteration on Task 1, and its growth with point clouds"),
    "points": ("points_distance", "clearance to point clouds: Coal octrees against a KD-tree"),
    "timing": ("timing", "Ruckig timing of the planned paths against TOPP-RA"),
    "ompl": ("ompl_vs_hybrid", "OMPL alone against the hybrid method"),
    "collision": ("collision", "one validity check: ours against the fastest broad-phase query"),
    "dynamic": ("dynamic", "moving obstacles: vf online against plan-once, OMPL replanning and NEO"),
    "startup": ("startup", "start-up of import vfplan_pin, vfplan --help and validate against import numpy"),
    "qp": ("qp_solvers", "the safety layer's QP solvers (proxsuite, daqp) on recorded cycles"),
    "safety": ("safety_layer", "the safety layer: vf with and without it, and NEO, on moving obstacles"),
    "tune": ("tune_online", "vfplan run's online defaults tuned on problems the dynamic benchmark does not report"),
}


# ----------------------------------------------------------------------
# paper: Tasks 1 and 2 beside the paper's figures
def paper_main(argv: list[str] | None = None) -> int:
    """Plan the paper's Tasks 1 and 2 and print our numbers beside the paper's (``paper_reference``)."""
    ap = argparse.ArgumentParser(prog="python -m benchmarks paper", description=paper_main.__doc__)
    ap.add_argument("--repeats", type=int, default=3, help="runs per task; the median time is shown (default 3)")
    args = ap.parse_args(argv)
    from vfplan_pin import build_problem, load_scenario, make_planner

    print(f"{'task':<12} {'':<6} {'status':<9} {'iterations':>10} {'travel mm':>9} {'compute':>10} "
          f"{'us/iter':>8} {'clearance mm':>12}")
    for name in ("paper_task1", "paper_task2"):
        pb = build_problem(load_scenario(ROOT / "scenarios" / f"{name}.yaml"))
        runs = [make_planner(pb).plan(pb.start, pb.targets) for _ in range(max(1, args.repeats))]
        r = runs[0]
        comp = statistics.median(x.compute_time_s for x in runs)
        it_us = statistics.median(x.time_per_iteration_us for x in runs)
        ref = pb.scenario.paper_reference or {}
        print(f"{name:<12} {'paper':<6} {'-':<9} {ref.get('iterations', float('nan')):>10.0f} "
              f"{ref.get('travel_distance_mm', float('nan')):>9.0f} {ref.get('compute_time_s', float('nan')):>9.0f}s "
              f"{'~100000':>8} {'-':>12}")
        print(f"{'':<12} {'ours':<6} {str(r.status):<9} {r.iterations:>10} {r.travel_distance_m * 1e3:>9.0f} "
              f"{comp * 1e3:>8.1f}ms {it_us:>8.0f} {r.min_clearance_m * 1e3:>12.1f}")
    print("paper: MATLAB 7.1 on a Pentium 4; ours: one core of this machine, exact Coal clearance over every step")
    return 0


# ----------------------------------------------------------------------
# dof: per-iteration cost, 6 against 7 joints
DOF_CASES = (
    ("ur5_box", "UR5, box pillar"),
    ("panda_box", "Panda, box pillar"),
    ("paper_task1", "Denso VS-6556, Task 1"),
)


def dof_main(argv: list[str] | None = None) -> int:
    """Time per VF iteration against the number of joints: UR5 (6) and Denso (6) against the Panda (7).

    The UR5 and the Panda plan the same box-pillar scene (``scenarios/ur5_box.yaml``,
    ``scenarios/panda_box.yaml``); the Denso plans Task 1 (its own scene).
    Runs are interleaved (UR5, Panda, Denso, UR5, ...); we print the median of
    the per-run medians and the ratios formed within each run.  The cost is
    not the DOF alone: it also follows the number of collision pairs (links
    with geometry x obstacle parts) and of covers, printed beside it.
    """
    ap = argparse.ArgumentParser(prog="python -m benchmarks dof", description=dof_main.__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=7, help="interleaved runs per case (default 7)")
    ap.add_argument("--methods", default="vf,vf-exact", help="methods to time (default vf,vf-exact)")
    args = ap.parse_args(argv)
    if args.repeats < 1:
        ap.error("--repeats: expected at least 1")
    from vfplan_pin import CollisionChecker, build_problem, load_scenario, make_planner

    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    for m in methods:
        if m not in ("vf", "vf-exact"):
            ap.error(f"--methods: vf or vf-exact, not {m!r}")
    cases = []
    for name, label in DOF_CASES:
        sc = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
        for m in methods:
            pb = build_problem(dataclasses.replace(sc, planner=sc.planner.replace(method=m)))
            chk = CollisionChecker(pb.robot, pb.obstacles, sc.allowed_contacts)
            cases.append({"name": name, "label": label, "method": m, "problem": pb, "runs": [],
                          "pairs": chk.n_pairs, "covers": len(pb.robot.ellipsoids), "nq": pb.robot.nq})
    for c in cases:  # warm-up: imports, caches, first-call allocations
        pl = make_planner(c["problem"])
        pl.plan(c["problem"].start, c["problem"].targets)
    t0 = time.perf_counter()
    for _ in range(args.repeats):
        for c in cases:
            pl = make_planner(c["problem"])
            res = pl.plan(c["problem"].start, c["problem"].targets)
            c["runs"].append((res.time_per_iteration_us, res.iterations, str(res.status)))
    print(f"per-iteration cost against the DOF: median of {args.repeats} interleaved runs, one core "
          "(kinematics, forces, torques, dynamics step and the in-loop Coal collision test)")
    print(f"{'case':<24} {'method':<9} {'DOF':>3} {'pairs':>5} {'covers':>6} {'us/iter':>8} {'iters':>6} {'status':<9}")
    med = {}
    for c in cases:
        us = statistics.median(r[0] for r in c["runs"])
        med[(c["name"], c["method"])] = us
        print(f"{c['label']:<24} {c['method']:<9} {c['nq']:>3} {c['pairs']:>5} {c['covers']:>6} {us:>8.0f} "
              f"{c['runs'][0][1]:>6} {c['runs'][0][2]:<9}")
    for m in methods:
        runs = {c["name"]: c["runs"] for c in cases if c["method"] == m}
        for base, label in (("ur5_box", "UR5"), ("paper_task1", "Denso")):
            ratios = [p[0] / b[0] for p, b in zip(runs["panda_box"], runs[base]) if b[0] > 0]
            print(f"{m}: Panda (7) / {label} (6) per iteration: x{statistics.median(ratios):.2f} "
                  "(median of per-run ratios; 7/6 = x1.17)")
    print(f"wall {time.perf_counter() - t0:.1f} s")
    return 0


# ----------------------------------------------------------------------
def mbm_main(argv: list[str] | None = None) -> int:
    from vfplan_pin.cli.bench import main as bench_main

    return bench_main(["mbm", *(argv or [])])


def soak_main(argv: list[str] | None = None) -> int:
    """Random problems for every shipped robot and method, checked independently (vfplan_pin/soak.py)."""
    import argparse
    import json

    from vfplan_pin.bench.soak import ROBOTS, soak

    ap = argparse.ArgumentParser(prog="python -m benchmarks soak", description=soak_main.__doc__)
    ap.add_argument("--per-robot", type=int, default=1000)
    ap.add_argument("--robots", default=",".join(ROBOTS))
    ap.add_argument("--methods", default="vf,vf-exact,hybrid,ompl")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    out = soak(robots=tuple(args.robots.split(",")), methods=tuple(args.methods.split(",")),
               per_robot=args.per_robot, seed0=args.seed)
    print(f"{out['runs']} runs, {len(out['violations'])} violations (NaN/inf, budget, false collision-free, "
          "timed limits)")
    for key, counts in out["status_counts"].items():
        print(f"  {key:<24} " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    for v in out["violations"][:20]:
        print("  VIOLATION", v)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=1)
    return 0 if not out["violations"] else 1


COMMANDS = {
    "iteration": SCRIPTS["iteration"][1],
    "paper": "the paper's Tasks 1 and 2 beside the paper's numbers",
    "dof": "per-iteration cost against the DOF (UR5 and Denso, 6, against the Panda, 7)",
    "mbm": "MotionBenchMaker: every method, re-checked with Coal (= vfplan bench mbm)",
    "arena": "fraction solved against the time budget from mbm results, PNG (= vfplan bench arena)",
    "points": SCRIPTS["points"][1],
    "timing": SCRIPTS["timing"][1],
    "ompl": SCRIPTS["ompl"][1],
    "collision": SCRIPTS["collision"][1],
    "dynamic": SCRIPTS["dynamic"][1],
    "startup": SCRIPTS["startup"][1],
    "qp": SCRIPTS["qp"][1],
    "safety": SCRIPTS["safety"][1],
    "tune": SCRIPTS["tune"][1],
    "soak": "random problems, every robot and method, independent dense checks",
}


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in COMMANDS:
        print("usage: python -m benchmarks {" + ",".join(COMMANDS) + "} [options]\n", file=sys.stderr)
        for k, v in COMMANDS.items():
            print(f"  {k:<10} {v}", file=sys.stderr)
        if argv and argv[0] not in ("-h", "--help"):
            print(f"\npython -m benchmarks: error: unknown benchmark {argv[0]!r}", file=sys.stderr)
            return 2
        return 0 if argv else 2
    cmd, rest = argv[0], argv[1:]
    if cmd == "paper":
        return paper_main(rest)
    if cmd == "dof":
        return dof_main(rest)
    if cmd == "mbm":
        return mbm_main(rest)
    if cmd == "arena":
        from vfplan_pin.cli.bench import main as bench_main

        return bench_main(["arena", *rest])
    if cmd == "soak":
        return soak_main(rest)
    mod = importlib.import_module(f"benchmarks.{SCRIPTS[cmd][0]}")
    return int(mod.main(rest) or 0)


if __name__ == "__main__":
    try:
        from vfplan_pin.adapters.ompl import silence_leak_warnings

        silence_leak_warnings()
    except ImportError:
        pass
    sys.exit(main())
