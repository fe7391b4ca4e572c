"""``vfplan run SCENARIO``: online execution at the control rate, among moving obstacles.

Writes ``DIR/timed_trajectory.csv`` (the command at the control rate),
``DIR/obstacles.csv`` (each moving obstacle's pose at the same times),
``DIR/metrics.json`` and, with ``--html``, ``DIR/report.html`` (the replay,
obstacles moving in sync with the arm).  Exit 0 on success (the goal reached and
held: at it at the end; nothing touched at any time, the check being sound
between its samples), 1 otherwise, 2 on bad input (one line, nothing written).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from vfplan_pin.cli.common import COMMAND_LINE, options_from_flags
from vfplan_pin.cli.run_files import clearance_text, goal_text, obstacles_csv, trajectory_csv
from vfplan_pin.cli.run_multi import cmd_run_multi
from vfplan_pin.config import OnlineOptions
from vfplan_pin.errors import ConfigError, InputError
from vfplan_pin.io.result_dir import check_result_dir, out_path_arg, write_result_dir

__all__ = ["add_parser", "cmd_run", "trajectory_csv", "obstacles_csv", "RUN_FLAGS", "goal_text", "clearance_text"]

#: ``vfplan run``'s flags, by the :class:`~vfplan_pin.methods.online.OnlineOptions` field they set.
RUN_FLAGS = {"rate_hz": ("rate", "--rate"), "duration_s": ("duration", "--duration"),
             "predict_s": ("predict", "--predict"), "extrapolate_s": ("extrapolate", "--extrapolate"),
             "check_rate_hz": ("check_rate", "--check-rate"), "replan_stall_s": ("replan_stall", "--replan-stall"),
             "time_scale": ("time_scale", "--time-scale"), "velocity_scale": ("velocity_scale", "--velocity-scale"),
             "acceleration_scale": ("acceleration_scale", "--acceleration-scale")}


def add_parser(sub) -> None:
    """Add ``run`` to the ``vfplan`` sub-command parsers."""
    pr = sub.add_parser("run", help="run a (moving) scenario online at the control rate; write DIR/metrics.json, "
                                    "DIR/timed_trajectory.csv, DIR/obstacles.csv")
    pr.add_argument("scenario", type=Path)
    pr.add_argument("--out", type=out_path_arg, default=None,
                    help="result folder (default results/<scenario name>-run/)")
    pr.add_argument("--rate", type=float, default=None, help="control rate [Hz] (default 250)")
    pr.add_argument("--duration", type=float, default=None, help="simulated time [s] (default 10)")
    pr.add_argument("--predict", type=float, default=None, metavar="S",
                    help="let the field also see each moving obstacle S seconds ahead (default 0: only now)")
    pr.add_argument("--extrapolate", type=float, default=None, metavar="S",
                    help="let the field also see each moving obstacle where its present velocity takes it in S "
                         "seconds (a sensor's constant-velocity guess; default 0)")
    pr.add_argument("--replan-stall", type=float, default=None, metavar="S",
                    help="plan globally (OMPL) from the current state when the arm has not come 1 cm closer for "
                         "S seconds (default 0: never)")
    pr.add_argument("--check-rate", type=float, default=None,
                    help="rate of the space-time Coal check [Hz], a multiple of --rate (default 1000)")
    pr.add_argument("--time-scale", type=float, default=None,
                    help="seconds of eq (15)'s pseudo-time per real second (default 3)")
    pr.add_argument("--velocity-scale", type=float, default=None, help="fraction of the velocity limits, (0, 1]")
    pr.add_argument("--acceleration-scale", type=float, default=None,
                    help="fraction of the acceleration and jerk limits, (0, 1]")
    pr.add_argument("--html", action="store_true", help="also write DIR/report.html (the replay, in sync)")
    pr.add_argument("--quiet", action="store_true", help="print nothing but errors")
    pr.set_defaults(func=cmd_run)


def _options(args: argparse.Namespace, base: OnlineOptions | None = None) -> OnlineOptions:
    """The run's options: the scenario's ``online:`` (``base``), with the flags given on top."""
    return options_from_flags(OnlineOptions, args, RUN_FLAGS, base=base)


def _check_motions(specs, options) -> None:
    """The scene's sinusoids against ``--check-rate`` (:func:`~vfplan_pin.methods.online.check_motions`)."""
    from vfplan_pin.methods.online import check_motions

    try:
        check_motions(specs, options)
    except ConfigError as exc:
        flag = RUN_FLAGS[exc.field][1] if exc.field in RUN_FLAGS else exc.key
        raise InputError(COMMAND_LINE, flag, exc.expected, exc.got) from None


