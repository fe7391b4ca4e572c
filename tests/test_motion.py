"""Moving obstacles (issue 15, part 1): the motion kinds, their parsing, and the dynamic scenes.

Bad ``motion:`` blocks as the CLI user meets them (one line, exit 2) are in
``tests/test_bad_input.py``'s table; here: the kinds' poses and twists, the
spec and scenario helpers, the round trip from YAML, the refusal of ``vfplan
plan`` and the shipped dynamic scenes at t = 0.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest
import yaml

from vfplan_pin.api import make_planner
from vfplan_pin.cli.main import main
from vfplan_pin.errors import ConfigError, ScenarioError
from vfplan_pin.io.scenario import build_problem, load_scenario, parse_scenario
from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.model.motion import LinearMotion, Motion, SinusoidMotion, WaypointMotion
from vfplan_pin.model.obstacles import ObstacleSpec, Pose, build_obstacle, obstacle_poses

REPO = Path(__file__).resolve().parent.parent
SCENARIOS = REPO / "scenarios"
DYNAMIC = ("dynamic_denso_box", "dynamic_ur5_swing", "dynamic_panda_walker")


def _rz(a: float) -> np.ndarray:
    return pin.exp3(np.array([0.0, 0.0, a]))


def _quat_z(a: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(a / 2), math.cos(a / 2))


def _slerp(q0, q1, s):
    """Textbook quaternion slerp (Shoemake), shorter way round: an independent reference."""
    q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
    d = float(np.dot(q0, q1))
    if d < 0:
        q1, d = -q1, -d
    th = math.acos(min(d, 1.0))
    q = (math.sin((1 - s) * th) * q0 + math.sin(s * th) * q1) / math.sin(th)
    x, y, z, w = q
    return pin.Quaternion(w, x, y, z).matrix()


# -- the three kinds: poses at known times ------------------------------------------------------

def test_linear_pose_and_rotation_about_the_centre():
    m = LinearMotion(velocity=(0.1, -0.2, 0.0), angular_velocity=(0.0, 0.0, 0.5))
    base_r = _rz(0.3)
    p, r = m.pose(2.0, (1.0, 2.0, 3.0), base_r)
    np.testing.assert_allclose(p, [1.2, 1.6, 3.0], atol=1e-12)
    np.testing.assert_allclose(r, _rz(0.3 + 1.0), atol=1e-12)
    p0, r0 = m.pose(0.0, (1.0, 2.0, 3.0), base_r)
    np.testing.assert_allclose(p0, [1.0, 2.0, 3.0])
    np.testing.assert_allclose(r0, base_r)


def test_sinusoid_pose_quarter_periods_and_phase():
    m = SinusoidMotion(amplitude=(0.0, 0.3, 0.1), period=4.0)
    np.testing.assert_allclose(m.pose(0.0, (1, 1, 1))[0], [1, 1, 1], atol=1e-12)
    np.testing.assert_allclose(m.pose(1.0, (1, 1, 1))[0], [1, 1.3, 1.1], atol=1e-12)
    np.testing.assert_allclose(m.pose(3.0, (1, 1, 1))[0], [1, 0.7, 0.9], atol=1e-12)
    np.testing.assert_allclose(m.pose(4.0, (1, 1, 1))[0], [1, 1, 1], atol=1e-12)
    np.testing.assert_allclose(m.pose(2.0)[1], np.eye(3))
    shifted = SinusoidMotion(amplitude=(0.0, 0.3, 0.1), period=4.0, phase=1.0)  # a time, not an angle
    np.testing.assert_allclose(shifted.pose(0.0)[0], [0, 0.3, 0.1], atol=1e-12)
    np.testing.assert_allclose(shifted.twist(0.0)[0], [0, 0, 0], atol=1e-12)  # at rest at the peak


def _wp(loop: bool = False) -> WaypointMotion:
    return WaypointMotion(times=(1.0, 2.0, 4.0, 5.0),
                          positions=((0, 0, 0), (1, 0, 0), (1, 2, 0), (0, 0, 0)),
                          orientations=(_quat_z(0.0), _quat_z(1.0), _quat_z(1.0), _quat_z(0.0)), loop=loop)


def test_waypoints_at_and_between_the_times():
    m = _wp()
    for t, want in [(1.0, (0, 0, 0)), (2.0, (1, 0, 0)), (4.0, (1, 2, 0)), (5.0, (0, 0, 0)),
                    (1.5, (0.5, 0, 0)), (3.0, (1, 1, 0)), (4.75, (0.25, 0.5, 0))]:
        np.testing.assert_allclose(m.pose(t, (10, 0, 0))[0], np.add(want, (10, 0, 0)), atol=1e-12, err_msg=str(t))
    np.testing.assert_allclose(m.pose(1.5)[1], _rz(0.5), atol=1e-12)
    np.testing.assert_allclose(m.pose(3.0)[1], _rz(1.0), atol=1e-12)
    # the declared rotation is applied first, the waypoint's rotation after it (world frame)
    base = pin.exp3(np.array([0.4, 0.0, 0.0]))
    np.testing.assert_allclose(m.pose(2.0, (0, 0, 0), base)[1], _rz(1.0) @ base, atol=1e-12)


def test_waypoints_hold_at_both_ends_without_loop():
    m = _wp()
    for t in (0.0, 0.5, 1.0 - 1e-9):
        np.testing.assert_allclose(m.pose(t)[0], [0, 0, 0], atol=1e-12)
        assert not np.any(m.twist(t)[0]) and not np.any(m.twist(t)[1])
    held = WaypointMotion(times=(0.0, 1.0), positions=((0, 0, 0), (0, 0, 2)))
    for t in (1.0, 1.5, 1e4):
        np.testing.assert_allclose(held.pose(t)[0], [0, 0, 2])
        assert not np.any(held.twist(t)[0])
    np.testing.assert_allclose(held.twist(0.5)[0], [0, 0, 2])


def test_waypoints_loop_wraps_with_the_period():
    m = _wp(loop=True)
    assert m.duration == 4.0
    for t in (1.0, 1.3, 2.0, 3.7, 4.9):
        for k in (1, 2, 7):
            p, r = m.pose(t + 4.0 * k)
            p0, r0 = m.pose(t)
            np.testing.assert_allclose(p, p0, atol=1e-9, err_msg=f"{t} + {k} periods")
            np.testing.assert_allclose(r, r0, atol=1e-9)
    np.testing.assert_allclose(m.pose(5.5)[0], m.pose(1.5)[0], atol=1e-12)  # not held at the last waypoint
    assert not np.allclose(m.pose(5.5)[0], _wp().pose(5.5)[0])


def test_slerp_midpoint_and_a_reference_slerp():
    a, b = _quat_z(0.0), _quat_z(math.pi / 2)
    m = WaypointMotion(times=(0.0, 1.0), positions=((0, 0, 0),) * 2, orientations=(a, b))
    np.testing.assert_allclose(m.pose(0.5)[1], _rz(math.pi / 4), atol=1e-12)
    rng = np.random.default_rng(15)
    for _ in range(20):
        q0, q1 = rng.normal(size=4), rng.normal(size=4)
        q0, q1 = q0 / np.linalg.norm(q0), q1 / np.linalg.norm(q1)
        s = float(rng.uniform())
        m = WaypointMotion(times=(0.0, 2.0), positions=((0, 0, 0),) * 2, orientations=(tuple(q0), tuple(q1)))
        np.testing.assert_allclose(m.pose(2.0 * s)[1], _slerp(q0, q1, s), atol=1e-9)


def test_slerp_takes_the_shorter_way_round():
    # -q is the same rotation as q: from 0 to 170 deg given as -q(170 deg), still 170 deg of turn, not 190
    q = np.array(_quat_z(math.radians(170)))
    m = WaypointMotion(times=(0.0, 1.0), positions=((0, 0, 0),) * 2, orientations=(_quat_z(0.0), tuple(-q)))
    np.testing.assert_allclose(m.pose(0.5)[1], _rz(math.radians(85)), atol=1e-12)


def test_orientations_use_the_scenarios_xyzw_convention():
    # [x, y, z, w] as the scenario's orientation: sin/cos in the z, w slots is a turn about z
    m = WaypointMotion(times=(0.0, 1.0), positions=((0, 0, 0),) * 2, orientations=(_quat_z(0.7), _quat_z(0.7)))
    np.testing.assert_allclose(m.pose(0.3)[1], Pose(quaternion=_quat_z(0.7)).rotation, atol=1e-12)
    np.testing.assert_allclose(m.pose(0.3)[1], _rz(0.7), atol=1e-12)


# -- twists against finite differences ----------------------------------------------------------

MOTIONS: list[tuple[str, Motion]] = [
    ("linear", LinearMotion(velocity=(0.3, -0.1, 0.2), angular_velocity=(0.2, -0.4, 0.9))),
    ("sinusoid", SinusoidMotion(amplitude=(0.2, 0.05, -0.3), period=1.7, phase=0.3)),
    ("waypoints", _wp()),
    ("waypoints-loop", _wp(loop=True)),
    ("waypoints-3d", WaypointMotion(times=(0.0, 0.7, 2.0),
                                    positions=((0, 0, 0), (0.3, -0.2, 0.1), (0.1, 0.4, -0.2)),
                                    orientations=((0, 0, 0, 1), (0.3, -0.2, 0.5, 0.8), (-0.4, 0.6, 0.1, 0.3)))),
]


@pytest.mark.parametrize("motion", [m for _, m in MOTIONS], ids=[n for n, _ in MOTIONS])
def test_twist_matches_finite_differences(motion):
    rng = np.random.default_rng(1515)
    base_p, base_r = np.array([0.3, -0.2, 0.5]), pin.exp3(np.array([0.1, 0.7, -0.3]))
    h = 1e-6
    times = list(rng.uniform(0.0, 12.0, size=40))
    corners = list(getattr(motion, "times", ()))
    if getattr(motion, "loop", False):
        corners = [c + k * motion.duration for c in corners for k in range(5)]
    for t in times:
        if any(abs(t - c) < 1e-3 for c in corners):
            continue  # a corner: the two one-sided derivatives differ
        t = max(t, h)
        p1, r1 = motion.pose(t + h, base_p, base_r)
        p0, r0 = motion.pose(t - h, base_p, base_r)
        v_fd = (p1 - p0) / (2 * h)
        w_fd = pin.log3(r1 @ r0.T) / (2 * h)  # world frame: R(t+h) = exp(2h [w]x) R(t-h)
        v, w = motion.twist(t)
        np.testing.assert_allclose(v, v_fd, atol=1e-6, err_msg=f"t = {t}")
        np.testing.assert_allclose(w, w_fd, atol=1e-6, err_msg=f"t = {t}")


def test_twist_at_a_waypoint_is_the_next_segments():
    m = _wp()
    np.testing.assert_allclose(m.twist(1.0)[0], [1, 0, 0])
    np.testing.assert_allclose(m.twist(2.0)[0], [0, 1, 0])
    np.testing.assert_allclose(m.twist(2.0)[1], [0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(m.twist(4.0)[1], [0, 0, -1.0], atol=1e-12)


# -- validation --------------------------------------------------------------------------------

@pytest.mark.parametrize(("build", "key", "expected"), [
    (lambda: LinearMotion(velocity=(1.0, 2.0)), "LinearMotion.velocity", "3 finite"),
    (lambda: LinearMotion(velocity=(0, 0, 0), angular_velocity=(0, math.nan, 0)),
     "LinearMotion.angular_velocity", "finite"),
    (lambda: SinusoidMotion(amplitude=(0, 0, 1), period=0.0), "SinusoidMotion.period", "a period in [0.008"),
    (lambda: SinusoidMotion(amplitude=(0, 0, 1), period=-2.0), "SinusoidMotion.period", "a period in [0.008"),
    (lambda: SinusoidMotion(amplitude=(0, 0, 1), period=1.0, phase=math.inf), "SinusoidMotion.phase", "time"),
    (lambda: WaypointMotion(times=(0.0,), positions=((0, 0, 0),)), "WaypointMotion.times", "at least 2"),
    (lambda: WaypointMotion(times=(0.0, 1.0, 1.0), positions=((0, 0, 0),) * 3), "WaypointMotion.times",
     "strictly increasing"),
    (lambda: WaypointMotion(times=(0.0, 2.0, 1.0), positions=((0, 0, 0),) * 3), "WaypointMotion.times",
     "strictly increasing"),
    (lambda: WaypointMotion(times=(-1.0, 1.0), positions=((0, 0, 0),) * 2), "WaypointMotion.times", "in [0"),
    (lambda: WaypointMotion(times=(0.0, 1.0), positions=((0, 0, 0),)), "WaypointMotion.positions",
     "one position per time"),
    (lambda: WaypointMotion(times=(0.0, 1.0), positions=((0, 0, 0), (1, 1))), "WaypointMotion.positions[1]",
     "3 finite"),
    (lambda: WaypointMotion(times=(0.0, 1.0), positions=((0, 0, 0),) * 2, orientations=((0, 0, 0, 1),)),
     "WaypointMotion.orientations", "one quaternion per time"),
    (lambda: WaypointMotion(times=(0.0, 1.0), positions=((0, 0, 0),) * 2, orientations=((0, 0, 0, 1), (0,) * 4)),
     "WaypointMotion.orientations[1]", "not all zero"),
    (lambda: WaypointMotion(times=(0.0, 1.0), positions=((0, 0, 0), (1, 0, 0)), loop=True),
     "WaypointMotion.positions", "closed"),
    (lambda: WaypointMotion(times=(0.0, 1.0), positions=((0, 0, 0),) * 2,
                            orientations=((0, 0, 0, 1), _quat_z(1.0)), loop=True),
     "WaypointMotion.orientations", "closed"),
    (lambda: WaypointMotion(times=(0.0, 1.0), positions=((0, 0, 0),) * 2, loop="yes"), "WaypointMotion.loop",
     "true or false"),
    (lambda: LinearMotion(velocity=(0, 0, 0)).pose(-1.0), "Motion.t", ">= 0"),
    (lambda: _wp().twist(math.nan), "Motion.t", ">= 0"),
])
def test_invalid_motions_raise_config_error(build, key, expected):
    with pytest.raises(ConfigError) as err:
        build()
    assert err.value.key == key
    assert expected in err.value.expected


def test_closed_loop_accepts_minus_q_as_the_same_orientation():
    q = _quat_z(0.4)
    WaypointMotion(times=(0.0, 1.0, 2.0), positions=((0, 0, 0), (1, 0, 0), (0, 0, 0)),
                   orientations=(q, _quat_z(1.0), tuple(-x for x in q)), loop=True)


# -- specs, poses at t, scenarios --------------------------------------------------------------

def test_spec_pose_at_and_obstacle_poses():
    moving = ObstacleSpec(name="m", type="sphere", radius=0.1, pose=Pose(position=(1, 0, 0), quaternion=_quat_z(0.2)),
                          motion=LinearMotion(velocity=(0, 1, 0), angular_velocity=(0, 0, 1)))
    static = ObstacleSpec(name="s", type="box", size=(1, 1, 1), pose=Pose(position=(0, 0, 2)))
    poses = obstacle_poses([moving, static], 0.5)
    np.testing.assert_allclose(poses[0].position, [1, 0.5, 0])
    np.testing.assert_allclose(poses[0].rotation, _rz(0.7), atol=1e-12)
    assert poses[1] is static.pose
    frozen = moving.at_time(0.5)
    assert frozen.motion is None and frozen.pose == poses[0]
    assert static.at_time(3.0) is static
    ob = build_obstacle(moving, t=2.0)
    assert ob.spec is moving  # the geometry is at t = 2, the spec keeps the motion
    np.testing.assert_allclose(ob.placements[0].translation, [1, 2, 0])
    with pytest.raises(ConfigError):
        obstacle_poses([moving], -0.1)


def test_plate_parts_move_with_the_plate():
    spec = ObstacleSpec(name="p", type="plate", size=(0.01, 0.9, 0.8), holes=(((0.0, 0.1), (0.2, 0.2)),),
                        motion=LinearMotion(velocity=(0, 0, 0), angular_velocity=(0, 0, math.pi / 2)))
    still, turned = build_obstacle(spec, t=0.0), build_obstacle(spec, t=1.0)
    for a, b in zip(still.placements, turned.placements):
        np.testing.assert_allclose(b.translation, _rz(math.pi / 2) @ a.translation, atol=1e-12)



@pytest.mark.parametrize("motion", [
    LinearMotion(velocity=(0.3, -0.2, 0.1)),
    SinusoidMotion(amplitude=(0.2, 0.05, 0.0), period=2.0, phase=0.3),
    WaypointMotion(times=(0.0, 1.0, 2.5), positions=((0, 0, 0), (0.2, 0.1, 0), (0, 0.3, 0.1))),
])
@pytest.mark.parametrize("extrapolate", [0.0, 0.5])
def test_a_scene_that_never_turns_moves_as_the_general_case_bit_for_bit(motion, extrapolate):
    """MovingScene's path for obstacles that only translate (rotations written once) equals the general one."""
    from vfplan_pin.model.scene_motion import MovingScene

    assert motion.translates_only
    specs = [ObstacleSpec(name="p", type="plate", size=(0.01, 0.9, 0.8), holes=(((0.0, 0.1), (0.2, 0.2)),),
                          pose=Pose(position=(0.4, 0.1, 0.5), quaternion=_quat_z(0.7)), motion=motion),
             ObstacleSpec(name="b", type="box", size=(0.1, 0.2, 0.3),
                          pose=Pose(position=(0.2, -0.3, 0.6), quaternion=_quat_z(-0.4)), motion=motion)]
    fast_obs = [build_obstacle(s) for s in specs]
    slow_obs = [build_obstacle(s) for s in specs]
    fast = MovingScene(fast_obs, extrapolate_s=extrapolate)
    slow = MovingScene(slow_obs, extrapolate_s=extrapolate)
    assert set(fast._fixed) == {0, 1}
    slow._fixed = {}  # the general case: the rotation products made every update
    for t in (0.0, 0.37, 1.0, 1.9, 3.2):
        fast.update(t)
        slow.update(t)
        np.testing.assert_array_equal(fast.twists, slow.twists)
        for a, b in zip(fast_obs, slow_obs):
            np.testing.assert_array_equal(a.aabb_min, b.aabb_min)
            np.testing.assert_array_equal(a.aabb_max, b.aabb_max)
            for pa, pb, ta, tb in zip(a.placements, b.placements, a.transforms, b.transforms):
                np.testing.assert_array_equal(pa.homogeneous, pb.homogeneous)
                np.testing.assert_array_equal(ta.getRotation(), tb.getRotation())
                np.testing.assert_array_equal(ta.getTranslation(), tb.getTranslation())
    assert not LinearMotion(velocity=(0, 0, 0), angular_velocity=(0, 0, 1)).translates_only

