"""One-call entry points over the parts (the ``SimpleSetup`` of vfplan)."""

from __future__ import annotations

from pathlib import Path

from vfplan_pin.config import PlannerConfig
from vfplan_pin.engine.result import PlanResult
from vfplan_pin.io.scenario import Problem, Scenario, build_problem, load_scenario
from vfplan_pin.methods import registry

__all__ = ["make_planner", "plan"]


def make_planner(problem: Problem, method: str | None = None, *, config: PlannerConfig | None = None):
    """The planner a problem asks for: ``method`` (``vf``, ``vf-exact``, ``hybrid``, ``ompl``), by default
    its ``planner.method``; ``config`` (default: the scenario's ``planner``) is handed to it with that method.

    Every planner has ``plan(start, targets) -> PlanResult`` and ``check_start``; the classes are
    :data:`vfplan_pin.methods.registry.METHODS`.

    Raises:
        ConfigError: an unknown method.
    """
    return registry.make_planner(problem, method, config=config)


def plan(scenario: Scenario | Problem | str | Path, method: str | None = None) -> PlanResult:
    """Load (if needed), check and solve a scenario, with ``method`` (default: its ``planner.method``).

    >>> res = plan("scenarios/paper_task1.yaml")  # doctest: +SKIP
    >>> res.status, res.iterations                 # doctest: +SKIP
    """
    if isinstance(scenario, (str, Path)):
        scenario = load_scenario(scenario)
    problem = scenario if isinstance(scenario, Problem) else build_problem(scenario)
    return make_planner(problem, method).plan(problem.start, problem.targets)
