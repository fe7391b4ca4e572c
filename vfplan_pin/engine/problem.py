"""A planning problem made concrete: the robot, the obstacle geometry, the start and the targets, all checked.

Every planner takes its problem in this one shape, whoever built it: a
scenario file (:func:`vfplan_pin.io.scenario.build_problem`), a
MotionBenchMaker problem (:mod:`vfplan_pin.bench`), or a program of its own.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vfplan_pin.config import PlannerConfig
from vfplan_pin.engine.result import Target
from vfplan_pin.errors import ScenarioError
from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.model.obstacles import Obstacle
from vfplan_pin.model.robot import Robot

__all__ = ["Problem"]


@dataclass
class Problem:
    """A problem ready to plan.

    Attributes:
        scenario: What it was built from (a :class:`vfplan_pin.io.scenario.Scenario` for a
            scenario file; kept for reports: planners read the fields below).
        robot: The manipulator.
        obstacles: The scene's geometry (moving obstacles placed where they are at t = 0).
        start: Start configuration [rad], within the limits and collision-free.
        targets: End-effector targets, visited in order (joint-space goals carry their configuration).
        checker: The exact collision checker of this robot and scene, built once and shared.
        planner: The planner parameters the problem asks for (a scenario's ``planner:``).
        planner_keys: The fields of ``planner`` its scenario's ``planner:`` set (dotted paths): an online
            run's profile supplies the others (:func:`~vfplan_pin.config.profile_planner`); ``None``:
            every field was chosen, ``planner`` is used as it is.
        allowed_contacts: (link, obstacle) pairs allowed to touch, beyond the robot's own.
        name: The problem's name (a scenario's; names the default result folder).
        source: Where it came from (a file name, or ``"<api>"``), for messages.
        moving: Indices of the obstacles that move (empty: a static scene).
    """

    scenario: Any
    robot: Robot
    obstacles: list[Obstacle]
    start: np.ndarray
    targets: tuple[Target, ...]
    checker: CollisionChecker | None = None
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    planner_keys: frozenset[str] | None = None
    allowed_contacts: tuple[tuple[str, str], ...] = ()
    name: str = "problem"
    source: str = "<api>"
    moving: tuple[int, ...] = ()

    def require_static(self, what: str = "planning") -> None:
        """Refuse a scene with moving obstacles where only a static one makes sense.

        A plan made against obstacles frozen at one instant is neither collision-free
        nor checked once they move; that is asked for explicitly (a scenario's
        ``Scenario.frozen_at(t)``).

        Raises:
            ScenarioError: naming the first moving obstacle's ``motion`` key.
        """
        if self.moving:
            i = self.moving[0]
            raise ScenarioError(self.source, f"obstacles[{i}].motion",
                                f"a static scene for {what}, and obstacle {self.obstacles[i].name!r} moves "
                                f"({len(self.moving)} moving); vfplan run executes a moving scene online, and "
                                "Scenario.frozen_at(t) plans against the obstacles at time t")

    @staticmethod
    def moving_indices(obstacles: Sequence[Obstacle]) -> tuple[int, ...]:
        """Indices of the obstacles whose specification carries a motion."""
        return tuple(i for i, ob in enumerate(obstacles) if getattr(ob.spec, "motion", None) is not None)
