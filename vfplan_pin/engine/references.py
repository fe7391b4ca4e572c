"""What the engine drives towards: a :class:`Reference` says, each step, where to pull and where the springs rest.

Two references cover every method that drives the dynamics:

* :class:`TargetSequence`: end-effector targets in order (the paper's method;
  a joint-space goal captures the springs near it), optionally with a spring
  rest per target (the hybrid's intermediate goals);
* :class:`GoalConfiguration`: a joint configuration (springs at it, the
  end-effector pulled to its forward kinematics; the OMPL planner's goal phase).

Each returns a :class:`Command` per step, or ``None`` when it is reached, and
a progress value (lower is better) that the engine's stall rule watches.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from vfplan_pin.engine.result import Target
from vfplan_pin.errors import ConfigError
from vfplan_pin.forces.arguments import number, point, vector
from vfplan_pin.forces.base import RobotState

__all__ = ["Command", "Reference", "TargetSequence", "GoalConfiguration", "CAPTURE_RADIUS_M"]

#: For a joint-space goal: within this end-effector distance [m] the springs take the arm to the goal posture.
CAPTURE_RADIUS_M = 0.05


@dataclass
class Command:
    """One step's reference.

    Attributes:
        target: Where F_att pulls the end-effector [m]; ``None``: no pull.
        progress: Distance still to go (any unit; lower is better) for the stall rule.
        rest: New spring rest configuration [rad], or ``None`` (unchanged).
        stiffness: New spring stiffness k_sp [N m/rad], or ``None`` (unchanged).
        field_on: Whether the repulsive field acts.
        reset_progress: A new sub-goal began: the stall rule starts over.
    """

    target: np.ndarray | None
    progress: float
    rest: np.ndarray | None = None
    stiffness: np.ndarray | None = None
    field_on: bool = True
    reset_progress: bool = False


class Reference(Protocol):
    """Where to go, step by step."""

    def command(self, step: int, q: np.ndarray, state: RobotState) -> Command | None:
        """This step's command at ``q``, or ``None``: reached."""
        ...