BASE = yaml.safe_load((SCENARIOS / "paper_task1.yaml").read_text(encoding="utf-8"))


def _with_motion(motion: dict) -> dict:
    data = copy.deepcopy(BASE)
    data["obstacles"].append({"name": "mover", "type": "box", "size": [0.1, 0.1, 0.1],
                              "position": [-0.6, -0.6, 1.6], "orientation": [0, 0, 0.6, 0.8], "motion": motion})
    return data


@pytest.mark.parametrize(("block", "want"), [
    ({"type": "linear", "velocity": [0, 0.1, 0]}, LinearMotion(velocity=(0, 0.1, 0))),
    ({"type": "linear", "velocity": [0, 0.1, 0], "angular_velocity": [0, 0, 2]},
     LinearMotion(velocity=(0, 0.1, 0), angular_velocity=(0, 0, 2))),
    ({"type": "sinusoid", "amplitude": [0.2, 0, 0], "period": 3}, SinusoidMotion(amplitude=(0.2, 0, 0), period=3.0)),
    ({"type": "sinusoid", "amplitude": [0.2, 0, 0], "period": 3, "phase": -0.5},
     SinusoidMotion(amplitude=(0.2, 0, 0), period=3.0, phase=-0.5)),
    ({"type": "waypoints", "times": [0, 1, 3], "positions": [[0, 0, 0], [0, 1, 0], [0, 0, 0]],
      "orientations": [[0, 0, 0, 1], [0, 0, 1.005, 0], [0, 0, 0, 1]], "loop": True},
     WaypointMotion(times=(0, 1, 3), positions=((0, 0, 0), (0, 1, 0), (0, 0, 0)),
                    orientations=((0, 0, 0, 1), (0, 0, 1, 0), (0, 0, 0, 1)), loop=True)),
    ({"type": "waypoints", "times": [0.5, 1], "positions": [[0, 0, 0], [0, 1, 0]]},
     WaypointMotion(times=(0.5, 1.0), positions=((0, 0, 0), (0, 1, 0)))),
])
def test_motion_block_round_trip(block, want):
    sc = parse_scenario(_with_motion(block), source="x.yaml")
    spec = sc.obstacles[-1]
    assert spec.motion == want
    assert type(spec.motion) is type(want)
    assert sc.moving_obstacles() == [2]
    assert all(ob.motion is None for ob in sc.obstacles[:2])  # static obstacles unchanged
    assert sc.frozen_at(1.0).moving_obstacles() == []
    assert spec.pose.quaternion == pytest.approx((0, 0, 0.6, 0.8))


