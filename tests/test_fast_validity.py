"""The sphere filter answers exactly what Coal answers, and the compiled kinematics are Pinocchio's.

* the sphere centres' kinematics against Pinocchio, to 1e-12 m, on every robot (and on a model with
  unaligned revolute and prismatic joints);
* the point-to-primitive distances and witnesses against Coal;
* the three-way answer against :meth:`CollisionChecker.in_collision` on many states per robot: seeded
  uniform ones, and the states OMPL asks about while planning MotionBenchMaker problems; with a margin,
  scene only; against every obstacle kind (box, plate, sphere, cylinder, capsule, mesh, points);
* whole edges and paths in one call, against the state-by-state answers; plans identical with and
  without the filter; an obstacle that moves is seen where it is.

The full 100,000-state comparison per robot is ``benchmarks/fast_validity_equivalence.py``.
"""

from __future__ import annotations

import os
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest

from vfplan_pin import build_problem, load_robot, load_scenario
from vfplan_pin.io import moveit
from vfplan_pin.model import sphere_kernels as sk
from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.model.fast_validity import FastValidity, bisection_order, fast_validity
from vfplan_pin.model.obstacles import ObstacleSpec, Pose, build_obstacle
from vfplan_pin.model.paths import certify_path

REPO = Path(__file__).resolve().parent.parent
SCENARIOS = REPO / "scenarios"
DATA = Path(os.environ.get(moveit.DATA_ENV) or REPO.parent / "shared" / "data" / "motionbenchmaker")
HAVE_MBM = DATA.is_dir()
needs_mbm = pytest.mark.skipif(not HAVE_MBM, reason=f"MotionBenchMaker data not found at {DATA}")
N_STATES = 20_000


def _agree(fv: FastValidity, chk: CollisionChecker, Q: np.ndarray, margin: float = 0.0,
           scene_only: bool = False) -> np.ndarray:
    """Classify ``Q``; assert every proven answer is Coal's; return the classes."""
    if scene_only:
        st = np.array([fv.classify(q, margin, True) for q in Q])
    else:
        st = fv.classify_many(Q, margin)
    ref = np.array([chk.in_collision(q, margin, scene_only) for q in Q])
    wrong_free = np.flatnonzero((st == sk.VALID) & ref)
    wrong_hit = np.flatnonzero((st == sk.INVALID) & ~ref)
    assert len(wrong_free) == 0, f"{len(wrong_free)} said free, Coal finds a collision, e.g. {Q[wrong_free[:1]]}"
    assert len(wrong_hit) == 0, f"{len(wrong_hit)} said in collision, Coal finds none, e.g. {Q[wrong_hit[:1]]}"
    return st


