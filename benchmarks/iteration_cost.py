"""Cost of one planner iteration on the paper's Task 1, and how it grows with point-cloud size.

Run from the repository root (no ``PYTHONPATH`` needed)::

    .venv/bin/python benchmarks/iteration_cost.py            # full run, about 1-2 min
    .venv/bin/python benchmarks/iteration_cost.py --quick    # 3 repeats, clouds up to 1e4 points
    .venv/bin/python benchmarks/iteration_cost.py --json results/iteration_cost.json

Cases, all on ``scenarios/paper_task1.yaml`` (Denso VS-6556):

* ``task1 paper``: the scenario as shipped (diagonal inertia I of eq (15));
* ``task1 rigid_body``: the same with Pinocchio's M(q) as inertia;
* ``cloud N=...``: paper mode, the partition plate replaced by N points sampled
  uniformly (seeded) on its two big faces (x = 0.46 m and 0.47 m) outside the
  two holes; the bench box is kept.  The exact checker sees the cloud as a Coal
  octree of 5 mm voxels, so these plans may end differently from the solid plate.

What is measured, per run:

* ``iteration``: :attr:`PlanResult.time_per_iteration_us`, the median wall time
  of one loop iteration (kinematics, forces, torques, dynamics step and the
  in-loop Coal collision test; not the exact clearance pass after the loop).
* ``floor``: the Pinocchio work of one iteration alone, at the same states
  (:meth:`Kinematics.floor`: ``computeJointJacobians`` and reading ``data.J``
  and the placements the forces need); the target is ``iteration`` at most
  10x ``floor``, per run;
* ``forces+torques``, ``dynamics``, ``collision``: the loop replayed with the
  engine's pieces at the same states: ``Kinematics.state`` + ``ForceAssembly.step``
  (kinematics + eqs (1)-(4), (10)-(14), (24) + eq (21)),
  :meth:`SpringDamperDynamics.step` (eq (15)) and
  :meth:`CollisionChecker.in_collision`, each timed alone; medians over the steps.

Every case is run ``--repeats`` times, interleaved (case A, B, C, A, B, C, ...),
so that machine noise hits all cases alike.  The table shows the median of the
per-run medians, and ratios are formed within each run and then their median
taken.  Everything runs on one thread (BLAS/OpenMP threads are set to 1).
"""

from __future__ import annotations

import os

# One core: keep BLAS / OpenMP single-threaded (must be set before numpy is imported).
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import gc  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # works without the editable install too
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from vfplan_pin import ObstacleSpec, Pose, build_problem, load_scenario, make_planner  # noqa: E402
from vfplan_pin.engine.eq15_dynamics import SpringDamperDynamics  # noqa: E402

TASK1 = ROOT / "scenarios" / "paper_task1.yaml"

#: The paper's reported cost: "approximately 0.1 sec per iteration" (MATLAB 7.1,
#: Pentium 4 2.8 GHz; Task 1: 16 s in 164 iterations).
PAPER_US_PER_ITERATION = 100_000.0
#: The target: one iteration (forces, torques, dynamics and the in-loop collision test) at most this many
#: times the kinematic floor measured in the same run (:meth:`vfplan_pin.forces.base.Kinematics.floor`:
#: ``computeJointJacobians`` and reading ``data.J`` and the placements the forces need).
TARGET_FLOOR_RATIO = 10.0

FULL_SIZES = (100, 1_000, 10_000, 100_000)
QUICK_SIZES = (100, 1_000, 10_000)

# Task 1 partition plate: 0.01 x 0.9 x 0.8 m centred at (0.465, 0, 0.4);
# holes 0.22 x 0.22 centred at y = 0, z = 0.5 and z = 0.2.
PLATE_FACES_X = (0.46, 0.47)
PLATE_Y = (-0.45, 0.45)
PLATE_Z = (0.0, 0.8)
HOLES_YZ = (((0.0, 0.5), (0.22, 0.22)), ((0.0, 0.2), (0.22, 0.22)))