def test_static_scenario_has_no_motion():
    sc = load_scenario(SCENARIOS / "paper_task1.yaml")
    assert sc.moving_obstacles() == []
    assert all(ob.motion is None for ob in sc.obstacles)
    assert sc.frozen_at(3.0) == sc


# -- vfplan plan on a moving scene: refused, one line, exit 2 ----------------------------------

def test_plan_refuses_a_moving_scene_in_one_line(tmp_path, capfd):
    path = SCENARIOS / "dynamic_denso_box.yaml"
    out = tmp_path / "out"
    capfd.readouterr()
    assert main(["plan", str(path), "--out", str(out)]) == 2
    o, err = capfd.readouterr()
    assert o == ""
    assert len(err.splitlines()) == 1, err
    assert str(path) in err and "obstacles[2].motion" in err
    assert "'crossing_box' moves" in err and "vfplan run" in err and "frozen_at" in err
    assert not out.exists()
    for argv in (["compare", str(path), "--out", str(out)],):
        assert main(argv) == 2
        assert len(capfd.readouterr().err.splitlines()) == 1
    assert not out.exists()


def test_validate_says_the_scene_moves(capfd):
    path = SCENARIOS / "dynamic_ur5_swing.yaml"
    capfd.readouterr()
    assert main(["validate", str(path)]) == 0
    o, err = capfd.readouterr()
    assert err == "" and len(o.splitlines()) == 1
    assert "ok" in o and "1 moving, checked at t = 0" in o and "vfplan run" in o


