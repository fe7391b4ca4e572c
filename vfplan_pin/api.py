"""One-call entry points over the parts (the ``SimpleSetup`` of vfplan)."""

from __future__ import annotations

from pathlib import Path

from vfplan_pin.config import PlannerConfig
from vfplan_pin.engine.planner import Planner
from vfplan_pin.engine.problem import Problem
from vfplan_pin.engine.result import PlanResult
from vfplan_pin.errors import ConfigError
from vfplan_pin.io.scenario import Scenario, build_problem, load_scenario
from vfplan_pin.registry import METHODS

__all__ = ["make_planner", "plan"]


def make_planner(problem: Problem, method: str | None = None, *, config: PlannerConfig | None = None) -> Planner:
    """The planner a problem asks for; the one place a method's name becomes a planner.

    Args:
        problem: The problem (robot, obstacles, allowed contacts; its ``planner`` is the default ``config``).
        method: A name of :data:`vfplan_pin.registry.METHODS`; ``None``: ``config.method``.
        config: The parameters; ``None``: ``problem.planner``.  The planner gets them with
            ``method`` recorded as the method chosen.

    Returns:
        The method's planner (:class:`~vfplan_pin.engine.planner.Planner`), given its field.

    Raises:
        ConfigError: an unknown method (the message lists the known ones).
        ScenarioError: the scene has moving obstacles (every method here plans
            against fixed ones; ``Scenario.frozen_at(t)`` freezes them).
    """
    problem.require_static()
    cfg = problem.planner if config is None else config
    name = cfg.method if method is None else method
    spec = METHODS.get(name) if isinstance(name, str) else None
    if spec is None:
        raise ConfigError("make_planner.method", f"one of {', '.join(METHODS)}", name)
    if cfg.method != name:
        cfg = cfg.replace(method=name)
    return spec.planner_class()(problem.robot, problem.obstacles, cfg, problem.allowed_contacts,
                                checker=problem.checker, field=spec.field_class(), method=name)


def plan(scenario: Scenario | Problem | str | Path, method: str | None = None) -> PlanResult:
    """Load (if needed), check and solve a scenario, with ``method`` (default: its ``planner.method``).

    >>> res = plan("scenarios/paper_task1.yaml")  # doctest: +SKIP
    >>> res.status, res.iterations                 # doctest: +SKIP
    """
    if isinstance(scenario, (str, Path)):
        scenario = load_scenario(scenario)
    problem = scenario if isinstance(scenario, Problem) else build_problem(scenario)
    return make_planner(problem, method).plan(problem.start, problem.targets)
