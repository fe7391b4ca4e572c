"""The ``vfplan`` command line.

Exit codes: 0 success, 1 planned but not successful, 2 bad input.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

from vfplan_pin import __version__
from vfplan_pin.api import make_planner
from vfplan_pin.config import METHODS
from vfplan_pin.errors import InputError
from vfplan_pin.io.output import metrics_dict, metrics_json, trajectory_csv, write_result_dir
from vfplan_pin.io.scenario import build_problem, load_scenario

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
    pp.add_argument("--global-planner", default=None, help="OMPL planner for hybrid/ompl (default RRTConnect)")
    pp.add_argument("--rate", type=float, default=None, help="timed trajectory sample rate [Hz] (default 250)")
    pp.add_argument("--velocity-scale", type=float, default=None, help="fraction of the velocity limits, (0, 1]")
    pp.add_argument("--acceleration-scale", type=float, default=None,
                    help="fraction of the acceleration and jerk limits, (0, 1]")
    pp.add_argument("--html", action="store_true",
                    help="also write DIR/report.html (3D replay, plots, metrics; opens offline) and the plots as PNGs")
    pw = sub.add_parser("view", help="plan a scenario and replay it in a live meshcat viewer on 127.0.0.1")
    pw.add_argument("scenario", type=Path)
    pw.add_argument("--method", choices=METHODS, default=None, help="override planner.method")
    pw.add_argument("--open", action="store_true", help="open the viewer page in the default browser")
    pw.add_argument("--geometry", choices=("auto", "visual", "collision"), default="auto",
                    help="robot links to draw: URDF visual, collision (the checked hulls), auto (default)")
    pv = sub.add_parser("validate", help="check a scenario file without planning")
    pv.add_argument("scenario", type=Path)
    pm = sub.add_parser("compare", help="run several methods on one scenario; print a table, write DIR/compare.json")
    pm.add_argument("scenario", type=Path)
    pm.add_argument("--methods", default="vf,vf-exact",
                    help=f"comma-separated, from: {', '.join(METHODS)} (default vf,vf-exact)")
    pm.add_argument("--out", type=Path, default=None, help="result folder (default results/<scenario name>-compare/)")
    pm.add_argument("--quiet", action="store_true", help="print nothing but errors")
    pc = sub.add_parser("covers", help="how well a robot's ellipsoids cover its links' collision geometry")
    pc.add_argument("robot", help="a robot name (denso_vs6556, ur5, panda) or a robot file")
    pc.add_argument("--json", action="store_true", help="print JSON instead of a table")
    pc.add_argument("--fit", action="store_true", help="also fit least-volume covers (free Kp, and the file's Kp)")
    pc.add_argument("--samples", type=int, default=4000, help="surface points per link (default 4000)")
    from vfplan_pin.bench import mbm as bench
    from vfplan_pin.io import moveit

    moveit.add_subparsers(sub)  # vfplan import-moveit SCENE.yaml REQUEST.yaml -o scenario.yaml
    bench.add_subparsers(sub)  # vfplan bench mbm ...
    return p


def _fmt(x: float | None, unit: str = "", scale: float = 1.0, prec: int = 1) -> str:
    return "n/a" if x is None else f"{x * scale:.{prec}f}{unit}"


def cmd_plan(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario)
    if args.method:
        scenario = dataclasses.replace(scenario, planner=scenario.planner.replace(method=args.method))
    if args.global_planner:
        hyb = dataclasses.replace(scenario.planner.hybrid, global_planner=args.global_planner)
        scenario = dataclasses.replace(scenario, planner=scenario.planner.replace(hybrid=hyb))
    timing = scenario.timing
    for flag, key in ((args.rate, "rate_hz"), (args.velocity_scale, "velocity_scale"),
                      (args.acceleration_scale, "acceleration_scale")):
        if flag is not None:
            hi = 100_000.0 if key == "rate_hz" else 1.0
            if not (0 < flag <= hi):
                raise InputError("<command line>", "--" + key.replace("_hz", "").replace("_", "-"),
                                 f"a number in (0, {hi:g}]", flag)
            timing = dataclasses.replace(timing, **{key: float(flag)})
    from vfplan_pin.cli.progress import Progress

    with Progress(4 if args.html else 3, "plan", quiet=args.quiet) as bar:
        problem = build_problem(scenario)
        planner = make_planner(problem)
        result = planner.plan(problem.start, problem.targets)
        bar.update(label="timing")
        timed, timing_metrics = time_result(problem, result, timing)
        metrics = metrics_dict(scenario.name, problem.robot, result, scenario.paper_reference,
                               {**(getattr(planner, "info", None) or {}), **timing_metrics})
        out = args.out or Path("results") / scenario.name
        files = {"metrics.json": metrics_json(metrics), "trajectory.csv": trajectory_csv(problem.robot, result)}
        if timed is not None:
            files["timed_trajectory.csv"] = timed.csv(problem.robot.joint_names)
        bar.update(label="report" if args.html else "write")
        if args.html:
            from vfplan_pin.adapters.plots import plot_pngs
            from vfplan_pin.adapters.report import report_html

            pngs = plot_pngs(result, problem.robot, scenario.planner)
            files.update(pngs)
            files["report.html"] = report_html(problem, result, metrics, pngs)
            bar.update(label="write")
        write_result_dir(out, files)
        bar.update()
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
            f"timed      {_fmt(metrics.get('duration_s'), ' s', 1.0, 2)} jerk-limited (Ruckig, "
            f"{timing.rate_hz:g} Hz), path deviation {_fmt(metrics.get('path_deviation_rad'), ' rad', 1.0, 3)}",
            f"written    {out}/metrics.json, trajectory.csv" + (", timed_trajectory.csv" if timed else "")
            + (", report.html, " + ", ".join(n for n in files if n.endswith(".png")) if args.html else ""),
        ]
        print("\n".join(lines))
    return 0 if result.success else 1


def time_result(problem, result, timing):
    """Time a plan with Ruckig; ``(TimedTrajectory | None, metrics keys)``."""
    from vfplan_pin.model.collision import CollisionChecker
    from vfplan_pin.adapters.timing import TimingLimits, time_path

    if len(result.path) < 2 or float(np.max(np.abs(np.ptp(result.path, axis=0)))) == 0.0:
        return None, {"duration_s": 0.0}
    limits = TimingLimits.for_robot(problem.robot, timing.velocity_scale, timing.acceleration_scale)
    checker = CollisionChecker(problem.robot, problem.obstacles, problem.scenario.allowed_contacts)
    timed = time_path(result.path, limits, rate_hz=timing.rate_hz, checker=checker)
    ratios = timed.max_ratios(limits)
    return timed, {
        "duration_s": float(timed.duration_s),
        **{k: round(float(v), 9) for k, v in ratios.items()},  # float noise above 1 is below 1e-9
        "path_deviation_rad": float(timed.path_deviation(result.path)),
        "timed_min_clearance_m": float(timed.min_clearance_m),
        "timing_compute_time_s": float(timed.compute_time_s),
        "velocity_scale": timing.velocity_scale,
        "acceleration_scale": timing.acceleration_scale,
        "rate_hz": timing.rate_hz,
    }


def _row(label: str, ours: str, paper: float | None, fmt: str) -> str:
    s = f"{label:<10} {ours}"
    if paper is not None:
        s = f"{s:<26} paper: {fmt.format(paper)}"
    return s


def cmd_view(args: argparse.Namespace) -> int:
    from vfplan_pin.adapters.viewer import view

    scenario = load_scenario(args.scenario)
    if args.method:
        scenario = dataclasses.replace(scenario, planner=scenario.planner.replace(method=args.method))
    problem = build_problem(scenario)
    result = make_planner(problem).plan(problem.start, problem.targets)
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


def cmd_validate(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario)
    problem = build_problem(scenario)
    print(f"{args.scenario}: ok ({problem.robot.name}, {len(problem.obstacles)} obstacles, "
          f"{len(problem.targets)} targets)")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    for m in methods:
        if m not in METHODS:
            raise InputError("<command line>", "--methods", f"methods from: {', '.join(METHODS)}", m)
    if not methods or len(set(methods)) != len(methods):
        raise InputError("<command line>", "--methods", "a comma-separated list of distinct methods", args.methods)
    scenario = load_scenario(args.scenario)
    problem = build_problem(scenario)
    table: dict[str, dict] = {}
    from vfplan_pin.cli.progress import Progress

    with Progress(len(methods), "compare", quiet=args.quiet) as bar:
        for m in methods:
            sc = dataclasses.replace(scenario, planner=scenario.planner.replace(method=m))
            pb = dataclasses.replace(problem, scenario=sc)
            planner = make_planner(pb)
            result = planner.plan(pb.start, pb.targets)
            table[m] = metrics_dict(scenario.name, problem.robot, result, scenario.paper_reference,
                                    getattr(planner, "info", None))
            bar.update(label=m)
    out = args.out or Path("results") / f"{scenario.name}-compare"
    import json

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
                  f"{r['compute_time_s'] * 1e3:>8.1f} {r['time_per_iteration_us']:>8.0f} "
                  f"{r['travel_distance_m'] * 1e3:>9.0f} {(clr * 1e3 if clr is not None else float('nan')):>8.1f} "
                  f"{r['ellipsoid_check']['false_safe_steps']:>10}")
        print(f"written  {out}/compare.json")
    return 0 if all(r["success"] for r in table.values()) else 1


def cmd_covers(args: argparse.Namespace) -> int:
    import json

    from vfplan_pin.model.covers import cover_report, fit_cover, fit_covers, link_surface_points
    from vfplan_pin.io.robot_file import load_robot
    from vfplan_pin.model.robot import EllipsoidSpec

    robot = load_robot(args.robot, "<command line>", "robot")
    n = max(100, min(int(args.samples), 200_000))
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


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if getattr(args, "vfplan_run", None) is not None:  # import-moveit, bench
            return args.vfplan_run(args)
        if args.command == "plan":
            return cmd_plan(args)
        if args.command == "covers":
            return cmd_covers(args)
        if args.command == "compare":
            return cmd_compare(args)
        if args.command == "view":
            return cmd_view(args)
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


def console_main() -> None:  # pragma: no cover - the installed `vfplan` command
    """Entry point of the ``vfplan`` command: :func:`main`, without nanobind's exit-time leak report."""
    try:
        from vfplan_pin.adapters.ompl import silence_leak_warnings

        silence_leak_warnings()
    except ImportError:
        pass
    sys.exit(main())