def test_api_refuses_and_plans_when_frozen_explicitly():
    sc = load_scenario(SCENARIOS / "dynamic_panda_walker.yaml")
    with pytest.raises(ScenarioError, match=r"obstacles\[2\]\.motion: a static scene"):
        make_planner(build_problem(sc))
    make_planner(build_problem(sc.frozen_at(0.0)))  # asked for explicitly: accepted


def test_moving_start_collision_names_t0(tmp_path, capfd):
    # a box that encloses the Denso's wrist at t = 0 and moves away: the start is refused all the same
    data = copy.deepcopy(BASE)
    data["obstacles"].append({"name": "cage", "type": "box", "size": [0.2, 0.2, 0.2],
                              "position": [0.37, 0.0, 0.615 - 1.0],
                              "motion": {"type": "waypoints", "times": [0, 1], "positions": [[0, 0, 1], [0, 0, 3]]}})
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    capfd.readouterr()
    assert main(["validate", str(path)]) == 2
    err = capfd.readouterr().err
    assert len(err.splitlines()) == 1 and "start_deg" in err and "obstacles at t = 0" in err


# -- the shipped dynamic scenes ----------------------------------------------------------------

def _distance_to_point(ob, point) -> float:
    probe = coal.Sphere(1e-4)
    tp = coal.Transform3s(np.eye(3), np.asarray(point, float))
    return min(float(coal.distance(s, coal.Transform3s(p.rotation, p.translation), probe, tp,
                                   coal.DistanceRequest(), coal.DistanceResult()))
               for s, p in zip(ob.shapes, ob.placements))


