"""Timed, jerk-limited trajectories (vfplan_pin.timing): limits, exact ends, continuity, path fidelity,
collision-aware corner cutting, and no use of Ruckig's cloud-backed intermediate waypoints."""

from __future__ import annotations

import ast
import importlib
import inspect
import math
import pkgutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import ruckig
from hypothesis import given, settings
from hypothesis import strategies as st

import vfplan_pin
from vfplan_pin import CollisionChecker, InputError, build_problem, load_robot, load_scenario
from vfplan_pin.adapters import blend, timing
from vfplan_pin.adapters.timing import (
    DEFAULT_TOLERANCE,
    FALLBACK_ACCELERATION_TIME_S,
    FALLBACK_JERK_TIME_S,
    TimedTrajectory,
    TimingLimits,
    corners,
    reduce_corners,
    segments,
    time_path,
    timed_path,
)

REPO = Path(__file__).resolve().parent.parent
SCENARIOS = ("paper_task1", "paper_task2", "ur5_box", "panda_box")
RTOL = 1e-6
PANDA_ACC = (15, 7.5, 10, 12.5, 15, 20, 20)
PANDA_JERK = (7500, 3750, 5000, 6250, 7500, 10000, 10000)


@pytest.fixture(scope="module")
def cases():
    """name -> (problem, planned path, limits from the robot, checker)."""
    out = {}
    for name in SCENARIOS:
        problem = build_problem(load_scenario(REPO / "scenarios" / f"{name}.yaml"))
        res = vfplan_pin.plan(problem)
        assert res.success, (name, res.message)
        checker = CollisionChecker(problem.robot, problem.obstacles, problem.scenario.allowed_contacts)
        out[name] = (problem, res.path, TimingLimits.for_robot(problem.robot), checker)
    return out


def assert_within(tt: TimedTrajectory, lim: TimingLimits) -> None:
    r = tt.max_ratios(lim)
    for k, v in r.items():
        assert v <= 1.0 + RTOL, (k, v)
    # the samples themselves, joint by joint (independent of max_ratios)
    assert np.all(np.abs(tt.qd) <= np.asarray(lim.velocity) * (1 + RTOL))
    assert np.all(np.abs(tt.qdd) <= np.asarray(lim.acceleration) * (1 + RTOL))
    dt = np.diff(tt.t)
    fd = np.abs(np.diff(tt.qdd, axis=0)) / dt[:, None]
    assert np.all(fd <= np.asarray(lim.jerk) * (1 + RTOL))


def assert_ends_exact(tt: TimedTrajectory, path: np.ndarray, rate_hz: float = 250.0) -> None:
    assert np.array_equal(tt.q[0], path[0]) and np.array_equal(tt.q[-1], path[-1])
    for arr in (tt.qd[0], tt.qd[-1], tt.qdd[0], tt.qdd[-1]):
        assert np.array_equal(arr, np.zeros(path.shape[1]))
    assert tt.t[0] == 0.0 and tt.t[-1] == tt.duration_s
    # the rest of the samples on the control grid
    if len(tt.t) > 2:
        np.testing.assert_allclose(tt.t[:-1], np.arange(len(tt.t) - 1) / rate_hz, rtol=0, atol=1e-12)
        assert 0 < tt.t[-1] - tt.t[-2] <= (1.0 + 1e-3) / rate_hz  # a grid point within 1e-3 periods merges


def assert_continuous_at_joins(tt: TimedTrajectory, lim: TimingLimits, eps: float = 1e-7) -> None:
    v, a, j = (np.asarray(x) for x in (lim.velocity, lim.acceleration, lim.jerk))
    for tj in tt._knots[1:-1]:
        q0, qd0, qdd0 = tt.state_at(tj - eps)
        q1, qd1, qdd1 = tt.state_at(tj + eps)
        assert np.all(np.abs(q1 - q0) <= v * 2 * eps * (1 + RTOL) + 1e-12)
        assert np.all(np.abs(qd1 - qd0) <= a * 2 * eps * (1 + RTOL) + 1e-12)
        assert np.all(np.abs(qdd1 - qdd0) <= j * 2 * eps * (1 + RTOL) + 1e-9)


