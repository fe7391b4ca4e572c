"""The safety layer (issue 23): stopping distances against Ruckig, damper rows against Coal, the QP, the escape."""

from __future__ import annotations

import numpy as np
import pytest
from ruckig import ControlInterface, InputParameter, OutputParameter, Result, Ruckig, Synchronization

from vfplan_pin.adapters.online_filter import OnlineFilter
from vfplan_pin.adapters.qp import SOLVERS, make_qp_solver
from vfplan_pin.adapters.timing import TimingLimits
from vfplan_pin.engine.safety import (
    Constraint,
    DamperParams,
    SafetyCycle,
    SafetyLayer,
    SafetyParams,
    VelocityLimit,
    build_safety_layer,
)
from vfplan_pin.engine.safety.braking import approach_travel, braking_extremes, catch_up_distance, stop_speed
from vfplan_pin.engine.safety.dampers import ArmDamper
from vfplan_pin.errors import ConfigError
from vfplan_pin.io.robot_file import load_robot
from vfplan_pin.io.scenario import build_problem, parse_scenario
from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.model.scene_motion import MovingScene

UR5_START = [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]
BENCH = {"name": "bench", "type": "box", "size": [1.2, 1.2, 0.05], "position": [0, 0, -0.025]}


# ---------------------------------------------------------------- stopping distances against Ruckig
def _ruckig(n, period, vmax, amax, jmax):
    otg = Ruckig(n, period)
    inp, out = InputParameter(n), OutputParameter(n)
    inp.control_interface = ControlInterface.Velocity
    inp.synchronization = Synchronization.No
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = list(vmax), list(amax), list(jmax)
    inp.current_position = [0.0] * n
    inp.current_velocity = [0.0] * n
    inp.current_acceleration = [0.0] * n
    inp.target_acceleration = [0.0] * n
    return otg, inp, out


def _brake_with_ruckig(rng, n, period, vmax, amax, jmax, latency_cycles=1):
    """A random reachable state, one period more of a random command, then target velocity 0: the
    per-joint extremes of the displacement from the state [rad] (Ruckig's own trajectory, sampled
    within each cycle), and the state."""
    otg, inp, out = _ruckig(n, period, vmax, amax, jmax)
    inp.target_velocity = list(rng.uniform(-0.9, 0.9, n) * vmax)
    for _ in range(int(rng.integers(1, 150))):
        if rng.random() < 0.1:
            inp.target_velocity = list(rng.uniform(-0.9, 0.9, n) * vmax)
        otg.update(inp, out)
        out.pass_to_input(inp)
    v = np.array(inp.current_velocity)
    a = np.array(inp.current_acceleration)
    q0 = np.array(inp.current_position)
    lo, hi = np.zeros(n), np.zeros(n)
    traj = []

    def cycle():
        res = otg.update(inp, out)
        for tau in np.linspace(0.0, period, 9)[1:]:
            p = np.asarray(out.trajectory.at_time(out.time - period + tau)[0]) - q0
            np.minimum(lo, p, out=lo)
            np.maximum(hi, p, out=hi)
            traj.append(p)
        out.pass_to_input(inp)
        return res

    for _ in range(latency_cycles):  # the latency: the previous command, some random target
        inp.target_velocity = list(rng.uniform(-0.9, 0.9, n) * vmax)
        cycle()
    inp.target_velocity = [0.0] * n
    while cycle() != Result.Finished:
        pass
    return v, a, lo, hi, np.array(traj)


