"""IK, the OMPL adapter (global planning, the VF planner as an OMPL planner, refinement) and the benchmark example."""

from __future__ import annotations

import math
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("ompl")

from ompl import base as ob  # noqa: E402
from ompl import geometric as og  # noqa: E402
from ompl import util as ou  # noqa: E402

from vfplan_pin import CollisionChecker, load_robot  # noqa: E402
from vfplan_pin.adapters import ompl as vo  # noqa: E402
from vfplan_pin.engine.result import Status  # noqa: E402
from vfplan_pin.model.ik import solve_ik  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
TASK1_TARGET = (0.57, 0.0, 0.50)

ou.setLogLevel(ou.LOG_ERROR)


def dense_clearance(checker: CollisionChecker, path: np.ndarray, step: float = 0.01) -> float:
    """Minimum exact clearance along ``path`` interpolated every ``step`` rad or less (independent of vo)."""
    rows = [path[0]]
    for a, b in zip(path[:-1], path[1:]):
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / step))
        rows += [a + (k / n) * (b - a) for k in range(1, n + 1)]
    dense = np.array(rows)
    assert np.all(np.linalg.norm(np.diff(dense, axis=0), axis=1) <= step + 1e-12)
    return float(np.min(checker.path_clearance(dense)))


@pytest.fixture(scope="module")
def task1(task1_problem):
    return task1_problem


@pytest.fixture(scope="module")
def checker(task1):
    return CollisionChecker(task1.robot, task1.obstacles)


@pytest.fixture(scope="module")
def goal_q(task1):
    return vo.goal_from_target(task1.robot, task1.obstacles, TASK1_TARGET, task1.start, seed=0, margin=0.01)


@pytest.fixture(scope="module")
def rrt_plan(task1, goal_q):
    return vo.plan_global(task1.robot, task1.obstacles, task1.start, goal_q, time_limit=5.0, seed=0)


# ----------------------------------------------------------------------
def test_module_uses_top_level_ompl():
    import ompl

    from vfplan_pin.adapters.ompl import space

    assert space.ob is ob and space.og is og
    assert Path(ompl.__file__).parent.name == "ompl" and "vfplan_pin" not in ompl.__file__


def test_ik_denso_reaches_task1_target_within_limits(task1, checker):
    robot = task1.robot
    res = solve_ik(robot, TASK1_TARGET, checker, seed=0, n_solutions=3, tol=1e-4)
    assert res.status == "ok" and len(res.solutions) == 3, res.message
    for q in res.solutions:
        assert robot.within_limits(q, tol=0.0)
        assert np.linalg.norm(robot.ee_position(q) - TASK1_TARGET) <= 1e-4
        assert checker.clearance(q).distance > 0.0
    assert res.time_s < 2.0


def test_ik_is_seeded_and_sorted_by_q_init(task1, checker):
    robot = task1.robot
    a = solve_ik(robot, TASK1_TARGET, checker, seed=7, n_solutions=4, q_init=task1.start)
    b = solve_ik(robot, TASK1_TARGET, checker, seed=7, n_solutions=4, q_init=task1.start)
    assert len(a.solutions) == len(b.solutions) >= 2
    assert all(np.array_equal(x, y) for x, y in zip(a.solutions, b.solutions))
    d = [np.linalg.norm(q - task1.start) for q in a.solutions]
    assert d == sorted(d)


def test_ik_margin_is_respected(task1, checker):
    res = solve_ik(task1.robot, TASK1_TARGET, checker, seed=0, n_solutions=2, margin=0.01)
    assert res.ok
    assert all(checker.clearance(q).distance > 0.01 for q in res.solutions)


def test_ik_ur5():
    ur5 = load_robot("ur5")
    target = (0.4, 0.2, 0.4)
    res = solve_ik(ur5, target, seed=1)
    assert res.ok, res.message
    q = res.q
    assert ur5.within_limits(q, tol=0.0)
    assert np.linalg.norm(ur5.ee_position(q) - target) <= 1e-4


