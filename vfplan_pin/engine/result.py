"""Plan results: a status and everything measured, never an exception.

A run that does not reach its target is a result with a status
(``stalled``, ``collision``, ``max_iterations``, ``time_limit``), not an error.
"""

from __future__ import annotations

import enum
import math
import numbers
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from vfplan_pin.errors import ConfigError

__all__ = ["Status", "Target", "PlanResult", "MethodInfo"]


class Status(str, enum.Enum):
    """How a run ended."""

    REACHED = "reached"  #: every target reached within its tolerance
    STALLED = "stalled"  #: local minimum: no progress over the stall window
    COLLISION = "collision"  #: the exact check found a penetration; the run stopped there
    MAX_ITERATIONS = "max_iterations"  #: the iteration cap was hit
    TIME_LIMIT = "time_limit"  #: the wall-clock budget was hit
    UNREACHABLE = "unreachable"  #: IK found no collision-free configuration for a target
    NO_PATH = "no_path"  #: the global planner found no collision-free path
    TERMINATED = "terminated"  #: the caller's termination condition stopped it (e.g. OMPL's ptc)
    NOT_REACHED = "not_reached"  #: an online run's duration ended before the goal was reached
    NOT_HELD = "not_held"  #: an online run reached the goal but was away from it at the end (pushed off, overshot)

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True, kw_only=True)
class Target:
    """A target: an end-effector position [m], optionally with a goal configuration [rad].

    A position target is reached when the end-effector is within ``tolerance``
    [m].  A joint-space goal (``configuration``, e.g. from a MoveIt request)
    has ``position`` = the forward kinematics of that configuration, and is
    reached when, besides, every joint is within ``joint_tolerance`` [rad] of
    it.  The rule the VF layer follows for it is in
    :class:`vfplan_pin.engine.references.TargetSequence`.
    """

    position: tuple[float, float, float]
    tolerance: float = 0.005
    configuration: tuple[float, ...] | None = None
    joint_tolerance: float = 0.01

    def __post_init__(self) -> None:
        p = _reals(self.position, "position")
        if len(p) != 3 or not all(math.isfinite(x) for x in p):
            raise ConfigError("Target.position", "3 finite numbers [m]", self.position)
        for name in ("tolerance", "joint_tolerance"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or not (float(v) > 0 and math.isfinite(v)):
                raise ConfigError(f"Target.{name}", "a finite number > 0", v)
        object.__setattr__(self, "position", p)
        if self.configuration is not None:
            c = _reals(self.configuration, "configuration")
            if not c or not all(math.isfinite(x) for x in c):
                raise ConfigError("Target.configuration", "finite joint values [rad]", self.configuration)
            object.__setattr__(self, "configuration", c)


def _reals(values: object, name: str) -> tuple[float, ...]:
    """``values`` as a tuple of floats (numbers only: no strings, no nested sequences)."""
    try:
        out = tuple(float(x) for x in values)  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        raise ConfigError(f"Target.{name}", "a sequence of numbers", values) from None
    if any(isinstance(x, (str, bytes, bool)) for x in values):  # type: ignore[attr-defined]
        raise ConfigError(f"Target.{name}", "a sequence of numbers", values)
    return out


class MethodInfo(Protocol):
    """What a method measured about its own run, carried by its :class:`PlanResult`.

    A frozen dataclass of the method's, e.g. :class:`vfplan_pin.methods.hybrid.HybridInfo`.
    """

    def metrics(self) -> dict[str, Any]:
        """Its fields as ``metrics.json`` keys (plain, JSON-safe values)."""
        ...


@dataclass
class PlanResult:
    """The outcome of one planning run.

    Attributes:
        status: How it ended.
        path: Joint positions per step, shape (iterations + 1, nq) [rad].
        ee_path: End-effector positions per step, shape (iterations + 1, 3) [m].
        iterations: Integration steps taken.
        targets_reached: How many targets were reached, in order.
        n_targets: How many there were.
        compute_time_s: Wall time of the planning loop [s] (with its collision tests).
        step_times_s: Wall time of every iteration [s].
        final_error_m: Distance from the end-effector to the last target it
            was driving to [m].
        clearance_m: Exact Coal clearance at every step [m] (negative: penetration), the smallest
            distance over every checked pair: robot against scene and, self-collision, link against link.
        collision_step: First step whose exact clearance is negative, if any.
        attraction_n, repulsion_n: |F_att| and total |F_rep| per iteration [N].
        er: Er per iteration.
        ellipsoid_force_n: Per iteration and force carrier (an ellipsoid for
            ``vf``, a link for ``vf-exact``), |F_rep| on it [N], shape (iterations, n_carriers).
        ellipsoid_min_cx: Per iteration and carrier, the smallest Cx nearby, same shape.
        method: Planner name.
        message: One human line on the outcome.
        info: What the method measured about its run (``None``: nothing beyond these fields).
    """

    status: Status
    path: np.ndarray
    ee_path: np.ndarray
    iterations: int
    targets_reached: int
    n_targets: int
    compute_time_s: float
    step_times_s: np.ndarray
    final_error_m: float
    clearance_m: np.ndarray
    collision_step: int | None = None
    attraction_n: np.ndarray = field(default_factory=lambda: np.zeros(0))
    repulsion_n: np.ndarray = field(default_factory=lambda: np.zeros(0))
    er: np.ndarray = field(default_factory=lambda: np.zeros(0))
    ellipsoid_force_n: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    ellipsoid_min_cx: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    target_steps: list[int] = field(default_factory=list)
    method: str = "vf"
    message: str = ""
    check_time_s: float = 0.0  #: wall time of the exact clearance pass over the path [s]
    #: exact clearance of every moving body at every step, shape (iterations + 1, n_bodies) [m]
    body_clearance_m: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    body_joints: tuple[int, ...] = ()  #: joint id of each body column
    body_names: tuple[str, ...] = ()  #: link name of each body column
    #: the joint each force carrier acts on (ellipsoid for ``vf``, link for ``vf-exact``)
    carrier_joints: tuple[int, ...] = ()
    carrier_names: tuple[str, ...] = ()
    #: smallest distance between two links of the robot at every step [m] (``inf``: no pair checked)
    self_clearance_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: the self-collision pairs that were checked, (link, link)
    self_pairs: tuple[tuple[str, str], ...] = ()
    info: MethodInfo | None = None

    @property
    def min_clearance_m(self) -> float:
        """Smallest exact clearance over the path [m], self-collision included."""
        return float(np.min(self.clearance_m)) if len(self.clearance_m) else math.inf

    @property
    def min_self_clearance_m(self) -> float:
        """Smallest distance between two links of the robot over the path [m] (``inf``: none checked)."""
        return float(np.min(self.self_clearance_m)) if len(self.self_clearance_m) else math.inf

    @property
    def collision_free(self) -> bool:
        """No state collides and no step was found colliding between its states."""
        return bool(len(self.clearance_m)) and self.min_clearance_m > 0.0 and self.collision_step is None

    @property
    def success(self) -> bool:
        """Every target reached, in order, and collision-free."""
        return self.status is Status.REACHED and self.targets_reached == self.n_targets and self.collision_free

    @property
    def travel_distance_m(self) -> float:
        """Length of the end-effector path [m]."""
        if len(self.ee_path) < 2:
            return 0.0
        return float(np.sum(np.linalg.norm(np.diff(self.ee_path, axis=0), axis=1)))

    @property
    def time_per_iteration_us(self) -> float | None:
        """Median wall time of one timed iteration [us].

        ``None`` when no step was an iteration of the VF loop (a global path followed as it is: ``ompl``,
        ``hybrid``).
        """
        timed = self.step_times_s[self.step_times_s > 0.0] if len(self.step_times_s) else self.step_times_s
        return float(np.median(timed) * 1e6) if len(timed) else None
