"""Global planning with any geometric OMPL planner, simplified, and never a path that fails the dense check."""

from __future__ import annotations

import math
import numbers
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from ompl import base as ob
from ompl import geometric as og

from vfplan_pin.adapters.ompl.space import (
    BATCHED_MOTION_PLANNERS,
    VALIDITY_MODES,
    CoalValidityChecker,
    array_to_state,
    ompl_planner,
    path_to_array,
    seed_ompl,
    space_information,
)
from vfplan_pin.engine.result import Status
from vfplan_pin.errors import ConfigError
from vfplan_pin.io.ompl_names import global_planner_problem
from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.model.obstacles import Obstacle
from vfplan_pin.model.paths import CHECK_RESOLUTION, certify_path, check_path, moveit_resolution, path_length
from vfplan_pin.model.robot import Robot

__all__ = ["GlobalPlan", "plan_global"]


@dataclass
class GlobalPlan:
    """The outcome of :func:`plan_global`.

    Attributes:
        status: :attr:`Status.REACHED <vfplan_pin.engine.result.Status.REACHED>`: a
            dense-checked, collision-free path to the goal (OMPL's exact
            solution); :attr:`Status.NO_PATH`: none, either no path at all or
            only a dense-checked path that stops short of the goal
            (``approximate``; OMPL's approximate solution).
        approximate: ``status`` is ``NO_PATH`` but ``path`` is a dense-checked,
            collision-free path that stops short of the goal.
        path: Joint waypoints (N, nq) [rad]; straight joint-space segments in between.
        planning_time_s: OMPL's planning time [s].
        simplify_time_s: Simplification time [s] (0 without simplification).
        planner: The planner's name.
        message: One human line.
        raw_path: The planner's path before simplification (N, nq) [rad].
        simplified: Whether ``path`` is the simplified one (it falls back to
            ``raw_path`` if the simplified path fails the dense check).
        length_rad: Joint-space length of ``path`` [rad].
        check_time_s: Time of the dense Coal checks [s].
        ompl_status: OMPL's status string.
        seed: The seed given.
        iterations_used: Polls of the termination condition during the solve (RRTConnect
            polls once per iteration), at most ``iterations`` when that budget was given.
        budget_exhausted: The solve stopped because the ``iterations`` budget ran out.
        time_cap_hit: The solve stopped because ``time_limit`` (wall clock) ran out.
        repaired_segments: Segments that failed the certification and were planned again.
    """

    status: Status
    path: np.ndarray
    planning_time_s: float
    simplify_time_s: float
    planner: str
    message: str = ""
    raw_path: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    simplified: bool = False
    length_rad: float = 0.0
    check_time_s: float = 0.0
    ompl_status: str = ""
    seed: int = 0
    approximate: bool = False
    iterations_used: int = 0
    budget_exhausted: bool = False
    time_cap_hit: bool = False
    repaired_segments: int = 0

    @property
    def success(self) -> bool:
        """A dense-checked, collision-free path to the goal."""
        return self.status is Status.REACHED


class IterationBudget:
    """The termination condition of one solve: an iteration budget, a wall-clock cap, a caller's condition."""

    def __init__(self, iterations: int | None, time_limit: float, ptc) -> None:
        self.iterations = iterations
        self.time_limit = float(time_limit)
        self.ptc = ptc
        self.polls = 0
        self.exhausted = False
        self.cap_hit = False
        self.t0 = time.perf_counter()

    def __call__(self) -> bool:
        self.polls += 1
        if self.iterations is not None and self.polls > self.iterations:
            self.exhausted = True
            return True
        if time.perf_counter() - self.t0 > self.time_limit:
            self.cap_hit = True
            return True
        return bool(self.ptc()) if self.ptc is not None else False

    @property
    def used(self) -> int:
        return self.polls if self.iterations is None else min(self.polls, self.iterations)


