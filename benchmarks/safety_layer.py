"""The safety layer (issue 23) on moving obstacles: vf with and without it, and NEO, in one run.

    flock /tmp/vfplan-bench.lock .venv/bin/python -m benchmarks safety [--problems 20] [--crossings 10] \\
        [--out benchmarks/results/safety] [--resume]

Two sets per robot (UR5, Panda; the bench in every scene; 250 Hz, 20 s, judged
by the same 1 kHz space-time Coal check, self-collision included):

* ``tuning``: the first ``--problems`` of the dynamic benchmark
  (:func:`vfplan_pin.bench.dynamic.make_problems`, seed 0);
* ``crossing``: ``--crossings`` hand-made crossings from the ready pose (made before the dynamic
  benchmark's own ``ready-crossing`` family, :func:`vfplan_pin.bench.dynamic.make_ready_crossings`,
  which is the one to use from now on; kept here so that the committed numbers can be made again): a box
  5-15 cm on a side at 0.1-1.0 m/s, moving horizontally across the straight
  end-effector path, timed to meet the end effector where it is halfway along its
  free run (``vf`` alone, bench only); the target 0.3-0.5 m away (seeded).

Methods (the dynamic benchmark's vf settings: its planner block, time scale 4):

* ``vf-extrapolate``: ``vfplan run`` as benchmarked so far (the field sees each moving
  obstacle 0.5 s ahead, HaltGuard on);
* ``vf+safety``: ``vf`` with the safety layer (``run_online(..., safety=SafetyParams())``);
* ``vf-extrapolate+safety``: both;
* ``vf+safety+approach``: the layer, and Er of eq (10) from the approach speed;
* ``neo``: NEO (the ``[neo]`` extra), its velocities integrated.

Writes OUT/runs.jsonl (one record per run) and OUT/summary.md (per robot and set:
success, collisions, not reached, median min clearance of the successes, median
clearance to the moving obstacle, cycle median and p99, the layer's own cost,
infeasible cycles).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from vfplan_pin.bench import dynamic as dyn
from vfplan_pin.bench.dynamic_problems import BENCH, ONLINE_PLANNER
from vfplan_pin.io.scenario import build_problem, parse_scenario

METHODS = ("vf-extrapolate", "vf+safety", "vf-extrapolate+safety", "vf+safety+approach", "neo")
#: The ready poses the crossings start from [rad] (the UR5 scenes' start; the Panda's of rtb/NEO).
READY = {"ur5": [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0],
         "panda": [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785]}


def crossings(robot_name: str, n: int, seed: int = 0) -> list[dyn.DynamicProblem]:
    """``n`` seeded crossings from the ready pose (see the module docstring)."""
    from vfplan_pin.io.robot_file import load_robot
    from vfplan_pin.methods.online import OnlineOptions, run_online
    from vfplan_pin.model.collision import CollisionChecker

    robot = load_robot(robot_name)
    q0 = np.array(READY[robot_name])
    a = robot.ee_position(q0)
    bench_only = build_problem(parse_scenario({"name": "free", "robot": robot_name, "start": READY[robot_name],
                                               "obstacles": [BENCH], "targets": [{"position": a.tolist()}]},
                                              source="<free>"))
    checker = CollisionChecker(robot, bench_only.obstacles, bench_only.scenario.allowed_contacts)
    out: list[dyn.DynamicProblem] = []
    i = 0
    while len(out) < n:
        rng = np.random.default_rng([seed, i, 23])
        i += 1
        q = q0 + rng.uniform(-0.8, 0.8, len(q0))
        b = robot.ee_position(q)
        if not (0.3 <= np.linalg.norm(b - a) <= 0.5 and b[2] >= 0.15) or checker.in_collision(q, margin=0.02):
            continue
        free_sc = {"name": "free", "robot": robot_name, "start": READY[robot_name], "obstacles": [BENCH],
                   "targets": [{"position": b.tolist(), "tolerance": 0.005}], "planner": ONLINE_PLANNER}
        free = run_online(build_problem(parse_scenario(free_sc, source="<free>")),
                          OnlineOptions(rate_hz=250.0, duration_s=10.0, time_scale=dyn.ONLINE_TIME_SCALE))
        if free.time_to_goal_s is None:
            continue
        ee = np.array([robot.ee_position(qq) for qq in free.q])
        k = int(np.argmin(np.abs(np.linalg.norm(ee - a, axis=1) - 0.5 * np.linalg.norm(b - a))))
        t_c, cross = float(free.times[k]), ee[k]
        if t_c < 0.2:
            continue
        path = (b - a) / np.linalg.norm(b - a)
        d = np.cross(path, [0.0, 0.0, 1.0])
        if np.linalg.norm(d) < 1e-6:
            d = np.array([1.0, 0.0, 0.0])
        d /= np.linalg.norm(d)
        if rng.random() < 0.5:
            d = -d
        size = rng.uniform(0.05, 0.15, 3)
        speed = float(rng.uniform(0.1, 1.0))
        cross[2] = max(cross[2], size[2] / 2 + 0.03)
        p0 = cross - d * speed * t_c
        sc = {"name": f"cross_{robot_name}_{len(out)}", "robot": robot_name, "start": READY[robot_name],
              "obstacles": [BENCH, {"name": "mover", "type": "box", "size": [float(x) for x in size],
                                        "position": [float(x) for x in p0],
                                        "motion": {"type": "linear", "velocity": [float(x) for x in d * speed]}}],
              "targets": [{"position": [float(x) for x in b], "tolerance": 0.005}], "planner": ONLINE_PLANNER}
        try:
            pb = build_problem(parse_scenario(sc, source="<crossing>"))
        except Exception:  # the start touches the box at t = 0: draw another
            continue
        ch = CollisionChecker(pb.robot, pb.obstacles, pb.scenario.allowed_contacts, self_collision=False)
        if min(dd for _, o, dd in ch.pair_distances(q0) if o == "mover") < 0.1:
            continue
        out.append(dyn.DynamicProblem(robot=robot_name, index=len(out), kind="crossing", speed=speed, scenario=sc,
                                      q_goal=[float(x) for x in q], family="hand-made crossing"))
    return out


def mover_clearance(pb, times: np.ndarray, qs: np.ndarray) -> float:
    """The least exact distance [m] between the arm and the moving obstacles over ``(times, qs)``."""
    from vfplan_pin.methods.online import space_time_check
    from vfplan_pin.model.collision import CollisionChecker
    from vfplan_pin.model.obstacles import build_obstacle
    from vfplan_pin.model.scene_motion import MovingScene

    moving = [build_obstacle(ob.spec) for ob in pb.obstacles if ob.spec.motion is not None]
    if not moving:
        return math.inf
    checker = CollisionChecker(pb.robot, moving, self_collision=False)
    scene = MovingScene(moving)
    scene.attach(checker)
    return float(space_time_check(checker, scene, times, qs).min_clearance_m)


def run(dp: dyn.DynamicProblem, method: str, duration_s: float) -> dict:
    from vfplan_pin.engine.safety import SafetyParams
    from vfplan_pin.methods.online import OnlineOptions, run_online

    pb = dp.problem()
    if method == "neo":  # as the dynamic benchmark runs it (bench/dynamic.py run_method)
        from vfplan_pin.bench.neo import run_neo

        t0 = time.perf_counter()
        nrun = run_neo(pb.robot, [ob.spec for ob in pb.obstacles], pb.start, np.asarray(pb.targets[-1].position),
                       duration_s=duration_s, tolerance=float(pb.targets[-1].tolerance),
                       allowed_contacts=pb.scenario.allowed_contacts)
        ft, fq = dyn._fine(nrun.t, nrun.q, 4)
        rec = dyn._record(pb, nrun.t, nrun.q, nrun.cycle_us * 1e-6, dyn._judge(pb, ft, fq),
                          {"infeasible_cycles": int(nrun.infeasible_cycles), "neo_status": nrun.status})
        rec.update({"robot": dp.robot, "index": dp.index, "kind": dp.kind, "speed": dp.speed,
                    "band": dyn.speed_band(dp.speed), "method": method, "wall_s": time.perf_counter() - t0,
                    "mover_clearance_m": mover_clearance(pb, ft, fq)})
        return rec
    kw: dict = {}
    ext = 0.5 if "extrapolate" in method else 0.0
    if "safety" in method:
        kw["safety"] = SafetyParams()
    if "approach" in method:
        kw["er_mode"] = "approach"
    t0 = time.perf_counter()
    r = run_online(pb, OnlineOptions(rate_hz=250.0, duration_s=duration_s, time_scale=dyn.ONLINE_TIME_SCALE,
                                     extrapolate_s=ext), **kw)
    wall = time.perf_counter() - t0
    sub = 4
    fine_t = np.arange((len(r.q) - 1) * sub + 1) * (r.period_s / sub)
    fine_q = np.array([np.interp(fine_t, r.times, r.q[:, j]) for j in range(r.q.shape[1])]).T
    rec = dyn._record(pb, r.times, r.q, r.cycle_s, r.check)
    guard = r.cost_s[:, -1] * 1e6  # the guard column: the layer's total when it is on
    rec.update({"robot": dp.robot, "index": dp.index, "kind": dp.kind, "speed": dp.speed,
                "band": dyn.speed_band(dp.speed), "method": method, "wall_s": wall,
                "mover_clearance_m": mover_clearance(pb, fine_t, fine_q),
                "layer_median_us": float(np.median(guard)), "layer_p99_us": float(np.percentile(guard, 99)),
                **({"safety": r.extra["safety"], "safety_cost_us": r.extra["safety_cost_us"]}
                   if "safety" in r.extra else {})})
    return rec


def _med(xs):
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    return float(np.median(xs)) if xs else None


def summarise(records: list[dict]) -> str:
    lines = []
    for rb in sorted({r["robot"] for r in records}):
        for kind in ("tuning", "crossing"):
            rs = [r for r in records if r["robot"] == rb and r["set"] == kind]
            if not rs:
                continue
            n = len({r["index"] for r in rs})
            neo = [r for r in rs if r["method"] == "neo"]
            neo_p99 = _med([r["cycle_p99_us"] for r in neo])
            lines += [f"### {rb}, {kind} ({n} problems)", "",
                      "| method | success | collisions | not reached | median min clearance of successes [mm] | "
                      "median clearance to the mover [mm] | cycle median / p99 [us] | p99 vs NEO | "
                      "layer median / p99 [us] | infeasible cycles |",
                      "|---|---|---|---|---|---|---|---|---|---|"]
            for m in METHODS:
                mr = [r for r in rs if r["method"] == m]
                if not mr:
                    continue
                ok = sum(r["success"] for r in mr)
                col = sum(r["collision"] for r in mr)
                nr = len(mr) - ok - col
                clr = _med([r["min_clearance_m"] * 1e3 for r in mr if r["success"]])
                mclr = _med([r["mover_clearance_m"] * 1e3 for r in mr])
                cm, cp = _med([r["cycle_median_us"] for r in mr]), _med([r["cycle_p99_us"] for r in mr])
                lm, lp = _med([r.get("layer_median_us") for r in mr]), _med([r.get("layer_p99_us") for r in mr])
                inf = sum(r.get("safety", {}).get("infeasible", 0) for r in mr)
                cyc = sum(r.get("safety", {}).get("cycles", 0) for r in mr)
                ratio = f"{cp / neo_p99:.2f}" if cp and neo_p99 else "n/a"
                lines.append(f"| {m} | {ok}/{len(mr)} | {col} | {nr} | {_f(clr)} | {_f(mclr)} | {_f(cm, 0)} / "
                             f"{_f(cp, 0)} | {ratio} | "
                             f"{'n/a' if 'safety' not in m else f'{_f(lm, 0)} / {_f(lp, 0)}'} | "
                             f"{f'{inf} of {cyc}' if 'safety' in m else 'n/a'} |")
            lines.append("")
    return "\n".join(lines)


def _f(x, prec: int = 1) -> str:
    return "n/a" if x is None else f"{x:.{prec}f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks safety", description=__doc__.split("\n\n")[0])
    ap.add_argument("--robots", default="ur5,panda")
    ap.add_argument("--problems", type=int, default=20, help="dynamic-benchmark problems per robot (default 20)")
    ap.add_argument("--crossings", type=int, default=10, help="hand-made crossings per robot (default 10)")
    ap.add_argument("--methods", default=",".join(METHODS))
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results/safety"))
    ap.add_argument("--resume", action="store_true")
    args = ap.parse_args(argv)
    methods = [m for m in args.methods.split(",") if m]
    bad = [m for m in methods if m not in METHODS]
    if bad:
        print(f"python -m benchmarks safety: error: --methods: expected methods from {', '.join(METHODS)} "
              f"(got {bad[0]!r})")
        return 2
    if "neo" in methods:
        from vfplan_pin.bench.neo import neo_available

        if not neo_available():
            print("python -m benchmarks safety: error: --methods: neo needs the [neo] extra (pip install -e '.[neo]')")
            return 2
    args.out.mkdir(parents=True, exist_ok=True)
    import subprocess

    commit = subprocess.run(["git", "describe", "--always", "--dirty"], capture_output=True, text=True,
                            cwd=Path(__file__).resolve().parent).stdout.strip()
    print(f"commit {commit}", flush=True)
    (args.out / "commit.txt").write_text(commit + "\n")
    runs = args.out / "runs.jsonl"
    records = dyn.resume_records(runs, args.resume)
    done = {(r["robot"], r["set"], r["index"], r["method"]) for r in records}
    for rb in [r for r in args.robots.split(",") if r]:
        sets = [("tuning", dyn.make_problems(rb, args.problems))]
        if args.crossings > 0:
            sets.append(("crossing", crossings(rb, args.crossings)))
        for kind, problems in sets:
            for dp in problems:
                for m in methods:
                    if (rb, kind, dp.index, m) in done:
                        continue
                    rec = run(dp, m, args.duration)
                    rec["set"] = kind
                    records.append(rec)
                    with runs.open("a") as fh:
                        fh.write(json.dumps(rec) + "\n")
                    print(f"{rb} {kind:<8} #{dp.index:<3} {dp.speed:4.2f} m/s {m:<22} "
                          f"{'ok ' if rec['success'] else 'COL' if rec['collision'] else 'nr '} "
                          f"clr {rec['min_clearance_m'] * 1e3:6.1f} mover {rec['mover_clearance_m'] * 1e3:6.1f} mm "
                          f"p99 {_f(rec['cycle_p99_us'], 0):>6} us ({rec['wall_s']:.1f} s)", flush=True)
    text = summarise(records)
    (args.out / "summary.md").write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
