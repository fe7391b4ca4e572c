"""Inverse kinematics: an end-effector position target -> joint configurations.

Damped least squares (Levenberg-Marquardt) on the end-effector **position**
only (3 equations, ``robot.nq`` unknowns), with Pinocchio's exact frame
Jacobian::

    e   = p_target - p_ee(q)                           [m]
    J   = translational part (3 x nv) of the frame Jacobian of
          ``robot.ee_frame_id`` in LOCAL_WORLD_ALIGNED  [m/rad]
    dq  = J^T (J J^T + lambda^2 I3)^-1 e               [rad]
    q  <- clamp(q + dq, robot.lower, robot.upper)

Orientation is free, so a 6-DOF arm has a 3-dimensional family of answers; the
random restarts pick several of them.  Restarts draw uniform configurations
inside the joint limits from a :class:`numpy.random.Generator` owned by the
call (``seed``), so the same seed gives the same solutions.

A converged configuration is returned only if it is within ``tol`` [m] of the
target, inside the joint limits, and -- when a
:class:`~vfplan_pin.model.collision.CollisionChecker` is given -- its exact Coal
clearance is larger than ``margin`` [m].  Where the checker has the robot's
fitted spheres (:func:`~vfplan_pin.model.fast_validity.existing_fast_validity`),
they answer its boolean collision test first (the same answer; Coal decides
what they leave open).  An unreachable target is a status, not an exception.
"""

from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from vfplan_pin.errors import ConfigError
from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.model.fast_validity import existing_fast_validity
from vfplan_pin.model.robot import Robot, reach_bound

__all__ = ["IKResult", "IKStatus", "solve_ik", "IK_STATUSES"]


class IKStatus(str, enum.Enum):
    """How :func:`solve_ik` ended (a ``str``: ``IKStatus.OK == "ok"``).

    IK has its own status, not the planner's :class:`~vfplan_pin.engine.result.Status`: its
    outcomes are not a plan's (an IK "ok" is no "reached"; "no collision-free" is no "collision"),
    and ``model`` (layer 1) may not import ``engine`` (layer 3, docs/architecture.md).  Both are
    ``str`` enums printed as their value, so they read alike in results and messages.
    """

    OK = "ok"  #: at least one solution
    UNREACHABLE = "unreachable"  #: no restart came within ``tol`` (out of reach, or only outside the joint limits)
    NO_COLLISION_FREE = "no_collision_free"  #: configurations reach the target but all collide (or are within margin)

    def __str__(self) -> str:
        return self.value


#: The values of :class:`IKStatus`, in order.
IK_STATUSES: tuple[str, ...] = tuple(s.value for s in IKStatus)

_LAMBDA = 1e-2  # damping [m]: keeps steps bounded near singularities
_MAX_STEP = 0.5  # largest joint step per iteration [rad] (Euclidean norm)
_DISTINCT = 1e-2  # two solutions closer than this (max joint difference) [rad] are one


@dataclass
class IKResult:
    """The outcome of :func:`solve_ik`.

    Attributes:
        status: How it ended.
        solutions: Joint configurations [rad], each within ``tol`` of the target,
            within the limits and collision-free; sorted by joint distance to
            ``q_init`` when it was given, else in the order found.
        message: One human line on the outcome.
        errors_m: Position error [m] of each solution.
        clearances_m: Exact Coal clearance [m] of each solution (``inf`` without a checker).
        best_error_m: Smallest position error any restart reached [m].
        restarts_used: How many restarts ran.
        n_converged: Restarts that came within ``tol`` (before the collision test).
        n_in_collision: Of those, how many were rejected by the collision test.
        time_s: Wall time [s].
    """

    status: IKStatus
    solutions: list[np.ndarray] = field(default_factory=list)
    message: str = ""
    errors_m: list[float] = field(default_factory=list)
    clearances_m: list[float] = field(default_factory=list)
    best_error_m: float = math.inf
    restarts_used: int = 0
    n_converged: int = 0
    n_in_collision: int = 0
    time_s: float = 0.0

    @property
    def ok(self) -> bool:
        """At least one solution."""
        return self.status is IKStatus.OK

    @property
    def q(self) -> np.ndarray | None:
        """The first (best) solution, or ``None``."""
        return self.solutions[0] if self.solutions else None


