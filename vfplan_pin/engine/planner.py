"""The planner contract: every planning method has this shape.

A planner is built for one problem (robot, scene, parameters, and the field
its VF layer uses: see :data:`vfplan_pin.registry.METHODS`) and answers
``plan(start, targets) -> PlanResult``.  Whatever a method measures about its
own run travels in the result (:attr:`~vfplan_pin.engine.result.PlanResult.info`,
a frozen :class:`~vfplan_pin.engine.result.MethodInfo`), so the CLI and the
benchmarks read every metric from the result alone.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np

from vfplan_pin.config import PlannerConfig
from vfplan_pin.engine.result import PlanResult, Target

__all__ = ["Planner"]


@runtime_checkable
class Planner(Protocol):
    """What :func:`vfplan_pin.api.make_planner` returns, for any method.

    Attributes:
        method: The method's name (:data:`vfplan_pin.registry.METHODS`).
        config: The parameters it plans with.
    """

    method: str
    config: PlannerConfig

    def plan(self, start: np.ndarray, targets: Sequence[Target]) -> PlanResult:
        """Plan from ``start`` [rad] through ``targets`` in order; an expected failure is a status, not an error."""
        ...

    def check_start(self, q: np.ndarray, source: str = "<api>", key_path: str = "start") -> None:
        """Raise :class:`~vfplan_pin.errors.InputError` for a start outside the limits or in collision."""
        ...
