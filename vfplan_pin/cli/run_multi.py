"""``vfplan run`` on a multi-arm scenario (``arms:``): every arm online in the same cycles.

Writes ``DIR/timed_trajectory.csv`` (``t`` and, per arm, ``<arm>.q_<joint>...``,
``<arm>.qd_<joint>...``, ``<arm>.qdd_<joint>...`` at the control rate [s, rad, rad/s,
rad/s^2]), ``DIR/obstacles.csv`` (as for one arm) and ``DIR/metrics.json`` (per-arm
status, time to goal and clearance to the scene, the arm-arm clearance, the cycle time of
all arms together and the missed cycles).  ``--html`` is not implemented for several arms
(exit 2, nothing written).
"""

from __future__ import annotations

import argparse
import io
from pathlib import Path

import numpy as np

from vfplan_pin.cli.run_files import goal_text, obstacles_csv
from vfplan_pin.errors import InputError

__all__ = ["cmd_run_multi", "multi_trajectory_csv"]


def multi_trajectory_csv(result) -> str:
    """``t`` then each arm's ``<arm>.q_<joint>..., <arm>.qd_<joint>..., <arm>.qdd_<joint>...`` per control time."""
    head = ["t"]
    cols = [result.times]
    for a in result.arms:
        head += [f"{a.name}.{d}_{j}" for d in ("q", "qd", "qdd") for j in a.joint_names]
        cols += [a.q, a.qd, a.qdd]
    buf = io.StringIO()
    buf.write(",".join(head) + "\n")
    np.savetxt(buf, np.column_stack(cols), delimiter=",", fmt="%.9g")
    return buf.getvalue()


def cmd_run_multi(args: argparse.Namespace, scenario, options, out: Path) -> int:
    """The multi-arm ``vfplan run``; exit 0 on success (every arm reached and held, nothing touched), 1 otherwise."""
    from vfplan_pin.io.multi_arm import build_multi_problem
    from vfplan_pin.io.output import metrics_json
    from vfplan_pin.io.result_dir import write_result_dir
    from vfplan_pin.methods.online_multi import run_online_multi

    if args.html:
        raise InputError("<command line>", "--html", "no --html with a multi-arm scenario (not implemented)")
    problem = build_multi_problem(scenario)
    result = run_online_multi(problem, options)
    metrics = {"scenario": scenario.name, **result.metrics()}
    write_result_dir(out, {"metrics.json": metrics_json(metrics),
                           "timed_trajectory.csv": multi_trajectory_csv(result),
                           "obstacles.csv": obstacles_csv(result)})
    if not args.quiet:
        cyc = metrics["cycle_time_us"]
        lines = [f"scenario   {scenario.name} ({len(problem.arms)} arms: "
                 + ", ".join(f"{n} {p.robot.name}" for n, p in zip(problem.names, problem.arms))
                 + f"; vf online at {options.rate_hz:g} Hz, {options.duration_s:g} s)",
                 f"status     {result.status}: {result.message}" + ("" if result.success else "  [not a success]")]
        for (name, m), arm in zip(metrics["arms"].items(), result.arms):
            lines.append(f"arm {name:<6} {m['status']}: "
                         + goal_text(m["time_to_goal_s"], m["at_goal_at_end"], m["final_error_m"], arm.tolerance_m)
                         + f"; clearance to the scene {m['min_clearance_m'] * 1e3:.1f} mm "
                         f"({' vs '.join(m['min_clearance_pair'])})")
        aa = metrics["arm_arm"]
        lines += [f"arm-arm    {aa['min_clearance_m'] * 1e3:.1f} mm minimum near "
                  f"t = {aa['min_clearance_time_s']:.2f} s "
                  f"({' vs '.join(aa['min_clearance_pair'])}); clearances are proven lower bounds over continuous "
                  f"time (exact Coal samples at {options.check_rate_hz:g} Hz, refined between them)",
                  f"cycle      {cyc['median']:.0f} us median, {cyc['p99']:.0f} us p99 (all arms), "
                  f"{metrics['missed_cycles']} of {metrics['cycles']} over the {1e6 / options.rate_hz:.0f} us period",
                  f"written    {out}/metrics.json, timed_trajectory.csv, obstacles.csv"]
        print("\n".join(lines))
    return 0 if result.success else 1
