"""The virtual-force method as an ``ompl.base.Planner``."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence

import numpy as np
from ompl import base as ob

from vfplan_pin.adapters.ompl.space import array_to_path, array_to_state, state_to_array
from vfplan_pin.config import DynamicsParams, PlannerConfig
from vfplan_pin.engine.eq15_dynamics import SpringDamperDynamics
from vfplan_pin.methods.vf import VirtualForcePlanner as _VFCore
from vfplan_pin.model.obstacles import Obstacle
from vfplan_pin.model.paths import CHECK_RESOLUTION
from vfplan_pin.model.robot import Robot

# ----------------------------------------------------------------------
# the VF dynamics, stepped from outside planner.py (so that OMPL's termination
# condition can be checked between steps, and the spring rest can move)
class _VFStepper:
    """One VF integration step = :meth:`VirtualForcePlanner.step_forces` + one implicit step of eq (15)."""

    def __init__(self, robot: Robot, obstacles: Sequence[Obstacle], config: PlannerConfig | None,
                 allowed_contacts, resolution: float):
        self.robot = robot
        self.core = _VFCore(robot, obstacles, config, allowed_contacts)
        self.config = self.core.config
        self.checker = self.core.checker
        self.resolution = resolution
        self.data = robot.model.createData()

    def dynamics(self, q_rest, stiffness=None) -> SpringDamperDynamics:
        dp = self.config.dynamics
        if stiffness is not None:
            dp = DynamicsParams(mode=dp.mode, dt=dp.dt, inertia=dp.inertia, stiffness=tuple(stiffness),
                                damping=dp.damping)
        r = self.robot
        return SpringDamperDynamics(r.model, dp, q_rest, r.lower, r.upper)

    def forces(self, q, v, target):
        """Every force at (q, v) and their torque (a :class:`~vfplan_pin.planner.StepForces`)."""
        return self.core.step_forces(q, v, target)

    def step(self, q, v, target, dyn) -> tuple[np.ndarray, np.ndarray]:
        """One VF iteration: ``(q+, v+)``."""
        return dyn.step(q, v, self.core.step_forces(q, v, target).tau)

    def ee(self, q) -> np.ndarray:
        return np.array(self.robot.ee_position(q, self.data), dtype=float)

    def motion_free(self, qa, qb) -> bool:
        """Exact collision test of the straight joint segment, every ``resolution`` rad or less."""
        d = float(np.linalg.norm(qb - qa))
        n = max(1, math.ceil(d / self.resolution - 1e-9))
        for k in range(1, n + 1):
            if self.checker.in_collision(qa + (k / n) * (qb - qa)):
                return False
        return True


def _tracking_stiffness(config: PlannerConfig, nq: int, time_s: float) -> tuple[float, ...]:
    """Spring constants that make each joint critically damped: k = beta^2 / (4 I) [N m/rad]."""
    dp = config.dynamics
    inertia = np.array(dp.inertia_vector(nq), float)
    beta = np.array(dp.damping_vector(nq), float)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(inertia > 0, beta * beta / (4.0 * np.where(inertia > 0, inertia, 1.0)), 0.0)
    # never softer than the inertia over time_s^2 / 4 (rigid_body mode, zero damping)
    return tuple(float(x) for x in np.maximum(k, inertia / (4.0 * time_s * time_s)))


def _converge(stepper: _VFStepper, q, v, q_goal, *, stiffness, tol: float, max_iterations: int,
              stall_window: int, should_stop: Callable[[], bool] | None = None, check_every: int = 10
              ) -> tuple[list[np.ndarray], np.ndarray, str]:
    """VF dynamics with the springs resting at ``q_goal`` and the end-effector pulled to its FK.

    Returns ``(states, v, reason)``: the new states (not including ``q``) and
    why it stopped: ``converged`` (within ``tol`` rad), ``stalled``,
    ``collision`` (the colliding step is dropped), ``max_iterations``, ``terminated``.
    """
    target = stepper.ee(q_goal)
    dyn = stepper.dynamics(q_goal, stiffness)
    out: list[np.ndarray] = []
    best, last = math.inf, 0
    for it in range(max_iterations):
        err = float(np.linalg.norm(q - q_goal))
        if err <= tol:
            return out, v, "converged"
        if err < best - 1e-3:
            best, last = err, it
        elif it - last >= stall_window:
            return out, v, "stalled"
        if should_stop is not None and it % check_every == 0 and should_stop():
            return out, v, "terminated"
        q1, v1 = stepper.step(q, v, target, dyn)
        if not stepper.motion_free(q, q1):
            return out, v, "collision"
        q, v = q1, v1
        out.append(q.copy())
    return out, v, "max_iterations"


# ----------------------------------------------------------------------
# the VF method as an OMPL planner
class VirtualForcePlanner(ob.Planner):
    """The virtual-force planner as an ``ompl.base.Planner``.

    Usable wherever an OMPL planner is (``og.SimpleSetup.setPlanner``,
    ``ompl.tools.Benchmark.addPlanner``).  ``solve(ptc)``:

    1. reads the start (``getPlannerInputStates().nextStart()``) and a goal
       state (``nextGoal``: the state of a ``GoalState``, a sample otherwise);
    2. **VF phase** -- the paper's method: the end-effector is pulled to the
       goal's forward kinematics, the 3D-F2 field pushes the links, the springs
       rest at the start (as in :class:`vfplan_pin.planner.VirtualForcePlanner`);
       it stops when the end-effector is within ``ee_tolerance`` [m], stalls,
       collides, or hits the iteration cap;
    3. **goal phase** -- if the arm is not yet at the goal configuration, the
       springs are moved to the goal configuration (critically damped
       stiffness), the end-effector still pulled to the goal's position and the
       field still on, until the joints are within ``joint_tolerance`` [rad];
    4. if the last configuration is within ``connect_distance`` [rad] of the
       goal and the straight joint segment is valid (``si.checkMotion``), the
       goal is appended: an **exact** solution.  Otherwise the path found so far
       is an **approximate** solution (difference = joint distance to the goal).

    Every VF step is a straight joint segment checked with Coal every
    ``si``'s resolution, so the returned ``og.PathGeometric`` is valid segment
    by segment.  The termination condition is polled every ``check_every``
    steps; when it fires the path so far is reported (approximate), or
    ``TIMEOUT`` if the arm has not moved.

    Args:
        si: The space information (from :func:`space_information`).
        robot, obstacles, allowed_contacts: The problem (the same as ``si``'s checker).
        config: VF parameters (``None``: the paper preset).
        ee_tolerance: End-effector tolerance of the VF phase [m].
        joint_tolerance: Goal-phase convergence [rad].
        connect_distance: Largest joint distance [rad] bridged by a straight segment to the goal.
        check_every: Steps between polls of the termination condition.
        name: The planner's name (in benchmarks).
    """

    def __init__(self, si: ob.SpaceInformation, robot: Robot, obstacles: Sequence[Obstacle],
                 config: PlannerConfig | None = None, allowed_contacts=(), *, ee_tolerance: float = 0.005,
                 joint_tolerance: float = 0.01, connect_distance: float = 0.5, check_every: int = 10,
                 name: str = "VirtualForce"):
        super().__init__(si, name)
        self._si = si
        self.robot = robot
        self.nq = robot.nq
        self.resolution = si.getStateSpace().getLongestValidSegmentLength() if si.isSetup() else CHECK_RESOLUTION
        self.resolution = min(self.resolution, CHECK_RESOLUTION)
        self.stepper = _VFStepper(robot, obstacles, config, allowed_contacts, self.resolution)
        self.config = self.stepper.config
        self.ee_tolerance = float(ee_tolerance)
        self.joint_tolerance = float(joint_tolerance)
        self.connect_distance = float(connect_distance)
        self.check_every = max(1, int(check_every))
        self.last_run: dict = {}

    # -- ompl.base.Planner interface -----------------------------------
    def setup(self) -> None:
        super().setup()

    def clear(self) -> None:
        super().clear()
        self.last_run = {}

    def solve(self, ptc) -> ob.PlannerStatus:
        t0 = time.perf_counter()
        si = self.getSpaceInformation()
        pdef = self.getProblemDefinition()
        pis = self.getPlannerInputStates()
        st = pis.nextStart()
        if st is None:
            return ob.PlannerStatus(ob.PlannerStatus.INVALID_START)
        q0 = state_to_array(st, self.nq)
        gst = pis.nextGoal(ptc)
        if gst is None:
            return ob.PlannerStatus(ob.PlannerStatus.INVALID_GOAL)
        qg = state_to_array(gst, self.nq)
        goal = pdef.getGoal()

        states, info = self._plan(q0, qg, ptc)
        exact = False
        last = states[-1]
        gap = float(np.linalg.norm(last - qg))
        if gap <= 1e-12:
            exact = True
        elif gap <= self.connect_distance:
            a, b = array_to_state(si, last), array_to_state(si, qg)
            if si.checkMotion(a, b):
                states.append(qg.copy())
                exact = True
        if not exact:
            exact = bool(goal.isSatisfied(array_to_state(si, last)))
        info.update(exact=exact, n_states=len(states), solve_time_s=time.perf_counter() - t0,
                    goal_gap_rad=0.0 if exact else gap)
        self.last_run = info
        if len(states) < 2 and not exact:
            return ob.PlannerStatus(ob.PlannerStatus.TIMEOUT)
        path = array_to_path(si, states)
        if exact:
            pdef.addSolutionPath(path, False, 0.0, self.getName())
            return ob.PlannerStatus(ob.PlannerStatus.EXACT_SOLUTION)
        diff = float(goal.distanceGoal(array_to_state(si, states[-1]))) if hasattr(goal, "distanceGoal") else gap
        pdef.addSolutionPath(path, True, diff, self.getName())
        return ob.PlannerStatus(ob.PlannerStatus.APPROXIMATE_SOLUTION)

    # -- the VF run ------------------------------------------------------
    def _plan(self, q0: np.ndarray, qg: np.ndarray, ptc) -> tuple[list[np.ndarray], dict]:
        cfg = self.config
        term = cfg.termination
        sp = self.stepper
        target = sp.ee(qg)
        dyn = sp.dynamics(q0)
        q, v = q0.copy(), np.zeros(self.nq)
        states = [q.copy()]
        best, last_improve = math.inf, 0
        reason = "max_iterations"
        it = 0
        err = math.inf
        while True:
            sf = sp.forces(q, v, target)
            d = target - sf.ee
            err = math.sqrt(float(d @ d))
            if err <= self.ee_tolerance:
                reason = "reached"
                break
            if err < best - term.stall_tolerance:
                best, last_improve = err, it
            elif it - last_improve >= term.stall_window:
                reason = "stalled"
                break
            if it >= term.max_iterations:
                break
            if it % self.check_every == 0 and ptc():
                reason = "terminated"
                break
            q1, v1 = dyn.step(q, v, sf.tau)
            it += 1
            if not sp.motion_free(q, q1):
                reason = "collision"
                break
            q, v = q1, v1
            states.append(q.copy())
        info = {"vf_status": reason, "vf_iterations": it, "vf_error_m": err}
        goal_reason = "skipped"
        if reason != "terminated" and float(np.linalg.norm(q - qg)) > self.joint_tolerance:
            k = _tracking_stiffness(cfg, self.nq, 1.0)
            more, v, goal_reason = _converge(sp, q, v, qg, stiffness=k, tol=self.joint_tolerance,
                                             max_iterations=term.max_iterations, stall_window=term.stall_window,
                                             should_stop=ptc, check_every=self.check_every)
            states.extend(more)
        info["goal_phase"] = goal_reason
        info["iterations"] = len(states) - 1
        return states, info


#: Alias (the class lives in ``vfplan_pin.ompl``; ``vfplan_pin.VirtualForcePlanner`` is the plain planner).
VirtualForceOMPLPlanner = VirtualForcePlanner


