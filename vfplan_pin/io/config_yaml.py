"""Config objects read from YAML by their own declared rules (:mod:`vfplan_pin.params`).

:func:`config_from_node` reads any frozen config class of
:mod:`vfplan_pin.config` from a mapping: each key is a field (or, for a
nested object declared ``flat``, one of its fields), each value is checked by
the field's declared rule, and each error is one line naming the file and the
key path, ``scenario.yaml: planner.hybrid.band_er: a number in (0, 1] (got 2)``.
Rules that tie several fields together are the class's own (its
``__post_init__``); their errors name the key of the field they report.

The one check that needs more than the declaration is
``hybrid.global_planner``: a name OMPL knows, checked here when the file is
read (with OMPL imported then, not before).
"""

from __future__ import annotations

from typing import Any, TypeVar

from vfplan_pin.config import PlannerConfig
from vfplan_pin.errors import ConfigError
from vfplan_pin.io.schema import Node
from vfplan_pin.params import RuleViolation, flat_nested, nested_of, rules_of

__all__ = ["config_from_node", "planner_config_from_node", "keys_set"]

C = TypeVar("C")


def planner_config_from_node(node: Node | None) -> PlannerConfig:
    """A scenario's ``planner:`` mapping (``None``: the defaults)."""
    return config_from_node(PlannerConfig, node)


def config_from_node(cls: type[C], node: Node | None) -> C:
    """An object of config class ``cls`` from a YAML mapping (``None``: the defaults).

    Raises:
        InputError: of ``node``'s kind (e.g. :class:`~vfplan_pin.errors.ScenarioError`), naming the key.
    """
    if node is None:
        return cls()
    kwargs, where = _read(cls, node)
    try:
        return cls(**kwargs)
    except ConfigError as exc:  # a rule over several fields (the class's __post_init__)
        child = where.get(exc.field)
        raise (child or node).fail(exc.expected, exc.got) from None


def keys_set(cls: type, node: Node | None) -> frozenset[str]:
    """List the dotted field paths of ``cls`` that a mapping sets.

    ``field.k_f``; a flat object's keys under its own name, ``termination.max_iterations``; a null
    value is an absent key.  A nested block names the keys it sets, not itself:
    ``attraction: {k_att: 100}`` leaves ``attraction.capture_radius_m`` unset.  Read after
    :func:`config_from_node` accepted ``node`` (its keys are known then).
    """
    if node is None or node.value is None:
        return frozenset()
    subs = nested_of(cls)
    flat = {name: subs[name] for name in flat_nested(cls)}
    flat_keys = {key: name for name, sub in flat.items() for key in (*rules_of(sub), *nested_of(sub))}
    out: set[str] = set()
    for key, child in node.items():
        if child.value is None:
            continue
        if key in subs and key not in flat:  # a nested block sets its own keys only, not the whole object
            out |= {f"{key}.{k}" for k in keys_set(subs[key], child)}
        else:
            out.add(f"{flat_keys[key]}.{key}" if key in flat_keys else key)
    return frozenset(out)


def _read(cls: type, node: Node) -> tuple[dict[str, Any], dict[str, Node]]:
    """The keyword arguments of ``cls`` in ``node``, and the node of each (for cross-field errors)."""
    rules = rules_of(cls)
    subs = nested_of(cls)
    flat = {name: subs[name] for name in flat_nested(cls)}
    flat_keys = {key: name for name, sub in flat.items() for key in (*rules_of(sub), *nested_of(sub))}
    node.mapping(set(rules) | (set(subs) - set(flat)) | set(flat_keys))
    kwargs: dict[str, Any] = {}
    where: dict[str, Node] = {}
    flat_nodes: dict[str, dict[str, Any]] = {}
    for key, child in node.items():
        if child.value is None:  # an empty key is an absent one: the default
            continue
        if key in flat_keys:
            flat_nodes.setdefault(flat_keys[key], {})[key] = child.value
            continue
        where[key] = child
        if key in subs:
            kwargs[key] = config_from_node(subs[key], child)
        else:
            kwargs[key] = _value(cls, key, child)
    for name, values in flat_nodes.items():  # a flat object: its keys, read from the parent's mapping
        sub_node = Node(values, node.file, node.path, node.error)
        sub_kwargs, sub_where = _read(flat[name], sub_node)
        where.update({k: node[k] for k in sub_where})
        try:
            kwargs[name] = flat[name](**sub_kwargs)
        except ConfigError as exc:
            raise (node.get(exc.field) or node).fail(exc.expected, exc.got) from None
    return kwargs, where


def _value(cls: type, key: str, child: Node) -> Any:
    """One field's value, by its declared rule."""
    rule = rules_of(cls)[key]
    try:
        value = rule.coerce(child.value)
    except RuleViolation:
        raise child.fail(rule.expected(), child.value) from None
    if rule.check == "ompl_planner":
        _check_global_planner(child, value)
    return value


def _check_global_planner(node: Node, name: str) -> None:
    """Check now (not at plan time) an OMPL planner name for :func:`~vfplan_pin.adapters.ompl.global_plan.plan_global`.

    Without OMPL the name is taken as written; the hybrid and ompl methods
    then fail for want of OMPL anyway.
    """
    from vfplan_pin.io.ompl_names import global_planner_problem

    try:
        problem = global_planner_problem(name)
    except ImportError:  # pragma: no cover - OMPL is a dependency
        return
    if problem is not None:
        raise node.fail(problem, name)
