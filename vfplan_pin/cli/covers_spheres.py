"""``vfplan covers ROBOT --spheres``: the robot's fitted sphere sets, per collision geometry.

For each geometry: what Coal tests (a primitive, or the convex hull that
replaced a mesh), how many spheres cover it (coarse and fine; and over the
mesh's triangles for a mesh-backed geometry), the proven and the measured
overshoot (how far the union of the outer spheres reaches beyond the solid),
the excess volume (the union's volume outside the solid, over the solid's), the
share of the solid the inner spheres fill, and the containment proof.  Then the
totals: spheres, memory, fitting time and where the fit is cached
(:mod:`vfplan_pin.model.spheres`).

``ROBOT`` is a shipped robot name or robot file, or ``mbm_panda`` / ``mbm_ur5``
(the MotionBenchMaker robots, from the data folder).
"""

from __future__ import annotations

import argparse
import json

from vfplan_pin.cli.common import COMMAND_LINE

__all__ = ["sphere_rows", "run"]


def _robot(name: str):
    from vfplan_pin.io.moveit import mbm_robot
    from vfplan_pin.io.robot_file import load_robot

    if name in ("mbm_panda", "mbm_ur5"):
        return mbm_robot(name[4:], None)
    return load_robot(name, COMMAND_LINE, "robot")


def sphere_rows(robot) -> tuple[list[dict], dict]:
    """One row per collision geometry of ``robot`` and the totals (JSON-ready)."""
    from vfplan_pin.model.spheres import geometry_quality, robot_spheres

    rs = robot_spheres(robot)
    rows = []
    for i, (g, gs) in enumerate(zip(robot.collision_model.geometryObjects, rs.geometries, strict=True)):
        q = geometry_quality(gs, g.geometry, seed=i)
        st = gs.stats
        rows.append({
            "geometry": g.name, "link": robot.geometry_link[i], "kind": gs.kind,
            "coarse": int(len(gs.solid.coarse_outer)), "fine": int(len(gs.solid.fine_outer)),
            "surface_coarse": int(len(gs.surface.coarse_outer)), "surface_fine": int(len(gs.surface.fine_outer)),
            "volume_m3": st.get("volume_m3"), "overshoot_bound_m": st.get("overshoot_bound_m"),
            "overshoot_m": q.get("overshoot_m"), "excess_volume": q.get("excess_volume"),
            "inner_volume_fraction": q.get("inner_volume_fraction"),
            "points_checked": q.get("points_checked"), "points_inside": q.get("points_inside"),
            "surface_overshoot_bound_m": st.get("surface_overshoot_bound_m"),
            "proof": st.get("proof"), "surface_proof": st.get("surface_proof"),
        })
    totals = {"spheres": rs.n_coarse + rs.n_fine, "coarse": rs.n_coarse, "fine": rs.n_fine,
              "memory_bytes": rs.nbytes, "fit_time_s": rs.fit_time_s,
              "cache_file": str(rs.cache_file) if rs.cache_file else None}
    return rows, totals


def _mm(x) -> str:
    return "-" if x is None else f"{x * 1e3:.1f}"


def run(args: argparse.Namespace) -> int:
    """Print the sphere report of ``args.robot`` (``args.json``: as JSON)."""
    robot = _robot(args.robot)
    rows, totals = sphere_rows(robot)
    if args.json:
        print(json.dumps({"robot": robot.name, "geometries": rows, **totals}, indent=2))
        return 0
    print(f"{robot.name}: sphere sets over each collision geometry (outer: contain what Coal tests; inner: inside "
          "it); overshoot = how far the outer union reaches beyond the solid [mm], proven bound and measured; "
          "excess = the union's volume outside the solid / the solid's volume; inner = share of the solid filled")
    head = (f"  {'geometry':<28} {'link':<22} {'kind':<8} {'coarse':>6} {'fine':>5} {'bound':>6} {'over':>6} "
            f"{'excess':>7} {'inner':>6} {'mesh c/f':>9} {'mesh bound':>10} {'checked':>11}")
    print(head)
    for r in rows:
        mesh = f"{r['surface_coarse']}/{r['surface_fine']}" if r["surface_fine"] else "-"
        ex = "-" if r["excess_volume"] is None else f"{r['excess_volume']:.2f}"
        inner = "-" if r["inner_volume_fraction"] is None else f"{r['inner_volume_fraction']:.2f}"
        chk = "-" if r["points_checked"] is None else f"{r['points_inside']}/{r['points_checked']}"
        print(f"  {r['geometry'][:28]:<28} {r['link'][:22]:<22} {r['kind']:<8} {r['coarse']:>6} {r['fine']:>5} "
              f"{_mm(r['overshoot_bound_m']):>6} {_mm(r['overshoot_m']):>6} {ex:>7} {inner:>6} {mesh:>9} "
              f"{_mm(r['surface_overshoot_bound_m']):>10} {chk:>11}")
    proofs = sorted({r["proof"] for r in rows if r["proof"]} | {r["surface_proof"] for r in rows if r["surface_proof"]})
    print("\ncontainment, by construction (checked: the polytope's vertices and seeded points of the solid found in a "
          "fine sphere):")
    for p in proofs:
        print(f"  - {p}")
    where = totals["cache_file"] or "not cached (no writable cache directory)"
    fit = f"fitted in {totals['fit_time_s']:.1f} s" if totals["fit_time_s"] else "read from the cache"
    print(f"\n{totals['spheres']} spheres ({totals['coarse']} coarse, {totals['fine']} fine), "
          f"{totals['memory_bytes'] / 1024:.1f} KiB; {fit}; {where}")
    return 0