@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_braking_bound_holds_against_ruckig(robot):
    r = load_robot(robot)
    lim = TimingLimits.for_robot(r)
    vmax, amax, jmax = (np.asarray(x, float) for x in (lim.velocity, lim.acceleration, lim.jerk))
    period = 0.004
    n = r.nq
    rng = np.random.default_rng(7)
    ratios = []
    for _ in range(60):
        v, a, lo_r, hi_r, _ = _brake_with_ruckig(rng, n, period, vmax, amax, jmax)
        lo, hi, ts = np.zeros(n), np.zeros(n), np.zeros(n)
        braking_extremes(v, a, amax, jmax, period, lo, hi, ts)
        assert np.all(hi_r <= hi + 1e-9) and np.all(lo_r >= lo - 1e-9)
        ratios.append(np.max(np.maximum(hi_r, -lo_r)) / max(np.max(np.maximum(hi, -lo)), 1e-12))
    assert max(ratios) > 0.5  # the bound is not trivially loose


def test_braking_without_latency_is_ruckigs_own_profile():
    amax, jmax = np.array([5.0, 15.0]), np.array([100.0, 7500.0])
    period = 0.004
    for v0, a0 in ((np.array([2.0, -1.0]), np.array([3.0, -10.0])), (np.array([0.05, 0.3]), np.array([-4.0, 12.0]))):
        otg, inp, out = _ruckig(2, period, [3.0, 3.0], amax, jmax)
        inp.current_velocity, inp.current_acceleration = list(v0), list(a0)
        inp.target_velocity = [0.0, 0.0]
        otg.update(inp, out)
        ext = out.trajectory.position_extrema
        lo, hi, ts = np.zeros(2), np.zeros(2), np.zeros(2)
        braking_extremes(v0, a0, amax, jmax, 0.0, lo, hi, ts)
        np.testing.assert_allclose(hi, [max(e.max, 0.0) for e in ext], atol=1e-9)
        np.testing.assert_allclose(lo, [min(e.min, 0.0) for e in ext], atol=1e-9)
        assert max(ts) == pytest.approx(out.trajectory.duration, abs=1e-9)


def test_witness_point_travel_bound_holds_while_ruckig_brakes():
    """A point on the UR5's wrist, braked by Ruckig: its travel along a direction never exceeds the bound."""
    import pinocchio as pin

    r = load_robot("ur5")
    lim = TimingLimits.for_robot(r)
    vmax, amax, jmax = (np.asarray(x, float) for x in (lim.velocity, lim.acceleration, lim.jerk))
    data = r.model.createData()
    cycle = SafetyCycle(r, vmax, amax, jmax, 0.004)
    rng = np.random.default_rng(3)
    body = 5  # wrist_2's joint
    local = np.array([0.02, 0.05, 0.03])
    first_order_ok = 0
    for _ in range(25):
        q0 = np.array(UR5_START) + rng.normal(size=6) * 0.4
        v, a, lo_r, hi_r, traj = _brake_with_ruckig(rng, 6, 0.004, vmax * 0.4, amax, jmax)
        cycle.update(q0, v, a)
        pin.forwardKinematics(r.model, data, q0)
        p0 = data.oMi[body].act(local)
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        from vfplan_pin.engine.safety.rows import point_rate

        g = np.zeros(6)
        point_rate(cycle.J, cycle.support, body, p0, n, 1.0, g)
        rho = float(cycle.levers[[k for k, gg in enumerate(r.collision_model.geometryObjects)
                                  if int(gg.parentJoint) == body][0]])
        bound = approach_travel(g, cycle.lo, cycle.hi, rho)
        travel = 0.0
        for dq in traj:
            pin.forwardKinematics(r.model, data, q0 + dq)
            travel = max(travel, -float(n @ (data.oMi[body].act(local) - p0)))
        assert travel <= bound + 1e-9
        first_order_ok += travel <= approach_travel(g, cycle.lo, cycle.hi, 0.0) + 1e-9
    assert first_order_ok > 0


def test_stop_speed_inverts_the_brake_distance():
    for a, j in ((5.0, 100.0), (15.0, 7500.0)):
        for room in (1e-4, 0.003, 0.05, 0.8):
            v = stop_speed(room, a, j)
            lo, hi, ts = np.zeros(1), np.zeros(1), np.zeros(1)
            braking_extremes(np.array([v]), np.zeros(1), np.array([a]), np.array([j]), 0.0, lo, hi, ts)
            assert hi[0] == pytest.approx(room, rel=1e-9)
    assert stop_speed(-1.0, 5.0, 100.0) == 0.0


