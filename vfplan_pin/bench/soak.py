"""Soak: random problems for every shipped robot and method, checked independently.

Each problem is seeded: a random start (within the limits, collision-free), a
random reachable target (the forward kinematics of another random
collision-free configuration) and 1-3 random boxes.  For every result we
check, with our own code paths kept apart from the planner's:

* no NaN or inf anywhere in the path, the end-effector path or the metrics;
* the run ended within its iteration budget;
* a result reported ``collision_free`` is confirmed by a fresh
  :class:`~vfplan_pin.model.collision.CollisionChecker` at <= 0.01 rad between
  consecutive states;
* the timed trajectory (Ruckig, corner blends) keeps every velocity, acceleration and jerk limit, checked
  independently at 1 kHz, and stays within its tolerance of the planned path
  at every sample.

``python -m benchmarks soak --per-robot 1000`` runs the long soak; the test
suite runs a small seeded sample.
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np

from vfplan_pin.adapters.timing import TimingLimits, time_path
from vfplan_pin.api import make_planner
from vfplan_pin.config import PlannerConfig, TerminationParams
from vfplan_pin.engine.problem import Problem
from vfplan_pin.engine.result import Target
from vfplan_pin.io.robot_file import load_robot
from vfplan_pin.io.scenario import Scenario, build_problem
from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.model.obstacles import ObstacleSpec, Pose
from vfplan_pin.model.paths import densify

__all__ = ["random_problem", "soak_one", "soak"]

ROBOTS = ("denso_vs6556", "ur5", "panda")
BASES = {"denso_vs6556": "base_link", "ur5": "base_link", "panda": "panda_link0"}


def random_problem(robot_name: str, seed: int, method: str = "vf", max_iterations: int = 600) -> Problem | None:
    """A seeded random problem, or ``None`` when the draw has no valid start/target (rare)."""
    rng = np.random.default_rng([seed, ROBOTS.index(robot_name)])
    robot = load_robot(robot_name)
    bench = ObstacleSpec(name="bench", type="box", size=(1.2, 1.2, 0.05), pose=Pose(position=(0, 0, -0.025)))
    for _ in range(20):
        boxes = [bench]
        for i in range(int(rng.integers(1, 4))):
            r = rng.uniform(0.3, 0.7)
            th = rng.uniform(-math.pi, math.pi)
            size = tuple(rng.uniform(0.05, 0.25, 3))
            pos = (r * math.cos(th), r * math.sin(th), rng.uniform(0.05, 0.6))
            boxes.append(ObstacleSpec(name=f"box{i}", type="box", size=size, pose=Pose(position=pos)))
        span = robot.upper - robot.lower
        lo = np.maximum(robot.lower, -math.pi)
        hi = np.minimum(robot.upper, math.pi)
        q0 = rng.uniform(lo, hi) if np.all(np.isfinite(span)) else np.zeros(robot.nq)
        q1 = rng.uniform(lo, hi)
        cfg = PlannerConfig(method=method, seed=seed, termination=TerminationParams(max_iterations=max_iterations))
        sc = Scenario(name=f"soak_{robot_name}_{seed}", robot=robot_name, start=tuple(q0), obstacles=tuple(boxes),
                      targets=(Target(position=tuple(robot.ee_position(q1)), tolerance=0.01),), planner=cfg,
                      allowed_contacts=((BASES[robot_name], "bench"),))
        try:
            pb = build_problem(sc)
        except Exception:  # an invalid draw (start in collision, ...): draw again
            continue
        chk = CollisionChecker(robot, pb.obstacles, sc.allowed_contacts)
        if chk.clearance(q1).distance <= 0.0:
            continue
        return pb
    return None


def soak_one(robot_name: str, seed: int, method: str) -> dict:
    """One seeded problem with one method; the checks' outcomes (never raises for a planner outcome)."""
    pb = random_problem(robot_name, seed, method)
    if pb is None:
        return {"robot": robot_name, "seed": seed, "method": method, "status": "no_problem", "violations": []}
    pl = make_planner(pb)  # random_problem put the method in the scenario's planner config
    res = pl.plan(pb.start, pb.targets)
    bad: list[str] = []
    for name in ("path", "ee_path", "clearance_m", "attraction_n", "repulsion_n", "er"):
        a = np.asarray(getattr(res, name), float)
        if a.size and not np.all(np.isfinite(a)):
            bad.append(f"non-finite {name}")
    budget = pb.scenario.planner.termination.max_iterations
    if res.time_per_iteration_us is not None and res.iterations > budget:  # a VF loop ran
        bad.append(f"{res.iterations} iterations > budget {budget}")
    if res.collision_free:
        chk = CollisionChecker(pb.robot, pb.obstacles, pb.scenario.allowed_contacts)
        if float(np.min(chk.path_clearance(densify(res.path, 0.01)))) <= 0.0:
            bad.append("reported collision_free, but the dense re-check collides")
    if len(res.path) > 1 and np.ptp(res.path, axis=0).max() > 0:
        lim = TimingLimits.for_robot(pb.robot)
        timed = time_path(res.path, lim, rate_hz=100.0)
        if not (np.all(np.isfinite(timed.q)) and np.all(np.isfinite(timed.qd))):
            bad.append("non-finite timed trajectory")
        r = timed.max_ratios(lim)
        if max(r.values()) > 1 + 1e-6:
            bad.append(f"timed limits exceeded: {r}")
        check = timed.limit_check(lim)  # velocity, acceleration and jerk at 1 kHz, independently
        if check["violations"]:
            bad.append(f"timed limits exceeded at 1 kHz: {check}")
        dev = timed.path_deviation(res.path)
        if dev > timed.tolerance * (1 + 1e-9) + 1e-12:
            bad.append(f"timed path {dev:.4g} rad from the plan (tolerance {timed.tolerance})")
    return {"robot": robot_name, "seed": seed, "method": method, "status": str(res.status),
            "collision_free": bool(res.collision_free), "violations": bad}


def soak(robots=ROBOTS, methods=("vf", "vf-exact", "hybrid", "ompl"), per_robot: int = 10, seed0: int = 0) -> dict:
    """Run the soak; counts of statuses and violations per (robot, method)."""
    out: dict = {"runs": 0, "violations": [], "status_counts": {}}
    for rn in robots:
        for m in methods:
            c: Counter = Counter()
            for s in range(seed0, seed0 + per_robot):
                r = soak_one(rn, s, m)
                out["runs"] += 1
                c[r["status"]] += 1
                out["violations"].extend(dict(r, violation=v) for v in r["violations"])
            out["status_counts"][f"{rn}/{m}"] = dict(c)
    return out