# ---------------------------------------------------------------------------------------------
# limits


def test_limits_from_the_robot_file_or_the_documented_fallback(denso):
    lim = TimingLimits.for_robot(denso)
    v = np.asarray(denso.velocity_limit)
    if "acceleration_limits" not in denso.extra:
        np.testing.assert_allclose(lim.acceleration, v / FALLBACK_ACCELERATION_TIME_S)
        assert "fallback" in lim.source
    if "jerk_limits" not in denso.extra:
        np.testing.assert_allclose(lim.jerk, np.asarray(lim.acceleration) / FALLBACK_JERK_TIME_S)
    np.testing.assert_allclose(lim.velocity, v)
    # a robot file's own figures win
    fake = SimpleNamespace(name="fake", velocity_limit=np.array([2.0, 3.0]),
                           extra={"acceleration_limits": (10.0, 20.0), "jerk_limits": (100.0, 300.0)})
    lim = TimingLimits.for_robot(fake)
    assert lim.velocity == (2.0, 3.0) and lim.acceleration == (10.0, 20.0) and lim.jerk == (100.0, 300.0)
    assert "robot file" in lim.source
    # only acceleration given: jerk from it
    fake.extra = {"acceleration_limits": (10.0, 20.0)}
    expected = (10.0 / FALLBACK_JERK_TIME_S, 20.0 / FALLBACK_JERK_TIME_S)
    assert TimingLimits.for_robot(fake).jerk == pytest.approx(expected)


def test_limits_scaling_like_moveit():
    base = TimingLimits(velocity=(1.0, 2.0), acceleration=(10.0, 20.0), jerk=(100.0, 200.0))
    s = base.scaled(0.5, 0.25)
    assert s.velocity == (0.5, 1.0) and s.acceleration == (2.5, 5.0) and s.jerk == (25.0, 50.0)
    fake = SimpleNamespace(name="fake", velocity_limit=np.array([1.0, 2.0]),
                           extra={"acceleration_limits": (10.0, 20.0), "jerk_limits": (100.0, 200.0)})
    assert TimingLimits.for_robot(fake, velocity_scale=0.5, acceleration_scale=0.25).jerk == s.jerk
    for bad in (0.0, -0.1, 1.5, math.nan, math.inf):
        with pytest.raises(ValueError):
            base.scaled(bad, 1.0)
        with pytest.raises(ValueError):
            base.scaled(1.0, bad)


@pytest.mark.parametrize("kw", [
    {"velocity": (1.0, 0.0), "acceleration": (1.0, 1.0), "jerk": (1.0, 1.0)},
    {"velocity": (1.0, -1.0), "acceleration": (1.0, 1.0), "jerk": (1.0, 1.0)},
    {"velocity": (1.0, math.inf), "acceleration": (1.0, 1.0), "jerk": (1.0, 1.0)},
    {"velocity": (1.0, 1.0), "acceleration": (1.0, math.nan), "jerk": (1.0, 1.0)},
    {"velocity": (1.0, 1.0), "acceleration": (1.0,), "jerk": (1.0, 1.0)},
    {"velocity": (), "acceleration": (), "jerk": ()},
    {"velocity": ("a", 1.0), "acceleration": (1.0, 1.0), "jerk": (1.0, 1.0)},
])
def test_limits_validated(kw):
    with pytest.raises(ValueError):
        TimingLimits(**kw)


