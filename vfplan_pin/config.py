"""Frozen parameter objects of the planner, one per algorithm piece.

The scenario YAML (``planner:`` block) loads into exactly these objects, so every
default lives here and nowhere else.  All values are SI: metres, seconds,
newtons, radians.

The defaults reproduce the constants of Section IV of the paper
(dt = 0.1 s, Kf = 100, I = [200 200 200 100 100 1], k_sp = [.5 .5 .5 .001 .001
.001], Ks = 10, Kzero = 0.001, Katt = 200).  Two readings were needed:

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
  :mod:`vfplan_pin.dynamics`).
"""

from __future__ import annotations

import dataclasses
import numbers
from dataclasses import dataclass
from dataclasses import field as dc_field
from typing import Literal

from vfplan_pin.errors import ConfigError

__all__ = [
    "AttractionParams",
    "FieldParams",
    "DynamicsParams",
    "TerminationParams",
    "HybridParams",
    "PlannerConfig",
    "METHOD_NAMES",
    "PAPER_DAMPING_TIME",
    "paper_joint_vector",
]

#: The names ``planner.method`` accepts (their classes: :data:`vfplan_pin.methods.registry.METHODS`).
#: ``vf``: the paper's ellipsoid field; ``vf-exact``: the same with repulsion from exact
#: Coal distances (see :mod:`vfplan_pin.forces.exact_field`).
#: ``hybrid``: OMPL intermediate goals driven by the VF layer, replanning on stalls;
#: ``ompl``: the global planner alone (see :mod:`vfplan_pin.methods.hybrid`).
METHOD_NAMES: tuple[str, ...] = ("vf", "vf-exact", "hybrid", "ompl")

