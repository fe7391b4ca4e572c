"""The hybrid method (``--method hybrid``): OMPL finds intermediate goals, the VF layer drives.

The paper: "the virtual force based approach is a local method and will suffer
from the existence of local minima ... In task 2, the manipulator still needs a
pre-planned intermediate goal."  Here that goal comes from a global planner:

1. **Goal configurations.**  Each Cartesian target becomes a collision-free
   joint configuration by damped least-squares IK with seeded restarts
   (:func:`vfplan_pin.ik.solve_ik`), the one nearest the current configuration.
2. **The global path.**  OMPL (RRTConnect by default, any geometric planner by
   name) in joint space with Coal validity checking, simplified with OMPL's
   PathSimplifier and checked densely with Coal (:func:`vfplan_pin.ompl.plan_global`).
3. **Intermediate goals.**  The simplified path is cut into sparse
   intermediate goals, one every :attr:`HybridParams.waypoint_spacing_rad` of
   joint-space path length (measured choice: see :data:`WAYPOINT_SPACING_RAD`).
   The VF layer drives from one to the next, pulling the end-effector to each
   goal's position, with the joint springs' rest position moved to that goal's
   configuration.
4. **Recovery.**  When the VF layer stalls (a local minimum) or its next state
   would collide (that state is dropped), OMPL plans again from the current
   state; at most :attr:`HybridParams.max_replans` times.  Within
   :attr:`HybridParams.connect_rad` of the goal configuration a stalled layer
   finishes along the straight, densely checked segment; when the retries are
   spent, a fresh global path is followed as it is.  The metrics count each
   (``replans``, ``connections``, ``ompl_segments``).

The ``ompl`` method is the global planner alone (RRTConnect plus
simplification, no VF), for comparison.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence

import numpy as np

from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.config import HybridParams, PlannerConfig
from vfplan_pin.model.ik import solve_ik
from vfplan_pin.model.obstacles import Obstacle
from vfplan_pin.methods.vf import VirtualForcePlanner
from vfplan_pin.engine.result import PlanResult, Status, Target
from vfplan_pin.model.robot import Robot

__all__ = ["HybridPlanner", "OmplOnlyPlanner", "cut_waypoints"]


def cut_waypoints(path: np.ndarray, spacing: float) -> np.ndarray:
    """Sparse intermediate goals along a joint path: one per ``spacing`` [rad] of length.

    The goals are evenly spaced by arc length along the path's straight
    joint-space segments (which the global planner checked densely), so each
    lies on the checked path; the start is dropped and the final configuration
    kept.
    """
    path = np.asarray(path, float)
    if len(path) < 2:
        return path[-1:].copy()
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    total = float(s[-1])
    n = max(1, int(math.ceil(total / spacing - 1e-9)))
    out = []
    for k in range(1, n + 1):
        sk = total * k / n
        i = min(int(np.searchsorted(s, sk, side="right")) - 1, len(seg) - 1)
        t = 0.0 if seg[i] <= 0 else (sk - s[i]) / seg[i]
        out.append(path[i] + min(max(t, 0.0), 1.0) * (path[i + 1] - path[i]))
    out[-1] = path[-1].copy()
    return np.array(out)


def _concat(parts: list[PlanResult], method: str, status: Status, message: str, n_targets: int,
            targets_reached: int, extra_time: float, target_parts: list[int] | None = None) -> PlanResult:
    """One result from consecutive VF runs (each starts where the previous one ended).

    ``target_parts``: indices of the parts that ended on a real target (not an
    intermediate goal); their last steps are the result's ``target_steps``.
    """
    first = parts[0]
    path = [first.path]
    ee = [first.ee_path]
    clr = [first.clearance_m]
    body = [first.body_clearance_m]
    for p in parts[1:]:
        path.append(p.path[1:])
        ee.append(p.ee_path[1:])
        clr.append(p.clearance_m[1:])
        body.append(p.body_clearance_m[1:])
    cat = lambda name: np.concatenate([getattr(p, name) for p in parts])  # noqa: E731
    iters = sum(p.iterations for p in parts)
    steps: list[int] = []
    base = 0
    for i, p in enumerate(parts):
        base += p.iterations
        if target_parts is None:
            steps.extend(base - p.iterations + s for s in p.target_steps)
        elif i in target_parts:
            steps.append(base)
    last = parts[-1]
    collision_step = None
    if last.collision_step is not None:
        collision_step = iters
    return PlanResult(
        status=status, path=np.vstack(path), ee_path=np.vstack(ee), iterations=iters,
        targets_reached=targets_reached, n_targets=n_targets,
        compute_time_s=sum(p.compute_time_s for p in parts) + extra_time,
        step_times_s=cat("step_times_s"), final_error_m=last.final_error_m, clearance_m=np.concatenate(clr),
        collision_step=collision_step, attraction_n=cat("attraction_n"), repulsion_n=cat("repulsion_n"),
        er=cat("er"), ellipsoid_force_n=np.vstack([p.ellipsoid_force_n for p in parts]),
        ellipsoid_min_cx=np.vstack([p.ellipsoid_min_cx for p in parts]), target_steps=steps, method=method,
        message=message, check_time_s=sum(p.check_time_s for p in parts), body_clearance_m=np.vstack(body),
        body_joints=first.body_joints, body_names=first.body_names, carrier_joints=first.carrier_joints,
        carrier_names=first.carrier_names)


class HybridPlanner:
    """OMPL intermediate goals + the VF layer, with replanning when VF stalls.

    Args:
        robot, obstacles, allowed_contacts: The problem.
        config: Planner parameters; ``config.hybrid`` holds this method's own.
    """

    method = "hybrid"

    def __init__(self, robot: Robot, obstacles: Sequence[Obstacle], config: PlannerConfig | None = None,
                 allowed_contacts: Sequence[tuple[str, str]] = ()):
        self.robot = robot
        self.obstacles = list(obstacles)
        self.config = config or PlannerConfig(method="hybrid")
        self.allowed_contacts = tuple(allowed_contacts)
        h = self.config.hybrid
        n = robot.nq
        vf_config = self.config.replace(
            method="vf",
            attraction=dataclasses.replace(self.config.attraction, k_att=h.k_att),
            dynamics=dataclasses.replace(self.config.dynamics, stiffness=tuple([h.stiffness] * n)),
        )
        self.vf = VirtualForcePlanner(robot, self.obstacles, vf_config, allowed_contacts)
        self.checker = CollisionChecker(robot, self.obstacles, allowed_contacts)
        #: what the last plan did (for metrics)
        self.info: dict = {}

    def check_start(self, q, source: str = "<api>", key_path: str = "start") -> None:
        self.vf.check_start(q, source, key_path)

    def _new_info(self) -> dict:
        return {"global_planner": self.config.hybrid.global_planner, "ompl_time_s": 0.0, "replans": 0,
                "intermediate_goals": 0, "ik_time_s": 0.0, "connections": 0, "ompl_segments": 0}

    def _goal(self, target: Target, q_near: np.ndarray, seed: int) -> np.ndarray | None:
        """The goal configuration: the target's own (joint-space goal), else a collision-free IK solution."""
        if target.configuration is not None:
            qg = np.asarray(target.configuration, float)
            return qg if self.checker.clearance(qg).distance > 0.0 else None
        h = self.config.hybrid
        res = solve_ik(self.robot, target.position, self.checker, seed=seed, n_solutions=h.ik_solutions,
                       restarts=h.ik_restarts, tol=min(1e-4, 0.1 * target.tolerance), q_init=q_near,
                       margin=h.goal_margin_m)
        self.info["ik_time_s"] = self.info.get("ik_time_s", 0.0) + res.time_s
        return res.q

    def _global(self, q: np.ndarray, goal_q: np.ndarray, seed: int):
        """One dense-checked global plan q -> goal_q; its OMPL time is added to ``info``."""
        from vfplan_pin.adapters.ompl import plan_global

        h = self.config.hybrid
        gp = plan_global(self.robot, self.obstacles, q, goal_q, planner=h.global_planner, time_limit=h.time_limit_s,
                         seed=seed, allowed_contacts=self.allowed_contacts, margin=h.path_margin_m)
        self.info["ompl_time_s"] += gp.planning_time_s + gp.simplify_time_s
        return gp

    def plan(self, start: np.ndarray, targets: Sequence[Target]) -> PlanResult:
        h = self.config.hybrid
        seed = self.config.seed
        q = np.array(start, float)
        self.vf.check_start(q)
        self.info = self._new_info()
        parts: list[PlanResult] = []
        target_parts: list[int] = []
        reached = 0
        extra = 0.0
        status, message = Status.REACHED, ""
        for ti, target in enumerate(targets):
            t0 = time.perf_counter()
            goal_q = self._goal(target, q, seed + 1000 * ti)
            extra += time.perf_counter() - t0
            if goal_q is None:
                status, message = Status.UNREACHABLE, f"no collision-free IK configuration for target {ti + 1}"
                break
            attempt = 0
            while True:
                t0 = time.perf_counter()
                gp = self._global(q, goal_q, seed + 7919 * attempt + 104729 * ti)
                extra += time.perf_counter() - t0
                if not gp.success:
                    status, message = Status.NO_PATH, f"global planner found no path to target {ti + 1}: {gp.message}"
                    break
                goals = cut_waypoints(gp.path, h.waypoint_spacing_rad)
                self.info["intermediate_goals"] += len(goals) - 1
                subs = [Target(position=tuple(self.robot.ee_position(w)), tolerance=h.waypoint_tolerance_m)
                        for w in goals[:-1]] + [target]
                res = self.vf.plan(q, subs, rests=list(goals))
                if res.status is Status.COLLISION:
                    # keep the collision-free part; the colliding state is dropped and OMPL replans from before it
                    res = _truncate(res, res.iterations - 1)
                parts.append(res)
                q = res.path[-1].copy()
                if res.status is Status.REACHED:
                    reached += 1
                    target_parts.append(len(parts) - 1)
                    break
                if res.status in (Status.STALLED, Status.COLLISION, Status.MAX_ITERATIONS):
                    t0 = time.perf_counter()
                    link = self._connect(q, goal_q, target)
                    extra += time.perf_counter() - t0
                    if link is not None:
                        parts.append(link)
                        target_parts.append(len(parts) - 1)
                        q = goal_q.copy()
                        reached += 1
                        self.info["connections"] += 1
                        break
                    if attempt < h.max_replans:
                        attempt += 1
                        self.info["replans"] += 1
                        continue
                    # the VF layer is out of retries: follow a fresh global path as it is
                    t0 = time.perf_counter()
                    gp = self._global(q, goal_q, seed + 7919 * (attempt + 1) + 104729 * ti)
                    extra += time.perf_counter() - t0
                    link = self._follow(gp.path, target) if gp.success else None
                    if link is not None:
                        parts.append(link)
                        target_parts.append(len(parts) - 1)
                        q = goal_q.copy()
                        reached += 1
                        self.info["ompl_segments"] += 1
                        break
                status, message = res.status, f"target {ti + 1}: {res.message} (after {attempt} replans)"
                break
            if status is not Status.REACHED:
                break
        if not parts:  # nothing ran: a zero-length result at the start
            res = self.vf.plan(q, [Target(position=tuple(self.robot.ee_position(q)), tolerance=1.0)])
            parts.append(dataclasses.replace(res, target_steps=[]))
        if status is Status.REACHED:
            message = (f"reached {reached} target(s) in {sum(p.iterations for p in parts)} iterations, "
                       f"{self.info['intermediate_goals']} intermediate goals, {self.info['replans']} replans, "
                       f"{self.info['connections']} final connections, {self.info['ompl_segments']} followed OMPL paths")
        return _concat(parts, "hybrid", status, message, len(targets), reached, extra, target_parts)

    def _connect(self, q: np.ndarray, goal_q: np.ndarray, target: Target) -> PlanResult | None:
        """The straight joint segment to a goal configuration, if short and collision-free (dense Coal check)."""
        if float(np.linalg.norm(goal_q - q)) > self.config.hybrid.connect_rad:
            return None
        return self._follow(np.array([q, goal_q]), target)

    def _follow(self, waypoints: np.ndarray, target: Target) -> PlanResult | None:
        """A joint path followed as it is (densified to 0.01 rad), if the dense Coal check passes."""
        from vfplan_pin.model.covers import joint_link_name
        from vfplan_pin.model.paths import densify

        seg = densify(np.asarray(waypoints, float))
        clr, body = self.checker.path_distances(seg)
        if not np.all(clr > 0.0):
            return None
        ee = np.array([self.robot.ee_position(x) for x in seg])
        n = len(seg) - 1
        nc = len(self.vf.field.carrier_joints)
        return PlanResult(
            status=Status.REACHED, path=seg, ee_path=ee, iterations=n, targets_reached=1, n_targets=1,
            compute_time_s=0.0, step_times_s=np.zeros(n), final_error_m=float(np.linalg.norm(ee[-1] - target.position)),
            clearance_m=clr, target_steps=[n], method="hybrid", body_clearance_m=body,
            body_joints=self.checker.body_joints,
            body_names=tuple(joint_link_name(self.robot, j) for j in self.checker.body_joints),
            carrier_joints=self.vf.field.carrier_joints, carrier_names=self.vf.field.carrier_names,
            ellipsoid_force_n=np.zeros((n, nc)), ellipsoid_min_cx=np.full((n, nc), np.inf),
            attraction_n=np.zeros(n), repulsion_n=np.zeros(n), er=np.zeros(n))