def test_bad_input_is_an_input_error():
    lim = TimingLimits(velocity=(1.0, 1.0), acceleration=(1.0, 1.0), jerk=(1.0, 1.0))
    ok = np.zeros((3, 2))
    for kw in ({"path": np.zeros((3, 3))}, {"path": np.array([[0.0, math.nan]])}, {"path": np.zeros((0, 2))},
               {"method": "fast"}, {"rate_hz": 0.0}, {"tolerance": -1.0}, {"blend_share": 1.0},
               {"tolerance": math.inf}):
        args = {"path": ok, **kw}
        with pytest.raises(InputError):
            time_path(args.pop("path"), lim, **args)


# ---------------------------------------------------------------------------------------------
# the shipped scenarios


@pytest.mark.parametrize("name", SCENARIOS)
@pytest.mark.parametrize("method", ["blend", "rest-to-rest", "waypoints"])
def test_shipped_paths_within_limits_exact_ends_continuous(cases, name, method):
    _, path, lim, _ = cases[name]
    tt = time_path(path, lim, method=method)
    assert tt.duration_s > 0 and tt.t.shape == (len(tt.q),) and tt.q.shape[1] == path.shape[1]
    assert_within(tt, lim)
    assert_ends_exact(tt, path)
    assert_continuous_at_joins(tt, lim)
    # the vectorized sampling is Ruckig's own at_time
    for i in range(0, len(tt.t), 7):
        for got, want in zip(tt.state_at(tt.t[i]), (tt.q[i], tt.qd[i], tt.qdd[i])):
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


@pytest.mark.parametrize("name", SCENARIOS)
def test_corner_trajectory_stays_on_the_path(cases, name):
    _, path, lim, _ = cases[name]
    tt = time_path(path, lim, method="rest-to-rest")
    assert tt.method == "rest-to-rest" and tt.tolerance == DEFAULT_TOLERANCE
    assert 2 <= tt.waypoints_used < len(path)
    assert tt.path_deviation(path) <= tt.tolerance + 1e-9
    assert tt.path_deviation(tt.waypoints) <= 1e-9  # straight between corners (phase synchronization)
    # corners are at rest: the segments join there with zero velocity and acceleration
    for tj, w in zip(tt.waypoint_times_s, tt.waypoints):
        q, qd, qdd = tt.state_at(tj)
        np.testing.assert_allclose(q, w, atol=1e-12)
        np.testing.assert_allclose(qd, 0.0, atol=1e-12)
        np.testing.assert_allclose(qdd, 0.0, atol=1e-9)
    # stopping at every waypoint is on the path too, and much slower
    tw = time_path(path, lim, method="waypoints")
    assert tw.path_deviation(path) <= 1e-9 and tw.waypoints_used == len(path)
    assert tw.duration_s > 1.5 * tt.duration_s


def test_scaling_makes_it_slower(cases):
    problem, path, _, _ = cases["paper_task1"]
    durations = {}
    for vs, acs in ((1.0, 1.0), (0.5, 1.0), (0.2, 1.0), (1.0, 0.5), (0.2, 0.5), (0.1, 0.1)):
        lim = TimingLimits.for_robot(problem.robot, velocity_scale=vs, acceleration_scale=acs)
        tt = time_path(path, lim, method="rest-to-rest")
        assert_within(tt, lim)
        durations[vs, acs] = (tt.duration_s, tt.max_ratios(lim)["max_velocity_ratio"])
    full, ratio = durations[1.0, 1.0]
    # Task 1's short corner-to-corner moves use < half the top speed: a 0.5 velocity scale changes
    # nothing, 0.2 does; lower acceleration always slows a stop-at-every-corner trajectory
    assert ratio < 0.5 and durations[0.5, 1.0][0] == pytest.approx(full)
    assert durations[0.2, 1.0][0] > full and durations[1.0, 0.5][0] > full
    assert durations[0.2, 0.5][0] > max(durations[0.2, 1.0][0], durations[1.0, 0.5][0])
    assert durations[0.1, 0.1][0] > 2 * full  # rest-to-rest time grows like scale^(-1/2) .. scale^(-1)


