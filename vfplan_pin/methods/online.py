"""Online execution among moving obstacles (``vfplan run``): the closed loop at the control rate.

Each control cycle of period T (simulated real time t = k T):

1. the obstacles are moved, in place, to where they are at t (a
   :class:`~vfplan_pin.model.scene_motion.MovingScene`; nothing of the
   future: ``predict_s`` > 0 adds, for the field only, each moving obstacle
   where it will be ``predict_s`` later, reported apart);
2. one virtual-force step at the arm's commanded state
   (:class:`~vfplan_pin.engine.online.OnlineStepper`; Er of eq (10) relative to
   each obstacle);
3. one Ruckig online update towards the step's joint velocity
   (:class:`~vfplan_pin.adapters.online_filter.OnlineFilter`), which keeps the
   velocity, acceleration and jerk limits.

The arm is taken to follow its command exactly (a position-controlled arm).
After the run, the judge: the robot at t against the obstacles at t, with
Coal's exact signed distances (self-collision included) at ``check_rate_hz``
(1 kHz by default; the command between cycles is Ruckig's own trajectory).
A touch at any sampled time is status ``collision``, with its time and pair.
Nothing of the check runs inside the loop or counts in its cycle time.

The cycle's cost is measured per part (:data:`~vfplan_pin.engine.online.COST_PARTS`);
a cycle whose compute time exceeds T is a missed cycle.  No Pinocchio Data or
Coal object is allocated per cycle (the tests check that the scene's Coal
transforms and the arm's Data are the same objects before and after a run).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np

from vfplan_pin.adapters.online_filter import OnlineFilter, RuckigTrack
from vfplan_pin.adapters.qp import DEFAULT_SOLVER, make_qp_solver
from vfplan_pin.adapters.timing import TimingLimits
from vfplan_pin.config import OnlineOptions, PlannerConfig
from vfplan_pin.engine.build import build_engine
from vfplan_pin.engine.online import COST_PARTS, HaltGuard, OnlineStepper
from vfplan_pin.engine.problem import Problem
from vfplan_pin.engine.result import PlanResult, Status
from vfplan_pin.engine.safety import DamperParams, QPSolver, SafetyLayer, SafetyParams, build_safety_layer
from vfplan_pin.engine.trace import Trace, result_from_trace
from vfplan_pin.errors import ConfigError
from vfplan_pin.forces.ellipsoid_force import EllipsoidFieldForce
from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.model.motion import CHECK_SAMPLES_PER_PERIOD, SinusoidMotion
from vfplan_pin.model.obstacles import build_obstacle
from vfplan_pin.model.scene_motion import MovingScene
from vfplan_pin.model.space_time import SpaceTime, space_time, space_time_check

__all__ = ["OnlineOptions", "OnlineResult", "run_online", "space_time", "space_time_check", "SpaceTime",
           "check_motions", "warm_up", "CHECK_TEXT"]

#: Progress [m] that resets the stall clock of ``replan_stall_s``.
REPLAN_PROGRESS_M = 0.01
#: Planning budget of one stall replanning [s] (RRTConnect), and the intermediate targets' tolerance [m].
REPLAN_BUDGET_S = 0.5
REPLAN_WAYPOINT_TOLERANCE_M = 0.02

#: What the space-time check is, in ``metrics.json``.
CHECK_TEXT = ("Coal signed distance, robot at t against the obstacles at t, self-collision included; sound "
              "between the samples (the distance's rate bounded by the arm's and the obstacles' speeds, intervals "
              "not proven clear bisected); min_clearance_m is a proven lower bound over continuous time, "
              "min_clearance_sampled_m the least exact distance measured")


@dataclass
class OnlineResult:
    """What ``vfplan run`` did, with its status (never an exception for an expected outcome).

    Attributes:
        status: ``reached`` (the goal was reached, nothing touched, and the arm is at the goal at
            the end), ``not_held`` (reached, nothing touched, but away from the goal at the end:
            pushed off it, or overshooting), ``collision`` (something touched, at a time the
            sound space-time check found) or ``not_reached``.
        times, q, qd, qdd: The command at the control rate, (n,) and (n, nq) [s, rad, rad/s, rad/s^2].
        obstacle_names, obstacle_poses: Each moving obstacle's pose at ``times``, (n, 7):
            position [m] and quaternion (x, y, z, w).
        time_to_goal_s: When the end-effector first came within the last target's tolerance.
        cost_s: (n - 1, len(COST_PARTS)) wall time of each cycle's parts [s] (the warm-up before
            t = 0 is not in it).
        check: The space-time check (:func:`~vfplan_pin.model.space_time.space_time_check`: sound
            between its samples; ``min_clearance_m`` a proven lower bound).
        final_error_m: End-effector distance to the last target at the end [m].
        at_goal_at_end: The end-effector is within the last target's tolerance at the end.
        track: The command at any time of the run (what the judge checked between its samples).
    """

    status: Status
    message: str
    robot: str
    times: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    obstacle_names: list[str]
    obstacle_poses: np.ndarray
    time_to_goal_s: float | None
    cost_s: np.ndarray
    period_s: float
    check: SpaceTime
    final_error_m: float
    options: OnlineOptions
    targets_reached: int = 0
    n_targets: int = 1
    at_goal_at_end: bool = False
    extra: dict = field(default_factory=dict)
    track: RuckigTrack | None = None

    @property
    def reached_once(self) -> bool:
        """The end-effector came within the last target's tolerance at least once."""
        return self.time_to_goal_s is not None

    @property
    def success(self) -> bool:
        """Reached, held (at the goal at the end), and nothing touched at any time of the run."""
        return self.status == Status.REACHED

    @property
    def cycle_s(self) -> np.ndarray:
        return self.cost_s.sum(axis=1)

    @property
    def missed_cycles(self) -> int:
        return int(np.sum(self.cycle_s > self.period_s))

    def as_plan_result(self, robot) -> PlanResult:
        """The run as a :class:`~vfplan_pin.engine.result.PlanResult` at the control rate (for the report)."""
        ee = np.array([robot.ee_position(q) for q in self.q])
        sub = max(1, int(round(self.options.check_rate_hz / self.options.rate_hz)))
        clr = self.check.clearance_m
        per_step = clr[::sub] if len(clr) else np.full(len(self.q), math.inf)
        if len(clr) > 1:  # each control step: the least clearance of the samples up to it
            per_step = np.minimum(per_step, np.concatenate([[clr[0]], clr[1:].reshape(-1, sub).min(axis=1)]))
        hit = self.check.collision_time_s
        trace = Trace(n_carriers=0)
        trace.follow(self.q, ee)
        trace.step_times_s = list(self.cycle_s)
        trace.target_steps = [] if self.time_to_goal_s is None else [int(round(self.time_to_goal_s / self.period_s))]
        trace.collision_step = None if hit is None else int(math.floor(hit / self.period_s + 1e-9))
        return result_from_trace(trace, CollisionChecker(robot, []), status=self.status, method="vf-online",
                                 n_targets=self.n_targets, targets_reached=self.targets_reached,
                                 final_error_m=self.final_error_m, message=self.message,
                                 compute_time_s=float(self.cost_s.sum()), clearance_m=per_step)

    def metrics(self) -> dict:
        """The ``metrics.json`` content (JSON-safe)."""
        cyc = self.cycle_s * 1e6
        parts = {name: {"median": float(np.median(self.cost_s[:, i]) * 1e6),
                        "p99": float(np.percentile(self.cost_s[:, i], 99) * 1e6)}
                 for i, name in enumerate(COST_PARTS)}
        c = self.check
        fin = (lambda x: float(x) if x is not None and math.isfinite(x) else None)  # noqa: E731
        return {
            "robot": self.robot,
            "method": "vf-online",
            "status": str(self.status),
            "success": self.success,
            "message": self.message,
            "rate_hz": self.options.rate_hz,
            "duration_s": self.options.duration_s,
            "predict_s": self.options.predict_s,
            "extrapolate_s": self.options.extrapolate_s,
            "time_to_goal_s": fin(self.time_to_goal_s),
            "reached_once": self.reached_once,
            "at_goal_at_end": self.at_goal_at_end,
            "targets_reached": self.targets_reached,
            "targets": self.n_targets,
            "final_error_m": fin(self.final_error_m),
            "min_clearance_m": fin(c.min_clearance_m),
            "min_clearance_sampled_m": fin(c.min_sampled_m),
            "min_clearance_time_s": c.min_time_s,
            "min_clearance_pair": list(c.min_pair),
            "collision": None if c.collision_time_s is None else
            {"time_s": c.collision_time_s, "pair": list(c.collision_pair or ())},
            "check_rate_hz": self.options.check_rate_hz,
            "check_samples": c.samples,
            "check_refined_samples": c.refined,
            "check": CHECK_TEXT,
            "cycle_time_us": {"median": float(np.median(cyc)), "p99": float(np.percentile(cyc, 99)),
                              "max": float(np.max(cyc))},
            "cycle_cost_us": parts,
            "missed_cycles": self.missed_cycles,
            "cycles": int(len(cyc)),
            **self.extra,
        }


