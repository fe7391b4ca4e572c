"""Online execution among moving obstacles (``vfplan run``): the closed loop at the control rate.

Each control cycle of period T (simulated real time t = k T), the one online driver
(:mod:`~vfplan_pin.methods.online_loop`, the same for one arm and several):

1. the obstacles are moved, in place, to where they are at t (a
   :class:`~vfplan_pin.model.scene_motion.MovingScene`; nothing of the
   future: ``predict_s`` > 0 adds, for the field only, each moving obstacle
   where it will be ``predict_s`` later, reported apart; ``extrapolate_s`` > 0
   where its present twist takes it);
2. one virtual-force step at the arm's commanded state
   (:class:`~vfplan_pin.engine.online.OnlineStepper`; Er of eq (10) relative to
   each obstacle, ``er_mode``);
3. the safety layer (``safety``, :mod:`vfplan_pin.engine.safety`): the step's joint
   velocity projected onto the velocity dampers of every obstacle and of the arm
   itself, and the joint rows, by one QP; without it, HaltGuard (``guard``);
4. one Ruckig online update towards that joint velocity
   (:class:`~vfplan_pin.adapters.online_filter.OnlineFilter`), which keeps the
   velocity, acceleration and jerk limits.

The constants come from the options' ``profile`` (:data:`~vfplan_pin.config.PROFILES`):
the ``online`` profile's field constants on every planner field the scenario's
``planner:`` does not set (:func:`online_config`).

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

from vfplan_pin.adapters.online_filter import RuckigTrack
from vfplan_pin.config import OnlineOptions, PlannerConfig, profile_planner
from vfplan_pin.engine.online import COST_PARTS
from vfplan_pin.engine.problem import Problem
from vfplan_pin.engine.result import PlanResult, Status
from vfplan_pin.engine.safety import DamperParams, SafetyParams
from vfplan_pin.engine.trace import Trace, result_from_trace
from vfplan_pin.errors import ConfigError
from vfplan_pin.methods.online_loop import (
    REPLAN_BUDGET_S,
    REPLAN_PROGRESS_M,
    REPLAN_WAYPOINT_TOLERANCE_M,
    drive,
    warm_up,
)
from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.model.motion import CHECK_SAMPLES_PER_PERIOD, SinusoidMotion
from vfplan_pin.model.scene_motion import MovingScene
from vfplan_pin.model.space_time import SpaceTime, space_time, space_time_check

__all__ = ["OnlineOptions", "OnlineResult", "run_online", "space_time", "space_time_check", "SpaceTime",
           "check_motions", "warm_up", "safety_params", "online_config", "obstacle_poses", "CHECK_TEXT",
           "REPLAN_PROGRESS_M", "REPLAN_BUDGET_S", "REPLAN_WAYPOINT_TOLERANCE_M"]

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
        """Each cycle's compute time, its parts summed [s]."""
        return self.cost_s.sum(axis=1)

    @property
    def missed_cycles(self) -> int:
        """Cycles whose compute time exceeded the control period."""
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
            "options": dataclasses.asdict(self.options),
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
               qp_solver: str | None = None, er_mode: str | None = None) -> OnlineResult:
    """Run the arm of ``problem`` online through its moving scene (see the module docstring).

    The loop is the one of every online run, one arm or several (:func:`~vfplan_pin.methods.online_loop.drive`).

    Args:
        problem: A built scenario (obstacles placed at t = 0; moving or not).
        options: Rate, duration, look-ahead, safety layer, check rate, limit scales (default
            ``OnlineOptions()``: the ``online`` profile).
        config: Field, attraction and dynamics parameters, used as they are (default: the problem's,
            with the profile's constants on the fields its scenario's ``planner:`` did not set,
            :func:`~vfplan_pin.config.profile_planner`; the ellipsoid field whatever its ``method``).
        safety: The safety layer's constants (default from ``options``: :func:`safety_params`); given,
            the layer is on whatever ``options.safety`` says.
        qp_solver: The layer's QP solver by name (default ``options.qp_solver``).
        er_mode: Er of eq (10) among moving obstacles (default ``options.er_mode``).
    """
    opt = options or OnlineOptions()
    changes: dict = {}
    if safety is not None and not opt.safety:
        changes["safety"] = True
    if qp_solver is not None:
        changes["qp_solver"] = qp_solver
    if er_mode is not None:
        changes["er_mode"] = er_mode
    if changes:
        opt = dataclasses.replace(opt, **changes)
    robot = problem.robot
    check_motions([ob.spec for ob in problem.obstacles], opt)
    cfg = online_config(problem.planner, getattr(problem, "planner_keys", None), opt, config)
    run = drive([""], [problem], problem.obstacles, opt, [cfg], safety or safety_params(opt))
    arm = run.arms[0]
    n, sub, period = run.n, run.sub, run.period
    obstacles = problem.obstacles
    checker = problem.checker or CollisionChecker(robot, obstacles, problem.allowed_contacts)
    # the judge, after the loop: the robot at t against the obstacles at t
    check_scene = MovingScene(obstacles)
    check_scene.attach(checker)
    times = np.arange(n + 1) * period
    fine_t = np.arange(n * sub + 1) * (period / sub)
    track = RuckigTrack(arm.limits, period, (arm.Q[:-1], arm.QD[:-1], arm.QDD[:-1]), arm.wanted, arm.fine,
                        arm.fine_qd, synchronization=arm.synchronization)
    j0 = time.perf_counter()
    check = space_time_check(checker, check_scene, fine_t, arm.fine, track)
    judge_s = time.perf_counter() - j0
    check_scene.update(0.0)  # leave the scene as built
    moving = [ob for ob in obstacles if ob.spec.motion is not None]
    poses = obstacle_poses(moving, times)
    targets = arm.targets
    Q = arm.Q
    ee_end = robot.ee_position(Q[-1])
    final_err = float(np.linalg.norm(np.asarray(targets[-1].position) - ee_end))
    stepper = arm.stepper
    reached_n = len(stepper.reference.reached_steps) if not stepper.reached else len(targets)
    at_end = final_err <= float(targets[-1].tolerance)
    t_goal = arm.t_goal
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
    return OnlineResult(status=status, message=msg, robot=robot.name, times=times, q=Q, qd=arm.QD, qdd=arm.QDD,
                        obstacle_names=[ob.name for ob in moving], obstacle_poses=poses, time_to_goal_s=t_goal,
                        cost_s=run.cost, period_s=period, check=check, final_error_m=final_err, options=opt,
                        targets_reached=reached_n, n_targets=len(targets), at_goal_at_end=at_end, track=track,
                        extra={**arm.extra(), "warm_up_s": run.warm_s, "check_time_s": judge_s,
                               "field": {"k_f": cfg.field.k_f, "k_att": cfg.attraction.k_att}})