def test_task1_timed_samples_are_collision_free(cases):
    _, path, lim, checker = cases["paper_task1"]
    tt = time_path(path, lim, checker=checker)
    assert tt.collision_free and tt.tolerances_tried == (DEFAULT_TOLERANCE,) and tt.method == "blend"
    assert np.min(checker.path_clearance(tt.q)) == pytest.approx(tt.min_clearance_m)
    assert tt.min_clearance_m > 0.005


def test_collision_aware_retry(cases):
    """A big tolerance cuts Task 1 through the plate; with a checker it is retried with a smaller one."""
    _, path, lim, checker = cases["paper_task1"]
    for method in ("blend", "rest-to-rest"):
        cut = time_path(path, lim, method=method, tolerance=0.5, checker=checker, retry=False)
        assert cut.collision_free is False and cut.min_clearance_m < 0  # the corner cut collides
        assert np.min(checker.path_clearance(cut.q)) < 0
        tt = time_path(path, lim, method=method, tolerance=0.5, checker=checker)
        assert tt.collision_free and tt.tolerance < 0.5
        assert tt.tolerances_tried[0] == 0.5 and tt.tolerances_tried[-1] == tt.tolerance
        assert np.min(checker.path_clearance(tt.q)) > 0
        assert tt.path_deviation(path) <= tt.tolerance + 1e-9
        assert "collision-free" in tt.message
        # without a checker, it takes the tolerance it is given
        assert time_path(path, lim, tolerance=0.5, method=method).tolerance == 0.5


def test_retry_goes_down_to_every_waypoint():
    """A 2-joint arc whose only free route is the path itself: every corner cut collides."""
    lim = TimingLimits(velocity=(1.0, 1.0), acceleration=(5.0, 5.0), jerk=(50.0, 50.0))
    x = np.linspace(0.0, 1.0, 21)
    path = np.column_stack([x, 0.05 * np.sin(np.pi * x)])

    class Corridor:  # a checker whose free space is a 1e-4-wide tube around the path
        def clearance(self, q):
            d = float(corners._polyline_distance(np.asarray(q)[None], path)[0])
            return SimpleNamespace(distance=1e-4 - d)

    tt = time_path(path, lim, checker=Corridor(), tolerance=0.1)
    assert tt.tolerance == 0.0 and tt.waypoints_used == len(path) and tt.collision_free
    assert tt.method == "rest-to-rest (fallback from blend)"
    tried = tt.tolerances_tried
    assert tried[0] == 0.1 and tried[-1] == 0.0 and min(tried[:-1]) >= timing.RETRY_MIN_TOL
    assert all(b == a / 2 for a, b in zip(tried[:-2], tried[1:-1]))
    cut = time_path(path, lim, checker=Corridor(), tolerance=0.1, retry=False)
    assert cut.collision_free is False and "COLLIDES" in cut.message


# ---------------------------------------------------------------------------------------------
# random paths


@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(data=st.data())
def test_random_paths_respect_the_limits(data):
    nq = data.draw(st.integers(1, 7), label="nq")
    n = data.draw(st.integers(1, 10), label="waypoints")
    fl = st.floats
    v = data.draw(st.lists(fl(0.3, 5.0), min_size=nq, max_size=nq), label="velocity")
    a = data.draw(st.lists(fl(0.5, 50.0), min_size=nq, max_size=nq), label="acceleration")
    j = data.draw(st.lists(fl(1.0, 2000.0), min_size=nq, max_size=nq), label="jerk")
    path = np.array(data.draw(st.lists(st.lists(fl(-1.5, 1.5), min_size=nq, max_size=nq),
                                       min_size=n, max_size=n), label="path"))
    method = data.draw(st.sampled_from(["blend", "rest-to-rest", "waypoints"]), label="method")
    tol = data.draw(st.sampled_from([0.0, 0.01, 0.1, 0.5]), label="tolerance")
    lim = TimingLimits(velocity=v, acceleration=a, jerk=j)
    tt = time_path(path, lim, method=method, tolerance=tol)
    assert_within(tt, lim)
    if tt.waypoints_used > 1:
        assert_ends_exact(tt, path)
    else:  # every waypoint within 1e-12 rad of the first: one sample, at rest
        assert len(tt.t) == 1 and np.max(np.abs(path - tt.q[0])) <= 1e-12 and not tt.qd.any()
    assert_continuous_at_joins(tt, lim)
    assert tt.path_deviation(path) <= (0.0 if method == "waypoints" else tol) + 1e-9
    assert tt.limit_check(lim)["violations"] == 0
    if method != "blend":
        assert tt.path_deviation(tt.waypoints) <= 1e-9  # straight, also where phase sync was impossible


