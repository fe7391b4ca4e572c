"""NEO as an external peer (vfplan_pin.bench.neo): kinematics against Pinocchio, the damper gradient
against finite differences of Coal's distance, limits, and closed-loop runs."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

pytest.importorskip("roboticstoolbox")
pytest.importorskip("qpsolvers")

from vfplan_pin.bench.neo import NeoController, NeoParams, neo_available, rtb_robot, run_neo  # noqa: E402
from vfplan_pin.io.robot_file import load_robot  # noqa: E402
from vfplan_pin.io.scenario import build_problem, load_scenario  # noqa: E402
from vfplan_pin.model.collision import CollisionChecker  # noqa: E402
from vfplan_pin.model.motion import LinearMotion  # noqa: E402
from vfplan_pin.model.obstacles import ObstacleSpec, Pose, build_obstacle  # noqa: E402

pytestmark = pytest.mark.skipif(not neo_available(), reason="qpsolvers has no quadprog")

SCENARIOS = __import__("pathlib").Path(__file__).resolve().parents[1] / "scenarios"


@pytest.fixture(scope="module")
def ur5():
    return load_robot("ur5")


@pytest.fixture(scope="module")
def panda():
    return load_robot("panda")


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_rtb_kinematics_match_pinocchio(name):
    robot = load_robot(name)
    ctl = NeoController(robot, [])
    data = robot.model.createData()
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(robot.lower, robot.upper)
        np.testing.assert_allclose(ctl.ee_position(q), robot.ee_position(q), rtol=0, atol=1e-9)
        J = pin.computeFrameJacobian(robot.model, data, q, robot.ee_frame_id, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(ctl.ee_jacobian(q), J, rtol=0, atol=1e-9)
    # the joint limits rtb read from the same URDF are the robot's
    r = rtb_robot(robot)
    np.testing.assert_allclose(r.qlim[:, ctl.perm], np.vstack([robot.lower, robot.upper]), atol=1e-12)


def test_manipulability_and_joint_damper_match_rtb(panda):
    ctl = NeoController(panda, [])
    r = ctl.rtb
    rng = np.random.default_rng(4)
    for _ in range(5):
        q = rng.uniform(panda.lower + 0.3, panda.upper - 0.3)
        qr = np.zeros(r.n)
        qr[ctl.perm] = q
        ref = r.jacobm(qr, end=panda.ee_frame).ravel()
        np.testing.assert_allclose(ctl.manipulability_jacobian(q), ref, rtol=1e-9, atol=1e-12)
    # near the limits: the same rows as rtb's joint_velocity_damper (ps 0.05, pi 0.9)
    q = np.array(panda.lower) + np.array([0.1, 2.0, 0.5, 2.0, 0.02, 2.0, 3.0])
    q[1] = panda.upper[1] - 0.3
    A, b = ctl.joint_damper(q)
    qr = np.zeros(r.n)
    qr[ctl.perm] = q
    Ar, br = r.joint_velocity_damper(qr, 0.05, 0.9, panda.nq)
    active = np.flatnonzero(np.abs(Ar).sum(axis=1) > 0)
    assert len(active) == len(b)
    for i in active:
        k = int(np.flatnonzero(A[:, i])[0])
        assert A[k, i] == Ar[i, i]
        assert b[k] == pytest.approx(br[i], abs=1e-12)


def _fd_rows(ctl, q, keys, eps=1e-6):
    """Central differences of the signed distance of pairs ``keys`` at ``q``."""
    out = np.zeros((len(keys), len(q)))
    for i in range(len(q)):
        dq = np.zeros(len(q))
        dq[i] = eps
        dp, _, _, ip = ctl.damper_rows(q + dq, within=10.0)
        dm, _, _, im = ctl.damper_rows(q - dq, within=10.0)
        for r, k in enumerate(keys):
            out[r, i] = (dp[ip.index(k)] - dm[im.index(k)]) / (2 * eps)
    return out


@pytest.mark.parametrize("shape", ["sphere", "box"])
def test_damper_gradient_is_the_distance_gradient(ur5, shape):
    if shape == "sphere":
        spec = ObstacleSpec(name="ob", type="sphere", radius=0.08, pose=Pose(position=(0.45, 0.25, 0.35)))
    else:
        spec = ObstacleSpec(name="ob", type="box", size=(0.1, 0.3, 0.2),
                            pose=Pose(position=(0.5, 0.2, 0.3), quaternion=(0.1, 0.2, 0.0, 0.97)))
    ctl = NeoController(ur5, [spec])
    rng = np.random.default_rng(5)
    q0 = np.array([0, -1.5708, 1.5708, -1.5708, -1.5708, 0])
    checked = 0
    for _ in range(6):
        q = q0 + rng.uniform(-0.3, 0.3, 6)
        d, Jd, _, idx = ctl.damper_rows(q, within=10.0)
        keep = [r for r in range(len(idx)) if d[r] > 1e-3 and np.linalg.norm(Jd[r]) > 1e-2]
        fd = _fd_rows(ctl, q, [idx[r] for r in keep])
        for row, r in zip(fd, keep):
            err = np.linalg.norm(row - Jd[r]) / np.linalg.norm(Jd[r])
            assert err < 1e-4, (ctl.pair_names[idx[r]], err)
            checked += 1
    assert checked >= 10


def test_moving_obstacle_approach_term_sign(ur5):
    q = np.array([0, -1.5708, 1.5708, -1.5708, -1.5708, 0])
    ee = ur5.ee_position(q)
    centre = ee + np.array([0.0, 0.2, 0.0])
    towards = ObstacleSpec(name="ball", type="sphere", radius=0.05, pose=Pose(position=tuple(centre)),
                           motion=LinearMotion(velocity=(0.0, -0.3, 0.0)))
    ctl = NeoController(ur5, [towards])
    d, _, vn, idx = ctl.damper_rows(q, 0.0)
    assert len(d) and np.all(vn > 0.0)  # approaching: n (obstacle -> link) . v_o > 0 tightens the damper
    # the parts move in place: at t = 0.2 s the ball is 6 cm closer
    d2, _, _, idx2 = ctl.damper_rows(q, 0.2)
    common = [k for k in idx if k in idx2]
    assert common
    for k in common:
        assert d2[idx2.index(k)] < d[idx.index(k)] - 0.03


def test_velocity_limits_are_respected(ur5):
    q0 = np.array([0, -1.5708, 1.5708, -1.5708, -1.5708, 0])
    target = ur5.ee_position(q0) + np.array([-0.2, -0.3, -0.1])
    limits = np.full(6, 0.25)
    run = run_neo(ur5, [], q0, target, duration_s=1.0, velocity_limits=limits)
    assert run.status == "completed"
    assert np.abs(run.qd).max() <= 0.25 + 1e-12
    assert np.abs(run.qd).max() > 0.2  # the limit binds: the test means something
    np.testing.assert_allclose(run.q[1:], run.q[:-1] + run.qd / 250.0, atol=1e-15)
    assert run.t.shape == (251,) and run.cycle_us.shape == (250,) and np.all(run.cycle_us > 0)


def test_free_scene_reaches_a_reachable_target(ur5):
    q0 = np.array([0, -1.5708, 1.5708, -1.5708, -1.5708, 0])
    target = ur5.ee_position(np.array([-0.8, -1.2, 1.9, -2.0, -1.5, 0.3]))
    run = run_neo(ur5, [], q0, target, rate_hz=250.0, duration_s=20.0, stop_at_goal=True)
    assert run.status == "completed", run.status
    assert run.reached_time_s is not None and run.reached_time_s < 20.0
    assert np.linalg.norm(ur5.ee_position(run.q[-1]) - target) <= 0.005
    assert run.infeasible_cycles == 0


def test_box_scene_reaches_without_touching():
    """ur5_box: the pillar stands across the straight line to the target; NEO must go round it."""
    problem = build_problem(load_scenario(SCENARIOS / "ur5_box.yaml"))
    robot, sc = problem.robot, problem.scenario
    target = np.array(problem.targets[0].position)
    run = run_neo(robot, sc.obstacles, problem.start, target, allowed_contacts=sc.allowed_contacts,
                  stop_at_goal=True)
    assert run.status == "completed", run.status
    assert run.reached_time_s is not None and run.reached_time_s < 20.0
    assert run.stopped_cycles == 0 and run.elastic_cycles == 0
    # the shoulder's bodies are not paired with the bench they are mounted on: no damper is unmet
    assert run.unsatisfiable_pairs == {}
    checker = CollisionChecker(robot, problem.obstacles, sc.allowed_contacts, self_collision=False)
    clearance = checker.path_clearance(run.q[::5])
    assert clearance.min() > 0.0
    # the pillar itself is kept beyond ds (the dampers' stopping distance), up to one cycle's step
    pillar = CollisionChecker(robot, [build_obstacle(sc.obstacles[1])], self_collision=False)
    assert pillar.path_clearance(run.q[::5]).min() > NeoParams().ds - 0.005


def test_bad_inputs(ur5):
    with pytest.raises(ValueError):
        run_neo(ur5, [], np.zeros(5), np.zeros(3))
    with pytest.raises(ValueError):
        NeoParams(di=0.05, ds=0.1)
    pts = ObstacleSpec(name="cloud", type="points", file="/nonexistent.npy")
    run = run_neo(ur5, [pts], np.zeros(6), np.array([0.3, 0.0, 0.3]), duration_s=0.1)
    assert run.status.startswith("error") and run.q.shape == (1, 6)


def test_the_shoulder_is_not_paired_with_its_mounting_bench(ur5):
    bench = ObstacleSpec(name="bench", type="box", size=(1.2, 1.2, 0.05), pose=Pose(position=(0.0, 0.0, -0.025)))
    allowed = [("base_link", "bench")]
    names = set(NeoController(ur5, [bench], allowed_contacts=allowed).pair_names)
    assert ("shoulder_link", "bench") not in names and ("upper_arm_link", "bench") not in names
    assert ("forearm_link", "bench") in names and ("wrist_1_link", "bench") in names
    every = set(NeoController(ur5, [bench], NeoParams(mount_exempt_joints=0), allowed_contacts=allowed).pair_names)
    assert ("shoulder_link", "bench") in every and ("upper_arm_link", "bench") in every
    # a run on the bench: no cycle is infeasible (with every pair, each one was: the shoulder 24 mm over it)
    q0 = np.array([0, -1.5708, 1.5708, 0, 1.5708, 0])
    target = ur5.ee_position(q0) + np.array([-0.1, 0.15, -0.05])
    run = run_neo(ur5, [bench], q0, target, duration_s=1.0, allowed_contacts=allowed)
    assert run.infeasible_cycles == 0
    run = run_neo(ur5, [bench], q0, target, duration_s=0.2, allowed_contacts=allowed,
                  params=NeoParams(mount_exempt_joints=0))
    assert run.infeasible_cycles == run.qd.shape[0]


def test_an_arm_at_rest_steps_aside_from_a_box_coming_at_it(ur5):
    """The dampers carry the obstacle's velocity along the normal: holding its target, the arm moves away."""
    q0 = np.array([0, -1.5708, 1.5708, 0, 1.5708, 0])
    ee = ur5.ee_position(q0)
    box = ObstacleSpec(name="box", type="box", size=(0.08, 0.08, 0.08),
                       pose=Pose(position=tuple(ee + [0.0, 0.45, 0.0])), motion=LinearMotion(velocity=(0.0, -0.3, 0.0)))
    run = run_neo(ur5, [box], q0, ee, duration_s=2.0)
    assert run.stopped_cycles == 0
    checker = CollisionChecker(ur5, [build_obstacle(box)], self_collision=False)
    from vfplan_pin.model.scene_motion import MovingScene

    scene = MovingScene(checker.obstacles)
    scene.attach(checker)
    clearance = []
    for t, q in zip(run.t, run.q):
        scene.update(float(t))
        clearance.append(checker.clearance(q).distance)
    scene.update(0.0)
    assert min(clearance) > 0.0
    assert np.linalg.norm(run.q[-1] - q0) > 0.1  # it did move: a box at rest would have been met at the tool


def test_infeasible_cycles_keep_the_obstacle_velocity():
    """Panda problem 0 of the random family: from 1.76 s the dampers and the joint-limit dampers conflict.  The
    fallback (joint dampers to a stopping angle of 0, then elastic obstacle dampers) keeps each damper's
    obstacle-velocity term, and the arm keeps clear of the box (clipping every damper at 0 let it be hit at 1.93 s)."""
    from vfplan_pin.bench import dynamic

    dp = dynamic.make_problems("panda", 1, seed=0)[0]
    pb = dp.problem()
    run = run_neo(pb.robot, [ob.spec for ob in pb.obstacles], pb.start, np.asarray(pb.targets[0].position),
                  duration_s=2.4, allowed_contacts=pb.scenario.allowed_contacts)
    assert run.infeasible_cycles > 0 and run.elastic_cycles > 0 and run.stopped_cycles == 0
    ft, fq = dynamic._fine(run.t, run.q, 4)
    chk = dynamic._judge(pb, ft, fq)
    assert chk.collision_time_s is None