def _ik_arguments(robot: Robot, target, tol, margin, n_solutions, restarts, max_iter,
                  q_init) -> tuple[np.ndarray, np.ndarray | None]:
    """:func:`solve_ik`'s arguments checked: the target [m] and the seed configuration [rad] (or ``None``).

    Raises:
        ConfigError: naming the argument and what was expected.
    """
    model = robot.model
    if model.nq != model.nv:
        raise ConfigError("solve_ik.robot", "an arm with nq == nv", f"{robot.name}: nq={model.nq}, nv={model.nv}")
    p_t = _reals(target, "solve_ik.target", 3, "3 finite numbers [m]")
    if isinstance(tol, bool) or not isinstance(tol, (int, float, np.number)) or not (tol > 0 and math.isfinite(tol)):
        raise ConfigError("solve_ik.tol", "a finite number > 0 [m]", tol)
    if not (isinstance(margin, (int, float, np.number)) and math.isfinite(margin)):
        raise ConfigError("solve_ik.margin", "a finite clearance [m]", margin)
    for name, v in (("n_solutions", n_solutions), ("restarts", restarts), ("max_iter", max_iter)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ConfigError(f"solve_ik.{name}", "an integer >= 1", v)
    q_ref = None
    if q_init is not None:
        q_ref = _reals(q_init, "solve_ik.q_init", model.nq, f"{model.nq} finite joint values [rad]")
    return p_t, q_ref


def solve_ik(robot: Robot, target, checker: CollisionChecker | None = None, *, seed: int = 0,
             n_solutions: int = 1, restarts: int = 50, tol: float = 1e-4, max_iter: int = 200,
             q_init=None, margin: float = 0.0) -> IKResult:
    """Joint configurations that put the end-effector at ``target``.

    Args:
        robot: The arm (revolute/prismatic joints, ``nq == nv``).
        target: End-effector position [m] in the world, 3 numbers.
        checker: Exact collision checker; ``None`` skips the collision test.
        seed: Seed of the restarts' random generator.
        n_solutions: Stop once this many distinct valid solutions are found.
        restarts: Maximum number of starting configurations (the first is
            ``q_init`` when given, the others uniform within the limits).
        tol: Position tolerance [m].
        max_iter: Iterations per restart.
        q_init: Optional seed configuration [rad]; solutions are sorted by
            Euclidean joint distance to it.
        margin: Required clearance [m]: a solution needs Coal clearance > margin.

    Returns:
        An :class:`IKResult`; never raises for an unreachable target.

    Raises:
        ConfigError: malformed arguments (wrong shapes, non-finite values; a ``ValueError``).
    """
    t0 = time.perf_counter()
    model = robot.model
    p_t, q_ref = _ik_arguments(robot, target, tol, margin, n_solutions, restarts, max_iter, q_init)
    lo, hi = robot.lower, robot.upper

    reach, base = reach_bound(robot)
    d_base = float(np.linalg.norm(p_t - base))
    if d_base > reach + tol:
        return IKResult(status=IKStatus.UNREACHABLE, time_s=time.perf_counter() - t0,
                        message=f"target {d_base:.3f} m from the first joint, beyond the reach bound "
                                f"{reach:.3f} m of {robot.name}")

    rng = np.random.default_rng(seed)
    data = model.createData()
    fid = robot.ee_frame_id
    lam2 = _LAMBDA * _LAMBDA
    eye3 = np.eye(3)
    tol2 = tol * tol
    # bounded limits for sampling (continuous joints may report huge limits)
    s_lo = np.maximum(lo, -2 * math.pi)
    s_hi = np.minimum(hi, 2 * math.pi)

    sols: list[np.ndarray] = []
    errs: list[float] = []
    clrs: list[float] = []
    best = math.inf
    n_conv = n_coll = used = 0
    # the boolean test: the checker's sphere filter where it has one (the same answers), else Coal
    fv = existing_fast_validity(checker) if checker is not None else None
    in_collision = fv.in_collision if fv is not None else checker.in_collision if checker is not None else None
    for r in range(restarts):
        used += 1
        if r == 0 and q_ref is not None:
            q = np.clip(q_ref, lo, hi)
        else:
            q = rng.uniform(s_lo, s_hi)
        err2 = math.inf
        for _ in range(max_iter):
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacement(model, data, fid)
            e = p_t - data.oMf[fid].translation
            err2 = float(e @ e)
            if err2 <= tol2:
                break
            J = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
            dq = J.T @ np.linalg.solve(J @ J.T + lam2 * eye3, e)
            n = math.sqrt(float(dq @ dq))
            if n > _MAX_STEP:
                dq *= _MAX_STEP / n
            q_new = np.clip(q + dq, lo, hi)
            if float(np.max(np.abs(q_new - q))) < 1e-12:
                break  # pinned against the limits: no progress possible
            q = q_new
        else:
            pin.forwardKinematics(model, data, q)
            pin.updateFramePlacement(model, data, fid)
            e = p_t - data.oMf[fid].translation
            err2 = float(e @ e)
        err = math.sqrt(err2)
        best = min(best, err)
        if err2 > tol2:
            continue
        n_conv += 1
        if any(float(np.max(np.abs(q - s))) < _DISTINCT for s in sols):
            continue
        clr = math.inf
        if checker is not None and in_collision is not None:
            if in_collision(q):
                n_coll += 1
                continue
            clr = checker.clearance(q).distance
            if not clr > margin:
                n_coll += 1
                continue
        sols.append(q.copy())
        errs.append(err)
        clrs.append(float(clr))
        if len(sols) >= n_solutions:
            break

    if q_ref is not None and sols:
        order = sorted(range(len(sols)), key=lambda i: float(np.linalg.norm(sols[i] - q_ref)))
        sols = [sols[i] for i in order]
        errs = [errs[i] for i in order]
        clrs = [clrs[i] for i in order]
    dt = time.perf_counter() - t0
    if sols:
        status = IKStatus.OK
        msg = f"{len(sols)} of {n_solutions} solution(s) in {used} restart(s)"
    elif n_conv == 0:
        status = IKStatus.UNREACHABLE
        msg = (f"no restart of {used} came within {tol * 1000:.3g} mm of the target "
               f"(best {best * 1000:.1f} mm): out of reach within the joint limits")
    else:
        status = IKStatus.NO_COLLISION_FREE
        msg = (f"{n_conv} configuration(s) reach the target but all collide"
               + (f" or are within {margin * 1000:.3g} mm of an obstacle" if margin > 0 else ""))
    return IKResult(status=status, solutions=sols, message=msg, errors_m=errs, clearances_m=clrs,
                    best_error_m=best, restarts_used=used, n_converged=n_conv, n_in_collision=n_coll,
                    time_s=dt)


def _reals(x: object, key: str, n: int, expected: str) -> np.ndarray:
    """``x`` as ``n`` finite floats (flattened, as before), or :class:`ConfigError`."""
    a = np.asarray(x)
    if a.dtype.kind not in "iuf" or a.size != n:
        raise ConfigError(key, expected, x)
    a = a.astype(float).reshape(-1)
    if not np.all(np.isfinite(a)):
        raise ConfigError(key, expected, a.tolist())
    return a