def _uniform(robot, n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(robot.lower, robot.upper, (n, robot.nq))


def _ompl_states(problem, goal, seed: int, n: int) -> np.ndarray:
    """The states OMPL's validity checker is asked about while RRTConnect plans (Coal-only run)."""
    from vfplan_pin.adapters.ompl import plan_global
    from vfplan_pin.adapters.ompl.space import CoalValidityChecker

    seen: list[np.ndarray] = []
    real = CoalValidityChecker.is_valid

    def recording(self, q):
        if len(seen) < n:
            seen.append(np.array(q, float))
        return real(self, q)

    CoalValidityChecker.is_valid = recording  # type: ignore[method-assign]
    try:
        plan_global(problem.robot, problem.obstacles, problem.start, goal, seed=seed, iterations=20_000,
                    time_limit=30.0, checker=problem.checker, validity="coal")
    finally:
        CoalValidityChecker.is_valid = real  # type: ignore[method-assign]
    return np.array(seen).reshape(-1, problem.robot.nq)


# ----------------------------------------------------------------------
# kinematics
def _robots():
    out = [load_robot(n) for n in ("denso_vs6556", "ur5", "panda")]
    if HAVE_MBM:
        out += [moveit.mbm_robot(n, DATA) for n in ("panda", "ur5")]
    return out


@pytest.mark.parametrize("robot", _robots(), ids=lambda r: r.name)
def test_sphere_centres_follow_pinocchio(robot):
    fv = FastValidity(CollisionChecker(robot, []))
    assert fv.supported
    data = robot.model.createData()
    joint_of, local = fv._seg_geo["sph_joint"], fv._seg_geo["sph_c"]
    for q in _uniform(robot, 300, 1):
        pin.forwardKinematics(robot.model, data, q)
        ref = np.array([data.oMi[int(j)].act(c) for j, c in zip(joint_of, local)])
        assert np.max(np.abs(fv.sphere_centres(q) - ref)) < 1e-12


def test_kinematics_of_unaligned_and_prismatic_joints():
    model = pin.Model()
    rng = np.random.default_rng(2)
    parent = 0
    joints = [pin.JointModelRevoluteUnaligned(*(v / np.linalg.norm(v))) for v in rng.normal(size=(2, 3))]
    v = rng.normal(size=3)
    joints += [pin.JointModelPX(), pin.JointModelPrismaticUnaligned(*(v / np.linalg.norm(v)))]
    joints += [pin.JointModelRX(), pin.JointModelRY(), pin.JointModelRZ(), pin.JointModelPY(), pin.JointModelPZ()]
    for k, jm in enumerate(joints):
        placement = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3) * 0.3)
        parent = model.addJoint(parent, jm, placement, f"j{k}")
    data = model.createData()
    nj = model.njoints
    kinds = {"JointModelRevoluteUnaligned": sk.J_R, "JointModelPX": sk.J_PX, "JointModelPrismaticUnaligned": sk.J_P,
             "JointModelRX": sk.J_RX, "JointModelRY": sk.J_RY, "JointModelRZ": sk.J_RZ, "JointModelPY": sk.J_PY,
             "JointModelPZ": sk.J_PZ}
    kind = np.array([0] + [kinds[model.joints[j].shortname()] for j in range(1, nj)], dtype=np.int64)
    axis = np.zeros((nj, 3))
    for j in range(1, nj):
        if kind[j] in (sk.J_R, sk.J_P):
            axis[j] = model.joints[j].extract().axis
    R0 = np.array([model.jointPlacements[j].rotation for j in range(nj)])
    p0 = np.array([model.jointPlacements[j].translation for j in range(nj)])
    parents = np.array(list(model.parents), dtype=np.int64)
    iq = np.array([0] + [model.joints[j].idx_q for j in range(1, nj)], dtype=np.int64)
    R, p = np.zeros((nj, 3, 3)), np.zeros((nj, 3))
    for q in rng.uniform(-3, 3, (200, model.nq)):
        pin.forwardKinematics(model, data, q)
        sk.forward_kinematics(q, parents, kind, axis, R0, p0, iq, R, p)
        for j in range(1, nj):
            assert np.max(np.abs(R[j] - data.oMi[j].rotation)) < 1e-12
            assert np.max(np.abs(p[j] - data.oMi[j].translation)) < 1e-12


# ----------------------------------------------------------------------
# distances to primitives
@pytest.mark.parametrize("shape, kernel", [
    (coal.Box(0.3, 0.2, 0.1), "box"), (coal.Cylinder(0.1, 0.4), "cylinder"), (coal.Capsule(0.08, 0.3), "capsule"),
    (coal.Sphere(0.12), "sphere")])
def test_point_distances_match_coal(shape, kernel):
    rng = np.random.default_rng(3)
    R = pin.exp3(rng.normal(size=3))
    t = rng.normal(size=3) * 0.1
    tf = coal.Transform3s(R, t)
    probe = coal.Sphere(1e-4)
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    w = np.zeros(3)
    for x in t + rng.uniform(-0.4, 0.4, (400, 3)):
        if kernel == "box":
            d = sk.point_box(x, R, t, np.asarray(shape.halfSide), w)
        elif kernel == "cylinder":
            d = sk.point_cylinder(x, R, t, shape.radius, shape.halfLength, w)
        elif kernel == "capsule":
            d = sk.point_capsule(x, R, t, shape.radius, shape.halfLength, w)
        else:
            d = sk.point_sphere(x, t, shape.radius, w)
        res = coal.DistanceResult()
        ref = coal.distance(probe, coal.Transform3s(np.eye(3), x), shape, tf, req, res) + 1e-4
        if ref > 1e-3:  # outside: Coal's distance is exact there; inside it is EPA's depth
            assert d == pytest.approx(ref, abs=1e-6)
            assert np.linalg.norm(w - x) == pytest.approx(d, abs=1e-9)  # the witness is the closest point
        else:
            assert d == pytest.approx(ref, abs=1e-4)


