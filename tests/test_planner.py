"""The planner end to end: the paper's tasks, other arms, statuses, invariants."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from vfplan_pin import (
    CollisionChecker,
    FieldParams,
    ObstacleSpec,
    Pose,
    Status,
    Target,
    VirtualForcePlanner,
    build_obstacle,
    build_problem,
    load_scenario,
    make_planner,
    parse_scenario,
    plan,
)
from vfplan_pin.forces.eq10_14_ellipsoid_field import distance_ratio

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"


def _with(sc, **planner_changes):
    return dataclasses.replace(sc, planner=sc.planner.replace(**planner_changes))


@pytest.fixture(scope="module")
def task1_result(task1_problem):
    return make_planner(task1_problem).plan(task1_problem.start, task1_problem.targets)


@pytest.fixture(scope="module")
def task2_result():
    return plan(SCENARIOS / "paper_task2.yaml")


def _assert_clean(res):
    for arr in (res.path, res.ee_path, res.clearance_m, res.attraction_n, res.repulsion_n, res.er,
                res.ellipsoid_force_n):
        assert np.all(np.isfinite(arr))


def test_task1_reaches_collision_free(task1_result, task1_problem):
    res = task1_result
    assert res.status is Status.REACHED
    assert res.success and res.collision_free
    assert res.min_clearance_m > 0.0
    assert res.final_error_m <= 0.005
    np.testing.assert_allclose(res.ee_path[-1], (0.57, 0.0, 0.50), atol=0.005)
    assert len(res.path) == res.iterations + 1 == len(res.ee_path)
    # the field did the work: it pushed on some steps
    assert np.any(res.ellipsoid_force_n > 0)
    _assert_clean(res)


def test_task1_clearance_is_exact_coal(task1_result, task1_problem):
    """Independent re-check: a fresh checker over every 10th step agrees."""
    chk = CollisionChecker(task1_problem.robot, task1_problem.obstacles, task1_problem.scenario.allowed_contacts)
    for k in range(0, len(task1_result.path), 10):
        got = chk.clearance(task1_result.path[k]).distance
        assert got == pytest.approx(task1_result.clearance_m[k], abs=1e-5)  # GJK tolerance


def test_task2_reaches_every_target_in_order(task2_result):
    res = task2_result
    assert res.status is Status.REACHED and res.success
    assert res.targets_reached == 3
    assert res.target_steps == sorted(res.target_steps)
    _assert_clean(res)


def test_task2_deep_stalls_in_front_of_the_first_target():
    """scenarios/paper_task2_deep.yaml says so: a local minimum, no collision, about 75 mm short."""
    res = plan(SCENARIOS / "paper_task2_deep.yaml")
    assert res.status is Status.STALLED and not res.success and res.targets_reached == 0
    assert res.collision_free and res.min_clearance_m > 0.0
    assert 0.05 < np.linalg.norm(res.ee_path[-1] - np.array([0.57, 0.0, 0.20])) < 0.10
    assert res.ee_path[-1][0] > 0.47  # the flange is through the lower hole, behind the plate's back face


@pytest.mark.parametrize("name", ["paper_task1", "paper_task2"])
def test_paper_tasks_are_hard(name):
    """The straight joint-space line from the start to the planned goal collides."""
    sc = load_scenario(SCENARIOS / f"{name}.yaml")
    pb = build_problem(sc)
    res = make_planner(pb).plan(pb.start, pb.targets)
    assert res.success
    chk = CollisionChecker(pb.robot, pb.obstacles, sc.allowed_contacts)
    goal = res.path[-1]
    n = int(np.ceil(np.max(np.abs(goal - pb.start)) / 0.005)) + 1
    line = np.linspace(pb.start, goal, n)
    assert np.min(chk.path_clearance(line)) < 0.0


@pytest.mark.parametrize("name", ["ur5_box", "panda_box"])
def test_other_arms_reach_around_a_box(name):
    sc = load_scenario(SCENARIOS / f"{name}.yaml")
    res = plan(sc)
    assert res.status is Status.REACHED and res.success
    # the box stands across the straight end-effector line, so the path bends round it
    start, goal = res.ee_path[0], np.asarray(sc.targets[0].position)
    assert res.travel_distance_m > 1.2 * np.linalg.norm(goal - start)
    _assert_clean(res)


@pytest.mark.parametrize("name", ["paper_task1", "ur5_box", "panda_box"])
def test_rigid_body_mode_plans(name):
    sc = load_scenario(SCENARIOS / f"{name}.yaml")
    if name == "paper_task1":
        # from the swung-round start, J1 = 120 deg: from the home pose (Task 1's start) the rigid-body
        # dynamics run the wrist into the plate at iteration 22 (measured; see scenarios/paper_task1.yaml)
        sc = dataclasses.replace(sc, start=tuple(np.radians([120, 0, 90, 0, 90, 0])))
    sc = _with(sc, dynamics=dataclasses.replace(sc.planner.dynamics, mode="rigid_body"))
    res = plan(sc)
    assert res.success
    _assert_clean(res)


def test_same_input_same_path(task1_problem, task1_result):
    again = make_planner(task1_problem).plan(task1_problem.start, task1_problem.targets)
    np.testing.assert_array_equal(again.path, task1_result.path)


def test_weak_field_ends_in_collision_status():
    """With almost no repulsion the arm runs into the plate: a status, and the run stops there."""
    sc = load_scenario(SCENARIOS / "paper_task1.yaml")
    sc = _with(sc, field=FieldParams(k_f=1e-3))
    res = plan(sc)
    assert res.status is Status.COLLISION
    assert not res.success and not res.collision_free
    assert res.collision_step == res.iterations
    assert res.clearance_m[-1] <= 0.0 and np.all(res.clearance_m[:-1] > 0.0)


def test_iteration_cap_is_a_status():
    sc = load_scenario(SCENARIOS / "paper_task1.yaml")
    sc = _with(sc, termination=dataclasses.replace(sc.planner.termination, max_iterations=7))
    res = plan(sc)
    assert res.status is Status.MAX_ITERATIONS and res.iterations == 7 and not res.success


def test_local_minimum_is_stalled():
    """A wall straight across the way traps the UR5 (a local minimum), reported as stalled.

    The wall is 10 cm thick.  A 4 cm wall stalled the arm while eq (13)'s direction came from the infinite
    line through the link; with the foot clamped to the segment (the head-on correction), the forearm's
    end cap is pushed back along the forearm, which turns the elbow less, and it reaches that thin wall:
    status ``collision``, reported as such (as in ``test_weak_field_ends_in_collision_status``).
    """
    data = {
        "name": "trap", "robot": "ur5", "start": [0, -1.5708, 1.5708, -1.5708, -1.5708, 0],
        "obstacles": [{"name": "bench", "type": "box", "size": [1.2, 1.2, 0.05], "position": [0, 0, -0.025]},
                      {"name": "wall", "type": "box", "size": [0.6, 0.1, 0.5], "position": [0.45, -0.15, 0.25]}],
        "targets": [{"position": [0.45, -0.3, 0.2]}],
        "allowed_contacts": [["base_link", "bench"]],
    }
    res = plan(parse_scenario(data))
    assert res.status is Status.STALLED
    assert res.final_error_m > 0.05 and res.collision_free
    assert "local minimum" in res.message


def test_zero_repulsion_when_obstacles_are_far(denso):
    far = [build_obstacle(ObstacleSpec(name="far", type="box", size=(0.1, 0.1, 0.1), pose=Pose(position=(5, 5, 5))))]
    pl = VirtualForcePlanner(denso, far)
    q = np.radians([0, 0, 90, 0, 90, 0])
    sf = pl.step_forces(q, np.zeros(6), np.array([0.5, 0.0, 0.5]))
    assert [f.source for f in sf.forces] == ["attraction"]
    assert np.all(sf.repulsion == 0.0)


def test_forces_at_rest_are_finite(task1_problem):
    """Er = 0 at rest: eq (12)'s limit, no NaN, and the field still pushes inside D_min."""
    pl = make_planner(task1_problem)
    # a state close to the plate from the Task 1 path, taken at rest
    res = pl.plan(task1_problem.start, task1_problem.targets)
    k = int(np.argmax(res.repulsion_n))
    sf = pl.step_forces(res.path[k], np.zeros(6), np.array([0.57, 0, 0.5]))
    assert sf.er == 0.0
    assert np.all(np.isfinite(sf.tau))
    for a in sf.activity:
        if a.in_dmin:
            assert a.force == pytest.approx(pl.config.field.k_f, rel=1e-9)


