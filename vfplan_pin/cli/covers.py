"""``vfplan covers ROBOT``: how well a robot's ellipsoids cover its links' collision geometry."""

from __future__ import annotations

import argparse

from vfplan_pin.cli.common import COMMAND_LINE
from vfplan_pin.errors import InputError

__all__ = ["add_parser", "cmd_covers", "COVER_SAMPLES"]

#: ``vfplan covers --samples`` range.
COVER_SAMPLES = (100, 200_000)


def add_parser(sub) -> None:
    """Add ``covers`` to the ``vfplan`` sub-command parsers."""
    pc = sub.add_parser("covers", help="how well a robot's ellipsoids cover its links' collision geometry")
    pc.add_argument("robot", help="a robot name (denso_vs6556, ur5, panda) or a robot file")
    pc.add_argument("--json", action="store_true", help="print JSON instead of a table")
    pc.add_argument("--fit", action="store_true", help="also fit least-volume covers (free Kp, and the file's Kp)")
    pc.add_argument("--spheres", action="store_true", help="the fitted sphere sets instead (also mbm_panda, mbm_ur5)")
    pc.add_argument("--samples", type=int, default=4000,
                    help=f"surface points per link, {COVER_SAMPLES[0]} to {COVER_SAMPLES[1]} (default 4000)")
    pc.set_defaults(func=cmd_covers)


def cmd_covers(args: argparse.Namespace) -> int:
    """Run ``vfplan covers``."""
    import json

    from vfplan_pin.io.robot_file import load_robot
    from vfplan_pin.model.covers import cover_report, fit_cover, fit_covers, link_surface_points
    from vfplan_pin.model.robot import EllipsoidSpec

    if args.spheres:
        from vfplan_pin.cli import covers_spheres
        return covers_spheres.run(args)
    lo, hi = COVER_SAMPLES
    if not lo <= args.samples <= hi:
        raise InputError(COMMAND_LINE, "--samples", f"an integer in [{lo}, {hi}]", args.samples)
    robot = load_robot(args.robot, COMMAND_LINE, "robot")
    n = int(args.samples)
    sections = {"declared" if not robot.extra.get("fitted_covers") else "fitted (no ellipsoids in the robot file)":
                cover_report(robot, n=n)}
    if args.fit:
        sections["fit: least volume, free Kp"] = cover_report(robot, fit_covers(robot, n=n), n=n)
        same_kp = []
        for e in robot.ellipsoids:
            fr = robot.model.frames[robot.model.getFrameId(e.frame)]
            pts = link_surface_points(robot, int(fr.parentJoint), n)
            p1, p2, kp = fit_cover(pts, kp=e.kp)
            same_kp.append(EllipsoidSpec(name=e.name, frame=e.frame, p1=tuple(fr.placement.actInv(p1)),
                                         p2=tuple(fr.placement.actInv(p2)), kp=kp))
        sections["fit: least volume, the file's Kp"] = cover_report(robot, same_kp, n=n)
    if args.json:
        print(json.dumps({"robot": robot.name, "samples_per_link": n,
                          **{k: [c.as_dict() for c in v] for k, v in sections.items()}}, indent=2))
        return 0
    print(f"{robot.name}: ellipsoid covers; coverage = fraction of {n} surface points of the link's collision "
          "geometry inside D_min; volume = D_min / convex hull of the link")
    for title, rows in sections.items():
        print(f"\n{title}")
        print(f"  {'ellipsoid':<20} {'link':<16} {'p1 [m]':<24} {'p2 [m]':<24} {'Kp':>7} {'coverage':>9} {'volume':>7}")
        for c in rows:
            f = lambda p: "(" + ", ".join(f"{x:+.3f}" for x in p) + ")"  # noqa: E731
            print(f"  {c.name:<20} {c.link:<16} {f(c.p1):<24} {f(c.p2):<24} {c.kp:7.3f} {c.coverage:9.3f}"
                  f" {c.volume_ratio:7.2f}")
    return 0
