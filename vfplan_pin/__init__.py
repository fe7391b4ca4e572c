"""vfplan-pin: collision-free trajectory planning for manipulators with virtual forces.

The method is Chotiprayanakul et al., "Collision-Free Trajectory Planning for
Manipulator Using Virtual Force based Approach": an attractive force on the
end-effector (eqs 1-4), the 3D-F2 ellipsoid field on the links (eqs 10-14, 24),
forces to torques by Jacobians (eqs 17-21) and a spring-damper arm (eq 15).

Importing the package loads nothing but this file: every public name is served
on first use from the module that defines it (PEP 562 ``__getattr__``), so that
``import vfplan_pin`` and ``vfplan --help`` do not pay for Pinocchio, Coal,
numba, SciPy, YAML, OMPL or Ruckig (``tests/test_startup_imports.py``;
``benchmarks/startup.py`` measures it).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

__version__ = "0.1.0"

#: Each public name, by the module that defines it (loaded when the name is first asked for).
_LAZY: dict[str, str] = {
    **dict.fromkeys(("make_planner", "plan"), "vfplan_pin.api"),
    **dict.fromkeys(("AttractionParams", "DynamicsParams", "FieldParams", "OnlineOptions", "PlannerConfig",
                     "TerminationParams", "TimingOptions"), "vfplan_pin.config"),
    "Problem": "vfplan_pin.engine.problem",
    **dict.fromkeys(("PlanResult", "Status", "Target"), "vfplan_pin.engine.result"),
    **dict.fromkeys(("ConfigError", "InputError", "RobotError", "ScenarioError", "VfplanError"), "vfplan_pin.errors"),
    "load_robot": "vfplan_pin.io.robot_file",
    **dict.fromkeys(("Scenario", "build_problem", "load_scenario", "parse_scenario"), "vfplan_pin.io.scenario"),
    **dict.fromkeys(("StepForces", "VirtualForcePlanner"), "vfplan_pin.methods.vf"),
    **dict.fromkeys(("Clearance", "CollisionChecker"), "vfplan_pin.model.collision"),
    **dict.fromkeys(("IKResult", "solve_ik"), "vfplan_pin.model.ik"),
    **dict.fromkeys(("LinearMotion", "Motion", "SinusoidMotion", "WaypointMotion"), "vfplan_pin.model.motion"),
    **dict.fromkeys(("Obstacle", "ObstacleSpec", "Pose", "build_obstacle", "obstacle_poses"),
                    "vfplan_pin.model.obstacles"),
    **dict.fromkeys(("EllipsoidSpec", "Robot"), "vfplan_pin.model.robot"),
    # Ruckig is loaded only when timing is asked for
    **dict.fromkeys(("TimedTrajectory", "TimingLimits", "time_path"), "vfplan_pin.adapters.timing"),
    # online execution among moving obstacles (vfplan run): Ruckig's online mode
    **dict.fromkeys(("run_online", "OnlineResult"), "vfplan_pin.methods.online"),
    "MovingScene": "vfplan_pin.model.scene_motion",
}

if TYPE_CHECKING:  # what type checkers and IDEs see; at run time the names come from __getattr__
    from vfplan_pin.adapters.timing import TimedTrajectory, TimingLimits, time_path
    from vfplan_pin.api import make_planner, plan
    from vfplan_pin.config import (
        AttractionParams,
        DynamicsParams,
        FieldParams,
        OnlineOptions,
        PlannerConfig,
        TerminationParams,
        TimingOptions,
    )
    from vfplan_pin.engine.problem import Problem
    from vfplan_pin.engine.result import PlanResult, Status, Target
    from vfplan_pin.errors import ConfigError, InputError, RobotError, ScenarioError, VfplanError
    from vfplan_pin.io.robot_file import load_robot
    from vfplan_pin.io.scenario import Scenario, build_problem, load_scenario, parse_scenario
    from vfplan_pin.methods.online import OnlineResult, run_online
    from vfplan_pin.methods.vf import StepForces, VirtualForcePlanner
    from vfplan_pin.model.collision import Clearance, CollisionChecker
    from vfplan_pin.model.ik import IKResult, solve_ik
    from vfplan_pin.model.motion import LinearMotion, Motion, SinusoidMotion, WaypointMotion
    from vfplan_pin.model.obstacles import Obstacle, ObstacleSpec, Pose, build_obstacle, obstacle_poses
    from vfplan_pin.model.robot import EllipsoidSpec, Robot
    from vfplan_pin.model.scene_motion import MovingScene


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'vfplan_pin' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # served once; later look-ups do not come here
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})


__all__ = [
    "__version__",
    "plan",
    "make_planner",
    "AttractionParams",
    "FieldParams",
    "DynamicsParams",
    "TerminationParams",
    "PlannerConfig",
    "VfplanError",
    "ConfigError",
    "InputError",
    "ScenarioError",
    "RobotError",
    "Robot",
    "EllipsoidSpec",
    "load_robot",
    "Obstacle",
    "ObstacleSpec",
    "Pose",
    "build_obstacle",
    "obstacle_poses",
    "Motion",
    "LinearMotion",
    "WaypointMotion",
    "SinusoidMotion",
    "MovingScene",
    "run_online",
    "OnlineOptions",
    "OnlineResult",
    "Clearance",
    "CollisionChecker",
    "VirtualForcePlanner",
    "StepForces",
    "PlanResult",
    "Status",
    "Target",
    "Scenario",
    "TimingOptions",
    "Problem",
    "IKResult",
    "solve_ik",
    "TimingLimits",
    "TimedTrajectory",
    "time_path",
    "load_scenario",
    "parse_scenario",
    "build_problem",
]
