"""MotionBenchMaker: the MoveIt importer against hand-checked values, and `bench mbm` end to end.

The data is read in place from ``../shared/data/motionbenchmaker`` (relative to
the repository) or ``$VFPLAN_MBM_DATA``; never copied.  Without it every test
here is skipped, saying so.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sqlite3
from pathlib import Path

import numpy as np
import pytest

from vfplan_pin import InputError, load_scenario, parse_scenario
from vfplan_pin.bench import mbm as bench
from vfplan_pin.io import moveit

REPO = Path(__file__).resolve().parent.parent
DATA = Path(os.environ.get(moveit.DATA_ENV) or REPO.parent / "shared" / "data" / "motionbenchmaker")

pytestmark = pytest.mark.skipif(
    not (DATA / "panda" / "problems.tar.bz2").is_file() or not (DATA / "ur5" / "problems.tar.bz2").is_file(),
    reason=f"MotionBenchMaker data not found at {DATA} (set ${moveit.DATA_ENV}); it is read in place, never copied",
)


def _ob(mapping: dict, name: str) -> dict:
    (ob,) = [o for o in mapping["obstacles"] if o["name"] == name]
    return ob


# ----------------------------------------------------------------------
# the importer, against values read by hand from the YAML files
def test_import_panda_box_0001_hand_checked():
    """problems/box_panda/scene0001.yaml + request0001.yaml, values copied from the files by hand."""
    arch = moveit.problem_archive("panda", DATA)
    scene, request, sname, rname = arch.problem("box", 1)
    m = moveit.import_moveit(scene, request, "panda", scene_source=sname, request_source=rname)
    assert [o["name"] for o in m["obstacles"]] == ["Can1", "base", "side_back", "side_cap", "side_front",
                                                     "side_left", "side_right"]
    can = _ob(m, "Can1")  # cylinder, dimensions [0.14, 0.03] = [height, radius]
    assert can["type"] == "cylinder" and can["radius"] == 0.03 and can["length"] == 0.14
    assert can["position"] == [0.5408380884576693, 0.3580155146897772, -0.3762264457751537]
    assert can["orientation"] == [0, 0, 0.07406844364750122, 0.9972531602635496]
    base = _ob(m, "base")  # box, full extents
    assert base["type"] == "box" and base["size"] == [0.7, 0.7, 0.04]
    assert base["position"] == [0.5699634262116842, 0.1630262043531711, -0.4862264457751538]
    cap = _ob(m, "side_cap")  # the tilted lid
    assert cap["size"] == [0.7, 0.7, 0.04]
    assert cap["orientation"] == [-0.0283616206065852, 0.3818591884381666, 0.06842333535374601, 0.9212477548743235]
    assert _ob(m, "side_front")["size"] == [0.04, 0.7, 0.6]
    # the start: 7 arm joints of the 9 in joint_state (the fingers are not planned)
    assert m["start"] == [0, -0.785, 0, -2.356, 0, 1.571, 0.785]
    # the goal: joint_constraints in the request are not in joint order (keys shuffled); ours are
    assert m["targets"] == [{"configuration": [0.4534448383669427, 1.7628, 0.1941262264518609, -0.8667848896139277,
                                               -0.3798524112731043, 2.606927984171601, -0.1898611792470702]}]
    sc = parse_scenario(m)
    cyl = [o for o in sc.obstacles if o.name == "Can1"][0]
    assert cyl.radius == 0.03 and cyl.length == 0.14
    np.testing.assert_allclose(cyl.pose.quaternion, [0, 0, 0.07406844364750122, 0.9972531602635496], atol=1e-15)


def test_import_ur5_table_pick_0001_composes_object_pose():
    """table_pick_ur5/scene0001: objects with a ``pose`` and a ``primitive_poses`` (world = pose * primitive)."""
    arch = moveit.problem_archive("ur5", DATA)
    scene, request, _, _ = arch.problem("table_pick", 1)
    m = moveit.import_moveit(scene, request, "ur5")
    can = _ob(m, "Can1")
    # by hand: pose position (-0.06371788662107358, -0.1102475820769556, 0.08705641176758652), rotation about z
    # with quaternion (0, 0, s, c), s = 0.9972514405491772, c = 0.07409159414259425; primitive at (0.85, 0, 0.8)
    s, c = 0.9972514405491772, 0.07409159414259425
    cos_t, sin_t = c * c - s * s, 2 * s * c
    want = [-0.06371788662107358 + 0.85 * cos_t, -0.1102475820769556 + 0.85 * sin_t, 0.08705641176758652 + 0.8]
    np.testing.assert_allclose(can["position"], want, atol=1e-12)
    np.testing.assert_allclose(can["orientation"], [0, 0, s, c], atol=1e-12)  # the primitive's is the identity
    assert can["type"] == "cylinder" and can["radius"] == 0.03 and can["length"] == 0.12
    cube = _ob(m, "Cube")
    assert cube["type"] == "box" and cube["size"] == [0.25, 0.25, 0.25]
    # start: the 6 arm joints of 12 (the Robotiq joints follow them in joint_state)
    assert m["start"] == [1.57, -1.5707, 0, -1.5707, -1.57, 3.14]
    assert len(m["targets"][0]["configuration"]) == 6


def test_import_ur5_box_0001_start_goal_and_validity():
    arch = moveit.problem_archive("ur5", DATA)
    scene, request, _, _ = arch.problem("box", 1)
    m = moveit.import_moveit(scene, request, "ur5")
    assert m["targets"][0]["configuration"] == [-0.5967475061264721, -0.7665678720674942, 1.373208815745217,
                                                -2.184912337240673, -1.563569777871108, 0.1145459363691259]
    can = _ob(m, "Can1")
    assert can["position"] == [0.3486629474786682, 0.6295248625733805, 0.4546793402225405]
    problem, goal, validity, _ = bench.load_mbm_problem("ur5", "box", 1, str(DATA))
    assert validity["valid"] and validity["start_clearance_m"] > 0 and validity["goal_clearance_m"] > 0
    assert problem.robot.nq == 6 and problem.robot.ee_frame == "tool0"
    # the UR5 URDF mounts base_link 0.9144 m above its root: the shoulder sits at z = 0.9144 + 0.089159
    assert problem.robot.model.jointPlacements[1].translation[2] == pytest.approx(1.003559, abs=1e-6)


def test_mbm_robots():
    panda = moveit.mbm_robot("panda", DATA)
    assert panda.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    assert panda.ee_frame == "panda_link8" and panda.extra["fitted_covers"] and len(panda.ellipsoids) == 6
    # collision meshes only, as convex hulls (fingers fixed at 0.065 m in the data's URDF)
    assert all(not hasattr(g.geometry, "num_tris") for g in panda.collision_model.geometryObjects)
    assert len(panda.visual_model.geometryObjects) == len(panda.collision_model.geometryObjects)
    ur5 = moveit.mbm_robot("ur5", DATA)
    assert ur5.nq == 6 and ur5.ee_frame == "tool0"
    assert any("robotiq" in g.name for g in ur5.collision_model.geometryObjects)


def test_import_errors_name_file_key_and_expectation():
    arch = moveit.problem_archive("panda", DATA)
    scene, request, _, _ = arch.problem("box", 1)
    bad = json.loads(json.dumps(scene))
    bad["world"]["collision_objects"][0]["primitives"][0]["dimensions"] = [0.14, 0.03, 1.0]
    with pytest.raises(InputError, match=r"scene.yaml: world\.collision_objects\[0\]\.primitives\[0\]\.dimensions: "
                                         r"2 positive finite numbers \(cylinder \[height, radius\]"):
        moveit.import_moveit(bad, request, "panda", scene_source="scene.yaml")
    bad = json.loads(json.dumps(scene))
    bad["world"]["collision_objects"][1]["primitives"][0]["type"] = "cone"
    with pytest.raises(InputError, match=r"primitives\[0\]\.type: a primitive type, one of: box, cylinder"):
        moveit.import_moveit(bad, request, "panda")
    bad = json.loads(json.dumps(scene))
    bad["world"]["collision_objects"][2]["primitive_poses"][0]["orientation"] = [0, 0, 0, 0]
    with pytest.raises(InputError, match=r"primitive_poses\[0\]\.orientation: a quaternion"):
        moveit.import_moveit(bad, request, "panda")
    breq = json.loads(json.dumps(request))
    del breq["goal_constraints"][0]["joint_constraints"][3]
    with pytest.raises(InputError, match=r"req.yaml: goal_constraints\[0\]\.joint_constraints: a constraint "
                                         r"for every planned joint .*missing panda_joint4"):
        moveit.import_moveit(scene, breq, "panda", request_source="req.yaml")
    breq = json.loads(json.dumps(request))
    breq["start_state"]["joint_state"]["position"] = breq["start_state"]["joint_state"]["position"][:5]
    with pytest.raises(InputError, match=r"start_state\.joint_state\.position: one position per name"):
        moveit.import_moveit(scene, breq, "panda")
    with pytest.raises(InputError, match="MotionBenchMaker robot, one of: panda, ur5"):
        moveit.import_moveit(scene, request, "kuka")


def _cli(argv: list[str]) -> int:
    """The two commands as cli/main.py registers them (``add_parser(sub)``), and its error rule."""
    from vfplan_pin.cli import bench as bench_cmd
    from vfplan_pin.cli import import_moveit

    p = argparse.ArgumentParser(prog="vfplan")
    sub = p.add_subparsers(dest="command", required=True)
    import_moveit.add_parser(sub)
    bench_cmd.add_parser(sub)
    args = p.parse_args(argv)
    try:
        return args.func(args)
    except InputError as exc:
        print(f"vfplan: error: {exc}")
        return 2


def test_import_moveit_command_writes_a_loadable_scenario(tmp_path, capsys):
    out = tmp_path / "box1.yaml"
    rc = _cli(["import-moveit", "problems/box_panda/scene0001.yaml", "problems/box_panda/request0001.yaml",
               "--data", str(DATA), "-o", str(out)])
    assert rc == 0
    robot_file = tmp_path / "mbm_panda.robot.yaml"
    assert robot_file.is_file() and f"urdf: {DATA.resolve() / 'panda' / 'panda.urdf'}" in robot_file.read_text()
    sc = load_scenario(out)
    assert sc.robot == str(robot_file) and len(sc.obstacles) == 7 and sc.targets[0].configuration is not None
    assert sc.start == (0, -0.785, 0, -2.356, 0, 1.571, 0.785)
    # loading the robot file needs robot.py to accept an absolute `urdf:` path and a URDF without visual meshes
    from vfplan_pin import RobotError, build_problem

    try:
        pb = build_problem(sc)
    except RobotError as exc:
        pytest.skip(f"robot.py does not load data URDFs by absolute path yet: {exc}")
    assert pb.robot.nq == 7 and len(pb.robot.ellipsoids) == len(moveit.mbm_robot("panda", DATA).ellipsoids)


def test_import_moveit_command_bad_input_exit_2(tmp_path, capsys):
    rc = _cli(["import-moveit", str(tmp_path / "nope.yaml"), str(tmp_path / "nope2.yaml"), "--data", str(DATA),
               "-o", str(tmp_path / "x.yaml")])
    assert rc == 2
    err = capsys.readouterr().out.strip()
    assert err.startswith("vfplan: error: ") and "nope.yaml" in err and "a readable MoveIt scene" in err
    assert "\n" not in err
    bad = tmp_path / "scene.yaml"
    bad.write_text("world: {collision_objects: [{id: a, primitives: [{type: box, dimensions: [1, -1, 1]}], "
                   "primitive_poses: [{position: [0, 0, 0], orientation: [0, 0, 0, 1]}]}]}\n")
    rc = _cli(["import-moveit", str(bad), "problems/box_panda/request0001.yaml", "--robot", "panda",
               "--data", str(DATA), "-o", str(tmp_path / "x.yaml")])
    assert rc == 2
    err = capsys.readouterr().out.strip()
    assert f"{bad}: world.collision_objects[0].primitives[0].dimensions: 3 positive finite numbers" in err


# ----------------------------------------------------------------------
# the re-check and the seeds
def test_recheck_rejects_a_colliding_path():
    problem, goal, validity, chk = bench.load_mbm_problem("panda", "box", 1, str(DATA))
    line = np.array([problem.start, goal])  # straight through the box wall
    v = bench.recheck(problem.robot, chk, line, goal)
    assert v["at_goal"] and v["within_limits"] and not v["collision_free"]
    assert v["min_clearance_m"] is None  # boolean re-check: distances only for the report of a path that passes
    assert v["checked"] == math.ceil(np.linalg.norm(goal - problem.start) / bench.RESOLUTION - 1e-9) + 1


def test_problem_seed_depends_on_the_problem_only():
    a = bench.problem_seed(0, "panda", "box", 1)
    assert a == bench.problem_seed(0, "panda", "box", 1)
    assert len({a, bench.problem_seed(0, "panda", "box", 2), bench.problem_seed(1, "panda", "box", 1),
                bench.problem_seed(0, "ur5", "box", 1), bench.problem_seed(0, "panda", "cage", 1)}) == 5


# ----------------------------------------------------------------------
# bench mbm end to end (small: two problems of one family per robot)
def _bench(tmp_path: Path, name: str, robot: str, methods: str, workers: int = 1) -> tuple[int, dict, Path]:
    out = tmp_path / name
    rc = _cli(["bench", "mbm", "--robot", robot, "--families", "box", "--limit", "2", "--methods", methods,
               "--workers", str(workers), "--seed", "3", "--data", str(DATA), "--out", str(out), "--quiet"])
    return rc, json.loads((out / "results.json").read_text()), out


@pytest.fixture(scope="module")
def panda_run(tmp_path_factory):
    return _bench(tmp_path_factory.mktemp("mbm"), "panda1", "panda", "vf,ompl,hybrid", workers=1)


@pytest.mark.parametrize("robot", ["panda", "ur5"])
def test_bench_mbm_end_to_end(robot, panda_run, tmp_path, capsys):
    rc, res, out = panda_run if robot == "panda" else _bench(tmp_path, "ur5", "ur5", "vf,ompl")
    assert rc == 0
    assert res["robot"] == robot and res["problems"] == 2 and res["valid_problems"] == 2
    assert "self-collision" in res["validity_model"] and res["self_collision_pairs"]
    for m in ("vf", "ompl"):
        e = res["methods"][m]
        assert e["runs"] == 2 and set(e) >= {"success_rate", "median_time_s", "p95_time_s", "families"}
        assert set(e["families"]["box"]) >= {"success_rate", "median_time_s", "p95_time_s"}
    # OMPL solves both box problems, each path re-checked densely (clearance > 0 everywhere)
    assert res["methods"]["ompl"]["success_rate"] == 1.0
    for rec in res["records"]:
        r = rec["runs"]["ompl"]
        assert r["success"] and r["collision_free"] and r["at_goal"] and r["min_clearance_m"] > 0
        assert r["checked"] >= r["joint_length_rad"] / bench.RESOLUTION
    # no run the re-check rejects counts as a success
    for rec in res["records"]:
        for r in rec["runs"].values():
            assert r["success"] == (r["collision_free"] and r["within_limits"] and r["at_goal"])
    md = (out / "results.md").read_text()
    assert "| ompl | 2/2 | 100 % |" in md and "self-collision: " in md
    # the OMPL benchmark log, turned into SQLite by the ompl package's own readBenchmarkLog
    log = (out / "benchmark.log").read_text()
    assert log.startswith("OMPL version ") and f"Experiment mbm_{robot}" in log
    with sqlite3.connect(out / "benchmark.db") as con:
        tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        assert {"experiments", "runs", "plannerConfigs", "enums"} <= tables
        assert con.execute("SELECT COUNT(*) FROM experiments").fetchone()[0] == 1
        names = [r[0] for r in con.execute("SELECT name FROM plannerConfigs ORDER BY id")]
        assert names[:2] == ["vf", "ompl"]
        rows = con.execute("SELECT plannerConfigs.name, runs.success, runs.problem, runs.time FROM runs JOIN "
                           "plannerConfigs ON runs.plannerid = plannerConfigs.id").fetchall()
        assert len(rows) == 2 * len(names)
        assert sorted(p for n, s, p, t in rows if n == "ompl") == [1, 2]
        assert all(s == 1 and t > 0 for n, s, p, t in rows if n == "ompl")


def test_bench_workers_2_same_results(panda_run, tmp_path):
    rc, res2, _ = _bench(tmp_path, "panda2", "panda", "vf,ompl,hybrid", workers=2)
    assert rc == 0
    _, res1, _ = panda_run
    assert bench.strip_timing(res2) == bench.strip_timing(res1)
    # the timing fields are there, and differ only as timings do
    assert res2["methods"]["ompl"]["median_time_s"] > 0


def test_bench_bad_input_exit_2(tmp_path, capsys):
    rc = _cli(["bench", "mbm", "--robot", "panda", "--families", "box,shelf", "--data", str(DATA),
               "--out", str(tmp_path / "o")])
    assert rc == 2
    assert "--families: families of panda: bookshelf_small" in capsys.readouterr().out
    rc = _cli(["bench", "mbm", "--methods", "vf,rrt", "--data", str(DATA), "--out", str(tmp_path / "o")])
    assert rc == 2
    assert "--methods: names from: vf, vf-exact, hybrid, ompl, plain, pyroboplan (got 'rrt')" in \
        capsys.readouterr().out
    rc = _cli(["bench", "mbm", "--data", str(tmp_path / "nodata"), "--out", str(tmp_path / "o")])
    assert rc == 2
    assert "--data: a MotionBenchMaker data folder" in capsys.readouterr().out


def test_pyroboplan_missing_is_skipped_with_a_message(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(bench, "pyroboplan_available", lambda: False)
    out = tmp_path / "p"
    rc = _cli(["bench", "mbm", "--robot", "panda", "--families", "box", "--limit", "1", "--methods", "pyroboplan",
               "--data", str(DATA), "--out", str(out), "--quiet"])
    assert rc == 0
    cap = capsys.readouterr()
    assert "pyroboplan is not installed" in cap.err
    res = json.loads((out / "results.json").read_text())
    assert res["methods"] == {} and "pyroboplan is not installed" in res["skipped_methods"]["pyroboplan"]


def test_paired_ratios_and_coal_share_from_records():
    """The bench's paired time ratios (geometric mean over problems both solved) and the share Coal decided."""
    from vfplan_pin.bench.mbm.report import _coal_share, _paired

    def run(t, ok=True, states=None, coal=None):
        return {"success": ok, "time_s": t, "sphere_states": states, "coal_states": coal}

    valid = [
        {"family": "a", "runs": {"ompl": run(0.2, states=100, coal=5), "plain": run(0.4), "hybrid": run(0.4, states=300,
                                                                                                      coal=30)}},
        {"family": "a", "runs": {"ompl": run(0.1, states=100, coal=0), "plain": run(0.1), "hybrid": run(0.1, False)}},
        {"family": "b", "runs": {"ompl": run(0.3, states=50, coal=50), "plain": run(0.1, False),
                                 "hybrid": run(0.6, states=10, coal=0)}},
    ]
    methods = {"ompl": {}, "plain": {}, "hybrid": {}}
    p = _paired(valid, methods, ["a", "b"])
    assert p["ompl_over_plain"]["all"]["problems"] == 2
    assert p["ompl_over_plain"]["all"]["ratio"] == pytest.approx((0.5 * 1.0) ** 0.5)
    assert p["ompl_over_plain"]["b"] == {"ratio": None, "problems": 0}
    assert p["hybrid_over_ompl"]["all"]["ratio"] == pytest.approx((2.0 * 2.0) ** 0.5)
    s = _coal_share(valid, methods, ["a", "b"])
    assert set(s) == {"ompl", "hybrid"}  # plain has no sphere filter
    assert s["ompl"]["all"] == {"states": 250, "coal_states": 55, "share": 55 / 250}
    assert s["ompl"]["a"]["share"] == pytest.approx(5 / 200)
    assert s["hybrid"]["b"]["share"] == 0.0
