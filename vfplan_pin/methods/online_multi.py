"""Several arms online in one cell (``vfplan run`` on a scenario with ``arms:``): all stepped in the same cycle.

The loop is the one driver of every online run (:mod:`~vfplan_pin.methods.online_loop`,
one arm being N = 1): every arm's field also sees every other arm's ellipsoid covers as
moving capsules (:class:`~vfplan_pin.model.arms.ArmCapsules`, with their twists, Er of
eq (10) relative to the other arm's link); with the safety layer, every other arm is a
set of damper pairs like any obstacle
(:class:`~vfplan_pin.engine.safety.dampers.ArmDamper`: its witness points move at that
arm's commanded ``J qd``).  Every option applies to every arm (look-ahead, Er mode, the
layer or the guard, the limit scales); ``replan_stall_s`` is refused (its global plan
would not see the other arms).  All arms see each other at the same t, so the order of
the arms does not matter.

After the run, the judge, at ``check_rate_hz`` (Coal, exact): each arm at t
against the scene at t, self-collision included (the arm's own
:class:`~vfplan_pin.model.collision.CollisionChecker`,
:func:`~vfplan_pin.model.space_time.space_time_check`), and every collision
geometry of each arm against every one of each other arm
(:class:`~vfplan_pin.model.arms.ArmArmChecker`; meshes as their convex hulls,
conservative).  A touch at any sampled time is status ``collision`` with its
time and pair (``arm:link`` vs ``arm:link`` or an obstacle).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from vfplan_pin.adapters.online_filter import RuckigTrack
from vfplan_pin.config import OnlineOptions, PlannerConfig
from vfplan_pin.engine.online import COST_PARTS
from vfplan_pin.engine.result import Status
from vfplan_pin.engine.safety import SafetyParams
from vfplan_pin.io.multi_arm import MultiProblem
from vfplan_pin.methods.online import check_motions, obstacle_poses, online_config, safety_params
from vfplan_pin.methods.online_loop import drive
from vfplan_pin.model.arms import ArmArmChecker
from vfplan_pin.model.collision import geometry_reach
from vfplan_pin.model.scene_motion import MovingScene
from vfplan_pin.model.space_time import PiecewiseLinearTrack, SpaceTime, Track, judge, space_time_check

__all__ = ["ArmRun", "MultiOnlineResult", "run_online_multi", "arm_arm_check", "MULTI_COST_PARTS"]

#: The parts of a multi-arm cycle's cost, in order (seconds each; the arms' parts summed over the arms): the
#: one driver's (:data:`~vfplan_pin.engine.online.COST_PARTS`; ``arms`` moves the arms' capsules).
MULTI_COST_PARTS = COST_PARTS


def arm_arm_check(checker: ArmArmChecker, times: np.ndarray, qs: list[np.ndarray],
                  tracks: list[Track] | None = None) -> SpaceTime:
    """Exact arm-arm clearance at every time of the run, sound between the samples.

    Arm a is at ``qs[a][i]`` [rad] at ``times[i]`` [s]; pairs are named ``arm:link``
    (:func:`~vfplan_pin.model.space_time.judge`).

    A point of geometry i of arm a moves at most ``R_a[i] . |qd_a|``
    (:func:`~vfplan_pin.model.collision.geometry_reach`), so the distance of a pair of two arms'
    geometries changes at most at the sum of its two geometries' bounds.

    Args:
        tracks: Each arm's motion between the samples (default: straight between them).
    """
    trs: list[Track] = list(tracks) if tracks is not None else [PiecewiseLinearTrack(times, q) for q in qs]
    reach = [geometry_reach(r) for r in checker.robots]
    rows = checker.pair_rows
    n_arms = len(trs)

    def evaluate(t: float, i: int | None, pairs: bool):
        states = [tr.state(t, i) for tr in trs]
        q = [s[0] for s in states]
        qd = [s[1] for s in states]
        if pairs:
            c, D = checker.pair_bounds(q)
            return c.distance, (c.a, c.b), D, qd
        c = checker.clearance(q)
        return c.distance, (c.a, c.b), None, qd

    def rates(a: float, xa, b: float, xb) -> np.ndarray:
        per_geom = [reach[k] @ trs[k].velocity_bound(a, b, xa[k], xb[k]) for k in range(n_arms)]
        if not len(rows):
            return np.zeros(0)
        return np.array([per_geom[ra][gi] + per_geom[rb][gj] for ra, gi, rb, gj in rows.tolist()])

    return judge(times, evaluate, rates)


@dataclass
class ArmRun:
    """One arm's part of a multi-arm run.

    Attributes:
        name, robot: The arm's name and robot name.
        joint_names: Its joints.
        q, qd, qdd: Its command at the control rate, (n, nq) [rad, rad/s, rad/s^2].
        time_to_goal_s: When its end-effector first came within its last target's tolerance [s].
        check: Its space-time check against the scene, self-collision included (pairs prefixed ``arm:``).
        final_error_m: End-effector distance to its last target at the end [m].
    """

    name: str
    robot: str
    joint_names: tuple[str, ...]
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    time_to_goal_s: float | None
    check: SpaceTime
    final_error_m: float
    targets_reached: int
    n_targets: int
    at_goal_at_end: bool
    tolerance_m: float = 0.0
    extra: dict = field(default_factory=dict)

    @property
    def status(self) -> Status:
        """The run's outcome.

        ``collision``, ``reached`` (reached and at the goal at the end), ``not_held`` (reached, away
        from the goal at the end) or ``not_reached``.
        """
        if self.check.collision_time_s is not None:
            return Status.COLLISION
        if self.time_to_goal_s is None:
            return Status.NOT_REACHED
        return Status.REACHED if self.at_goal_at_end else Status.NOT_HELD


@dataclass
class MultiOnlineResult:
    """What ``vfplan run`` did on a multi-arm scenario.

    Attributes:
        status: ``collision`` (something touched, at a time the sound space-time check found: an
            arm and the scene, an arm and itself, two arms), ``reached`` (every arm reached its goal
            and is at it at the end, nothing touched), ``not_held`` (every arm reached its goal,
            nothing touched, but one is away from it at the end: pushed off, or overshot) or ``not_reached``.
        times: The control times [s], (n,).
        arms: Each arm's run.
        arm_arm: The space-time arm-arm check.
        obstacle_names, obstacle_poses: Each moving scene obstacle's pose at ``times``, (n_moving, n, 7).
        cost_s: (n - 1, len(MULTI_COST_PARTS)) wall time of each cycle's parts, summed over the arms [s].
        cycle_wall_s: (n - 1,) wall time of each whole cycle, every arm [s].
    """

    status: Status
    message: str
    times: np.ndarray
    arms: list[ArmRun]
    arm_arm: SpaceTime
    obstacle_names: list[str]
    obstacle_poses: np.ndarray
    cost_s: np.ndarray
    cycle_wall_s: np.ndarray
    period_s: float
    options: OnlineOptions
    extra: dict = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """Whether the run is :attr:`~vfplan_pin.engine.result.Status.REACHED`."""
        return self.status == Status.REACHED

    @property
    def missed_cycles(self) -> int:
        """Cycles whose whole compute time (every arm) exceeded the period."""
        return int(np.sum(self.cycle_wall_s > self.period_s))

    def metrics(self) -> dict:
        """The ``metrics.json`` content (JSON-safe)."""
        fin = (lambda x: float(x) if x is not None and math.isfinite(x) else None)  # noqa: E731
        cyc = self.cycle_wall_s * 1e6
        parts = {name: {"median": float(np.median(self.cost_s[:, i]) * 1e6),
                        "p99": float(np.percentile(self.cost_s[:, i], 99) * 1e6)}
                 for i, name in enumerate(MULTI_COST_PARTS)}

        def st(c: SpaceTime) -> dict:
            return {"min_clearance_m": fin(c.min_clearance_m), "min_clearance_sampled_m": fin(c.min_sampled_m),
                    "refined_samples": c.refined, "min_clearance_time_s": c.min_time_s,
                    "min_clearance_pair": list(c.min_pair),
                    "collision": None if c.collision_time_s is None else
                    {"time_s": c.collision_time_s, "pair": list(c.collision_pair or ())}}

        return {
            "method": "vf-online-multi",
            "status": str(self.status),
            "success": self.success,
            "message": self.message,
            "rate_hz": self.options.rate_hz,
            "duration_s": self.options.duration_s,
            "options": dataclasses.asdict(self.options),
            "arms": {a.name: {"robot": a.robot, "status": str(a.status), "time_to_goal_s": fin(a.time_to_goal_s),
                              "reached_once": a.time_to_goal_s is not None,
                              "targets_reached": a.targets_reached, "targets": a.n_targets,
                              "final_error_m": fin(a.final_error_m), "at_goal_at_end": a.at_goal_at_end,
                              **st(a.check), **a.extra} for a in self.arms},
            "arm_arm": st(self.arm_arm),
            "check_rate_hz": self.options.check_rate_hz,
            "check_samples": self.arm_arm.samples,
            "check": "Coal signed distance at t: each arm against the scene at t (self-collision included), "
                     "every arm's collision geometry against every other arm's (meshes as convex hulls); sound "
                     "between the samples (rates bounded, intervals not proven clear bisected); min_clearance_m "
                     "a proven lower bound over continuous time, min_clearance_sampled_m the least exact distance",
            "cycle_time_us": {"median": float(np.median(cyc)), "p99": float(np.percentile(cyc, 99)),
                              "max": float(np.max(cyc))},
            "cycle_cost_us": parts,
            "missed_cycles": self.missed_cycles,
            "cycles": int(len(cyc)),
            **self.extra,
        }


def run_online_multi(problem: MultiProblem, options: OnlineOptions | None = None,
                     config: PlannerConfig | None = None, *, safety: SafetyParams | None = None) -> MultiOnlineResult:
    """Run every arm of ``problem`` online in the same cycles.

    The one driver, :func:`~vfplan_pin.methods.online_loop.drive`; see the module docstring.

    Args:
        problem: A built multi-arm scenario.
        options: As for one arm (every option applies to every arm; ``replan_stall_s`` must be 0).
        config: Field, attraction and dynamics parameters, used as they are (default the scenario's,
            with the profile's constants where its ``planner:`` leaves them free; the ellipsoid field
            whatever its ``method``).
        safety: The safety layer's constants (default from ``options``); given, the layer is on.

    Raises:
        ConfigError: ``options.replan_stall_s`` > 0 (its global plan would not see the other arms).
    """
    opt = options or OnlineOptions()
    if safety is not None and not opt.safety:
        opt = dataclasses.replace(opt, safety=True)
    check_motions([ob.spec for ob in problem.obstacles], opt)
    scenario = problem.scenario
    cfg = online_config(scenario.planner, getattr(scenario, "planner_keys", None), opt, config)
    obstacles = problem.obstacles
    run = drive(problem.names, problem.arms, obstacles, opt, [cfg] * len(problem.arms),
                safety or safety_params(opt))
    arms = run.arms
    n, sub, period = run.n, run.sub, run.period
    times = np.arange(n + 1) * period
    fine_t = np.arange(n * sub + 1) * (period / sub)
    # the judge, after the loop
    runs: list[ArmRun] = []
    tracks: list[Track] = []
    for a in arms:
        checker = a.problem.checker
        assert checker is not None  # build_problem builds it
        check_scene = MovingScene(obstacles)
        check_scene.attach(checker)
        track = RuckigTrack(a.limits, period, (a.Q[:-1], a.QD[:-1], a.QDD[:-1]), a.wanted, a.fine, a.fine_qd,
                            synchronization=a.synchronization)
        tracks.append(track)
        st = space_time_check(checker, check_scene, fine_t, a.fine, track)
        check_scene.update(0.0)
        st.min_pair = (f"{a.name}:{st.min_pair[0]}", _obstacle_or_link(a.name, st.min_pair[1], obstacles))
        if st.collision_pair is not None:
            st.collision_pair = (f"{a.name}:{st.collision_pair[0]}",
                                 _obstacle_or_link(a.name, st.collision_pair[1], obstacles))
        ee_end = a.robot.ee_position(a.Q[-1])
        final_err = float(np.linalg.norm(np.asarray(a.targets[-1].position) - ee_end))
        reached_n = len(a.stepper.reference.reached_steps) if not a.stepper.reached else len(a.targets)
        runs.append(ArmRun(name=a.name, robot=a.robot.name, joint_names=a.robot.joint_names, q=a.Q, qd=a.QD,
                           qdd=a.QDD, time_to_goal_s=a.t_goal, check=st, final_error_m=final_err,
                           targets_reached=reached_n, n_targets=len(a.targets),
                           at_goal_at_end=final_err <= float(a.targets[-1].tolerance),
                           tolerance_m=float(a.targets[-1].tolerance), extra=a.extra()))
    aa = arm_arm_check(ArmArmChecker(problem.names, [a.robot for a in arms]), fine_t, [a.fine for a in arms],
                       tracks)
    moving = [ob for ob in obstacles if ob.spec.motion is not None]
    poses = obstacle_poses(moving, times)
    hits = [(r.check.collision_time_s, r.check.collision_pair) for r in runs if r.check.collision_time_s is not None]
    if aa.collision_time_s is not None:
        hits.append((aa.collision_time_s, aa.collision_pair))
    least = min((r.check.min_clearance_m for r in runs), default=math.inf)
    if hits:
        t_hit, pair = min(hits, key=lambda h: h[0])
        a_name, b_name = pair or ("", "")
        status = Status.COLLISION
        msg = f"collision at t = {t_hit:.3f} s: {a_name} touches {b_name}"
    elif all(r.time_to_goal_s is not None and r.at_goal_at_end for r in runs):
        status = Status.REACHED
        msg = (f"every arm reached its goal ({', '.join(f'{r.name} at {r.time_to_goal_s:.2f} s' for r in runs)}) "
               f"and held it, never touching anything (min clearance {least * 1000:.1f} mm to the scene, "
               f"{aa.min_clearance_m * 1000:.1f} mm arm to arm)")
    elif all(r.time_to_goal_s is not None for r in runs):
        status = Status.NOT_HELD
        msg = "every arm reached its goal, but {} at the end: not held; nothing touched".format(
            ", ".join(f"{r.name} is {r.final_error_m * 1000:.1f} mm from its goal (tolerance "
                      f"{r.tolerance_m * 1000:g} mm)" for r in runs if not r.at_goal_at_end))
    else:
        missing = [r for r in runs if r.time_to_goal_s is None]
        status = Status.NOT_REACHED
        msg = "not reached in {:g} s: {}".format(
            opt.duration_s, ", ".join(f"{r.name} {r.final_error_m * 1000:.1f} mm from its target at the end"
                                      for r in missing))
    return MultiOnlineResult(status=status, message=msg, times=times, arms=runs, arm_arm=aa,
                             obstacle_names=[ob.name for ob in moving], obstacle_poses=poses, cost_s=run.cost,
                             cycle_wall_s=run.cost.sum(axis=1), period_s=period, options=opt,
                             extra={"arm_obstacles": "capsules along each other arm's ellipsoid covers "
                                                     "(radius the cover's minor semi-axis)", "warm_up_s": run.warm_s,
                                    "field": {"k_f": cfg.field.k_f, "k_att": cfg.attraction.k_att}})


def _obstacle_or_link(arm: str, name: str, obstacles) -> str:
    """An obstacle's name as is, an arm's own link (a self pair) as ``arm:link``."""
    return name if any(ob.name == name for ob in obstacles) else f"{arm}:{name}"
