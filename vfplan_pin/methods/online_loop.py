"""The one online driver: N arms (N = 1 for a one-arm scenario) stepped in the same control cycles.

Each control cycle of period T (simulated real time t = k T):

1. the scene's obstacles are moved, in place, to where they are at t (one
   :class:`~vfplan_pin.model.scene_motion.MovingScene`, shared by every arm);
   with a look-ahead (``predict_s`` or ``extrapolate_s``), one ghost of each
   moving obstacle is moved where it will be (or where its present twist takes
   it), for the fields only;
2. with several arms and ``OnlineOptions.arms_in_field`` (the ``paper`` profile), every
   arm's ellipsoid covers are moved, as capsules
   (:class:`~vfplan_pin.model.arms.ArmCapsules`), to where that arm is at t:
   moving obstacles of every other arm's field, with their twists (the ``online``
   profile leaves the arms out of each other's fields: step 4's dampers keep them apart);
3. one virtual-force step per arm at its commanded state
   (:class:`~vfplan_pin.engine.online.OnlineStepper`; Er of eq (10) relative to
   each obstacle, ``OnlineOptions.er_mode``);
4. per arm, the safety layer (``OnlineOptions.safety``,
   :mod:`vfplan_pin.engine.safety`): every arm's kinematics first, then each
   arm's velocity dampers against the scene, its own links and every other arm
   (an :class:`~vfplan_pin.engine.safety.dampers.ArmDamper` per other arm, whose
   witness points move at that arm's commanded ``J qd``), and its joint rows,
   projected by one QP; without it, :class:`~vfplan_pin.engine.online.HaltGuard`
   (``guard``) against the static scene and the arm itself;
5. one Ruckig online update per arm
   (:class:`~vfplan_pin.adapters.online_filter.OnlineFilter`; ``synchronization="none"``
   with the layer, whose stopping distances assume each joint brakes on its own);
6. per arm, the stall replanning (``replan_stall_s``; one arm only: its global plan
   would not see the other arms, and several arms refuse it).

Every arm reads the state at the start of the cycle, so the arms' order does not
matter.  Nothing is allocated per cycle in Pinocchio or Coal.  The cycle's cost is
measured per part (:data:`~vfplan_pin.engine.online.COST_PARTS`, summed over the
arms); ``other`` is the rest of the cycle's wall time (the loop's own bookkeeping), so
that the parts add up to the cycle.  Everything a first cycle does for the first time
(kernels, Ruckig, Coal queries, the QP workspaces) is done before t = 0 (:func:`warm_up`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vfplan_pin.adapters.online_filter import OnlineFilter
from vfplan_pin.adapters.qp import make_qp_solver
from vfplan_pin.adapters.timing import TimingLimits
from vfplan_pin.config import OnlineOptions, PlannerConfig
from vfplan_pin.engine.build import build_engine
from vfplan_pin.engine.online import COST_PARTS, HaltGuard, OnlineStepper
from vfplan_pin.engine.problem import Problem
from vfplan_pin.engine.result import Status, Target
from vfplan_pin.engine.safety import SafetyCycle, SafetyLayer, SafetyParams, build_safety_layer
from vfplan_pin.errors import ConfigError
from vfplan_pin.forces.ellipsoid_force import EllipsoidFieldForce
from vfplan_pin.model.arms import ArmCapsules
from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.model.obstacles import Obstacle, build_obstacle
from vfplan_pin.model.scene_motion import MovingScene

__all__ = ["ArmLoop", "Drive", "drive", "warm_up", "REPLAN_PROGRESS_M", "REPLAN_BUDGET_S",
           "REPLAN_WAYPOINT_TOLERANCE_M", "SAFETY_COST_PARTS"]

#: Progress [m] that resets the stall clock of ``replan_stall_s``.
REPLAN_PROGRESS_M = 0.01
#: Planning budget of one stall replanning [s] (RRTConnect), and the intermediate targets' tolerance [m].
REPLAN_BUDGET_S = 0.5
REPLAN_WAYPOINT_TOLERANCE_M = 0.02
#: The safety layer's own split of its cost (``safety_cost_us`` in ``metrics.json``).
SAFETY_COST_PARTS = ("kinematics", "rows", "qp")

_PART = {name: i for i, name in enumerate(COST_PARTS)}


class ArmLoop:
    """One arm's part of the loop: its field, stepper, filter, guard or safety layer, replanner and records.

    Attributes:
        name: The arm's name (``""`` for a one-arm scenario).
        problem: Its one-arm problem (its robot placed, its checker against the scene and itself).
        capsules: Its covers as capsules for the other arms (``None`` with one arm).
        stepper, filt, limits: Its virtual-force stepper, Ruckig filter and limits.
        guard, layer: Its HaltGuard or its safety layer (at most one; neither when both are off).
        synchronization: The filter's (``"none"`` with the layer).
        Q, QD, QDD: Its command at the control rate, (n + 1, nq) [rad, rad/s, rad/s^2].
        fine, fine_qd: Ruckig's own trajectory at the check rate (what the judge checks between cycles).
        wanted: Each cycle's target velocity of the filter [rad/s].
        layer_cost: (n, 3) the layer's split per cycle [s] (:data:`SAFETY_COST_PARTS`).
        t_goal: When its end-effector first came within its last target's tolerance [s].
    """

    def __init__(self, name: str, problem: Problem, cfg: PlannerConfig, opt: OnlineOptions, period: float,
                 several: bool):
        self.name = name
        self.problem = problem
        self.robot = problem.robot
        self.cfg = cfg
        self.opt = opt
        self.period = period
        self.start = np.asarray(problem.start, float)
        self.targets: list[Target] = list(problem.targets)
        self.capsules = ArmCapsules(name, self.robot, self.start) if several else None
        self.limits = TimingLimits.for_robot(self.robot, opt.velocity_scale, opt.acceleration_scale)
        self.synchronization = "none" if opt.safety else "time"
        self.guard: HaltGuard | None = None
        self.layer: SafetyLayer | None = None
        self.cycle: SafetyCycle | None = None
        if not opt.safety and opt.guard:
            static = [ob for ob in problem.obstacles if ob.spec.motion is None]
            self.guard = HaltGuard(CollisionChecker(self.robot, static, problem.allowed_contacts))
        self.replanner = _StallReplanner(problem, opt, period) if opt.replan_stall_s > 0 else None
        self.t_goal: float | None = None

    # -- set-up ---------------------------------------------------------------
    def build_field(self, field_obs: list[Obstacle], others: list[ArmLoop], n_shared: int) -> None:
        """The arm's engine over ``field_obs`` (the scene, the ghosts), then every other arm's capsules."""
        self.others = others
        self.offsets: list[int] = []
        obs = list(field_obs)
        self.field_others = others if self.opt.arms_in_field else []  # else the dampers alone (arms_in_field)
        for b in self.field_others:
            assert b.capsules is not None
            self.offsets.append(len(obs))
            obs.extend(b.capsules.obstacles)
        self.n_shared = n_shared
        problem = self.problem
        static = [i for i, ob in enumerate(field_obs) if ob.spec.motion is None]  # the scene's, not the arms'
        skip = () if self.opt.static_in_field else static
        scale = np.ones(len(obs))
        if self.opt.static_k_f_n > 0.0:
            scale[static] = self.opt.static_k_f_n / self.cfg.field.k_f
        engine = build_engine(self.robot, obs, self.cfg, problem.allowed_contacts, problem.checker,
                              field=functools.partial(EllipsoidFieldForce, skip_obstacles=skip, kf_scale=scale))
        fieldf = engine.assembly.field
        assert isinstance(fieldf, EllipsoidFieldForce)  # built with field=EllipsoidFieldForce
        self.twists = np.zeros((len(obs), 9))
        fieldf.enable_relative_velocity(self.twists, vmax=self.opt.time_scale * float(self.robot.vmax),
                                        mode=self.opt.er_mode)
        self.prox = fieldf.proximity
        lim = self.limits
        self.stepper = OnlineStepper(engine, self.start, self.targets, self.period, np.asarray(lim.velocity),
                                     np.asarray(lim.acceleration), joint_push_n_m=self.opt.joint_push_n_m,
                                     joint_push_band_rad=self.opt.joint_push_band_rad)
        self.filt = OnlineFilter(lim, self.period, self.start, synchronization=self.synchronization)
        self.moved_others = list(range(n_shared, len(obs)))

    def make_cycle(self, params: SafetyParams) -> None:
        """The arm's safety cycle (its kinematics each cycle, read by the other arms' dampers too)."""
        lim = self.limits
        self.cycle = SafetyCycle(self.robot, np.asarray(lim.velocity), np.asarray(lim.acceleration),
                                 np.asarray(lim.jerk), self.period, params.latency_s)

    def build_layer(self, params: SafetyParams, others: list[ArmLoop], scene_twists: np.ndarray) -> None:
        """The safety layer over the scene, the arm itself and the other arms' cycles (:meth:`make_cycle` first)."""
        assert self.cycle is not None
        lim = self.limits
        name = self.opt.qp_solver
        nq = self.robot.nq
        self.layer = build_safety_layer(
            self.robot, self.problem.obstacles, make_qp_solver(name, nq), soft_solver=make_qp_solver(name, nq),
            velocity_limit=np.asarray(lim.velocity), acceleration_limit=np.asarray(lim.acceleration),
            jerk_limit=np.asarray(lim.jerk), period_s=self.period, twists=scene_twists,
            allowed_contacts=self.problem.allowed_contacts, params=params,
            others=[b.cycle for b in others if b.cycle is not None], cycle=self.cycle)

    def allocate(self, n: int, sub: int) -> None:
        """Allocate the records of ``n`` cycles with ``sub`` check samples each, the start in row 0."""
        nq = self.robot.nq
        self.Q, self.QD, self.QDD = np.empty((n + 1, nq)), np.zeros((n + 1, nq)), np.zeros((n + 1, nq))
        self.Q[0] = self.start
        self.fine = np.empty((n * sub + 1, nq))
        self.fine[0] = self.start
        self.fine_qd = np.zeros((n * sub + 1, nq))
        self.wanted = np.zeros((n, nq))
        self.layer_cost = np.zeros((n, len(SAFETY_COST_PARTS)))

    # -- each cycle -------------------------------------------------------------
    def others_moved(self) -> None:
        """The other arms' capsules have moved: their twists into this arm's field, and its proximity told."""
        tw = self.twists
        for b, off in zip(self.field_others, self.offsets, strict=True):
            assert b.capsules is not None
            tw[off:off + len(b.capsules.obstacles)] = b.capsules.twists
        if self.moved_others:
            self.prox._obstacles_moved(self.moved_others)

    def record(self, k: int, sub: int) -> None:
        """The command after cycle ``k``, and Ruckig's trajectory within it at the check rate."""
        f = self.filt
        self.Q[k + 1], self.QD[k + 1], self.QDD[k + 1] = f.q, f.qd, f.qdd
        at = k * sub
        for j in range(1, sub):
            self.fine[at + j], self.fine_qd[at + j] = f.within_cycle_state(j * self.period / sub)
        self.fine[at + sub] = f.q
        self.fine_qd[at + sub] = f.qd

    def extra(self) -> dict:
        """The arm's counts for ``metrics.json``: guard, safety layer, replanning."""
        out: dict = {"velocity_limits_rad_s": list(self.limits.velocity)}
        if self.guard is not None:
            out.update({"guard_halts": self.guard.halts, "guard_slowdowns": self.guard.slowdowns})
        if self.layer is not None:
            us = self.layer_cost * 1e6
            out.update({"safety": self.layer.stats.as_dict(),
                        "safety_cost_us": {name: {"median": float(np.median(us[:, i])),
                                                  "p99": float(np.percentile(us[:, i], 99))}
                                           for i, name in enumerate(SAFETY_COST_PARTS)},
                        "qp_solver": self.layer.solver.name})
        if self.replanner is not None:
            out.update(self.replanner.summary())
        return out