def plan_global(robot: Robot, obstacles: Sequence[Obstacle], start, goal_q, *, planner: str = "RRTConnect",
                time_limit: float = 1.0, iterations: int | None = None, ptc=None, seed: int = 0,
                simplify: bool = True, allowed_contacts=(), resolution: float | None = None,
                margin: float = 0.0, check_resolution: float = CHECK_RESOLUTION,
                checker: CollisionChecker | None = None, repair_iterations: int = 2000,
                validity: str = "spheres") -> GlobalPlan:
    """Plan from ``start`` to ``goal_q`` (joint configurations [rad]) with an OMPL planner, then certify.

    1. **Plan and simplify** at MoveIt's motion resolution (``resolution``;
       default :func:`~vfplan_pin.model.paths.moveit_resolution`, 0.005 of the
       joint space's extent) with boolean broad-phase validity checks, self-collision
       included.  Simplification is ``simplifyMax``.
    2. **Certify once**: every configuration at most ``check_resolution`` rad
       apart (default 0.01), boolean, self-collision and joint limits included
       (:func:`~vfplan_pin.model.paths.certify_path`).
    3. **Repair** a segment that fails: that segment alone is planned again
       with motion checks at ``check_resolution`` (``repair_iterations``
       RRTConnect iterations) and spliced in; the result is certified again.
       If that fails, the unsimplified path goes through the same
       certification and repair; a path that still fails is ``NO_PATH``.

    No distance is computed (unless ``margin`` > 0); the reported clearance of
    a plan is computed once, by whoever reports it.

    Args:
        robot, obstacles, allowed_contacts: The problem.
        start, goal_q: Joint configurations [rad].
        planner: Name of a geometric OMPL planner (see :func:`planner_names`).
        time_limit: Planning time budget [s]; with ``iterations``, a wall-clock safety
            cap (``time_cap_hit`` says it was reached).
        iterations: A deterministic budget: the solve stops after this many polls of
            its termination condition (RRTConnect polls once per iteration), whatever
            the machine's speed (``budget_exhausted``, ``iterations_used``); ``None``:
            no iteration budget.
        ptc: An extra termination condition (an ``ompl.base.PlannerTerminationCondition``
            or any callable without arguments returning true to stop), polled with
            the budget and the cap.
        seed: Seeds OMPL's random generator (:func:`seed_ompl`): same seed, same path
            (for planners that stop at their first solution, like RRTConnect; an
            anytime planner cut by the time limit depends on timing, one cut by
            ``iterations`` does not).
        simplify: Simplify the path.
        resolution: Motion-check spacing while planning [rad] (``None``: MoveIt's default).
        margin: Required clearance [m] of valid states (and of the certification: distances then).
        check_resolution: Spacing of the certification [rad] (at most 0.01).
        checker: The shared collision checker of this robot and scene (default: a new one).
        repair_iterations: RRTConnect iterations per repaired segment.
        validity: How states are checked (:data:`~vfplan_pin.adapters.ompl.space.VALIDITY_MODES`):
            ``spheres`` (default) lets the robot's fitted spheres answer what they prove and Coal the rest,
            checks each motion of :data:`~vfplan_pin.adapters.ompl.space.BATCHED_MOTION_PLANNERS` and the
            certification in one compiled call each; ``coal`` asks Coal about every state.  The answers,
            hence the paths, are the same.

    Raises:
        ConfigError: unknown or refused planner name (the message lists the known
            ones), malformed start/goal, a bad budget (also a ``ValueError``).
    """
    n = robot.nq
    q0 = np.asarray(start, float).reshape(-1)
    qg = np.asarray(goal_q, float).reshape(-1)
    if q0.shape != (n,) or qg.shape != (n,) or not (np.all(np.isfinite(q0)) and np.all(np.isfinite(qg))):
        raise ConfigError("plan_global.start, goal_q", f"{n} finite joint values [rad] each",
                          (q0.shape, qg.shape))
    if not (isinstance(time_limit, numbers.Real) and time_limit > 0 and math.isfinite(time_limit)):
        raise ConfigError("plan_global.time_limit", "a finite number > 0 [s]", time_limit)
    if iterations is not None and not (isinstance(iterations, numbers.Integral) and not isinstance(iterations, bool)
                                       and iterations >= 1):
        raise ConfigError("plan_global.iterations", "an integer >= 1, or None (no iteration budget)", iterations)
    if ptc is not None and not callable(ptc):
        raise ConfigError("plan_global.ptc", "an ompl PlannerTerminationCondition or a callable", ptc)
    if (why := global_planner_problem(planner)) is not None:
        raise ConfigError("plan_global.planner", why, planner)
    if validity not in VALIDITY_MODES:
        raise ConfigError("plan_global.validity", f"one of {', '.join(VALIDITY_MODES)}", validity)
    if resolution is None:
        resolution = moveit_resolution(robot.lower, robot.upper)
    check_resolution = min(float(check_resolution), CHECK_RESOLUTION)
    seed_ompl(seed)
    spheres = validity == "spheres"
    batched = spheres and str(planner).lower() in {n.lower() for n in BATCHED_MOTION_PLANNERS}
    si, checker = space_information(robot, obstacles, allowed_contacts, float(resolution), margin, checker,
                                    validity, batched)
    pl = ompl_planner(planner, si)
    name = pl.getName()
    empty = np.zeros((0, n))
    for what, q in (("start", q0), ("goal", qg)):
        if not robot.within_limits(q):
            return GlobalPlan(Status.NO_PATH, empty, 0.0, 0.0, name, f"{what} outside the joint limits", seed=seed)
        if not checker.is_valid(q):
            c = checker.collision.clearance(q)
            return GlobalPlan(Status.NO_PATH, empty, 0.0, 0.0, name,
                              f"{what} in collision or within the margin: {c.link} to {c.obstacle} "
                              f"{c.distance * 1000:.1f} mm", seed=seed)
    ss = og.SimpleSetup(si)
    ss.setStartAndGoalStates(array_to_state(si, q0), array_to_state(si, qg))
    ss.setPlanner(pl)
    budget = IterationBudget(iterations, time_limit, ptc)
    st = ss.solve(ob.PlannerTerminationCondition(budget))
    t_plan = ss.getLastPlanComputationTime()
    ompl_status = st.asString()
    spent = {"iterations_used": budget.used, "budget_exhausted": budget.exhausted, "time_cap_hit": budget.cap_hit}
    if not ss.haveSolutionPath():
        return GlobalPlan(Status.NO_PATH, empty, t_plan, 0.0, name, f"no path: OMPL says {ompl_status}",
                          ompl_status=ompl_status, seed=seed, **spent)
    exact = bool(ss.haveExactSolutionPath())
    sol = ss.getSolutionPath()
    raw = path_to_array(sol, n)
    t_simp = 0.0
    candidates: list[tuple[str, np.ndarray]] = []
    if simplify and len(raw) > 2:
        t1 = time.perf_counter()
        pg = og.PathGeometric(sol)
        og.PathSimplifier(si, ss.getGoal()).simplifyMax(pg)
        cand = path_to_array(pg, n)
        t_simp += time.perf_counter() - t1
        if np.allclose(cand[0], raw[0]) and np.allclose(cand[-1], raw[-1]):  # a simplification keeps both ends
            candidates.append(("simplifyMax", cand))
    candidates.append(("raw", raw))
    t1 = time.perf_counter()
    chosen, used, repaired = None, "raw", 0
    repair_seed = seed
    for label, cand in candidates:
        bad = _failing(checker, cand, check_resolution, margin, spheres)
        if bad:
            repair_seed += 1
            cand, n_fixed = _repair(robot, obstacles, allowed_contacts, checker.collision, cand, bad, margin,
                                    check_resolution, repair_iterations, repair_seed, validity)
            if cand is None or _failing(checker, cand, check_resolution, margin, spheres):
                continue
            repaired = n_fixed
        chosen, used = cand, label
        break
    t_chk = time.perf_counter() - t1
    if chosen is None:
        return GlobalPlan(Status.NO_PATH, raw, t_plan, t_simp, name,
                          "the planner's path fails the certification (every "
                          f"{check_resolution:g} rad) and could not be repaired", raw_path=raw,
                          length_rad=path_length(raw), check_time_s=t_chk, ompl_status=ompl_status, seed=seed,
                          **spent)
    status = Status.REACHED if exact else Status.NO_PATH
    note = ""
    if candidates[0][0] == "simplifyMax" and used == "raw":
        note = " (unsimplified: the simplified path failed the certification)"
    if repaired:
        note += f" ({repaired} segment(s) repaired)"
    gap = float(np.linalg.norm(chosen[-1] - qg))
    msg = (f"{name}: {'exact' if exact else 'approximate'} path, {len(chosen)} waypoints, "
           f"{path_length(chosen):.3f} rad, certified every {check_resolution:g} rad{note}"
           + ("" if exact else f", ends {gap:.3f} rad from the goal"))
    return GlobalPlan(status, chosen, t_plan, t_simp, name, msg, raw_path=raw, simplified=used != "raw",
                      length_rad=path_length(chosen), check_time_s=t_chk, ompl_status=ompl_status, seed=seed,
                      approximate=not exact, repaired_segments=repaired, **spent)


