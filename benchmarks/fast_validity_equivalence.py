"""The sphere filter against Coal on at least 100,000 states per robot: every proven answer must be Coal's.

Run from the repository root (not a timing run; about 10 minutes on 2 cores)::

    .venv/bin/python benchmarks/fast_validity_equivalence.py --out benchmarks/results/fast_validity_equivalence.txt

Robots and states:

* ``denso_vs6556`` (the paper's Task 1 scene: a plate with holes and the bench), ``ur5`` and ``panda``
  (their shipped box scenes): seeded uniform states within the joint limits;
* ``mbm_panda`` and ``mbm_ur5`` (MotionBenchMaker): on ``--problems`` problems of every family, the
  states OMPL's validity checker is asked about while RRTConnect plans the problem (seeded, Coal-only
  run, up to ``--planner-states`` per problem), then seeded uniform states up to ``--states``.

Every state is classified (:meth:`FastValidity.classify_many`) and compared with
:meth:`CollisionChecker.in_collision`: at margin 0 all of them, and again at ``--margin`` [m] a
tenth of them.  A disagreement is a state the spheres call free that Coal finds in collision, or the
other way round; the exact answers (:meth:`FastValidity.in_collision`) then differ too.

A state the spheres prove in collision (an inner sphere inside the link's hull penetrates an obstacle)
while Coal's boolean query says free is checked again with Coal's own signed distance
(:meth:`CollisionChecker.clearance`): when that finds the penetration too, Coal's boolean query was
wrong (``coal false neg``; Coal 3.0.3's ``collide`` of a convex hull and a box without contact
computation misses some deep penetrations that ``collide`` with contacts, or with the shapes swapped,
finds) and it is counted apart.  Exit code 1 on any other disagreement.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402


def _planner_states(problem, goal, seed: int, n: int) -> np.ndarray:
    from vfplan_pin.adapters.ompl import plan_global
    from vfplan_pin.adapters.ompl.space import CoalValidityChecker

    seen: list[np.ndarray] = []
    real = CoalValidityChecker.is_valid

    def recording(self, q):
        if len(seen) < n:
            seen.append(np.array(q, float))
        return real(self, q)

    CoalValidityChecker.is_valid = recording  # type: ignore[method-assign]
    try:
        plan_global(problem.robot, problem.obstacles, problem.start, goal, seed=seed, iterations=20_000,
                    time_limit=60.0, checker=problem.checker, validity="coal")
    finally:
        CoalValidityChecker.is_valid = real  # type: ignore[method-assign]
    return np.array(seen).reshape(-1, problem.robot.nq)


def _compare(fv, chk, Q: np.ndarray, margin: float) -> dict:
    from vfplan_pin.model import sphere_kernels as sk

    st = fv.classify_many(Q, margin)
    ref = np.array([chk.in_collision(q, margin) for q in Q])
    hit_free = np.flatnonzero((st == sk.INVALID) & ~ref)
    confirmed = [k for k in hit_free.tolist() if chk.clearance(Q[k]).distance < 0.0]
    for k in confirmed:
        print(f"  Coal's boolean query says free, its signed distance {chk.clearance(Q[k]).distance * 1e3:.2f} mm: "
              f"q = {Q[k].tolist()}", flush=True)
    return {"states": len(Q), "free_but_coal_hits": int(np.sum((st == sk.VALID) & ref)),
            "hit_but_coal_free": int(len(hit_free) - len(confirmed)), "coal_false_negative": len(confirmed),
            "valid": int(np.sum(st == sk.VALID)), "invalid": int(np.sum(st == sk.INVALID)),
            "undecided": int(np.sum(st == sk.UNDECIDED)), "coal_collisions": int(ref.sum())}


def _add(total: dict, part: dict) -> None:
    for k, v in part.items():
        total[k] = total.get(k, 0) + v


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robots", default="denso_vs6556,ur5,panda,mbm_panda,mbm_ur5")
    ap.add_argument("--states", type=int, default=100_000, help="states per robot at margin 0 (default 100000)")
    ap.add_argument("--problems", type=int, default=2, help="MotionBenchMaker problems per family (default 2)")
    ap.add_argument("--planner-states", type=int, default=4000, help="recorded planner states per problem")
    ap.add_argument("--margin", type=float, default=0.01, help="the second comparison's margin [m]")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=None, help="also write the table here")
    args = ap.parse_args(argv)

    from vfplan_pin import build_problem, load_scenario
    from vfplan_pin.model.fast_validity import fast_validity

    scenes = {"denso_vs6556": "paper_task1", "ur5": "ur5_box", "panda": "panda_box"}
    lines = [f"sphere filter vs Coal: states per robot (margin 0), and a tenth again at margin {args.margin} m; "
             "a disagreement is a proven answer Coal contradicts"]
    head = (f"{'robot':<14} {'source':<34} {'states':>8} {'margin':>6} {'valid':>7} {'invalid':>7} {'undecided':>9} "
            f"{'disagree':>8} {'coal false neg':>14}")
    lines += [head, "-" * len(head)]
    print("\n".join(lines), flush=True)
    bad = fneg = 0
    t0 = time.perf_counter()
    for robot in args.robots.split(","):
        rng = np.random.default_rng(args.seed)
        parts: list[tuple[str, object, object, np.ndarray]] = []
        if robot in scenes:
            problem = build_problem(load_scenario(ROOT / "scenarios" / f"{scenes[robot]}.yaml"))
            r = problem.robot
            parts.append((f"{scenes[robot]}: uniform", fast_validity(problem.checker), problem.checker,
                          rng.uniform(r.lower, r.upper, (args.states, r.nq))))
        else:
            from vfplan_pin.bench.mbm import load_mbm_problem, problem_seed
            from vfplan_pin.io.moveit import problem_archive

            name = robot[4:]
            arch = problem_archive(name, None)
            n = 0
            last = None
            for fam in arch.families():
                for i in arch.indices(fam)[:args.problems]:
                    problem, goal, validity, chk = load_mbm_problem(name, fam, i)
                    if not validity["valid"]:
                        continue
                    Q = _planner_states(problem, goal, problem_seed(args.seed, name, fam, i), args.planner_states)
                    parts.append((f"{fam} {i}: planner", fast_validity(chk), chk, Q))
                    n += len(Q)
                    last = (problem, chk)
            assert last is not None
            problem, chk = last
            r = problem.robot
            parts.append(("uniform (last problem's scene)", fast_validity(chk), chk,
                          rng.uniform(r.lower, r.upper, (max(args.states - n, 0), r.nq))))
        total: dict = {}
        total_m: dict = {}
        for label, fv, chk, Q in parts:
            if len(Q) == 0:
                continue
            res = _compare(fv, chk, Q, 0.0)
            _add(total, res)
            res_m = _compare(fv, chk, Q[::10], args.margin)
            _add(total_m, res_m)
            for m, rr in ((0.0, res), (args.margin, res_m)):
                dis = rr["free_but_coal_hits"] + rr["hit_but_coal_free"]
                bad += dis
                fneg += rr["coal_false_negative"]
                line = (f"{robot:<14} {label[:34]:<34} {rr['states']:>8} {m:>6g} {rr['valid']:>7} {rr['invalid']:>7} "
                        f"{rr['undecided']:>9} {dis:>8} {rr['coal_false_negative']:>14}")
                lines.append(line)
                print(line, flush=True)
        for m, rr in ((0.0, total), (args.margin, total_m)):
            dis = rr["free_but_coal_hits"] + rr["hit_but_coal_free"]
            line = (f"{robot:<14} {'TOTAL':<34} {rr['states']:>8} {m:>6g} {rr['valid']:>7} {rr['invalid']:>7} "
                    f"{rr['undecided']:>9} {dis:>8} {rr['coal_false_negative']:>14}")
            lines.append(line)
            print(line, flush=True)
    lines.append(f"disagreements in all: {bad}; Coal false negatives (its own signed distance finds the penetration "
                 f"the boolean query misses): {fneg} ({time.perf_counter() - t0:.0f} s)")
    print(lines[-1])
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text("\n".join(lines) + "\n")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