@dataclass
class Drive:
    """What the driver did (the judge and the results are the callers').

    Attributes:
        arms: Each arm's loop, with its records.
        cost: (n, len(COST_PARTS)) each cycle's parts, summed over the arms [s].
        n, sub: Cycles, and check samples per cycle.
        period: The control period [s].
        warm_s: The warm-up's wall time before t = 0 [s].
    """

    arms: list[ArmLoop]
    cost: np.ndarray
    n: int
    sub: int
    period: float
    warm_s: float


def drive(names: Sequence[str], problems: Sequence[Problem], obstacles: list[Obstacle], opt: OnlineOptions,
          configs: Sequence[PlannerConfig], safety: SafetyParams | None = None) -> Drive:
    """Run every arm online through the shared moving scene ``obstacles`` (see the module docstring).

    The steps: the arms and their fields (:func:`_set_up`), everything a first cycle does for the
    first time (:func:`_warm_all`), then :func:`_cycle` once per control cycle.

    Args:
        names: The arms' names.
        problems: One one-arm problem per arm, over ``obstacles``.
        obstacles: The scene (moved in place during the run, left as built at the end).
        opt: The run's options (every one applies to every arm).
        configs: Each arm's planner parameters (its eq (15) step already the cycle's).
        safety: The safety layer's constants when ``opt.safety`` (default from ``opt``).

    Returns:
        The arms with their records, and each cycle's cost.

    Raises:
        ConfigError: ``opt.replan_stall_s`` > 0 with several arms (the global plan would not see the others).
    """
    several = len(problems) > 1
    if several and opt.replan_stall_s > 0:
        raise ConfigError("OnlineOptions.replan_stall_s", "0 with several arms (the stall replanning's global plan "
                          "would not see the other arms)", opt.replan_stall_s)
    period = opt.period_s
    arms = [ArmLoop(nm, p, c, opt, period, several) for nm, p, c in zip(names, problems, configs, strict=True)]
    scenes = _set_up(arms, obstacles, opt, problems[0].source, safety)
    warm_s = _warm_all(arms, scenes, len(obstacles), period)

    n = int(round(opt.duration_s * opt.rate_hz))
    sub = int(round(opt.check_rate_hz / opt.rate_hz))
    for a in arms:
        a.allocate(n, sub)
    cost = np.zeros((n, len(COST_PARTS)))
    for k in range(n):
        _cycle(k, k * period, cost[k], arms, scenes, several, opt.safety, sub)
    scenes[0].update(0.0)  # leave the scene as built
    if several:
        for a in arms:
            assert a.capsules is not None
            a.capsules.update(a.start, np.zeros(a.robot.nq))
    return Drive(arms=arms, cost=cost, n=n, sub=sub, period=period, warm_s=warm_s)


