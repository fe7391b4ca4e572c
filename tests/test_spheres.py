"""Fitted sphere sets: outer spheres contain what Coal tests, inner spheres lie inside it, fits are cached.

Every robot we ship and both MotionBenchMaker robots: each geometry's solid
(hull or primitive) and, for mesh-backed geometries, each mesh triangle is
checked against its spheres on points that matter (every vertex, seeded
points inside and on the surface), at both levels of the tree: a point must be
in a coarse sphere and in one of that sphere's fine children.
"""

from __future__ import annotations

import os
from pathlib import Path

import coal
import numpy as np
import pytest
from scipy.spatial import ConvexHull

from vfplan_pin import load_robot
from vfplan_pin.io import moveit
from vfplan_pin.model import spheres as sp

REPO = Path(__file__).resolve().parent.parent
DATA = Path(os.environ.get(moveit.DATA_ENV) or REPO.parent / "shared" / "data" / "motionbenchmaker")
HAVE_MBM = DATA.is_dir()
ROBOTS = ["denso_vs6556", "ur5", "panda"] + (["mbm_panda", "mbm_ur5"] if HAVE_MBM else [])


def _robot(name: str):
    if name.startswith("mbm_"):
        return moveit.mbm_robot(name[4:], DATA)
    return load_robot(name)


@pytest.fixture(scope="module", params=ROBOTS)
def fitted(request):
    r = _robot(request.param)
    return r, sp.robot_spheres(r)


def _covered(tree: sp.SphereTree, x: np.ndarray) -> np.ndarray:
    """Is each point in some coarse sphere and in one of that sphere's fine children?"""
    ok = np.zeros(len(x), bool)
    for k, (c, r) in enumerate(zip(tree.coarse, tree.coarse_outer)):
        inside = np.sum((x - c) ** 2, axis=1) <= r * r
        f0, f1 = tree.children[k]
        fine = np.zeros(len(x), bool)
        for f in range(f0, f1):
            fine |= np.sum((x - tree.fine[f]) ** 2, axis=1) <= tree.fine_outer[f] ** 2
        ok |= inside & fine
    return ok


def _solid_points(geom, rng: np.random.Generator, n: int = 3000) -> np.ndarray:
    """Points that matter for a solid: its vertices (hull points, box corners, the cylinder's rims) and
    seeded points inside and on its boundary."""
    if isinstance(geom, coal.Box):
        h = np.asarray(geom.halfSide)
        corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float) * h
        inside = rng.uniform(-h, h, (n, 3))
        face = inside.copy()
        ax = rng.integers(0, 3, n)
        face[np.arange(n), ax] = np.sign(rng.uniform(-1, 1, n)) * h[ax]
        return np.vstack([corners, inside, face])
    if isinstance(geom, coal.Cylinder):
        r, hl = float(geom.radius), float(geom.halfLength)
        t = rng.uniform(0, 2 * np.pi, n)
        rim = np.column_stack([r * np.cos(t), r * np.sin(t), rng.choice([-hl, hl], n)])
        side = np.column_stack([r * np.cos(t), r * np.sin(t), rng.uniform(-hl, hl, n)])
        rho = r * np.sqrt(rng.uniform(0, 1, n))
        inside = np.column_stack([rho * np.cos(t), rho * np.sin(t), rng.uniform(-hl, hl, n)])
        return np.vstack([rim, side, inside])
    pts = np.asarray(geom.points(), float)
    # points of the hull: convex combinations of its vertices, and points on its facets
    w = rng.dirichlet(np.ones(4), n)
    inside = np.einsum("nk,nkd->nd", w, pts[rng.integers(0, len(pts), (n, 4))])
    h = ConvexHull(pts)
    tri = pts[h.simplices[rng.integers(0, len(h.simplices), n)]]
    w3 = rng.dirichlet(np.ones(3), n)
    facets = np.einsum("nk,nkd->nd", w3, tri)
    return np.vstack([pts, inside, facets])


def test_outer_spheres_contain_every_solid_and_mesh(fitted):
    robot, rs = fitted
    rng = np.random.default_rng(0)
    for i, (g, gs) in enumerate(zip(robot.collision_model.geometryObjects, rs.geometries, strict=True)):
        assert gs.fitted, (robot.name, i, gs.stats)
        x = _solid_points(g.geometry, rng)
        ok = _covered(gs.solid, x)
        assert ok.all(), f"{robot.name} geometry {i}: {np.count_nonzero(~ok)} points of the solid outside its spheres"
        mesh = robot.meshes.get(i)
        if mesh is None:
            assert len(gs.surface.fine) == 0
            continue
        tris = sp._mesh_triangles(mesh)
        w = rng.dirichlet(np.ones(3), 4000)
        pick = tris[rng.integers(0, len(tris), 4000)]
        # every triangle's vertices (a mesh file may hold vertices no triangle uses: Coal never sees them)
        y = np.vstack([tris.reshape(-1, 3), np.einsum("nk,nkd->nd", w, pick)])
        ok = _covered(gs.surface, y)
        assert ok.all(), f"{robot.name} geometry {i}: {np.count_nonzero(~ok)} mesh points outside its surface spheres"