def _report(problem, result, metrics: dict) -> str:
    from vfplan_pin.adapters.report import report_html
    from vfplan_pin.model.scene_motion import MovingScene

    scene = MovingScene(problem.obstacles)
    moving = [problem.obstacles[i] for i in scene.moving]

    def placements(i: int) -> dict[str, list[np.ndarray]]:
        scene.update(float(result.times[min(i, len(result.times) - 1)]))
        return {ob.name: [pl.homogeneous.copy() for pl in ob.placements] for ob in moving}

    try:
        text = report_html(problem, result.as_plan_result(problem.robot), metrics,
                           title=f"vfplan run: {problem.scenario.name}", obstacle_motion=placements,
                           duration_s=float(result.times[-1]))
    finally:
        scene.update(0.0)
    return text


def cmd_run(args: argparse.Namespace) -> int:
    """Run ``vfplan run``: exit 0 on success, 1 otherwise."""
    from vfplan_pin.io.output import metrics_json
    from vfplan_pin.io.scenario import build_problem, load_scenario
    from vfplan_pin.methods.online import run_online

    if args.out is not None:
        check_result_dir(args.out)  # nothing of the user's replaced: refused before any work
    _options(args)  # every flag checked before the file is read
    scenario = load_scenario(args.scenario)
    options = _options(args, scenario.online)
    out = args.out or Path("results") / f"{scenario.name}-run"
    check_result_dir(out)
    _check_motions(scenario.obstacles, options)
    if scenario.arms:
        return cmd_run_multi(args, scenario, options, out)
    problem = build_problem(scenario)
    result = run_online(problem, options)
    metrics = {"scenario": scenario.name, **result.metrics()}
    files: dict[str, str | bytes] = {
        "metrics.json": metrics_json(metrics),
        "timed_trajectory.csv": trajectory_csv(problem.robot.joint_names, result),
        "obstacles.csv": obstacles_csv(result),
    }
    if args.html:
        files["report.html"] = _report(problem, result, metrics)
    write_result_dir(out, files)
    if not args.quiet:
        cyc = metrics["cycle_time_us"]
        parts = ", ".join(f"{k} {v['median']:.0f}" for k, v in metrics["cycle_cost_us"].items())
        ttg = metrics["time_to_goal_s"]
        print("\n".join([
            f"scenario   {scenario.name} ({problem.robot.name}, vf online at {options.rate_hz:g} Hz, "
            f"{options.duration_s:g} s" + (f", predicting {options.predict_s:g} s" if options.predict_s else "") + ")",
            f"status     {result.status}: {result.message}" + ("" if result.success else "  [not a success]"),
            "goal       " + goal_text(ttg, metrics["at_goal_at_end"], metrics["final_error_m"],
                                      problem.targets[-1].tolerance),
            clearance_text(metrics, options.check_rate_hz),
            f"cycle      {cyc['median']:.0f} us median, {cyc['p99']:.0f} us p99, {metrics['missed_cycles']} of "
            f"{metrics['cycles']} over the {1e6 / options.rate_hz:.0f} us period; median split [us]: {parts}",
            f"written    {out}/metrics.json, timed_trajectory.csv, obstacles.csv"
            + (", report.html" if args.html else ""),
        ]))
    return 0 if result.success else 1