def test_catch_up_distance():
    g = np.array([0.5, 0.0, 0.0])
    amax, jmax = np.array([4.0, 1.0, 1.0]), np.array([1e9, 1.0, 1.0])
    # nearly jerk-free: the point accelerates at 2 m/s^2, the gap closes by w^2 / (2 a) + w latency
    assert catch_up_distance(1.0, g, amax, jmax, 0.004) == pytest.approx(0.25 + 0.004, rel=1e-6)
    assert catch_up_distance(-1.0, g, amax, jmax, 0.004) == 0.0
    assert catch_up_distance(1.0, np.zeros(3), amax, jmax, 0.004) == np.inf


# ---------------------------------------------------------------- damper rows against Coal
@pytest.fixture(scope="module")
def ur5_scene():
    spec = {"name": "rows", "robot": "ur5", "start": UR5_START,
            "obstacles": [BENCH,
                          {"name": "post", "type": "box", "size": [0.1, 0.1, 0.4], "position": [0.45, -0.3, 0.2]},
                          {"name": "mover", "type": "box", "size": [0.12, 0.1, 0.08], "position": [0.3, 0.45, 0.4],
                           "motion": {"type": "linear", "velocity": [0.2, -0.5, 0.1]}}],
            "targets": [{"position": [0.4, 0.0, 0.3]}]}
    return build_problem(parse_scenario(spec, source="<test>"))


def _layer(pb, scene, params):
    r = pb.robot
    lim = TimingLimits.for_robot(r)
    return build_safety_layer(r, pb.obstacles, make_qp_solver("daqp", r.nq), velocity_limit=np.array(lim.velocity),
                              acceleration_limit=np.array(lim.acceleration), jerk_limit=np.array(lim.jerk),
                              period_s=0.004, twists=scene.twists, allowed_contacts=pb.scenario.allowed_contacts,
                              params=params)


def test_damper_rows_are_the_rate_of_coals_distance(ur5_scene):
    """Each row's left side is d/dt of Coal's distance along (qd, the obstacles' motion): finite differences."""
    pb = ur5_scene
    scene = MovingScene(pb.obstacles)
    checker = CollisionChecker(pb.robot, pb.obstacles, pb.scenario.allowed_contacts)
    scene.attach(checker)
    wide = DamperParams(di=2.0, ds=0.0, xi=1.0, brake=False)  # every pair in range, no margin
    layer = _layer(pb, scene, SafetyParams(moving=wide, static=wide, self_pairs=wide))

    def dist(q, t, pair):
        scene.update(t)
        return {(a, b): d for a, b, d in checker.pair_distances(q)}[pair]

    rng = np.random.default_rng(11)
    checked = {"mover": 0, "post": 0, "bench": 0, "self": 0}
    agree = 0
    for trial in range(4):
        q = np.array(UR5_START) + rng.normal(size=6) * 0.3
        qd = rng.normal(size=6)
        t = 0.1 + 0.4 * trial
        scene.update(t)
        layer.update(q, np.zeros(6), np.zeros(6), t)
        for mem in layer.members:
            if mem.name not in ("scene", "self"):
                continue
            c = mem.compute_qp_inequalities(layer.cycle, 0.004)
            rep = mem.report()
            assert len(c.h) == len(rep.kept) > 0
            for row, pair in enumerate(rep.kept):
                i = rep.names.index(pair)
                assert rep.d[i] == pytest.approx(dist(q, t, pair), abs=1e-6)  # GJK tolerance
                eps = 1e-5
                fd = (dist(q + eps * qd, t + eps, pair) - dist(q - eps * qd, t - eps, pair)) / (2 * eps)
                rate = -(c.G[row] @ qd) - rep.vb_n[i]
                checked[pair[1] if mem.name == "scene" else "self"] += 1
                agree += abs(fd - rate) <= 1e-4 + 1e-3 * abs(fd)
    total = sum(checked.values())
    assert min(checked.values()) > 0
    assert agree >= 0.95 * total  # a pair whose witness jumps between faces can differ at one sample
    scene.update(0.0)


