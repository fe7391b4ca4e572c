"""Exact geometry with Coal: covers, exact distances, the ellipsoid check, vf-exact, compare."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from vfplan_pin import CollisionChecker, ObstacleSpec, Pose, Status, build_obstacle, load_robot, load_scenario, plan
from vfplan_pin.cli.main import main
from vfplan_pin.engine.checks import ellipsoid_check
from vfplan_pin.engine.result import PlanResult
from vfplan_pin.model.covers import (
    cover_report,
    coverage,
    ellipsoid_volume,
    fit_cover,
    fit_covers,
    link_surface_points,
    volume_ratio,
)

REPO = Path(__file__).resolve().parent.parent
SCENARIOS = REPO / "scenarios"


@pytest.mark.parametrize("name", ["denso_vs6556", "ur5", "panda"])
def test_shipped_covers_cover_their_links(name):
    robot = load_robot(name)
    reports = cover_report(robot, n=4000, seed=11)  # a different sample from the one the fits used
    assert reports
    for c in reports:
        assert c.coverage >= 0.99, (c.name, c.coverage)
        assert 1.0 < c.volume_ratio < 10.0


def test_robot_files_without_ellipsoids_get_fitted_covers():
    for name, n_moving in (("ur5", 6), ("panda", 7)):
        robot = load_robot(name)
        assert robot.extra.get("fitted_covers") is True
        # one per moving link with geometry, except the first joint's turntable
        assert len(robot.ellipsoids) == n_moving - 1
        assert 1 not in robot.ellipsoid_joint
    assert not load_robot("denso_vs6556").extra.get("fitted_covers")


def _cylinder_points(r: float, h: float, n: int, rng: np.random.Generator) -> np.ndarray:
    th = rng.uniform(0, 2 * math.pi, n)
    z = rng.uniform(-h, h, n)
    side = np.column_stack([r * np.cos(th), r * np.sin(th), z])
    rim = np.column_stack([r * np.cos(th[:200]), r * np.sin(th[:200]), np.where(np.arange(200) % 2, h, -h)])
    return np.vstack([side, rim])


def test_fit_of_a_slender_cylinder_is_the_analytic_optimum():
    """Least-volume ellipsoid around a cylinder (r << h): a = sqrt(3) h, b = r sqrt(3/2)."""
    rng = np.random.default_rng(0)
    r, h = 0.02, 0.3
    R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    pts = _cylinder_points(r, h, 4000, rng) @ R.T + np.array([0.1, -0.2, 0.3])
    p1, p2, kp = fit_cover(pts, kp_min=1.0 + 1e-6, n_axes=400)
    c = 0.5 * np.linalg.norm(p2 - p1)
    a = kp * c
    b = math.sqrt(a * a - c * c)
    assert a == pytest.approx(math.sqrt(3) * h, rel=0.03)
    assert b == pytest.approx(r * math.sqrt(1.5), rel=0.03)
    axis = (p2 - p1) / (2 * c)
    assert abs(abs(axis @ R[:, 2]) - 1.0) < 1e-3
    assert coverage(p1, p2, kp, pts) == 1.0


@pytest.mark.parametrize("kp", [None, 1.05, 1.3])
@pytest.mark.parametrize("name,joint", [("denso_vs6556", 2), ("ur5", 3), ("panda", 5)])
def test_fitted_covers_contain_their_sample_points(name, joint, kp):
    robot = load_robot(name)
    pts = link_surface_points(robot, joint, 3000, seed=5)
    p1, p2, k = fit_cover(pts, kp=kp)
    assert coverage(p1, p2, k, pts) == 1.0
    if kp is not None:
        assert k == kp
    else:
        assert 1.15 <= k <= 2.0 + 1e-6
    # least volume: shrinking the cover by 1 % loses points
    mid = 0.5 * (p1 + p2)
    assert coverage(mid + 0.99 * (p1 - mid), mid + 0.99 * (p2 - mid), k, pts) < 1.0


def test_volume_and_coverage_by_hand():
    p1, p2 = np.array([0.0, 0, -0.3]), np.array([0.0, 0, 0.3])
    kp = 1.25  # a = 0.375, c = 0.3, b = 0.225
    assert ellipsoid_volume(p1, p2, kp) == pytest.approx(4 / 3 * math.pi * 0.375 * 0.225**2)
    inside = np.array([[0, 0, 0], [0.2249, 0, 0], [0, 0, 0.3749]])
    outside = np.array([[0.2251, 0, 0], [0, 0, 0.3751]])
    assert coverage(p1, p2, kp, inside) == 1.0
    assert coverage(p1, p2, kp, outside) == 0.0
    cube = np.array([[x, y, z] for x in (-0.1, 0.1) for y in (-0.1, 0.1) for z in (-0.1, 0.1)])
    assert volume_ratio(p1, p2, kp, cube) == pytest.approx(ellipsoid_volume(p1, p2, kp) / 0.008)


SPHERE_ROBOT = """<?xml version="1.0"?>
<robot name="ball">
  <link name="base"/>
  <link name="arm">
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0.5 0 0.3"/><geometry><sphere radius="0.1"/></geometry></collision>
  </link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
