"""The planning methods by name: the one table from a method name to its planner and its field.

Each method is one line of :data:`METHODS`: its planner class and the
repulsive field it is given, by import path (``"module:Class"``).  The paths
are resolved only when a planner is made (:func:`vfplan_pin.api.make_planner`),
so this table sits at the bottom of the layers: the config objects check
``planner.method`` against it and reading a scenario loads no planner.
Nothing else in the package tests a method's name.  Adding a method is its
module and one line here.

Every planner class is built as ``Cls(robot, obstacles, config,
allowed_contacts, *, checker=..., field=FieldCls, method=name)`` and follows
:class:`vfplan_pin.engine.planner.Planner`.  A field class is built as
``FieldCls(robot, obstacles, field_params, allowed_contacts)`` and follows
:class:`vfplan_pin.forces.base.Field`.
"""

from __future__ import annotations

import importlib
import types
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["MethodSpec", "METHODS", "METHOD_NAMES", "resolve"]

_ELLIPSOIDS = "vfplan_pin.forces.ellipsoid_force:EllipsoidFieldForce"
_EXACT = "vfplan_pin.forces.exact_field:ExactDistanceForce"


@dataclass(frozen=True)
class MethodSpec:
    """One planning method.

    Attributes:
        name: Its name (``planner.method``, ``--method``).
        planner: Import path of its planner class, ``"module:Class"``.
        field: Import path of the repulsive field its VF layer uses, ``"module:Class"``.
        summary: One line for help texts.
    """

    name: str
    planner: str
    field: str
    summary: str

    def planner_class(self) -> Any:
        """The planner class (imported now)."""
        return resolve(self.planner)

    def field_class(self) -> Any:
        """The field class (imported now)."""
        return resolve(self.field)


#: name -> method, in the order methods are listed (help texts, the default benchmark order).
METHODS: Mapping[str, MethodSpec] = types.MappingProxyType({m.name: m for m in (
    MethodSpec("vf", "vfplan_pin.methods.vf:VirtualForcePlanner", _ELLIPSOIDS,
               "the paper's method: the 3D-F2 ellipsoid field, eqs (1)-(24)"),
    MethodSpec("vf-exact", "vfplan_pin.methods.vf:VirtualForcePlanner", _EXACT,
               "the same loop, with repulsion from exact Coal distances (the baseline)"),
    MethodSpec("hybrid", "vfplan_pin.methods.hybrid:HybridPlanner", _ELLIPSOIDS,
               "OMPL's certified global path, refined by the VF layer (an elastic band in the 3D-F2 field)"),
    MethodSpec("ompl", "vfplan_pin.methods.hybrid:OmplOnlyPlanner", _ELLIPSOIDS,
               "the global planner alone: IK goals, OMPL, simplification, certification"),
)})

#: The method names, in order.
METHOD_NAMES: tuple[str, ...] = tuple(METHODS)


def resolve(path: str) -> Any:
    """The object an import path ``"module:attribute"`` names."""
    module, _, attr = path.partition(":")
    return getattr(importlib.import_module(module), attr)
