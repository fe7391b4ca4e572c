"""``vfplan validate SCENARIO``: check a scenario file (and build its problem) without planning."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["add_parser", "cmd_validate"]


def add_parser(sub) -> None:
    """Add ``validate`` to the ``vfplan`` sub-command parsers."""
    pv = sub.add_parser("validate", help="check a scenario file without planning")
    pv.add_argument("scenario", type=Path)
    pv.set_defaults(func=cmd_validate)


def cmd_validate(args: argparse.Namespace) -> int:
    """Run ``vfplan validate``: exit 0 when the file and its problem are good."""
    from vfplan_pin.io.multi_arm import build_multi_problem
    from vfplan_pin.io.scenario import build_problem, load_scenario

    scenario = load_scenario(args.scenario)
    if scenario.arms:
        multi = build_multi_problem(scenario)
        print(f"{args.scenario}: ok ({len(multi.arms)} arms: "
              + ", ".join(f"{n} {p.robot.name} with {len(p.targets)} targets" for n, p in zip(multi.names, multi.arms))
              + f"; {len(multi.obstacles)} obstacles, {len(scenario.moving_obstacles())} moving; starts checked at "
              "t = 0 against the scene, themselves and each other; vfplan run executes it)")
        return 0
    problem = build_problem(scenario)
    moving = scenario.moving_obstacles()
    motion = (f"; {len(moving)} moving, checked at t = 0 (vfplan run executes it online; vfplan plan refuses"
              " a moving scene)" if moving else "")
    print(f"{args.scenario}: ok ({problem.robot.name}, {len(problem.obstacles)} obstacles, "
          f"{len(problem.targets)} targets{motion})")
    return 0
