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
from vfplan_pin.config import DEFAULT_PROFILE, ER_MODE_NAMES, PROFILES, QP_SOLVER_NAMES, OnlineOptions
from vfplan_pin.errors import ConfigError, InputError
from vfplan_pin.io.result_dir import check_result_dir, out_path_arg, write_result_dir

__all__ = ["add_parser", "cmd_run", "trajectory_csv", "obstacles_csv", "RUN_FLAGS", "goal_text", "clearance_text"]

#: ``vfplan run``'s flags, by the :class:`~vfplan_pin.config.OnlineOptions` field they set.
RUN_FLAGS = {"rate_hz": ("rate", "--rate"), "duration_s": ("duration", "--duration"),
             "predict_s": ("predict", "--predict"), "extrapolate_s": ("extrapolate", "--extrapolate"),
             "check_rate_hz": ("check_rate", "--check-rate"), "replan_stall_s": ("replan_stall", "--replan-stall"),
             "time_scale": ("time_scale", "--time-scale"), "velocity_scale": ("velocity_scale", "--velocity-scale"),
             "acceleration_scale": ("acceleration_scale", "--acceleration-scale"), "profile": ("profile", "--profile"),
             "safety": ("safety", "--safety"), "qp_solver": ("qp_solver", "--qp-solver"),
             "er_mode": ("er_mode", "--er-mode"), "moving_di_m": ("damper_di", "--damper-di"),
             "moving_ds_m": ("damper_ds", "--damper-ds"), "moving_xi_m_s": ("damper_xi", "--damper-xi"),
             "arms_in_field": ("arms_in_field", "--arms-in-field"),
             "static_in_field": ("static_in_field", "--static-in-field"),
             "static_k_f_n": ("static_kf", "--static-kf"), "joint_push_n_m": ("joint_push", "--joint-push"),
             "joint_push_band_rad": ("joint_push_band", "--joint-push-band")}


def _profile_default(name: str) -> str:
    """``(default: online P, paper Q)``: a profile field's default in each profile, for its help."""
    return "default: " + ", ".join(f"{p} {_word(v['online'][name])}" for p, v in PROFILES.items())


def _word(v: object) -> str:
    return ("on" if v else "off") if isinstance(v, bool) else f"{v:g}" if isinstance(v, float) else str(v)