def _first_dmin_state(pl, res):
    hits = np.nonzero(np.any(res.ellipsoid_min_cx <= np.array([e.kp for e in pl.robot.ellipsoids]), axis=1))[0]
    assert len(hits)
    k = int(hits[0])
    return res.path[k], (res.path[k + 1] - res.path[k]) / pl.config.dynamics.dt


def test_inside_dmin_cancels_attraction(task1_problem):
    """Eq (24), second case, literal: a link whose D_min is hit gets -F_att once."""
    pl = make_planner(task1_problem)
    q, v = _first_dmin_state(pl, pl.plan(task1_problem.start, task1_problem.targets))
    sf = pl.step_forces(q, v, np.array([0.57, 0, 0.5]))
    cancels = [f for f in sf.forces if f.source.startswith("cancel:")]
    assert len(cancels) == sum(a.in_dmin for a in sf.activity) >= 1
    for c in cancels:
        np.testing.assert_allclose(c.force, -sf.attraction)
        assert c.only is None


def test_support_mode_removes_attraction_from_carrying_joints(task1_problem):
    """Eq (24) in the paper's recursion: no attraction torque on the joints carrying a hit link."""
    from vfplan_pin.forces.eq17_21_torques import joint_torques

    sc = task1_problem.scenario
    pl = VirtualForcePlanner(task1_problem.robot, task1_problem.obstacles,
                             sc.planner.replace(field=FieldParams(cancel_attraction="support")), sc.allowed_contacts)
    q, v = _first_dmin_state(pl, make_planner(task1_problem).plan(task1_problem.start, task1_problem.targets))
    sf = pl.step_forces(q, v, np.array([0.57, 0, 0.5]))
    cancels = [f for f in sf.forces if f.source == "cancel"]
    assert sum(a.in_dmin for a in sf.activity) >= 1 and len(cancels) == 1
    tau_att = joint_torques(pl.robot.model, pl.data, [f for f in sf.forces if f.source == "attraction"])
    tau_cancel = joint_torques(pl.robot.model, pl.data, cancels)
    carried = set()
    for i, a in enumerate(sf.activity):
        if a.in_dmin:
            carried |= {s - 1 for s in pl.robot.model.supports[pl.robot.ellipsoid_joint[i]] if s > 0}
    for i in range(pl.robot.nq):
        assert tau_cancel[i] == pytest.approx(-tau_att[i] if i in carried else 0.0, abs=1e-12)