def test_chord_solve_equals_phase_synchronization_when_it_exists():
    """The along-the-chord fallback is as fast as Ruckig's phase synchronization."""
    rng = np.random.default_rng(7)
    seen_fallback = False
    for _ in range(40):
        nq = int(rng.integers(2, 7))
        lim = TimingLimits(velocity=rng.uniform(0.5, 3, nq), acceleration=rng.uniform(1, 30, nq),
                           jerk=rng.uniform(10, 1000, nq))
        q0, q1 = rng.uniform(-1, 1, nq), rng.uniform(-1, 1, nq)
        solver = segments._Solver(lim)
        seg = solver.rest_to_rest(q0, q1)
        # the same segment along its chord, always
        d = np.abs(q1 - q0)
        otg, inp, tr = ruckig.Ruckig(1), ruckig.InputParameter(1), ruckig.Trajectory(1)
        inp.current_position, inp.target_position = [0.0], [1.0]
        inp.max_velocity = [float(np.min(np.asarray(lim.velocity) / d))]
        inp.max_acceleration = [float(np.min(np.asarray(lim.acceleration) / d))]
        inp.max_jerk = [float(np.min(np.asarray(lim.jerk) / d))]
        otg.calculate(inp, tr)
        assert seg.duration == pytest.approx(tr.duration, rel=1e-9)
        seen_fallback |= seg.scalar
    assert seen_fallback  # random, unproportional limits do make Ruckig leave phase synchronization


def test_brake_profiles_are_sampled_with_at_time():
    """A start above the velocity limit makes Ruckig brake first; sampling then uses at_time."""
    otg, inp, tr = ruckig.Ruckig(2), ruckig.InputParameter(2), ruckig.Trajectory(2)
    inp.current_position, inp.current_velocity = [0.0, 0.0], [2.0, -1.0]
    inp.target_position = [1.0, 0.5]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [1.0, 1.0], [2.0, 2.0], [10.0, 10.0]
    otg.calculate(inp, tr)
    seg = segments._Segment(tr, np.zeros(2), np.array([1.0, 0.5]), scalar=False)
    assert seg.pieces is None
    t, q, qd, qdd, _ = timed_path._sample([seg], np.array([[0.0, 0.0], [1.0, 0.5]]), 100.0)
    for i in range(1, len(t) - 1):
        p, v, a = tr.at_time(float(t[i]))
        np.testing.assert_allclose(q[i], p, atol=1e-12)
    peaks = segments._peaks([seg], 2)
    assert np.all(peaks[0] >= np.abs(qd).max(axis=0) - 1e-12) and peaks[0][0] == pytest.approx(2.0)


