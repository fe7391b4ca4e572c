"""OMPL benchmark of RRTConnect against the virtual-force planner on the paper's Task 1.

    python examples/ompl_pipeline.py [--out DIR] [--runs 3] [--time 2.0] [--seed 0]

1. Loads ``scenarios/paper_task1.yaml`` (Denso VS-6556, the partition plate).
2. Turns its Cartesian target into a collision-free goal configuration (IK,
   the solution nearest to the start with >= 10 mm clearance).
3. Runs an ``ompl.tools.Benchmark``: ``og.RRTConnect`` and
   ``vfplan_pin.adapters.ompl.VirtualForceOMPLPlanner`` on the same ``SimpleSetup``
   (Coal validity checker, motion checks every 0.01 rad), ``--runs`` runs of
   at most ``--time`` seconds each, OMPL's path simplification on.  After each
   run the (simplified) solution is checked densely with Coal, every 0.0025
   rad (4x finer than the motion checks, OMPL's "strict" density); the results
   become two extra columns of the database's ``runs`` table:
   ``coal_min_clearance`` [m] and ``coal_collision_free``.  A ``coal ok``
   below 1 is OMPL's simplifier at work: shortcuts pulled tight against the
   plate pass OMPL's 0.01 rad motion checks and still penetrate by ~0.1 mm
   (measured for the VF planner's paths, which OMPL simplifies too).
4. Writes OMPL's log (``DIR/benchmark.log``) and converts it to SQLite
   (``DIR/benchmark.db``) with the ``ompl_benchmark_statistics`` functions
   shipped in the ompl package (``ompl.tools.readBenchmarkLog`` and
   ``computeViews``; no network), then prints a per-planner summary.

``DIR`` defaults to a new temporary folder, printed at the end.  Randomness is
seeded (OMPL's global seed; the IK restarts).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sqlite3
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help="output folder (default: a new temporary folder)")
    ap.add_argument("--runs", type=int, default=3, help="runs per planner (default 3)")
    ap.add_argument("--time", type=float, default=2.0, help="time limit per run [s] (default 2)")
    ap.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    ap.add_argument("--scenario", type=Path, default=REPO / "scenarios" / "paper_task1.yaml")
    args = ap.parse_args(argv)
    if args.runs < 1 or not args.time > 0:
        ap.error("--runs must be >= 1 and --time > 0")

    from ompl import geometric as og
    from ompl import tools as ot
    from ompl import util as ou

    from vfplan_pin import build_problem, load_scenario
    from vfplan_pin.adapters import ompl as vo

    vo.silence_leak_warnings()
    ou.setLogLevel(ou.LOG_ERROR)

    out = args.out if args.out is not None else Path(tempfile.mkdtemp(prefix="vfplan_ompl_"))
    out.mkdir(parents=True, exist_ok=True)
    log_file, db_file = out / "benchmark.log", out / "benchmark.db"

    problem = build_problem(load_scenario(args.scenario))
    robot, obstacles = problem.robot, problem.obstacles
    allowed = problem.scenario.allowed_contacts
    target = problem.targets[-1].position
    goal = vo.goal_from_target(robot, obstacles, target, problem.start, seed=args.seed, margin=0.01,
                               allowed_contacts=allowed)
    print(f"scenario   {problem.scenario.name} ({robot.name}), target {target} m")
    print(f"start      {np.degrees(problem.start).round(1).tolist()} deg")
    print(f"goal (IK)  {np.degrees(goal).round(1).tolist()} deg")

    ompl_seed = vo.seed_ompl(args.seed)
    si, checker = vo.space_information(robot, obstacles, allowed, resolution=0.01)
    ss = og.SimpleSetup(si)
    ss.setStartAndGoalStates(vo.array_to_state(si, problem.start), vo.array_to_state(si, goal))

    bench = ot.Benchmark(ss, problem.scenario.name)
    bench.addExperimentParameter("robot", "VARCHAR(64)", robot.name)
    bench.addExperimentParameter("motion_check_resolution_rad", "REAL", "0.01")
    bench.addPlanner(og.RRTConnect(si))
    bench.addPlanner(vo.VirtualForceOMPLPlanner(si, robot, obstacles, problem.scenario.planner, allowed))

    coal: dict[str, list[tuple[float | None, int]]] = {}

    def post_run(planner, run) -> None:
        # OMPL may simplify a path into a grazing one: check what it stored, densely, with Coal.
        # (The bindings hand this event a copy of the run's properties, so values set on ``run``
        # never reach the log; we add them to the database ourselves below.)
        pdef = planner.getProblemDefinition()
        row: tuple[float | None, int] = (None, 0)
        if pdef.hasSolution():
            chk = vo.check_path(checker.collision, vo.path_to_array(pdef.getSolutionPath(), robot.nq),
                                vo.STRICT_RESOLUTION)
            row = (chk.min_clearance_m, int(chk.valid))
        coal.setdefault(planner.getName(), []).append(row)

    bench.setPostRunEvent(post_run)
    req = ot.Request(maxTime=float(args.time), maxMem=4096.0, runCount=int(args.runs),
                     displayProgress=False, saveConsoleOutput=False, simplify=True)
    bench.benchmark(req)
    if not bench.saveResultsToFile(str(log_file)):
        print(f"error: OMPL could not write {log_file}", file=sys.stderr)
        return 1

    if db_file.exists():
        db_file.unlink()
    with contextlib.redirect_stdout(io.StringIO()):  # the converter prints one line per planner
        ot.readBenchmarkLog(str(db_file), [str(log_file)], False)
        ot.computeViews(str(db_file), False)

    with sqlite3.connect(db_file) as con:
        con.execute("ALTER TABLE runs ADD coal_min_clearance REAL")
        con.execute("ALTER TABLE runs ADD coal_collision_free BOOLEAN")
        for pid, pname in con.execute("SELECT id, name FROM plannerConfigs").fetchall():
            mine = coal.get(pname.split("_", 1)[-1], [])
            ids = [r[0] for r in con.execute("SELECT id FROM runs WHERE plannerid = ? ORDER BY id", (pid,))]
            for rid, (clr, ok) in zip(ids, mine):
                con.execute("UPDATE runs SET coal_min_clearance = ?, coal_collision_free = ? WHERE id = ?",
                            (clr, ok, rid))
        rows = con.execute(
            "SELECT plannerConfigs.name, COUNT(*), AVG(solved), AVG(approximate_solution), AVG(time), "
            "AVG(solution_length), AVG(simplified_solution_length), MIN(coal_min_clearance), "
            "AVG(coal_collision_free) FROM runs JOIN plannerConfigs ON runs.plannerid = plannerConfigs.id "
            "GROUP BY plannerConfigs.name ORDER BY plannerConfigs.name").fetchall()
        tables = [r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")]
    print(f"benchmark  {args.runs} run(s) per planner, {args.time:g} s limit, OMPL seed {ompl_seed}")
    print(f"{'planner':<26} {'runs':>4} {'solved':>6} {'approx':>6} {'time s':>8} {'length':>7} "
          f"{'simpl.':>7} {'min clr mm':>10} {'coal ok':>7}")
    for name, n, solved, approx, t, length, slength, clr, ok in rows:
        def f(x, fmt):
            return format(x, fmt) if x is not None else "-"
        print(f"{name:<26} {n:>4} {f(solved, '6.2f')} {f(approx, '6.2f')} {f(t, '8.3f')} {f(length, '7.2f')} "
              f"{f(slength, '7.2f')} {f(None if clr is None else clr * 1000, '10.2f')} {f(ok, '7.2f')}")
    print(f"tables     {', '.join(tables)}")
    print(f"written    {log_file}")
    print(f"           {db_file}")
    print(f"output     {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
