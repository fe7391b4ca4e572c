"""The hybrid method (``--method hybrid``): OMPL plans globally, the VF layer refines the path.

The paper: "the virtual force based approach is a local method and will suffer
from the existence of local minima ... In task 2, the manipulator still needs a
pre-planned intermediate goal."  Here the whole pre-planned path comes from a
global planner, and the paper's field refines it:

1. **Goal configurations.**  Each Cartesian target becomes a collision-free
   joint configuration by damped least-squares IK with seeded restarts
   (:func:`vfplan_pin.model.ik.solve_ik`), the one nearest the current
   configuration; a joint-space goal is used as it is.
2. **The global path.**  OMPL (RRTConnect by default, any geometric planner by
   name) at MoveIt's motion resolution, simplified, then certified every
   0.01 rad, self-collision included (:func:`vfplan_pin.adapters.ompl.global_plan.plan_global`).
   With the same seed and budget it is exactly ``ompl``'s path; when it finds
   none, it is tried again with a new seed (:attr:`HybridParams.max_replans`).
3. **The VF layer.**  The certified path is bent away from the obstacles by
   the 3D-F2 field of eqs (10)-(14), through eqs (17)-(21), as an elastic band
   (:func:`vfplan_pin.engine.band.refine_band`).  The band replaces the path
   only where it is certified and provably no worse: no longer than 1.1x, not
   less smooth, clear by a margin the global path is not.  A certified global
   path, once in hand, is never discarded: the result is the band or the
   global path.

So ``hybrid`` solves every problem ``ompl`` solves with the same seed and
budget, and more where a new seed finds a path.  The result's ``info`` (a
:class:`HybridInfo`) reports what OMPL spent and what the layer did
(``vf_refined_fraction``, ``vf_kept_fraction``,
``vf_refined_clearance_at_least_m``, ``vf_global_clearance_below_m``, lengths).

The ``ompl`` method is the global path alone, for comparison.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from vfplan_pin.config import PlannerConfig
from vfplan_pin.engine.band import refine_band
from vfplan_pin.engine.result import PlanResult, Status, Target
from vfplan_pin.engine.trace import Trace, result_from_trace
from vfplan_pin.forces.ellipsoid_force import EllipsoidFieldForce
from vfplan_pin.methods.vf import VirtualForcePlanner
from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.model.fast_validity import fast_validity
from vfplan_pin.model.ik import solve_ik
from vfplan_pin.model.obstacles import Obstacle
from vfplan_pin.model.paths import certify_path, densify
from vfplan_pin.model.robot import Robot

__all__ = ["HybridPlanner", "OmplOnlyPlanner", "HybridInfo"]


@dataclass(frozen=True, kw_only=True)
class HybridInfo:
    """What a ``hybrid`` or ``ompl`` plan spent and did (its :attr:`PlanResult.info`).

    Attributes:
        global_planner: The OMPL planner's name.
        vf_layer: The VF layer ran (``hybrid``); ``False``: the global path alone (``ompl``).
        ompl_time_s: OMPL's planning and simplification wall time, every solve [s].
        ompl_solves: Global plans made; ``replans``: those made again with a new seed.
        ompl_iterations: Termination-condition polls used, every solve.
        ompl_budget_exhausted: Solves that used their whole iteration budget.
        ompl_time_cap_hits: Solves stopped by the wall-clock cap.
        ik_time_s: IK wall time [s].
        vf_time_s: The VF layer's wall time [s].
        vf_refined_fraction: Share of the global path's length the band replaced; ``vf_kept_fraction``: the rest.
        vf_refined_clearance_at_least_m: The clearance the band proved where it replaced the path [m].
        vf_global_clearance_below_m: The clearance the global path did not have there [m].
        global_length_rad, refined_length_rad: Joint-space lengths before and after the layer [rad].
        vf_band: The layer's parameters as used (:class:`~vfplan_pin.config.HybridParams`' ``band_*``).
    """

    global_planner: str
    vf_layer: bool = True
    ompl_time_s: float = 0.0
    ompl_solves: int = 0
    replans: int = 0
    ompl_iterations: int = 0
    ompl_budget_exhausted: int = 0
    ompl_time_cap_hits: int = 0
    ik_time_s: float = 0.0
    vf_time_s: float = 0.0
    vf_refined_fraction: float = 0.0
    vf_kept_fraction: float = 1.0
    vf_refined_clearance_at_least_m: float | None = None
    vf_global_clearance_below_m: float | None = None
    global_length_rad: float = 0.0
    refined_length_rad: float = 0.0
    vf_band: dict = dataclasses.field(default_factory=dict)

    def metrics(self) -> dict[str, Any]:
        """The fields as ``metrics.json`` keys."""
        return dataclasses.asdict(self)


class HybridPlanner:
    """OMPL's certified global path, refined by the VF layer (an elastic band in the 3D-F2 field).

    Args:
        robot, obstacles, allowed_contacts: The problem.
        config: Planner parameters; ``config.hybrid`` holds this method's own, ``config.field`` the field's.
        checker: The shared collision checker of this robot and scene (default: a new one).
        field: The VF layer's repulsive field's class (the paper's ellipsoids).
        method: The method's name, reported in results (default: the class's).
    """

    method = "hybrid"
    #: the VF layer refines the global path and a failed global plan is tried again (``ompl``: neither)
    refines = True

    def __init__(self, robot: Robot, obstacles: Sequence[Obstacle], config: PlannerConfig | None = None,
                 allowed_contacts: Sequence[tuple[str, str]] = (), *, checker: CollisionChecker | None = None,
                 field: type = EllipsoidFieldForce, method: str | None = None):
        self.robot = robot
        self.obstacles = list(obstacles)
        self.method = method or type(self).method
        self.config = config or PlannerConfig(method=self.method)
        self.allowed_contacts = tuple(allowed_contacts)
        # the VF layer's field and kinematics: the engine of a vf planner
        self.vf = VirtualForcePlanner(robot, self.obstacles, self.config, allowed_contacts, checker=checker,
                                      field=field, method=self.method)
        self.checker = self.vf.checker  # one collision checker for the VF layer, OMPL and the checks
        # the sphere filter of OMPL's checks and the certification: the robot's spheres fitted (or read from
        # their cache) and their kernels compiled now, before any clock
        fast_validity(self.checker)
        self._acc: dict = {}  # what the plan in progress spends (its HybridInfo at the end)

    def check_start(self, q, source: str = "<api>", key_path: str = "start") -> None:
        """Refuse a start the VF layer refuses (its planner's ``check_start``)."""
        self.vf.check_start(q, source, key_path)

    def _new_info(self) -> dict:
        h = self.config.hybrid
        acc = dataclasses.asdict(HybridInfo(global_planner=h.global_planner, vf_layer=self.refines))
        # the VF layer's own parameters (HybridParams.band_*), reported as used
        acc["vf_band"] = {"iterations": h.band_iterations, "spacing_rad": h.band_spacing_rad,
                          "contraction": h.band_contraction, "step_rad": h.band_step_rad, "er": h.band_er}
        return acc

    def _goal(self, target: Target, q_near: np.ndarray, seed: int) -> np.ndarray | None:
        """The goal configuration: the target's own (joint-space goal), else a collision-free IK solution."""
        if target.configuration is not None:
            qg = np.asarray(target.configuration, float)
            return qg if self.checker.clearance(qg).distance > 0.0 else None
        h = self.config.hybrid
        res = solve_ik(self.robot, target.position, self.checker, seed=seed, n_solutions=h.ik_solutions,
                       restarts=h.ik_restarts, tol=min(1e-4, 0.1 * target.tolerance), q_init=q_near,
                       margin=h.goal_margin_m)
        self._acc["ik_time_s"] += res.time_s
        return res.q

    def _global(self, q: np.ndarray, goal_q: np.ndarray, seed: int):
        """One certified global plan q -> goal_q; what OMPL spent is added to ``info``."""
        from vfplan_pin.adapters.ompl import plan_global

        h = self.config.hybrid
        gp = plan_global(self.robot, self.obstacles, q, goal_q, planner=h.global_planner, time_limit=h.time_limit_s,
                         seed=seed, allowed_contacts=self.allowed_contacts, margin=h.path_margin_m,
                         iterations=h.ompl_iterations, checker=self.checker)
        info = self._acc
        info["ompl_time_s"] += gp.planning_time_s + gp.simplify_time_s
        info["ompl_solves"] += 1
        info["ompl_iterations"] += gp.iterations_used
        info["ompl_budget_exhausted"] += int(gp.budget_exhausted)
        info["ompl_time_cap_hits"] += int(gp.time_cap_hit)
        return gp

    def _refine(self, path: np.ndarray) -> np.ndarray:
        """The VF layer: the band where it is provably no worse, the global path elsewhere."""
        h = self.config.hybrid
        t0 = time.perf_counter()
        out, rep = refine_band(self.vf.engine, path, iterations=h.band_iterations, spacing=h.band_spacing_rad,
                               contraction=h.band_contraction, step_rad=h.band_step_rad, er=h.band_er)
        info = self._acc
        info["vf_time_s"] += time.perf_counter() - t0
        info["global_length_rad"] += rep.length_before_rad
        info["refined_length_rad"] += rep.length_after_rad
        self._refined_len += rep.refined_length_fraction * rep.length_before_rad
        if rep.margin_after_m:
            m = min(rep.margin_after_m)
            prev = info["vf_refined_clearance_at_least_m"]
            info["vf_refined_clearance_at_least_m"] = m if prev is None else min(prev, m)
            info["vf_global_clearance_below_m"] = info["vf_refined_clearance_at_least_m"]
        return out

    def plan(self, start: np.ndarray, targets: Sequence[Target]) -> PlanResult:
        """OMPL's certified path from ``start`` [rad] through ``targets``, then the VF refinement."""
        h = self.config.hybrid
        seed = self.config.seed
        t_start = time.perf_counter()
        q = np.array(start, float)
        self.vf.check_start(q)
        self._acc = self._new_info()
        self._refined_len = 0.0
        trace = self.vf.engine.new_trace()
        trace.start(q)
        reached, status, message = 0, Status.REACHED, ""
        for ti, target in enumerate(targets):
            goal_q = self._goal(target, q, seed + 1000 * ti)
            if goal_q is None:
                status, message = Status.UNREACHABLE, f"no collision-free IK configuration for target {ti + 1}"
                break
            gp = self._global(q, goal_q, seed + 104729 * ti)  # ompl's seed: the same path
            attempt = 0
            while not gp.success and self.refines and attempt < h.max_replans:
                attempt += 1
                self._acc["replans"] += 1
                gp = self._global(q, goal_q, seed + 7919 * attempt + 104729 * ti)
            if not gp.success:
                status, message = Status.NO_PATH, f"global planner found no path to target {ti + 1}: {gp.message}"
                break
            path = self._refine(gp.path) if self.refines and h.band_iterations > 0 else gp.path
            self._follow(path, trace, certified=True)  # certified: plan_global's, or the band's
            trace.target_steps.append(trace.steps)
            q = gp.path[-1].copy()
            reached += 1
        acc = self._acc
        g = acc["global_length_rad"]
        acc["vf_refined_fraction"] = self._refined_len / g if g > 0 else 0.0
        acc["vf_kept_fraction"] = 1.0 - acc["vf_refined_fraction"]
        if status is Status.REACHED and self.refines:
            message = (f"reached {reached} target(s): {acc['vf_refined_fraction'] * 100:.0f} % of the global "
                       f"path refined by the VF layer ({g:.2f} -> {acc['refined_length_rad']:.2f} rad)")
        elif status is Status.REACHED:
            message = f"reached {reached} target(s): {len(trace.path)} configurations at <= 0.01 rad"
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
                                 carrier_names=tuple(field.carrier_names), compute_time_s=compute_time_s,
                                 info=HybridInfo(**self._acc))

    def _follow(self, waypoints: np.ndarray, trace: Trace, certified: bool = False) -> bool:
        """Append a joint path followed as it is (densified to 0.01 rad), if every state of it is collision-free.

        ``certified``: the path passed :func:`~vfplan_pin.model.paths.certify_path` already (a global plan):
        it is not checked again.
        """
        seg = densify(np.asarray(waypoints, float))
        if not certified and certify_path(self.checker, seg, spheres=True):
            return False
        data = self.robot.model.createData()
        trace.follow(seg, np.array([self.robot.ee_position(x, data) for x in seg]))
        return True


class OmplOnlyPlanner(HybridPlanner):
    """The global planner alone (``--method ompl``): IK goals, RRTConnect, simplification, certification, no VF.

    The path is the certified OMPL path, densified to at most 0.01 rad between
    configurations (the resolution it was certified at); "iterations" are those
    configurations.  No retry with a new seed: one global plan per target.
    """

    method = "ompl"
    refines = False