def test_ruckig_boundary_failure_is_retried_within_the_limits():
    """Ruckig 0.19 fails on this move (its length is, to one ulp past, the one that just reaches a_max)."""
    otg, inp, tr = ruckig.Ruckig(1), ruckig.InputParameter(1), ruckig.Trajectory(1)
    inp.current_position, inp.target_position = [0.5], [0.6000000000000001]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [1.0], [5.0], [50.0]
    with pytest.raises(ruckig.RuckigError):
        otg.calculate(inp, tr)
    lim = TimingLimits(velocity=(1.0,), acceleration=(5.0,), jerk=(50.0,))
    tt = time_path(np.array([[0.5], [0.6000000000000001]]), lim)
    assert tt.duration_s == pytest.approx(0.4, rel=1e-6) and "shrunk" in tt.message
    assert_within(tt, lim)
    assert_ends_exact(tt, np.array([[0.5], [0.6000000000000001]]))


def test_reduce_corners():
    path = np.array([[0, 0], [0.5, 0.001], [1, 0], [1, 1], [1.005, 2]], dtype=float)
    assert reduce_corners(path, 0.01).tolist() == [0, 2, 4]
    assert reduce_corners(path, 0.0).tolist() == [0, 1, 2, 3, 4]
    assert reduce_corners(path, 10.0).tolist() == [0, 4]
    assert reduce_corners(path[:1], 0.1).tolist() == [0]


def test_tiny_moves():
    lim = TimingLimits(velocity=(1.0, 1.0), acceleration=(1.0, 1.0), jerk=(1.0, 1.0))
    tt = time_path([[0.0, 0.0], [0.0, 1e-141]], lim)  # below the merge tolerance: nothing to do
    assert tt.duration_s == 0.0 and len(tt.t) == 1
    path = np.array([[0.0, 0.0], [0.0, 1e-9]])  # a real, tiny move: both ends exact
    tt = time_path(path, lim)
    assert tt.duration_s > 0 and len(tt.t) == 2
    assert_ends_exact(tt, path)
    path = np.array([[0.0, 0.0], [0.5, 0.0], [0.5, 1e-13]])  # the end merges, and stays exact
    tt = time_path(path, lim)
    assert tt.waypoints_used == 2
    assert_ends_exact(tt, path)


def test_single_point_and_list_input():
    lim = TimingLimits(velocity=(1.0, 1.0), acceleration=(1.0, 1.0), jerk=(1.0, 1.0))
    tt = time_path([[0.1, 0.2]], lim)
    assert tt.duration_s == 0.0 and tt.q.tolist() == [[0.1, 0.2]]
    tt = time_path([[0.0, 0.0], [0.3, -0.2], [0.3, -0.2]], lim)  # any array-like path, repeats dropped
    assert tt.waypoints_used == 2 and np.array_equal(tt.q[-1], [0.3, -0.2])


def test_csv(cases):
    problem, path, lim, _ = cases["ur5_box"]
    tt = time_path(path, lim)
    text = tt.csv(problem.robot.joint_names)
    lines = text.splitlines()
    names = problem.robot.joint_names
    assert lines[0].split(",") == (["t"] + [f"q_{n}" for n in names] + [f"qd_{n}" for n in names]
                                   + [f"qdd_{n}" for n in names])
    assert len(lines) == len(tt.t) + 1
    data = np.array([[float(x) for x in ln.split(",")] for ln in lines[1:]])
    np.testing.assert_allclose(data[:, 0], tt.t, rtol=1e-9)
    np.testing.assert_allclose(data[:, 1:1 + tt.nq], tt.q, rtol=1e-9, atol=1e-12)
    with pytest.raises(ValueError):
        tt.csv(["a"])


# ---------------------------------------------------------------------------------------------
# never Ruckig's intermediate waypoints (a cloud service in the community version)


def test_module_never_names_intermediate_positions():
    modules = [importlib.import_module(f"{timing.__name__}.{m.name}") for m in pkgutil.iter_modules(timing.__path__)]
    names = {m.__name__.rsplit(".", 1)[-1] for m in modules}
    assert names >= {"limits", "segments", "corners", "trajectory", "timed_path"}, names
    tree = ast.Module(body=[n for mod in [timing, blend, *modules] for n in ast.parse(inspect.getsource(mod)).body],
                      type_ignores=[])
    forbidden = "intermediate_positions"
    for node in ast.walk(tree):
        assert not (isinstance(node, ast.Attribute) and forbidden in node.attr)
        assert not (isinstance(node, ast.Name) and forbidden in node.id)
        assert not (isinstance(node, ast.Constant) and isinstance(node.value, str) and forbidden in node.value)


