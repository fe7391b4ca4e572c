"""``plan_global``: its outcome is a :class:`Status`, its budget a deterministic count of polls."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vfplan_pin.adapters.ompl import GlobalPlan, plan_global
from vfplan_pin.engine.result import Status
from vfplan_pin.errors import ConfigError
from vfplan_pin.io.scenario import build_problem, load_scenario
from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.model.ik import solve_ik

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def task1():
    pb = build_problem(load_scenario(REPO / "scenarios" / "paper_task1.yaml"))
    res = solve_ik(pb.robot, pb.targets[0].position, CollisionChecker(pb.robot, pb.obstacles), seed=0)
    assert res.ok
    return pb, res.q


def _plan(task1, **kw) -> GlobalPlan:
    pb, goal = task1
    return plan_global(pb.robot, pb.obstacles, pb.start, goal, **{"time_limit": 10.0, "seed": 1, **kw})


def test_exact_path_is_reached(task1):
    g = _plan(task1)
    assert g.status is Status.REACHED and g.success and not g.approximate
    assert not g.budget_exhausted and not g.time_cap_hit and g.iterations_used > 0
    assert "exact path" in g.message


def test_iteration_budget_is_deterministic(task1):
    free = _plan(task1)
    budgeted = _plan(task1, iterations=100_000)  # more than it needs: the same solve, the same polls
    assert budgeted.status is Status.REACHED and not budgeted.budget_exhausted
    assert budgeted.iterations_used == free.iterations_used
    assert np.array_equal(budgeted.path, free.path) and np.array_equal(budgeted.raw_path, free.raw_path)
    short = [_plan(task1, iterations=5) for _ in range(2)]
    for g in short:
        assert g.budget_exhausted and g.iterations_used == 5 and not g.time_cap_hit
        assert g.status is Status.NO_PATH and not g.success
    assert short[0].approximate == short[1].approximate
    assert np.array_equal(short[0].path, short[1].path)
    if short[0].approximate:  # a dense-checked path that stops short of the goal
        assert len(short[0].path) >= 2 and "approximate path" in short[0].message


def test_wall_clock_cap_and_caller_condition(task1):
    g = _plan(task1, iterations=10**9, time_limit=1e-4)
    assert g.time_cap_hit and not g.budget_exhausted and g.status is Status.NO_PATH
    polls = []

    def stop_after_3() -> bool:
        polls.append(1)
        return len(polls) >= 3

    g = _plan(task1, ptc=stop_after_3)
    assert g.iterations_used == 3 and not g.time_cap_hit and not g.budget_exhausted and not g.success
    from ompl import base as ob

    g = _plan(task1, ptc=ob.PlannerTerminationCondition(lambda: True))
    assert g.iterations_used == 1 and g.status is Status.NO_PATH


def test_failed_is_no_path(task1):
    pb, goal = task1
    bad = np.array(pb.robot.upper) + 0.1
    g = plan_global(pb.robot, pb.obstacles, bad, goal, time_limit=0.5)
    assert g.status is Status.NO_PATH and not g.success and "outside the joint limits" in g.message
    assert g.iterations_used == 0


@pytest.mark.parametrize(("kw", "key"), [
    ({"iterations": 0}, "plan_global.iterations"),
    ({"iterations": 2.5}, "plan_global.iterations"),
    ({"time_limit": 0.0}, "plan_global.time_limit"),
    ({"ptc": 3}, "plan_global.ptc"),
    ({"planner": "NoSuchPlanner"}, "plan_global.planner"),
    ({"planner": "LBKPIECE1"}, "plan_global.planner"),
])
def test_misuse_is_a_config_error(task1, kw, key):
    with pytest.raises(ConfigError) as exc:
        _plan(task1, **kw)
    assert exc.value.key == key and isinstance(exc.value, ValueError)
