"""Self-collision: the pairs (SRDF, adjacency, sampling), the checks that include them, the refusals."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
import yaml

from vfplan_pin import CollisionChecker, ScenarioError, build_problem, load_robot, parse_scenario
from vfplan_pin.cli.main import main
from vfplan_pin.model.self_collision import adjacent_bodies, sampled_disabled_pairs, srdf_text

REPO = Path(__file__).resolve().parent.parent
DATA = Path(os.environ.get("VFPLAN_MBM_DATA", REPO.parent / "shared" / "data" / "motionbenchmaker"))
needs_mbm = pytest.mark.skipif(not DATA.is_dir(), reason=f"MotionBenchMaker data not found at {DATA}")

#: A Panda folded into itself: the hand against the first link (found by seeded sampling).
FOLDED_PANDA_DEG = [165.0, -90.0, -109.0, -173.0, 10.0, 57.0, -150.0]


def _names(robot):
    gl = robot.geometry_link
    return {tuple(sorted((gl[a], gl[b]))) for a, b in robot.self_pairs}


@pytest.mark.parametrize("name", ["denso_vs6556", "ur5", "panda"])
def test_every_shipped_robot_checks_self_collision(name):
    robot = load_robot(name)
    pairs = _names(robot)
    assert robot.srdf and Path(robot.srdf).is_file() and len(pairs) >= 5
    model = robot.model
    bodies = {j: robot.geometry_link[i] for i, j in
              ((i, int(g.parentJoint)) for i, g in enumerate(robot.collision_model.geometryObjects))}
    for a, b in adjacent_bodies(model):  # adjacent links are never a pair
        if a in bodies and b in bodies:
            assert tuple(sorted((bodies[a], bodies[b]))) not in pairs
    for a, b in robot.self_pairs:  # geometries of one body are never a pair
        g = robot.collision_model.geometryObjects
        assert int(g[a].parentJoint) != int(g[b].parentJoint)


def test_srdf_disabled_pairs_are_left_out():
    robot = load_robot("panda")
    pairs = _names(robot)
    disabled = {tuple(sorted((a, b))) for a, b in
                [("panda_link5", "panda_link7"), ("panda_link6", "panda_hand"), ("panda_link3", "panda_link7")]}
    text = Path(robot.srdf).read_text()
    for a, b in disabled:
        assert (f'link1="{a}" link2="{b}"' in text or f'link1="{b}" link2="{a}"' in text) and (a, b) not in pairs
    assert ("panda_hand", "panda_link0") in pairs  # sorted names


def test_the_shipped_denso_srdf_is_the_sampled_one():
    """robots/denso_vs6556/denso_vs6556.srdf is what sampling gives (20,000 seeded configurations)."""
    robot = load_robot("denso_vs6556")
    disabled = sampled_disabled_pairs(robot.model, robot.collision_model, n=20_000, seed=0)
    shipped = Path(robot.srdf).read_text()
    body = srdf_text("denso_vs6556", disabled).splitlines()[1:]  # without the XML declaration
    assert [ln for ln in shipped.splitlines() if ln.startswith(("<robot", "  <disable", "</robot"))] == body
    assert {why for *_, why in disabled} <= {"Adjacent", "Default", "Never"}


def _folded_scenario() -> dict:
    return {"name": "folded", "robot": "panda", "start_deg": FOLDED_PANDA_DEG, "obstacles": [],
            "targets": [{"position": [0.4, 0.0, 0.5]}]}


def test_a_start_folded_into_itself_is_refused():
    with pytest.raises(ScenarioError, match=r"start_deg: a start configuration free of collision "
                                            r"\(self-collision included\).*panda_link1 touches panda_hand"):
        build_problem(parse_scenario(_folded_scenario()))


@pytest.mark.parametrize("command", ["validate", "plan"])
def test_the_cli_refuses_a_folded_start_with_exit_2(tmp_path, capsys, command):
    f = tmp_path / "folded.yaml"
    f.write_text(yaml.safe_dump(_folded_scenario()))
    args = [command, str(f)] + (["--out", str(tmp_path / "out")] if command == "plan" else [])
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "panda_link1 touches panda_hand (self-collision)" in err[0]
    assert not (tmp_path / "out").exists()


def test_a_goal_configuration_in_self_collision_is_refused():
    data = _folded_scenario()
    data["start_deg"] = [0, -45, 0, -135, 0, 90, 45]
    data["targets"] = [{"configuration_deg": FOLDED_PANDA_DEG}]
    with pytest.raises(ScenarioError, match=r"targets\[0\]\.configuration: a goal configuration free of collision"):
        build_problem(parse_scenario(data))


@needs_mbm
def test_hulls_that_touch_are_decided_by_the_meshes():
    """A UR5 goal of MotionBenchMaker: the forearm's hull reaches the wrist's, the meshes do not touch."""
    from vfplan_pin.bench.mbm import load_mbm_problem

    problem, goal, validity, chk = load_mbm_problem("ur5", "bookshelf_small", 9, str(DATA))
    assert validity["valid"]
    assert not chk.in_collision(goal) and chk.clearance(goal).distance > 0.0
    hulls_only = CollisionChecker(problem.robot, problem.obstacles)
    hulls_only._self_mesh = {}
    assert hulls_only.in_collision(goal) and hulls_only.clearance(goal).distance < 0.0


def test_metrics_name_the_self_pairs(tmp_path):
    out = tmp_path / "o"
    assert main(["plan", str(REPO / "scenarios" / "panda_box.yaml"), "--out", str(out), "--quiet"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert ["panda_link0", "panda_hand"] in m["self_collision_pairs"]
    assert m["min_self_clearance_m"] > 0.0 and m["min_clearance_m"] <= m["min_self_clearance_m"] + 1e-12


def test_self_collision_is_part_of_every_check():
    """The boolean check, the swept motion check and the clearance all see a self-collision."""
    robot = load_robot("panda")
    chk = CollisionChecker(robot, [])
    folded = np.radians(FOLDED_PANDA_DEG)
    free = np.radians([0, -45, 0, -135, 0, 90, 45])
    assert chk.in_collision(folded) and not chk.in_collision(free)
    assert chk.segment_in_collision(free, folded)
    c = chk.clearance(folded)
    assert c.self_collision and c.distance <= 0.0
    assert not CollisionChecker(robot, [], self_collision=False).in_collision(folded)


def _ur5_alone_states(n: int = 400):
    """Seeded UR5 states, the robot alone: (checker, q, hull distances, distances with self pairs on meshes)."""
    robot = load_robot("ur5")
    chk = CollisionChecker(robot, [])
    rng = np.random.default_rng(3)
    for _ in range(n):
        q = rng.uniform(robot.lower, robot.upper)
        hulls = [d for _, _, d in chk.pair_distances(q)]
        meshes = list(hulls)
        for k in chk._self_mesh:
            meshes[k] = chk._mesh_distance(k)
        yield chk, q, hulls, meshes


def test_a_margin_check_is_proven_on_the_meshes():
    """``in_collision(q, margin)`` is False exactly when every self pair's meshes are >= margin apart.

    The UR5 alone: its hulls come within the margin in states where its meshes do not, and there a
    hull-only rule would call the margin broken.
    """
    margin = 0.03
    checked = hull_only_wrong = disagreements = 0
    for chk, q, hulls, meshes in _ur5_alone_states():
        if min(meshes) <= 0.0:
            continue  # in collision: no margin to prove
        checked += 1
        hull_only_wrong += min(meshes) >= margin and 0.0 < min(hulls) < margin
        disagreements += chk.in_collision(q, margin=margin) != (min(meshes) < margin)
    assert checked >= 100 and hull_only_wrong >= 1  # the sample holds states that tell the rules apart
    assert disagreements == 0


def test_reported_clearance_is_the_meshes_minimum():
    """``clearance`` and ``path_distances`` give the least distance with every self pair on its meshes."""
    states = list(_ur5_alone_states(150))
    chk = states[0][0]
    hull_differs = 0
    for _, q, hulls, meshes in states:
        assert chk.clearance(q).distance == pytest.approx(min(meshes), abs=1e-9)
        hull_differs += abs(min(hulls) - min(meshes)) > 1e-4
    assert hull_differs >= 10  # where the hulls alone would report a different minimum
    pd = chk.path_distances(np.array([q for _, q, _, _ in states]))
    np.testing.assert_allclose(pd.self_distance, [min(m) for _, _, _, m in states], atol=1e-9)
