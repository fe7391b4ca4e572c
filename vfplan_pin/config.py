"""Frozen parameter objects, one per algorithm piece, each field's rule declared once.

Each field is declared with :func:`~vfplan_pin.params.param`: its default, its
range or choices and its unit, in one place.  The scenario YAML (``planner:``
and ``timing:``), ``vfplan run``'s and ``vfplan plan``'s flags and the sweeps
all read these declarations (:mod:`vfplan_pin.params`), so every default and
every rule lives here and nowhere else.  All values are SI: metres, seconds,
newtons, radians.

The defaults of :class:`PlannerConfig` reproduce the constants of Section IV of
the paper (dt = 0.1 s, Kf = 100, I = [200 200 200 100 100 1], k_sp = [.5 .5 .5
.001 .001 .001], Ks = 10, Kzero = 0.001, Katt = 200).  Two readings were needed:

* **Ks is per millimetre.**  Eq (2) with S_t in metres and Ks = 10 gives half
  force at S_t = ln(1/Kzero)/Ks = 0.69 m, so the joint springs win long before
  the target and the arm stalls (we measured about 0.2 m short on a UR5).  With
  S_t in millimetres the half-force distance is 0.69 mm and the arm converges.
  We keep SI inside and store ``k_s = 10 / 1 mm = 1e4 1/m``.
* **beta is not given.**  We take beta proportional to I, ``beta_i = I_i /
  tau_beta`` with ``tau_beta = 1 s`` (:data:`PAPER_DAMPING_TIME`), i.e. beta =
  [200 200 200 100 100 1] N m s/rad: every joint's velocity relaxes in 1 s =
  10 steps.  One shared beta cannot work: the wrist torques are ~10x smaller
  than the shoulder's, so a beta that keeps the shoulder calm freezes the
  wrist, and the arm cannot turn its tool into a hole.  The spring-damper part
  is integrated implicitly, so any beta >= 0 is stable (see
  :mod:`vfplan_pin.engine.eq15_dynamics`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Literal

from vfplan_pin.errors import ConfigError
from vfplan_pin.params import check_params, nested, param
from vfplan_pin.registry import METHOD_NAMES

__all__ = [
    "AttractionParams",
    "FieldParams",
    "DynamicsParams",
    "TerminationParams",
    "HybridParams",
    "PlannerConfig",
    "TimingOptions",
    "OnlineOptions",
    "PROFILES",
    "DEFAULT_PROFILE",
    "PROFILE_FIELDS",
    "ER_MODE_NAMES",
    "QP_SOLVER_NAMES",
    "profile_planner",
    "METHOD_NAMES",
    "TIMING_METHODS",
    "PAPER_DAMPING_TIME",
    "MAX_ONLINE_DURATION_S",
    "MAX_CHECK_SAMPLES",
    "paper_joint_vector",
]

#: The paper's beta is not given: beta_i = I_i / PAPER_DAMPING_TIME [s].
#: Measured on Task 1 (J1 = 120 deg start): tau_beta = 2 s overshoots into the
#: plate for some Vmax, 0.5 s freezes the wrist longer; 1 s reached the target
#: for every Vmax in {0.1, 0.2, 0.4} m/s.
PAPER_DAMPING_TIME = 1.0

#: ``timing.method`` names (those of :data:`vfplan_pin.adapters.timing.timed_path.METHODS`; a test keeps them equal).
TIMING_METHODS = ("blend", "rest-to-rest", "waypoints")

#: Longest online run [s] (memory: the trajectory is kept at the check rate).
MAX_ONLINE_DURATION_S = 600.0
#: Most times the space-time check of a run samples (``duration_s * check_rate_hz``; memory: the trajectory
#: and its velocities are kept at the check rate).
MAX_CHECK_SAMPLES = 2_000_000


def paper_joint_vector(n: int, arm: float, wrist: float, last: float) -> tuple[float, ...]:
    """Extend a paper per-joint constant to ``n`` joints.

    The paper gives 6-vectors shaped ``[arm, arm, arm, wrist, wrist, last]``
    (I = [200 200 200 100 100 1], k_sp = [.5 .5 .5 .001 .001 .001]).  For any
    ``n >= 3`` we keep the last three as the wrist and fill the rest with the arm
    value, e.g. a 7-DOF Panda gets I = [200 200 200 200 100 100 1].
    """
    if n < 3:
        return tuple([arm] * n)
    return tuple([arm] * (n - 3) + [wrist, wrist, last])


@dataclass(frozen=True, kw_only=True)
class AttractionParams:
    """Attractive force, eqs (1)-(4).

    Attributes:
        k_att: Force limit Katt [N].
        k_s: Shape constant Ks [1/m] (paper: 10 per mm = 1e4 per m).
        k_zero: Small positive constant Kzero [-].
        capture_radius_m: Within this distance [m] of the target, |F_att| of eq (2) is scaled by
            ``S_t / capture_radius_m``: it falls linearly to zero at the target (a quadratic
            potential near the goal, as in Khatib's conic-quadratic switch), so an arm that holds
            its goal online settles instead of chattering about it under eq (2)'s near-constant
            pull.  0 (default): eq (2) as in the paper.  The ``online`` profile sets it.
        capture_damping_n_s_m: Within the capture radius, a damping force ``-c v_ee`` [N] on the
            end-effector, c in [N s/m] and v_ee its velocity (the state's, so [m/s] of real time
            online): the velocity term of an operational-space PD (Khatib 1987), which lets the
            quadratic well be stiff (a small radius, to hold against a steady push) without the
            arm ringing about the goal behind the command filter's lag.  Its magnitude is capped
            at ``k_att``.  0 (default): none (the paper).  The ``online`` profile sets it.
        capture_damping_radius_m: Where the damping acts: within this distance [m] of the target,
            or within the capture radius if that is larger (0, the default: the capture radius).
            Wider than the well, it also catches an arm that swings through the well too fast to
            be stopped in it (a limit cycle under eq (2)'s constant pull outside).
    """

    k_att: float = param(200.0, gt=0.0, unit="N")
    k_s: float = param(1.0e4, gt=0.0, unit="1/m")
    k_zero: float = param(1.0e-3, gt=0.0)
    capture_radius_m: float = param(0.0, ge=0.0, le=1.0, unit="m")
    capture_damping_n_s_m: float = param(0.0, ge=0.0, le=1.0e6, unit="N s/m")
    capture_damping_radius_m: float = param(0.0, ge=0.0, le=1.0, unit="m")

    def __post_init__(self) -> None:
        check_params(self)


@dataclass(frozen=True, kw_only=True)
class FieldParams:
    """3D-F2 ellipsoid force field, eqs (10)-(14), (24).

    Attributes:
        k_f: Maximum repulsive force Kf [N] (paper: 100 for each ellipsoid).
        er_epsilon: Below this speed ratio Er [-] eq (12) is replaced by its
            Er -> 0 limit, a step at Cx = Kp: Kf inside D_min, Kf e^5 / (1 + e^5)
            = 0.9933 Kf on its surface, 0 outside.
        cancel_attraction: The second case of eq (24) on a link whose D_min is
            hit: ``True`` subtracts F_att at the link (literal), ``"support"``
            removes the attraction's torque on the joints carrying the link,
            ``False`` skips it (see :class:`~vfplan_pin.forces.ellipsoid_force.EllipsoidFieldForce`).
    """

    k_f: float = param(100.0, gt=0.0, unit="N")
    er_epsilon: float = param(1.0e-6, gt=0.0)
    cancel_attraction: bool | str = param(True, choices=(True, False, "support"))

    def __post_init__(self) -> None:
        check_params(self)


@dataclass(frozen=True, kw_only=True)
class DynamicsParams:
    """Spring-damper joint dynamics, eq (15): tau = I qdd + beta qd + k_sp (q - q_rest).

    Attributes:
        mode: ``"paper"`` uses the diagonal ``inertia``; ``"rigid_body"`` uses
            Pinocchio's joint-space inertia M(q) (CRBA), with no gravity.
        dt: Integration step [s] (pseudo-time; paper 0.1 s).
        inertia: Diagonal I [kg m^2] per joint; ``None`` = the paper's values
            extended by :func:`paper_joint_vector`.
        stiffness: k_sp [N m/rad] per joint; ``None`` = the paper's values.
        damping: beta [N m s/rad], one value or one per joint; ``None`` =
            ``inertia / PAPER_DAMPING_TIME`` (in ``rigid_body`` mode too).
    """

    mode: Literal["paper", "rigid_body"] = param("paper", choices=("paper", "rigid_body"))
    dt: float = param(0.1, gt=0.0, le=10.0, unit="s")
    inertia: tuple[float, ...] | None = param(None, kind="vector", ge=0.0, unit="kg m^2")
    stiffness: tuple[float, ...] | None = param(None, kind="vector", ge=0.0, unit="N m/rad")
    damping: float | tuple[float, ...] | None = param(None, kind="number_or_vector", ge=0.0, unit="N m s/rad")

    def __post_init__(self) -> None:
        check_params(self)

    def inertia_vector(self, n: int) -> tuple[float, ...]:
        """I per joint [kg m^2] for ``n`` joints."""
        return self.inertia if self.inertia is not None else paper_joint_vector(n, 200.0, 100.0, 1.0)

    def stiffness_vector(self, n: int) -> tuple[float, ...]:
        """k_sp per joint [N m/rad] for ``n`` joints."""
        return self.stiffness if self.stiffness is not None else paper_joint_vector(n, 0.5, 0.001, 0.001)

    def damping_vector(self, n: int) -> tuple[float, ...]:
        """Damping beta per joint [N m s/rad] for ``n`` joints."""
        if isinstance(self.damping, tuple):
            return self.damping
        if self.damping is None:
            return tuple(x / PAPER_DAMPING_TIME for x in self.inertia_vector(n))
        return tuple([float(self.damping)] * n)


@dataclass(frozen=True, kw_only=True)
class TerminationParams:
    """When a run stops (in a scenario, these keys sit directly in ``planner:``).

    Attributes:
        max_iterations: Hard cap on integration steps [-].
        stall_window: A run is ``stalled`` when the best end-effector error has
            not improved by ``stall_tolerance`` over this many steps [-].
        stall_tolerance: Progress that counts [m].
        max_time_s: Wall-clock budget [s] (``None``: none).
    """

    max_iterations: int = param(2000, ge=1, le=10_000_000)
    stall_window: int = param(150, ge=2, le=10_000_000)
    stall_tolerance: float = param(1.0e-3, gt=0.0, unit="m")
    max_time_s: float | None = param(None, kind="number", gt=0.0, unit="s")

    def __post_init__(self) -> None:
        check_params(self)


@dataclass(frozen=True, kw_only=True)
class HybridParams:
    """The hybrid and ompl methods (:mod:`vfplan_pin.methods.hybrid`).

    The global plan is OMPL's (certified); the hybrid's VF layer then bends it
    away from obstacles with the 3D-F2 field, as an elastic band
    (:mod:`vfplan_pin.engine.band`, whose module docstring gives the model and
    the rule that keeps a band only where it is provably no worse).

    Attributes:
        global_planner: An OMPL geometric planner by name (RRTConnect, RRT, PRM, ...; a scenario's
            name is checked against OMPL when the file is read).
        time_limit_s: Planning time budget per global plan [s]; with ``ompl_iterations``
            a wall-clock safety cap only.
        ompl_iterations: Iteration budget per global plan: OMPL stops after this many
            polls of its termination condition (RRTConnect polls once per iteration,
            so for a given seed the outcome does not depend on the machine's speed);
            ``None``: no iteration budget, ``time_limit_s`` alone
            (:func:`vfplan_pin.adapters.ompl.global_plan.plan_global`'s ``iterations``).
        max_replans: ``hybrid``: global plans tried again, with a new seed, when one finds no path.
        ik_restarts: IK random restarts.
        ik_solutions: IK solutions to collect (the one nearest the current configuration is used).
        goal_margin_m: Clearance an IK goal configuration must have [m].
        path_margin_m: Clearance every state of the global path must have [m] (0: collision-free).
        band_iterations: Elastic-band iterations of the VF layer (0: the global path as it is).
        band_spacing_rad: Joint spacing of the band's configurations [rad].
        band_contraction: The band's internal springs' step gain, in (0, 0.5].
        band_step_rad: Largest step of a fully pushed band configuration per iteration [rad].
        band_er: The band's speed ratio Er of eq (10) [-] (a band has no speed; Er = 0 would make the
            field a step at D_min).

    The band's defaults were chosen on 20 MotionBenchMaker paths (Panda and UR5, 5 families x 2): 20
    iterations at 0.1 rad proved a larger clearance on 9 of 20 for 3.5x ompl's time, 10 at 0.15 rad on 9
    for 2.0x, 6 at 0.2 rad on 7 for 1.6x (measured here, same run).
    """

    global_planner: str = param("RRTConnect", check="ompl_planner")
    time_limit_s: float = param(2.0, gt=0.0, le=1.0e4, unit="s")
    ompl_iterations: int | None = param(None, kind="integer", ge=1, le=1_000_000_000)
    max_replans: int = param(3, ge=0, le=100)
    ik_restarts: int = param(200, ge=1, le=10_000)
    ik_solutions: int = param(4, ge=1, le=10_000)
    goal_margin_m: float = param(0.005, gt=0.0, le=1.0, unit="m")
    path_margin_m: float = param(0.0, ge=0.0, lt=1.0, unit="m")
    band_iterations: int = param(10, ge=0, le=10_000)
    band_spacing_rad: float = param(0.15, gt=0.0, le=1.0e4, unit="rad")
    band_contraction: float = param(0.25, gt=0.0, le=0.5)
    band_step_rad: float = param(0.02, gt=0.0, le=1.0e4, unit="rad")
    band_er: float = param(0.5, gt=0.0, le=1.0)

    def __post_init__(self) -> None:
        check_params(self)


@dataclass(frozen=True, kw_only=True)
class PlannerConfig:
    """Everything that configures one planning run (the scenario's ``planner:``).

    Attributes:
        method: A method of :data:`vfplan_pin.registry.METHODS` (the planner and its field).
        attraction, field, dynamics, termination, hybrid: The pieces' parameters.
        seed: Seed of every random choice of the run (IK restarts, OMPL) [-].
    """

    method: str = param("vf", choices=METHOD_NAMES)
    attraction: AttractionParams = nested(AttractionParams)
    field: FieldParams = nested(FieldParams)
    dynamics: DynamicsParams = nested(DynamicsParams)
    termination: TerminationParams = nested(TerminationParams, flat=True)
    hybrid: HybridParams = nested(HybridParams)
    seed: int = param(0, ge=0, le=2**63 - 1)

    def __post_init__(self) -> None:
        check_params(self)

    def replace(self, **changes) -> PlannerConfig:
        """A copy with ``changes`` (checked like a new object)."""
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True, kw_only=True)
class TimingOptions:
    """How a plan is timed (the scenario's ``timing:``; MoveIt-style scaling).

    Attributes:
        velocity_scale: Fraction of the velocity limits used, in (0, 1].
        acceleration_scale: Fraction of the acceleration (and jerk) limits used, in (0, 1].
        rate_hz: Sample rate of ``timed_trajectory.csv`` [Hz].
        method: How the path is timed: ``blend`` (through the corners, the
            default), ``rest-to-rest`` (stop at each corner) or ``waypoints``
            (stop at every planned waypoint).
        tolerance: Bound on the timed path's distance from the planned one
            [rad, joint space] (``blend`` and ``rest-to-rest``).
    """

    velocity_scale: float = param(1.0, gt=0.0, le=1.0)
    acceleration_scale: float = param(1.0, gt=0.0, le=1.0)
    rate_hz: float = param(250.0, gt=0.0, le=100_000.0, unit="Hz")
    method: str = param("blend", choices=TIMING_METHODS)
    tolerance: float = param(0.01, ge=0.0, le=1.0, unit="rad")

    def __post_init__(self) -> None:
        check_params(self)


#: The ``online`` profile's ``static_in_field`` (README, "Moving obstacles": measured both ways; off gained 4 UR5
#: crossings in RUN15 but left dynamic_ur5_swing 572 mm short, the arm folded back along the bench).
STATIC_IN_FIELD = True
#: The ``online`` profile's joint-limit push at the limit [N m] (``OnlineOptions.joint_push_n_m``): on the random
#: moving-obstacle problems the Panda had ended 5 of its 17 failures with joints pinned at their limits; 100 N m
#: freed 4 of them (RUN20: 37/50), 200 N m 3 (RUN21: 36/50; README, "Moving obstacles").
JOINT_PUSH_N_M = 100.0
#: The online run's profiles (``OnlineOptions.profile``, ``vfplan run --profile``): each gives the value of
#: every profile field of :class:`OnlineOptions` left unset (``None``) and of every planner constant a
#: scenario's ``planner:`` block does not set (:func:`profile_planner`; dotted paths of
#: :class:`PlannerConfig`).  ``online`` is the configuration the benchmarks measured best (README, "Moving
#: obstacles"); ``paper`` the paper's field constants (Kf 100 N < Katt 200 N) and ``vfplan run`` as it was
#: before the safety layer (time scale 3, no look-ahead, Er from ``|v_rel|``, HaltGuard).
PROFILES: dict[str, dict[str, dict[str, object]]] = {
    "online": {"online": {"time_scale": 4.0, "extrapolate_s": 0.5, "safety": True, "er_mode": "approach",
                          "arms_in_field": False, "static_in_field": STATIC_IN_FIELD, "static_k_f_n": 100.0,
                          "joint_push_n_m": JOINT_PUSH_N_M},
               "planner": {"field.k_f": 300.0, "attraction.k_att": 100.0, "attraction.capture_radius_m": 0.005,
                           "attraction.capture_damping_n_s_m": 300.0, "attraction.capture_damping_radius_m": 0.025}},
    "paper": {"online": {"time_scale": 3.0, "extrapolate_s": 0.0, "safety": False, "er_mode": "magnitude",
                         "arms_in_field": True, "static_in_field": True, "static_k_f_n": 0.0,
                         "joint_push_n_m": 0.0},
              "planner": {}},
}
#: The profile ``vfplan run`` uses when none is named.
DEFAULT_PROFILE = "online"
#: The ``online:`` fields a profile sets when they are left unset.
PROFILE_FIELDS = ("time_scale", "extrapolate_s", "safety", "er_mode", "arms_in_field", "static_in_field",
                  "static_k_f_n", "joint_push_n_m")
#: Er of eq (10) among moving obstacles (:data:`vfplan_pin.forces.ellipsoid_force.ER_MODES`; a test keeps
#: them equal).
ER_MODE_NAMES = ("approach", "magnitude", "paper")
#: The safety layer's QP solvers (:data:`vfplan_pin.adapters.qp.SOLVERS`; a test keeps them equal).
QP_SOLVER_NAMES = ("daqp", "proxsuite")


def profile_planner(profile: str, planner: PlannerConfig, chosen: frozenset[str] | None) -> PlannerConfig:
    """``planner`` with ``profile``'s constants on every field not in ``chosen``.

    Args:
        profile: A name of :data:`PROFILES`.
        planner: The planner parameters (a scenario's: its file's values, the defaults elsewhere).
        chosen: The dotted field paths the scenario's ``planner:`` block set (``field.k_f``; a nested
            block names only the keys it sets); ``None``: every field was chosen (``planner``
            is used as it is).

    Raises:
        ConfigError: an unknown profile.
    """
    if profile not in PROFILES:
        raise ConfigError("OnlineOptions.profile", f"one of {', '.join(PROFILES)}", profile)
    if chosen is None:
        return planner
    out = planner
    for path, value in PROFILES[profile]["planner"].items():
        parts = path.split(".")
        if any(".".join(parts[:i]) in chosen for i in range(1, len(parts) + 1)):
            continue
        out = _with_path(out, parts, value)
    return out


def _with_path(obj, parts: list[str], value):
    if len(parts) == 1:
        return dataclasses.replace(obj, **{parts[0]: value})
    return dataclasses.replace(obj, **{parts[0]: _with_path(getattr(obj, parts[0]), parts[1:], value)})


@dataclass(frozen=True, kw_only=True)
class OnlineOptions:
    """How ``vfplan run`` runs (:func:`vfplan_pin.methods.online.run_online`).

    The fields of :data:`PROFILE_FIELDS` default to ``None``: the value of the named ``profile``
    (:data:`PROFILES`), filled in when the object is made (so they are never ``None`` after).
    ``dataclasses.replace`` keeps them; ``OnlineOptions(profile=...)`` takes a profile's.

    Attributes:
        profile: ``online`` (default: the configuration the benchmarks measured best) or ``paper``
            (the paper's constants); also supplies the planner constants a scenario's ``planner:``
            does not set (:func:`profile_planner`).
        rate_hz: Control rate [Hz] (one VF step and one Ruckig update per cycle).
        duration_s: Simulated time [s], at least one control period; the arm holds the goal once reached.
        predict_s: Let the field also see each moving obstacle this far ahead [s], from its known
            motion (0: only now).
        extrapolate_s: Let the field also see each moving obstacle where its present twist would take
            it in this time [s]: a constant-velocity guess from the sensor's view now (0: none).
            At most one of ``predict_s`` and ``extrapolate_s`` (a profile's look-ahead yields to a
            ``predict_s`` that is set).
        check_rate_hz: Rate of the space-time Coal check [Hz] (a whole multiple of ``rate_hz``).
        guard: Without the safety layer: scale the desired velocity down to stop 1 cm short of the
            static scene or the arm itself (:class:`~vfplan_pin.engine.online.HaltGuard`, as MoveIt
            Servo does).
        replan_stall_s: When the end-effector has come no closer than
            :data:`~vfplan_pin.methods.online_loop.REPLAN_PROGRESS_M` to its target for this long [s],
            plan globally from the current command (the hybrid's replanning); 0: never.
        time_scale: Seconds of eq (15)'s pseudo-time per second of real time: each cycle
            integrates eq (15) over ``time_scale / rate_hz`` (at most 10 s) and the arm does that
            step in one period (V_max of eq (10) is scaled alike).
        velocity_scale: Fraction of the robot's velocity limits, (0, 1].
        acceleration_scale: Fraction of the robot's acceleration and jerk limits, (0, 1].
        safety: Project each cycle's joint velocity onto the safety layer's constraints
            (:mod:`vfplan_pin.engine.safety`: velocity dampers against every obstacle, the arm itself
            and the other arms, joint limits) before the filter, which then brakes each joint on its
            own (Ruckig's ``synchronization="none"``, as the layer's stopping distances assume); it
            replaces the guard.
        qp_solver: The layer's QP solver (:data:`QP_SOLVER_NAMES`; DAQP measured faster).
        er_mode: Er of eq (10) among moving obstacles: ``approach`` (the relative velocity's component
            towards the obstacle, 0 when receding), ``magnitude`` (``|v_rel|``) or ``paper`` (the
            end-effector's own speed).
        moving_di_m: The dampers' influence distance d_i for moving obstacles and other arms [m].
        moving_ds_m: Their stopping distance d_s [m] (the clearance kept, before the braking margin).
        moving_xi_m_s: Their gain xi [m/s] (the approach speed allowed at d = d_i).
        arms_in_field: Several arms: each arm's covers, as capsules, are also obstacles of the other
            arms' fields (eqs (10)-(14)).  Off (the ``online`` profile), the arms are kept apart by the
            safety layer's arm-to-arm dampers only, and an arm holding its goal does not push
            another off its own (the two-arm scene: measured both ways in the README).  Without the
            safety layer it is always on.
        static_in_field: The static obstacles push in the field (eqs (10)-(14)).  Off, the static
            scene is left to the safety layer's static dampers (d_i 15 cm, d_s 1 cm), which let the
            arm slide along it, and the field pushes from moving obstacles only; without the safety
            layer it is always on.
        static_k_f_n: Kf of eq (12) for the static obstacles [N], the moving ones keeping the
            planner's ``field.k_f`` (0: that Kf for all).  The ``online`` profile: 100 N, the
            paper's, beside 300 N for the moving obstacles: a bench pushing at 300 N held the UR5's
            upper arm off low targets against Katt 100 N (README, "Moving obstacles").
        joint_push_n_m: A joint within ``joint_push_band_rad`` of a position limit is pushed away from it
            by a torque rising linearly to this value [N m] at the limit, projected into the null space
            of the end effector's position Jacobian (:func:`~vfplan_pin.engine.online.joint_push`): the
            arm uses its redundancy to leave the limit with little effect on the pull, instead of
            pinning a joint there while the pull's gradient through the other joints vanishes.  0: none
            (the paper).
        joint_push_band_rad: Where the push acts [rad] from each limit.
    """

    profile: str = param(DEFAULT_PROFILE, choices=tuple(PROFILES))
    rate_hz: float = param(250.0, gt=0.0, le=10_000.0, unit="Hz")
    duration_s: float = param(10.0, gt=0.0, le=MAX_ONLINE_DURATION_S, unit="s")
    predict_s: float = param(0.0, ge=0.0, le=10.0, unit="s")
    extrapolate_s: float = param(None, kind="number", ge=0.0, le=10.0, unit="s")
    check_rate_hz: float = param(1000.0, gt=0.0, le=100_000.0, unit="Hz")
    guard: bool = param(True)
    replan_stall_s: float = param(0.0, ge=0.0, le=600.0, unit="s")
    time_scale: float = param(None, kind="number", gt=0.0, le=1000.0)
    velocity_scale: float = param(1.0, gt=0.0, le=1.0)
    acceleration_scale: float = param(1.0, gt=0.0, le=1.0)
    safety: bool = param(None, kind="boolean")
    qp_solver: str = param("daqp", choices=QP_SOLVER_NAMES)
    er_mode: str = param(None, kind="string", choices=ER_MODE_NAMES)
    moving_di_m: float = param(0.3, gt=0.0, le=2.0, unit="m")
    moving_ds_m: float = param(0.05, ge=0.0, lt=1.0, unit="m")
    moving_xi_m_s: float = param(1.0, gt=0.0, le=10.0, unit="m/s")
    arms_in_field: bool = param(None, kind="boolean")
    static_in_field: bool = param(None, kind="boolean")
    static_k_f_n: float = param(None, kind="number", ge=0.0, le=1.0e5, unit="N")
    joint_push_n_m: float = param(None, kind="number", ge=0.0, le=1.0e5, unit="N m")
    joint_push_band_rad: float = param(0.3, gt=0.0, le=3.0, unit="rad")

    def __post_init__(self) -> None:
        check_params(self)
        prof = PROFILES[self.profile]["online"]
        for name in PROFILE_FIELDS:  # in order: safety is set before arms_in_field reads it
            if getattr(self, name) is None:
                value = prof[name]
                if name == "extrapolate_s" and self.predict_s > 0:
                    value = 0.0  # the profile's look-ahead yields to a prediction asked for
                if name in ("arms_in_field", "static_in_field") and not self.safety:
                    value = True  # without the layer's dampers the field is all that keeps them apart
                object.__setattr__(self, name, value)
        check_params(self)
        for name in ("arms_in_field", "static_in_field"):
            if not getattr(self, name) and not self.safety:
                raise ConfigError(f"OnlineOptions.{name}", "true when the safety layer is off (the field is "
                                  "then all that keeps the arm off it)", getattr(self, name))
        if self.predict_s > 0 and self.extrapolate_s > 0:
            raise ConfigError("OnlineOptions.extrapolate_s", "0 when predict_s is set (one ghost per obstacle)",
                              self.extrapolate_s)
        if not self.moving_di_m > self.moving_ds_m:
            raise ConfigError("OnlineOptions.moving_di_m", f"an influence distance > the stopping distance d_s "
                              f"({self.moving_ds_m:g} m)", self.moving_di_m)
        ratio = self.check_rate_hz / self.rate_hz
        if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-9:
            raise ConfigError("OnlineOptions.check_rate_hz",
                              f"a whole multiple of the control rate {self.rate_hz:g} Hz", self.check_rate_hz)
        if self.duration_s < self.period_s * (1.0 - 1e-9):
            raise ConfigError("OnlineOptions.duration_s",
                              f"at least one control period ({self.period_s:g} s at {self.rate_hz:g} Hz)",
                              self.duration_s)
        if self.duration_s * self.check_rate_hz > MAX_CHECK_SAMPLES:
            raise ConfigError("OnlineOptions.check_rate_hz",
                              f"at most {MAX_CHECK_SAMPLES:,} check samples in a run (the trajectory is kept at "
                              f"the check rate): <= {MAX_CHECK_SAMPLES / self.duration_s:g} Hz for "
                              f"{self.duration_s:g} s", self.check_rate_hz)
        if self.time_scale * self.period_s > 10.0:
            raise ConfigError("OnlineOptions.time_scale",
                              f"at most 10 s of eq (15)'s pseudo-time per control period, i.e. <= "
                              f"{10.0 * self.rate_hz:g} at {self.rate_hz:g} Hz", self.time_scale)

    @property
    def period_s(self) -> float:
        """The control period [s]."""
        return 1.0 / self.rate_hz