</robot>
"""


@pytest.fixture()
def ball_robot(tmp_path):
    (tmp_path / "ball.urdf").write_text(SPHERE_ROBOT)
    (tmp_path / "robot.yaml").write_text(
        "name: ball\nurdf: ball.urdf\nend_effector_frame: arm\nvmax: 0.2\n"
        "ellipsoids:\n  - {frame: arm, p1: [0.45, 0, 0.3], p2: [0.55, 0, 0.3], kp: 1.5}\n")
    return load_robot(str(tmp_path / "robot.yaml"))


def test_exact_distance_sphere_against_box_by_hand(ball_robot):
    """Sphere r = 0.1 at (0.5, 0, 0.3); box 0.2^3 centred at (1.0, 0.05, 0.3): gap 1.0 - 0.1 - 0.5 - 0.1 = 0.3."""
    box = build_obstacle(ObstacleSpec(name="box", type="box", size=(0.2, 0.2, 0.2),
                                      pose=Pose(position=(1.0, 0.05, 0.3))))
    chk = CollisionChecker(ball_robot, [box])
    c = chk.clearance(np.zeros(1))
    assert c.distance == pytest.approx(0.3, abs=1e-6)
    assert (c.link, c.obstacle) == ("arm", "box")
    # rotate the joint by 90 deg: the sphere goes to (0, 0.5, 0.3); box corner region -> diagonal distance
    q = np.array([math.pi / 2])
    dx, dy = 1.0 - 0.1 - 0.0, 0.5 - (0.05 + 0.1)  # to the box's nearest face x = 0.9, y in [-0.05, 0.15]
    expected = math.hypot(dx, dy) - 0.1
    assert chk.clearance(q).distance == pytest.approx(expected, abs=1e-6)
    # penetration is a negative signed distance
    inner = build_obstacle(ObstacleSpec(name="in", type="box", size=(0.2, 0.2, 0.2),
                                        pose=Pose(position=(0.65, 0, 0.3))))
    assert CollisionChecker(ball_robot, [inner]).clearance(np.zeros(1)).distance == pytest.approx(-0.05, abs=1e-6)


def test_vf_exact_solves_task1_collision_free():
    """vf-exact on Task 1 from the swung-round start, J1 = 120 deg (Task 1's start before the home pose).

    From the home pose, Task 1's start now, vf-exact runs the wrist into the plate at iteration 12
    (measured; see scenarios/paper_task1.yaml).
    """
    sc = load_scenario(SCENARIOS / "paper_task1.yaml")
    sc = sc.__class__(**{**sc.__dict__, "start": tuple(np.radians([120, 0, 90, 0, 90, 0]))})
    res = plan(sc.__class__(**{**sc.__dict__, "planner": sc.planner.replace(method="vf-exact")}))
    assert res.method == "vf-exact"
    assert res.status is Status.REACHED and res.success and res.min_clearance_m > 0
    # its force carriers are the links, and it pushed on some of them
    assert set(res.carrier_joints) <= set(res.body_joints)
    assert np.any(res.ellipsoid_force_n > 0)


def _synthetic(clr: np.ndarray, field: np.ndarray) -> PlanResult:
    n = field.shape[0]
    return PlanResult(status=Status.REACHED, path=np.zeros((n + 1, 1)), ee_path=np.zeros((n + 1, 3)),
                      iterations=n, targets_reached=1, n_targets=1, compute_time_s=0.0,
                      step_times_s=np.zeros(n), final_error_m=0.0, clearance_m=clr.min(axis=1),
                      ellipsoid_force_n=field, body_clearance_m=clr, body_joints=(1, 2),
                      body_names=("a", "b"), carrier_joints=(2,), carrier_names=("cover_b",))


def test_ellipsoid_check_counts_by_hand():
    # 4 steps (+ final state); link a has no cover, link b has one
    clr = np.array([[0.2, 0.2], [0.004, 0.2], [-0.002, 0.003], [0.2, 0.15], [0.2, 0.2]])
    field = np.array([[0.0], [0.0], [5.0], [3.0]])
    chk = ellipsoid_check(_synthetic(clr, field))
    assert chk["steps"] == 4
    assert chk["false_safe_steps"] == 2  # steps 1 and 2: link a near with no field
    assert chk["max_false_safe_depth_m"] == pytest.approx(0.002)
    assert chk["conservative_steps"] == 1  # step 3: b pushed at 0.15 m
    assert chk["false_safe_links"] == {"a": 2}


def test_metrics_have_the_ellipsoid_check(tmp_path):
    assert main(["plan", str(SCENARIOS / "paper_task1.yaml"), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    m = json.loads((tmp_path / "o" / "metrics.json").read_text())
    chk = m["ellipsoid_check"]
    assert set(chk) >= {"steps", "false_safe_steps", "max_false_safe_depth_m", "conservative_steps"}
    assert chk["steps"] == m["iterations"]
    assert 0 <= chk["false_safe_steps"] <= chk["steps"]


def test_compare_end_to_end(tmp_path, capsys):
    out = tmp_path / "cmp"
    # Task 2: both methods reach it (on Task 1, from the home pose, vf-exact runs into the plate)
    rc = main(["compare", str(SCENARIOS / "paper_task2.yaml"), "--methods", "vf,vf-exact", "--out", str(out)])
    assert rc == 0
    text = capsys.readouterr().out
    for word in ("vf-exact", "false-safe", "us/iter", "travel"):
        assert word in text
    table = json.loads((out / "compare.json").read_text())
    assert list(table) == ["vf", "vf-exact"]
    for method, m in table.items():
        assert m["method"] == method and m["scenario"] == "paper_task2"
        assert m["success"] is True and "ellipsoid_check" in m


def test_compare_rejects_unknown_method(tmp_path, capfd):
    rc = main(["compare", str(SCENARIOS / "paper_task1.yaml"), "--methods", "vf,teleport",
               "--out", str(tmp_path / "x")])
    assert rc == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--methods" in err[0] and "vf-exact" in err[0]
    assert not (tmp_path / "x").exists()


def test_covers_cli_json(capsys):
    assert main(["covers", "denso_vs6556", "--json", "--samples", "1500"]) == 0
    data = json.loads(capsys.readouterr().out)
    rows = data["declared"]
    assert [r["kp"] for r in rows] == [1.05, 1.15, 1.15]
    assert all(r["coverage"] >= 0.99 for r in rows)
    assert main(["covers", "ur5", "--fit", "--samples", "1500"]) == 0
    assert "least volume" in capsys.readouterr().out


def test_fit_covers_are_in_link_frames():
    robot = load_robot("panda")
    fits = fit_covers(robot, n=1500)
    for e, rep in zip(fits, cover_report(robot, fits, n=1500)):
        assert rep.coverage == 1.0, e.name