def run_online(problem: Problem, options: OnlineOptions | None = None,
               config: PlannerConfig | None = None, *, safety: SafetyParams | None = None,
               qp_solver: str | QPSolver | None = None, er_mode: str | None = None) -> OnlineResult:
    """Run the arm of ``problem`` online through its moving scene (see the module docstring).

    Args:
        problem: A built scenario (obstacles placed at t = 0; moving or not).
        options: Rate, duration, prediction, check rate, limit scales.
        config: Field, attraction and dynamics parameters (default the scenario's; the
            ellipsoid field is used whatever its ``method``).
        safety: Opt in to the safety layer (:mod:`vfplan_pin.engine.safety`) with these constants:
            the VF step's velocity is projected onto the velocity dampers of every obstacle, the arm
            itself and the joint limits before the filter (which then brakes each joint on its own,
            ``synchronization="none"``, as the layer's stopping distances assume); it replaces the guard.
        qp_solver: The layer's QP solver: a name of :data:`vfplan_pin.adapters.qp.SOLVERS` (default the
            faster) or a solver object.
        er_mode: Er of eq (10) among moving obstacles (:data:`vfplan_pin.forces.ellipsoid_force.ER_MODES`).
    """
    opt = options or OnlineOptions()
    if safety is None and opt.safety:
        safety = safety_params(opt)
    er_mode = er_mode or opt.er_mode
    if qp_solver is None:
        qp_solver = opt.qp_solver
    robot = problem.robot
    check_motions([ob.spec for ob in problem.obstacles], opt)
    period = opt.period_s
    base = config or problem.planner
    cfg = base.replace(dynamics=dataclasses.replace(base.dynamics, dt=opt.time_scale * period))
    obstacles = problem.obstacles
    # the field's scene: the obstacles now, and (predict_s > 0) each moving one predict_s ahead
    ahead = opt.predict_s or opt.extrapolate_s
    ghosts = [build_obstacle(dataclasses.replace(ob.spec, name=f"{ob.name}@+{ahead:g}s"), problem.source)
              for ob in obstacles if ob.spec.motion is not None] if ahead > 0 else []
    field_obs = list(obstacles) + ghosts
    scene_now = MovingScene(obstacles)
    check_scene = MovingScene(obstacles)  # the judge's, made while the obstacles are where they were built
    scene_ahead = (MovingScene(ghosts, lookahead_s=opt.predict_s, extrapolate_s=opt.extrapolate_s)
                   if ghosts else None)
    checker = problem.checker or CollisionChecker(robot, obstacles, problem.allowed_contacts)
    engine = build_engine(robot, field_obs, cfg, problem.allowed_contacts, checker, field=EllipsoidFieldForce)
    fieldf = engine.assembly.field
    assert isinstance(fieldf, EllipsoidFieldForce)  # built with field=EllipsoidFieldForce
    twists = np.zeros((len(field_obs), 9))
    fieldf.enable_relative_velocity(twists, vmax=opt.time_scale * float(robot.vmax), mode=er_mode)
    prox = fieldf.proximity
    n_now = len(obstacles)

    class _Relay:
        """Passes a scene's moves and twists on to the field (ghosts sit after the obstacles)."""

        def __init__(self, scene: MovingScene, offset: int):
            self.scene, self.offset = scene, offset

        def obstacles_moved(self, indices) -> None:
            off = self.offset
            twists[off:off + len(self.scene.obstacles)] = self.scene.twists
            prox.obstacles_moved([off + i for i in indices])

    scene_now.attach(_Relay(scene_now, 0))
    if scene_ahead is not None:
        scene_ahead.attach(_Relay(scene_ahead, n_now))
    twists[:n_now] = scene_now.twists
    if scene_ahead is not None:
        twists[n_now:] = scene_ahead.twists

    limits = TimingLimits.for_robot(robot, opt.velocity_scale, opt.acceleration_scale)
    start = np.asarray(problem.start, float)
    targets = list(problem.targets)
    stepper = OnlineStepper(engine, start, targets, period, np.asarray(limits.velocity),
                            np.asarray(limits.acceleration))
    filt = OnlineFilter(limits, period, start, synchronization="none" if safety is not None else "time")
    guard = None
    layer = None
    if safety is not None:  # the safety layer (opt-in): it does the guard's work too
        name = qp_solver if isinstance(qp_solver, str) else DEFAULT_SOLVER
        solver = make_qp_solver(name, robot.nq) if qp_solver is None or isinstance(qp_solver, str) else qp_solver
        layer = build_safety_layer(robot, obstacles, solver, soft_solver=make_qp_solver(name, robot.nq),
                                   velocity_limit=np.asarray(limits.velocity),
                                   acceleration_limit=np.asarray(limits.acceleration),
                                   jerk_limit=np.asarray(limits.jerk), period_s=period, twists=scene_now.twists,
                                   allowed_contacts=problem.allowed_contacts, params=safety)
        layer_cost = np.zeros((int(round(opt.duration_s * opt.rate_hz)), 3))
    elif opt.guard:
        static = [ob for ob in obstacles if ob.spec.motion is None]
        guard = HaltGuard(CollisionChecker(robot, static, problem.allowed_contacts))
    replanner = (_StallReplanner(problem, opt, period) if opt.replan_stall_s > 0 else None)
    w0 = time.perf_counter()
    warm_up(stepper, filt, guard, [scene_now] + ([scene_ahead] if scene_ahead is not None else []), start, targets,
            period, limits)
    if layer is not None:
        layer.warm_up(start)
    warm_s = time.perf_counter() - w0
    n = int(round(opt.duration_s * opt.rate_hz))
    sub = int(round(opt.check_rate_hz / opt.rate_hz))
    nq = robot.nq
    Q = np.empty((n + 1, nq))
    QD = np.zeros((n + 1, nq))
    QDD = np.zeros((n + 1, nq))
    Q[0] = start
    fine = np.empty((n * sub + 1, nq))
    fine[0] = start
    fine_qd = np.zeros((n * sub + 1, nq))
    wanted = np.zeros((n, nq))  # each cycle's target velocity (the judge recomputes Ruckig's trajectory from it)
    cost = np.zeros((n, len(COST_PARTS)))
    t_goal: float | None = None
    clock = time.perf_counter
    sc = stepper.cost
    for k in range(n):
        t = k * period
        c0 = clock()
        scene_now.update(t)
        if scene_ahead is not None:
            scene_ahead.update(t)
        c1 = clock()
        qd_des = stepper.step(k, filt.q, filt.qd)
        g0 = clock()
        if guard is not None:
            f = guard.scale(filt.q, qd_des)
            if f < 1.0:
                qd_des *= f
        elif layer is not None:
            qd_des = layer.step(filt.q, filt.qd, filt.qdd, t, qd_des)
            lc = layer.cost
            layer_cost[k] = (lc.kinematics, lc.rows, lc.qp)
        c2 = clock()
        filt.update(qd_des)
        c3 = clock()
        wanted[k] = qd_des
        row = cost[k]
        row[0] = c1 - c0
        row[1], row[2], row[3], row[4] = sc.kinematics, sc.distances, sc.forces, sc.dynamics
        row[5] = c3 - c2
        row[6] = c2 - g0
        if stepper.reached and t_goal is None:
            t_goal = t
        if replanner is not None and not stepper.reached:
            replanner.cycle(k, t, filt.q, stepper)
        Q[k + 1], QD[k + 1], QDD[k + 1] = filt.q, filt.qd, filt.qdd
        at = k * sub
        for j in range(1, sub):
            fine[at + j], fine_qd[at + j] = filt.within_cycle_state(j * period / sub)
        fine[at + sub] = filt.q
        fine_qd[at + sub] = filt.qd
    if replanner is not None:
        extra_replan = replanner.summary()
    else:
        extra_replan = {}
    times = np.arange(n + 1) * period
    # the judge, after the loop: the robot at t against the obstacles at t
    check_scene.attach(checker)
    fine_t = np.arange(n * sub + 1) * (period / sub)
    track = RuckigTrack(limits, period, (Q[:-1], QD[:-1], QDD[:-1]), wanted, fine, fine_qd,
                        synchronization="none" if safety is not None else "time")
    j0 = time.perf_counter()
    check = space_time_check(checker, check_scene, fine_t, fine, track)
    judge_s = time.perf_counter() - j0
    check_scene.update(0.0)  # leave the scene as built
    scene_now.update(0.0)
    moving = [ob for ob in obstacles if ob.spec.motion is not None]
    poses = np.zeros((len(moving), n + 1, 7))
    for i, ob in enumerate(moving):
        for k, t in enumerate(times):
            p = ob.spec.pose_at(float(t))
            poses[i, k, :3] = p.position
            poses[i, k, 3:] = p.quaternion
    ee_end = robot.ee_position(Q[-1])
    final_err = float(np.linalg.norm(np.asarray(targets[-1].position) - ee_end))
    reached_n = len(stepper.reference.reached_steps) if not stepper.reached else len(targets)
    at_end = final_err <= float(targets[-1].tolerance)
    if check.collision_time_s is not None:
        a, b = check.collision_pair or ("", "")
        status = Status.COLLISION
        msg = f"collision at t = {check.collision_time_s:.3f} s: {a} touches {b}"
    elif t_goal is not None and at_end:
        status = Status.REACHED
        msg = (f"reached the goal at t = {t_goal:.2f} s and held it, never touching anything (min clearance "
               f"{check.min_clearance_m * 1000:.1f} mm, near t = {check.min_time_s:.2f} s)")
    elif t_goal is not None:
        status = Status.NOT_HELD
        msg = (f"reached the goal at t = {t_goal:.2f} s but did not hold it: {final_err * 1000:.1f} mm from it at "
               f"the end (tolerance {targets[-1].tolerance * 1000:g} mm, pushed off or overshot); nothing touched")
    else:
        status = Status.NOT_REACHED
        msg = (f"not reached in {opt.duration_s:g} s: {final_err * 1000:.1f} mm from target {reached_n + 1} "
               "at the end")
    return OnlineResult(status=status, message=msg, robot=robot.name, times=times, q=Q, qd=QD, qdd=QDD,
                        obstacle_names=[ob.name for ob in moving], obstacle_poses=poses, time_to_goal_s=t_goal,
                        cost_s=cost, period_s=period, check=check, final_error_m=final_err, options=opt,
                        targets_reached=reached_n, n_targets=len(targets), at_goal_at_end=at_end, track=track,
                        extra={"velocity_limits_rad_s": list(limits.velocity), "warm_up_s": warm_s,
                               "check_time_s": judge_s, **extra_replan,
                               **({"guard_halts": guard.halts, "guard_slowdowns": guard.slowdowns}
                                  if guard is not None else {}),
                               **(_layer_extra(layer, layer_cost) if layer is not None else {})})