# ----------------------------------------------------------------------
# the three-way answer against Coal
def _scene_all_kinds(tmp_path: Path):
    """The Panda among a box, a plate with holes, a sphere, a cylinder, a capsule, a mesh and a cloud."""
    robot = load_robot("panda")
    rng = np.random.default_rng(4)
    cloud = rng.normal(size=(600, 3)) * 0.05 + np.array([0.45, -0.35, 0.45])
    np.save(tmp_path / "cloud.npy", cloud)
    mesh_file = robot.collision_model.geometryObjects[3].meshPath
    pose = lambda *p: Pose(position=p)  # noqa: E731
    specs = [
        ObstacleSpec(name="bench", type="box", size=(1.2, 1.2, 0.1), pose=pose(0.3, 0.0, -0.05)),
        ObstacleSpec(name="plate", type="plate", size=(0.02, 0.8, 0.8), pose=pose(0.55, 0.0, 0.5),
                     holes=(((0.0, 0.1), (0.25, 0.2)),)),
        ObstacleSpec(name="ball", type="sphere", radius=0.1, pose=pose(0.3, 0.4, 0.6)),
        ObstacleSpec(name="post", type="cylinder", radius=0.05, length=0.8, pose=pose(-0.3, 0.3, 0.4)),
        ObstacleSpec(name="bar", type="capsule", radius=0.04, length=0.6,
                     pose=Pose(position=(-0.2, -0.4, 0.7), quaternion=(0.7071068, 0.0, 0.0, 0.7071068))),
        ObstacleSpec(name="part", type="mesh", file=str(mesh_file), pose=pose(0.0, -0.5, 0.3)),
        ObstacleSpec(name="cloud", type="points", file=str(tmp_path / "cloud.npy")),
    ]
    obstacles = [build_obstacle(s) for s in specs]
    return robot, obstacles