# ----------------------------------------------------------------------------
def plate_face_points(n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` points uniform on the plate's two big faces, outside the holes, shape (n, 3) [m]."""
    chunks, have = [], 0
    while have < n:
        m = 2 * (n - have) + 16
        y = rng.uniform(*PLATE_Y, m)
        z = rng.uniform(*PLATE_Z, m)
        in_hole = np.zeros(m, dtype=bool)
        for (cy, cz), (w, h) in HOLES_YZ:
            in_hole |= (np.abs(y - cy) < w / 2) & (np.abs(z - cz) < h / 2)
        y, z = y[~in_hole], z[~in_hole]
        x = np.where(rng.random(len(y)) < 0.5, *PLATE_FACES_X)  # both faces have the same area
        chunks.append(np.column_stack([x, y, z]))
        have += len(y)
    return np.vstack(chunks)[:n]


def with_mode(sc, mode: str):
    dyn = dataclasses.replace(sc.planner.dynamics, mode=mode)
    return dataclasses.replace(sc, planner=sc.planner.replace(dynamics=dyn))


def with_cloud(sc, cloud_file: Path, max_iterations: int | None):
    obstacles = tuple(o for o in sc.obstacles if o.name != "partition")
    obstacles += (ObstacleSpec(name="cloud", type="points", file=str(cloud_file), pose=Pose()),)
    planner = sc.planner
    if max_iterations is not None:
        planner = planner.replace(termination=dataclasses.replace(planner.termination, max_iterations=max_iterations))
    return dataclasses.replace(sc, name=f"{sc.name}_cloud", obstacles=obstacles, planner=planner)


@dataclasses.dataclass
class Case:
    label: str
    problem: object
    planner: object
    n_points: int | None = None
    runs: list[dict] = dataclasses.field(default_factory=list)


def replay_pieces(case: Case, res, states: list | None = None) -> dict:
    """Replay the plan with the public pieces and time each one alone, per step [us].

    When ``states`` is a list, the replayed ``(q, v, target)`` of every step are appended to it.
    """
    pb, pl = case.problem, case.planner
    robot = pb.robot
    dyn = SpringDamperDynamics(robot.model, pl.config.dynamics, pb.start, robot.lower, robot.upper)
    goals = [np.asarray(t.position, float) for t in pb.targets]
    q = np.array(pb.start, dtype=float)
    v = np.zeros(robot.nq)
    t_forces, t_dyn, t_coll = [], [], []
    deviation = 0.0
    clock = time.perf_counter
    for k in range(res.iterations):
        ti = min(sum(1 for s in res.target_steps if s <= k), len(goals) - 1)
        t0 = clock()
        step = pl.engine.assembly.step(pl.engine.kinematics.state(pl.engine.data, q, v), goals[ti])
        t1 = clock()
        if states is not None:
            states.append((q, v, goals[ti]))
        q, v = dyn.step(q, v, step.tau)
        t2 = clock()
        pl.checker.in_collision(q)
        t3 = clock()
        t_forces.append(t1 - t0)
        t_dyn.append(t2 - t1)
        t_coll.append(t3 - t2)
        deviation = max(deviation, float(np.max(np.abs(q - res.path[k + 1]))))

    def med(xs: list[float]) -> float:
        return float(np.median(xs)) * 1e6 if xs else math.nan

    return {"forces_us": med(t_forces), "dynamics_us": med(t_dyn), "collision_us": med(t_coll),
            "replay_max_deviation_rad": deviation}


def time_at_states(case: Case, states: list) -> dict:
    """The forces (state + assembly step) and in_collision of ``case`` at given states (another case's path) [us]."""
    pl = case.planner
    clock = time.perf_counter
    t_forces, t_coll = [], []
    eng = pl.engine
    for q, v, target in states:
        t0 = clock()
        eng.assembly.step(eng.kinematics.state(eng.data, q, v), target)
        t1 = clock()
        pl.checker.in_collision(q)
        t2 = clock()
        t_forces.append(t1 - t0)
        t_coll.append(t2 - t1)
    return {"forces_at_ref_us": float(np.median(t_forces)) * 1e6, "collision_at_ref_us": float(np.median(t_coll)) * 1e6}


def kinematic_floor(case: Case, path: np.ndarray) -> float:
    """Median time [us] of the Pinocchio work alone at the states of ``path``: the floor of an iteration.

    ``Kinematics._floor``: the public :meth:`~vfplan_pin.forces.base.Kinematics.floor` less its argument
    check, as the loop calls it.
    """
    kin = case.planner.engine.kinematics
    data = case.planner.robot.model.createData()
    clock = time.perf_counter
    ts = []
    for q in path:
        t0 = clock()
        kin._floor(data, q)
        ts.append(clock() - t0)
    return float(np.median(ts)) * 1e6


def uncompiled_iteration_us(repeats: int) -> float:
    """Time per iteration of Task 1 with the same kernels uncompiled (``VFPLAN_JIT=0``), in a subprocess [us]."""
    import subprocess

    code = (f"import statistics; from vfplan_pin import build_problem, load_scenario, make_planner; "
            f"pb = build_problem(load_scenario({str(TASK1)!r})); pl = make_planner(pb); pl.plan(pb.start, pb.targets); "
            f"print(statistics.median(pl.plan(pb.start, pb.targets).time_per_iteration_us for _ in range({repeats})))")
    env = dict(os.environ, VFPLAN_JIT="0")
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=ROOT, capture_output=True, text=True, timeout=600)
    if out.returncode != 0:
        return math.nan
    return float(out.stdout.strip().splitlines()[-1])


def run_once(case: Case, ref_states: list | None = None, record: list | None = None) -> dict:
    """One plan of ``case``, then the replay; ``ref_states``: also time at these states."""
    pb, pl = case.problem, case.planner
    gc.collect()
    res = pl.plan(pb.start, pb.targets)
    out = {"iteration_us": res.time_per_iteration_us, "iterations": int(res.iterations),
           "status": str(res.status), "compute_time_s": res.compute_time_s, "check_time_s": res.check_time_s,
           "min_clearance_m": res.min_clearance_m}
    gc.collect()
    out["floor_us"] = kinematic_floor(case, res.path)
    out.update(replay_pieces(case, res, record))
    if ref_states is not None:
        gc.collect()
        out.update(time_at_states(case, ref_states))
    return out


def median(xs) -> float:
    xs = [x for x in xs if not math.isnan(x)]
    return float(np.median(xs)) if xs else math.nan


def summarise(cases: list[Case]) -> dict:
    base = cases[0]  # task1 paper
    n_rep = len(base.runs)
    rows = {}
    for c in cases:
        it = [r["iteration_us"] for r in c.runs]
        fo = [r["forces_us"] for r in c.runs]
        if c is base:  # its own path is the reference
            for r in c.runs:
                r["forces_at_ref_us"], r["collision_at_ref_us"] = r["forces_us"], r["collision_us"]
        rows[c.label] = {
            "n_points": c.n_points,
            "iteration_us": median(it),
            "iteration_spread_pct": 100.0 * (max(it) - min(it)) / median(it) if median(it) > 0 else math.nan,
            "forces_us": median(fo),
            "dynamics_us": median([r["dynamics_us"] for r in c.runs]),
            "collision_us": median([r["collision_us"] for r in c.runs]),
            "forces_at_ref_us": median([r.get("forces_at_ref_us", math.nan) for r in c.runs]),
            "collision_at_ref_us": median([r.get("collision_at_ref_us", math.nan) for r in c.runs]),
            # ratios within each run, then the median over runs
            "iteration_ratio": median([c.runs[i]["iteration_us"] / base.runs[i]["iteration_us"] for i in range(n_rep)]),
            "floor_us": median([r["floor_us"] for r in c.runs]),
            "floor_ratio": median([r["iteration_us"] / r["floor_us"] for r in c.runs]),
            "engine_floor_ratio": median([(r["forces_us"] + r["dynamics_us"]) / r["floor_us"] for r in c.runs]),
            "forces_ratio": median([c.runs[i]["forces_us"] / base.runs[i]["forces_us"] for i in range(n_rep)]),
            "forces_at_ref_ratio": median([c.runs[i].get("forces_at_ref_us", math.nan) / base.runs[i]["forces_us"]
                                           for i in range(n_rep)]),
            "collision_at_ref_ratio": median([c.runs[i].get("collision_at_ref_us", math.nan)
                                              / base.runs[i]["collision_us"] for i in range(n_rep)]),
            "iterations": sorted({r["iterations"] for r in c.runs}),
            "status": sorted({r["status"] for r in c.runs}),
            "min_clearance_mm": 1000.0 * median([r["min_clearance_m"] for r in c.runs]),
            "replay_max_deviation_rad": max(r["replay_max_deviation_rad"] for r in c.runs),
            "per_run": c.runs,
        }
    return rows


def growth_exponent(rows: dict, key: str) -> float | None:
    pts = [(r["n_points"], r[key]) for r in rows.values() if r["n_points"]]
    if len(pts) < 2:
        return None
    x = np.log10([p[0] for p in pts])
    y = np.log10([p[1] for p in pts])
    return float(np.polyfit(x, y, 1)[0])


def print_table(rows: dict, repeats: int) -> None:
    head = (f"{'case':<17} {'iteration':>9} {'+-%':>4} {'x paper':>7} {'floor':>6} {'x floor':>7} "
            f"{'forces+torques':>14} {'x paper':>7} {'dynamics':>8} {'collision':>9} {'iters':>5}  status")
    print(f"Each case on its own plan. Median of {repeats} per-run medians [us per iteration]; "
          f"'x paper' = ratio to the task1 paper row in the same run")
    print(head)
    print("-" * len(head))
    for label, r in rows.items():
        iters = "/".join(str(i) for i in r["iterations"])
        status = "/".join(r["status"])
        print(f"{label:<17} {r['iteration_us']:9.1f} {r['iteration_spread_pct'] / 2:4.0f} {r['iteration_ratio']:7.2f} "
              f"{r['floor_us']:6.1f} {r['floor_ratio']:7.1f} {r['forces_us']:14.1f} {r['forces_ratio']:7.2f} "
              f"{r['dynamics_us']:8.1f} {r['collision_us']:9.1f} "
              f"{iters:>5}  {status}")
    print("+-%: half the range of the per-run medians.  floor: the Pinocchio work of one iteration alone "
          "(computeJointJacobians, data.J and the placements the forces need), at the same states; x floor: "
          "iteration / floor, per run.  forces+torques, dynamics, collision: the same steps replayed with "
          "Kinematics.state + ForceAssembly.step, SpringDamperDynamics.step, in_collision, each timed alone.")


def print_growth_table(rows: dict, n_states: int) -> None:
    clouds = [(label, r) for label, r in rows.items() if r["n_points"]]
    if not clouds:
        return
    p = rows["task1 paper"]
    head = f"{'obstacle':<17} {'points':>7} {'forces+torques':>14} {'x plate':>7} {'collision':>9} {'x plate':>7}"
    print(f"Growth with the cloud size, at the same {n_states} states (the task1 paper path) [us per step]")
    print(head)
    print("-" * len(head))
    print(f"{'solid plate':<17} {'-':>7} {p['forces_us']:14.1f} {1.0:7.2f} {p['collision_us']:9.1f} {1.0:7.2f}")
    for label, r in clouds:
        print(f"{label:<17} {r['n_points']:7d} {r['forces_at_ref_us']:14.1f} {r['forces_at_ref_ratio']:7.2f} "
              f"{r['collision_at_ref_us']:9.1f} {r['collision_at_ref_ratio']:7.2f}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=None, help="runs per case (default 7, --quick 3)")
    ap.add_argument("--quick", action="store_true", help="3 repeats, clouds of 1e2..1e4 points")
    ap.add_argument("--sizes", type=int, nargs="+", default=None, help="cloud sizes (default 1e2 1e3 1e4 1e5)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the point clouds (default 0)")
    ap.add_argument("--cloud-max-iterations", type=int, default=None,
                    help="iteration cap of the cloud plans (default: the scenario's)")
    ap.add_argument("--cpu", type=int, default=None, help="pin the process to this CPU (Linux)")
    ap.add_argument("--json", type=Path, default=None, metavar="PATH", help="also write the numbers here")
    ap.add_argument("--skip-uncompiled", action="store_true", help="do not time the uncompiled kernels")
    args = ap.parse_args(argv)
    repeats = args.repeats if args.repeats is not None else (3 if args.quick else 7)
    if repeats < 1:
        ap.error("--repeats: expected at least 1")
    sizes = tuple(sorted(set(args.sizes))) if args.sizes else (QUICK_SIZES if args.quick else FULL_SIZES)
    if any(n < 1 for n in sizes):
        ap.error("--sizes: expected positive point counts")
    if args.cpu is not None:
        os.sched_setaffinity(0, {args.cpu})

    t_wall = time.perf_counter()
    sc = load_scenario(TASK1)
    with tempfile.TemporaryDirectory(prefix="vfplan_bench_") as tmp:
        cases = []
        for mode in ("paper", "rigid_body"):
            pb = build_problem(with_mode(sc, mode))
            cases.append(Case(f"task1 {mode}", pb, make_planner(pb)))
        # the exact-distance baseline (same attraction and dynamics, Coal witness points)
        pb = build_problem(dataclasses.replace(sc, planner=sc.planner.replace(method="vf-exact")))
        cases.append(Case("task1 vf-exact", pb, make_planner(pb)))
        for n in sizes:
            f = Path(tmp) / f"plate_cloud_{n}.npy"
            # one generator per size: a cloud does not depend on which other sizes are run
            np.save(f, plate_face_points(n, np.random.default_rng([args.seed, n])))
            pb = build_problem(with_cloud(sc, f, args.cloud_max_iterations))
            cases.append(Case(f"cloud N={_count_label(n)}", pb, make_planner(pb), n_points=n))

        # the states of the Task 1 (paper mode, solid plate) path: every cloud is also timed at these
        ref_states: list = []
        for c in cases:  # warm-up (imports, caches, first-call allocations); not recorded
            run_once(c, record=ref_states if c is cases[0] else None)
        for _ in range(repeats):
            for c in cases:
                c.runs.append(run_once(c, ref_states if c.n_points else None))
    rows = summarise(cases)
    wall = time.perf_counter() - t_wall

    print(f"vfplan-pin iteration cost: {TASK1.relative_to(ROOT)}, {cases[0].problem.robot.name}, "
          f"cloud seed {args.seed}, cloud rows in paper mode with the plate replaced by points")
    print()
    print_table(rows, repeats)
    print()
    print_growth_table(rows, len(ref_states))
    print()
    p, rb = rows["task1 paper"], rows["task1 rigid_body"]
    print(f"rigid_body / paper (same run): iteration x{rb['iteration_ratio']:.2f}, "
          f"forces+torques x{rb['forces_ratio']:.2f} (on its own path), "
          f"dynamics step {rb['dynamics_us']:.1f} vs {p['dynamics_us']:.1f} us")
    ve = rows.get("task1 vf-exact")
    if ve:
        print(f"vf-exact / vf (same run): iteration x{ve['iteration_ratio']:.2f} ({ve['iteration_us']:.1f} vs "
              f"{p['iteration_us']:.1f} us), forces+torques x{ve['forces_ratio']:.2f}")
    g_fo, g_co = growth_exponent(rows, "forces_at_ref_us"), growth_exponent(rows, "collision_at_ref_us")
    if g_fo is not None:
        print(f"cloud growth {_count_label(min(sizes))}..{_count_label(max(sizes))} points, same states (log-log fit): "
              f"forces+torques ~ N^{g_fo:.2f}, collision ~ N^{g_co:.2f}")
    def verdict(r):
        return "met" if r["floor_ratio"] <= TARGET_FLOOR_RATIO else "NOT met"

    print(f"target: an iteration <= {TARGET_FLOOR_RATIO:.0f}x the kinematic floor (same run) -> task1 paper "
          f"{p['iteration_us']:.1f} us = {p['floor_ratio']:.1f}x {p['floor_us']:.1f} us ({verdict(p)}); "
          f"task1 rigid_body {rb['floor_ratio']:.1f}x ({verdict(rb)}); without the in-loop collision test "
          f"(forces, torques, dynamics) {p['engine_floor_ratio']:.1f}x")
    if not args.skip_uncompiled:
        unc = uncompiled_iteration_us(3)
        print(f"the same kernels uncompiled (VFPLAN_JIT=0, subprocess): task1 paper {unc:.1f} us per iteration "
              f"= {unc / p['iteration_us']:.1f}x the compiled ones")
    print(f"paper: ~{PAPER_US_PER_ITERATION:,.0f} us per iteration (0.1 s, MATLAB 7.1 on a Pentium 4 2.8 GHz) "
          f"-> task1 paper is {PAPER_US_PER_ITERATION / p['iteration_us']:,.0f}x faster (other machine and language)")
    dev = max(r["replay_max_deviation_rad"] for r in rows.values())
    if dev > 1e-9:
        print(f"warning: the replay of the public pieces drifted from the planned path by {dev:.2e} rad")
    print(f"wall time {wall:.0f} s")

    if args.json is not None:
        doc = {
            "benchmark": "iteration_cost",
            "scenario": str(TASK1.relative_to(ROOT)),
            "repeats": repeats,
            "sizes": list(sizes),
            "seed": args.seed,
            "target_floor_ratio": TARGET_FLOOR_RATIO,
            "paper_us_per_iteration": PAPER_US_PER_ITERATION,
            "environment": {
                "python": platform.python_version(),
                "platform": platform.platform(),
                "processor": platform.processor(),
                "cpus": os.cpu_count(),
                "numpy": np.__version__,
                "pinocchio": _version("pin"),
                "coal": _version("coal"),
                "scipy": _version("scipy"),
            },
            "wall_time_s": wall,
            "reference_states": len(ref_states),
            "growth_exponent": {"forces_at_ref": g_fo, "collision_at_ref": g_co},
            "cases": rows,
        }
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(_finite(doc), indent=2, allow_nan=False) + "\n")
        print(f"wrote {args.json}")
    return 0


def _finite(x):
    """``x`` with every NaN or infinity replaced by ``None`` (strict JSON)."""
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _count_label(n: int) -> str:
    k = round(math.log10(n))
    return f"1e{k}" if 10**k == n else str(n)


def _version(dist: str) -> str | None:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(dist)
    except PackageNotFoundError:
        return None


if __name__ == "__main__":
    sys.exit(main())