@pytest.mark.parametrize("name", DYNAMIC)
def test_dynamic_scene_start_is_free_at_t0(name):
    sc = load_scenario(SCENARIOS / f"{name}.yaml")
    assert sc.moving_obstacles(), "a dynamic scene moves"
    assert "vfplan run executes it online" in sc.description
    pb = build_problem(sc)
    obstacles = [build_obstacle(spec, sc.source, t=0.0) for spec in sc.obstacles]
    checker = CollisionChecker(pb.robot, obstacles, sc.allowed_contacts)
    c = checker.clearance(pb.start)
    assert c.distance > 0.01, c.describe()


def _segment_distance(spec, t: float, a, b) -> float:
    """Distance [m] (negative: inside) from the obstacle at time t to the straight segment a-b (41 points)."""
    ob = build_obstacle(spec, t=t)
    return min(_distance_to_point(ob, a + s * (b - a)) for s in np.linspace(0.0, 1.0, 41))


@pytest.mark.parametrize(("name", "t_cross"), [("dynamic_denso_box", 5.0), ("dynamic_ur5_swing", 1.0)])
def test_dynamic_scene_obstacle_cuts_the_straight_path(name, t_cross):
    """Clear of the straight line from the start's end-effector to the target at t = 0, across it later."""
    sc = load_scenario(SCENARIOS / f"{name}.yaml")
    pb = build_problem(sc)
    spec = sc.obstacles[sc.moving_obstacles()[0]]
    a, b = pb.robot.ee_position(pb.start), np.asarray(sc.targets[0].position)
    assert _segment_distance(spec, 0.0, a, b) > 0.1
    assert _segment_distance(spec, t_cross, a, b) < 0.0


