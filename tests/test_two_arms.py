"""Two arms in one cell: the arms: format, placed robots, arm capsules as moving obstacles, the arm-arm check."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from vfplan_pin.cli.main import main
from vfplan_pin.config import OnlineOptions
from vfplan_pin.engine.result import Status
from vfplan_pin.errors import InputError
from vfplan_pin.io.multi_arm import build_multi_problem
from vfplan_pin.io.robot_file import load_robot
from vfplan_pin.io.scenario import build_problem, parse_scenario
from vfplan_pin.methods.online_multi import arm_arm_check, run_online_multi
from vfplan_pin.model.arms import ArmArmChecker, ArmCapsules
from vfplan_pin.model.robot import place_robot

SCENE = Path(__file__).resolve().parents[1] / "scenarios" / "dynamic_two_ur5.yaml"


def _data() -> dict:
    return yaml.safe_load(SCENE.read_text())


BAD = [
    ("arms[1].base.position", lambda d: d["arms"][1]["base"].__setitem__("position", [0, 1])),
    ("arms[0].base.orientation", lambda d: d["arms"][0]["base"].__setitem__("orientation", [0, 0, 0, 0])),
    ("arms[1].name", lambda d: d["arms"][1].__setitem__("name", "left")),
    ("arms[0].robot", lambda d: d["arms"][0].__setitem__("robot", "no_such_robot")),
    ("arms[1].start", lambda d: d["arms"][1].__setitem__("start", [0, 0, 0])),
    ("arms[0].targets[0].position", lambda d: d["arms"][0]["targets"][0].__setitem__("position", [5, 0, 0])),
    ("robot", lambda d: d.__setitem__("robot", "ur5")),
    ("arms[1].speed", lambda d: d["arms"][1].__setitem__("speed", 1)),
    ("arms", lambda d: d.__setitem__("arms", [])),
    # the right arm standing in the left one: the starts touch each other
    ("arms[1].start", lambda d: d["arms"][1]["base"].__setitem__("position", [0.0, -0.40, 0.0])),
]


@pytest.mark.parametrize(("key", "edit"), BAD, ids=[f"{k}-{i}" for i, (k, _) in enumerate(BAD)])
def test_bad_arms_input_names_the_key(key, edit):
    d = _data()
    edit(d)
    with pytest.raises(InputError) as exc:
        build_multi_problem(parse_scenario(d, source="two.yaml"))
    assert exc.value.key_path == key
    assert "two.yaml" in str(exc.value) and "\n" not in str(exc.value)


@pytest.mark.parametrize("command", ["validate", "run"])
def test_cli_exit_2_nothing_written(tmp_path, capsys, command):
    d = _data()
    d["arms"][1]["base"]["position"] = [0, "x", 0]
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(d))
    out = tmp_path / "out"
    argv = [command, str(f)] + (["--out", str(out), "--duration", "0.1"] if command == "run" else [])
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "arms[1].base.position" in err and err.count("\n") == 1
    assert not out.exists()


def test_single_arm_tools_refuse_arms():
    with pytest.raises(InputError) as exc:
        build_problem(parse_scenario(_data(), source="two.yaml"))
    assert exc.value.key_path == "arms"


def test_placed_robot_fk_and_geometry_move_along():
    r = load_robot("ur5")
    base = pin.SE3(pin.rpy.rpyToMatrix(0.1, -0.2, 1.3), np.array([0.3, -0.5, 0.1]))
    p = place_robot(r, base, "placed")
    q = np.random.default_rng(1).uniform(r.lower, r.upper)
    d0, d1 = r.model.createData(), p.model.createData()
    pin.framesForwardKinematics(r.model, d0, q)
    pin.framesForwardKinematics(p.model, d1, q)
    for i in range(1, len(r.model.frames)):  # frame 0 is the world
        assert np.allclose((base * d0.oMf[i]).homogeneous, d1.oMf[i].homogeneous, atol=1e-12)
    assert np.allclose(p.ee_position(q), base.act(r.ee_position(q)))
    g0, g1 = pin.GeometryData(r.collision_model), pin.GeometryData(p.collision_model)
    pin.updateGeometryPlacements(r.model, d0, r.collision_model, g0)
    pin.updateGeometryPlacements(p.model, d1, p.collision_model, g1)
    for a, b in zip(g0.oMg, g1.oMg):
        assert np.allclose((base * a).homogeneous, b.homogeneous, atol=1e-12)
    # the original (cached) robot is untouched
    assert np.allclose(load_robot("ur5").model.jointPlacements[1].translation, r.model.jointPlacements[1].translation)
    assert not np.allclose(p.model.jointPlacements[1].translation, r.model.jointPlacements[1].translation)


def test_capsules_pose_and_twist_from_fk():
    r = place_robot(load_robot("ur5"), pin.SE3(np.eye(3), np.array([0.0, 0.45, 0.0])))
    rng = np.random.default_rng(2)
    q, qd = rng.uniform(r.lower, r.upper) * 0.5, rng.normal(size=r.nq) * 0.3
    caps = ArmCapsules("b", r, q)
    tf_ids = [id(ob.transforms[0]) for ob in caps.obstacles]
    caps.update(q, qd)
    data = r.model.createData()
    pin.framesForwardKinematics(r.model, data, q)
    h = 1e-6
    data2 = r.model.createData()
    pin.framesForwardKinematics(r.model, data2, q + h * qd)
    for k, ob in enumerate(caps.obstacles):
        f1, f2 = r.ellipsoid_frame_ids[k]
        p1, p2 = data.oMf[f1].translation, data.oMf[f2].translation
        c = 0.5 * (p1 + p2)
        assert np.allclose(ob.transforms[0].getTranslation(), c)
        assert np.allclose(ob.transforms[0].getRotation()[:, 2], (p2 - p1) / np.linalg.norm(p2 - p1))
        assert np.allclose(ob.placements[0].translation, c)
        c2 = 0.5 * (data2.oMf[f1].translation + data2.oMf[f2].translation)
        assert np.allclose(caps.twists[k, :3], (c2 - c) / h, atol=1e-4)
        assert np.all(ob.aabb_min[0] <= np.minimum(p1, p2)) and np.all(ob.aabb_max[0] >= np.maximum(p1, p2))
    assert tf_ids == [id(ob.transforms[0]) for ob in caps.obstacles]  # moved in place


def test_other_arm_capsules_follow_after_a_cycle():
    mp = build_multi_problem(parse_scenario(_data(), source=str(SCENE)))
    res = run_online_multi(mp, OnlineOptions(duration_s=0.2, time_scale=2.0, arms_in_field=True))
    # run_online_multi leaves the capsules at the starts; re-place them at the last command and compare
    right = mp.arms[1]
    caps = ArmCapsules("right", right.robot, right.start)
    caps.update(res.arms[1].q[-1], res.arms[1].qd[-1])
    data = right.robot.model.createData()
    pin.framesForwardKinematics(right.robot.model, data, res.arms[1].q[-1])
    f1, f2 = right.robot.ellipsoid_frame_ids[2]
    assert np.allclose(caps.obstacles[2].transforms[0].getTranslation(),
                       0.5 * (data.oMf[f1].translation + data.oMf[f2].translation))
    assert res.arms[1].q[-1] is not None and not np.allclose(res.arms[1].q[-1], right.start)


def test_capsules_in_the_field_move_each_cycle(monkeypatch):
    """Inside the loop the left arm's field sees the right arm's capsules where the right arm's FK puts them."""
    import vfplan_pin.methods.online_loop as om

    seen = []
    real = ArmCapsules.update

    def spy(self, q, qd):
        real(self, q, qd)
        if self.arm == "right":
            seen.append((q.copy(), [ob.transforms[0].getTranslation().copy() for ob in self.obstacles],
                         self.obstacles))

    monkeypatch.setattr(om.ArmCapsules, "update", spy)
    mp = build_multi_problem(parse_scenario(_data(), source=str(SCENE)))
    run_online_multi(mp, OnlineOptions(duration_s=0.1, time_scale=2.0, arms_in_field=True))
    r = mp.arms[1].robot
    data = r.model.createData()
    q, centres, obs = seen[10]
    pin.framesForwardKinematics(r.model, data, q)
    for k, c in enumerate(centres):
        f1, f2 = r.ellipsoid_frame_ids[k]
        assert np.allclose(c, 0.5 * (data.oMf[f1].translation + data.oMf[f2].translation))
    assert obs is seen[0][2]  # the same Coal objects all along


