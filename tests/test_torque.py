"""Forces to joint torques, eqs (17)-(21): tau = J^T F.

The reference is virtual work, computed without any Jacobian: a force F at a
point p(q) fixed in a body does work F . dp, so tau_i = F . dp/dq_i, and
dp/dq_i is taken by central finite differences of forward kinematics.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from vfplan_pin.forces.eq17_21_torques import PointForce, joint_torques, point_jacobian
from vfplan_pin.io.robot_file import load_robot

ROBOTS = ["denso_vs6556", "ur5", "panda"]
H = 1e-6


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request):
    return load_robot(request.param)


def random_q(model: pin.Model, rng: np.random.Generator) -> np.ndarray:
    lo = np.maximum(model.lowerPositionLimit, -np.pi)
    hi = np.minimum(model.upperPositionLimit, np.pi)
    return rng.uniform(lo, hi)


def body_point(model: pin.Model, q: np.ndarray, joint: int, p_local: np.ndarray) -> np.ndarray:
    """World position of a point given in the frame of ``joint``, by forward kinematics only."""
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    return data.oMi[joint].act(p_local).copy()


def fd_point_jacobian(model: pin.Model, q: np.ndarray, joint: int, p_local: np.ndarray) -> np.ndarray:
    J = np.zeros((3, model.nv))
    for i in range(model.nv):
        dv = np.zeros(model.nv)
        dv[i] = H
        p_plus = body_point(model, pin.integrate(model, q, dv), joint, p_local)
        p_minus = body_point(model, pin.integrate(model, q, -dv), joint, p_local)
        J[:, i] = (p_plus - p_minus) / (2 * H)
    return J


def virtual_work_torque(model, q, loads):
    """loads: list of (joint, p_local, F).  tau_i = sum F . dp/dq_i."""
    tau = np.zeros(model.nv)
    for joint, p_local, f in loads:
        tau += fd_point_jacobian(model, q, joint, p_local).T @ f
    return tau


def prepared(model, q):
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    return data


def point_forces(model, data, loads, source="test"):
    return [PointForce(j, data.oMi[j].act(p_local), np.asarray(f, float), source) for j, p_local, f in loads]


def test_single_force_matches_virtual_work(robot):
    model = robot.model
    rng = np.random.default_rng(10)
    for _ in range(4):
        q = random_q(model, rng)
        data = prepared(model, q)
        for joint in range(1, model.njoints):
            p_local = rng.uniform(-0.3, 0.3, 3)
            f = rng.normal(size=3) * 50.0
            loads = [(joint, p_local, f)]
            tau = joint_torques(model, data, point_forces(model, data, loads))
            tau_fd = virtual_work_torque(model, q, loads)
            assert tau.shape == (model.nv,)
            scale = np.linalg.norm(f) * (1.0 + np.linalg.norm(data.oMi[joint].act(p_local)))
            np.testing.assert_allclose(tau, tau_fd, rtol=1e-6, atol=1e-6 * scale)
            # joints downstream of the body get no torque from it
            assert np.all(tau[model.joints[joint].idx_v + 1:] == 0.0)


def test_sum_of_forces_matches_virtual_work(robot):
    model = robot.model
    rng = np.random.default_rng(11)
    for _ in range(4):
        q = random_q(model, rng)
        data = prepared(model, q)
        n = model.njoints - 1
        # several bodies, two forces on the last body and two on a middle one
        joints = [n, n, max(1, n // 2), max(1, n // 2), 1, 2]
        loads = [(j, rng.uniform(-0.2, 0.2, 3), rng.normal(size=3) * 30.0) for j in joints]
        forces = point_forces(model, data, loads)
        tau = joint_torques(model, data, forces)
        tau_fd = virtual_work_torque(model, q, loads)
        scale = sum(np.linalg.norm(f) for _, _, f in loads) * 3.0
        np.testing.assert_allclose(tau, tau_fd, rtol=1e-6, atol=1e-6 * scale)
        # superposition: the sum equals the sum of the single-force torques
        tau_sum = sum(joint_torques(model, data, [pf]) for pf in forces)
        np.testing.assert_allclose(tau, tau_sum, rtol=1e-12, atol=1e-10)
        # order does not matter; a generator is accepted
        np.testing.assert_allclose(joint_torques(model, data, (pf for pf in reversed(forces))), tau,
                                   rtol=1e-12, atol=1e-10)


def test_end_effector_force_matches_virtual_work(robot):
    """The attraction acts at the end-effector frame (eq 16)."""
    model = robot.model
    rng = np.random.default_rng(12)
    q = random_q(model, rng)
    data = prepared(model, q)
    f = np.array([10.0, -20.0, 5.0])
    loads = [(robot.ee_joint, robot.ee_offset, f)]
    tau = joint_torques(model, data, point_forces(model, data, loads))
    np.testing.assert_allclose(tau, virtual_work_torque(model, q, loads), rtol=1e-6, atol=1e-5)


def test_point_jacobian_matches_finite_differences(robot):
    model = robot.model
    rng = np.random.default_rng(13)
    for _ in range(3):
        q = random_q(model, rng)
        data = prepared(model, q)
        for joint in range(1, model.njoints):
            p_local = rng.uniform(-0.3, 0.3, 3)
            p = data.oMi[joint].act(p_local)
            J = point_jacobian(model, data, joint, p)
            assert J.shape == (3, model.nv)
            np.testing.assert_allclose(J, fd_point_jacobian(model, q, joint, p_local), rtol=1e-6, atol=1e-7)


def test_point_jacobian_transpose_is_the_torque(robot):
    model = robot.model
    rng = np.random.default_rng(14)
    q = random_q(model, rng)
    data = prepared(model, q)
    j = model.njoints - 1
    p = data.oMi[j].act(np.array([0.05, 0.1, -0.02]))
    f = np.array([1.0, 2.0, -3.0])
    np.testing.assert_allclose(joint_torques(model, data, [PointForce(j, p, f)]),
                               point_jacobian(model, data, j, p).T @ f, rtol=1e-12, atol=1e-12)


def test_planar_hand_example_denso_base_joint():
    """Joint 1 of the Denso turns about the world z axis through its origin, so a
    tangential force F at radius r gives tau_1 = r F (and a radial one gives 0)."""
    robot = load_robot("denso_vs6556")
    model = robot.model
    q = np.zeros(model.nq)
    data = prepared(model, q)
    o = data.oMi[1].translation
    axis = data.oMi[1].rotation @ np.array([0.0, 0.0, 1.0])
    assert np.allclose(np.abs(axis), [0, 0, 1])
    r = 0.4
    p = o + np.array([r, 0.0, 0.3])
    tau = joint_torques(model, data, [PointForce(1, p, np.array([0.0, 7.0, 0.0]))])
    assert tau[0] == pytest.approx(axis[2] * r * 7.0, rel=1e-12)
    tau = joint_torques(model, data, [PointForce(1, p, np.array([5.0, 0.0, 0.0]))])
    assert tau[0] == pytest.approx(0.0, abs=1e-12)


def test_force_on_base_gives_zero_torque(robot):
    model = robot.model
    rng = np.random.default_rng(15)
    q = random_q(model, rng)
    data = prepared(model, q)
    base = PointForce(0, np.array([0.3, -0.2, 0.5]), np.array([100.0, -50.0, 20.0]), "base")
    tau = joint_torques(model, data, [base])
    assert tau.shape == (model.nv,)
    assert np.all(tau == 0.0)
    # and it does not disturb the torque of other forces
    other = PointForce(model.njoints - 1, data.oMi[model.njoints - 1].translation + 0.1, np.array([1.0, 2.0, 3.0]))
    np.testing.assert_array_equal(joint_torques(model, data, [base, other]), joint_torques(model, data, [other]))


def test_no_forces_gives_zero_torque(robot):
    model = robot.model
    data = prepared(model, pin.neutral(model))
    tau = joint_torques(model, data, [])
    assert tau.shape == (model.nv,) and np.all(tau == 0.0)


def test_inputs_not_mutated(robot):
    model = robot.model
    data = prepared(model, pin.neutral(model))
    p = data.oMi[2].act(np.array([0.1, 0.0, 0.0]))
    f = np.array([1.0, 2.0, 3.0])
    pf = PointForce(2, p.copy(), f.copy())
    joint_torques(model, data, [pf, pf])
    np.testing.assert_array_equal(pf.point, p)
    np.testing.assert_array_equal(pf.force, f)
