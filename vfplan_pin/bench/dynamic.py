"""Seeded random dynamic problems, and the methods run on them (``python -m benchmarks dynamic``).

**Problems** (:func:`make_problems`, per robot, seeded): the robot on a
1.2 m bench; a random collision-free start and goal configuration (joints
within +-pi, the UR5's shoulder lift in [-pi, 0]; the target
is the goal's end-effector position, 5 mm tolerance), at least 0.3 m apart at
the end-effector; one moving obstacle, a box (0.08-0.2 m sides) or a capsule
(radius 0.04-0.1 m, 0.15-0.4 m long) that crosses the straight line between
the two end-effector positions:

* ``crossing`` (4 in 5): a linear motion at 0.1-1.0 m/s through a point of
  that line at a time of 0.5-2.5 s, in a random horizontal direction; it comes
  from at least 0.15 m away from the arm at t = 0 and leaves;
* ``returning`` (1 in 5): a sinusoid across the same point, amplitude
  0.25-0.45 m and a period giving a peak speed of 0.1-1.0 m/s: an obstacle that
  keeps coming back.

**Methods**, each executed at the same control rate, from the same start:

* ``vf``: :func:`~vfplan_pin.methods.online.run_online` (the planner sees the
  obstacles only as they are now), with :data:`ONLINE_PLANNER`'s constants at
  time scale :data:`ONLINE_TIME_SCALE`; ``vf-extrapolate``: the same, the field
  also seeing each moving obstacle where its present velocity takes it in
  :data:`LOOK_AHEAD_S` (sensor data only); ``vf-predict``: the same from the
  known motion (reported apart: it knows the future); ``vf-replan``:
  ``vf-extrapolate`` with the hybrid's global replanning from the current state
  when it stalls (:data:`REPLAN_STALL_S`); ``vf-paper``: the
  paper's constants at ``vfplan run``'s default time scale;
* ``plan-once``: the hybrid planner on the scene frozen at t = 0, timed
  (``blend``) and executed open loop, ignoring the motion;
* ``ompl-replan``: RRTConnect from the current commanded state to the goal
  configuration every 100 ms against the scene frozen at that time (0.09 s
  budget), the latest path followed with the same Ruckig online filter as
  ``vf`` (a carrot 0.2 rad ahead on the path, gain 1 / 0.1 s); a replanning
  cycle's time includes its planning;
* ``neo``: NEO (:mod:`vfplan_pin.bench.neo`, the ``[neo]`` extra), its joint
  velocities integrated.

**Judge**, the same for all: the robot at t against the obstacles at t, Coal's
exact signed distance with self-collision, at 1 kHz
(:func:`~vfplan_pin.methods.online.space_time_check`).  Success: the
end-effector came within the tolerance, and nothing ever touched.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vfplan_pin.engine.problem import Problem
from vfplan_pin.io.scenario import build_problem, parse_scenario

__all__ = ["DynamicProblem", "make_problems", "METHODS", "run_method", "speed_band", "summarise"]

METHODS = ("vf", "vf-extrapolate", "vf-predict", "vf-replan", "vf-paper", "plan-once", "ompl-replan", "neo")
#: The field constants of the ``vf`` methods here (the problems' ``planner`` block), and the time scale:
#: a field stronger than the pull (the paper's Kf 100 N < Katt 200 N lets the pull win outside D_min,
#: so a crossing obstacle meets an arm that is still being pulled at it).  ``vf-paper`` runs the
#: paper's constants at ``vfplan run``'s default time scale instead.
ONLINE_PLANNER = {"method": "vf", "field": {"k_f": 300.0}, "attraction": {"k_att": 100.0}}
ONLINE_TIME_SCALE = 4.0
#: How far ahead ``vf-extrapolate`` and ``vf-predict`` let the field look [s].
LOOK_AHEAD_S = 0.5
#: ``vf-replan``: ``vf-extrapolate`` with the hybrid's global replanning after this long without progress [s].
REPLAN_STALL_S = 1.5
#: Speed bands [m/s] of the report.
BANDS = ((0.1, 0.4), (0.4, 0.7), (0.7, 1.0))
BENCH = {"name": "bench", "type": "box", "size": [1.2, 1.2, 0.05], "position": [0.0, 0.0, -0.025]}


@dataclass
class DynamicProblem:
    """One seeded random dynamic problem.

    Attributes:
        robot: Robot name.
        index: Its index in the robot's set (its seed is derived from it).
        kind: ``crossing`` or ``returning``.
        speed: The obstacle's (peak) speed [m/s].
        scenario: The scenario mapping (as a scenario file would hold it).
        q_goal: The goal configuration the target came from [rad].
    """

    robot: str
    index: int
    kind: str
    speed: float
    scenario: dict
    q_goal: list[float]

    def problem(self) -> Problem:
        return build_problem(parse_scenario(self.scenario, source=f"<dynamic {self.robot} #{self.index}>"))


def speed_band(speed: float) -> str:
    for lo, hi in BANDS:
        if speed <= hi + 1e-9:
            return f"{lo:.1f}-{hi:.1f}"
    return f">{BANDS[-1][1]:.1f}"


#: Sampling ranges [rad] beyond the joint limits clipped to +-pi: the UR5's shoulder lift keeps the upper arm
#: above the bench (with +-2 pi limits, a goal across the bench is a joint-space component of its own).
SAMPLE_RANGES = {"ur5": {1: (-math.pi, 0.0)}}


def _free_configuration(robot, checker, rng: np.random.Generator, margin: float = 0.0):
    lo = np.maximum(robot.lower, -math.pi)
    hi = np.minimum(robot.upper, math.pi)
    for j, (a, b) in SAMPLE_RANGES.get(robot.name, {}).items():
        lo[j], hi[j] = max(lo[j], a), min(hi[j], b)
    for _ in range(2000):
        q = rng.uniform(lo, hi)
        ee = robot.ee_position(q)
        r = math.hypot(ee[0], ee[1])
        if ee[2] < 0.12 or not 0.3 <= r <= 0.75:
            continue
        if checker.in_collision(q, margin=margin):
            continue
        return q
    raise RuntimeError("no free configuration found")  # not reached for the shipped robots


def make_problems(robot_name: str, n: int, seed: int = 0) -> list[DynamicProblem]:
    """``n`` seeded problems for ``robot_name`` (see the module docstring); the same seed, the same problems."""
    from vfplan_pin.io.robot_file import load_robot
    from vfplan_pin.model.collision import CollisionChecker
    from vfplan_pin.model.obstacles import ObstacleSpec, Pose, build_obstacle

    robot = load_robot(robot_name)
    bench = build_obstacle(ObstacleSpec(name="bench", type="box", size=(1.2, 1.2, 0.05),
                                        pose=Pose(position=(0.0, 0.0, -0.025))))
    checker = CollisionChecker(robot, [bench])
    out: list[DynamicProblem] = []
    for i in range(n):
        rng = np.random.default_rng([seed, i, 15])
        while True:
            qs = _free_configuration(robot, checker, rng)
            qg = _free_configuration(robot, checker, rng)
            a, b = robot.ee_position(qs), robot.ee_position(qg)
            if np.linalg.norm(a - b) >= 0.3:
                break
        kind = "returning" if i % 5 == 4 else "crossing"
        speed = float(rng.uniform(0.1, 1.0))
        shape: dict[str, object]
        if rng.random() < 0.5:
            size = rng.uniform(0.08, 0.2, 3)
            shape = {"type": "box", "size": [float(x) for x in size]}
            half_h = float(size[2]) / 2
        else:
            rad, length = float(rng.uniform(0.04, 0.1)), float(rng.uniform(0.15, 0.4))
            shape = {"type": "capsule", "radius": rad, "length": length}
            half_h = rad + length / 2
        cross = a + rng.uniform(0.3, 0.7) * (b - a)
        cross[2] = max(cross[2], half_h + 0.03)
        ang = rng.uniform(0, 2 * math.pi)
        d = np.array([math.cos(ang), math.sin(ang), 0.0])
        spec: dict = {"name": "mover", **shape}
        ok = False
        for _ in range(50):
            if kind == "crossing":
                t_c = float(rng.uniform(0.5, 2.5))
                p0 = cross - d * speed * t_c
                spec.update(position=[float(x) for x in p0],
                            motion={"type": "linear", "velocity": [float(x) for x in d * speed]})
            else:
                amp = float(rng.uniform(0.25, 0.45))
                period = 2 * math.pi * amp / speed
                phase = float(rng.uniform(0, period))
                spec.update(position=[float(x) for x in cross],
                            motion={"type": "sinusoid", "amplitude": [float(x) for x in d * amp],
                                    "period": period, "phase": phase})
            sc = {"name": f"dyn_{robot_name}_{i}", "robot": robot_name, "start": [float(x) for x in qs],
                  "obstacles": [BENCH, spec], "targets": [{"position": [float(x) for x in b], "tolerance": 0.005}],
                  "planner": ONLINE_PLANNER}
            try:
                pb = build_problem(parse_scenario(sc, source="<generator>"))
            except Exception:  # the start touches the obstacle at t = 0: draw another direction
                ang = rng.uniform(0, 2 * math.pi)
                d = np.array([math.cos(ang), math.sin(ang), 0.0])
                continue
            ch = CollisionChecker(pb.robot, pb.obstacles, pb.scenario.allowed_contacts, self_collision=False)
            if min(d for _, o, d in ch.pair_distances(qs) if o == "mover") > 0.15:
                ok = True
                break
            ang = rng.uniform(0, 2 * math.pi)
            d = np.array([math.cos(ang), math.sin(ang), 0.0])
        if not ok:  # no direction kept the arm clear at t = 0: the problem is left out (and counted)
            continue
        out.append(DynamicProblem(robot=robot_name, index=i, kind=kind, speed=speed, scenario=sc,
                                  q_goal=[float(x) for x in qg]))
    return out


# ----------------------------------------------------------------------
def _fine(times: np.ndarray, qs: np.ndarray, sub: int) -> tuple[np.ndarray, np.ndarray]:
    """Linear interpolation of a control-rate trajectory to ``sub`` samples per period (velocity commands)."""
    n = len(times)
    ft = np.linspace(times[0], times[-1], (n - 1) * sub + 1)
    fq = np.column_stack([np.interp(ft, times, qs[:, j]) for j in range(qs.shape[1])])
    return ft, fq


def _judge(pb: Problem, ft: np.ndarray, fq: np.ndarray):
    from vfplan_pin.methods.online import space_time_check
    from vfplan_pin.model.collision import CollisionChecker
    from vfplan_pin.model.scene_motion import MovingScene

    checker = CollisionChecker(pb.robot, pb.obstacles, pb.scenario.allowed_contacts)
    scene = MovingScene(pb.obstacles)
    scene.attach(checker)
    chk = space_time_check(checker, scene, ft, fq)
    scene.update(0.0)
    return chk


def _reach_time(pb: Problem, times: np.ndarray, qs: np.ndarray) -> float | None:
    tgt = np.asarray(pb.targets[-1].position)
    tol = float(pb.targets[-1].tolerance)
    data = pb.robot.model.createData()
    for t, q in zip(times, qs, strict=True):
        if np.linalg.norm(pb.robot.ee_position(q, data) - tgt) <= tol:
            return float(t)
    return None


def _record(pb: Problem, times, qs, cycle_s, chk, extra=None) -> dict:
    t_goal = _reach_time(pb, times, qs)
    cyc = np.asarray(cycle_s, float) * 1e6
    period = float(times[1] - times[0]) if len(times) > 1 else 0.0
    collided = chk.collision_time_s is not None
    return {
        "success": bool(t_goal is not None and not collided),
        "reached": t_goal is not None,
        "collision": collided,
        "collision_time_s": chk.collision_time_s,
        "collision_pair": list(chk.collision_pair) if chk.collision_pair else None,
        "time_to_goal_s": t_goal,
        "min_clearance_m": float(chk.min_clearance_m),
        "cycle_median_us": float(np.median(cyc)) if len(cyc) else None,
        "cycle_p99_us": float(np.percentile(cyc, 99)) if len(cyc) else None,
        "missed_cycles": int(np.sum(cyc > period * 1e6)) if len(cyc) else None,
        **(extra or {}),
    }


def run_method(dp: DynamicProblem, method: str, *, rate_hz: float = 250.0, duration_s: float = 20.0,
               check_rate_hz: float = 1000.0) -> dict:
    """Run ``method`` on one problem and judge it (a JSON-safe record)."""
    pb = dp.problem()
    sub = int(round(check_rate_hz / rate_hz))
    t0 = time.perf_counter()
    if method.startswith("vf"):
        from vfplan_pin.config import OnlineOptions, PlannerConfig
        from vfplan_pin.methods.online import run_online

        kw: dict = {"time_scale": ONLINE_TIME_SCALE}
        config = None
        if method in ("vf-extrapolate", "vf-replan"):
            kw["extrapolate_s"] = LOOK_AHEAD_S
        if method == "vf-replan":
            kw["replan_stall_s"] = REPLAN_STALL_S
        elif method == "vf-predict":
            kw["predict_s"] = LOOK_AHEAD_S
        elif method == "vf-paper":
            kw = {}
            config = PlannerConfig()
        r = run_online(pb, OnlineOptions(rate_hz=rate_hz, duration_s=duration_s, check_rate_hz=check_rate_hz, **kw),
                       config=config)
        rec = _record(pb, r.times, r.q, r.cycle_s, r.check,
                      {k: r.extra[k] for k in ("replans", "replans_found") if k in r.extra})
    elif method == "plan-once":
        rec = _plan_once(dp, pb, rate_hz, duration_s, sub)
    elif method == "ompl-replan":
        rec = _ompl_replan(dp, pb, rate_hz, duration_s, sub)
    elif method == "neo":
        from vfplan_pin.bench import neo

        run = neo.run_neo(pb.robot, [ob.spec for ob in pb.obstacles], pb.start, np.asarray(pb.targets[-1].position),
                          rate_hz=rate_hz, duration_s=duration_s, tolerance=float(pb.targets[-1].tolerance),
                          allowed_contacts=pb.scenario.allowed_contacts)
        ft, fq = _fine(run.t, run.q, sub)
        rec = _record(pb, run.t, run.q, run.cycle_us * 1e-6, _judge(pb, ft, fq),
                      {"infeasible_cycles": int(run.infeasible_cycles), "neo_status": run.status})
    else:
        raise ValueError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    return {"robot": dp.robot, "index": dp.index, "kind": dp.kind, "speed": dp.speed,
            "band": speed_band(dp.speed), "method": method, "wall_s": time.perf_counter() - t0, **rec}


def _plan_once(dp: DynamicProblem, pb: Problem, rate_hz: float, duration_s: float, sub: int) -> dict:
    from vfplan_pin.adapters.timing import TimingLimits, time_path
    from vfplan_pin.api import make_planner
    from vfplan_pin.model.collision import CollisionChecker

    frozen = build_problem(pb.scenario.frozen_at(0.0))
    t0 = time.perf_counter()
    res = make_planner(frozen, "hybrid").plan(frozen.start, frozen.targets)
    plan_s = time.perf_counter() - t0
    n = int(round(duration_s * rate_hz))
    times = np.arange(n + 1) / rate_hz
    if not res.success:
        qs = np.tile(pb.start, (n + 1, 1))
    else:
        lim = TimingLimits.for_robot(pb.robot)
        timed = time_path(res.path, lim, rate_hz=rate_hz,
                          checker=CollisionChecker(frozen.robot, frozen.obstacles, frozen.scenario.allowed_contacts))
        qs = np.array([timed.state_at(min(float(t), timed.duration_s))[0] for t in times])
    ft = np.linspace(0.0, times[-1], n * sub + 1)
    if res.success:
        fq = np.array([timed.state_at(min(float(t), timed.duration_s))[0] for t in ft])
    else:
        fq = np.tile(pb.start, (len(ft), 1))
    return _record(pb, times, qs, [], _judge(pb, ft, fq), {"plan_time_s": plan_s, "planned": bool(res.success)})


def _ompl_replan(dp: DynamicProblem, pb: Problem, rate_hz: float, duration_s: float, sub: int,
                 every_s: float = 0.1, budget_s: float = 0.09) -> dict:
    from vfplan_pin.adapters.ompl import plan_global
    from vfplan_pin.adapters.online_filter import OnlineFilter
    from vfplan_pin.adapters.timing import TimingLimits
    from vfplan_pin.model.collision import CollisionChecker
    from vfplan_pin.model.obstacles import build_obstacle
    from vfplan_pin.model.scene_motion import MovingScene

    robot = pb.robot
    lim = TimingLimits.for_robot(robot)
    vlim = np.asarray(lim.velocity) * 0.95
    period = 1.0 / rate_hz
    filt = OnlineFilter(lim, period, pb.start)
    # the planner's own copy of the scene, moved to each replanning time
    obs = [build_obstacle(ob.spec) for ob in pb.obstacles]
    scene = MovingScene(obs)
    checker = CollisionChecker(robot, obs, pb.scenario.allowed_contacts)
    scene.attach(checker)
    q_goal = np.asarray(dp.q_goal)
    n = int(round(duration_s * rate_hz))
    every = max(1, int(round(every_s * rate_hz)))
    Q = np.empty((n + 1, robot.nq))
    Q[0] = pb.start
    fine = np.empty((n * sub + 1, robot.nq))
    fine[0] = pb.start
    cycle = np.zeros(n)
    path: np.ndarray | None = None
    plans = fails = 0
    clock = time.perf_counter
    data = robot.model.createData()
    tgt = np.asarray(pb.targets[-1].position)
    for k in range(n):
        t = k * period
        c0 = clock()
        near_goal = np.linalg.norm(robot.ee_position(filt.q, data) - tgt) <= float(pb.targets[-1].tolerance)
        if k % every == 0 and not near_goal:
            scene.update(t)
            g = plan_global(robot, obs, filt.q.copy(), q_goal, time_limit=budget_s, seed=k,
                            allowed_contacts=pb.scenario.allowed_contacts, checker=checker)
            plans += 1
            if g.status.value == "reached" and len(g.path) >= 2:
                path = np.asarray(g.path, float)
            else:
                fails += 1
                path = None  # no certified path in the current scene: stop
        qd_des = np.zeros(robot.nq)
        if path is not None:
            qd_des = _carrot_velocity(path, filt.q, vlim)
        filt.update(qd_des)
        cycle[k] = clock() - c0
        Q[k + 1] = filt.q
        at = k * sub
        for j in range(1, sub):
            fine[at + j] = filt.within_cycle(j * period / sub)
        fine[at + sub] = filt.q
    times = np.arange(n + 1) * period
    ft = np.arange(n * sub + 1) * (period / sub)
    return _record(pb, times, Q, cycle, _judge(pb, ft, fine), {"replans": plans, "replan_failures": fails})


def _carrot_velocity(path: np.ndarray, q: np.ndarray, vlim: np.ndarray, lookahead: float = 0.2,
                     gain: float = 10.0) -> np.ndarray:
    """Joint velocity towards the point ``lookahead`` rad further along ``path`` than its point nearest ``q``."""
    seg = np.diff(path, axis=0)
    lens = np.linalg.norm(seg, axis=1)
    best, s_best, acc = math.inf, 0.0, 0.0
    for i in range(len(seg)):
        L = lens[i]
        u = 0.0 if L == 0 else float(np.clip((q - path[i]) @ seg[i] / (L * L), 0.0, 1.0))
        d = float(np.linalg.norm(path[i] + u * seg[i] - q))
        if d < best:
            best, s_best = d, acc + u * L
        acc += L
    s = min(s_best + lookahead, acc)
    cum = np.concatenate([[0.0], np.cumsum(lens)])
    i = int(np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1))
    u = 0.0 if lens[i] == 0 else (s - cum[i]) / lens[i]
    carrot = path[i] + min(max(u, 0.0), 1.0) * seg[i]
    v = gain * (carrot - q)
    peak = float(np.max(np.abs(v) / vlim))
    return v / peak if peak > 1.0 else v


# ----------------------------------------------------------------------
def summarise(records: Sequence[dict]) -> str:
    """A markdown table per robot: method rows, success / collisions / median time to goal / clearance /
    cycle p99 / missed cycles, with ratios against NEO measured in the same run, then per speed band."""
    lines = []
    robots = sorted({r["robot"] for r in records})
    for rb in robots:
        rs = [r for r in records if r["robot"] == rb]
        methods = [m for m in METHODS if any(r["method"] == m for r in rs)]
        neo = [r for r in rs if r["method"] == "neo"]
        neo_p99 = np.median([r["cycle_p99_us"] for r in neo]) if neo else None
        neo_ttg = _median([r["time_to_goal_s"] for r in neo if r["success"]])
        n_prob = len({r["index"] for r in rs})
        lines += [f"### {rb} ({n_prob} problems)", "",
                  "| method | success | collisions | not reached | median time to goal [s] | vs NEO | "
                  "median min clearance [mm] | cycle p99 [us] (median over runs) | vs NEO | missed cycles |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for m in methods:
            mr = [r for r in rs if r["method"] == m]
            ok = sum(r["success"] for r in mr)
            col = sum(r["collision"] for r in mr)
            nr = sum((not r["reached"]) and not r["collision"] for r in mr)
            ttg = _median([r["time_to_goal_s"] for r in mr if r["success"]])
            p99s = [r["cycle_p99_us"] for r in mr if r["cycle_p99_us"] is not None]
            p99 = float(np.median(p99s)) if p99s else None
            missed = sum(r["missed_cycles"] or 0 for r in mr) if p99s else None
            clr = _median([r["min_clearance_m"] * 1e3 for r in mr])
            lines.append(f"| {m} | {ok}/{len(mr)} | {col} | {nr} | {_f(ttg, 2)} | "
                         f"{_ratio(ttg, neo_ttg)} | {_f(clr, 1)} | {_f(p99, 0)} | {_ratio(p99, neo_p99)} | "
                         f"{'n/a' if missed is None else missed} |")
        lines += ["", "Success by speed band [m/s] and kind:", "",
                  "| method | " + " | ".join(f"{lo:.1f}-{hi:.1f}" for lo, hi in BANDS) + " | crossing | returning |",
                  "|---|" + "---|" * (len(BANDS) + 2)]
        for m in methods:
            mr = [r for r in rs if r["method"] == m]
            cells = []
            for lo, hi in BANDS:
                b = [r for r in mr if r["band"] == f"{lo:.1f}-{hi:.1f}"]
                cells.append(f"{sum(r['success'] for r in b)}/{len(b)}")
            for kind in ("crossing", "returning"):
                b = [r for r in mr if r["kind"] == kind]
                cells.append(f"{sum(r['success'] for r in b)}/{len(b)}")
            lines.append(f"| {m} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def _median(xs) -> float | None:
    xs = [x for x in xs if x is not None]
    return float(np.median(xs)) if xs else None


def _f(x: float | None, prec: int) -> str:
    return "n/a" if x is None else f"{x:.{prec}f}"


def _ratio(x: float | None, ref: float | None) -> str:
    return "n/a" if x is None or not ref else f"{x / ref:.2f}"


def main(argv: list[str] | None = None) -> int:
    """``python -m benchmarks dynamic``: run the methods on the seeded problems; write runs.jsonl and summary.md."""
    import argparse

    ap = argparse.ArgumentParser(prog="python -m benchmarks dynamic", description=main.__doc__)
    ap.add_argument("--robots", default="ur5,panda")
    ap.add_argument("--problems", type=int, default=50, help="problems per robot (default 50)")
    ap.add_argument("--methods", default=",".join(METHODS))
    ap.add_argument("--duration", type=float, default=20.0, help="simulated seconds per run (default 20)")
    ap.add_argument("--rate", type=float, default=250.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results/dynamic"))
    ap.add_argument("--resume", action="store_true", help="skip the runs already in OUT/runs.jsonl")
    args = ap.parse_args(argv)
    methods = [m for m in args.methods.split(",") if m]
    for m in methods:
        if m not in METHODS:
            print(f"python -m benchmarks dynamic: error: --methods: expected methods from {', '.join(METHODS)} "
                  f"(got {m!r})")
            return 2
    if "neo" in methods:
        from vfplan_pin.bench import neo

        if not neo.neo_available():
            print("python -m benchmarks dynamic: error: --methods: neo needs the [neo] extra "
                  "(pip install -e '.[neo]'): roboticstoolbox-python and qpsolvers[quadprog]")
            return 2
    args.out.mkdir(parents=True, exist_ok=True)
    runs = args.out / "runs.jsonl"
    done: set[tuple[str, int, str]] = set()
    records: list[dict] = []
    if args.resume and runs.exists():
        for line in runs.read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                records.append(r)
                done.add((r["robot"], r["index"], r["method"]))
    elif runs.exists():
        runs.unlink()
    for rb in [r for r in args.robots.split(",") if r]:
        problems = make_problems(rb, args.problems, args.seed)
        for dp in problems:
            for m in methods:
                if (rb, dp.index, m) in done:
                    continue
                rec = run_method(dp, m, rate_hz=args.rate, duration_s=args.duration)
                records.append(rec)
                with runs.open("a") as fh:
                    fh.write(json.dumps(rec) + "\n")
                print(f"{rb} #{dp.index:<3} {dp.kind:<9} {dp.speed:4.2f} m/s {m:<12} "
                      f"{'ok ' if rec['success'] else 'COL' if rec['collision'] else 'nr '} "
                      f"ttg {_f(rec['time_to_goal_s'], 2):>5} clr {rec['min_clearance_m'] * 1e3:6.1f} mm "
                      f"p99 {_f(rec['cycle_p99_us'], 0):>6} us  ({rec['wall_s']:.1f} s)", flush=True)
    text = summarise(records)
    (args.out / "summary.md").write_text(text + "\n")
    print(text)
    return 0
