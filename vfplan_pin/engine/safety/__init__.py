"""The safety layer of the online loop: constraints as a family, one QP per cycle (issue 23).

After the virtual-force step and before the command filter, the desired joint
velocity is projected onto the rows ``G qd <= h`` of every member:

* ``base``: the contract (:class:`Constraint`, :class:`SafetyLimit`), the cycle's shared
  state (:class:`SafetyCycle`), the damper constants (:class:`DamperParams`);
* ``braking``: how far the arm travels before it can stop, under Ruckig's limits;
* ``rows``: the compiled row arithmetic of the dampers;
* ``dampers``: velocity dampers against obstacles, the arm itself and other arms;
* ``joint_limits``: velocity limits, and position limits with room to brake;
* ``layer``: the assembler and the projection (:class:`SafetyLayer`);
* ``build``: one arm's standard layer (:func:`build_safety_layer`, :class:`SafetyParams`).
"""

from vfplan_pin.engine.safety.base import Constraint, DamperParams, SafetyCycle, SafetyLimit
from vfplan_pin.engine.safety.build import SafetyParams, build_safety_layer
from vfplan_pin.engine.safety.dampers import ArmDamper, ObstacleDamper, SelfDamper
from vfplan_pin.engine.safety.joint_limits import AccelerationLimit, PositionLimit, VelocityLimit
from vfplan_pin.engine.safety.layer import QPSolver, SafetyLayer, SafetyStats

__all__ = [
    "Constraint",
    "SafetyLimit",
    "SafetyCycle",
    "DamperParams",
    "ObstacleDamper",
    "SelfDamper",
    "ArmDamper",
    "VelocityLimit",
    "AccelerationLimit",
    "PositionLimit",
    "QPSolver",
    "SafetyLayer",
    "SafetyStats",
    "SafetyParams",
    "build_safety_layer",
]
