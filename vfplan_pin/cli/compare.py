"""``vfplan compare SCENARIO``: several methods on one scenario, one row each; ``DIR/compare.json``."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from vfplan_pin.cli.common import COMMAND_LINE
from vfplan_pin.errors import InputError
from vfplan_pin.io.result_dir import check_result_dir, out_path_arg, write_result_dir
from vfplan_pin.registry import METHOD_NAMES

__all__ = ["add_parser", "cmd_compare"]

METHODS = METHOD_NAMES


def add_parser(sub) -> None:
    """Add ``compare`` to the ``vfplan`` sub-command parsers."""
    pm = sub.add_parser("compare", help="run several methods on one scenario; print a table, write DIR/compare.json")
    pm.add_argument("scenario", type=Path)
    pm.add_argument("--methods", default="vf,vf-exact",
                    help=f"comma-separated, from: {', '.join(METHODS)} (default vf,vf-exact)")
    pm.add_argument("--out", type=out_path_arg, default=None,
                    help="result folder (default results/<scenario name>-compare/)")
    pm.add_argument("--quiet", action="store_true", help="print nothing but errors")
    pm.set_defaults(func=cmd_compare)


def cmd_compare(args: argparse.Namespace) -> int:
    """Run ``vfplan compare``: exit 0 when every method succeeds."""
    from vfplan_pin.api import make_planner
    from vfplan_pin.cli.progress import Progress
    from vfplan_pin.io.output import metrics_dict
    from vfplan_pin.io.scenario import build_problem, load_scenario

    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    for m in methods:
        if m not in METHODS:
            raise InputError(COMMAND_LINE, "--methods", f"methods from: {', '.join(METHODS)}", m)
    if not methods or len(set(methods)) != len(methods):
        raise InputError(COMMAND_LINE, "--methods", "a comma-separated list of distinct methods", args.methods)
    if args.out is not None:
        check_result_dir(args.out)
    scenario = load_scenario(args.scenario)
    out = args.out or Path("results") / f"{scenario.name}-compare"
    check_result_dir(out)
    problem = build_problem(scenario)
    table: dict[str, dict] = {}
    with Progress(len(methods), "compare", quiet=args.quiet) as bar:
        for m in methods:
            result = make_planner(problem, m).plan(problem.start, problem.targets)
            table[m] = metrics_dict(scenario.name, problem.robot, result, scenario.paper_reference)
            bar.update(label=m)
    write_result_dir(out, {"compare.json": json.dumps(table, indent=2, allow_nan=False) + "\n"})
    if not args.quiet:
        print(f"scenario {scenario.name} ({problem.robot.name})")
        hdr = (f"{'method':<10} {'success':<8} {'status':<15} {'iter':>6} {'time ms':>8} {'us/iter':>8} "
               f"{'travel mm':>9} {'clear mm':>8} {'false-safe':>10}")
        print(hdr)
        print("-" * len(hdr))
        for m, r in table.items():
            clr = r["min_clearance_m"]
            print(f"{m:<10} {str(r['success']):<8} {r['status']:<15} {r['iterations']:>6} "
                  f"{r['compute_time_s'] * 1e3:>8.1f} {_us(r['time_per_iteration_us']):>8} "
                  f"{r['travel_distance_m'] * 1e3:>9.0f} {(clr * 1e3 if clr is not None else float('nan')):>8.1f} "
                  f"{r['ellipsoid_check']['false_safe_steps']:>10}")
        print(f"written  {out}/compare.json")
    return 0 if all(r["success"] for r in table.values()) else 1


def _us(x: float | None) -> str:
    return "-" if x is None else f"{x:.0f}"
