"""The virtual-force method as an ``ompl.base.Planner``.

Its runs go through the one engine (:class:`~vfplan_pin.engine.loop.Engine`):
a VF phase towards the goal's end-effector position, then a goal phase with
the springs at the goal configuration; OMPL's termination condition is polled
between steps.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
from ompl import base as ob

from vfplan_pin.adapters.ompl.space import array_to_path, array_to_state, state_to_array
from vfplan_pin.config import PlannerConfig
from vfplan_pin.engine.build import build_engine
from vfplan_pin.engine.eq15_dynamics import critical_stiffness
from vfplan_pin.engine.loop import StopRule
from vfplan_pin.engine.references import GoalConfiguration, TargetSequence
from vfplan_pin.engine.result import Status, Target
from vfplan_pin.model.obstacles import Obstacle
from vfplan_pin.model.paths import CHECK_RESOLUTION
from vfplan_pin.model.robot import Robot
from vfplan_pin.registry import METHODS

__all__ = ["VirtualForceOMPLPlanner"]


# ----------------------------------------------------------------------
# the VF method as an OMPL planner
class VirtualForceOMPLPlanner(ob.Planner):
    """The virtual-force planner as an ``ompl.base.Planner``.

    Usable wherever an OMPL planner is (``og.SimpleSetup.setPlanner``,
    ``ompl.tools.Benchmark.addPlanner``).  ``solve(ptc)``:

    1. reads the start (``getPlannerInputStates().nextStart()``) and a goal
       state (``nextGoal``: the state of a ``GoalState``, a sample otherwise);
    2. **VF phase** -- the paper's method: the end-effector is pulled to the
       goal's forward kinematics, the 3D-F2 field pushes the links, the springs
       rest at the start (as in :class:`vfplan_pin.methods.vf.VirtualForcePlanner`);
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
        config: VF parameters (``None``: the paper preset); ``config.method`` picks the field
            (:data:`vfplan_pin.registry.METHODS`).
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
        self.config = config or PlannerConfig()
        self.engine = build_engine(robot, obstacles, self.config, allowed_contacts, step_check_rad=self.resolution,
                                   field=METHODS[self.config.method].field_class())
        self._data = robot.model.createData()
        self.ee_tolerance = float(ee_tolerance)
        self.joint_tolerance = float(joint_tolerance)
        self.connect_distance = float(connect_distance)
        self.check_every = max(1, int(check_every))
        self.last_run: dict = {}

    # -- ompl.base.Planner interface -----------------------------------
    def setup(self) -> None:
        """OMPL's planner set-up (``ompl::base::Planner::setup``), nothing of ours."""
        super().setup()

    def clear(self) -> None:
        """Forget the last run: OMPL's planner data and ``last_run``."""
        super().clear()
        self.last_run = {}

    def solve(self, ptc) -> ob.PlannerStatus:
        """One OMPL solve within the termination condition ``ptc``: the global plan, then the VF refinement."""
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
        term = self.config.termination
        eng = self.engine
        target = np.asarray(self.robot.ee_position(qg, self._data), float)
        # VF phase: the paper's method, pulled to the goal's end-effector position, springs at the start
        ref = TargetSequence([Target(position=tuple(target), tolerance=self.ee_tolerance)], None,
                             eng.dynamics(q0).stiffness, eng.dynamics(q0).inertia)
        stop = StopRule(max_iterations=term.max_iterations, stall_window=term.stall_window,
                        stall_tolerance=term.stall_tolerance, should_stop=ptc, check_every=self.check_every,
                        keep_colliding_step=False)
        out, trace = eng.run(q0, ref, stop)
        info = {"vf_status": str(out.status), "vf_iterations": out.steps, "vf_error_m": ref.error_m}
        goal_reason = "skipped"
        if out.status is not Status.TERMINATED and float(np.linalg.norm(out.q - qg)) > self.joint_tolerance:
            # goal phase: springs at the goal configuration (critically damped), the field still on
            goal_stop = StopRule(max_iterations=term.max_iterations, stall_window=term.stall_window,
                                 stall_tolerance=1e-3, should_stop=ptc, check_every=self.check_every,
                                 keep_colliding_step=False)
            out2, trace = eng.run(out.q, GoalConfiguration(qg, target, self.joint_tolerance), goal_stop, rest=qg,
                                  stiffness=critical_stiffness(self.config.dynamics, self.nq), v0=out.v, trace=trace)
            goal_reason = "converged" if out2.status is Status.REACHED else str(out2.status)
        info["goal_phase"] = goal_reason
        info["iterations"] = len(trace.path) - 1
        return [np.array(x) for x in trace.path], info
