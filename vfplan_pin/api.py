"""One-call entry points over the parts (the ``SimpleSetup`` of vfplan)."""

from __future__ import annotations

from pathlib import Path

from vfplan_pin.methods.vf import VirtualForcePlanner
from vfplan_pin.engine.result import PlanResult
from vfplan_pin.io.scenario import Problem, Scenario, build_problem, load_scenario

__all__ = ["make_planner", "plan"]


def make_planner(problem: Problem):
    """The planner a problem's ``planner.method`` asks for (``vf``, ``vf-exact``, ``hybrid``, ``ompl``).

    Every planner has ``plan(start, targets) -> PlanResult`` and ``check_start``.
    """
    sc = problem.scenario
    if sc.planner.method in ("hybrid", "ompl"):
        from vfplan_pin.methods.hybrid import HybridPlanner, OmplOnlyPlanner

        cls = HybridPlanner if sc.planner.method == "hybrid" else OmplOnlyPlanner
        return cls(problem.robot, problem.obstacles, sc.planner, sc.allowed_contacts)
    return VirtualForcePlanner(problem.robot, problem.obstacles, sc.planner, sc.allowed_contacts)


def plan(scenario: Scenario | Problem | str | Path) -> PlanResult:
    """Load (if needed), check and solve a scenario.

    >>> res = plan("scenarios/paper_task1.yaml")  # doctest: +SKIP
    >>> res.status, res.iterations                 # doctest: +SKIP
    """
    if isinstance(scenario, (str, Path)):
        scenario = load_scenario(scenario)
    problem = scenario if isinstance(scenario, Problem) else build_problem(scenario)
    return make_planner(problem).plan(problem.start, problem.targets)