class _Relay:
    """Passes a shared scene's moves and twists on to every arm's field (ghosts after the obstacles)."""

    def __init__(self, sc: MovingScene, offset: int, arms: list[ArmLoop]):
        self.scene, self.offset, self.arms = sc, offset, arms

    def obstacles_moved(self, indices) -> None:
        """Copy the scene's twists into every arm's field and tell its proximity which obstacles moved."""
        off, m = self.offset, len(self.scene.obstacles)
        moved = [off + i for i in indices]
        for a in self.arms:
            a.twists[off:off + m] = self.scene.twists
            a.prox._obstacles_moved(moved)  # the scene's own indices, in range


def _set_up(arms: list[ArmLoop], obstacles: list[Obstacle], opt: OnlineOptions, source: str,
            safety: SafetyParams | None) -> list[MovingScene]:
    """Build every arm's field and safety layer over the shared scene, and relay the scene's moves to them.

    The fields' shared scene is the obstacles now and, with a look-ahead (``predict_s`` or
    ``extrapolate_s``), one ghost of each moving obstacle after them.

    Returns:
        The moving scenes: the obstacles' and, with a look-ahead, the ghosts'.
    """
    ahead = opt.predict_s or opt.extrapolate_s
    ghosts = [build_obstacle(dataclasses.replace(ob.spec, name=f"{ob.name}@+{ahead:g}s"), source)
              for ob in obstacles if ob.spec.motion is not None] if ahead > 0 else []
    scene = MovingScene(obstacles)
    scene_ahead = (MovingScene(ghosts, lookahead_s=opt.predict_s, extrapolate_s=opt.extrapolate_s)
                   if ghosts else None)
    shared = list(obstacles) + ghosts
    for a in arms:
        a.build_field(shared, [b for b in arms if b is not a], len(shared))
    if opt.safety:
        params = safety or SafetyParams()
        for a in arms:
            a.make_cycle(params)
        for a in arms:
            a.build_layer(params, [b for b in arms if b is not a], scene.twists)
    scene.attach(_Relay(scene, 0, arms))
    if scene_ahead is None:
        return [scene]
    scene_ahead.attach(_Relay(scene_ahead, len(obstacles), arms))
    return [scene, scene_ahead]


