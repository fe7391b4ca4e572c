"""OMPL adapter: vfplan-pin's robots and Coal scenes in OMPL, and the VF method as an OMPL planner.

Four pieces, for ompl >= 2.0 (nanobind bindings; ``from ompl import base``):

* :func:`space_information` -- a ``RealVectorStateSpace`` over the joints with
  their limits, an exact Coal state validity checker, and a motion-check
  resolution in radians (OMPL takes it as a fraction of the space's maximum
  extent; we convert).
* :func:`plan_global` -- any geometric OMPL planner by name (RRTConnect, RRT,
  RRTstar, PRM, KPIECE1, BITstar, ...), simplified, then **checked densely with
  Coal** (every 0.0025 rad; OMPL's motion checks are every 0.01 rad).  OMPL's
  simplified paths can graze obstacles between its checks and ``simplifyMax``
  may return a path with colliding segments, so nothing leaves this module
  unchecked: a colliding simplification falls back to the unsimplified path,
  and a colliding path is a ``failed`` plan.
* :class:`VirtualForceOMPLPlanner` -- a subclass of ``ompl.base.Planner`` that
  plans with the paper's virtual-force dynamics; it works wherever an OMPL
  planner does (``og.SimpleSetup.setPlanner``, ``ompl.tools.Benchmark``).
* :func:`refine_path` -- drives the VF dynamics along any path (e.g. from
  RRTConnect) to make it smoother and keep it further from obstacles, then
  checks it densely; pieces that fail the check keep the original path.

Inside this module ``import ompl`` is the top-level OMPL package (absolute
imports; this file is ``vfplan_pin.ompl``).

Binding notes (ompl 2.0.1, measured): states come from ``allocState()``
(``ob.State`` has no constructor); a validity checker must return a Python
``bool``; start states are read with ``getPlannerInputStates()`` (the state
``getStartState(i)`` returns is freed by Python); ``Planner.getSpecs()`` cannot
be called (its return type is not bound); OMPL's seed 0 is ignored, so
:func:`seed_ompl` uses ``seed + 1``; nanobind prints leak warnings at exit
(:func:`silence_leak_warnings`).
"""

from __future__ import annotations

from vfplan_pin.adapters.ompl.global_plan import GlobalPlan, plan_global
from vfplan_pin.adapters.ompl.planner import VirtualForceOMPLPlanner
from vfplan_pin.adapters.ompl.refine import RefinedPath, refine_path
from vfplan_pin.adapters.ompl.space import (
    REFUSED_PLANNERS,
    CoalValidityChecker,
    array_to_path,
    array_to_state,
    goal_from_target,
    ompl_planner,
    path_to_array,
    planner_names,
    seed_ompl,
    silence_leak_warnings,
    space_information,
    state_to_array,
)
from vfplan_pin.model.paths import (
    CHECK_RESOLUTION,
    STRICT_RESOLUTION,
    PathCheck,
    check_path,
    densify,
    path_length,
    smoothness,
)

__all__ = [
    "CHECK_RESOLUTION",
    "STRICT_RESOLUTION",
    "REFUSED_PLANNERS",
    "CoalValidityChecker",
    "PathCheck",
    "GlobalPlan",
    "RefinedPath",
    "VirtualForceOMPLPlanner",
    "space_information",
    "seed_ompl",
    "silence_leak_warnings",
    "planner_names",
    "ompl_planner",
    "plan_global",
    "refine_path",
    "goal_from_target",
    "array_to_state",
    "state_to_array",
    "array_to_path",
    "path_to_array",
    "densify",
    "check_path",
    "path_length",
    "smoothness",
]
