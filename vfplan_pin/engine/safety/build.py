"""One arm's safety layer from its scene: the standard members, with their constants in one object.

:func:`build_safety_layer` puts together, for one arm:

* :class:`~vfplan_pin.engine.safety.dampers.ObstacleDamper` over the scene: the
  moving obstacles with :attr:`SafetyParams.moving` (their twists from the scene),
  the static ones with :attr:`SafetyParams.static`;
* :class:`~vfplan_pin.engine.safety.dampers.SelfDamper` (:attr:`SafetyParams.self_pairs`);
* one :class:`~vfplan_pin.engine.safety.dampers.ArmDamper` per other arm
  (:attr:`SafetyParams.arms`);
* :class:`~vfplan_pin.engine.safety.joint_limits.VelocityLimit`,
  :class:`~vfplan_pin.engine.safety.joint_limits.AccelerationLimit` and
  :class:`~vfplan_pin.engine.safety.joint_limits.PositionLimit`.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from vfplan_pin.engine.safety.base import DamperParams, SafetyCycle, SafetyLimit
from vfplan_pin.engine.safety.dampers import ArmDamper, ObstacleDamper, SelfDamper
from vfplan_pin.engine.safety.joint_limits import AccelerationLimit, PositionLimit, VelocityLimit
from vfplan_pin.engine.safety.layer import WEIGHTS, QPSolver, SafetyLayer
from vfplan_pin.errors import ConfigError
from vfplan_pin.model.obstacles import Obstacle
from vfplan_pin.model.robot import Robot

__all__ = ["SafetyParams", "build_safety_layer"]


def _moving() -> DamperParams:
    return DamperParams(di=0.3, ds=0.05, xi=1.0, max_margin=0.3)


def _static() -> DamperParams:
    return DamperParams(di=0.15, ds=0.01, xi=1.0, max_margin=0.15)


def _self() -> DamperParams:
    return DamperParams(di=0.05, ds=0.005, xi=0.5, max_margin=0.05)


@dataclass(frozen=True, kw_only=True)
class SafetyParams:
    """The safety layer's constants.

    Attributes:
        moving: Dampers of the moving obstacles (NEO's d_i 0.3 m, d_s 0.05 m, xi 1 m/s).
        static: Dampers of the static scene (d_s 1 cm, HaltGuard's margin).
        self_pairs: Dampers of the self-collision pairs (on the hulls, which bound the meshes; the meshes
            where the hulls touch: d_s 5 mm).
        arms: Dampers against other arms' links (as moving obstacles).
        weight: The projection's metric, ``"identity"`` or ``"inertia"``.
        velocity_fraction: Share of the velocity limits the projected command may use.
        acceleration_horizon_s: The projected command stays within what the joints reach in this
            long at their acceleration limits [s] (:class:`AccelerationLimit`; 0: no such rows).
        position_margin_rad: Room kept short of each joint limit [rad].
        latency_s: The command's latency [s]; ``None``: one control period.
    """

    moving: DamperParams = field(default_factory=_moving)
    static: DamperParams = field(default_factory=_static)
    self_pairs: DamperParams = field(default_factory=_self)
    arms: DamperParams = field(default_factory=_moving)
    weight: str = "identity"
    velocity_fraction: float = 0.95
    acceleration_horizon_s: float = 0.1
    position_margin_rad: float = 0.0
    latency_s: float | None = None

    def __post_init__(self) -> None:
        for name in ("moving", "static", "self_pairs", "arms"):
            if not isinstance(getattr(self, name), DamperParams):
                raise ConfigError(f"SafetyParams.{name}", "a DamperParams", getattr(self, name))
        if self.weight not in WEIGHTS:
            raise ConfigError("SafetyParams.weight", f"one of {', '.join(WEIGHTS)}", self.weight)
        if not 0.0 < float(self.velocity_fraction) <= 1.0:
            raise ConfigError("SafetyParams.velocity_fraction", "a number in (0, 1]", self.velocity_fraction)
        if not float(self.acceleration_horizon_s) >= 0.0:
            raise ConfigError("SafetyParams.acceleration_horizon_s", "a horizon >= 0 [s]",
                              self.acceleration_horizon_s)
        if not float(self.position_margin_rad) >= 0.0:
            raise ConfigError("SafetyParams.position_margin_rad", "a margin >= 0 [rad]", self.position_margin_rad)


def build_safety_layer(robot: Robot, obstacles: Sequence[Obstacle], solver: QPSolver, *,
                       velocity_limit: np.ndarray, acceleration_limit: np.ndarray, jerk_limit: np.ndarray,
                       period_s: float, twists: np.ndarray | None = None,
                       allowed_contacts: Iterable[tuple[str, str]] = (), others: Sequence[SafetyCycle] = (),
                       params: SafetyParams | None = None, soft_solver: QPSolver | None = None,
                       cycle: SafetyCycle | None = None) -> SafetyLayer:
    """The safety layer of one arm (see the module docstring).

    Args:
        robot: The arm.
        obstacles: Its scene (static and moving obstacles, as a ``MovingScene`` moves them).
        solver: The QP solver (:func:`vfplan_pin.adapters.qp.make_qp_solver`).
        velocity_limit, acceleration_limit, jerk_limit: The command filter's limits, per joint.
        period_s: The control period [s].
        twists: (len(obstacles), 9), the moving obstacles' twists (a ``MovingScene``'s), read each cycle.
        allowed_contacts: (link, obstacle) pairs left out, on top of the robot's own.
        others: The other arms' cycles (each an :class:`ArmDamper`).
        params: The constants.
        soft_solver: A second solver for the layer's soft QP when the dampers conflict (see
            :class:`~vfplan_pin.engine.safety.layer.SafetyLayer`).
        cycle: The arm's cycle, made beforehand (several arms: each arm's is made first, so that every
            other arm's :class:`ArmDamper` can read it); default a new one from the limits.
    """
    p = params or SafetyParams()
    if cycle is None:
        cycle = SafetyCycle(robot, velocity_limit, acceleration_limit, jerk_limit, period_s, p.latency_s)
    members: list[SafetyLimit] = []
    if obstacles:  # one member for the scene (one pass over its pairs), the constants per obstacle
        members.append(ObstacleDamper(robot, obstacles, p.static, moving_params=p.moving, twists=twists,
                                      allowed_contacts=allowed_contacts, name="scene"))
    if robot.self_pairs:
        members.append(SelfDamper(robot, p.self_pairs))
    for k, other in enumerate(others):
        members.append(ArmDamper(robot, other, p.arms, name=f"arm{k}"))
    members.append(VelocityLimit(p.velocity_fraction))
    if p.acceleration_horizon_s > 0.0:
        members.append(AccelerationLimit(p.acceleration_horizon_s))
    members.append(PositionLimit(margin_rad=p.position_margin_rad))
    return SafetyLayer(cycle, members, solver, soft_solver=soft_solver, weight=p.weight)