def _warm_all(arms: list[ArmLoop], scenes: list[MovingScene], n_scene: int, period: float) -> float:
    """Fill every arm's twists, then warm its stepper, filter, guard, cycle and layer up before t = 0.

    Returns:
        The warm-up's wall time [s].
    """
    w0 = time.perf_counter()
    for a in arms:  # the shared twists, then the other arms' capsules
        a.twists[:n_scene] = scenes[0].twists
        if len(scenes) > 1:
            a.twists[n_scene:n_scene + len(scenes[1].obstacles)] = scenes[1].twists
    for a in arms:
        a.others_moved()
    for a in arms:  # before t = 0: nothing of it counts in a cycle
        warm_up(a.stepper, a.filt, a.guard, scenes, a.start, a.targets, period, a.limits)
    for a in arms:
        if a.cycle is not None:
            a.cycle.update(a.start, np.zeros(a.robot.nq), np.zeros(a.robot.nq), 0.0)
    for a in arms:
        if a.layer is not None:
            a.layer.warm_up(a.start)
    return time.perf_counter() - w0


_I_SCENE, _I_ARMS, _I_KIN, _I_DIST, _I_FORCE, _I_DYN = (_PART["scene"], _PART["arms"], _PART["kinematics"],
                                                        _PART["distances"], _PART["forces"], _PART["dynamics"])
