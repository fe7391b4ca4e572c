"""Exact distances to point clouds: a Coal octree against a KD-tree, measured.

The robot (Denso VS-6556) moves along the paper's Task 1 path; the partition
plate is replaced by N seeded random points on its two big faces.  For a set
of states near the plate we compute the robot-to-cloud clearance three ways:

* **reference**: a KD-tree (scipy cKDTree) ball query around every collision
  shape, then Coal's exact distance from each nearby point (a sphere of radius
  0) to the shape; exact to the point, slow;
* **octree**: Coal's distance to an octree of the cloud (voxel 2, 5, 10 mm),
  through the planner's own :class:`~vfplan_pin.collision.CollisionChecker`;
* **kd-surface**: the nearest cloud point to each of 2000 surface samples per
  link (cKDTree.query); fast to build, error ~ the sample spacing, and blind to
  penetration.

It prints the median time per clearance query and the error against the
reference (median and max over the states).

    .venv/bin/python benchmarks/points_distance.py [--sizes 1000 10000 100000] [--states 20]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
from scipy.spatial import cKDTree

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from vfplan_pin import CollisionChecker, ObstacleSpec, build_obstacle, build_problem, load_scenario, make_planner  # noqa: E402
from vfplan_pin.model import obstacles as obstacles_mod  # noqa: E402
from vfplan_pin.model.covers import link_surface_points  # noqa: E402


def plate_points(n: int, rng: np.random.Generator) -> np.ndarray:
    pts = []
    while sum(len(p) for p in pts) < n:
        y = rng.uniform(-0.45, 0.45, n)
        z = rng.uniform(0.0, 0.8, n)
        hole = (np.abs(y) < 0.11) & ((np.abs(z - 0.5) < 0.11) | (np.abs(z - 0.2) < 0.11))
        x = np.where(rng.uniform(size=n) < 0.5, 0.46, 0.47)
        pts.append(np.column_stack([x, y, z])[~hole])
    return np.vstack(pts)[:n]


def reference_clearance(robot, data, gdata_geoms, tree: cKDTree, pts: np.ndarray, q: np.ndarray) -> float:
    pin.forwardKinematics(robot.model, data, q)
    best = np.inf
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    point = coal.Sphere(1e-9)
    for g in gdata_geoms:
        oMg = data.oMi[g.parentJoint] * g.placement
        tf = coal.Transform3s(oMg.rotation, oMg.translation)
        g.geometry.computeLocalAABB()
        radius = float(g.geometry.aabb_radius)
        centre = oMg.act(np.asarray(g.geometry.aabb_center))
        d0, _ = tree.query(centre)
        # dist(p, shape) >= |p - c| - R and the nearest-to-centre point is within d0 + R of the
        # shape, so the closest point lies within d0 + 2R of c (and within best + R to matter)
        idx = tree.query_ball_point(centre, min(d0 + 2 * radius, best + radius) + 1e-9)
        for i in idx:
            res.clear()
            d = coal.distance(g.geometry, tf, point, coal.Transform3s(np.eye(3), pts[i]), req, res)
            best = min(best, d)
    return best


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1_000, 10_000, 100_000])
    ap.add_argument("--states", type=int, default=20)
    ap.add_argument("--resolutions", type=float, nargs="+", default=[0.002, 0.005, 0.010])
    args = ap.parse_args(argv)

    sc = load_scenario(ROOT / "scenarios" / "paper_task1.yaml")
    pb = build_problem(sc)
    res = make_planner(pb).plan(pb.start, pb.targets)
    robot = pb.robot
    # the states nearest the plate
    order = np.argsort(res.clearance_m)[: args.states]
    states = res.path[order]
    geoms = [g for g in robot.collision_model.geometryObjects if g.parentJoint > 0]
    samples = {j: link_surface_points(robot, j, 2000) for j in {int(g.parentJoint) for g in geoms}}
    data = robot.model.createData()
    print(f"robot {robot.name}, {len(states)} states of the Task 1 path nearest the plate; clearance to a point cloud")
    print(f"{'points':>8} {'method':<16} {'us/query':>10} {'median err mm':>14} {'max err mm':>11} {'build ms':>9}")
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            pts = plate_points(n, np.random.default_rng([3, n]))
            f = Path(tmp) / f"c{n}.npy"
            np.save(f, pts)
            tree = cKDTree(pts)
            ref = np.array([reference_clearance(robot, data, geoms, tree, pts, q) for q in states])
            t0 = time.perf_counter()
            [reference_clearance(robot, data, geoms, tree, pts, q) for q in states[:3]]
            ref_us = (time.perf_counter() - t0) / 3 * 1e6
            print(f"{n:>8} {'reference':<16} {ref_us:>10.0f} {0.0:>14.2f} {0.0:>11.2f} {0.0:>9.1f}")
            for resol in args.resolutions:
                obstacles_mod.POINTS_OCTREE_RESOLUTION = resol
                tb = time.perf_counter()
                ob = build_obstacle(ObstacleSpec(name="cloud", type="points", file=str(f)))
                chk = CollisionChecker(robot, [ob])
                build_ms = (time.perf_counter() - tb) * 1e3
                got = np.array([chk.clearance(q).distance for q in states])
                t0 = time.perf_counter()
                for _ in range(5):
                    for q in states:
                        chk.clearance(q)
                us = (time.perf_counter() - t0) / (5 * len(states)) * 1e6
                err = np.abs(got - ref) * 1e3
                print(f"{n:>8} {f'octree {resol * 1e3:.0f} mm':<16} {us:>10.1f} {np.median(err):>14.2f} "
                      f"{err.max():>11.2f} {build_ms:>9.1f}")
            obstacles_mod.POINTS_OCTREE_RESOLUTION = 0.005

            def kd_surface(q, tree=tree):
                pin.forwardKinematics(robot.model, data, q)
                best = np.inf
                for j, s in samples.items():
                    w = s @ data.oMi[j].rotation.T + data.oMi[j].translation
                    d, _ = tree.query(w, k=1)
                    best = min(best, float(d.min()))
                return best

            got = np.array([kd_surface(q) for q in states])
            t0 = time.perf_counter()
            for q in states:
                kd_surface(q)
            us = (time.perf_counter() - t0) / len(states) * 1e6
            err = np.abs(got - ref) * 1e3
            print(f"{n:>8} {'kd-surface':<16} {us:>10.1f} {np.median(err):>14.2f} {err.max():>11.2f} {0.0:>9.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
