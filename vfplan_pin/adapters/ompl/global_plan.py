"""Global planning with any geometric OMPL planner, simplified, and never a path that fails the dense check."""

from __future__ import annotations

import math
import numbers
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from ompl import base as ob
from ompl import geometric as og

from vfplan_pin.adapters.ompl.space import array_to_state, ompl_planner, path_to_array, seed_ompl, space_information
from vfplan_pin.engine.result import Status
from vfplan_pin.errors import ConfigError
from vfplan_pin.io.ompl_names import global_planner_problem
from vfplan_pin.model.obstacles import Obstacle
from vfplan_pin.model.paths import CHECK_RESOLUTION, STRICT_RESOLUTION, check_path, path_length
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
        min_clearance_m: Smallest exact clearance along ``path`` (dense check) [m].
        length_rad: Joint-space length of ``path`` [rad].
        check_time_s: Time of the dense Coal checks [s].
        ompl_status: OMPL's status string.
        seed: The seed given.
        iterations_used: Polls of the termination condition during the solve (RRTConnect
            polls once per iteration), at most ``iterations`` when that budget was given.
        budget_exhausted: The solve stopped because the ``iterations`` budget ran out.
        time_cap_hit: The solve stopped because ``time_limit`` (wall clock) ran out.
    """

    status: Status
    path: np.ndarray
    planning_time_s: float
    simplify_time_s: float
    planner: str
    message: str = ""
    raw_path: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    simplified: bool = False
    min_clearance_m: float = -math.inf
    length_rad: float = 0.0
    check_time_s: float = 0.0
    ompl_status: str = ""
    seed: int = 0
    approximate: bool = False
    iterations_used: int = 0
    budget_exhausted: bool = False
    time_cap_hit: bool = False

    @property
    def success(self) -> bool:
        """A dense-checked, collision-free path to the goal."""
        return self.status is Status.REACHED


class _Budget:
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
                simplify: bool = True, allowed_contacts=(), resolution: float = CHECK_RESOLUTION,
                margin: float = 0.0, check_resolution: float = STRICT_RESOLUTION) -> GlobalPlan:
    """Plan from ``start`` to ``goal_q`` (joint configurations [rad]) with an OMPL planner.

    The planner's path is simplified (``simplifyMax``; if that path fails the
    dense check, ``reduceVertices`` + ``partialShortcutPath`` on the raw path), then
    checked densely with Coal (and the joint limits) every ``check_resolution``
    rad (default 0.0025, :data:`STRICT_RESOLUTION`).  A colliding
    simplification falls back to the raw path, itself dense-checked; a path
    that still collides is reported ``failed``.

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
        resolution: Motion-check spacing [rad] (at most 0.01).
        margin: Required clearance [m] of valid states (and of the final check).
        check_resolution: Spacing of the final dense check [rad] (at most ``resolution``).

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
    resolution = min(float(resolution), CHECK_RESOLUTION)
    check_resolution = min(float(check_resolution), resolution)
    seed_ompl(seed)
    si, checker = space_information(robot, obstacles, allowed_contacts, resolution, margin)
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
    budget = _Budget(iterations, time_limit, ptc)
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
    t_simp = t_chk = 0.0
    chosen, used, check = None, "raw", None
    attempts: list[tuple[str, Callable]] = []
    if simplify and len(raw) > 2:
        ps = og.PathSimplifier(si, ss.getGoal())

        def _max(p):
            ps.simplifyMax(p)

        def _gentle(p):
            ps.reduceVertices(p)
            ps.partialShortcutPath(p)

        attempts = [("simplifyMax", _max), ("reduceVertices+partialShortcutPath", _gentle)]
    for label, fn in attempts + [("raw", None)]:
        if fn is None:
            cand = raw
        else:
            t1 = time.perf_counter()
            pg = og.PathGeometric(sol)
            fn(pg)
            cand = path_to_array(pg, n)
            t_simp += time.perf_counter() - t1
            if not (np.allclose(cand[0], raw[0]) and np.allclose(cand[-1], raw[-1])):
                continue  # a simplification must keep both ends
        t1 = time.perf_counter()
        check = check_path(checker.collision, cand, check_resolution, margin)
        t_chk += time.perf_counter() - t1
        if check.valid:
            chosen, used = cand, label
            break
    if chosen is None:
        return GlobalPlan(Status.NO_PATH, raw, t_plan, t_simp, name,
                          f"the planner's path collides under the dense Coal check "
                          f"(min clearance {check.min_clearance_m * 1000:.2f} mm)", raw_path=raw,
                          min_clearance_m=check.min_clearance_m, length_rad=path_length(raw),
                          check_time_s=t_chk, ompl_status=ompl_status, seed=seed, **spent)
    status = Status.REACHED if exact else Status.NO_PATH
    note = ""
    if attempts and used != "simplifyMax":
        note = (f" ({used}: simplifyMax's path collided under the dense check)" if used != "raw" else
                " (unsimplified: the simplified paths collided under the dense check)")
    gap = float(np.linalg.norm(chosen[-1] - qg))
    msg = (f"{name}: {'exact' if exact else 'approximate'} path, {len(chosen)} waypoints, "
           f"{path_length(chosen):.3f} rad, "
           f"min clearance {check.min_clearance_m * 1000:.1f} mm{note}"
           + ("" if exact else f", ends {gap:.3f} rad from the goal"))
    return GlobalPlan(status, chosen, t_plan, t_simp, name, msg, raw_path=raw, simplified=used != "raw",
                      min_clearance_m=check.min_clearance_m, length_rad=path_length(chosen),
                      check_time_s=t_chk, ompl_status=ompl_status, seed=seed, approximate=not exact, **spent)