def test_every_obstacle_kind_agrees_with_coal(tmp_path):
    robot, obstacles = _scene_all_kinds(tmp_path)
    chk = CollisionChecker(robot, obstacles, allowed_contacts=[("panda_link0", "bench")])
    fv = FastValidity(chk)
    kinds = set(fv._parts()["pk"].tolist())
    assert kinds == {sk.KIND_BOX, sk.KIND_SPHERE, sk.KIND_CYLINDER, sk.KIND_CAPSULE, sk.KIND_BALLS}
    Q = _uniform(robot, N_STATES // 2, 5)
    st = _agree(fv, chk, Q)
    # the filter decides most states, both ways
    assert np.mean(st == sk.VALID) > 0.3 and np.mean(st == sk.INVALID) > 0.1 and np.mean(st == sk.UNDECIDED) < 0.3
    _agree(fv, chk, Q[:3000], margin=0.02)
    _agree(fv, chk, Q[:2000], scene_only=True)


@pytest.mark.parametrize("scenario", ["paper_task1", "ur5_box", "panda_box"])
def test_shipped_scenes_agree_with_coal(scenario):
    problem = build_problem(load_scenario(SCENARIOS / f"{scenario}.yaml"))
    chk = problem.checker
    fv = fast_validity(chk)
    st = _agree(fv, chk, _uniform(problem.robot, N_STATES, 6))
    assert np.mean(st != sk.UNDECIDED) > 0.7
    _agree(fv, chk, _uniform(problem.robot, 3000, 7), margin=0.01)


@needs_mbm
@pytest.mark.parametrize("robot", ["panda", "ur5"])
def test_mbm_states_agree_with_coal(robot):
    """Uniform states and the states OMPL asks about on two families, 20,000 in all per robot."""
    from vfplan_pin.bench.mbm import load_mbm_problem, problem_seed

    total = 0
    for fam in ("bookshelf_small", "cage"):
        problem, goal, validity, chk = load_mbm_problem(robot, fam, 1, str(DATA))
        assert validity["valid"]
        fv = fast_validity(chk)
        planned = _ompl_states(problem, goal, problem_seed(0, robot, fam, 1), 4000)
        assert len(planned) > 500
        Q = np.vstack([planned, _uniform(problem.robot, N_STATES // 2 - len(planned), 8)])
        st = _agree(fv, chk, Q)
        total += len(Q)
        # on the planner's states the spheres decide nearly everything
        assert np.mean(st[:len(planned)] == sk.UNDECIDED) < 0.1
    assert total >= N_STATES


# ----------------------------------------------------------------------
# edges and paths in one call
def test_edges_agree_with_the_state_by_state_check():
    problem = build_problem(load_scenario(SCENARIOS / "panda_box.yaml"))
    chk = problem.checker
    fv = FastValidity(chk)
    rng = np.random.default_rng(9)
    r = problem.robot
    n_bad = 0
    for _ in range(300):
        q1, q2 = rng.uniform(r.lower, r.upper, (2, r.nq))
        q2 = q1 + (q2 - q1) * rng.uniform(0.02, 0.3)
        nd = int(rng.integers(0, 40))
        states = [fv._state(q1, q2, i, max(nd, 1)) for i in bisection_order(max(nd, 1))]
        ref = all(not chk.in_collision(q) for q in states)
        assert fv.motion_valid(q1, q2, nd) == ref
        n_bad += not ref
    assert 30 < n_bad < 270  # both answers are exercised


def test_bisection_order_is_a_permutation():
    for nd in (1, 2, 3, 10, 37):
        o = bisection_order(nd)
        assert o[0] == nd and sorted(o.tolist()) == list(range(1, nd + 1))


def test_certification_in_one_call_agrees():
    problem = build_problem(load_scenario(SCENARIOS / "ur5_box.yaml"))
    chk = problem.checker
    rng = np.random.default_rng(10)
    r = problem.robot
    failing = 0
    for _ in range(40):
        path = rng.uniform(r.lower, r.upper, (5, r.nq)) * 0.5
        for margin in (0.0, 0.01):
            for first in (False, True):
                a = certify_path(chk, path, 0.02, stop_at_first=first, margin=margin, spheres=False)
                b = certify_path(chk, path, 0.02, stop_at_first=first, margin=margin, spheres=True)
                fv = fast_validity(chk)
                n0 = fv.states
                c = certify_path(chk, path, 0.02, stop_at_first=first, margin=margin)  # the checker has spheres now
                assert fv.states > n0  # the default used them
                assert a == b == c
        failing += bool(a)
    assert 0 < failing < 40


def test_certification_uses_spheres_only_where_the_checker_has_them():
    problem = build_problem(load_scenario(SCENARIOS / "ur5_box.yaml"))
    chk = CollisionChecker(problem.robot, problem.obstacles)
    path = np.zeros((2, problem.robot.nq))
    path[1, 0] = 0.3
    certify_path(chk, path)
    assert getattr(chk, "_fast_validity", None) is None  # nothing fitted by a default certification
    fv = fast_validity(chk)
    n0 = fv.states
    certify_path(chk, path, spheres=False)
    assert fv.states == n0  # Coal alone when asked


def test_moved_obstacle_is_seen_where_it_is():
    problem = build_problem(load_scenario(SCENARIOS / "panda_box.yaml"))
    chk = problem.checker
    fv = FastValidity(chk)
    Q = _uniform(problem.robot, 2000, 11)
    before = fv.classify_many(Q)
    k = next(i for i, o in enumerate(chk.obstacles) if o.name == "pillar")
    ob = chk.obstacles[k]
    ob.placements = [pin.SE3(pl.rotation, pl.translation + np.array([-0.25, 0.1, 0.0])) for pl in ob.placements]
    chk.obstacles_moved([k])
    after = _agree(fv, chk, Q)
    assert np.any(before != after)


def test_unsupported_joints_leave_everything_to_coal():
    robot = load_robot("panda")
    chk = CollisionChecker(robot, [])
    fv = FastValidity(chk)
    fv.supported = False
    q = _uniform(robot, 1, 12)[0]
    assert fv.classify(q) == sk.UNDECIDED and fv.in_collision(q) == chk.in_collision(q)
    assert fv.motion_valid(q, q + 0.1, 5) == all(not chk.in_collision(fv._state(q, q + 0.1, i, 5))
                                                 for i in range(1, 6))


@needs_mbm
@pytest.mark.parametrize("robot, family, index", [("panda", "bookshelf_small", 2), ("ur5", "table_pick", 1)])
def test_plans_are_the_same_with_and_without_spheres(robot, family, index):
    from vfplan_pin.adapters.ompl import plan_global
    from vfplan_pin.bench.mbm import load_mbm_problem, problem_seed

    problem, goal, validity, _ = load_mbm_problem(robot, family, index, str(DATA))
    seed = problem_seed(0, robot, family, index)
    plans = [plan_global(problem.robot, problem.obstacles, problem.start, goal, seed=seed, iterations=20_000,
                         time_limit=30.0, checker=problem.checker, validity=v) for v in ("coal", "spheres")]
    a, b = plans
    assert a.status == b.status and a.success
    np.testing.assert_array_equal(a.raw_path, b.raw_path)
    np.testing.assert_array_equal(a.path, b.path)
    assert a.iterations_used == b.iterations_used
