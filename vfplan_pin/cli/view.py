"""``vfplan view SCENARIO``: plan a scenario and replay it in a live Meshcat viewer on 127.0.0.1."""

from __future__ import annotations

import argparse
from pathlib import Path

from vfplan_pin.registry import METHOD_NAMES

__all__ = ["add_parser", "cmd_view"]


def add_parser(sub) -> None:
    """Add ``view`` to the ``vfplan`` sub-command parsers."""
    pw = sub.add_parser("view", help="plan a scenario and replay it in a live meshcat viewer on 127.0.0.1")
    pw.add_argument("scenario", type=Path)
    pw.add_argument("--method", choices=METHOD_NAMES, default=None, help="override planner.method")
    pw.add_argument("--open", action="store_true", help="open the viewer page in the default browser")
    pw.add_argument("--geometry", choices=("auto", "visual", "collision"), default="auto",
                    help="robot links to draw: URDF visual, collision (the checked hulls), auto (default)")
    pw.set_defaults(func=cmd_view)


def cmd_view(args: argparse.Namespace) -> int:
    """Run ``vfplan view`` (until Ctrl-C)."""
    from vfplan_pin.adapters.viewer import view
    from vfplan_pin.api import make_planner
    from vfplan_pin.io.scenario import build_problem, load_scenario

    scenario = load_scenario(args.scenario)
    problem = build_problem(scenario)
    result = make_planner(problem, args.method).plan(problem.start, problem.targets)
    print(f"scenario   {scenario.name} ({problem.robot.name}, method {result.method})")
    print(f"status     {result.status}: {result.message}")
    viewer = view(problem, result, open_browser=args.open, geometry=args.geometry)  # prints the URL
    try:
        viewer.wait()
    except KeyboardInterrupt:
        pass
    finally:
        viewer.close()
    return 0
