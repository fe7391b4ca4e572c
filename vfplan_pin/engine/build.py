"""Building the engine of a configuration: kinematics, the force family, eq (24), dynamics, the motion test."""

from __future__ import annotations

from collections.abc import Sequence

from vfplan_pin.config import PlannerConfig
from vfplan_pin.engine.loop import STEP_CHECK_RAD, Engine
from vfplan_pin.forces.assemble import ForceAssembly
from vfplan_pin.forces.base import Kinematics
from vfplan_pin.forces.ellipsoid_force import EllipsoidFieldForce
from vfplan_pin.forces.eq01_04_attraction import AttractiveForce
from vfplan_pin.forces.exact_field import ExactDistanceForce
from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.model.obstacles import Obstacle
from vfplan_pin.model.robot import Robot

__all__ = ["build_engine"]


def build_engine(robot: Robot, obstacles: Sequence[Obstacle], config: PlannerConfig,
                 allowed_contacts: Sequence[tuple[str, str]] = (), checker: CollisionChecker | None = None,
                 step_check_rad: float = STEP_CHECK_RAD) -> Engine:
    """The engine of ``config``: ``vf-exact`` gets the exact-distance field, every other method the ellipsoids.

    Args:
        robot, obstacles, allowed_contacts: The problem.
        config: Attraction, field, dynamics (``config.method`` picks the field).
        checker: The exact collision test of each step (default: a new one for this scene).
        step_check_rad: Sampling of that test when one swept call cannot decide [rad].
    """
    kin = Kinematics(robot)
    field = (ExactDistanceForce(robot, obstacles, config.field, allowed_contacts) if config.method == "vf-exact"
             else EllipsoidFieldForce(robot, obstacles, config.field))
    assembly = ForceAssembly(kin, AttractiveForce(robot, config.attraction), field, config.field.cancel_attraction)
    return Engine(assembly, config.dynamics, checker or CollisionChecker(robot, obstacles, allowed_contacts),
                  step_check_rad)