def test_space_time_finds_arm_arm_collision_with_pair():
    d = copy.deepcopy(_data())
    mp = build_multi_problem(parse_scenario(d, source=str(SCENE)))
    checker = ArmArmChecker(mp.names, [a.robot for a in mp.arms])
    qa = np.array(mp.arms[0].start, float)
    qb = np.array(mp.arms[1].start, float)
    # both arms driven into each other: the shoulder pans turn each arm towards the other's base
    n = 200
    qas, qbs = np.tile(qa, (n, 1)), np.tile(qb, (n, 1))
    qas[:, 0] = np.linspace(qa[0], qa[0] + 1.5, n)
    qbs[:, 0] = np.linspace(qb[0], qb[0] - 1.5, n)
    times = np.linspace(0.0, 2.0, n)
    st = arm_arm_check(checker, times, [qas, qbs])
    assert st.collision_time_s is not None and st.collision_time_s > 0.0
    a, b = st.collision_pair or ("", "")
    assert a.startswith("left:") and b.startswith("right:")
    i = int(round(st.collision_time_s / (times[1] - times[0])))
    exact = checker.pair_distances([qas[i], qbs[i]])
    touching = {(x, y) for x, y, dist in exact if dist <= 0.0}
    assert (a, b) in touching
    assert min(dist for *_, dist in checker.pair_distances([qas[i - 1], qbs[i - 1]])) > 0.0  # the first touch