def add_parser(sub) -> None:
    """Add ``run`` to the ``vfplan`` sub-command parsers."""
    pr = sub.add_parser("run", help="run a (moving) scenario online at the control rate; write DIR/metrics.json, "
                                    "DIR/timed_trajectory.csv, DIR/obstacles.csv")
    pr.add_argument("scenario", type=Path)
    pr.add_argument("--out", type=out_path_arg, default=None,
                    help="result folder (default results/<scenario name>-run/)")
    pr.add_argument("--profile", default=None, metavar="NAME",
                    help=f"the constants' profile: {', '.join(PROFILES)} (default {DEFAULT_PROFILE}: the "
                         "configuration the benchmarks measured best; paper: the paper's field constants, Kf 100 N, "
                         "Katt 200 N, and no safety layer); a scenario's planner: and online: keys override it")
    pr.add_argument("--safety", action=argparse.BooleanOptionalAction, default=None,
                    help="project each cycle's velocity onto the safety layer's dampers (moving and "
                         "static obstacles, the arm itself, other arms) and joint limits by one QP "
                         f"({_profile_default('safety')})")
    pr.add_argument("--qp-solver", default=None, metavar="NAME",
                    help=f"the safety layer's QP solver: {', '.join(QP_SOLVER_NAMES)} (default daqp)")
    pr.add_argument("--er-mode", default=None, metavar="MODE",
                    help=f"Er of eq (10) among moving obstacles: {', '.join(ER_MODE_NAMES)} (approach: the speed "
                         f"towards the obstacle, 0 when receding; magnitude: |v_rel|; paper: the end-effector's "
                         f"speed; {_profile_default('er_mode')})")
    pr.add_argument("--damper-di", type=float, default=None, metavar="M",
                    help="the safety layer's influence distance d_i for moving obstacles and other arms [m] "
                         "(default 0.3)")
    pr.add_argument("--damper-ds", type=float, default=None, metavar="M",
                    help="its stopping distance d_s [m] (default 0.05)")
    pr.add_argument("--damper-xi", type=float, default=None, metavar="M_S",
                    help="its gain xi: the approach speed allowed at d_i [m/s] (default 1)")
    pr.add_argument("--arms-in-field", action=argparse.BooleanOptionalAction, default=None,
                    help="several arms: each arm's covers are also obstacles of the other arms' fields (off: "
                         "the safety layer's arm-to-arm dampers alone keep them apart; "
                         f"{_profile_default('arms_in_field')}; always on without the safety layer)")
    pr.add_argument("--static-in-field", action=argparse.BooleanOptionalAction, default=None,
                    help="the static obstacles push in the field (off: the safety layer's static dampers alone keep "
                         f"the arm off them; {_profile_default('static_in_field')}; always on without the safety "
                         "layer)")
    pr.add_argument("--static-kf", type=float, default=None, metavar="N",
                    help="Kf of eq (12) for the static obstacles [N], the moving ones keeping the field's Kf "
                         f"(0: that Kf for all; {_profile_default('static_k_f_n')})")
    pr.add_argument("--joint-push", type=float, default=None, metavar="NM",
                    help="push a joint near a position limit away from it, in the end effector's null space, "
                         f"with up to NM [N m] at the limit (0: none; {_profile_default('joint_push_n_m')})")
    pr.add_argument("--joint-push-band", type=float, default=None, metavar="RAD",
                    help="where the joint push acts, from each limit [rad] (default 0.3)")
    pr.add_argument("--rate", type=float, default=None, help="control rate [Hz] (default 250)")
    pr.add_argument("--duration", type=float, default=None, help="simulated time [s] (default 10)")
    pr.add_argument("--predict", type=float, default=None, metavar="S",
                    help="let the field also see each moving obstacle S seconds ahead (default 0: only now)")
    pr.add_argument("--extrapolate", type=float, default=None, metavar="S",
                    help="let the field also see each moving obstacle where its present velocity takes it in S "
                         f"seconds (a sensor's constant-velocity guess; {_profile_default('extrapolate_s')})")
    pr.add_argument("--replan-stall", type=float, default=None, metavar="S",
                    help="plan globally (OMPL) from the current state when the arm has not come 1 cm closer for "
                         "S seconds (default 0: never)")
    pr.add_argument("--check-rate", type=float, default=None,
                    help="rate of the space-time Coal check [Hz], a multiple of --rate (default 1000)")
    pr.add_argument("--time-scale", type=float, default=None,
                    help=f"seconds of eq (15)'s pseudo-time per real second ({_profile_default('time_scale')})")
    pr.add_argument("--velocity-scale", type=float, default=None, help="fraction of the velocity limits, (0, 1]")
    pr.add_argument("--acceleration-scale", type=float, default=None,
                    help="fraction of the acceleration and jerk limits, (0, 1]")
    pr.add_argument("--html", action="store_true", help="also write DIR/report.html (the replay, in sync)")
    pr.add_argument("--quiet", action="store_true", help="print nothing but errors")
    pr.set_defaults(func=cmd_run)


def _options(args: argparse.Namespace, scenario=None) -> OnlineOptions:
    """Build the run's :class:`~vfplan_pin.config.OnlineOptions` from the scenario and the flags.

    The profile (``--profile``, else the scenario's ``online.profile``, else the default) supplies
    every field that neither the scenario's ``online:`` nor a flag sets.
    """
    fields = {} if scenario is None else {k: getattr(scenario.online, k) for k in scenario.online_keys}
    return options_from_flags(OnlineOptions, args, RUN_FLAGS, fields=fields)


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
    options = _options(args, scenario)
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
            f"{options.duration_s:g} s" + (f", predicting {options.predict_s:g} s" if options.predict_s else "")
            + f"; profile {options.profile}, safety layer {'on' if options.safety else 'off'}, Er {options.er_mode}"
            + (f", extrapolating {options.extrapolate_s:g} s" if options.extrapolate_s else "") + ")",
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
