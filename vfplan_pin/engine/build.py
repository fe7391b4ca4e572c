"""Building the engine of a configuration: kinematics, the force family, eq (24), dynamics, the motion test."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from vfplan_pin._jit import warm_up
from vfplan_pin.config import PlannerConfig
from vfplan_pin.engine.loop import STEP_CHECK_RAD, Engine
from vfplan_pin.forces.assemble import ForceAssembly
from vfplan_pin.forces.base import Kinematics
from vfplan_pin.forces.ellipsoid_force import EllipsoidFieldForce
from vfplan_pin.forces.eq01_04_attraction import AttractiveForce
from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.model.obstacles import Obstacle
from vfplan_pin.model.robot import Robot

__all__ = ["build_engine"]


def build_engine(robot: Robot, obstacles: Sequence[Obstacle], config: PlannerConfig,
                 allowed_contacts: Sequence[tuple[str, str]] = (), checker: CollisionChecker | None = None,
                 step_check_rad: float = STEP_CHECK_RAD, *, field: Callable[..., Any] = EllipsoidFieldForce) -> Engine:
    """The engine of ``config`` with the repulsive field ``field``.

    Args:
        robot, obstacles, allowed_contacts: The problem.
        config: Attraction, field parameters, dynamics.
        checker: The exact collision test of each step (default: a new one for this scene).
        step_check_rad: Sampling of that test when one swept call cannot decide [rad].
        field: The repulsive field's class, built as ``field(robot, obstacles, config.field,
            allowed_contacts)``: the paper's 3D-F2 ellipsoids by default (each method's is
            :data:`vfplan_pin.registry.METHODS`'s).
    """
    warm_up()  # compile (or load) the kernels now, before any planner starts its clock
    kin = Kinematics(robot)
    repulsion = field(robot, obstacles, config.field, allowed_contacts)
    assembly = ForceAssembly(kin, AttractiveForce(robot, config.attraction), repulsion, config.field.cancel_attraction)
    return Engine(assembly, config.dynamics, checker or CollisionChecker(robot, obstacles, allowed_contacts),
                  step_check_rad)