def test_ik_unreachable_and_colliding_targets_are_statuses(task1, checker):
    far = solve_ik(task1.robot, (3.0, 0.0, 0.5), checker)
    assert far.status == "unreachable" and far.solutions == [] and "reach" in far.message
    inside_bench = solve_ik(task1.robot, (0.3, 0.0, -0.01), checker, restarts=20)
    assert inside_bench.status == "no_collision_free" and inside_bench.solutions == []
    with pytest.raises(ValueError):
        solve_ik(task1.robot, (0.1, 0.2), checker)


# ----------------------------------------------------------------------
def test_space_information_resolution(task1):
    si, chk = vo.space_information(task1.robot, task1.obstacles, resolution=0.01)
    assert si.isSetup()
    assert si.getStateSpace().getLongestValidSegmentLength() <= 0.01 + 1e-12
    s = vo.array_to_state(si, task1.start)
    assert np.allclose(vo.state_to_array(s, task1.robot.nq), task1.start)
    assert si.isValid(s) is True and chk.calls >= 1


def test_path_conversions_round_trip(task1):
    si, _ = vo.space_information(task1.robot, task1.obstacles)
    arr = np.linspace(task1.start, task1.start + 0.1, 5)
    back = vo.path_to_array(vo.array_to_path(si, arr), task1.robot.nq)
    assert np.allclose(arr, back)


def test_plan_global_task1_is_dense_checked_collision_free(task1, goal_q, checker, rrt_plan):
    g = rrt_plan
    assert g.status is Status.REACHED and g.success, g.message
    assert g.planner == "RRTConnect"
    assert np.allclose(g.path[0], task1.start) and np.allclose(g.path[-1], goal_q)
    assert dense_clearance(checker, g.path) > 0.0
    assert g.planning_time_s > 0.0 and "certified every 0.01 rad" in g.message
    # the straight joint segment from start to goal collides: the planner had work to do
    assert dense_clearance(checker, np.array([task1.start, goal_q])) < 0.0


def test_plan_global_same_seed_same_path(task1, goal_q):
    a = vo.plan_global(task1.robot, task1.obstacles, task1.start, goal_q, time_limit=5.0, seed=3)
    b = vo.plan_global(task1.robot, task1.obstacles, task1.start, goal_q, time_limit=5.0, seed=3)
    assert a.status is b.status is Status.REACHED
    assert np.array_equal(a.raw_path, b.raw_path) and np.array_equal(a.path, b.path)


def test_planner_names(task1, goal_q):
    assert "RRTConnect" in vo.planner_names() and "LBKPIECE1" not in vo.planner_names()
    with pytest.raises(ValueError, match="RRTConnect"):
        vo.plan_global(task1.robot, task1.obstacles, task1.start, goal_q, planner="NoSuchPlanner")
    for refused in ("LBKPIECE1", "PDST"):
        with pytest.raises(ValueError, match="last valid state"):
            vo.plan_global(task1.robot, task1.obstacles, task1.start, goal_q, planner=refused)


def test_plan_global_start_in_collision_is_failed(task1, goal_q, checker):
    res = solve_ik(task1.robot, (0.3, 0.0, -0.01), None, seed=0)
    assert res.ok and checker.in_collision(res.q)
    g = vo.plan_global(task1.robot, task1.obstacles, res.q, goal_q, time_limit=0.5)
    assert g.status is Status.NO_PATH and "start" in g.message


# ----------------------------------------------------------------------
def _simple_setup(task1, goal_q, **kw):
    si, chk = vo.space_information(task1.robot, task1.obstacles)
    ss = og.SimpleSetup(si)
    ss.setStartAndGoalStates(vo.array_to_state(si, task1.start), vo.array_to_state(si, goal_q))
    planner = vo.VirtualForceOMPLPlanner(si, task1.robot, task1.obstacles, task1.scenario.planner, **kw)
    ss.setPlanner(planner)
    return ss, planner, chk


