"""The virtual-force engine: the one loop that steps the paper's dynamics (paper Fig. 4).

Per step:

1. kinematics and Jacobians at q (:class:`~vfplan_pin.forces.base.Kinematics`);
2. the reference's command: where to pull, where the springs rest
   (:mod:`~vfplan_pin.engine.references`), and the stop rule;
3. F_att, the repulsive field and eq (24), and tau = sum J^T F, eqs (1)-(24)
   (:class:`~vfplan_pin.forces.assemble.ForceAssembly`);
4. one implicit step of eq (15) (:mod:`~vfplan_pin.engine.eq15_dynamics`);
5. an exact Coal test of the whole motion q -> q+ (a collision stops the run);
6. the step is recorded in the :class:`~vfplan_pin.engine.trace.Trace`.

Every planner (the paper's method, the hybrid's VF layer, path refinement and
the OMPL planner) runs through :meth:`Engine.run`; they differ only in the
reference, the stop rule and the springs.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from vfplan_pin.config import DynamicsParams
from vfplan_pin.engine.eq15_dynamics import SpringDamperDynamics
from vfplan_pin.engine.references import Reference
from vfplan_pin.engine.result import Status
from vfplan_pin.engine.trace import Trace
from vfplan_pin.errors import ConfigError
from vfplan_pin.forces.arguments import count, number, vector, within_limits
from vfplan_pin.forces.assemble import ForceAssembly
from vfplan_pin.model.collision import CollisionChecker

__all__ = ["Engine", "StopRule", "RunOutcome", "STEP_CHECK_RAD"]

#: The in-loop collision test checks every step at this joint spacing [rad] (when one swept call cannot decide).
STEP_CHECK_RAD = 0.01


@dataclass(frozen=True, kw_only=True)
class StopRule:
    """When a run stops, besides its reference being reached.

    Attributes:
        max_iterations: Hard cap on steps.
        stall_window: Stalled when progress has not improved by ``stall_tolerance`` over this many steps.
        stall_tolerance: Improvement that counts (the reference's progress unit).
        max_time_s: Wall-clock budget [s] (``None``: none).
        should_stop: Polled every ``check_every`` steps (e.g. OMPL's termination condition).
        check_every: Steps between polls of ``should_stop``.
        keep_colliding_step: Keep the state whose motion collided in the trace (the paper's
            method reports it); otherwise it is dropped (refinement, OMPL).
    """

    max_iterations: int
    stall_window: int
    stall_tolerance: float
    max_time_s: float | None = None
    should_stop: Callable[[], bool] | None = None
    check_every: int = 10
    keep_colliding_step: bool = True

    def __post_init__(self) -> None:
        count(self.max_iterations, "StopRule.max_iterations", "an integer >= 0")
        count(self.stall_window, "StopRule.stall_window", "an integer >= 1", low=1)
        count(self.check_every, "StopRule.check_every", "an integer >= 1", low=1)
        number(self.stall_tolerance, "StopRule.stall_tolerance", "a finite number >= 0", low=0.0)
        if self.max_time_s is not None:
            number(self.max_time_s, "StopRule.max_time_s", "a finite time > 0 [s] or None", low=0.0, low_open=True)
        if self.should_stop is not None and not callable(self.should_stop):
            raise ConfigError("StopRule.should_stop", "a function of no arguments returning a bool, or None",
                              type(self.should_stop).__name__)


@dataclass
class RunOutcome:
    """How one :meth:`Engine.run` ended.

    Attributes:
        status: ``reached`` (the reference said so), ``stalled``, ``collision``,
            ``max_iterations``, ``time_limit`` or ``terminated``.
        q, v: The last state [rad, rad/s].
        steps: Steps taken in this run.
    """

    status: Status
    q: np.ndarray
    v: np.ndarray
    steps: int


def _target(target: object) -> np.ndarray:
    """A reference's target: 3 finite coordinates [m] (a custom :class:`Reference` may get it wrong)."""
    return vector(target, 3, "Engine.run: reference.command(...).target", "3 finite coordinates [m] or None")


class Engine:
    """Steps the VF dynamics for one robot in one scene.

    Args:
        assembly: The forces (attraction, field, eq (24)) and torques.
        dynamics: Eq (15)'s parameters.
        checker: The exact collision test of each step's motion.
        step_check_rad: Joint spacing [rad] of that test when it samples.

    Raises:
        ConfigError: ``step_check_rad`` not a finite spacing > 0, or ``dynamics`` not a
            :class:`~vfplan_pin.config.DynamicsParams`.
    """

    def __init__(self, assembly: ForceAssembly, dynamics: DynamicsParams, checker: CollisionChecker,
                 step_check_rad: float = STEP_CHECK_RAD):
        step_check_rad = number(step_check_rad, "Engine.step_check_rad", "a finite joint spacing > 0 [rad]",
                                low=0.0, low_open=True)
        if not isinstance(dynamics, DynamicsParams):
            raise ConfigError("Engine.dynamics", "a DynamicsParams", type(dynamics).__name__)
        self.assembly = assembly
        self.kinematics = assembly.kinematics
        self.robot = assembly.robot
        self.dynamics_params = dynamics
        self.checker = checker
        self.step_check_rad = float(step_check_rad)
        self.data = self.robot.model.createData()
        self.n_carriers = len(assembly.field.carrier_joints)

    def dynamics(self, rest: np.ndarray, stiffness: np.ndarray | None = None) -> SpringDamperDynamics:
        """Eq (15) for this robot, the springs at ``rest`` [rad] (and ``stiffness`` [N m/rad], default the params').

        Raises:
            ConfigError: ``rest`` or ``stiffness`` not ``nq`` finite values (``stiffness`` >= 0).
        """
        r = self.robot
        dyn = SpringDamperDynamics(r.model, self.dynamics_params, rest, r.lower, r.upper)
        if stiffness is not None:
            dyn.set_stiffness(stiffness)
        return dyn

    def new_trace(self) -> Trace:
        """An empty :class:`~vfplan_pin.engine.trace.Trace` with this field's carriers."""
        return Trace(n_carriers=self.n_carriers)

    def run(self, q0: np.ndarray, reference: Reference, stop: StopRule, *, rest: np.ndarray | None = None,
            stiffness: np.ndarray | None = None, v0: np.ndarray | None = None, trace: Trace | None = None,
            dynamics: SpringDamperDynamics | None = None) -> tuple[RunOutcome, Trace]:
        """Drive from ``q0`` (velocity ``v0``, default 0) by ``reference`` until it is reached or ``stop`` fires.

        Args:
            q0: Start configuration [rad].
            reference: Where to go (see :mod:`~vfplan_pin.engine.references`).
            stop: The stop rule.
            rest, stiffness: The springs' initial rest [rad] (default ``q0``) and stiffness [N m/rad].
            v0: Initial joint velocity [rad/s].
            trace: Append to this trace (which must end at ``q0``); default a new one.
            dynamics: Use this integrator instead of a new one (its rest and stiffness as they are).

        Returns:
            ``(outcome, trace)``.

        Raises:
            ConfigError: ``q0``, ``v0``, ``rest`` or ``stiffness`` not ``nq`` finite values (``q0``
                within the joint limits, +- 1e-6 rad), a
                ``stop`` that is not a :class:`StopRule`, a ``reference`` without ``command``, or
                ``dynamics`` of another robot.  They are checked once, here: the loop then steps
                the unchecked pieces (``Kinematics._state``, ``ForceAssembly._step``,
                ``SpringDamperDynamics._step``) on its own finite state.
        """
        kin, assembly, checker = self.kinematics, self.assembly, self.checker
        data = self.data
        n = self.robot.nq
        q = vector(q0, n, "Engine.run.q0", f"{n} finite joint positions [rad]").copy()
        within_limits(q, self.robot.lower, self.robot.upper, "Engine.run.q0", self.robot.joint_names)
        v = np.zeros(n) if v0 is None else vector(v0, n, "Engine.run.v0", f"{n} finite joint velocities [rad/s]").copy()
        if not isinstance(stop, StopRule):
            raise ConfigError("Engine.run.stop", "a StopRule", type(stop).__name__)
        if not callable(getattr(reference, "command", None)):
            raise ConfigError("Engine.run.reference", "a Reference (with a command(step, q, state) method)",
                              type(reference).__name__)
        if dynamics is not None and (not isinstance(dynamics, SpringDamperDynamics) or dynamics.q_rest.shape != (n,)):
            raise ConfigError("Engine.run.dynamics", f"a SpringDamperDynamics of this robot ({n} joints)",
                              type(dynamics).__name__)
        dyn = dynamics or self.dynamics(q if rest is None else rest, stiffness)
        trace = trace if trace is not None else self.new_trace()
        trace.start(q)
        if len(trace.ee) == len(trace.path):
            trace.ee.pop()  # the first step records the end-effector at q0 again
        base = trace.steps
        best, last = math.inf, 0
        it = 0
        status = Status.MAX_ITERATIONS
        clock = time.perf_counter
        last_target = None
        t_start = clock()
        while True:
            t0 = clock()
            state = kin._state(data, q, v)
            trace.ee.append(state.ee)
            cmd = reference.command(base + it, q, state)
            if cmd is None:
                status = Status.REACHED
                break
            if cmd.reset_progress:
                best, last = math.inf, it
            if cmd.progress < best - stop.stall_tolerance:
                best, last = cmd.progress, it
            elif it - last >= stop.stall_window:
                status = Status.STALLED
                break
            if it >= stop.max_iterations:
                status = Status.MAX_ITERATIONS
                break
            if stop.max_time_s is not None and t0 - t_start > stop.max_time_s:
                status = Status.TIME_LIMIT
                break
            if stop.should_stop is not None and it % stop.check_every == 0 and stop.should_stop():
                status = Status.TERMINATED
                break
            if cmd.rest is not None:
                dyn.set_rest(cmd.rest)
            if cmd.stiffness is not None:
                dyn.set_stiffness(cmd.stiffness)
            target = cmd.target
            if target is not None and target is not last_target:  # a new target array: check it, once
                target = last_target = _target(target)
            step = assembly._step(state, target, cmd.field_on)
            q1, v1 = dyn._step(q, v, step.tau)
            hit = checker.segment_in_collision(q, q1, self.step_check_rad)
            if hit and not stop.keep_colliding_step:
                status = Status.COLLISION
                break
            it += 1
            fa = step.attraction
            trace.record(q1, clock() - t0, math.sqrt(float(fa @ fa)), step.activity.force, step.activity.min_cx,
                         state.er)
            q, v = q1, v1
            if hit:
                status = Status.COLLISION
                trace.collision_step = base + it
                break
        trace.compute_time_s += clock() - t_start
        return RunOutcome(status=status, q=q, v=v, steps=it), trace
