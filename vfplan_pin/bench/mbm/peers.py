"""The bench's peers: the ``plain`` floor (OMPL as a plain script would use it) and pyroboplan."""

from __future__ import annotations

import contextlib
import importlib.util
import io
import time

import numpy as np

from vfplan_pin.bench.mbm.settings import RESOLUTION, BenchSettings
from vfplan_pin.engine.result import Status

__all__ = ["PYROBOPLAN_MISSING", "run_plain", "pyroboplan_available", "run_pyroboplan"]

PYROBOPLAN_MISSING = ("pyroboplan is not installed: method skipped. Every pyroboplan release pins an exact "
                      "Pinocchio (1.3.1: pin==4.0.0, and drake), so install it without its dependencies: "
                      "pip install --no-deps pyroboplan==1.3.1 (its RRT needs only numpy, pinocchio, meshcat)")



class _Budget:
    """What pyroboplan's iteration clock did during one plan (for the record)."""

    def __init__(self) -> None:
        self.cap_hit = False


class _IterationClock:
    """Stands in for the ``time`` module of ``pyroboplan.planning.rrt`` during one plan.

    Its RRT reads ``time.time()`` once at the start and once per iteration
    against ``max_planning_time``; this clock advances ``max_planning_time /
    iterations`` per read, so the plan stops after ``iterations`` iterations
    whatever the machine's speed, or at once past the wall-clock cap.
    """

    def __init__(self, iterations: int, planning_time: float, wall_cap_s: float, budget: _Budget):
        self.tick = planning_time / iterations
        self.reads = 0
        self.t0 = time.perf_counter()
        self.cap = wall_cap_s
        self.budget = budget

    def time(self) -> float:
        self.reads += 1
        if time.perf_counter() - self.t0 > self.cap:
            self.budget.cap_hit = True
            return 1e18
        return self.reads * self.tick

    def __getattr__(self, name):  # anything else of the time module
        return getattr(time, name)



def run_plain(problem, seed: int, s: BenchSettings) -> tuple[np.ndarray | None, dict]:
    """The floor we compare against (not a method for users): what a plain script on the same libraries does.

    OMPL's RRTConnect at MoveIt's motion resolution (0.005 of the joint space's
    extent), validity by boolean broad-phase queries (self-collision included)
    on a fresh checker, ``simplifyMax``, the same iteration budget and seed as
    ``ompl``; no certification (the bench's re-check judges it).  Timed: the
    solve and the simplification.
    """
    from ompl import base as ob
    from ompl import geometric as og

    from vfplan_pin.adapters.ompl.global_plan import IterationBudget
    from vfplan_pin.adapters.ompl.space import array_to_state, path_to_array, seed_ompl, space_information
    from vfplan_pin.model.collision import CollisionChecker
    from vfplan_pin.model.paths import moveit_resolution

    robot = problem.robot
    goal = np.asarray(problem.targets[0].configuration, float)
    seed_ompl(seed)
    si, _ = space_information(robot, problem.obstacles, resolution=moveit_resolution(robot.lower, robot.upper),
                              collision=CollisionChecker(robot, problem.obstacles))
    ss = og.SimpleSetup(si)
    ss.setStartAndGoalStates(array_to_state(si, problem.start), array_to_state(si, goal))
    ss.setPlanner(og.RRTConnect(si))
    budget = IterationBudget(s.ompl_iterations if s.ompl_iterations > 0 else None, s.time_limit_s, None)
    t0 = time.perf_counter()
    ss.solve(ob.PlannerTerminationCondition(budget))
    ok = bool(ss.haveExactSolutionPath())
    path = None
    if ok:
        pg = ss.getSolutionPath()
        og.PathSimplifier(si, ss.getGoal()).simplifyMax(pg)
        path = path_to_array(pg, robot.nq)
    wall = time.perf_counter() - t0
    return path, {
        "status": str(Status.REACHED if ok else Status.NO_PATH), "reported_success": ok, "time_s": wall,
        "compute_time_s": wall, "iterations": None, "replans": None, "time_per_iteration_us": None,
        "ompl_time_s": wall, "ompl_solves": 1, "ompl_iterations": budget.used if s.ompl_iterations > 0 else None,
        "ompl_budget_exhausted": int(budget.exhausted), "time_cap_hit": budget.cap_hit,
        "message": "RRTConnect + simplifyMax, no certification" if ok else "no path within the budget",
    }


def pyroboplan_available() -> bool:
    """Whether the optional pyroboplan peer is installed."""
    return importlib.util.find_spec("pyroboplan") is not None


def run_pyroboplan(problem, goal: np.ndarray, checker, seed: int, s: BenchSettings) -> tuple[np.ndarray | None, dict]:
    """Pyroboplan's RRT-Connect (bidirectional, connect mode) on our robot model and Coal scene.

    Its raw path is used: pyroboplan 1.3.1's ``shortcut_path`` returns colliding
    paths (after a shortcut it joins the waypoint *before* the checked segment's
    start to its end, an unchecked segment; on the first four Panda problems we
    tried, 4 of 4 shortcut paths collided, by up to 11 cm, and pyroboplan's own
    ``check_collisions_along_path`` agrees).  Motion checks every
    :data:`RESOLUTION` rad, OMPL RRTConnect's default range (0.2 x the joint
    space's extent), no goal bias, the OMPL time limit, seeded.
    """
    import pyroboplan.planning.rrt as prr
    from pyroboplan.planning.rrt import RRTPlanner, RRTPlannerOptions

    robot = problem.robot
    extent = float(np.linalg.norm(robot.upper - robot.lower))
    opts = RRTPlannerOptions(max_step_size=RESOLUTION, max_connection_dist=0.2 * extent, rrt_connect=True,
                             bidirectional_rrt=True, rrt_star=False, max_planning_time=s.time_limit_s,
                             rng_seed=seed % (2**32), fast_return=True, goal_biasing_probability=0.0)
    budget = _Budget()
    old_time = prr.time
    if s.peer_iterations > 0:
        prr.time = _IterationClock(s.peer_iterations, s.time_limit_s, s.time_limit_s, budget)
    t0 = time.perf_counter()
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # it prints its progress
            rrt = RRTPlanner(robot.model, checker.geometry_model, opts)
            path = rrt.plan(np.array(problem.start, float), np.array(goal, float))
    finally:
        clock, prr.time = prr.time, old_time
    wall = time.perf_counter() - t0
    if s.peer_iterations <= 0:
        budget.cap_hit = not path and wall >= s.time_limit_s
    ok = bool(path)
    return (np.array(path, float) if ok else None), {
        "status": str(Status.REACHED if ok else Status.NO_PATH),
        "reported_success": ok,
        "time_s": wall,
        "compute_time_s": wall,
        "iterations": None,
        "replans": None,
        "time_per_iteration_us": None,
        "ompl_time_s": None,
        "ompl_solves": None,
        "ompl_iterations": None,
        "ompl_budget_exhausted": None,
        "peer_iterations": max(clock.reads - 1, 0) if s.peer_iterations > 0 else None,
        "time_cap_hit": budget.cap_hit,
        "message": f"RRT-Connect path of {len(path)} waypoints (not shortcut)" if ok else
                   "no path within the budget",
    }

