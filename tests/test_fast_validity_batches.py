"""The sphere filter's batched answers are the checker's own, one by one.

* :meth:`CollisionChecker.segment_in_collision` (the VF loop's test of every step) with the filter
  answers what it answers with Coal alone, on short and long motions near obstacles and self contacts;
* :meth:`FastValidity.in_collision_many` is :meth:`FastValidity.in_collision` row by row, with margins
  and for the scene alone;
* :meth:`FastValidity.first_collision` is the first row Coal finds in collision, and
  :func:`certify_path` with ``stop_at_first`` fails the same segment with and without spheres,
  also when the path leaves the joint limits.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vfplan_pin import build_problem, load_scenario
from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.model.fast_validity import FastValidity, fast_validity
from vfplan_pin.model.paths import certify_path

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"


@pytest.mark.parametrize("scenario", ["paper_task1", "panda_box", "ur5_box"])
def test_segments_agree_with_coal_alone(scenario):
    problem = build_problem(load_scenario(SCENARIOS / f"{scenario}.yaml"))
    r = problem.robot
    coal_only = CollisionChecker(r, problem.obstacles)
    filtered = CollisionChecker(r, problem.obstacles)
    fv = fast_validity(filtered)
    assert fv.supported and coal_only._fast_validity is None
    rng = np.random.default_rng(3)
    hits = 0
    n0 = fv.states
    for _ in range(300):
        qa = rng.uniform(r.lower, r.upper) * 0.6
        # steps of a VF iteration (a few mm) up to motions cut into several pieces
        qb = np.clip(qa + rng.normal(0.0, rng.choice([0.003, 0.03, 0.3]), r.nq), r.lower, r.upper)
        a = coal_only.segment_in_collision(qa, qb)
        assert filtered.segment_in_collision(qa, qb) == a
        hits += a
    assert fv.states > n0  # the filter was asked
    assert 10 < hits < 290  # both answers are exercised


def test_many_rows_agree_with_one_by_one():
    problem = build_problem(load_scenario(SCENARIOS / "panda_box.yaml"))
    r = problem.robot
    fv = FastValidity(problem.checker)
    Q = np.random.default_rng(4).uniform(r.lower, r.upper, (400, r.nq)) * 0.7
    for margin, scene_only in ((0.0, False), (0.05, True), (0.01, True), (0.02, False)):
        many = fv.in_collision_many(Q, margin, scene_only=scene_only)
        one = np.array([fv.in_collision(q, margin, scene_only) for q in Q])
        coal = np.array([problem.checker.in_collision(q, margin, scene_only) for q in Q])
        assert many.dtype == bool and np.array_equal(many, one) and np.array_equal(many, coal)
        assert 0 < many.sum() < len(Q)


def test_first_collision_is_the_first_row_coal_finds():
    problem = build_problem(load_scenario(SCENARIOS / "panda_box.yaml"))
    r, chk = problem.robot, problem.checker
    fv = FastValidity(chk)
    rng = np.random.default_rng(5)
    found = 0
    for _ in range(60):
        Q = np.cumsum(rng.normal(0.0, 0.05, (80, r.nq)), axis=0) + rng.uniform(r.lower, r.upper) * 0.5
        for margin in (0.0, 0.02):
            ref = next((i for i, q in enumerate(Q) if chk.in_collision(q, margin)), len(Q))
            assert fv.first_collision(Q, margin) == ref
            end = int(rng.integers(0, len(Q) + 1))
            assert fv.first_collision(Q, margin, end) == min(ref, end)
            found += ref < len(Q)
    assert 0 < found < 120


def test_certification_stops_at_the_same_segment_with_limits():
    problem = build_problem(load_scenario(SCENARIOS / "ur5_box.yaml"))
    r, chk = problem.robot, problem.checker
    rng = np.random.default_rng(6)
    outside = 0
    for _ in range(40):
        path = rng.uniform(r.lower, r.upper, (6, r.nq)) * 0.5
        if rng.random() < 0.5:  # a waypoint beyond a joint limit
            path[int(rng.integers(1, 6)), int(rng.integers(0, r.nq))] = r.upper[0] + 0.5
            outside += 1
        for margin in (0.0, 0.01):
            a = certify_path(chk, path, 0.02, stop_at_first=True, margin=margin, spheres=False)
            b = certify_path(chk, path, 0.02, stop_at_first=True, margin=margin, spheres=True)
            assert a == b
    assert 0 < outside < 40