def test_ruckig_never_gets_intermediate_positions(cases, monkeypatch):
    created, calls = [], []

    class SpyInput(ruckig.InputParameter):
        def __init__(self, dofs):
            super().__init__(dofs)
            created.append(self)

        def __setattr__(self, name, value):
            assert "intermediate" not in name and not name.startswith("per_section"), name
            super().__setattr__(name, value)

    class SpyRuckig(ruckig.Ruckig):
        def calculate(self, inp, traj):
            assert len(inp.intermediate_positions) == 0
            calls.append(1)
            return super().calculate(inp, traj)

    monkeypatch.setattr(ruckig, "InputParameter", SpyInput)
    monkeypatch.setattr(ruckig, "Ruckig", SpyRuckig)
    _, path, lim, _ = cases["paper_task1"]
    for method in ("blend", "rest-to-rest", "waypoints"):
        time_path(path, lim, method=method)
    assert created and calls
    assert all(len(inp.intermediate_positions) == 0 for inp in created)


def test_load_robot_limits_are_usable():
    for name in ("denso_vs6556", "ur5", "panda"):
        lim = TimingLimits.for_robot(load_robot(name))
        assert lim.nq == load_robot(name).nq
    panda = TimingLimits(velocity=tuple(load_robot("panda").velocity_limit), acceleration=PANDA_ACC, jerk=PANDA_JERK)
    assert panda.nq == 7


# ---------------------------------------------------------------------------------------------
# corner blends (method "blend")


def test_blend_closed_forms_match_integration():
    for v, A, J in ((0.3, 10.0, 100.0), (2.0, 10.0, 100.0), (0.999, 10.0, 100.0), (5.0, 3.0, 1000.0)):
        t, P, V, Aa, Jj = blend.blend_pieces(np.zeros(1), np.zeros(1), np.ones(1), v, A, J)
        # g(t): the scalar S-curve, integrated numerically from its jerk pieces
        T = float(t[0].sum())
        assert T == pytest.approx(blend.scurve_time(v, A, J), rel=1e-12)
        ts = np.linspace(0.0, T, 200_001)
        ends = np.cumsum(t[0])
        k = np.minimum(np.searchsorted(ends, ts, side="right"), 6)
        dt = ts - (ends[k] - t[0][k])
        g = V[0][k] + dt * (Aa[0][k] + dt * Jj[0][k] / 2.0)
        acc = Aa[0][k] + dt * Jj[0][k]
        assert g[-1] == pytest.approx(v, rel=1e-9) and abs(acc[-1]) < 1e-9 * A
        assert np.max(np.abs(acc)) <= A * (1 + 1e-12) and np.max(np.abs(Jj)) <= J * (1 + 1e-12)
        half = ts <= T / 2
        G = np.trapezoid(g[half], ts[half])
        assert G == pytest.approx(blend.scurve_half_integral(v, A, J), rel=1e-6)
        # the inverses
        for bn in (0.1, 1.0, 2.0):
            e = bn * blend.scurve_half_integral(v, A, J)
            assert blend.blend_speed_for_deviation(e, bn, A, J) == pytest.approx(v, rel=1e-9)
        assert blend.blend_speed_for_reach(0.5 * v * T, A, J) == pytest.approx(v, rel=1e-9)
        # the shortest speed change: the S-curve's mean speed times its duration
        assert blend.change_distance(1.0, 1.0 + v, A, J) == pytest.approx((1.0 + v / 2) * T, rel=1e-12)