def _plate_cloud(spacing: float, rng: np.random.Generator) -> np.ndarray:
    """Points on the near face of a plate with a hole, on a jittered grid of the given spacing."""
    ys = np.arange(-0.45, 0.45 + 1e-9, spacing)
    zs = np.arange(0.0, 0.8 + 1e-9, spacing)
    Y, Z = np.meshgrid(ys, zs)
    pts = np.column_stack([np.full(Y.size, 0.46), Y.ravel(), Z.ravel()])
    pts[:, 1:] += rng.uniform(-0.25, 0.25, (len(pts), 2)) * spacing
    hole = (np.abs(pts[:, 1]) < 0.11) & (np.abs(pts[:, 2] - 0.5) < 0.11)
    return pts[~hole]


def test_point_density_does_not_multiply_the_force(denso, tmp_path, task1_problem):
    """Doubling the point density changes the total repulsion by less than 10 %."""
    res = make_planner(task1_problem).plan(task1_problem.start, task1_problem.targets)
    rng = np.random.default_rng(7)
    totals = {}
    for spacing in (0.01, 0.005):
        f = tmp_path / f"plate_{spacing}.npy"
        np.save(f, _plate_cloud(spacing, rng))
        ob = build_obstacle(ObstacleSpec(name="cloud", type="points", file=str(f)))
        pl = VirtualForcePlanner(denso, [ob])
        norms = []
        for k in range(0, res.iterations, 5):
            v = (res.path[k + 1] - res.path[k]) / 0.1
            sf = pl.step_forces(res.path[k], v, np.array([0.57, 0, 0.5]))
            norms.append(np.linalg.norm(sf.repulsion))
        totals[spacing] = np.sum(norms)
    assert totals[0.01] > 0
    assert abs(totals[0.005] - totals[0.01]) / totals[0.01] < 0.10


def test_points_field_uses_the_most_penetrating_point(denso, tmp_path):
    """One force per (ellipsoid, obstacle), from the point of smallest Cx."""
    rng = np.random.default_rng(3)
    pts = rng.uniform([0.3, -0.2, 0.3], [0.5, 0.2, 0.8], (2000, 3))
    f = tmp_path / "c.npy"
    np.save(f, pts)
    ob = build_obstacle(ObstacleSpec(name="cloud", type="points", file=str(f)))
    pl = VirtualForcePlanner(denso, [ob])
    q = np.radians([0, 0, 90, 0, 90, 0])
    pl.step_forces(q, np.zeros(6), np.array([0.4, 0, 0.5]))
    for k in range(len(denso.ellipsoids)):
        p1, p2 = pl.field.world_foci(pl.data, k)
        got = pl.field.proximity.nearest(k, p1, p2, reach=10.0)
        assert len(got) == 1
        assert got[0][2] == pytest.approx(np.min(distance_ratio(pts, p1, p2)))


def test_targets_visited_in_order_and_reported(task2_result):
    sc = load_scenario(SCENARIOS / "paper_task2.yaml")
    for step, tgt in zip(task2_result.target_steps, sc.targets):
        assert np.linalg.norm(task2_result.ee_path[step] - np.asarray(tgt.position)) <= tgt.tolerance


def test_target_at_start_is_reached_at_once(denso):
    q = np.radians([0, 0, 90, 0, 90, 0])
    pl = VirtualForcePlanner(denso, [])
    res = pl.plan(q, [Target(position=tuple(denso.ee_position(q)), tolerance=0.001)])
    assert res.status is Status.REACHED and res.iterations == 0 and res.targets_reached == 1