def test_shipped_two_arm_scene_reaches():
    """vfplan run's defaults (the online profile: the arms kept apart by the layer's arm dampers, not by each
    other's fields): both arms reach their goals and hold them, and nothing touches (README, "Moving obstacles").
    With the other arm's capsules in the field the right arm is held off its goal by the left arm, which holds
    its own in the way."""
    mp = build_multi_problem(parse_scenario(_data(), source=str(SCENE)))
    res = run_online_multi(mp, OnlineOptions(duration_s=10.0, check_rate_hz=250.0))
    assert res.status == Status.REACHED and res.success, res.message
    assert all(a.time_to_goal_s is not None and a.at_goal_at_end for a in res.arms)
    m = res.metrics()
    assert all(v["reached_once"] for v in m["arms"].values())
    assert set(m["arms"]) == {"left", "right"}
    held_off = run_online_multi(mp, OnlineOptions(duration_s=10.0, check_rate_hz=250.0, arms_in_field=True))
    assert not held_off.success and held_off.arms[1].time_to_goal_s is None  # the right arm, behind the left
    assert m["arm_arm"]["min_clearance_m"] > 0.0


def test_every_online_option_applies_to_every_arm():
    """One driver for N arms: the safety layer (with a damper for the other arm), its QP solver, the guard
    without it, and the look-ahead are per arm; the stall replanning is refused for several arms."""
    from vfplan_pin.errors import ConfigError

    mp = build_multi_problem(parse_scenario(_data(), source=str(SCENE)))
    on = run_online_multi(mp, OnlineOptions(duration_s=0.5, safety=True, qp_solver="daqp", extrapolate_s=0.5,
                                            check_rate_hz=250.0)).metrics()
    n = on["cycles"]
    for name in ("left", "right"):
        arm = on["arms"][name]
        assert arm["safety"]["cycles"] == n and arm["qp_solver"] == "daqp"
        assert "guard_halts" not in arm  # the layer replaces the guard
    assert on["options"]["extrapolate_s"] == 0.5
    off = run_online_multi(mp, OnlineOptions(duration_s=0.5, safety=False, check_rate_hz=250.0)).metrics()
    for name in ("left", "right"):
        assert "safety" not in off["arms"][name] and "guard_halts" in off["arms"][name]
    with pytest.raises(ConfigError, match="replan_stall_s"):
        run_online_multi(mp, OnlineOptions(duration_s=0.5, replan_stall_s=1.0))


def test_arms_in_field_decides_whether_the_other_arm_is_in_the_field():
    """The online profile keeps the arms apart by the layer's arm dampers alone; the paper profile (no layer)
    puts each arm's capsules in the other's field, and refuses to leave them out without the layer."""
    from vfplan_pin.errors import ConfigError
    from vfplan_pin.methods import online_loop

    mp = build_multi_problem(parse_scenario(_data(), source=str(SCENE)))
    sizes = {}
    real = online_loop.ArmLoop.build_field

    def spy(self, field_obs, others, n_shared):
        real(self, field_obs, others, n_shared)
        sizes[(self.opt.arms_in_field, self.name)] = (len(self.twists), n_shared)

    import unittest.mock as um

    with um.patch.object(online_loop.ArmLoop, "build_field", spy):
        run_online_multi(mp, OnlineOptions(duration_s=0.1, check_rate_hz=250.0))
        run_online_multi(mp, OnlineOptions(duration_s=0.1, check_rate_hz=250.0, profile="paper"))
    assert OnlineOptions().arms_in_field is False and OnlineOptions(profile="paper").arms_in_field is True
    for name in ("left", "right"):
        n_field, n_shared = sizes[(False, name)]
        assert n_field == n_shared  # the scene only
        n_field, n_shared = sizes[(True, name)]
        assert n_field > n_shared  # the scene and the other arm's capsules
    with pytest.raises(ConfigError, match="arms_in_field"):
        OnlineOptions(safety=False, arms_in_field=False)
    assert OnlineOptions(safety=False).arms_in_field is True  # the online profile without the layer