def test_damper_row_values(ur5_scene):
    """h = xi (d - ds - m) / (di - ds) - n . v_obs, and the margin grows with the speed towards the obstacle."""
    pb = ur5_scene
    scene = MovingScene(pb.obstacles)
    p = DamperParams(di=1.5, ds=0.05, xi=0.8)
    layer = _layer(pb, scene, SafetyParams(moving=p, static=p))
    q = np.array(UR5_START)
    scene.update(0.5)
    layer.update(q, np.zeros(6), np.zeros(6), 0.5)
    mv = next(m for m in layer.members if m.name == "scene")
    c = mv.compute_qp_inequalities(layer.cycle, 0.004)
    rep = mv.report()
    assert any(pair[1] == "mover" for pair in rep.kept)
    for row, pair in enumerate(rep.kept):
        i = rep.names.index(pair)
        expect = 0.8 * (rep.d[i] - 0.05 - rep.margin[i]) / 1.45 - rep.vb_n[i]
        cap = np.abs(c.G[row]) @ layer.cycle.vlim  # the fastest the joints can open this distance [m/s]
        if expect < -0.9 * cap:  # more than the joints can do: relaxed
            expect = -0.9 * cap if rep.vb_n[i] > 0 else 0.0
        assert c.h[row] == pytest.approx(expect, abs=1e-12)
        if rep.vb_n[i] > 0:
            assert rep.margin[i] > 0.0  # the obstacle closes in: the catch-up distance
    # moving towards the obstacle enlarges the margin
    row = 0
    i = rep.names.index(rep.kept[row])
    towards = c.G[row] / np.linalg.norm(c.G[row])  # the row is -g: d decreases fastest along +G
    mv.reset()
    layer.update(q, 2.0 * towards, np.zeros(6), 0.5)
    mv.compute_qp_inequalities(layer.cycle, 0.004)
    rep2 = mv.report()
    j = rep2.names.index(rep.kept[row])
    assert rep2.margin[j] > rep.margin[i] + 1e-3  # [m]
    scene.update(0.0)


def test_arm_damper_sees_the_other_arm_move():
    r = load_robot("ur5")
    import pinocchio as pin

    from vfplan_pin.model.robot import place_robot

    b = place_robot(r, pin.SE3(np.eye(3), np.array([0.0, 0.9, 0.0])), "ur5_b")
    lim = TimingLimits.for_robot(r)
    v, a, j = (np.asarray(x, float) for x in (lim.velocity, lim.acceleration, lim.jerk))
    ca, cb = SafetyCycle(r, v, a, j, 0.004), SafetyCycle(b, v, a, j, 0.004)
    damper = ArmDamper(r, cb, DamperParams(di=2.0, ds=0.0, brake=False))
    qa = np.array([0.8, -1.2, 1.2, -1.5, -1.5, 0.0])
    qb = np.array([-0.8, -1.2, 1.2, -1.5, -1.5, 0.0])
    qdb = np.array([0.5, 0.3, -0.2, 0.1, 0.0, 0.0])
    ca.update(qa, np.zeros(6), np.zeros(6))
    cb.update(qb, qdb, np.zeros(6))
    c = damper.compute_qp_inequalities(ca, 0.004)
    rep = damper.report()
    assert len(c.h) > 0
    # n . v_b against finite differences of the other arm's motion (this arm at rest)
    from vfplan_pin.model.arms import ArmArmChecker

    chk = ArmArmChecker(["ur5", "ur5_b"], [r, b])
    k = int(np.argmin(rep.d))
    pair = rep.names[k]
    name = (f"ur5:{pair[0]}", pair[1])  # the damper names the other side ``robot:link``

    def dist(qb_):
        return {(x, y): d for x, y, d in chk.pair_distances([qa, qb_])}[name]

    eps = 1e-6
    fd = (dist(qb + eps * qdb) - dist(qb - eps * qdb)) / (2 * eps)
    assert -rep.vb_n[k] == pytest.approx(fd, abs=1e-4)
    # the pairs were measured by the compiled GJK (both arms' shapes convex), at Coal's distances
    assert damper.convex_queries > 0
    exact = {(x, y): d for x, y, d in chk.pair_distances([qa, qb])}
    for nm, d in zip(rep.names, rep.d, strict=True):
        assert d == pytest.approx(exact[(f"ur5:{nm[0]}", nm[1])], abs=1e-6)