def test_denso_box_covers_the_target_only_for_a_while():
    sc = load_scenario(SCENARIOS / "dynamic_denso_box.yaml")
    spec, target = sc.obstacles[2], sc.targets[0].position
    assert _distance_to_point(build_obstacle(spec, t=5.0), target) < 0.0  # inside, at the description's 4.5-5.5 s
    assert _distance_to_point(build_obstacle(spec, t=4.4), target) > 0.0
    assert _distance_to_point(build_obstacle(spec, t=5.6), target) > 0.0


def test_walker_passes_a_tenth_of_a_metre_from_the_target():
    sc = load_scenario(SCENARIOS / "dynamic_panda_walker.yaml")
    spec, target = sc.obstacles[2], sc.targets[0].position
    assert spec.radius == 0.25 and spec.length == 1.2
    ds = {float(t): _distance_to_point(build_obstacle(spec, t=float(t)), target) for t in np.linspace(0, 4, 401)}
    t_min = min(ds, key=ds.__getitem__)
    assert t_min == pytest.approx(1.65, abs=0.01)
    assert ds[t_min] == pytest.approx(0.10, abs=2e-3)
    np.testing.assert_allclose(spec.motion.twist(2.0)[0] if spec.motion else None, [0, 1.0, 0])  # 1 m/s