def test_inner_spheres_lie_inside_the_solid(fitted):
    robot, rs = fitted
    u = sp._fibonacci(200)
    for i, (g, gs) in enumerate(zip(robot.collision_model.geometryObjects, rs.geometries, strict=True)):
        solid = sp._solid_of(g.geometry)
        t = gs.solid
        for c, r in list(zip(t.coarse, t.coarse_inner)) + list(zip(t.fine, t.fine_inner)):
            if r <= 0:
                continue
            pts = c + r * u
            if isinstance(g.geometry, coal.Cylinder):  # the true cylinder, not its circumscribed prism
                rr, hl = float(g.geometry.radius), float(g.geometry.halfLength)
                assert np.all(np.hypot(pts[:, 0], pts[:, 1]) <= rr + 1e-12) and np.all(np.abs(pts[:, 2]) <= hl + 1e-12)
            else:
                assert np.all(pts @ solid.A.T <= solid.b + 1e-12), (robot.name, i)
        assert np.any(t.fine_inner > 0), (robot.name, i)


def test_coarse_spheres_are_fewer_and_bounds_are_reported(fitted):
    robot, rs = fitted
    for gs in rs.geometries:
        t = gs.solid
        assert 1 <= len(t.coarse) <= sp.COARSE_SPHERES and len(t.fine) <= sp.MAX_SPHERES
        assert np.all(np.diff(t.children, axis=1) >= 1)
        assert t.children[0, 0] == 0 and t.children[-1, 1] == len(t.fine)
        assert np.isfinite(gs.stats["overshoot_bound_m"]) and gs.stats["overshoot_bound_m"] >= 0.0


def test_sphere_primitive_is_its_own_cover():
    gs = sp.fit_geometry(coal.Sphere(0.1))
    assert gs.solid.fine_outer[0] == pytest.approx(0.1 + sp.ROUND_OFF, abs=1e-15)
    assert gs.solid.fine_inner[0] == pytest.approx(0.1 - sp.ROUND_OFF, abs=1e-15)


def test_capsule_cover_contains_the_capsule():
    cap = coal.Capsule(0.05, 0.3)
    gs = sp.fit_geometry(cap)
    rng = np.random.default_rng(1)
    d = rng.normal(size=(4000, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    z = rng.uniform(-0.15, 0.15, 4000)
    surface = np.column_stack([np.zeros(4000), np.zeros(4000), z]) + 0.05 * d
    assert _covered(gs.solid, surface).all()
    assert np.all(sp._Solid("capsule", sp._capsule(0.05, 0.15).V, 1.0, (0.05, 0.15)).depth(gs.solid.fine) >= -1e-12)


def test_fit_is_cached_by_geometry(tmp_path, monkeypatch):
    monkeypatch.setenv("VFPLAN_CACHE", str(tmp_path))
    robot = load_robot("denso_vs6556")
    sp._MEMORY.clear()
    a = sp.robot_spheres(robot)
    assert a.cache_file is not None and a.cache_file.is_file() and a.cache_file.parent.parent == tmp_path
    assert a.fit_time_s > 0.0
    sp._MEMORY.clear()
    b = sp.robot_spheres(robot)
    assert b.fit_time_s == 0.0 and b.key == a.key  # read back, not fitted
    for ga, gb in zip(a.geometries, b.geometries, strict=True):
        for f in sp._TREE_FIELDS:
            np.testing.assert_array_equal(getattr(ga.solid, f), getattr(gb.solid, f))
    # another tolerance is another key, another file
    c = sp.robot_spheres(robot, tol=0.02)
    assert c.key != a.key and c.cache_file != a.cache_file


def test_unwritable_cache_keeps_the_fit_in_memory(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    monkeypatch.setenv("VFPLAN_CACHE", str(blocker))
    assert sp.cache_dir() is None
    sp._MEMORY.clear()
    rs = sp.robot_spheres(load_robot("denso_vs6556"))
    assert rs.cache_file is None and rs.n_fine > 0


def test_covers_spheres_command(capsys):
    import json

    from vfplan_pin.cli.main import main

    assert main(["covers", "denso_vs6556", "--spheres", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["robot"] == "denso_vs6556" and len(out["geometries"]) == 10
    for g in out["geometries"]:
        assert g["points_inside"] == g["points_checked"] > 0
        assert 0.0 <= g["overshoot_m"] <= g["overshoot_bound_m"] + 1e-9
        assert 0.0 < g["inner_volume_fraction"] <= 1.0 and g["excess_volume"] >= 0.0
    assert out["spheres"] == out["coarse"] + out["fine"] and out["memory_bytes"] > 0
    assert main(["covers", "denso_vs6556", "--spheres"]) == 0
    text = capsys.readouterr().out
    assert "containment, by construction" in text and "spheres (" in text
