"""What a run did, step by step, and the one function that makes a :class:`PlanResult` of it.

The engine (:mod:`vfplan_pin.engine.loop`) appends to a :class:`Trace`; the
methods concatenate traces of several runs and of followed joint paths
(:meth:`Trace.follow`).  :func:`result_from_trace` is the only place a
:class:`~vfplan_pin.engine.result.PlanResult` is built: it adds the exact
clearance of every state, computed once over the whole path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from vfplan_pin.engine.result import PlanResult, Status
from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.model.covers import joint_link_name

__all__ = ["Trace", "result_from_trace"]


@dataclass
class Trace:
    """States and per-step records of one or more runs.

    ``path`` has one more row than the per-step lists: step k goes from
    ``path[k]`` to ``path[k + 1]``; ``ee[k]`` is the end-effector at ``path[k]``.

    Attributes:
        n_carriers: Force carriers of the field (columns of the per-carrier records).
        path, ee: States [rad] and end-effector positions [m].
        step_times_s: Wall time of each step [s].
        attraction_n, repulsion_n, er: |F_att|, sum of |F_rep| per carrier [N], Er per step.
        carrier_force_n, carrier_min_cx: Per step, per carrier.
        target_steps: Steps at which a target was reached.
        collision_step: The step whose motion collided, if any.
        compute_time_s: Wall time of the runs [s] (planning, not the clearance pass).
    """

    n_carriers: int
    path: list[np.ndarray] = field(default_factory=list)
    ee: list[np.ndarray] = field(default_factory=list)
    step_times_s: list[float] = field(default_factory=list)
    attraction_n: list[float] = field(default_factory=list)
    repulsion_n: list[float] = field(default_factory=list)
    er: list[float] = field(default_factory=list)
    carrier_force_n: list[np.ndarray] = field(default_factory=list)
    carrier_min_cx: list[np.ndarray] = field(default_factory=list)
    target_steps: list[int] = field(default_factory=list)
    collision_step: int | None = None
    compute_time_s: float = 0.0

    @property
    def steps(self) -> int:
        """Steps recorded (one fewer than states)."""
        return len(self.step_times_s)

    def start(self, q: np.ndarray) -> None:
        """Begin at ``q`` (only if the trace is empty: a continued trace already ends there)."""
        if not self.path:
            self.path.append(np.array(q, dtype=float))

    def record(self, q_next: np.ndarray, dt_s: float, f_att_norm: float, force: np.ndarray, min_cx: np.ndarray,
               er: float) -> None:
        """One step to ``q_next`` with its forces (its start's end-effector is already in :attr:`ee`)."""
        self.path.append(q_next)
        self.step_times_s.append(dt_s)
        self.attraction_n.append(f_att_norm)
        self.repulsion_n.append(float(force.sum()))
        self.er.append(er)
        self.carrier_force_n.append(force)
        self.carrier_min_cx.append(min_cx)

    def follow(self, states: np.ndarray, ee: np.ndarray) -> None:
        """Append a joint path followed as it is (no forces): ``states[0]`` must be the trace's last state."""
        n = len(states) - 1
        if not self.path:
            self.path.append(np.array(states[0], dtype=float))
        if len(self.ee) < len(self.path):
            self.ee.append(np.array(ee[0], dtype=float))
        for k in range(1, n + 1):
            self.path.append(np.array(states[k], dtype=float))
            self.ee.append(np.array(ee[k], dtype=float))
        self.step_times_s.extend([0.0] * n)
        self.attraction_n.extend([0.0] * n)
        self.repulsion_n.extend([0.0] * n)
        self.er.extend([0.0] * n)
        self.carrier_force_n.extend([np.zeros(self.n_carriers)] * n)
        self.carrier_min_cx.extend([np.full(self.n_carriers, np.inf)] * n)

    def truncate(self, steps: int) -> None:
        """Keep the first ``steps`` steps (states 0..steps)."""
        n = max(0, min(int(steps), self.steps))
        del self.path[n + 1:]
        del self.ee[n + 1:]
        for name in ("step_times_s", "attraction_n", "repulsion_n", "er", "carrier_force_n", "carrier_min_cx"):
            del getattr(self, name)[n:]
        self.target_steps = [s for s in self.target_steps if s <= n]
        if self.collision_step is not None and self.collision_step > n:
            self.collision_step = None


def result_from_trace(trace: Trace, checker: CollisionChecker, *, status: Status, method: str, n_targets: int,
                      targets_reached: int, final_error_m: float, message: str,
                      carrier_joints: tuple[int, ...] = (), carrier_names: tuple[str, ...] = (),
                      compute_time_s: float | None = None, info=None,
                      clearance_m: np.ndarray | None = None) -> PlanResult:
    """The :class:`PlanResult` of a trace, with the exact Coal clearance of every state (one pass).

    The one place a :class:`PlanResult` is made (offline plans and online runs alike).

    Args:
        trace: The run(s).
        checker: The exact checker (robot against the scene) for the clearance pass.
        status, method, n_targets, targets_reached, final_error_m, message: The outcome.
        carrier_joints, carrier_names: The field's carriers (columns of the per-carrier records).
        compute_time_s: Planning wall time [s] (default: the trace's).
        info: What the method measured about its run (:class:`~vfplan_pin.engine.result.MethodInfo`).
        clearance_m: The exact clearance of every state, when the caller has it already (an online
            run's space-time check, against the obstacles where they were then) [m]; ``None``: the
            clearance pass against ``checker``'s scene.
    """
    import time

    robot = checker.robot
    path = np.array(trace.path, dtype=float).reshape(-1, robot.nq)
    ee = np.array(trace.ee, dtype=float).reshape(-1, 3)
    if len(ee) < len(path):  # the last state's end-effector (a run that stopped on a collision)
        data = robot.model.createData()
        ee = np.vstack([ee, [robot.ee_position(q, data) for q in path[len(ee):]]])
    t0 = time.perf_counter()
    if clearance_m is None:
        dist = checker.path_distances(path)
        overall, self_d, per_body = dist.overall, dist.self_distance, dist.per_body
    else:
        overall, self_d, per_body = clearance_m, np.zeros(0), np.zeros((0, 0))
    check_time = time.perf_counter() - t0
    n = trace.steps
    nc = trace.n_carriers
    return PlanResult(
        status=status,
        path=path,
        ee_path=ee,
        iterations=n,
        targets_reached=targets_reached,
        n_targets=n_targets,
        compute_time_s=trace.compute_time_s if compute_time_s is None else compute_time_s,
        step_times_s=np.array(trace.step_times_s, dtype=float),
        final_error_m=float(final_error_m) if math.isfinite(final_error_m) else math.inf,
        clearance_m=np.asarray(overall, dtype=float),
        self_clearance_m=np.asarray(self_d, dtype=float),
        self_pairs=tuple(checker.self_pair_names),
        collision_step=trace.collision_step,
        attraction_n=np.array(trace.attraction_n, dtype=float),
        repulsion_n=np.array(trace.repulsion_n, dtype=float),
        er=np.array(trace.er, dtype=float),
        ellipsoid_force_n=np.array(trace.carrier_force_n, dtype=float).reshape(n, nc),
        ellipsoid_min_cx=np.array(trace.carrier_min_cx, dtype=float).reshape(n, nc),
        target_steps=list(trace.target_steps),
        method=method,
        message=message,
        check_time_s=check_time,
        body_clearance_m=per_body,
        body_joints=checker.body_joints,
        body_names=tuple(joint_link_name(robot, j) for j in checker.body_joints),
        carrier_joints=tuple(carrier_joints),
        carrier_names=tuple(carrier_names),
        info=info,
    )