def _truncate(res: PlanResult, n: int) -> PlanResult:
    """The first ``n`` iterations of a result (states 0..n)."""
    n = max(0, min(n, res.iterations))
    return dataclasses.replace(
        res, path=res.path[: n + 1], ee_path=res.ee_path[: n + 1], iterations=n, clearance_m=res.clearance_m[: n + 1],
        body_clearance_m=res.body_clearance_m[: n + 1], step_times_s=res.step_times_s[:n],
        attraction_n=res.attraction_n[:n], repulsion_n=res.repulsion_n[:n], er=res.er[:n],
        ellipsoid_force_n=res.ellipsoid_force_n[:n], ellipsoid_min_cx=res.ellipsoid_min_cx[:n],
        target_steps=[t for t in res.target_steps if t <= n], collision_step=None,
        targets_reached=len([t for t in res.target_steps if t <= n]))


class OmplOnlyPlanner(HybridPlanner):
    """The global planner alone (``--method ompl``): IK goals, RRTConnect, simplification, no VF.

    The path is the simplified OMPL path, densified to at most 0.01 rad between
    configurations (the resolution it was checked at); "iterations" are those
    configurations.
    """

    method = "ompl"

    def plan(self, start: np.ndarray, targets: Sequence[Target]) -> PlanResult:
        seed = self.config.seed
        q = np.array(start, float)
        self.vf.check_start(q)
        self.info = self._new_info()
        t_start = time.perf_counter()
        waypoints = [q[None, :]]
        steps: list[int] = []
        reached, status, message = 0, Status.REACHED, ""
        for ti, target in enumerate(targets):
            goal_q = self._goal(target, q, seed + 1000 * ti)
            if goal_q is None:
                status, message = Status.UNREACHABLE, f"no collision-free IK configuration for target {ti + 1}"
                break
            gp = self._global(q, goal_q, seed + 104729 * ti)
            if not gp.success:
                status, message = Status.NO_PATH, f"global planner found no path to target {ti + 1}: {gp.message}"
                break
            waypoints.append(gp.path[1:])
            steps.append(sum(len(w) for w in waypoints) - 1)
            q = gp.path[-1].copy()
            reached += 1
        compute = time.perf_counter() - t_start
        path = np.vstack(waypoints)
        if len(path) == 1:
            path = np.vstack([path, path])
        res = self._follow(path, targets[min(reached, len(targets) - 1)])
        if res is None:  # cannot happen for dense-checked OMPL paths; never claim a colliding path
            raise RuntimeError("an OMPL path failed the dense Coal re-check")
        if status is Status.REACHED:
            message = f"reached {reached} target(s): {len(res.path)} configurations at <= 0.01 rad"
        return dataclasses.replace(res, status=status, targets_reached=reached, n_targets=len(targets),
                                   compute_time_s=compute, method="ompl", message=message,
                                   target_steps=[] if not steps else _dense_steps(path, steps))


def _dense_steps(path: np.ndarray, steps: list[int]) -> list[int]:
    """Indices in ``densify(path)`` of the given waypoint indices of ``path``."""
    from vfplan_pin.model.paths import densify

    out, base = [], 0
    for i in range(len(path) - 1):
        base += len(densify(path[i: i + 2])) - 1
        if i + 1 in steps:
            out.append(base)
    return out
