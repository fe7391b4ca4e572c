"""vfplan-pin: collision-free trajectory planning for manipulators with virtual forces.

The method is Chotiprayanakul et al., "Collision-Free Trajectory Planning for
Manipulator Using Virtual Force based Approach": an attractive force on the
end-effector (eqs 1-4), the 3D-F2 ellipsoid field on the links (eqs 10-14, 24),
forces to torques by Jacobians (eqs 17-21) and a spring-damper arm (eq 15).
"""

from __future__ import annotations

__version__ = "0.1.0"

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
from vfplan_pin.methods.vf import StepForces, VirtualForcePlanner
from vfplan_pin.model.collision import Clearance, CollisionChecker
from vfplan_pin.model.ik import IKResult, solve_ik
from vfplan_pin.model.motion import LinearMotion, Motion, SinusoidMotion, WaypointMotion
from vfplan_pin.model.obstacles import Obstacle, ObstacleSpec, Pose, build_obstacle, obstacle_poses
from vfplan_pin.model.robot import EllipsoidSpec, Robot

#: Names served lazily: the Ruckig adapter loads ruckig only when timing is asked for.
_LAZY = {"TimedTrajectory": "vfplan_pin.adapters.timing", "TimingLimits": "vfplan_pin.adapters.timing",
         "time_path": "vfplan_pin.adapters.timing",
         # online execution among moving obstacles (vfplan run): Ruckig's online mode, loaded when asked for
         "run_online": "vfplan_pin.methods.online",
         "OnlineResult": "vfplan_pin.methods.online", "MovingScene": "vfplan_pin.model.scene_motion"}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'vfplan_pin' has no attribute {name!r}")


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
