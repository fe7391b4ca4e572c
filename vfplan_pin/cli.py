"""The ``vfplan`` command line.

Exit codes: 0 success, 1 planned but not successful, 2 bad input.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from . import __version__
from .api import make_planner
from .config import METHODS
from .errors import InputError
from .output import metrics_dict, metrics_json, trajectory_csv, write_result_dir
from .scenario import build_problem, load_scenario

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="vfplan", description="Virtual-force motion planning for manipulators.")
    p.add_argument("--version", action="version", version=f"vfplan {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    pp = sub.add_parser("plan", help="plan a scenario file and write DIR/metrics.json and DIR/trajectory.csv")
    pp.add_argument("scenario", type=Path)
    pp.add_argument("--out", type=Path, default=None, help="result folder (default results/<scenario name>/)")
    pp.add_argument("--method", choices=METHODS, default=None, help="override planner.method")
    pp.add_argument("--quiet", action="store_true", help="print nothing but errors")
    pv = sub.add_parser("validate", help="check a scenario file without planning")
    pv.add_argument("scenario", type=Path)
    return p


def _fmt(x: float | None, unit: str = "", scale: float = 1.0, prec: int = 1) -> str:
    return "n/a" if x is None else f"{x * scale:.{prec}f}{unit}"


def cmd_plan(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario)
    if args.method:
        scenario = dataclasses.replace(scenario, planner=scenario.planner.replace(method=args.method))
    problem = build_problem(scenario)
    result = make_planner(problem).plan(problem.start, problem.targets)
    metrics = metrics_dict(scenario.name, problem.robot, result, scenario.paper_reference)
    out = args.out or Path("results") / scenario.name
    write_result_dir(out, {"metrics.json": metrics_json(metrics),
                           "trajectory.csv": trajectory_csv(problem.robot, result)})
    if not args.quiet:
        ref = scenario.paper_reference or {}
        lines = [
            f"scenario   {scenario.name} ({problem.robot.name}, method {result.method})",
            f"status     {result.status}: {result.message}" + ("" if result.success else "  [not a success]"),
            _row("iterations", f"{result.iterations}", ref.get("iterations"), "{:.0f}"),
            _row("compute time", f"{result.compute_time_s * 1e3:.1f} ms", ref.get("compute_time_s"), "{:.0f} s"),
            f"time/iter  {result.time_per_iteration_us:.0f} us median (collision test included)",
            _row("travel", f"{result.travel_distance_m * 1e3:.0f} mm", ref.get("travel_distance_mm"), "{:.0f} mm"),
            f"final err  {result.final_error_m * 1e3:.2f} mm",
            f"clearance  {_fmt(metrics['min_clearance_m'], ' mm', 1e3)} minimum over every step (exact, Coal;"
            f" {result.check_time_s * 1e3:.0f} ms)",
            f"written    {out}/metrics.json, trajectory.csv",
        ]
        print("\n".join(lines))
    return 0 if result.success else 1


def _row(label: str, ours: str, paper: float | None, fmt: str) -> str:
    s = f"{label:<10} {ours}"
    if paper is not None:
        s = f"{s:<26} paper: {fmt.format(paper)}"
    return s


def cmd_validate(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario)
    problem = build_problem(scenario)
    print(f"{args.scenario}: ok ({problem.robot.name}, {len(problem.obstacles)} obstacles, "
          f"{len(problem.targets)} targets)")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "plan":
            return cmd_plan(args)
        return cmd_validate(args)
    except InputError as exc:
        print(f"vfplan: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # e.g. an unwritable --out
        print(f"vfplan: error: {getattr(exc, 'filename', '') or ''}: cannot write results "
              f"({exc.strerror or exc})", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("vfplan: interrupted; nothing written", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