_I_GUARD, _I_SAFETY, _I_FILTER, _I_OTHER = _PART["guard"], _PART["safety"], _PART["filter"], _PART["other"]


def _cycle(k: int, t: float, row: np.ndarray, arms: list[ArmLoop], scenes: list[MovingScene], several: bool,
           safety: bool, sub: int) -> None:
    """One control cycle ``k`` at ``t`` [s] (steps 1 to 6 of the module docstring), its cost into ``row`` [s]."""
    clock = time.perf_counter
    c0 = clock()
    for sc in scenes:
        sc.update(t)
    c1 = clock()
    row[_I_SCENE] = c1 - c0
    if several and arms[0].field_others:  # every arm's links where it is now (its commanded state now)
        for b in arms:
            assert b.capsules is not None
            b.capsules.update(b.filt.q, b.filt.qd)
        for a in arms:
            a.others_moved()
        row[_I_ARMS] = clock() - c1
    desired = []
    for a in arms:
        qd_des = a.stepper.step(k, a.filt.q, a.filt.qd)
        cs = a.stepper.cost
        row[_I_KIN] += cs.kinematics
        row[_I_DIST] += cs.distances
        row[_I_FORCE] += cs.forces
        row[_I_DYN] += cs.dynamics
        if a.guard is not None:
            g0 = clock()
            f = a.guard.scale(a.filt.q, qd_des)
            if f < 1.0:
                qd_des *= f
            row[_I_GUARD] += clock() - g0
        desired.append(qd_des)
    if safety:  # every arm's kinematics first: the arm dampers read the others' cycles
        for a in arms:
            assert a.layer is not None
            a.layer.update(a.filt.q, a.filt.qd, a.filt.qdd, t)
        for j, a in enumerate(arms):
            assert a.layer is not None
            s0 = clock()
            a.layer.build()
            desired[j] = a.layer.project(desired[j])
            lc = a.layer.cost
            a.layer_cost[k] = (lc.kinematics, lc.rows, lc.qp)
            row[_I_SAFETY] += lc.kinematics + (clock() - s0)
    for a, qd_des in zip(arms, desired, strict=True):
        f0 = clock()
        a.filt.update(qd_des)
        row[_I_FILTER] += clock() - f0
        a.wanted[k] = qd_des
        if a.stepper.reached and a.t_goal is None:
            a.t_goal = t
    row[_I_OTHER] = max(0.0, (clock() - c0) - float(row.sum()))
    for a in arms:  # the stall replanner runs beside the loop (its plan counts in no cycle)
        if a.replanner is not None and not a.stepper.reached:
            a.replanner.cycle(k, t, a.filt.q, a.stepper)
        a.record(k, sub)


def warm_up(stepper: OnlineStepper, filt: OnlineFilter, guard: HaltGuard | None, scenes: list[MovingScene],
            start: np.ndarray, targets: list, period: float, limits: TimingLimits) -> None:
    """Everything cycle 0 would do for the first time, done before t = 0 and left as it was.

    The scenes are placed at t = 0 (where cycle 0 puts them anyway); the kernels, the dynamics
    and the Ruckig code run once on throwaway copies (a stepper and a filter of their own); the
    guard builds its Coal queries (its counters are reset).  Nothing of it counts in a cycle's cost.
    """
    for scene in scenes:
        scene.update(0.0)
    stepper.warm_up(start)
    spare = OnlineStepper(stepper.engine, start, targets, period, np.asarray(limits.velocity),
                          np.asarray(limits.acceleration), joint_push_n_m=stepper.joint_push_n_m,
                          joint_push_band_rad=stepper.joint_push_band_rad)
    zero = np.zeros(len(start))
    qd = spare.step(0, start, zero)
    if guard is not None:
        guard.scale(start, qd)
        guard.scale(start, zero)
        guard.halts = guard.slowdowns = 0
    f = OnlineFilter(limits, period, start)
    f.update(np.clip(qd, -np.asarray(limits.velocity), np.asarray(limits.velocity)) * 0.5)
    f.within_cycle_state(0.5 * period)
    for scene in scenes:
        scene.update(0.0)


