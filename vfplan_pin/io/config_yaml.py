"""The scenario's ``planner:`` block, read into the frozen config objects of :mod:`vfplan_pin.config`.

The config objects know nothing of YAML; this module maps a validated
:class:`~vfplan_pin.io.schema.Node` onto them, and turns the errors they raise
into one-line :class:`~vfplan_pin.errors.InputError` exceptions naming the key.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from vfplan_pin.config import (
    METHOD_NAMES,
    AttractionParams,
    DynamicsParams,
    FieldParams,
    HybridParams,
    PlannerConfig,
    TerminationParams,
)
from vfplan_pin.errors import ConfigError
from vfplan_pin.io.schema import Node

__all__ = ["planner_config_from_node"]


def planner_config_from_node(node: Node | None) -> PlannerConfig:
    """Build from a scenario's ``planner:`` mapping (``None`` = defaults)."""
    if node is None:
        return PlannerConfig()
    node.mapping({"method", "max_iterations", "stall_window", "stall_tolerance",
                  "max_time_s", "seed", "attraction", "field", "dynamics", "hybrid"})
    method = node["method"].string(METHOD_NAMES) if node.get("method") else "vf"
    term: dict[str, Any] = {}
    if (n := node.get("max_iterations")) is not None:
        term["max_iterations"] = n.integer(min_value=1, max_value=10_000_000)
    if (n := node.get("stall_window")) is not None:
        term["stall_window"] = n.integer(min_value=2, max_value=10_000_000)
    if (n := node.get("stall_tolerance")) is not None:
        term["stall_tolerance"] = n.number(positive=True)
    if (n := node.get("max_time_s")) is not None:
        term["max_time_s"] = n.number(positive=True)
    seed = node["seed"].integer(min_value=0) if node.get("seed") else 0
    att = _dataclass_from_node(AttractionParams, node.get("attraction"))
    fld = _dataclass_from_node(FieldParams, node.get("field"))
    dyn = _dynamics_from_node(node.get("dynamics"))
    hyb = _hybrid_from_node(node.get("hybrid"))
    termination = _build(TerminationParams, node, term)
    return _build(PlannerConfig, node, dict(method=method, attraction=att, field=fld, dynamics=dyn,
                                            termination=termination, hybrid=hyb, seed=seed))



def _dataclass_from_node(cls, node: Node | None):
    if node is None:
        return cls()
    names = {f.name for f in dataclasses.fields(cls)}
    node.mapping(names)
    kwargs: dict[str, Any] = {}
    for key, child in node.items():
        default = getattr(cls(), key)
        if key == "cancel_attraction" and child.value == "support":
            kwargs[key] = "support"
        elif isinstance(default, bool):
            kwargs[key] = child.boolean()
        else:
            kwargs[key] = child.number(positive=True)
    return _build(cls, node, kwargs)


def _dynamics_from_node(node: Node | None) -> DynamicsParams:
    if node is None:
        return DynamicsParams()
    node.mapping({"mode", "dt", "inertia", "stiffness", "damping"})
    kwargs: dict = {}
    if (n := node.get("mode")) is not None:
        kwargs["mode"] = n.string(("paper", "rigid_body"))
    if (n := node.get("dt")) is not None:
        kwargs["dt"] = n.number(positive=True, max_value=10.0)
    for key in ("inertia", "stiffness"):
        if (n := node.get(key)) is not None:
            kwargs[key] = n.vector(nonnegative=True)
    if (n := node.get("damping")) is not None:
        kwargs["damping"] = n.vector(nonnegative=True) if isinstance(n.value, list) else n.number(min_value=0.0)
    return _build(DynamicsParams, node, kwargs)


def _hybrid_from_node(node: Node | None) -> HybridParams:
    if node is None:
        return HybridParams()
    node.mapping({f.name for f in dataclasses.fields(HybridParams)})
    kwargs: dict = {}
    for key, child in node.items():
        if key == "global_planner":
            kwargs[key] = _global_planner(child)
        elif key == "ompl_iterations":
            kwargs[key] = child.integer(min_value=1, max_value=1_000_000_000)
        elif key in ("max_replans",):
            kwargs[key] = child.integer(min_value=0, max_value=100)
        elif key == "band_iterations":
            kwargs[key] = child.integer(min_value=0, max_value=10_000)
        elif key in ("ik_restarts", "ik_solutions"):
            kwargs[key] = child.integer(min_value=1, max_value=10_000)
        else:
            kwargs[key] = child.number(positive=True, max_value=1e4)
    return _build(HybridParams, node, kwargs)


def _global_planner(node: Node) -> str:
    """An OMPL planner name :func:`~vfplan_pin.adapters.ompl.plan_global` accepts, checked now (not at plan time).

    Without OMPL the name is taken as written; the hybrid and ompl methods
    then fail for want of OMPL anyway.
    """
    from vfplan_pin.io.ompl_names import global_planner_problem

    name = node.string()
    try:
        problem = global_planner_problem(name)
    except ImportError:  # pragma: no cover - OMPL is a dependency
        return name
    if problem is not None:
        raise node.fail(problem, name)
    return name


def _build(cls, node: Node, kwargs: dict):
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        raise node.fail(f"{exc.key}: {exc.expected}", exc.got) from None
    except (TypeError, ValueError) as exc:
        raise node.fail(str(exc)) from None