def _failing(checker: CoalValidityChecker, path: np.ndarray, resolution: float, margin: float,
             spheres: bool = False) -> list[int]:
    """The failing segments of ``path``: boolean certification, or distances when a margin is asked for."""
    if margin > 0.0:
        return check_path(checker.collision, path, resolution, margin).bad_segments
    with checker.lock:
        return certify_path(checker.collision, path, resolution, spheres=spheres)


def _repair(robot: Robot, obstacles: Sequence[Obstacle], allowed_contacts, collision: CollisionChecker,
            path: np.ndarray, bad: list[int], margin: float, resolution: float, iterations: int,
            seed: int, validity: str = "coal") -> tuple[np.ndarray | None, int]:
    """Plan each failing segment again with motion checks every ``resolution`` rad; the spliced path."""
    si, _ = space_information(robot, obstacles, allowed_contacts, resolution, margin, collision, validity,
                              validity == "spheres")
    pieces = [path[:1]]
    fixed = 0
    for i in range(len(path) - 1):
        if i not in bad:
            pieces.append(path[i + 1:i + 2])
            continue
        a, b = path[i], path[i + 1]
        ss = og.SimpleSetup(si)
        ss.setStartAndGoalStates(array_to_state(si, a), array_to_state(si, b))
        ss.setPlanner(ompl_planner("RRTConnect", si))
        seed_ompl(seed + 7 * i)
        budget = IterationBudget(iterations, 30.0, None)
        ss.solve(ob.PlannerTerminationCondition(budget))
        if not ss.haveExactSolutionPath():
            return None, fixed
        pg = ss.getSolutionPath()
        og.PathSimplifier(si).reduceVertices(pg)
        seg = path_to_array(pg, robot.nq)
        pieces.append(seg[1:])
        fixed += 1
    return np.vstack(pieces), fixed