#: The paper's beta is not given: beta_i = I_i / PAPER_DAMPING_TIME [s].
#: Measured on Task 1 (J1 = 120 deg start): tau_beta = 2 s overshoots into the
#: plate for some Vmax, 0.5 s freezes the wrist longer; 1 s reached the target
#: for every Vmax in {0.1, 0.2, 0.4} m/s.
PAPER_DAMPING_TIME = 1.0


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
    """

    k_att: float = 200.0
    k_s: float = 1.0e4
    k_zero: float = 1.0e-3

    def __post_init__(self) -> None:
        _check_positive(self, ("k_att", "k_s", "k_zero"))


@dataclass(frozen=True, kw_only=True)
class FieldParams:
    """3D-F2 ellipsoid force field, eqs (10)-(14), (24).

    Attributes:
        k_f: Maximum repulsive force Kf [N] (paper: 100 for each ellipsoid).
        er_epsilon: Below this speed ratio Er [-] eq (12) is replaced by its
            Er -> 0 limit, a step at Cx = Kp (Kf inside, Kf/2 on, 0 outside).
        cancel_attraction: The second case of eq (24) on a link whose D_min is
            hit: ``True`` subtracts F_att at the link (literal), ``"support"``
            removes the attraction's torque on the joints carrying the link,
            ``False`` skips it (see :class:`~vfplan_pin.forces.EllipsoidFieldForce`).
    """

    k_f: float = 100.0
    er_epsilon: float = 1.0e-6
    cancel_attraction: bool | str = True

    def __post_init__(self) -> None:
        _check_positive(self, ("k_f", "er_epsilon"))
        if self.cancel_attraction not in (True, False, "support"):
            raise ConfigError("FieldParams.cancel_attraction", "true, false or 'support'", self.cancel_attraction)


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

    mode: Literal["paper", "rigid_body"] = "paper"
    dt: float = 0.1
    inertia: tuple[float, ...] | None = None
    stiffness: tuple[float, ...] | None = None
    damping: float | tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if self.mode not in ("paper", "rigid_body"):
            raise ConfigError("DynamicsParams.mode", "'paper' or 'rigid_body'", self.mode)
        _check_positive(self, ("dt",))
        for name in ("inertia", "stiffness"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, tuple(float(x) for x in v))
                if any(not x >= 0 for x in getattr(self, name)):
                    raise ConfigError(f"DynamicsParams.{name}", "non-negative values", v)
        d = self.damping
        if isinstance(d, (list, tuple)):
            object.__setattr__(self, "damping", tuple(float(x) for x in d))
            if any(not x >= 0 for x in self.damping):  # type: ignore[union-attr]
                raise ConfigError("DynamicsParams.damping", "values >= 0", d)
        elif d is not None and not float(d) >= 0:
            raise ConfigError("DynamicsParams.damping", "a value >= 0", d)

    def inertia_vector(self, n: int) -> tuple[float, ...]:
        return self.inertia if self.inertia is not None else paper_joint_vector(n, 200.0, 100.0, 1.0)

    def stiffness_vector(self, n: int) -> tuple[float, ...]:
        return self.stiffness if self.stiffness is not None else paper_joint_vector(n, 0.5, 0.001, 0.001)

    def damping_vector(self, n: int) -> tuple[float, ...]:
        if isinstance(self.damping, tuple):
            return self.damping
        if self.damping is None:
            return tuple(x / PAPER_DAMPING_TIME for x in self.inertia_vector(n))
        return tuple([float(self.damping)] * n)


@dataclass(frozen=True, kw_only=True)
class TerminationParams:
    """When a run stops.

    Attributes:
        max_iterations: Hard cap on integration steps [-].
        stall_window: A run is ``stalled`` when the best end-effector error has
            not improved by ``stall_tolerance`` over this many steps [-].
        stall_tolerance: Progress that counts [m].
        max_time_s: Wall-clock budget [s] (``None``: none).
    """

    max_iterations: int = 2000
    stall_window: int = 150
    stall_tolerance: float = 1.0e-3
    max_time_s: float | None = None

    def __post_init__(self) -> None:
        if not (_is_int(self.max_iterations) and self.max_iterations >= 1):
            raise ConfigError("TerminationParams.max_iterations", "an integer >= 1", self.max_iterations)
        if not (_is_int(self.stall_window) and self.stall_window >= 2):
            raise ConfigError("TerminationParams.stall_window", "an integer >= 2", self.stall_window)
        _check_positive(self, ("stall_tolerance",))
        if self.max_time_s is not None:
            _check_positive(self, ("max_time_s",))


@dataclass(frozen=True, kw_only=True)
class HybridParams:
    """The hybrid and ompl methods (:mod:`vfplan_pin.methods.hybrid`).

    The global plan is OMPL's (certified); the hybrid's VF layer then bends it
    away from obstacles with the 3D-F2 field, as an elastic band
    (:mod:`vfplan_pin.engine.band`, whose module docstring gives the model and
    the rule that keeps a band only where it is provably no worse).

    Attributes:
        global_planner: An OMPL geometric planner by name (RRTConnect, RRT, PRM, ...).
        time_limit_s: Planning time budget per global plan [s]; with ``ompl_iterations``
            a wall-clock safety cap only.
        ompl_iterations: Iteration budget per global plan: OMPL stops after this many
            polls of its termination condition (RRTConnect polls once per iteration,
            so for a given seed the outcome does not depend on the machine's speed);
            ``None``: no iteration budget, ``time_limit_s`` alone
            (:func:`vfplan_pin.adapters.ompl.plan_global`'s ``iterations``).
        max_replans: ``hybrid``: global plans tried again, with a new seed, when one finds no path.
        ik_restarts, ik_solutions: IK random restarts, and solutions to collect
            (the one nearest the current configuration is used).
        goal_margin_m: Clearance an IK goal configuration must have [m].
        path_margin_m: Clearance every state of the global path must have [m].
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

    global_planner: str = "RRTConnect"
    time_limit_s: float = 2.0
    ompl_iterations: int | None = None
    max_replans: int = 3
    ik_restarts: int = 200
    ik_solutions: int = 4
    goal_margin_m: float = 0.005
    path_margin_m: float = 0.0
    band_iterations: int = 10
    band_spacing_rad: float = 0.15
    band_contraction: float = 0.25
    band_step_rad: float = 0.02
    band_er: float = 0.5

    def __post_init__(self) -> None:
        _check_positive(self, ("time_limit_s", "goal_margin_m", "band_spacing_rad", "band_step_rad", "band_er"))
        if not (0.0 <= self.path_margin_m < 1.0):
            raise ConfigError("HybridParams.path_margin_m", "a clearance in [0, 1) m", self.path_margin_m)
        if not (_is_int(self.max_replans) and 0 <= self.max_replans <= 100):
            raise ConfigError("HybridParams.max_replans", "an integer in [0, 100]", self.max_replans)
        if not (_is_int(self.band_iterations) and 0 <= self.band_iterations <= 10_000):
            raise ConfigError("HybridParams.band_iterations", "an integer in [0, 10000]", self.band_iterations)
        if not (0.0 < self.band_contraction <= 0.5):
            raise ConfigError("HybridParams.band_contraction", "a gain in (0, 0.5]", self.band_contraction)
        if not self.band_er <= 1.0:
            raise ConfigError("HybridParams.band_er", "a speed ratio in (0, 1]", self.band_er)
        for name in ("ik_restarts", "ik_solutions"):
            v = getattr(self, name)
            if not (_is_int(v) and 1 <= v <= 10_000):
                raise ConfigError(f"HybridParams.{name}", "an integer in [1, 10000]", v)
        if self.ompl_iterations is not None and not (_is_int(self.ompl_iterations) and self.ompl_iterations >= 1):
            raise ConfigError("HybridParams.ompl_iterations", "an integer >= 1, or None (no iteration budget)",
                              self.ompl_iterations)
        if not isinstance(self.global_planner, str) or not self.global_planner:
            raise ConfigError("HybridParams.global_planner", "an OMPL planner name", self.global_planner)


@dataclass(frozen=True, kw_only=True)
class PlannerConfig:
    """Everything that configures one planning run (the scenario's ``planner:``)."""

    method: str = "vf"
    attraction: AttractionParams = dc_field(default_factory=AttractionParams)
    field: FieldParams = dc_field(default_factory=FieldParams)
    dynamics: DynamicsParams = dc_field(default_factory=DynamicsParams)
    termination: TerminationParams = dc_field(default_factory=TerminationParams)
    hybrid: HybridParams = dc_field(default_factory=HybridParams)
    seed: int = 0

    def __post_init__(self) -> None:
        if self.method not in METHOD_NAMES:
            raise ConfigError("PlannerConfig.method", f"one of {', '.join(METHOD_NAMES)}", self.method)

    def replace(self, **changes) -> PlannerConfig:
        return dataclasses.replace(self, **changes)


def _check_positive(obj: object, names: tuple[str, ...]) -> None:
    for name in names:
        v = getattr(obj, name)
        if not (isinstance(v, (int, float)) and not isinstance(v, bool) and 0 < v < float("inf")):
            raise ConfigError(f"{type(obj).__name__}.{name}", "a finite number > 0", v)


def _is_int(v: object) -> bool:
    return isinstance(v, numbers.Integral) and not isinstance(v, bool)
