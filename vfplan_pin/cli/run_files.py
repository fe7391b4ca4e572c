"""The files of an online run (``vfplan run``): the command and the moving obstacles at the control rate.

Also its summary lines about the goal and the clearance (one arm or several).
"""

from __future__ import annotations

import io

import numpy as np

__all__ = ["trajectory_csv", "obstacles_csv", "goal_text", "clearance_text"]


def trajectory_csv(joint_names, result) -> str:
    """The command at the control rate: ``t, q_<joint>..., qd_<joint>..., qdd_<joint>...`` [s, rad, rad/s, rad/s^2]."""
    buf = io.StringIO()
    head = ["t"] + [f"{d}_{j}" for d in ("q", "qd", "qdd") for j in joint_names]
    buf.write(",".join(head) + "\n")
    table = np.column_stack([result.times, result.q, result.qd, result.qdd])
    np.savetxt(buf, table, delimiter=",", fmt="%.9g")
    return buf.getvalue()


def obstacles_csv(result) -> str:
    """Each moving obstacle's pose at the control rate: ``t, name, x, y, z, qx, qy, qz, qw`` [s, m]."""
    lines = ["t,name,x,y,z,qx,qy,qz,qw"]
    for k, t in enumerate(result.times):
        for i, name in enumerate(result.obstacle_names):
            p = result.obstacle_poses[i, k]
            lines.append(f"{t:.6f},{name}," + ",".join(f"{x:.9g}" for x in p))
    return "\n".join(lines) + "\n"


def goal_text(time_to_goal_s: float | None, at_end: bool, final_error_m: float | None, tolerance_m: float) -> str:
    """``reached at 2.02 s and held (1.2 mm from it at the end)``, or plainly when it was not held."""
    err = "n/a" if final_error_m is None else f"{final_error_m * 1e3:.1f} mm"
    if time_to_goal_s is None:
        return f"not reached; at the end {err} from it"
    if at_end:
        return f"reached at {time_to_goal_s:.2f} s and held ({err} from it at the end)"
    return (f"reached at {time_to_goal_s:.2f} s, NOT HELD: pushed off or overshot, {err} from it at the end "
            f"(tolerance {tolerance_m * 1e3:g} mm)")


def clearance_text(metrics: dict, check_rate_hz: float) -> str:
    """The clearance line: the proven lower bound over the whole run and the least exact sample."""
    low, smp = metrics["min_clearance_m"], metrics["min_clearance_sampled_m"]
    mm = (lambda x: "n/a" if x is None else f"{x * 1e3:.1f} mm")  # noqa: E731
    if metrics.get("collision"):
        return (f"clearance  {mm(smp)} least (a contact was found), exact (Coal) in space-time at {check_rate_hz:g} Hz "
                f"and between the samples, self-collision included")
    return (f"clearance  {mm(low)} minimum over the whole run, continuous time (a proven lower bound; least exact "
            f"sample {mm(smp)}; {metrics['check_samples']} samples at {check_rate_hz:g} Hz and "
            f"{metrics['check_refined_samples']} between them), Coal, self-collision included")
