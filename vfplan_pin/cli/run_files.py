"""The files of an online run (``vfplan run``): the command and the moving obstacles at the control rate."""

from __future__ import annotations

import io

import numpy as np

__all__ = ["trajectory_csv", "obstacles_csv"]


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