# ---------------------------------------------------------------- the projection
class _Rows:
    name = "rows"

    def __init__(self, G, h, soft=True):
        self.c = Constraint(np.asarray(G, float), np.asarray(h, float))
        self.soft = soft

    def compute_qp_inequalities(self, cycle, dt):
        return self.c


def _bare_layer(rows, solver="daqp", weight="identity", soft_solver=None):
    r = load_robot("ur5")
    lim = TimingLimits.for_robot(r)
    cycle = SafetyCycle(r, np.asarray(lim.velocity), np.asarray(lim.acceleration), np.asarray(lim.jerk), 0.004)
    layer = SafetyLayer(cycle, [rows, VelocityLimit(0.95)], make_qp_solver(solver, r.nq) if isinstance(solver, str)
                        else solver, weight=weight, soft_solver=soft_solver)
    layer.update(np.array(UR5_START), np.zeros(6), np.zeros(6))
    return layer


@pytest.mark.parametrize("solver", sorted(SOLVERS))
@pytest.mark.parametrize("weight", ["identity", "inertia"])
def test_projection_keeps_every_row_and_is_the_nearest(solver, weight):
    from scipy.optimize import minimize

    rng = np.random.default_rng(5)
    for _ in range(12):
        m = int(rng.integers(2, 14))
        G = rng.normal(size=(m, 6))
        x0 = rng.normal(size=6) * 0.3  # a feasible point, within the velocity limits
        h = G @ x0 + rng.uniform(0.0, 0.5, m)
        layer = _bare_layer(_Rows(G, h), solver, weight)
        rows = layer.build()
        qd_star = rng.normal(size=6) * 2.0
        x = layer.project(qd_star)
        assert np.all(rows.G @ x <= rows.h + 1e-6)
        W = layer._weight()

        def cost(y, W=W, qd_star=qd_star):
            return 0.5 * (y - qd_star) @ W @ (y - qd_star)

        def grad(y, W=W, qd_star=qd_star):
            return W @ (y - qd_star)

        def slack(y, G=rows.G, h=rows.h):
            return h - G @ y

        ref = minimize(cost, x0, jac=grad, method="SLSQP", options={"ftol": 1e-12},
                       constraints=[{"type": "ineq", "fun": slack, "jac": lambda y, G=rows.G: -G}])
        assert ref.success
        np.testing.assert_allclose(x, ref.x, atol=1e-5)
        # a desired velocity that keeps every row is returned as it is
        assert np.array_equal(layer.project(x0), x0)
    assert layer.stats.constrained > 0


