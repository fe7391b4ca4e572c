"""The virtual-force planner loop (paper Fig. 4): it only assembles the pieces.

Per iteration:

1. kinematics and Jacobians at q (:func:`~vfplan_pin.forces.robot_state`);
2. F_att on the end-effector, eqs (1)-(4);
3. the 3D-F2 repulsion on every covered link, eqs (10)-(14), (24);
4. tau = sum J^T F, eqs (17)-(21) (:mod:`vfplan_pin.torque`);
5. one implicit step of eq (15) (:mod:`vfplan_pin.dynamics`);
6. an exact Coal collision test of the new configuration (stops the run);
7. termination: target reached (next target), stalled, max iterations.

After the loop, the exact Coal clearance of every step is computed for the
metrics (:meth:`CollisionChecker.path_clearance`); its cost is reported apart
(``check_time_s``), not in the time per iteration.

Use :meth:`VirtualForcePlanner.step_forces` to inspect the forces of one state
without running a plan.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.model.covers import joint_link_name
from vfplan_pin.config import PlannerConfig
from vfplan_pin.engine.eq15_dynamics import SpringDamperDynamics
from vfplan_pin.errors import InputError
from vfplan_pin.forces.base import AttractiveForce, EllipsoidActivity, EllipsoidFieldForce, robot_state
from vfplan_pin.model.obstacles import Obstacle
from vfplan_pin.engine.result import PlanResult, Status, Target
from vfplan_pin.model.robot import Robot
from vfplan_pin.forces.eq17_21_torques import PointForce, joint_torques

__all__ = ["StepForces", "VirtualForcePlanner", "CAPTURE_RADIUS_M"]

#: For a joint-space goal: within this end-effector distance [m] the springs take the arm to the goal posture.
CAPTURE_RADIUS_M = 0.05
#: The in-loop collision test checks every step at this joint spacing [rad] (max over joints).
STEP_CHECK_RAD = 0.01


@dataclass
class StepForces:
    """All forces of one state, and the torque they make.

    Attributes:
        attraction: F_att [N] on the end-effector.
        forces: Every point force (attraction, repulsions, eq (24) cancellations).
        tau: Joint torques [N m], eq (21).
        er: Speed ratio Er.
        ee: End-effector position [m].
        activity: Field activity per ellipsoid.
    """

    attraction: np.ndarray
    forces: list[PointForce]
    tau: np.ndarray
    er: float
    ee: np.ndarray
    activity: list[EllipsoidActivity]

    @property
    def repulsion(self) -> np.ndarray:
        """Sum of the repulsive forces (without eq (24) cancellations) [N]."""
        fs = [f.force for f in self.forces if f.source.startswith("field:")]
        return np.sum(fs, axis=0) if fs else np.zeros(3)


class VirtualForcePlanner:
    """The paper's planner for one robot in one static scene.

    Args:
        robot: The manipulator.
        obstacles: The scene.
        config: Planner parameters (``None``: the paper preset).
        allowed_contacts: (link, obstacle) pairs allowed to touch, beyond the robot's own.
    """

    def __init__(self, robot: Robot, obstacles: Sequence[Obstacle], config: PlannerConfig | None = None,
                 allowed_contacts: Sequence[tuple[str, str]] = ()):
        self.robot = robot
        self.obstacles = list(obstacles)
        self.config = config or PlannerConfig()
        self.data = robot.model.createData()
        self.attraction = AttractiveForce(robot, self.config.attraction)
        if self.config.method == "vf-exact":
            from vfplan_pin.forces.exact_field import ExactDistanceForce

            self.field = ExactDistanceForce(robot, self.obstacles, self.config.field, allowed_contacts)
        else:
            self.field = EllipsoidFieldForce(robot, self.obstacles, self.config.field)
        self.checker = CollisionChecker(robot, self.obstacles, allowed_contacts)

    # ------------------------------------------------------------------
    def step_forces(self, q: np.ndarray, v: np.ndarray, target: np.ndarray) -> StepForces:
        """Build step: every force and the joint torque at state (q, v)."""
        state = robot_state(self.robot, self.data, np.asarray(q, float), np.asarray(v, float))
        return self._forces(state, np.asarray(target, float))

    def _forces(self, state, target: np.ndarray) -> StepForces:
        """Eqs (1)-(14), (21), (24) at one state: the one place the forces are assembled."""
        f_att = self.attraction.force(state, target)
        activity: list[EllipsoidActivity] = []
        forces = [PointForce(self.robot.ee_joint, state.ee, f_att, "attraction")]
        forces += self.field.compute(state, f_att, activity)
        tau = joint_torques(self.robot.model, state.data, forces)
        return StepForces(attraction=f_att, forces=forces, tau=tau, er=state.er, ee=state.ee, activity=activity)

    def _segment_hits(self, qa: np.ndarray, qb: np.ndarray) -> bool:
        """Does the step qa -> qb touch anything?  (Coal, the whole motion: see
        :meth:`CollisionChecker.segment_in_collision`.)  Checking the new
        configuration alone let a fast Panda link tunnel through a thin box
        between two steps in the soak."""
        return self.checker.segment_in_collision(qa, qb, STEP_CHECK_RAD)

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
            raise InputError(source, key_path, "a start configuration free of collision",
                             f"{c.link} penetrates {c.obstacle} by {-c.distance * 1000:.1f} mm")

    # ------------------------------------------------------------------
    def plan(self, start: np.ndarray, targets: Sequence[Target],
             rests: Sequence[np.ndarray] | None = None) -> PlanResult:
        """Solve step: integrate from ``start`` through ``targets`` in order.

        Args:
            start: Start configuration [rad] (also the springs' rest position).
            targets: End-effector targets, visited in order.
            rests: Optional spring rest configuration per target [rad]: when
                the run turns to target ``i`` the rest moves to ``rests[i]``
                (the hybrid method puts it at each waypoint's configuration).

        **Joint-space goals** (``Target.configuration``).  The end-effector is
        pulled to the goal's forward-kinematics position as usual.  Once it is
        within :data:`CAPTURE_RADIUS_M` of it, the springs' rest moves to the
        goal configuration and their stiffness rises to ``I / (1 s)^2`` per
        joint (critically damped with beta = I / 1 s), which brings the arm
        into the goal posture; the field keeps acting.  The target is reached
        when the end-effector is within its tolerance and every joint within
        ``joint_tolerance``.  Progress (for the stall test) is the end-effector
        error plus 0.1 m per radian of joint error.
        """
        cfg = self.config
        term = cfg.termination
        robot = self.robot
        q = np.array(start, dtype=float)
        self.check_start(q)
        if not targets:
            raise InputError("<api>", "targets", "at least one target")
        v = np.zeros(robot.nq)
        dyn = SpringDamperDynamics(robot.model, cfg.dynamics, q, robot.lower, robot.upper)
        if rests is not None:
            if len(rests) != len(targets):
                raise InputError("<api>", "rests", f"one rest configuration per target ({len(targets)})",
                                 f"{len(rests)}")
            dyn.set_rest(rests[0])
        goals = [np.asarray(t.position, float) for t in targets]
        tols = [float(t.tolerance) for t in targets]
        qgoals = [None if t.configuration is None else np.asarray(t.configuration, float) for t in targets]
        for i, qg in enumerate(qgoals):
            if qg is not None and qg.shape != (robot.nq,):
                raise InputError("<api>", f"targets[{i}].configuration", f"{robot.nq} joint values", f"{qg.size}")
        base_stiffness = dyn.stiffness.copy()
        capture_stiffness = dyn.inertia.copy()  # I / (1 s)^2
        captured = False
        n_ell = len(self.field.carrier_joints)

        path = [q.copy()]
        ee_path = []
        step_times: list[float] = []
        att_n: list[float] = []
        rep_n: list[float] = []
        ers: list[float] = []
        ell_f: list[list[float]] = []
        ell_cx: list[list[float]] = []
        target_steps: list[int] = []
        ti = 0
        best = math.inf
        last_improve = 0
        status = Status.MAX_ITERATIONS
        collision_step = None
        it = 0
        t_start = time.perf_counter()
        while True:
            t0 = time.perf_counter()
            state = robot_state(robot, self.data, q, v)
            ee_path.append(state.ee.copy())
            d = goals[ti] - state.ee
            err = math.sqrt(float(d @ d))
            jerr = 0.0 if qgoals[ti] is None else float(np.max(np.abs(q - qgoals[ti])))
            while err <= tols[ti] and (qgoals[ti] is None or jerr <= targets[ti].joint_tolerance):
                target_steps.append(it)
                ti += 1
                best, last_improve = math.inf, it
                if captured:
                    dyn.set_stiffness(base_stiffness)
                    captured = False
                if ti == len(goals):
                    break
                if rests is not None:
                    dyn.set_rest(rests[ti])
                d = goals[ti] - state.ee
                err = math.sqrt(float(d @ d))
                jerr = 0.0 if qgoals[ti] is None else float(np.max(np.abs(q - qgoals[ti])))
            if ti == len(goals):
                ti -= 1
                status = Status.REACHED
                break
            if qgoals[ti] is not None and not captured and err <= CAPTURE_RADIUS_M:
                dyn.set_rest(qgoals[ti])
                dyn.set_stiffness(capture_stiffness)
                captured = True
            progress = err + 0.1 * jerr
            if progress < best - term.stall_tolerance:
                best, last_improve = progress, it
            elif it - last_improve >= term.stall_window:
                status = Status.STALLED
                break
            if it >= term.max_iterations:
                status = Status.MAX_ITERATIONS
                break
            if term.max_time_s is not None and t0 - t_start > term.max_time_s:
                status = Status.TIME_LIMIT
                break
            step = self._forces(state, goals[ti])
            f_att, activity = step.attraction, step.activity
            q_prev = q
            q, v = dyn.step(q, v, step.tau)
            it += 1
            hit = self._segment_hits(q_prev, q)  # exact Coal test of the step, <= 0.01 rad apart
            step_times.append(time.perf_counter() - t0)
            path.append(q.copy())
            att_n.append(math.sqrt(float(f_att @ f_att)))
            rep_n.append(sum(a.force for a in activity))
            ers.append(state.er)
            ell_f.append([a.force for a in activity])
            ell_cx.append([a.min_cx for a in activity])
            if hit:
                status = Status.COLLISION
                collision_step = it
                ee_path.append(robot.ee_position(q, self.data).copy())
                break
        compute_time = time.perf_counter() - t_start
        t_check = time.perf_counter()
        clearances, body_clr = self.checker.path_distances(np.array(path))
        check_time = time.perf_counter() - t_check
        ee = np.array(ee_path)
        final_err = float(np.linalg.norm(goals[ti] - ee[-1]))
        msg = {
            Status.REACHED: f"reached {len(goals)} target(s) in {it} iterations",
            Status.STALLED: f"stalled {final_err * 1000:.1f} mm from target {ti + 1} (local minimum)",
            Status.COLLISION: f"collision at iteration {collision_step}",
            Status.MAX_ITERATIONS: f"stopped at the iteration cap, {final_err * 1000:.1f} mm from target {ti + 1}",
            Status.TIME_LIMIT: f"stopped at the time limit, {final_err * 1000:.1f} mm from target {ti + 1}",
        }[status]
        return PlanResult(
            status=status,
            path=np.array(path),
            ee_path=ee,
            iterations=it,
            targets_reached=len(target_steps),
            n_targets=len(goals),
            compute_time_s=compute_time,
            step_times_s=np.array(step_times),
            final_error_m=final_err,
            clearance_m=np.array(clearances),
            collision_step=collision_step,
            attraction_n=np.array(att_n),
            repulsion_n=np.array(rep_n),
            er=np.array(ers),
            ellipsoid_force_n=np.array(ell_f).reshape(-1, n_ell),
            ellipsoid_min_cx=np.array(ell_cx).reshape(-1, n_ell),
            target_steps=target_steps,
            method=cfg.method,
            message=msg,
            check_time_s=check_time,
            body_clearance_m=body_clr,
            body_joints=self.checker.body_joints,
            body_names=tuple(joint_link_name(robot, j) for j in self.checker.body_joints),
            carrier_joints=tuple(self.field.carrier_joints),
            carrier_names=tuple(self.field.carrier_names),
        )