def test_blend_passes_its_corner_within_the_bound_and_keeps_the_limits():
    """One 2-joint corner: the blend's distance to the corner polyline is the closed-form e, at most."""
    lim = TimingLimits(velocity=(2.0, 1.5), acceleration=(8.0, 6.0), jerk=(200.0, 100.0))
    for angle in (0.2, 1.0, 1.57, 2.5, 3.1):
        w = np.array([[0.0, 0.0], [1.0, 0.0], [1.0 + math.cos(angle), math.sin(angle)]])
        for tol in (0.001, 0.01, 0.05):
            tt = time_path(w, lim, tolerance=tol)
            assert tt.method == "blend" and tt.waypoints_used == 3
            dev = tt.path_deviation(w)
            assert dev <= tol * (1 + 1e-9)
            assert tt.limit_check(lim)["violations"] == 0
            rest = time_path(w, lim, tolerance=tol, method="rest-to-rest")
            assert tt.duration_s <= rest.duration_s * (1 + 1e-12)  # a corner is blended only where faster
            _, qd, _ = tt.state_at(tt.waypoint_times_s[1])
            if len(tt._segments) == 3:  # blended (chord, blend, chord): faster, and no stop below 2 rad
                assert tt.duration_s < rest.duration_s
                assert np.linalg.norm(qd) > 0.05 or angle >= 2
            else:  # stopped on it: exactly rest-to-rest
                assert np.linalg.norm(qd) < 1e-9 and len(tt._segments) == 2
                assert tt.duration_s == pytest.approx(rest.duration_s, rel=1e-9)
    # small and moderate turns are blended with a tolerance of 0.01 rad
    for angle in (0.2, 1.0, 1.57):
        w = np.array([[0.0, 0.0], [1.0, 0.0], [1.0 + math.cos(angle), math.sin(angle)]])
        assert time_path(w, lim).duration_s < 0.99 * time_path(w, lim, method="rest-to-rest").duration_s


@pytest.mark.parametrize("name", SCENARIOS)
def test_blend_beats_rest_to_rest_on_the_shipped_paths(cases, name):
    _, path, lim, checker = cases[name]
    bl = time_path(path, lim, checker=checker)
    rr = time_path(path, lim, checker=checker, method="rest-to-rest")
    assert bl.method == "blend" and bl.collision_free
    assert bl.duration_s < 0.9 * rr.duration_s
    assert bl.path_deviation(path) <= DEFAULT_TOLERANCE * (1 + 1e-9)
    check = bl.limit_check(lim)
    assert check["violations"] == 0 and check["rate_hz"] == 1000.0
    assert check["samples"] >= 1000 * bl.duration_s


def test_limit_check_finds_a_violation(cases):
    """The 1 kHz check can fail: the same trajectory against 10 % lower limits, or with one jerk spike."""
    _, path, lim, _ = cases["paper_task1"]
    tt = time_path(path, lim)
    low = lim.scaled(1.0, 0.9)
    assert tt.limit_check(low)["violations"] > 0 and tt.limit_check(low)["max_acceleration_ratio"] > 1.04
    tight_v = TimingLimits(velocity=tuple(0.2 * x for x in lim.velocity), acceleration=lim.acceleration,
                           jerk=lim.jerk)
    assert tt.limit_check(tight_v)["max_velocity_ratio"] > 1.0
    # positions alone: a 1e-6 rad bump in one sample is a third difference of 3e3 rad/s^3 at 1 kHz
    bumped = TimedTrajectory(t=np.arange(200) / 1000.0, q=np.zeros((200, 6)), qd=np.zeros((200, 6)),
                             qdd=np.zeros((200, 6)), duration_s=0.199, compute_time_s=0.0, waypoints_used=2,
                             tolerance=0.0, method="test")
    assert bumped.limit_check(lim)["violations"] == 0
    bumped.q[100, 0] = 1e-6
    assert bumped.limit_check(lim)["violations"] > 0