class _StallReplanner:
    """The hybrid's global replanning for an online run that stalls (``OnlineOptions.replan_stall_s``).

    When the end-effector has not come :data:`REPLAN_PROGRESS_M` closer to the goal for
    ``replan_stall_s``, it plans with OMPL (RRTConnect, :data:`REPLAN_BUDGET_S`) from the current
    command to an IK goal configuration, against the scene frozen now (its own copy of the
    obstacles, so the loop's are untouched).  The plan takes its wall time: it is handed to the loop
    that many cycles later (a planner thread beside the control loop), and it counts in no cycle's
    cost.  Its waypoints then become the stepper's intermediate targets, springs at each waypoint
    (:meth:`~vfplan_pin.engine.online.OnlineStepper.retarget`).

    Attributes:
        latency_s: When set, the hand-over waits this long [s] instead of the plan's wall time, so a
            run does not depend on the machine's load (tests set it; ``None``: the wall time).
    """

    latency_s: float | None = None

    def __init__(self, problem: Problem, opt: OnlineOptions, period: float):
        self.problem = problem
        self.robot = problem.robot
        self.period = period
        self.stall_cycles = max(1, int(round(opt.replan_stall_s / period)))
        self.obs = [build_obstacle(ob.spec, problem.source) for ob in problem.obstacles]
        self.scene = MovingScene(self.obs)
        self.checker = CollisionChecker(self.robot, self.obs, problem.allowed_contacts)
        self.scene.attach(self.checker)
        self.goal = problem.targets[-1]
        self.data = self.robot.model.createData()
        self.best = math.inf
        self.best_k = 0
        self.pending: tuple[int, list, list] | None = None
        self.replans = self.found = 0
        self.plan_times: list[float] = []

    def cycle(self, k: int, t: float, q: np.ndarray, stepper: OnlineStepper) -> None:
        if self.pending is not None and k >= self.pending[0]:
            _, tg, rests = self.pending
            self.pending = None
            stepper.retarget(tg, rests)
            self.best, self.best_k = math.inf, k
            return
        err = float(np.linalg.norm(self.robot.ee_position(q, self.data) - np.asarray(self.goal.position)))
        if err < self.best - REPLAN_PROGRESS_M:
            self.best, self.best_k = err, k
            return
        if self.pending is not None or k - self.best_k < self.stall_cycles:
            return
        self.best_k = k  # the stall clock starts again, whatever the plan gives
        self._plan(k, t, q.copy())

    def _plan(self, k: int, t: float, q: np.ndarray) -> None:
        from vfplan_pin.adapters.ompl import plan_global
        from vfplan_pin.model.ik import solve_ik

        c0 = time.perf_counter()
        self.replans += 1
        self.scene.update(t)
        ik = solve_ik(self.robot, self.goal.position, self.checker, seed=k, q_init=q,
                      tol=min(1e-4, 0.1 * self.goal.tolerance))
        ok = False
        if ik.q is not None:
            g = plan_global(self.robot, self.obs, q, ik.q, time_limit=REPLAN_BUDGET_S, seed=k,
                            allowed_contacts=self.problem.allowed_contacts, checker=self.checker)
            if g.status == Status.REACHED and len(g.path) >= 2:
                ok = True
                path = np.asarray(g.path, float)[1:]
                pos = [self.robot.ee_position(w, self.data) for w in path]
                tg = [Target(position=(float(p[0]), float(p[1]), float(p[2])), tolerance=REPLAN_WAYPOINT_TOLERANCE_M)
                      for p in pos[:-1]] + [self.goal]
                rests = list(path)
        wall = time.perf_counter() - c0
        self.plan_times.append(wall)
        if ok:
            self.found += 1
            delay = wall if self.latency_s is None else self.latency_s
            self.pending = (k + 1 + int(math.ceil(delay / self.period)), tg, rests)

    def summary(self) -> dict:
        return {"replans": self.replans, "replans_found": self.found,
                "replan_time_s": {"median": float(np.median(self.plan_times)) if self.plan_times else None,
                                  "max": float(max(self.plan_times)) if self.plan_times else None}}
