"""Spring-damper joint dynamics, eq (15): tau = I qdd + beta qd + k (q - q_rest).

The reference update is backward Euler written out here with numpy:

    (I + dt beta + dt^2 k) v+ = I v + dt (tau - k (q - q_rest)),   q+ = q + dt v+
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from vfplan_pin.config import DynamicsParams
from vfplan_pin.engine.eq15_dynamics import SpringDamperDynamics
from vfplan_pin.io.robot_file import load_robot

PAPER_I = np.array([200.0, 200.0, 200.0, 100.0, 100.0, 1.0])
PAPER_K = np.array([0.5, 0.5, 0.5, 0.001, 0.001, 0.001])


@pytest.fixture(scope="module")
def denso():
    return load_robot("denso_vs6556")


def wide_limits(n):
    return np.full(n, -1e6), np.full(n, 1e6)


def reference_step(M, beta, k, dt, q, v, tau, q_rest):
    A = M + dt * np.diag(beta) + dt * dt * np.diag(k)
    v_new = np.linalg.solve(A, M @ v + dt * (tau - k * (q - q_rest)))
    return q + dt * v_new, v_new


def mass_matrix_by_rnea(model, q):
    """M(q) column by column from inverse dynamics (independent of CRBA): M e_i = rnea(q, 0, e_i) - rnea(q, 0, 0)."""
    data = model.createData()
    z = np.zeros(model.nv)
    bias = pin.rnea(model, data, q, z, z).copy()
    M = np.zeros((model.nv, model.nv))
    for i in range(model.nv):
        e = np.zeros(model.nv)
        e[i] = 1.0
        M[:, i] = pin.rnea(model, data, q, z, e) - bias
    return M


# ---------------------------------------------------------------- the update


def test_paper_mode_step_matches_backward_euler(denso):
    model = denso.model
    n = model.nv
    rng = np.random.default_rng(20)
    inertia = rng.uniform(0.5, 300.0, n)
    stiffness = rng.uniform(0.0, 5.0, n)
    damping = rng.uniform(0.0, 500.0, n)
    for dt in (0.1, 0.01, 1.0):
        params = DynamicsParams(mode="paper", dt=dt, inertia=tuple(inertia), stiffness=tuple(stiffness),
                                damping=tuple(damping))
        q_rest = rng.uniform(-1, 1, n)
        dyn = SpringDamperDynamics(model, params, q_rest, *wide_limits(n))
        for _ in range(5):
            q, v, tau = rng.uniform(-2, 2, n), rng.normal(size=n), rng.normal(size=n) * 100
            q_new, v_new = dyn.step(q, v, tau)
            q_ref, v_ref = reference_step(np.diag(inertia), damping, stiffness, dt, q, v, tau, q_rest)
            np.testing.assert_allclose(v_new, v_ref, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(q_new, q_ref, rtol=1e-12, atol=1e-12)
            # residual of eq (15) with qdd = (v+ - v)/dt and q, qd taken at the end of the step
            res = inertia * (v_new - v) / dt + damping * v_new + stiffness * (q_new - q_rest) - tau
            assert np.max(np.abs(res)) < 1e-9 * (1 + np.max(np.abs(tau)))


def test_paper_mode_default_vectors_and_scalar_damping(denso):
    model = denso.model
    n = model.nv
    params = DynamicsParams(mode="paper", dt=0.1, damping=400.0)
    q_rest = np.zeros(n)
    dyn = SpringDamperDynamics(model, params, q_rest, *wide_limits(n))
    rng = np.random.default_rng(21)
    q, v, tau = rng.uniform(-1, 1, n), rng.normal(size=n), rng.normal(size=n) * 10
    q_new, v_new = dyn.step(q, v, tau)
    q_ref, v_ref = reference_step(np.diag(PAPER_I), np.full(n, 400.0), PAPER_K, 0.1, q, v, tau, q_rest)
    np.testing.assert_allclose(v_new, v_ref, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(q_new, q_ref, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("name", ["denso_vs6556", "ur5", "panda"])
def test_rigid_body_mode_step_matches_backward_euler(name):
    robot = load_robot(name)
    model = robot.model
    n = model.nv
    rng = np.random.default_rng(22)
    stiffness = rng.uniform(0.0, 5.0, n)
    damping = rng.uniform(0.1, 50.0, n)
    params = DynamicsParams(mode="rigid_body", dt=0.1, inertia=tuple(np.ones(n)), stiffness=tuple(stiffness),
                            damping=tuple(damping))
    q_rest = rng.uniform(-0.5, 0.5, n)
    dyn = SpringDamperDynamics(model, params, q_rest, *wide_limits(n))
    # M(q) is rescaled once so that trace(s M(q_rest)) = sum(inertia) (= n here)
    scale = n / np.trace(mass_matrix_by_rnea(model, q_rest))
    assert dyn.inertia_scale == pytest.approx(scale, rel=1e-9)
    for _ in range(4):
        q = rng.uniform(-1.5, 1.5, n)
        v, tau = rng.normal(size=n), rng.normal(size=n) * 10
        M = mass_matrix_by_rnea(model, q)
        np.testing.assert_allclose(M, M.T, atol=1e-10)
        # the CRBA matrix, symmetrised, is the same matrix
        M_crba = pin.crba(model, model.createData(), q)
        M_crba = np.triu(M_crba) + np.triu(M_crba, 1).T
        np.testing.assert_allclose(M_crba, M, rtol=1e-9, atol=1e-10)
        q_new, v_new = dyn.step(q, v, tau)
        q_ref, v_ref = reference_step(scale * M, damping, stiffness, 0.1, q, v, tau, q_rest)
        np.testing.assert_allclose(v_new, v_ref, rtol=1e-8, atol=1e-9)
        np.testing.assert_allclose(q_new, q_ref, rtol=1e-8, atol=1e-9)
        # not the diagonal 'inertia' vector
        q_diag, _ = reference_step(np.eye(n), damping, stiffness, 0.1, q, v, tau, q_rest)
        assert not np.allclose(q_new, q_diag, rtol=1e-6, atol=1e-8)


def test_step_does_not_mutate_inputs(denso):
    n = denso.model.nv
    dyn = SpringDamperDynamics(denso.model, DynamicsParams(), np.zeros(n), denso.lower, denso.upper)
    q, v, tau = np.full(n, 0.1), np.full(n, 0.2), np.full(n, 3.0)
    q0, v0, t0 = q.copy(), v.copy(), tau.copy()
    dyn.step(q, v, tau)
    np.testing.assert_array_equal(q, q0)
    np.testing.assert_array_equal(v, v0)
    np.testing.assert_array_equal(tau, t0)


# ---------------------------------------------------------------- stability


def joint_energy(inertia, k, x, v):
    return 0.5 * inertia * v * v + 0.5 * k * x * x


@pytest.mark.parametrize("beta", [0.0, 20.0, 50.0, 1000.0, 1e4])
def test_implicit_step_is_stable_for_any_damping(denso, beta):
    model = denso.model
    n = model.nv
    params = DynamicsParams(mode="paper", dt=0.1, inertia=tuple(PAPER_I), stiffness=tuple(PAPER_K), damping=beta)
    q_rest = np.zeros(n)
    dyn = SpringDamperDynamics(model, params, q_rest, *wide_limits(n))
    x0 = np.array([0.3, -0.2, 0.25, 0.4, -0.35, 0.5])
    q, v = q_rest + x0, np.zeros(n)
    tau = np.zeros(n)
    e_prev = joint_energy(PAPER_I, PAPER_K, x0, v)
    for _ in range(2000):
        q, v = dyn.step(q, v, tau)
        assert np.all(np.isfinite(q)) and np.all(np.isfinite(v))
        x = q - q_rest
        # never further from rest than at the start (v0 = 0: k x^2 / 2 <= E <= E0)
        assert np.all(np.abs(x) <= np.abs(x0) * (1 + 1e-12))
        # backward Euler dissipates the spring-damper energy of every joint
        e = joint_energy(PAPER_I, PAPER_K, x, v)
        assert np.all(e <= e_prev * (1 + 1e-12) + 1e-300)
        e_prev = e


def test_explicit_euler_blows_up_where_implicit_does_not():
    """The same criterion catches an unstable integrator: explicit Euler with
    I6 = 1, dt = 0.1, beta = 50 (dt beta / I6 = 5 > 2) diverges."""
    inertia, k, beta, dt = PAPER_I, PAPER_K, np.full(6, 50.0), 0.1
    x0 = np.array([0.3, -0.2, 0.25, 0.4, -0.35, 0.5])
    x, v = x0.copy(), np.zeros(6)
    exceeded = False
    with np.errstate(over="ignore", invalid="ignore"):
        for _ in range(300):
            a = (-beta * v - k * x) / inertia
            x, v = x + dt * v, v + dt * a
            if not np.all(np.abs(x) <= np.abs(x0) * (1 + 1e-12)):
                exceeded = True
                break
    assert exceeded
    # the joint that diverged is the light one (I6 = 1)
    assert abs(x[5]) > abs(x0[5])


def test_rigid_body_mode_stays_finite_and_settles(denso):
    model = denso.model
    n = model.nv
    params = DynamicsParams(mode="rigid_body", dt=0.1, inertia=tuple(np.ones(n)), stiffness=tuple(np.full(n, 2.0)),
                            damping=5.0)
    q_rest = np.zeros(n)
    dyn = SpringDamperDynamics(model, params, q_rest, *wide_limits(n))
    x0 = np.array([0.3, -0.2, 0.25, 0.4, -0.35, 0.5])
    q, v = x0.copy(), np.zeros(n)
    for _ in range(600):
        q, v = dyn.step(q, v, np.zeros(n))
        assert np.all(np.isfinite(q))
    # time constant ~ beta / k = 2.5 s = 25 steps; 600 steps are ~24 of them
    assert np.max(np.abs(q - q_rest)) < 1e-6


# ---------------------------------------------------------------- joint limits


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_large_torque_drives_joint_to_its_limit(denso, sign):
    model = denso.model
    n = model.nv
    lower, upper = denso.lower, denso.upper
    params = DynamicsParams(mode="paper", dt=0.1)
    q_rest = np.zeros(n)
    dyn = SpringDamperDynamics(model, params, q_rest, lower, upper)
    tau = np.zeros(n)
    tau[1] = sign * 1e4  # steady state q_rest + tau/k = 2e4 rad, far past the limit
    q, v = q_rest.copy(), np.zeros(n)
    limit = upper[1] if sign > 0 else lower[1]
    reached_at = None
    for it in range(200):
        q, v = dyn.step(q, v, tau)
        assert np.all(q <= upper) and np.all(q >= lower)
        if q[1] == limit:
            reached_at = reached_at if reached_at is not None else it
            assert v[1] == 0.0
        # the other joints feel no torque and stay at rest
        np.testing.assert_array_equal(np.delete(q, 1), np.delete(q_rest, 1))
        np.testing.assert_array_equal(np.delete(v, 1), 0.0)
    assert reached_at is not None and reached_at < 100
    # it stays clamped
    assert q[1] == limit and v[1] == 0.0


def test_clamp_only_the_violating_joints(denso):
    model = denso.model
    n = model.nv
    params = DynamicsParams(mode="paper", dt=0.1, inertia=tuple(np.ones(n)), stiffness=tuple(np.zeros(n)),
                            damping=0.0)
    lower, upper = np.full(n, -1.0), np.full(n, 1.0)
    dyn = SpringDamperDynamics(model, params, np.zeros(n), lower, upper)
    q = np.array([0.95, -0.95, 0.0, 0.5, 0.0, 0.0])
    v = np.array([1.0, -1.0, 1.0, 0.0, 0.0, -2.0])
    q_new, v_new = dyn.step(q, v, np.zeros(n))
    # free motion: q + dt v = [1.05, -1.05, 0.1, 0.5, 0, -0.2] -> first two clamped
    np.testing.assert_allclose(q_new, [1.0, -1.0, 0.1, 0.5, 0.0, -0.2], atol=1e-15)
    np.testing.assert_allclose(v_new, [0.0, 0.0, 1.0, 0.0, 0.0, -2.0], atol=1e-15)


# ---------------------------------------------------------------- steady state


@pytest.mark.parametrize("mode", ["paper", "rigid_body"])
def test_steady_state_is_rest_plus_tau_over_k(denso, mode):
    model = denso.model
    n = model.nv
    k = np.array([2.0, 2.0, 2.0, 1.0, 1.0, 0.5])
    tau = np.array([0.3, -0.2, 0.1, 0.05, -0.05, 0.02])
    # about critical damping beta = 2 sqrt(k I) for I = 1
    params = DynamicsParams(mode=mode, dt=0.1, inertia=tuple(np.ones(n)), stiffness=tuple(k),
                            damping=tuple(2.0 * np.sqrt(k)))
    q_rest = np.array([0.1, 0.2, -0.1, 0.0, 0.3, -0.2])
    dyn = SpringDamperDynamics(model, params, q_rest, denso.lower, denso.upper)
    q, v = q_rest.copy(), np.zeros(n)
    for _ in range(1500):
        q, v = dyn.step(q, v, tau)
    expected = q_rest + tau / k  # = q_rest + [0.15, -0.1, 0.05, 0.05, -0.05, 0.04]
    np.testing.assert_allclose(q, expected, atol=1e-9)
    np.testing.assert_allclose(v, 0.0, atol=1e-9)


def test_set_rest_moves_the_steady_state(denso):
    n = denso.model.nv
    k = np.full(n, 1.0)
    params = DynamicsParams(mode="paper", dt=0.1, inertia=tuple(np.ones(n)), stiffness=tuple(k), damping=3.0)
    dyn = SpringDamperDynamics(denso.model, params, np.zeros(n), denso.lower, denso.upper)
    new_rest = np.full(n, 0.2)
    dyn.set_rest(new_rest)
    new_rest[:] = 99.0  # the dynamics keeps its own copy
    q, v = np.zeros(n), np.zeros(n)
    for _ in range(500):
        q, v = dyn.step(q, v, np.zeros(n))
    np.testing.assert_allclose(q, 0.2, atol=1e-9)


# ---------------------------------------------------------------- constructor


@pytest.mark.parametrize("field", ["inertia", "stiffness", "damping"])
@pytest.mark.parametrize("length", [5, 7])
def test_wrong_length_vectors_raise(denso, field, length):
    n = denso.model.nv
    params = DynamicsParams(mode="paper", **{field: tuple(np.ones(length))})
    with pytest.raises(ValueError):
        SpringDamperDynamics(denso.model, params, np.zeros(n), denso.lower, denso.upper)


def test_default_inertia_fits_a_7_dof_arm_but_explicit_6_vector_does_not():
    panda = load_robot("panda")
    n = panda.model.nv
    assert n == 7
    q0 = np.clip(np.zeros(n), panda.lower, panda.upper)
    SpringDamperDynamics(panda.model, DynamicsParams(), q0, panda.lower, panda.upper)
    with pytest.raises(ValueError):
        SpringDamperDynamics(panda.model, DynamicsParams(inertia=tuple(PAPER_I)), q0, panda.lower, panda.upper)


def test_paper_mode_rejects_zero_inertia(denso):
    n = denso.model.nv
    params = DynamicsParams(mode="paper", inertia=(200.0, 200.0, 200.0, 100.0, 100.0, 0.0))
    with pytest.raises(ValueError):
        SpringDamperDynamics(denso.model, params, np.zeros(n), denso.lower, denso.upper)


def test_params_validation():
    with pytest.raises(ValueError):
        DynamicsParams(mode="explicit")
    with pytest.raises(ValueError):
        DynamicsParams(dt=0.0)
    with pytest.raises(ValueError):
        DynamicsParams(inertia=(1.0, -1.0))
    with pytest.raises(ValueError):
        DynamicsParams(damping=-1.0)