@pytest.mark.parametrize("solver", sorted(SOLVERS))
def test_conflicting_dampers_are_softened_within_the_hard_limits(solver):
    G = np.zeros((3, 6))
    G[0, 0], G[1, 0], G[2, 1] = 1.0, -1.0, -1.0  # x0 <= -1, x0 >= 1 (soft: they conflict); x1 >= 10 (beyond vlim)
    layer = _bare_layer(_Rows(G, [-1.0, -1.0, -10.0]), solver, soft_solver=make_qp_solver(solver, 6))
    rows = layer.build()
    assert layer.last_soft.tolist() == [True] * 3 + [False] * 12
    qd_star = np.array([0.3, 0.0, 0.4, 0.0, 0.0, 0.0])
    x = layer.project(qd_star)
    assert layer.stats.infeasible == 1 and layer.stats.softened == 1
    vmax = 0.95 * layer.cycle.vlim
    assert x[0] == pytest.approx(0.0, abs=1e-3)  # the least violation of the two: none favoured
    assert x[1] == pytest.approx(vmax[1], abs=1e-6)  # as far as the hard limit lets it
    assert x[2] == pytest.approx(0.4, abs=1e-3)  # the rest as asked
    assert np.all(rows.G[3:] @ x <= rows.h[3:] + 1e-6)  # the hard rows hold


@pytest.mark.parametrize("solver", sorted(SOLVERS))
def test_softened_rows_give_up_the_moving_obstacle_first(solver):
    """Two conflicting dampers: with equal weights each gives half; a static-scene row (CONTROLLED_PRIORITY)
    against a moving obstacle's keeps nearly all of its own."""
    from vfplan_pin.engine.safety.dampers import CONTROLLED_PRIORITY

    class Prioritised(_Rows):
        def __init__(self, G, h, prio):
            super().__init__(G, h)
            self.prio = np.asarray(prio, float)

        def row_priority(self):
            return self.prio

    G = np.zeros((2, 6))
    G[0, 0], G[1, 0] = 1.0, -1.0  # x0 <= -0.2 (moving) and x0 >= 0.2 (static): they conflict
    qd_star = np.zeros(6)
    xs = {}
    for name, prio in (("equal", [1.0, 1.0]), ("static first", [1.0, CONTROLLED_PRIORITY])):
        layer = _bare_layer(Prioritised(G, [-0.2, -0.2], prio), solver, soft_solver=make_qp_solver(solver, 6))
        layer.build()
        xs[name] = layer.project(qd_star)[0]
        assert layer.stats.softened == 1
    assert xs["equal"] == pytest.approx(0.0, abs=1e-3)
    # weights 1 and 100 on the violations (x0 + 0.2) and (0.2 - x0): x0 = 0.2 (100 - 1) / (100 + 1)
    assert xs["static first"] == pytest.approx(0.2 * (CONTROLLED_PRIORITY - 1) / (CONTROLLED_PRIORITY + 1), abs=2e-3)


def test_infeasible_rows_fall_back_and_are_counted():
    # x0 <= -1 and x0 >= 1: no solution; clipped at 0, x0 = 0 is the only choice
    G = np.zeros((2, 6))
    G[0, 0], G[1, 0] = 1.0, -1.0
    layer = _bare_layer(_Rows(G, [-1.0, -1.0]))
    layer.build()
    x = layer.project(np.array([0.5, 0.2, 0.0, 0.0, 0.0, 0.0]))
    assert layer.stats.infeasible == 1 and layer.stats.relaxed == 1 and layer.stats.scaled == 0  # no soft solver
    assert x[0] == pytest.approx(0.0, abs=1e-7)
    assert x[1] == pytest.approx(0.2, abs=1e-7)  # the rest is kept

    class Failing:
        name = "failing"

        def solve(self, H, g, G, h):
            return None

    layer = _bare_layer(_Rows(G, [-1.0, -1.0]), solver=Failing())
    layer.build()
    qd_star = np.array([0.5, 0.2, 0.0, 0.0, 0.0, 0.0])
    x = layer.project(qd_star)
    assert layer.stats.infeasible == 1 and layer.stats.scaled == 1 and layer.stats.stopped == 1
    np.testing.assert_array_equal(x, np.zeros(6))  # no fraction of qd* keeps x0 at 0 but 0
    G2 = np.zeros((1, 6))
    G2[0, 0] = 1.0
    layer = _bare_layer(_Rows(G2, [0.25]), solver=Failing())
    layer.build()
    x = layer.project(qd_star)
    assert layer.stats.scaled == 1 and layer.stats.stopped == 0
    np.testing.assert_allclose(x, 0.5 * qd_star)  # the largest fraction that keeps x0 <= 0.25


