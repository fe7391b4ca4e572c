"""``vfplan plan SCENARIO``: plan a scenario, time the path, write the result folder and print a summary."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from vfplan_pin.cli.common import COMMAND_LINE, fmt, options_from_flags
from vfplan_pin.config import TimingOptions
from vfplan_pin.errors import InputError
from vfplan_pin.io.result_dir import check_result_dir, out_path_arg, write_result_dir
from vfplan_pin.params import describe
from vfplan_pin.registry import METHOD_NAMES

__all__ = ["add_parser", "cmd_plan", "TIMING_FLAGS", "check_global_planner"]

#: ``vfplan plan``'s timing flags, by the :class:`~vfplan_pin.config.TimingOptions` field they set.
TIMING_FLAGS = {"rate_hz": ("rate", "--rate"), "velocity_scale": ("velocity_scale", "--velocity-scale"),
                "acceleration_scale": ("acceleration_scale", "--acceleration-scale"),
                "method": ("timing", "--timing"), "tolerance": ("timing_tolerance", "--timing-tolerance")}


def add_parser(sub) -> None:
    """Add ``plan`` to the ``vfplan`` sub-command parsers."""
    pp = sub.add_parser("plan", help="plan a scenario file and write DIR/metrics.json and DIR/trajectory.csv")
    pp.add_argument("scenario", type=Path)
    pp.add_argument("--out", type=out_path_arg, default=None, help="result folder (default results/<scenario name>/)")
    pp.add_argument("--method", choices=METHOD_NAMES, default=None, help="override planner.method")
    pp.add_argument("--quiet", action="store_true", help="print nothing but errors")
    pp.add_argument("--global-planner", default=None, help="OMPL planner for hybrid/ompl (default RRTConnect)")
    pp.add_argument("--rate", type=float, default=None,
                    help=f"timed trajectory sample rate [Hz]: {describe(TimingOptions, 'rate_hz')}")
    pp.add_argument("--velocity-scale", type=float, default=None,
                    help=f"fraction of the velocity limits: {describe(TimingOptions, 'velocity_scale')}")
    pp.add_argument("--acceleration-scale", type=float, default=None,
                    help=f"fraction of the acceleration and jerk limits: "
                         f"{describe(TimingOptions, 'acceleration_scale')}")
    pp.add_argument("--timing", default=None, metavar="METHOD",
                    help=f"how the path is timed: {describe(TimingOptions, 'method')}; blend goes through the "
                         "corners")
    pp.add_argument("--timing-tolerance", type=float, default=None, metavar="RAD",
                    help=f"bound on the timed path's distance from the planned one: "
                         f"{describe(TimingOptions, 'tolerance')}")
    pp.add_argument("--html", action="store_true",
                    help="also write DIR/report.html (3D replay, plots, metrics; opens offline) and the plots as PNGs")
    pp.set_defaults(func=cmd_plan)


def check_global_planner(name: str | None) -> None:
    """``--global-planner``: a planner :func:`~vfplan_pin.adapters.ompl.global_plan.plan_global` accepts."""
    if name is None:
        return
    from vfplan_pin.io.ompl_names import global_planner_problem

    try:
        why = global_planner_problem(name)
    except ImportError:  # pragma: no cover - OMPL is a dependency; hybrid and ompl then fail on their own
        return
    if why is not None:
        raise InputError(COMMAND_LINE, "--global-planner", why, name)


def cmd_plan(args: argparse.Namespace) -> int:
    """Run ``vfplan plan``: exit 0 on success, 1 when planned but not successful."""
    from vfplan_pin.adapters.plan_timing import time_plan
    from vfplan_pin.api import make_planner
    from vfplan_pin.cli.progress import Progress
    from vfplan_pin.io.output import metrics_dict, metrics_json, trajectory_csv
    from vfplan_pin.io.scenario import build_problem, load_scenario

    if args.out is not None:
        check_result_dir(args.out)  # nothing of the user's replaced: refused before any work
    options_from_flags(TimingOptions, args, TIMING_FLAGS)  # every flag checked before the file is read
    check_global_planner(args.global_planner)
    scenario = load_scenario(args.scenario)
    out = args.out or Path("results") / scenario.name
    check_result_dir(out)
    config = scenario.planner
    if args.global_planner:
        config = config.replace(hybrid=dataclasses.replace(config.hybrid, global_planner=args.global_planner))
    timing = options_from_flags(TimingOptions, args, TIMING_FLAGS, base=scenario.timing)

    with Progress(4 if args.html else 3, "plan", quiet=args.quiet) as bar:
        problem = build_problem(scenario)
        result = make_planner(problem, args.method, config=config).plan(problem.start, problem.targets)
        bar.update(label="timing")
        timed, timing_metrics = time_plan(problem, result, timing)
        metrics = metrics_dict(scenario.name, problem.robot, result, scenario.paper_reference, timing_metrics)
        files: dict[str, str | bytes] = {"metrics.json": metrics_json(metrics),
                                         "trajectory.csv": trajectory_csv(problem.robot, result)}
        if timed is not None:
            files["timed_trajectory.csv"] = timed.csv(problem.robot.joint_names)
        bar.update(label="report" if args.html else "write")
        if args.html:
            from vfplan_pin.adapters.plots import plot_pngs
            from vfplan_pin.adapters.report import report_html
            from vfplan_pin.adapters.timing import TimingLimits

            lim = TimingLimits.for_robot(problem.robot, timing.velocity_scale, timing.acceleration_scale)
            pngs = plot_pngs(result, problem.robot, scenario.planner, timed=timed, limits=lim)
            files.update(pngs)
            files["report.html"] = report_html(problem, result, metrics, pngs)
            bar.update(label="write")
        write_result_dir(out, files)
        bar.update()
    if not args.quiet:
        print(_summary(scenario, problem, result, metrics, timing, timed is not None, out, files, args.html))
    return 0 if result.success else 1


def _summary(scenario, problem, result, metrics: dict, timing: TimingOptions, timed: bool, out: Path,
             files: dict, html: bool) -> str:
    ref = scenario.paper_reference or {}
    per_iter = result.time_per_iteration_us
    return "\n".join([
        f"scenario   {scenario.name} ({problem.robot.name}, method {result.method})",
        f"status     {result.status}: {result.message}" + ("" if result.success else "  [not a success]"),
        _row("iterations", f"{result.iterations}", ref.get("iterations"), "{:.0f}"),
        _row("compute time", f"{result.compute_time_s * 1e3:.1f} ms", ref.get("compute_time_s"), "{:.0f} s"),
        "time/iter  " + (f"{per_iter:.0f} us median (collision test included)" if per_iter is not None
                         else "n/a (a global path, followed as it is: no VF iterations to time)"),
        _row("travel", f"{result.travel_distance_m * 1e3:.0f} mm", ref.get("travel_distance_mm"), "{:.0f} mm"),
        f"final err  {result.final_error_m * 1e3:.2f} mm",
        f"clearance  {fmt(metrics['min_clearance_m'], ' mm', 1e3)} minimum over every step (exact, Coal;"
        f" {result.check_time_s * 1e3:.0f} ms), self-collision included: {len(result.self_pairs)} link pairs"
        f" checked, closest {fmt(metrics.get('min_self_clearance_m'), ' mm', 1e3)}",
        f"timed      {fmt(metrics.get('duration_s'), ' s', 1.0, 2)} jerk-limited ({metrics.get('timing_method')},"
        f" {timing.rate_hz:g} Hz), path deviation {fmt(metrics.get('path_deviation_rad'), ' rad', 1.0, 3)},"
        f" {metrics.get('limit_violations')} limit violations at 1 kHz" + _topp_ra_text(metrics),
        f"written    {out}/metrics.json, trajectory.csv" + (", timed_trajectory.csv" if timed else "")
        + (", report.html, " + ", ".join(n for n in files if n.endswith(".png")) if html else ""),
    ])


def _topp_ra_text(metrics: dict) -> str:
    ref, T = metrics.get("duration_topp_ra_s"), metrics.get("duration_s")
    if not ref or T is None:
        return ""
    return f"; TOPP-RA (no jerk limit) {ref:.2f} s, ratio {T / ref:.2f}"


def _row(label: str, ours: str, paper: float | None, form: str) -> str:
    s = f"{label:<10} {ours}"
    if paper is not None:
        s = f"{s:<26} paper: {form.format(paper)}"
    return s