def test_vf_planner_in_simple_setup(task1, goal_q, checker):
    ss, planner, _ = _simple_setup(task1, goal_q)
    assert isinstance(planner, ob.Planner) and planner.getName() == "VirtualForce"
    t0 = time.perf_counter()
    status = ss.solve(5.0)
    dt = time.perf_counter() - t0
    assert status.getStatus() == ob.PlannerStatus.EXACT_SOLUTION, planner.last_run
    assert ss.haveExactSolutionPath()
    path = vo.path_to_array(ss.getSolutionPath(), task1.robot.nq)
    assert np.allclose(path[0], task1.start) and np.allclose(path[-1], goal_q)
    assert dense_clearance(checker, path) > 0.0
    assert ss.getSolutionPath().check()
    assert planner.last_run["vf_status"] == "reached"
    assert dt < 3.0


def test_vf_planner_honours_termination_condition(task1, goal_q):
    ss, planner, _ = _simple_setup(task1, goal_q, check_every=1)
    t0 = time.perf_counter()
    status = ss.solve(ob.plannerAlwaysTerminatingCondition())
    dt = time.perf_counter() - t0
    assert status.getStatus() in (ob.PlannerStatus.TIMEOUT, ob.PlannerStatus.APPROXIMATE_SOLUTION)
    assert planner.last_run["vf_status"] == "terminated"
    assert dt < 0.5


def test_vf_planner_reports_approximate_when_it_cannot_reach(task1, goal_q):
    # a goal configuration the straight connection cannot reach: no joint-space slack at all
    ss, planner, _ = _simple_setup(task1, goal_q, connect_distance=0.0, joint_tolerance=1e-9)
    status = ss.solve(5.0)
    assert status.getStatus() == ob.PlannerStatus.APPROXIMATE_SOLUTION
    assert ss.haveSolutionPath() and not ss.haveExactSolutionPath()


# ----------------------------------------------------------------------
def test_refine_path_is_valid_with_at_least_the_input_clearance(task1, checker, rrt_plan):
    for inp in (rrt_plan.path, rrt_plan.raw_path):
        ref = vo.refine_path(task1.robot, task1.obstacles, inp)
        assert ref.valid, ref.message
        assert np.allclose(ref.path[0], inp[0]) and np.allclose(ref.path[-1], inp[-1])
        before = dense_clearance(checker, inp)
        after = dense_clearance(checker, ref.path)
        assert after > 0.0 and after >= before - 1e-9
        assert ref.min_clearance_after_m >= ref.min_clearance_before_m
        assert math.isfinite(ref.smoothness_before) and math.isfinite(ref.smoothness_after)


def test_refine_path_accepts_path_geometric(task1, rrt_plan):
    si, _ = vo.space_information(task1.robot, task1.obstacles)
    ref = vo.refine_path(task1.robot, task1.obstacles, vo.array_to_path(si, rrt_plan.path))
    assert ref.valid and np.allclose(ref.input_path, rrt_plan.path)


def test_smoothness_measure():
    line = np.linspace(np.zeros(6), np.ones(6), 7)
    assert vo.smoothness(line) == pytest.approx(0.0, abs=1e-20)
    corner = np.array([np.zeros(2), [1.0, 0.0], [1.0, 1.0]])
    assert vo.smoothness(corner) > 0.0


# ----------------------------------------------------------------------
def test_benchmark_example_writes_sqlite(tmp_path):
    out = tmp_path / "bench"
    proc = subprocess.run([sys.executable, str(REPO / "examples" / "ompl_pipeline.py"), "--out", str(out),
                           "--runs", "2", "--time", "1.5"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "nanobind: leaked" not in proc.stderr
    db = out / "benchmark.db"
    assert (out / "benchmark.log").is_file() and db.is_file()
    with sqlite3.connect(db) as con:
        tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        assert {"experiments", "plannerConfigs", "runs"} <= tables
        names = {r[0] for r in con.execute("SELECT name FROM plannerConfigs")}
        assert any("RRTConnect" in n for n in names) and any("VirtualForce" in n for n in names)
        assert con.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 4
        assert con.execute("SELECT COUNT(coal_collision_free) FROM runs").fetchone()[0] == 4