def test_options_are_checked():
    with pytest.raises(ConfigError, match="di"):
        DamperParams(di=0.05, ds=0.05)
    with pytest.raises(ConfigError, match="weight"):
        SafetyParams(weight="mass")
    with pytest.raises(ConfigError, match="qp solver"):
        make_qp_solver("osqp", 6)
    with pytest.raises(ConfigError, match="synchronization"):
        OnlineFilter(TimingLimits(velocity=(1.0,), acceleration=(1.0,), jerk=(1.0,)), 0.004, np.zeros(1),
                     synchronization="sometimes")


# ---------------------------------------------------------------- escape: the arm steps aside and comes back
def _escape_problem():
    r = load_robot("ur5")
    ee = r.ee_position(np.array(UR5_START))
    box = {"name": "box", "type": "box", "size": [0.1, 0.1, 0.1], "position": [float(x) for x in ee + [0, -0.6, 0]],
           "motion": {"type": "linear", "velocity": [0.0, 0.3, 0.0]}}
    # the paper's constants, pinned: a field whose pull holds the arm where the box comes
    spec = {"name": "escape", "robot": "ur5", "start": UR5_START, "obstacles": [BENCH, box],
            "targets": [{"position": [float(x) for x in ee], "tolerance": 0.005}],
            "planner": {"method": "vf", "field": {"k_f": 100.0}, "attraction": {"k_att": 200.0}}}
    return build_problem(parse_scenario(spec, source="<escape>")), r, ee


def test_escape_the_arm_steps_aside_lets_the_box_pass_and_returns():
    from vfplan_pin.methods.online import OnlineOptions, run_online

    pb, r, ee = _escape_problem()
    opt = OnlineOptions(rate_hz=250, duration_s=10.0, time_scale=3.0, profile="paper")  # paper: no layer
    res = run_online(pb, opt, safety=SafetyParams())
    assert res.check.collision_time_s is None, res.message
    err = np.array([np.linalg.norm(r.ee_position(q) - ee) for q in res.q])
    t_pass = (0.6 + 0.1) / 0.3  # the box has gone by the target
    assert err.max() > 0.1  # it left
    back = (res.times > t_pass) & (err <= 0.005)
    assert back.any()  # and reached the target again
    assert res.extra["safety"]["cycles"] == len(res.q) - 1
    # without the layer, the same arm is hit
    plain = run_online(pb, opt)
    assert plain.check.collision_time_s is not None


def test_joint_rows():
    from vfplan_pin.engine.safety import AccelerationLimit, PositionLimit

    r = load_robot("ur5")
    lim = TimingLimits.for_robot(r)
    v, a, j = (np.asarray(x, float) for x in (lim.velocity, lim.acceleration, lim.jerk))
    cycle = SafetyCycle(r, v, a, j, 0.004)
    q = np.array(UR5_START)
    q[2] = r.upper[2] - 0.05  # the elbow 0.05 rad short of its upper limit
    qd = np.array([0.3, -0.2, 0.1, 0.0, 0.0, 0.0])
    cycle.update(q, qd, np.zeros(6))
    acc = AccelerationLimit(0.1).compute_qp_inequalities(cycle, 0.004)
    np.testing.assert_allclose(acc.h[:6], qd + 0.1 * a)
    np.testing.assert_allclose(acc.h[6:], 0.1 * a - qd)
    pos = PositionLimit().compute_qp_inequalities(cycle, 0.004)
    assert len(pos.h) == 1 and pos.G[0, 2] == 1.0  # only the elbow, towards its limit
    room = 0.05 - 0.1 * 0.004
    assert pos.h[0] == pytest.approx(stop_speed(room, a[2], j[2]))
    with pytest.raises(ConfigError, match="horizon"):
        AccelerationLimit(0.0)
