"""The compiled convex distance (model/gjk.py) against Coal's, on the robots' links and the scene's shapes."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

from vfplan_pin.io.robot_file import load_robot
from vfplan_pin.model import gjk


def _rotation(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    return pin.Quaternion(q[0], q[1], q[2], q[3]).toRotationMatrix()


def _measure(table, pairs, R, t, warm=None, hint=None, table_override=None):
    T = table if table_override is None else table_override
    n = len(pairs)
    sa = np.array([a for a, _ in pairs], dtype=np.int64)
    sb = np.array([b for _, b in pairs], dtype=np.int64)
    warm = np.zeros((n, 3)) if warm is None else warm
    hint = np.full((n, 2), -1, dtype=np.int64) if hint is None else hint
    d, pa, pb = np.zeros(n), np.zeros((n, 3)), np.zeros((n, 3))
    status = np.zeros(n, dtype=np.int64)
    left = gjk.pair_distances(np.arange(n, dtype=np.int64), n, sa, sb, T.kind, T.vrange, T.size, T.radius,
                              T.vertices, T.adjacency, T.neighbours, T.centre, np.ascontiguousarray(R),
                              np.ascontiguousarray(t), warm, hint, d, pa, pb, status)
    assert left == int(np.sum(status != gjk.OK))
    return d, pa, pb, status


def _coal_distance(a, Ra, ta, b, Rb, tb):
    req = coal.DistanceRequest()
    req.gjk_tolerance = 1e-12
    res = coal.DistanceResult()
    return coal.distance(a, coal.Transform3s(Ra, ta), b, coal.Transform3s(Rb, tb), req, res)


@pytest.mark.parametrize("robot_name", ["ur5", "panda"])
def test_distances_and_witness_points_are_coals(robot_name):
    """Every pair of a link and a box, sphere, capsule or another link, at random placements: Coal's distance to
    1e-8 m, the witness points on their shapes and as far apart as the distance; overlapping pairs are Coal's.
    Each placement is measured cold, then again from the first answer (a box pair's face test first)."""
    rng = np.random.default_rng(7)
    links = [g.geometry for g in load_robot(robot_name).collision_model.geometryObjects]
    scene = [coal.Box(0.1, 0.2, 0.05), coal.Sphere(0.07), coal.Capsule(0.05, 0.3), coal.Box(1.2, 1.2, 0.05)]
    shapes = links + scene
    table = gjk.ShapeTable(shapes)
    assert np.all(table.kind != gjk.K_NONE)
    pairs = [(i, j) for i in range(len(links)) for j in range(i + 1, len(shapes))]
    dot = coal.Sphere(1e-12)
    measured = overlapping = 0
    for k in range(24):
        if k % 2 == 0:
            R = np.array([_rotation(rng) for _ in shapes])
            t = rng.uniform(-0.4, 0.4, (len(shapes), 3))
            warm, hint = np.zeros((len(pairs), 3)), np.full((len(pairs), 2), -1, dtype=np.int64)
        d, pa, pb, status = _measure(table, pairs, R, t, warm, hint)
        for c, (i, j) in enumerate(pairs):
            exact = _coal_distance(shapes[i], R[i], t[i], shapes[j], R[j], t[j])
            if status[c] != gjk.OK:
                assert exact <= 1e-4  # only touching or overlapping pairs are left to Coal here
                overlapping += 1
                continue
            measured += 1
            assert abs(d[c] - exact) <= 1e-8, (i, j)
            assert abs(np.linalg.norm(pa[c] - pb[c]) - d[c]) <= 1e-9
            assert abs(_coal_distance(shapes[i], R[i], t[i], dot, np.eye(3), pa[c])) <= 1e-7
            assert abs(_coal_distance(shapes[j], R[j], t[j], dot, np.eye(3), pb[c])) <= 1e-7
    assert measured > 600 and overlapping > 0


def test_warm_start_and_climbing_change_no_distance():
    """The pair's last direction and support vertices (warm start) and the climb of the vertex graph give the
    distances of a cold start over every vertex."""
    rng = np.random.default_rng(3)
    links = [g.geometry for g in load_robot("ur5").collision_model.geometryObjects]
    shapes = links + [coal.Box(0.3, 0.1, 0.2)]
    table = gjk.ShapeTable(shapes)
    flat = gjk.ShapeTable(shapes)
    flat.adjacency = np.zeros_like(flat.adjacency)  # no graph: every vertex tried
    pairs = [(i, len(links)) for i in range(len(links))] + [(0, 3), (1, 4), (2, 6)]
    n = len(pairs)
    warm, hint = np.zeros((n, 3)), np.full((n, 2), -1, dtype=np.int64)
    R = np.array([_rotation(rng) for _ in shapes])
    t = rng.uniform(-0.5, 0.5, (len(shapes), 3))
    for _ in range(30):  # small steps, as between two control cycles
        t += rng.normal(scale=0.01, size=t.shape)
        d_warm, _, _, s_warm = _measure(table, pairs, R, t, warm, hint)
        d_cold, _, _, s_cold = _measure(flat, pairs, R, t)
        ok = (s_warm == gjk.OK) & (s_cold == gjk.OK)
        assert np.array_equal(s_warm, s_cold)
        np.testing.assert_allclose(d_warm[ok], d_cold[ok], atol=1e-9)
    assert np.any(hint >= 0)


def test_other_shapes_and_overlaps_are_left_to_coal():
    """A cylinder and a rounded box are not measured here; neither are two overlapping boxes."""
    rounded = coal.Box(0.1, 0.1, 0.1)
    rounded.setSweptSphereRadius(0.01)
    shapes = [coal.Box(0.1, 0.1, 0.1), coal.Cylinder(0.05, 0.2), rounded, coal.Box(0.1, 0.1, 0.1)]
    table = gjk.ShapeTable(shapes)
    assert list(table.kind) == [gjk.K_BOX, gjk.K_NONE, gjk.K_NONE, gjk.K_BOX]
    R = np.tile(np.eye(3), (4, 1, 1))
    t = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.05, 0.0, 0.0]])
    _, _, _, status = _measure(table, [(0, 1), (0, 2), (0, 3)], R, t)
    assert list(status) == [gjk.COAL] * 3
    t[3] = (0.3, 0.0, 0.0)  # apart: 0.2 m between the faces
    d, pa, pb, status = _measure(table, [(0, 3)], R, t)
    assert status[0] == gjk.OK and d[0] == pytest.approx(0.2, abs=1e-12)
    assert pa[0][0] == pytest.approx(0.05) and pb[0][0] == pytest.approx(0.25)
