"""The paper's method (``vf``) and its exact-distance baseline (``vf-exact``).

The planner builds the pieces once (the robot's kinematics, the attraction,
the field, eq (24), the dynamics, the exact collision test) and runs them
through the one engine (:class:`~vfplan_pin.engine.loop.Engine`) with the
targets as the reference (:class:`~vfplan_pin.engine.references.TargetSequence`).
After the loop, the exact Coal clearance of every step is computed for the
metrics (:func:`~vfplan_pin.engine.trace.result_from_trace`); its cost is
reported apart (``check_time_s``), not in the time per iteration.

Use :meth:`VirtualForcePlanner.step_forces` to inspect the forces of one state
without running a plan.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from vfplan_pin.config import PlannerConfig
from vfplan_pin.engine.build import build_engine
from vfplan_pin.engine.loop import STEP_CHECK_RAD, RunOutcome, StopRule
from vfplan_pin.engine.references import CAPTURE_RADIUS_M, TargetSequence
from vfplan_pin.engine.result import PlanResult, Status, Target
from vfplan_pin.engine.trace import Trace, result_from_trace
from vfplan_pin.errors import InputError
from vfplan_pin.forces.arguments import real_array, vector
from vfplan_pin.forces.assemble import StepForces
from vfplan_pin.forces.ellipsoid_force import EllipsoidFieldForce
from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.model.obstacles import Obstacle
from vfplan_pin.model.robot import Robot

__all__ = ["VirtualForcePlanner", "StepForces", "CAPTURE_RADIUS_M", "STEP_CHECK_RAD"]


def _api_error(key: str, expected: str, got: object) -> InputError:
    return InputError("<api>", key, expected, got)


class VirtualForcePlanner:
    """The paper's planner for one robot in one static scene (a :class:`~vfplan_pin.engine.planner.Planner`).

    Args:
        robot: The manipulator.
        obstacles: The scene.
        config: Planner parameters (``None``: the paper preset).
        allowed_contacts: (link, obstacle) pairs allowed to touch, beyond the robot's own.
        checker: The shared collision checker of this robot and scene (default: a new one).
        field: The repulsive field's class: the paper's ellipsoids (``vf``) by default,
            :class:`~vfplan_pin.forces.exact_field.ExactDistanceForce` for ``vf-exact``.
        method: The method's name, reported in results (default: ``config.method``).

    The in-loop test of each step asks the checker's sphere filter first where the checker has one
    (a hybrid planner's, or after :func:`~vfplan_pin.model.fast_validity.fast_validity` on it): the same
    answers, the step test about 3x cheaper.  This planner does not fit the spheres itself: their kernels
    take some 35 s to compile the first time on a machine, for a 10-15 % faster iteration.
    """

    def __init__(self, robot: Robot, obstacles: Sequence[Obstacle], config: PlannerConfig | None = None,
                 allowed_contacts: Sequence[tuple[str, str]] = (), *, checker: CollisionChecker | None = None,
                 field: type = EllipsoidFieldForce, method: str | None = None):
        self.robot = robot
        self.obstacles = list(obstacles)
        self.config = config or PlannerConfig()
        self.method = method or self.config.method
        self.checker = checker if checker is not None else CollisionChecker(robot, self.obstacles, allowed_contacts)
        self.engine = build_engine(robot, self.obstacles, self.config, allowed_contacts, self.checker, field=field)
        self.field = self.engine.assembly.field
        self.attraction = self.engine.assembly.attraction
        self.data = robot.model.createData()

    # ------------------------------------------------------------------
    def step_forces(self, q: np.ndarray, v: np.ndarray, target: np.ndarray) -> StepForces:
        """Build step: every force and the joint torque at state (q [rad], v [rad/s]) towards ``target`` [m].

        Raises:
            InputError: ``q`` or ``v`` not ``nq`` finite numbers, or ``target`` not 3 (naming the argument).
        """
        n, err = self.robot.nq, _api_error
        q = vector(q, n, "q", f"{n} finite joint positions [rad] for {self.robot.name}", error=err)
        v = vector(v, n, "v", f"{n} finite joint velocities [rad/s] for {self.robot.name}", error=err)
        target = vector(target, 3, "target", "3 finite coordinates [m]", error=err)
        state = self.engine.kinematics.state(self.data, q, v)
        pin.updateFramePlacements(self.robot.model, self.data)  # for inspecting frames (world_foci)
        return self.engine.assembly.inspect(state, target)

    def check_start(self, q: np.ndarray, source: str = "<api>", key_path: str = "start") -> None:
        """Raise :class:`InputError` for a start outside the limits or in collision."""
        q = np.asarray(q, float)
        r = self.robot
        if q.shape != (r.nq,):
            raise InputError(source, key_path, f"{r.nq} joint values for {r.name} ({', '.join(r.joint_names)})",
                             f"{q.size} values")
        if not np.all(np.isfinite(q)):
            raise InputError(source, key_path, "finite joint values")
        for i, name in enumerate(r.joint_names):
            if not (r.lower[i] - 1e-9 <= q[i] <= r.upper[i] + 1e-9):
                raise InputError(source, f"{key_path}[{i}]",
                                 f"{name} within its limits [{math.degrees(r.lower[i]):.1f}, "
                                 f"{math.degrees(r.upper[i]):.1f}] deg", f"{math.degrees(q[i]):.1f} deg")
        c = self.checker.clearance(q)
        if c.distance <= 0.0:
            raise InputError(source, key_path, "a start configuration free of collision (self-collision included)",
                             c.describe())

    # ------------------------------------------------------------------
    def run(self, q: np.ndarray, targets: Sequence[Target], rests: Sequence[np.ndarray] | None = None,
            trace: Trace | None = None, keep_colliding_step: bool = True
            ) -> tuple[RunOutcome, TargetSequence, Trace]:
        """The engine run of :meth:`plan`, without checks or a result: ``(outcome, reference, trace)``.

        ``trace`` continues an existing trace (it must end at ``q``); the
        reference's ``reached_steps`` are the trace steps at which targets were reached.
        With ``keep_colliding_step=False`` a step whose motion collides is
        dropped (the run ends at the last free state).
        """
        term = self.config.termination
        engine = self.engine
        dyn = engine.dynamics(q if rests is None else rests[0])
        ref = TargetSequence(targets, rests, dyn.stiffness.copy(), dyn.inertia.copy())  # capture: I / (1 s)^2
        stop = StopRule(max_iterations=term.max_iterations, stall_window=term.stall_window,
                        stall_tolerance=term.stall_tolerance, max_time_s=term.max_time_s,
                        keep_colliding_step=keep_colliding_step)
        out, trace = engine.run(q, ref, stop, dynamics=dyn, trace=trace)
        return out, ref, trace

    def plan(self, start: np.ndarray, targets: Sequence[Target],
             rests: Sequence[np.ndarray] | None = None) -> PlanResult:
        """Solve step: integrate from ``start`` through ``targets`` in order.

        Args:
            start: Start configuration [rad] (also the springs' rest position).
            targets: End-effector targets, visited in order (joint-space goals:
                see :class:`~vfplan_pin.engine.references.TargetSequence`).
            rests: Optional spring rest configuration per target [rad]: when
                the run turns to target ``i`` the rest moves to ``rests[i]``
                (the hybrid method puts it at each waypoint's configuration).
        """
        robot = self.robot
        q = real_array(start, "start", (None,), "joint values [rad]", finite=False, error=_api_error).copy()
        self.check_start(q)
        if not targets:
            raise InputError("<api>", "targets", "at least one target")
        if not all(isinstance(t, Target) for t in targets):
            raise InputError("<api>", "targets", "Target objects", [type(t).__name__ for t in targets])
        if rests is not None and len(rests) != len(targets):
            raise InputError("<api>", "rests", f"one rest configuration per target ({len(targets)})", f"{len(rests)}")
        for i, t in enumerate(targets):
            if t.configuration is not None and len(t.configuration) != robot.nq:
                raise InputError("<api>", f"targets[{i}].configuration", f"{robot.nq} joint values",
                                 f"{len(t.configuration)}")
        out, ref, trace = self.run(q, targets, rests)
        trace.target_steps = list(ref.reached_steps)
        ti = ref.index
        final_err = float(np.linalg.norm(ref.current - trace.ee[-1])) if len(trace.ee) == len(trace.path) else \
            float(np.linalg.norm(ref.current - robot.ee_position(trace.path[-1])))
        it = out.steps
        msg = {
            Status.REACHED: f"reached {len(targets)} target(s) in {it} iterations",
            Status.STALLED: f"stalled {final_err * 1000:.1f} mm from target {ti + 1} (local minimum)",
            Status.COLLISION: f"collision at iteration {trace.collision_step}",
            Status.MAX_ITERATIONS: f"stopped at the iteration cap, {final_err * 1000:.1f} mm from target {ti + 1}",
            Status.TIME_LIMIT: f"stopped at the time limit, {final_err * 1000:.1f} mm from target {ti + 1}",
        }[out.status]
        field = self.field
        return result_from_trace(trace, self.checker, status=out.status, method=self.method, n_targets=len(targets),
                                 targets_reached=len(trace.target_steps), final_error_m=final_err, message=msg,
                                 carrier_joints=tuple(field.carrier_joints), carrier_names=tuple(field.carrier_names))