def test_pendulum_top_stays_at_its_pivot():
    """The UR5 scene's claim: sampled at 16 waypoints a period, the bar's top end stays within 4 mm of the pivot."""
    sc = load_scenario(SCENARIOS / "dynamic_ur5_swing.yaml")
    spec = sc.obstacles[sc.moving_obstacles()[0]]
    assert spec.size is not None
    pivot = np.array([0.47, -0.12, 0.95])
    half = np.array([0.0, 0.0, spec.size[2] / 2])
    worst = 0.0
    for t in np.linspace(0.0, 8.0, 801):
        pose = spec.pose_at(float(t))
        top = np.asarray(pose.position) + pose.rotation @ half
        worst = max(worst, float(np.linalg.norm(top - pivot)))
    assert worst < 4e-3
    np.testing.assert_allclose(spec.pose_at(1.0).position, spec.pose.position, atol=1e-9)  # hanging at t = 1 s
    np.testing.assert_allclose(spec.pose_at(5.0).position, spec.pose_at(1.0).position, atol=1e-9)  # period 4 s
    np.testing.assert_allclose(spec.pose_at(20.0).position, spec.pose_at(0.0).position, atol=1e-9)  # rests after 8 s


def test_readme_motion_example_parses():
    """The ``motion:`` example of scenarios/README.md is a valid block of each kind."""
    text = (SCENARIOS / "README.md").read_text(encoding="utf-8")
    section = text.split("## Moving obstacles", 1)[1]
    block = section.split("```yaml\n", 1)[1].split("```", 1)[0]
    data = copy.deepcopy(BASE)
    data["obstacles"] += yaml.safe_load(block)["obstacles"]
    sc = parse_scenario(data, source="README.md")
    kinds = [type(ob.motion) for ob in sc.obstacles if ob.motion is not None]
    assert kinds == [LinearMotion, WaypointMotion, SinusoidMotion]
    wp = sc.obstacles[3].motion
    assert isinstance(wp, WaypointMotion) and wp.loop


def test_moving_scenario_pickles_for_worker_processes():
    import pickle

    sc = load_scenario(SCENARIOS / "dynamic_ur5_swing.yaml")
    back = pickle.loads(pickle.dumps(sc))
    assert back == sc
    np.testing.assert_allclose(back.obstacles[1].pose_at(2.3).rotation, sc.obstacles[1].pose_at(2.3).rotation)