def online_config(planner: PlannerConfig, chosen: frozenset[str] | None, opt: OnlineOptions,
                  config: PlannerConfig | None = None) -> PlannerConfig:
    """Choose the planner parameters of an online run.

    ``config`` as it is, else ``planner`` with ``opt.profile``'s constants where ``chosen`` (the
    fields a scenario set) leaves them free; eq (15)'s step the cycle's (``time_scale`` periods) [s].
    """
    base = config if config is not None else profile_planner(opt.profile, planner, chosen)
    return base.replace(dynamics=dataclasses.replace(base.dynamics, dt=opt.time_scale * opt.period_s))


def obstacle_poses(moving: list, times: np.ndarray) -> np.ndarray:
    """(len(moving), len(times), 7): each moving obstacle's pose (position [m], quaternion x y z w) at ``times``."""
    poses = np.zeros((len(moving), len(times), 7))
    for i, ob in enumerate(moving):
        for k, t in enumerate(times):
            p = ob.spec.pose_at(float(t))
            poses[i, k, :3] = p.position
            poses[i, k, 3:] = p.quaternion
    return poses


def safety_params(opt: OnlineOptions) -> SafetyParams:
    """The safety layer's constants of ``opt``: its moving-obstacle dampers (also the other arms')."""
    moving = DamperParams(di=opt.moving_di_m, ds=opt.moving_ds_m, xi=opt.moving_xi_m_s, max_margin=opt.moving_di_m)
    return SafetyParams(moving=moving, arms=moving)


def check_motions(specs, options: OnlineOptions) -> None:
    """Refuse a scene whose sinusoids the check would sample too sparsely.

    Fewer than :data:`~vfplan_pin.model.motion.CHECK_SAMPLES_PER_PERIOD` samples per period.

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
