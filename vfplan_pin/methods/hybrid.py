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

from vfplan_pin.config import PlannerConfig
from vfplan_pin.engine.result import PlanResult, Status, Target
from vfplan_pin.engine.trace import Trace, result_from_trace
from vfplan_pin.methods.vf import VirtualForcePlanner
from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.model.ik import solve_ik
from vfplan_pin.model.obstacles import Obstacle
from vfplan_pin.model.paths import certify_path, densify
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


class HybridPlanner:
    """OMPL intermediate goals + the VF layer, with replanning when VF stalls.

    Args:
        robot, obstacles, allowed_contacts: The problem.
        config: Planner parameters; ``config.hybrid`` holds this method's own.
    """

    method = "hybrid"

    def __init__(self, robot: Robot, obstacles: Sequence[Obstacle], config: PlannerConfig | None = None,
                 allowed_contacts: Sequence[tuple[str, str]] = (), *, checker: CollisionChecker | None = None):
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
        self.vf = VirtualForcePlanner(robot, self.obstacles, vf_config, allowed_contacts, checker=checker)
        self.checker = self.vf.checker  # one collision checker for the VF layer, OMPL and the checks
        #: what the last plan did (for metrics)
        self.info: dict = {}

    def check_start(self, q, source: str = "<api>", key_path: str = "start") -> None:
        self.vf.check_start(q, source, key_path)

    def _new_info(self) -> dict:
        h = self.config.hybrid
        return {"global_planner": h.global_planner, "ompl_time_s": 0.0, "replans": 0, "intermediate_goals": 0,
                "ik_time_s": 0.0, "connections": 0, "ompl_segments": 0, "ompl_solves": 0, "ompl_iterations": 0,
                "ompl_budget_exhausted": 0, "ompl_time_cap_hits": 0,
                # the VF layer's own constants (HybridParams.k_att, .stiffness), reported as used
                "vf_layer_k_att_n": float(h.k_att), "vf_layer_stiffness_nm_per_rad": float(h.stiffness)}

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
                         seed=seed, allowed_contacts=self.allowed_contacts, margin=h.path_margin_m,
                         iterations=h.ompl_iterations, checker=self.checker)
        info = self.info
        info["ompl_time_s"] += gp.planning_time_s + gp.simplify_time_s
        info["ompl_solves"] += 1
        info["ompl_iterations"] += gp.iterations_used
        info["ompl_budget_exhausted"] += int(gp.budget_exhausted)
        info["ompl_time_cap_hits"] += int(gp.time_cap_hit)
        return gp

    def plan(self, start: np.ndarray, targets: Sequence[Target]) -> PlanResult:
        h = self.config.hybrid
        seed = self.config.seed
        t_start = time.perf_counter()
        q = np.array(start, float)
        self.vf.check_start(q)
        self.info = self._new_info()
        trace = self.vf.engine.new_trace()
        trace.start(q)
        reached = 0
        status, message = Status.REACHED, ""
        for ti, target in enumerate(targets):
            goal_q = self._goal(target, q, seed + 1000 * ti)
            if goal_q is None:
                status, message = Status.UNREACHABLE, f"no collision-free IK configuration for target {ti + 1}"
                break
            attempt = 0
            while True:
                gp = self._global(q, goal_q, seed + 7919 * attempt + 104729 * ti)
                if not gp.success:
                    status, message = Status.NO_PATH, f"global planner found no path to target {ti + 1}: {gp.message}"
                    break
                goals = cut_waypoints(gp.path, h.waypoint_spacing_rad)
                self.info["intermediate_goals"] += len(goals) - 1
                subs = [Target(position=tuple(self.robot.ee_position(w)), tolerance=h.waypoint_tolerance_m)
                        for w in goals[:-1]] + [target]
                # a colliding step is dropped: OMPL replans from the last free state
                out, _, trace = self.vf.run(q, subs, rests=list(goals), trace=trace, keep_colliding_step=False)
                q = out.q.copy()
                if out.status is Status.REACHED:
                    reached += 1
                    trace.target_steps.append(trace.steps)
                    break
                if out.status in (Status.STALLED, Status.COLLISION, Status.MAX_ITERATIONS):
                    if self._connect(q, goal_q, trace):
                        trace.target_steps.append(trace.steps)
                        q = goal_q.copy()
                        reached += 1
                        self.info["connections"] += 1
                        break
                    if attempt < h.max_replans:
                        attempt += 1
                        self.info["replans"] += 1
                        continue
                    # the VF layer is out of retries: follow a fresh global path as it is
                    gp = self._global(q, goal_q, seed + 7919 * (attempt + 1) + 104729 * ti)
                    if gp.success and self._follow(gp.path, trace, certified=True):
                        trace.target_steps.append(trace.steps)
                        q = goal_q.copy()
                        reached += 1
                        self.info["ompl_segments"] += 1
                        break
                status, message = out.status, f"target {ti + 1}: {out.status} (after {attempt} replans)"
                break
            if status is not Status.REACHED:
                break
        if status is Status.REACHED:
            message = (f"reached {reached} target(s) in {trace.steps} iterations, "
                       f"{self.info['intermediate_goals']} intermediate goals, {self.info['replans']} replans, "
                       f"{self.info['connections']} final connections, "
                       f"{self.info['ompl_segments']} followed OMPL paths")
        return self._result(trace, status, message, targets, reached, time.perf_counter() - t_start)

    def _result(self, trace: Trace, status: Status, message: str, targets: Sequence[Target], reached: int,
                compute_time_s: float) -> PlanResult:
        last = targets[min(reached, len(targets) - 1)]
        ee = trace.ee[-1] if len(trace.ee) == len(trace.path) else self.robot.ee_position(trace.path[-1])
        field = self.vf.field
        return result_from_trace(trace, self.checker, status=status, method=self.method, n_targets=len(targets),
                                 targets_reached=reached,
                                 final_error_m=float(np.linalg.norm(np.asarray(last.position) - ee)),
                                 message=message, carrier_joints=tuple(field.carrier_joints),
                                 carrier_names=tuple(field.carrier_names), compute_time_s=compute_time_s)

    def _connect(self, q: np.ndarray, goal_q: np.ndarray, trace: Trace) -> bool:
        """Append the straight joint segment to a goal configuration, if short and collision-free."""
        if float(np.linalg.norm(goal_q - q)) > self.config.hybrid.connect_rad:
            return False
        return self._follow(np.array([q, goal_q]), trace)

    def _follow(self, waypoints: np.ndarray, trace: Trace, certified: bool = False) -> bool:
        """Append a joint path followed as it is (densified to 0.01 rad), if every state of it is collision-free.

        ``certified``: the path passed :func:`~vfplan_pin.model.paths.certify_path` already (a global plan):
        it is not checked again.
        """
        seg = densify(np.asarray(waypoints, float))
        if not certified and certify_path(self.checker, seg):
            return False
        data = self.robot.model.createData()
        trace.follow(seg, np.array([self.robot.ee_position(x, data) for x in seg]))
        return True


class OmplOnlyPlanner(HybridPlanner):
    """The global planner alone (``--method ompl``): IK goals, RRTConnect, simplification, no VF.

    The path is the simplified OMPL path, densified to at most 0.01 rad between
    configurations (the resolution it was checked at); "iterations" are those
    configurations.
    """

    method = "ompl"

    def plan(self, start: np.ndarray, targets: Sequence[Target]) -> PlanResult:
        seed = self.config.seed
        t_start = time.perf_counter()
        q = np.array(start, float)
        self.vf.check_start(q)
        self.info = self._new_info()
        trace = self.vf.engine.new_trace()
        trace.start(q)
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
            self._follow(gp.path, trace, certified=True)  # plan_global certified it (every 0.01 rad)
            trace.target_steps.append(trace.steps)
            q = gp.path[-1].copy()
            reached += 1
        if status is Status.REACHED:
            message = f"reached {reached} target(s): {len(trace.path)} configurations at <= 0.01 rad"
        return self._result(trace, status, message, targets, reached, time.perf_counter() - t_start)