def safety_params(opt: OnlineOptions) -> SafetyParams:
    """The safety layer's constants of ``opt``: its moving-obstacle dampers (also the other arms')."""
    moving = DamperParams(di=opt.moving_di_m, ds=opt.moving_ds_m, xi=opt.moving_xi_m_s, max_margin=opt.moving_di_m)
    return SafetyParams(moving=moving, arms=moving)


def _layer_extra(layer: SafetyLayer, cost: np.ndarray) -> dict:
    """The safety layer's counts and its cost split [us] (the ``guard`` column of the cycle cost is its total)."""
    us = cost * 1e6
    return {"safety": layer.stats.as_dict(),
            "safety_cost_us": {name: {"median": float(np.median(us[:, i])), "p99": float(np.percentile(us[:, i], 99))}
                               for i, name in enumerate(("kinematics", "rows", "qp"))},
            "qp_solver": layer.solver.name}


def check_motions(specs, options: OnlineOptions) -> None:
    """Refuse a scene whose sinusoids the check would sample fewer than
    :data:`~vfplan_pin.model.motion.CHECK_SAMPLES_PER_PERIOD` times per period.

    Args:
        specs: The scene's :class:`~vfplan_pin.model.obstacles.ObstacleSpec` s.

    Raises:
        ConfigError: on ``OnlineOptions.check_rate_hz``, naming the obstacle.
    """
    for ob in specs:
        m = ob.motion
        if isinstance(m, SinusoidMotion) and m.period * options.check_rate_hz < CHECK_SAMPLES_PER_PERIOD - 1e-9:
            raise ConfigError("OnlineOptions.check_rate_hz", f"at least {CHECK_SAMPLES_PER_PERIOD} samples per period "
                              f"of obstacle {ob.name!r}'s sinusoid ({m.period:g} s): a rate >= "
                              f"{CHECK_SAMPLES_PER_PERIOD / m.period:g} Hz", options.check_rate_hz)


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
                          np.asarray(limits.acceleration))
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
    """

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
        from vfplan_pin.engine.result import Target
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
            self.pending = (k + 1 + int(math.ceil(wall / self.period)), tg, rests)

    def summary(self) -> dict:
        return {"replans": self.replans, "replans_found": self.found,
                "replan_time_s": {"median": float(np.median(self.plan_times)) if self.plan_times else None,
                                  "max": float(max(self.plan_times)) if self.plan_times else None}}
