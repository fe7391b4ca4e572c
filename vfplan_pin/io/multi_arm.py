"""Multi-arm scenarios (``arms:``, scenarios/README.md) made concrete: each arm placed, checked, one shared scene.

Each arm is built as a one-arm problem (:func:`~vfplan_pin.io.scenario.build_problem`: joint
count and limits, the start free against the scene at t = 0 and of self-collision, targets
within reach) with its robot placed at its base (:func:`~vfplan_pin.model.robot.place_robot`)
and errors keyed ``arms[i]....``; then the arms' starts are checked against each other
(:class:`~vfplan_pin.model.arms.ArmArmChecker`).  The obstacles are built once and shared.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from vfplan_pin.engine.problem import Problem
from vfplan_pin.errors import ScenarioError
from vfplan_pin.io.robot_file import load_robot
from vfplan_pin.io.scenario import Scenario, build_problem
from vfplan_pin.model.arms import ArmArmChecker
from vfplan_pin.model.obstacles import Obstacle, build_obstacle
from vfplan_pin.model.robot import place_robot

__all__ = ["MultiProblem", "build_multi_problem"]


@dataclass
class MultiProblem:
    """A multi-arm scenario made concrete.

    Attributes:
        scenario: The scenario (its ``arms`` non-empty).
        names: The arms' names, in file order.
        arms: One one-arm :class:`~vfplan_pin.engine.problem.Problem` per arm (placed robot, start,
            world targets, the arm's checker against the scene and itself), sharing ``obstacles``.
        obstacles: The scene, built once (moving obstacles placed at t = 0).
    """

    scenario: Scenario
    names: list[str]
    arms: list[Problem]
    obstacles: list[Obstacle]


def build_multi_problem(scenario: Scenario) -> MultiProblem:
    """Build every arm of ``scenario`` (see the module docstring).

    Raises:
        InputError: what :func:`~vfplan_pin.io.scenario.build_problem` refuses, keyed ``arms[i]...``;
            two arms' starts touching, keyed ``arms[j].start`` (or ``start_deg``, as the file has it); a
            scenario without ``arms``.
    """
    src = scenario.source
    if not scenario.arms:
        raise ScenarioError(src, "arms", "a multi-arm scenario (an arms: list)")
    obstacles = [build_obstacle(spec, src, f"obstacles[{i}]", t=0.0) for i, spec in enumerate(scenario.obstacles)]
    arms: list[Problem] = []
    for i, arm in enumerate(scenario.arms):
        kp = f"arms[{i}]."
        robot = place_robot(load_robot(arm.robot, src, f"{kp}robot"), arm.base.se3(), name=arm.robot)
        one = dataclasses.replace(scenario, arms=(), robot=arm.robot, start=arm.start, targets=arm.targets,
                                  start_key=arm.start_key)
        arms.append(build_problem(one, robot=robot, key_prefix=kp, obstacles=obstacles))
    names = [a.name for a in scenario.arms]
    for j in range(1, len(arms)):
        for i in range(j):
            c = ArmArmChecker([names[i], names[j]], [arms[i].robot, arms[j].robot]).clearance(
                [arms[i].start, arms[j].start])
            if c.distance <= 0.0:
                raise ScenarioError(src, f"arms[{j}].{scenario.arms[j].start_key}",
                                    f"a start free of collision with arm {names[i]!r} at its start",
                                    f"{c.a} touches {c.b}")
    return MultiProblem(scenario=scenario, names=names, arms=arms, obstacles=obstacles)