class TargetSequence:
    """End-effector targets visited in order (the paper's method).

    **Joint-space goals** (``Target.configuration``).  The end-effector is
    pulled to the goal's forward-kinematics position as usual.  Once it is
    within :data:`CAPTURE_RADIUS_M` of it, the springs' rest moves to the
    goal configuration and their stiffness rises to ``capture_stiffness``
    (``I / (1 s)^2`` per joint: critically damped with beta = I / 1 s), which
    brings the arm into the goal posture; the field keeps acting.  The target
    is reached when the end-effector is within its tolerance and every joint
    within ``joint_tolerance``.  Progress (for the stall rule) is the
    end-effector error [m] plus 0.1 m per radian of joint error.

    Args:
        targets: The targets.
        rests: Optional spring rest configuration per target [rad]: when the run
            turns to target ``i`` the rest moves to ``rests[i]``.
        base_stiffness, capture_stiffness: k_sp before and after a joint-space capture [N m/rad]
            (one per joint: their length is the robot's nq).

    Raises:
        ConfigError: no targets, an item that is not a :class:`Target`, rests or goal
            configurations of another length than the stiffness vectors, or non-finite values.
    """

    def __init__(self, targets: Sequence[Target], rests: Sequence[np.ndarray] | None, base_stiffness: np.ndarray,
                 capture_stiffness: np.ndarray):
        key = "TargetSequence"
        if not len(targets) or not all(isinstance(t, Target) for t in targets):
            raise ConfigError(f"{key}.targets", "one Target or more", [type(t).__name__ for t in targets])
        k0 = np.asarray(base_stiffness)
        n = k0.shape[0] if k0.ndim == 1 else -1
        base_stiffness = vector(base_stiffness, n, f"{key}.base_stiffness", "finite stiffnesses >= 0 [N m/rad]")
        capture_stiffness = vector(capture_stiffness, n, f"{key}.capture_stiffness",
                                   f"{n} finite stiffnesses >= 0 [N m/rad]")
        if np.any(base_stiffness < 0) or np.any(capture_stiffness < 0):
            raise ConfigError(f"{key}.base_stiffness", "stiffnesses >= 0 [N m/rad]",
                              [base_stiffness.tolist(), capture_stiffness.tolist()])
        for i, t in enumerate(targets):
            if t.configuration is not None and len(t.configuration) != n:
                raise ConfigError(f"{key}.targets[{i}].configuration", f"{n} joint values", len(t.configuration))
        if rests is not None:
            if len(rests) != len(targets):
                raise ConfigError(f"{key}.rests", f"one rest configuration per target ({len(targets)})", len(rests))
            rests = [vector(r, n, f"{key}.rests[{i}]", f"{n} finite joint positions [rad]")
                     for i, r in enumerate(rests)]
        self._nq = n
        self.goals = [np.asarray(t.position, float) for t in targets]
        self.tols = [float(t.tolerance) for t in targets]
        self.jtols = [float(t.joint_tolerance) for t in targets]
        self.qgoals = [None if t.configuration is None else np.asarray(t.configuration, float) for t in targets]
        self.rests = None if rests is None else [np.asarray(r, float) for r in rests]
        self.base_stiffness = np.asarray(base_stiffness, float)
        self.capture_stiffness = np.asarray(capture_stiffness, float)
        self.index = 0
        self.captured = False
        self.reached_steps: list[int] = []
        self.error_m = math.inf

    @property
    def current(self) -> np.ndarray:
        """The target being driven to (the last one once all are reached) [m]."""
        return self.goals[min(self.index, len(self.goals) - 1)]

    def _errors(self, q: np.ndarray, ee: np.ndarray) -> tuple[float, float]:
        g = self.goals[self.index]
        ex, ey, ez = g[0] - ee[0], g[1] - ee[1], g[2] - ee[2]
        err = math.sqrt(ex * ex + ey * ey + ez * ez)
        qg = self.qgoals[self.index]
        return err, (0.0 if qg is None else float(np.max(np.abs(q - qg))))

    def command(self, step: int, q: np.ndarray, state: RobotState) -> Command | None:
        """This step's :class:`Command` at ``q`` (the state's own ``q``, or ``nq`` finite values), or ``None``."""
        if q is not state.q:  # the engine passes the state's own (checked) q: nothing to check
            q = vector(q, self._nq, "TargetSequence.command.q", f"{self._nq} finite joint positions [rad]")
        err, jerr = self._errors(q, state.ee)
        rest = stiffness = None
        switched = False
        while err <= self.tols[self.index] and (self.qgoals[self.index] is None or jerr <= self.jtols[self.index]):
            self.reached_steps.append(step)
            switched = True
            if self.captured:
                stiffness = self.base_stiffness
                self.captured = False
            if self.index + 1 == len(self.goals):
                self.error_m = err
                return None
            self.index += 1
            if self.rests is not None:
                rest = self.rests[self.index]
            err, jerr = self._errors(q, state.ee)
        qg = self.qgoals[self.index]
        if qg is not None and not self.captured and err <= CAPTURE_RADIUS_M:
            rest, stiffness = qg, self.capture_stiffness
            self.captured = True
        self.error_m = err
        return Command(target=self.goals[self.index], progress=err + 0.1 * jerr, rest=rest, stiffness=stiffness,
                       reset_progress=switched)


class GoalConfiguration:
    """A joint configuration: the springs rest at it, the end-effector is pulled to its FK.

    Reached within ``tol`` [rad] (Euclidean); progress is the joint distance [rad].

    Raises:
        ConfigError: ``q_goal`` not finite joint values, ``target`` not 3 finite coordinates [m],
            or ``tol`` not a finite number > 0.
    """

    def __init__(self, q_goal: np.ndarray, target: np.ndarray, tol: float):
        key = "GoalConfiguration"
        self.q_goal = vector(q_goal, np.size(q_goal), f"{key}.q_goal", "finite joint positions [rad]").copy()
        self.target = point(target, f"{key}.target").copy()
        self.tol = number(tol, f"{key}.tol", "a finite tolerance > 0 [rad]", low=0.0, low_open=True)
        self._first = True

    def command(self, step: int, q: np.ndarray, state: RobotState) -> Command | None:
        """Pull to the goal's FK, springs at the goal; ``None`` once ``q`` is within ``tol`` of it."""
        if q is not state.q:
            n = len(self.q_goal)
            q = vector(q, n, "GoalConfiguration.command.q", f"{n} finite joint positions [rad]")
        err = float(np.linalg.norm(q - self.q_goal))
        if err <= self.tol:
            return None
        rest = self.q_goal if self._first else None
        self._first = False
        return Command(target=self.target, progress=err, rest=rest)
