"""Online execution (issue 15, part 2): the scene moved in place, relative Er, the Ruckig filter, vfplan run."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from vfplan_pin.adapters.online_filter import OnlineFilter
from vfplan_pin.adapters.timing import TimingLimits
from vfplan_pin.cli.main import main
from vfplan_pin.config import OnlineOptions
from vfplan_pin.errors import ConfigError
from vfplan_pin.forces import kernels
from vfplan_pin.io.scenario import build_problem, load_scenario, parse_scenario
from vfplan_pin.methods.online import run_online
from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.model.scene_motion import MovingScene

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


@pytest.fixture(scope="module")
def swing():
    return build_problem(load_scenario(SCENARIOS / "dynamic_ur5_swing.yaml"))


def test_moved_boxes_are_the_bounds_of_each_parts_world_corners():
    """A spinning, translating plate with holes (several parts, off the obstacle's frame), extrapolated: each
    part's world box is the bounds of its local box's eight corners where the part is, and its Coal pose is
    the obstacle's pose times the part's own placement."""
    import pinocchio as pin

    spec = {"name": "boxes", "robot": "ur5", "start": [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0],
            "obstacles": [{"name": "plate", "type": "plate", "size": [0.02, 0.6, 0.4], "position": [0.6, 0.0, 0.9],
                           "orientation": [0.0, 0.0, 0.3826834, 0.9238795],
                           "holes": [{"center": [0.0, 0.0], "size": [0.2, 0.1]}],
                           "motion": {"type": "linear", "velocity": [0.1, -0.05, 0.02],
                                      "angular_velocity": [0.3, -0.2, 0.5]}}],
            "targets": [{"position": [0.4, 0.0, 0.3]}]}
    pb = build_problem(parse_scenario(spec, source="<boxes>"))
    ob = pb.obstacles[0]
    assert len(ob.shapes) > 1
    scene = MovingScene(pb.obstacles, extrapolate_s=0.25)
    for t in (0.0, 0.4, 1.7):
        scene.update(t)
        v, w = ob.spec.motion.twist(t)
        pose = ob.spec.pose_at(t).se3()
        moved = pin.SE3(pin.exp3(np.asarray(w) * 0.25) @ pose.rotation, pose.translation + np.asarray(v) * 0.25)
        for k, (lr, lp, corners) in enumerate(scene._parts[0]):
            part = moved * pin.SE3(lr, lp)
            np.testing.assert_allclose(ob.placements[k].rotation, part.rotation, atol=1e-12)
            np.testing.assert_allclose(ob.placements[k].translation, part.translation, atol=1e-12)
            np.testing.assert_allclose(ob.transforms[k].getTranslation(), part.translation, atol=1e-12)
            world = corners @ part.rotation.T + part.translation
            np.testing.assert_allclose(ob.aabb_min[k], world.min(axis=0), atol=1e-12)
            np.testing.assert_allclose(ob.aabb_max[k], world.max(axis=0), atol=1e-12)


def test_scene_moves_in_place_and_tells_the_checker(swing):
    obs = swing.obstacles
    i = next(k for k, ob in enumerate(obs) if ob.spec.motion is not None)
    ob = obs[i]
    tf_ids = [id(tf) for tf in ob.transforms]
    checker = CollisionChecker(swing.robot, obs, swing.scenario.allowed_contacts)
    scene = MovingScene(obs)
    scene.attach(checker)
    before = dict((o, d) for _, o, d in checker.pair_distances(swing.start))
    for t in (0.7, 1.3, 2.9):
        scene.update(t)
        pose = ob.spec.pose_at(t)
        assert [id(tf) for tf in ob.transforms] == tf_ids  # the same Coal objects, moved
        np.testing.assert_allclose(np.asarray(ob.transforms[0].getTranslation()) if hasattr(
            ob.transforms[0], "getTranslation") else ob.placements[0].translation, pose.position, atol=1e-12)
        np.testing.assert_allclose(ob.placements[0].rotation, pose.rotation, atol=1e-12)
        g = checker._obstacle_geoms[i][0]
        np.testing.assert_allclose(checker.geometry_model.geometryObjects[g].placement.translation, pose.position,
                                   atol=1e-12)
        # the box still bounds the part
        assert np.all(ob.aabb_min[0] <= np.asarray(pose.position) + 1e-12)
        assert np.all(ob.aabb_max[0] >= np.asarray(pose.position) - 1e-12)
        v, w = ob.spec.motion.twist(t)
        np.testing.assert_allclose(scene.twists[i, :3], v)
        np.testing.assert_allclose(scene.twists[i, 3:6], w)
    after = dict((o, d) for _, o, d in checker.pair_distances(swing.start))
    name = ob.name
    assert after[name] != pytest.approx(before[name])  # the checker saw the move
    scene.update(0.0)
    back = dict((o, d) for _, o, d in checker.pair_distances(swing.start))
    assert back[name] == pytest.approx(before[name], abs=1e-12)


def test_moving_scene_refuses_bad_lookahead(swing):
    with pytest.raises(ConfigError, match="lookahead"):
        MovingScene(swing.obstacles, lookahead_s=-1.0)


def test_relative_er_matches_the_point_velocities():
    rng = np.random.default_rng(3)
    nv = 6
    J = rng.normal(size=(6, nv))
    v = rng.normal(size=nv)
    support = np.zeros((8, nv), dtype=np.int8)
    support[4, :4] = 1
    f = rng.normal(size=3)
    p = rng.normal(size=3)
    tw = np.concatenate([rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)])
    vlink = sum((J[:3, i] + np.cross(J[3:, i], f)) * v[i] for i in range(4))
    vob = tw[:3] + np.cross(tw[3:6], p - tw[6:])
    vmax = 10.0
    expect = min(np.linalg.norm(vlink - vob) / vmax, 1.0)
    got = kernels.relative_er(J, v, support, 4, f[0], f[1], f[2], tw, p[0], p[1], p[2], vmax)
    assert got == pytest.approx(expect, rel=1e-12)
    # an obstacle moving with the link point: no relative speed
    tw2 = np.concatenate([vlink, np.zeros(3), p])
    assert kernels.relative_er(J, v, support, 4, f[0], f[1], f[2], tw2, p[0], p[1], p[2], vmax) == \
        pytest.approx(0.0, abs=1e-12)


def test_online_filter_keeps_the_limits():
    lim = TimingLimits(velocity=(2.0,) * 3, acceleration=(5.0,) * 3, jerk=(100.0,) * 3)
    T = 0.004
    f = OnlineFilter(lim, T, np.zeros(3))
    rng = np.random.default_rng(1)
    qs, vs, accs = [], [], []
    target = np.zeros(3)
    for k in range(1500):
        if k % 40 == 0:
            target = rng.uniform(-1.9, 1.9, 3)
        f.update(target)
        qs.append(f.q.copy())
        vs.append(f.qd.copy())
        accs.append(f.qdd.copy())
    v, a = np.array(vs), np.array(accs)
    assert np.max(np.abs(v)) <= 2.0 + 1e-9
    assert np.max(np.abs(a)) <= 5.0 + 1e-9
    assert np.max(np.abs(np.diff(a, axis=0))) / T <= 100.0 * (1 + 1e-6)
    # the position is the integral of the velocity (Ruckig's own state, not a separate integrator)
    q = np.array(qs)
    np.testing.assert_allclose(np.diff(q, axis=0), 0.5 * (v[1:] + v[:-1]) * T, atol=2e-5)
    # between cycles: Ruckig's trajectory, continuous with the cycle's end
    np.testing.assert_allclose(f.within_cycle(T), f.q, atol=1e-12)


def test_options_are_checked():
    with pytest.raises(ConfigError, match="rate_hz"):
        OnlineOptions(rate_hz=0)
    with pytest.raises(ConfigError, match="check_rate_hz"):
        OnlineOptions(rate_hz=300, check_rate_hz=1000)
    with pytest.raises(ConfigError, match="predict_s"):
        OnlineOptions(predict_s=-0.1)
    with pytest.raises(ConfigError, match="duration_s"):
        OnlineOptions(duration_s=1e6)


def test_run_reaches_and_checks_in_space_time():
    pb = build_problem(load_scenario(SCENARIOS / "dynamic_panda_walker.yaml"))
    walker = next(ob for ob in pb.obstacles if ob.spec.motion is not None)
    tf_ids = [id(tf) for tf in walker.transforms]
    r = run_online(pb, OnlineOptions(duration_s=4.0))
    m = r.metrics()
    assert m["status"] == "reached" and m["success"], m["message"]
    assert m["time_to_goal_s"] is not None and m["time_to_goal_s"] < 4.0
    assert m["check_samples"] == 4001  # 1 kHz over 4 s
    assert m["min_clearance_m"] > 0
    assert set(m["cycle_cost_us"]) == {"scene", "kinematics", "distances", "forces", "dynamics", "filter", "guard",
                                       "safety", "arms", "other"}
    assert m["cycles"] == 1000 and m["missed_cycles"] >= 0
    # the parts add up to the cycle; the default (online profile) runs the safety layer, not the guard
    np.testing.assert_allclose(r.cost_s.sum(axis=1), r.cycle_s)
    assert m["cycle_cost_us"]["safety"]["median"] > 0 and m["cycle_cost_us"]["guard"]["p99"] == 0
    assert m["safety"]["cycles"] == 1000
    assert m["cycle_time_us"]["p99"] >= m["cycle_time_us"]["median"] > 0
    assert [id(tf) for tf in walker.transforms] == tf_ids  # moved in place, never rebuilt
    # the command keeps the velocity limits
    vlim = np.array(m["velocity_limits_rad_s"])
    assert np.all(np.abs(r.qd) <= vlim + 1e-9)
    # the obstacle poses are those of the motion
    k = 250
    np.testing.assert_allclose(r.obstacle_poses[0, k, :3], walker.spec.pose_at(float(r.times[k])).position)


def _ram_scene(speed: float = 1.0) -> dict:
    """A big box driven straight through the UR5's base: no arm motion avoids it."""
    return {"name": "ram", "robot": "ur5", "start": [0, -1.5708, 1.5708, -1.5708, -1.5708, 0],
            "obstacles": [{"name": "bench", "type": "box", "size": [1.2, 1.2, 0.05], "position": [0, 0, -0.025]},
                          {"name": "ram", "type": "box", "size": [0.3, 0.3, 0.3], "position": [-1.2, 0.0, 0.2],
                           "motion": {"type": "linear", "velocity": [speed, 0.0, 0.0]}}],
            "targets": [{"position": [0.45, -0.35, 0.30]}], "allowed_contacts": [["base_link", "bench"]]}


def test_a_touch_is_status_collision_with_its_time_and_pair():
    pb = build_problem(parse_scenario(_ram_scene(), source="<ram>"))
    r = run_online(pb, OnlineOptions(duration_s=2.0))
    m = r.metrics()
    assert m["status"] == "collision" and not m["success"]
    assert m["collision"]["pair"][1] == "ram"
    # the box's near face reaches the base (radius < 0.1 m) at about (1.2 - 0.15 - 0.1) / 1 s
    assert 0.7 < m["collision"]["time_s"] < 1.2
    assert m["min_clearance_m"] < 0


def test_predict_adds_the_future_for_the_field_only():
    pb = build_problem(parse_scenario(_ram_scene(1.0), source="<ram>"))
    r0 = run_online(pb, OnlineOptions(duration_s=1.0, extrapolate_s=0.0))
    r1 = run_online(pb, OnlineOptions(duration_s=1.0, predict_s=0.5))  # the profile's look-ahead yields to it
    assert r1.options.extrapolate_s == 0.0
    assert r1.metrics()["predict_s"] == 0.5
    # the same judge: the obstacles at t, not the predicted ones
    assert r0.check.samples == r1.check.samples == 1001
    assert not np.allclose(r0.q, r1.q)  # the field saw the ghost


def test_cli_run_writes_the_files(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(["run", str(SCENARIOS / "dynamic_panda_walker.yaml"), "--duration", "4", "--out", str(out),
               "--quiet"])
    assert rc == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "reached" and m["method"] == "vf-online"
    head = (out / "timed_trajectory.csv").read_text().splitlines()
    assert head[0].startswith("t,q_panda_joint1") and len(head) == 1 + 1001
    obs = (out / "obstacles.csv").read_text().splitlines()
    assert obs[0] == "t,name,x,y,z,qx,qy,qz,qw" and obs[1].split(",")[1] == "walker"
    assert len(obs) == 1 + 1001


@pytest.mark.parametrize("flags, key", [
    (["--rate", "0"], "--rate"),
    (["--duration", "-1"], "--duration"),
    (["--predict", "-0.5"], "--predict"),
    (["--rate", "300", "--check-rate", "1000"], "--check-rate"),
    (["--time-scale", "nan"], "--time-scale"),
    (["--velocity-scale", "2"], "--velocity-scale"),
    (["--profile", "fast"], "--profile"),
    (["--qp-solver", "osqp"], "--qp-solver"),
    (["--er-mode", "sideways"], "--er-mode"),
    (["--damper-di", "0.04"], "--damper-di"),  # not beyond d_s (0.05 m)
    (["--damper-ds", "-1"], "--damper-ds"),
    (["--damper-xi", "0"], "--damper-xi"),
    (["--predict", "0.5", "--extrapolate", "0.5"], "--extrapolate"),
])
def test_cli_run_bad_flags(tmp_path, capsys, flags, key):
    out = tmp_path / "run"
    rc = main(["run", str(SCENARIOS / "dynamic_panda_walker.yaml"), "--out", str(out), *flags])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and key in err[0] and "<command line>" in err[0]
    assert not out.exists()


def test_plan_still_refuses_a_moving_scene(tmp_path, capsys):
    rc = main(["plan", str(SCENARIOS / "dynamic_panda_walker.yaml"), "--out", str(tmp_path / "p")])
    err = capsys.readouterr().err
    assert rc == 2 and "obstacles[2].motion" in err and "vfplan run" in err


def test_points_obstacle_cannot_move(tmp_path):
    sc = _ram_scene()
    sc["obstacles"].append({"name": "cloud", "type": "points", "file": str(tmp_path / "c.xyz"),
                            "motion": {"type": "linear", "velocity": [1, 0, 0]}})
    with pytest.raises(Exception, match=r"obstacles\[2\]\.motion"):
        parse_scenario(sc, source="<x>")


def test_time_scale_changes_the_pace_not_the_judge():
    pb = build_problem(load_scenario(SCENARIOS / "panda_box.yaml"))
    slow = run_online(pb, OnlineOptions(duration_s=6.0, time_scale=1.5))
    fast = run_online(pb, OnlineOptions(duration_s=6.0, time_scale=3.0))
    assert fast.success and fast.time_to_goal_s is not None
    assert slow.time_to_goal_s is None or slow.time_to_goal_s > fast.time_to_goal_s
    assert math.isfinite(slow.check.min_clearance_m)



#: A low wall across the UR5's way to a target behind it (reachable over the wall).
TRAP = {
    "name": "trap", "robot": "ur5", "start": [0, -1.5708, 1.5708, -1.5708, -1.5708, 0],
    "obstacles": [{"name": "bench", "type": "box", "size": [1.2, 1.2, 0.05], "position": [0, 0, -0.025]},
                  {"name": "wall", "type": "box", "size": [0.6, 0.1, 0.3], "position": [0.45, -0.15, 0.15]}],
    "targets": [{"position": [0.45, -0.35, 0.15]}],
    "allowed_contacts": [["base_link", "bench"]],
}


def test_stall_replanning_hands_a_plan_over(monkeypatch):
    """Without progress for replan_stall_s, OMPL plans from the current command (IK goal, the scene now);
    the plan reaches the loop after its own wall time and changes where the arm goes.  (Whether that
    recovers trapped runs is measured by the dynamic benchmark's vf-replan: on its set, it does not.)"""
    from vfplan_pin.methods import online_loop

    monkeypatch.setattr(online_loop._StallReplanner, "latency_s", 0.2)  # not the plan's wall time: load-free
    pb = build_problem(parse_scenario(TRAP, source="<trap>"))
    alone = run_online(pb, OnlineOptions(duration_s=6.0))
    assert "replans" not in alone.extra
    r = run_online(pb, OnlineOptions(duration_s=6.0, replan_stall_s=1.0))
    m = r.metrics()
    assert m["replans"] >= 1 and m["replans_found"] >= 1
    assert m["replan_time_s"]["median"] > 0
    first = int(1.0 * 250)  # no hand-over can come before the first stall
    np.testing.assert_allclose(r.q[:first], alone.q[:first], atol=1e-12)
    assert not np.allclose(r.q[-1], alone.q[-1], atol=1e-3)
    with pytest.raises(ConfigError, match="replan_stall_s"):
        OnlineOptions(replan_stall_s=-1.0)


def test_the_compiled_command_is_the_scaled_and_braked_step_bit_for_bit():
    """OnlineStepper's compiled ``_command`` against the same rule in numpy, on random steps near the limits."""
    from vfplan_pin.engine.online import _command

    rng = np.random.default_rng(3)
    n = 7
    lower, upper = -np.linspace(1.5, 2.9, n), np.linspace(1.4, 2.8, n)
    for _ in range(300):
        q = rng.uniform(lower - 0.05, upper + 0.05)
        q1 = q + rng.normal(size=n) * rng.choice([1e-4, 1e-2, 0.1])
        vlim, alim, period = rng.uniform(0.5, 3.0, n), rng.uniform(2.0, 20.0, n), 0.004
        ref = (q1 - q) / period
        peak = np.max(np.abs(ref) / vlim)
        if peak > 1.0:
            ref /= peak
        room = np.where(ref > 0, upper - q, q - lower)
        cap = np.sqrt(2.0 * alim * np.maximum(room, 0.0))
        np.clip(ref, -cap, cap, out=ref)
        out = np.empty(n)
        _command(q, q1, period, vlim, lower, upper, alim, out)
        np.testing.assert_array_equal(out, ref)


# -- the joint push (OnlineOptions.joint_push_n_m) ---------------------------------------------------

def _push_case(q):
    import pinocchio as pin

    from vfplan_pin.engine.online import joint_push
    from vfplan_pin.forces.base import support_matrix
    from vfplan_pin.io.robot_file import load_robot

    r = load_robot("panda")
    data = r.model.createData()
    pin.computeJointJacobians(r.model, data, q)
    ee = np.asarray(r.ee_position(q, data), float)

    def push(w, band=0.3, k=100.0):
        tau = np.zeros(r.nq)
        joint_push(np.ascontiguousarray(q), np.ascontiguousarray(r.lower), np.ascontiguousarray(r.upper), band, k,
                   data.J, support_matrix(r.model), r.ee_joint, ee, np.ascontiguousarray(w, dtype=float), tau)
        return tau

    def fd_jacobian(eps=1e-7):  # the end effector's position Jacobian by central differences (independent)
        cols = []
        for i in range(r.nq):
            dq = np.zeros(r.nq)
            dq[i] = eps
            cols.append((r.ee_position(q + dq) - r.ee_position(q - dq)) / (2 * eps))
        return np.array(cols).T

    return r, push, fd_jacobian()


def test_the_joint_push_leaves_the_end_effector_alone_and_pushes_off_the_limits():
    """Near a limit: the push is in the end effector's null space (J_p W tau = 0, by finite differences),
    it lowers the joint-range cost (t0 . tau > 0) and turns joint 4 off its upper limit; away from every
    limit it adds nothing."""
    q = np.array([0.3, 0.4, 2.85, -0.09, -0.5, 3.70, 0.2])  # joints 3, 4 and 6 within 0.3 rad of a limit
    r, push, Jp = _push_case(q)
    for w in (np.ones(r.nq), 1.0 / np.array([200, 200, 200, 200, 100, 100, 1.0])):
        tau = push(w)
        assert np.linalg.norm(tau) > 10.0
        assert np.linalg.norm(Jp @ (w * tau)) <= 1e-6 * np.linalg.norm(w * tau)
        d_lo, d_hi = q - r.lower, r.upper - q
        t0 = (np.where(d_lo < 0.3, 100.0 * (0.3 - d_lo) / 0.3, 0.0)
              - np.where(d_hi < 0.3, 100.0 * (0.3 - d_hi) / 0.3, 0.0))
        assert float(t0 @ (w * tau)) > 0.0  # a projection of the push keeps part of it, never the opposite
    tau = push(np.ones(r.nq))
    assert tau[3] < 0.0  # joint 4 is 0.02 rad below its upper limit: pushed down
    mid = 0.5 * (r.lower + r.upper)
    _, push_mid, _ = _push_case(mid)
    np.testing.assert_array_equal(push_mid(np.ones(r.nq)), np.zeros(r.nq))


def test_the_joint_push_is_the_online_profiles_and_not_the_papers(tmp_path):
    from vfplan_pin.config import JOINT_PUSH_N_M, PROFILES

    assert OnlineOptions().joint_push_n_m == JOINT_PUSH_N_M == PROFILES["online"]["online"]["joint_push_n_m"] > 0
    assert OnlineOptions(profile="paper").joint_push_n_m == 0.0
    assert OnlineOptions(joint_push_n_m=0.0).joint_push_n_m == 0.0
    with pytest.raises(ConfigError, match="joint_push_band_rad"):
        OnlineOptions(joint_push_band_rad=0.0)
