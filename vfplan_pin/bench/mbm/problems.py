"""MotionBenchMaker problems for the bench: one problem built from the data, and the independent re-check."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from vfplan_pin.bench.mbm.settings import GOAL_TOLERANCE, RESOLUTION

__all__ = ["load_mbm_problem", "recheck"]

# ----------------------------------------------------------------------
# one problem
def load_mbm_problem(robot_name: str, family: str, index: int, data_dir: str | None = None):
    """``(Problem, goal, validity)`` of one MotionBenchMaker problem, built without any file of ours.

    ``validity`` is ``{"valid", "reason", "start_clearance_m", "goal_clearance_m"}``
    (exact Coal, robot against the scene).
    """
    from vfplan_pin.engine.problem import Problem
    from vfplan_pin.io.moveit import import_moveit, mbm_robot, problem_archive
    from vfplan_pin.io.scenario import parse_scenario
    from vfplan_pin.model.collision import CollisionChecker
    from vfplan_pin.model.obstacles import build_obstacle

    robot = mbm_robot(robot_name, data_dir)
    arch = problem_archive(robot_name, data_dir)
    scene, request, sname, rname = arch.problem(family, index)
    mapping = import_moveit(scene, request, robot, name=f"{family}_{robot_name}_{index:04d}",
                            scene_source=sname, request_source=rname)
    sc = parse_scenario(mapping, source=sname)
    obstacles = [build_obstacle(spec, sname, f"obstacles[{i}]") for i, spec in enumerate(sc.obstacles)]
    start = np.asarray(sc.start, float)
    goal = np.asarray(sc.targets[0].configuration, float)
    targets = tuple(dataclasses.replace(t, position=tuple(robot.ee_position(np.asarray(t.configuration))))
                    for t in sc.targets)
    sc = dataclasses.replace(sc, targets=targets)
    # the planners' shared checker, and the bench's own, built separately for the independent re-check
    problem = Problem(scenario=sc, robot=robot, obstacles=obstacles, start=start, targets=targets,
                      checker=CollisionChecker(robot, obstacles), planner=sc.planner, name=sc.name, source=sname)
    chk = CollisionChecker(robot, obstacles)
    cs, cg = chk.clearance(start), chk.clearance(goal)
    reasons = []
    for what, q, c in (("start", start, cs), ("goal", goal, cg)):
        if not robot.within_limits(q):
            j = int(np.argmax((q < robot.lower - 1e-9) | (q > robot.upper + 1e-9)))
            reasons.append(f"{what} outside the limits of {robot.joint_names[j]}")
        if not c.distance > 0.0:
            kind = "self-collision" if c.self_collision else "collision"
            reasons.append(f"{what} in {kind}: {c.link} with {c.obstacle}, {max(-c.distance, 0) * 1000:.1f} mm")
    validity = {"valid": not reasons, "reason": "; ".join(reasons) or None,
                "start_clearance_m": _f(cs.distance), "goal_clearance_m": _f(cg.distance)}
    return problem, goal, validity, chk


def _f(x) -> float | None:
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def recheck(robot, checker, path: np.ndarray, goal: np.ndarray) -> dict:
    """Our own verdict on a path, with the bench's own checker (not the planner's).

    Boolean: every configuration of the path densified to <= :data:`RESOLUTION`
    rad is tested through the broad phase, self-collision included
    (:func:`~vfplan_pin.model.paths.certify_path`), and the joint limits; the
    path must end within :data:`~vfplan_pin.bench.mbm.settings.GOAL_TOLERANCE` of the goal.  For the report
    only, the exact minimum clearance of the densified path of a path that
    passes (distances, not timed).
    """
    from vfplan_pin.model.paths import certify_path, densify, path_length

    path = np.asarray(path, float)
    if path.ndim != 2 or len(path) == 0 or path.shape[1] != robot.nq or not np.all(np.isfinite(path)):
        return {"collision_free": False, "within_limits": False, "at_goal": False, "goal_error_rad": None,
                "min_clearance_m": None, "jerk": None, "duration_s": None, "joint_length_rad": None,
                "cartesian_length_m": None, "checked": 0}
    dense = densify(path, RESOLUTION)
    inside = bool(np.all((dense >= robot.lower - 1e-9) & (dense <= robot.upper + 1e-9)))
    free = not certify_path(checker, dense, RESOLUTION, stop_at_first=True, spheres=False)  # Coal alone: independent
    clr = float(np.min(checker.path_distances(dense).overall)) if free else None
    jerk = duration = None
    if free:  # for the report only: smoothness and the timed duration of a path that passes
        from vfplan_pin.adapters.timing import TimingLimits, time_path
        from vfplan_pin.model.paths import summed_squared_jerk

        jerk = summed_squared_jerk(path)
        if len(path) > 1 and float(np.max(np.ptp(path, axis=0))) > 0.0:
            duration = float(time_path(path, TimingLimits.for_robot(robot)).duration_s)
    data = robot.model.createData()
    ee = np.array([robot.ee_position(q, data) for q in dense])
    err = float(np.max(np.abs(path[-1] - goal)))
    return {
        "collision_free": free,
        "within_limits": inside,
        "at_goal": err <= GOAL_TOLERANCE + 1e-12,
        "goal_error_rad": err,
        "min_clearance_m": _f(clr),
        "jerk": _f(jerk),
        "duration_s": _f(duration),
        "joint_length_rad": path_length(path),
        "cartesian_length_m": float(np.sum(np.linalg.norm(np.diff(ee, axis=0), axis=1))) if len(ee) > 1 else 0.0,
        "checked": int(len(dense)),
    }

