"""OMPL adapter: vfplan-pin's robots and Coal scenes in OMPL, and the VF method as an OMPL planner.

Four pieces, for ompl >= 2.0 (nanobind bindings; ``from ompl import base``):

* :func:`space_information` -- a ``RealVectorStateSpace`` over the joints with
  their limits, an exact Coal state validity checker, and a motion-check
  resolution in radians (OMPL takes it as a fraction of the space's maximum
  extent; we convert).
* :func:`plan_global` -- any geometric OMPL planner by name (RRTConnect, RRT,
  RRTstar, PRM, KPIECE1, BITstar, ...), simplified, then **checked densely with
  Coal** (every 0.0025 rad; OMPL's motion checks are every 0.01 rad).  OMPL's
  simplified paths can graze obstacles between its checks and ``simplifyMax``
  may return a path with colliding segments, so nothing leaves this module
  unchecked: a colliding simplification falls back to the unsimplified path,
  and a colliding path is a ``failed`` plan.
* :class:`VirtualForcePlanner` -- a subclass of ``ompl.base.Planner`` that
  plans with the paper's virtual-force dynamics; it works wherever an OMPL
  planner does (``og.SimpleSetup.setPlanner``, ``ompl.tools.Benchmark``).
* :func:`refine_path` -- drives the VF dynamics along any path (e.g. from
  RRTConnect) to make it smoother and keep it further from obstacles, then
  checks it densely; pieces that fail the check keep the original path.

Inside this module ``import ompl`` is the top-level OMPL package (absolute
imports; this file is ``vfplan_pin.ompl``).

Binding notes (ompl 2.0.1, measured): states come from ``allocState()``
(``ob.State`` has no constructor); a validity checker must return a Python
``bool``; start states are read with ``getPlannerInputStates()`` (the state
``getStartState(i)`` returns is freed by Python); ``Planner.getSpecs()`` cannot
be called (its return type is not bound); OMPL's seed 0 is ignored, so
:func:`seed_ompl` uses ``seed + 1``; nanobind prints leak warnings at exit
(:func:`silence_leak_warnings`).
"""

from __future__ import annotations

import atexit
import dataclasses
import math
import os
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

# This OMPL build logs Debug and Info lines by default; vfplan's users see warnings and errors only.
if ou.getLogLevel().value < ou.LOG_WARN.value:
    ou.setLogLevel(ou.LOG_WARN)

from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.config import DynamicsParams, PlannerConfig
from vfplan_pin.engine.eq15_dynamics import SpringDamperDynamics
from vfplan_pin.model.ik import solve_ik
from vfplan_pin.model.obstacles import Obstacle
from vfplan_pin.methods.vf import VirtualForcePlanner as _VFCore
from vfplan_pin.model.robot import Robot

__all__ = [
    "CHECK_RESOLUTION",
    "STRICT_RESOLUTION",
    "CoalValidityChecker",
    "PathCheck",
    "GlobalPlan",
    "RefinedPath",
    "VirtualForcePlanner",
    "VirtualForceOMPLPlanner",
    "space_information",
    "seed_ompl",
    "silence_leak_warnings",
    "planner_names",
    "make_planner",
    "plan_global",
    "refine_path",
    "goal_from_target",
    "array_to_state",
    "state_to_array",
    "array_to_path",
    "path_to_array",
    "densify",
    "check_path",
    "path_length",
    "smoothness",
]

#: Dense-check spacing [rad]: consecutive checked configurations are at most this far apart.
CHECK_RESOLUTION = 0.01
#: Spacing [rad] of :func:`plan_global`'s final check, 4x finer than the motion checks (OMPL's
#: Benchmark calls this "strict").  Simplified paths are pulled against obstacles: we measured
#: OMPL-simplified Task 1 paths that pass at 0.01 rad and penetrate the plate by 0.1 mm at 0.0025 rad.
STRICT_RESOLUTION = 0.0025

#: Planners this adapter refuses.  Both need the motion validator's "last valid
#: state" output, which a Python ``ob.MotionValidator`` subclass never fills in
#: the ompl 2.0.1 bindings; refusing them keeps every planner of this adapter
#: correct whatever motion validator ``si`` carries.
REFUSED_PLANNERS = {
    "LBKPIECE1": "LBKPIECE1 needs the motion validator's last valid state, which Python motion "
                 "validators never fill in the ompl 2.0 bindings; use KPIECE1, BKPIECE1 or RRTConnect",
    "PDST": "PDST needs the motion validator's last valid state, which Python motion validators "
            "never fill in the ompl 2.0 bindings; use KPIECE1 or RRTConnect",
}


# ----------------------------------------------------------------------
# process-level helpers
_LEAK_MUTE_REGISTERED = False


def silence_leak_warnings() -> None:
    """Silence nanobind's "leaked instances" report at interpreter exit.

    ompl 2.0.1 does not expose nanobind's ``set_leak_warnings``, and OMPL objects
    still referenced by module globals at exit make nanobind print a long leak
    report on stderr after Python has finished.  This registers an ``atexit``
    handler that flushes stderr and then points file descriptor 2 at the null
    device, so only output produced during interpreter teardown (after every
    ``atexit`` handler registered earlier ran) is dropped.  Meant for command
    line programs; idempotent.
    """
    global _LEAK_MUTE_REGISTERED
    if _LEAK_MUTE_REGISTERED:
        return
    _LEAK_MUTE_REGISTERED = True

    def _mute() -> None:
        try:
            sys.stderr.flush()
            fd = os.open(os.devnull, os.O_WRONLY)
            os.dup2(fd, 2)
            os.close(fd)
        except OSError:  # pragma: no cover - no stderr to mute
            pass

    atexit.register(_mute)


def seed_ompl(seed: int) -> int:
    """Seed OMPL's global random generator; returns the seed OMPL uses (``seed + 1``).

    Call it before creating planners and simplifiers: every OMPL ``RNG`` takes
    its seed from this generator when it is constructed.  OMPL ignores seed 0,
    hence the ``+ 1``.  Re-seeding after random numbers were drawn works (the
    seed sequence restarts) although OMPL logs an error about it; the log is
    muted for the call.
    """
    s = int(seed) % (2**32 - 2) + 1
    lvl = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)
    try:
        ou.RNG.setSeed(s)
    finally:
        ou.setLogLevel(lvl)
    return s


# ----------------------------------------------------------------------
# conversions
def state_to_array(state, nq: int) -> np.ndarray:
    """Joint vector [rad] of an OMPL RealVector state."""
    return np.array(state[0:nq], dtype=float)


def array_to_state(si_or_space, q) -> ob.State:
    """A new OMPL state (from ``allocState()``) holding ``q`` [rad]."""
    q = np.asarray(q, float).reshape(-1)
    st = si_or_space.allocState()
    st[0:len(q)] = q.tolist()
    return st


def array_to_path(si: ob.SpaceInformation, path) -> og.PathGeometric:
    """An ``og.PathGeometric`` through the rows of ``path`` (N, nq) [rad]."""
    out = og.PathGeometric(si)
    for q in np.asarray(path, float):
        out.append(array_to_state(si, q))  # append copies the state
    return out


def path_to_array(path: og.PathGeometric, nq: int) -> np.ndarray:
    """The states of an ``og.PathGeometric`` as an (N, nq) array [rad]."""
    n = path.getStateCount()
    return np.array([path.getState(i)[0:nq] for i in range(n)], dtype=float).reshape(n, nq)


def _as_array(path, nq: int) -> np.ndarray:
    if isinstance(path, og.PathGeometric):
        return path_to_array(path, nq)
    a = np.asarray(path, float)
    if a.ndim != 2 or a.shape[1] != nq or len(a) < 1 or not np.all(np.isfinite(a)):
        raise ValueError(f"expected a path of shape (N, {nq}) with finite joint values [rad], got {a.shape}")
    return a


# ----------------------------------------------------------------------
# dense checking with Coal
def densify(path, resolution: float = CHECK_RESOLUTION) -> np.ndarray:
    """Linear interpolation so consecutive rows are at most ``resolution`` [rad] apart (Euclidean)."""
    p = np.asarray(path, float)
    if len(p) < 2:
        return p.copy()
    out = [p[:1]]
    for a, b in zip(p[:-1], p[1:]):
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / resolution - 1e-9))
        t = np.arange(1, n + 1, dtype=float)[:, None] / n
        out.append(a + t * (b - a))
    return np.vstack(out)


def path_length(path) -> float:
    """Joint-space length [rad] (sum of Euclidean segment lengths)."""
    p = np.asarray(path, float)
    return float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1))) if len(p) > 1 else 0.0


def _resample(path: np.ndarray, h: float) -> np.ndarray:
    """Points evenly spaced along the joint-space arc length, at most ``h`` [rad] apart, both ends kept."""
    p = np.asarray(path, float)
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    keep = np.concatenate([[True], seg > 1e-12])
    p = p[keep]
    if len(p) < 2:
        return p
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    ts = np.linspace(0.0, s[-1], max(2, math.ceil(s[-1] / h - 1e-9) + 1))  # even spacing <= h
    return np.column_stack([np.interp(ts, s, p[:, j]) for j in range(p.shape[1])])


def smoothness(path, h: float = CHECK_RESOLUTION) -> float:
    """Sum of squared second differences [rad^2] of the path resampled evenly, <= ``h`` rad of arc length apart.

    Resampling at one fixed arc-length step makes paths with few waypoints
    (simplified OMPL paths) and dense ones (VF iterates) comparable; a straight
    line scores 0, a corner of angle theta about ``(2 h sin(theta/2))^2``.
    Lower is smoother.
    """
    r = _resample(np.asarray(path, float), h)
    if len(r) < 3:
        return 0.0
    d2 = r[2:] - 2.0 * r[1:-1] + r[:-2]
    return float(np.sum(d2 * d2))


@dataclass
class PathCheck:
    """Dense exact check of a path.

    Attributes:
        valid: Every checked configuration has clearance > ``margin`` and is within the joint limits.
        min_clearance_m: Smallest exact Coal clearance over the checked configurations [m].
        n_checked: Configurations checked.
        bad_segments: Indices ``i`` of input segments (row i to row i+1) that fail.
        resolution: Spacing of the check [rad].
    """

    valid: bool
    min_clearance_m: float
    n_checked: int
    bad_segments: list[int] = field(default_factory=list)
    resolution: float = CHECK_RESOLUTION


def check_path(checker: CollisionChecker, path, resolution: float = CHECK_RESOLUTION,
               margin: float = 0.0) -> PathCheck:
    """Exact Coal clearance (and joint limits) along ``path`` (N, nq), interpolated every ``resolution`` rad or less."""
    p = np.asarray(path, float)
    if len(p) == 0:
        return PathCheck(False, -math.inf, 0, [], resolution)
    if len(p) == 1:
        c = float(checker.path_clearance(p)[0])
        ok = c > margin and checker.robot.within_limits(p[0])
        return PathCheck(bool(ok), c, 1, [] if ok else [0], resolution)
    rows, seg_of = [p[:1]], [0]
    for i, (a, b) in enumerate(zip(p[:-1], p[1:])):
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / resolution - 1e-9))
        t = np.arange(1, n + 1, dtype=float)[:, None] / n
        rows.append(a + t * (b - a))
        seg_of.extend([i] * n)
    dense = np.vstack(rows)
    clr = checker.path_clearance(dense)
    r = checker.robot
    inside = np.all((dense >= r.lower - 1e-9) & (dense <= r.upper + 1e-9), axis=1)
    bad = sorted({seg_of[k] for k in np.nonzero(~(clr > margin) | ~inside)[0]})
    return PathCheck(valid=not bad, min_clearance_m=float(np.min(clr)), n_checked=len(dense),
                     bad_segments=bad, resolution=resolution)


# ----------------------------------------------------------------------
# space information
class CoalValidityChecker:
    """OMPL state validity: exact Coal test of the robot against the scene.

    A state is valid when no checked (link, obstacle) pair touches and, if
    ``margin`` > 0, the exact clearance exceeds ``margin`` [m].  Callable on an
    OMPL state (returns a Python ``bool``, as the bindings require) and on a
    numpy joint vector via :meth:`is_valid`.  Thread-safe (OMPL's Benchmark and
    PRM call it from worker threads).

    Attributes:
        collision: The :class:`CollisionChecker` (its own Pinocchio/Coal data).
        margin: Required clearance [m].
        space: The OMPL state space (a Python reference, so it outlives the checker's users).
        calls: Number of states checked.
    """

    def __init__(self, robot: Robot, obstacles: Sequence[Obstacle], allowed_contacts=(), margin: float = 0.0):
        self.robot = robot
        self.nq = robot.nq
        self.collision = CollisionChecker(robot, obstacles, allowed_contacts)
        self.margin = float(margin)
        self.space = None
        self.calls = 0
        self._lock = threading.Lock()

    def is_valid(self, q) -> bool:
        with self._lock:
            self.calls += 1
            if self.collision.in_collision(q):
                return False
            if self.margin > 0.0:
                return bool(self.collision.clearance(q).distance > self.margin)
            return True

    def __call__(self, state) -> bool:
        return self.is_valid(np.array(state[0:self.nq], dtype=float))


def space_information(robot: Robot, obstacles: Sequence[Obstacle], allowed_contacts=(),
                      resolution: float = CHECK_RESOLUTION, margin: float = 0.0
                      ) -> tuple[ob.SpaceInformation, CoalValidityChecker]:
    """OMPL ``SpaceInformation`` for ``robot`` among ``obstacles`` (set up).

    Args:
        robot: The arm (one real dimension per joint, bounded by its limits).
        obstacles: The scene.
        allowed_contacts: Extra (link, obstacle) pairs allowed to touch.
        resolution: Largest joint-space distance [rad] (Euclidean) between two
            states OMPL's motion validator checks.  OMPL's setting is a fraction
            of the space's maximum extent, so we pass ``resolution / extent``.
        margin: Required clearance of a valid state [m].

    Returns:
        ``(si, checker)``; keep ``checker`` (it holds the space too).
    """
    if not (resolution > 0 and math.isfinite(resolution)):
        raise ValueError(f"resolution: expected a finite number > 0 [rad], got {resolution!r}")
    n = robot.nq
    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for i in range(n):
        bounds.setLow(i, float(robot.lower[i]))
        bounds.setHigh(i, float(robot.upper[i]))
    space.setBounds(bounds)
    for i, name in enumerate(robot.joint_names):
        space.setDimensionName(i, name)
    checker = CoalValidityChecker(robot, obstacles, allowed_contacts, margin)
    checker.space = space
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(checker)
    si.setStateValidityCheckingResolution(min(1.0, resolution / space.getMaximumExtent()))
    si.setup()
    return si, checker


def goal_from_target(robot: Robot, obstacles: Sequence[Obstacle], target, q_near, *, seed: int = 0,
                     margin: float = 0.01, allowed_contacts=(), n_candidates: int = 8) -> np.ndarray:
    """A collision-free IK configuration [rad] for an end-effector target [m], nearest to ``q_near``.

    Raises:
        ValueError: no collision-free configuration with clearance > ``margin`` [m].
    """
    chk = CollisionChecker(robot, obstacles, allowed_contacts)
    res = solve_ik(robot, target, chk, seed=seed, n_solutions=n_candidates, q_init=q_near, margin=margin)
    if not res.ok:
        raise ValueError(f"no goal configuration for target {tuple(target)}: {res.status}: {res.message}")
    return res.solutions[0]


# ----------------------------------------------------------------------
# global planning
def planner_names() -> list[str]:
    """Geometric OMPL planners this adapter accepts by name."""
    out = []
    for name, cls in vars(og).items():
        if isinstance(cls, type) and issubclass(cls, ob.Planner) and name not in REFUSED_PLANNERS:
            out.append(name)
    return sorted(out)


def make_planner(name: str, si: ob.SpaceInformation) -> ob.Planner:
    """An ``og`` planner by (case-insensitive) name.

    Raises:
        ValueError: an unknown name (the message lists the known ones) or a
            refused planner (LBKPIECE1, PDST).
    """
    key = {n.lower(): n for n in list(vars(og)) + list(REFUSED_PLANNERS)}.get(str(name).lower())
    if key in REFUSED_PLANNERS:
        raise ValueError(f"planner {name!r} is not supported: {REFUSED_PLANNERS[key]}")
    names = planner_names()
    if key not in names:
        raise ValueError(f"unknown OMPL planner {name!r}; known planners: {', '.join(names)}")
    return getattr(og, key)(si)


@dataclass
class GlobalPlan:
    """The outcome of :func:`plan_global`.

    Attributes:
        status: ``exact`` (a dense-checked, collision-free path to the goal),
            ``approximate`` (a dense-checked path that stops short of the goal)
            or ``failed``.
        path: Joint waypoints (N, nq) [rad]; straight joint-space segments in between.
        planning_time_s: OMPL's planning time [s].
        simplify_time_s: Simplification time [s] (0 without simplification).
        planner: The planner's name.
        message: One human line.
        raw_path: The planner's path before simplification (N, nq) [rad].
        simplified: Whether ``path`` is the simplified one (it falls back to
            ``raw_path`` if the simplified path fails the dense check).
        min_clearance_m: Smallest exact clearance along ``path`` (dense check) [m].
        length_rad: Joint-space length of ``path`` [rad].
        check_time_s: Time of the dense Coal checks [s].
        ompl_status: OMPL's status string.
        seed: The seed given.
    """

    status: str
    path: np.ndarray
    planning_time_s: float
    simplify_time_s: float
    planner: str
    message: str = ""
    raw_path: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    simplified: bool = False
    min_clearance_m: float = -math.inf
    length_rad: float = 0.0
    check_time_s: float = 0.0
    ompl_status: str = ""
    seed: int = 0

    @property
    def success(self) -> bool:
        return self.status == "exact"


def plan_global(robot: Robot, obstacles: Sequence[Obstacle], start, goal_q, *, planner: str = "RRTConnect",
                time_limit: float = 1.0, seed: int = 0, simplify: bool = True, allowed_contacts=(),
                resolution: float = CHECK_RESOLUTION, margin: float = 0.0,
                check_resolution: float = STRICT_RESOLUTION) -> GlobalPlan:
    """Plan from ``start`` to ``goal_q`` (joint configurations [rad]) with an OMPL planner.

    The planner's path is simplified (``simplifyMax``; if that path fails the
    dense check, ``reduceVertices`` + ``partialShortcutPath`` on the raw path), then
    checked densely with Coal (and the joint limits) every ``check_resolution``
    rad (default 0.0025, :data:`STRICT_RESOLUTION`).  A colliding
    simplification falls back to the raw path, itself dense-checked; a path
    that still collides is reported ``failed``.

    Args:
        robot, obstacles, allowed_contacts: The problem.
        start, goal_q: Joint configurations [rad].
        planner: Name of a geometric OMPL planner (see :func:`planner_names`).
        time_limit: Planning time budget [s].
        seed: Seeds OMPL's random generator (:func:`seed_ompl`): same seed, same path
            (for planners that stop at their first solution, like RRTConnect; an
            anytime planner cut by the time limit depends on timing).
        simplify: Simplify the path.
        resolution: Motion-check spacing [rad] (at most 0.01).
        margin: Required clearance [m] of valid states (and of the final check).
        check_resolution: Spacing of the final dense check [rad] (at most ``resolution``).

    Raises:
        ValueError: unknown planner name, malformed start/goal.
    """
    n = robot.nq
    q0 = np.asarray(start, float).reshape(-1)
    qg = np.asarray(goal_q, float).reshape(-1)
    if q0.shape != (n,) or qg.shape != (n,) or not (np.all(np.isfinite(q0)) and np.all(np.isfinite(qg))):
        raise ValueError(f"start and goal_q: expected {n} finite joint values [rad] each")
    if not (time_limit > 0 and math.isfinite(time_limit)):
        raise ValueError(f"time_limit: expected a finite number > 0 [s], got {time_limit!r}")
    resolution = min(float(resolution), CHECK_RESOLUTION)
    check_resolution = min(float(check_resolution), resolution)
    seed_ompl(seed)
    si, checker = space_information(robot, obstacles, allowed_contacts, resolution, margin)
    pl = make_planner(planner, si)  # raises before any planning for a bad name
    name = pl.getName()
    empty = np.zeros((0, n))
    for what, q in (("start", q0), ("goal", qg)):
        if not robot.within_limits(q):
            return GlobalPlan("failed", empty, 0.0, 0.0, name, f"{what} outside the joint limits", seed=seed)
        if not checker.is_valid(q):
            c = checker.collision.clearance(q)
            return GlobalPlan("failed", empty, 0.0, 0.0, name,
                              f"{what} in collision or within the margin: {c.link} to {c.obstacle} "
                              f"{c.distance * 1000:.1f} mm", seed=seed)
    ss = og.SimpleSetup(si)
    ss.setStartAndGoalStates(array_to_state(si, q0), array_to_state(si, qg))
    ss.setPlanner(pl)
    st = ss.solve(float(time_limit))
    t_plan = ss.getLastPlanComputationTime()
    ompl_status = st.asString()
    if not ss.haveSolutionPath():
        return GlobalPlan("failed", empty, t_plan, 0.0, name, f"no path: OMPL says {ompl_status}",
                          ompl_status=ompl_status, seed=seed)
    exact = bool(ss.haveExactSolutionPath())
    sol = ss.getSolutionPath()
    raw = path_to_array(sol, n)
    t_simp = t_chk = 0.0
    chosen, used, check = None, "raw", None
    attempts: list[tuple[str, Callable]] = []
    if simplify and len(raw) > 2:
        ps = og.PathSimplifier(si, ss.getGoal())

        def _max(p):
            ps.simplifyMax(p)

        def _gentle(p):
            ps.reduceVertices(p)
            ps.partialShortcutPath(p)

        attempts = [("simplifyMax", _max), ("reduceVertices+partialShortcutPath", _gentle)]
    for label, fn in attempts + [("raw", None)]:
        if fn is None:
            cand = raw
        else:
            t1 = time.perf_counter()
            pg = og.PathGeometric(sol)
            fn(pg)
            cand = path_to_array(pg, n)
            t_simp += time.perf_counter() - t1
            if not (np.allclose(cand[0], raw[0]) and np.allclose(cand[-1], raw[-1])):
                continue  # a simplification must keep both ends
        t1 = time.perf_counter()
        check = check_path(checker.collision, cand, check_resolution, margin)
        t_chk += time.perf_counter() - t1
        if check.valid:
            chosen, used = cand, label
            break
    if chosen is None:
        return GlobalPlan("failed", raw, t_plan, t_simp, name,
                          f"the planner's path collides under the dense Coal check "
                          f"(min clearance {check.min_clearance_m * 1000:.2f} mm)", raw_path=raw,
                          min_clearance_m=check.min_clearance_m, length_rad=path_length(raw),
                          check_time_s=t_chk, ompl_status=ompl_status, seed=seed)
    status = "exact" if exact else "approximate"
    note = ""
    if attempts and used != "simplifyMax":
        note = (f" ({used}: simplifyMax's path collided under the dense check)" if used != "raw" else
                " (unsimplified: the simplified paths collided under the dense check)")
    gap = float(np.linalg.norm(chosen[-1] - qg))
    msg = (f"{name}: {status} path, {len(chosen)} waypoints, {path_length(chosen):.3f} rad, "
           f"min clearance {check.min_clearance_m * 1000:.1f} mm{note}"
           + ("" if exact else f", ends {gap:.3f} rad from the goal"))
    return GlobalPlan(status, chosen, t_plan, t_simp, name, msg, raw_path=raw, simplified=used != "raw",
                      min_clearance_m=check.min_clearance_m, length_rad=path_length(chosen),
                      check_time_s=t_chk, ompl_status=ompl_status, seed=seed)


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


# ----------------------------------------------------------------------
# path refinement
@dataclass
class RefinedPath:
    """The outcome of :func:`refine_path`.

    Attributes:
        path: The refined path (N, nq) [rad]; straight joint segments between rows.
        input_path: The path given (N0, nq) [rad].
        valid: The refined path passed the dense Coal check (clearance > 0 and
            >= the input's minimum clearance, or the input itself is returned).
        min_clearance_before_m, min_clearance_after_m: Dense-check minimum
            clearance [m] of the input and of the result.
        smoothness_before, smoothness_after: :func:`smoothness` [rad^2] (lower is smoother).
        length_before_rad, length_after_rad: Joint-space lengths [rad].
        pieces_refined: Pieces (runs of input segments) replaced by VF motion.
        segments_kept: Input segments kept as they were (the VF motion failed the check there).
        time_s: Wall time [s].
        message: One human line.
    """

    path: np.ndarray
    input_path: np.ndarray
    valid: bool
    min_clearance_before_m: float
    min_clearance_after_m: float
    smoothness_before: float
    smoothness_after: float
    length_before_rad: float
    length_after_rad: float
    pieces_refined: int = 0
    segments_kept: int = 0
    time_s: float = 0.0
    message: str = ""


#: K_att [N] of :func:`refine_path`'s default configuration (the paper's is 200 N).
REFINE_ATTRACTION_N = 20.0


def _pursue(stepper: _VFStepper, wps: np.ndarray, *, lead: float, rate: float, k_track, tol: float,
            max_iterations: int, stall_window: int = 60, min_lead: float | None = None,
            free_distance: float = 0.05) -> tuple[np.ndarray | None, str]:
    """VF motion along the polyline ``wps`` by carrot following.

    Returns ``(states, reason)``; ``states`` is ``None`` when a step collides
    (``collision``), the arm stops progressing (``stalled``) or the iteration
    cap is hit (``max_iterations``).
    """
    n = stepper.robot.nq
    min_lead = lead if min_lead is None else min_lead
    ref = densify(wps, min(0.02, min_lead / 4))
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ref, axis=0), axis=1))])
    total = float(s[-1])
    q, v = wps[0].copy(), np.zeros(n)
    track = stepper.dynamics(ref[0], k_track)
    settle = stepper.dynamics(ref[-1], k_track)
    zero = np.zeros(n)
    out = [q.copy()]
    i, sc = 0, 0.0
    best, last = math.inf, 0  # progress: remaining arc length, then distance to the end
    field_on = True
    for it in range(max_iterations):
        win = ref[i:i + 64]
        i += int(np.argmin(np.sum((win - q) ** 2, axis=1)))  # the arm's progress along the path (monotone)
        ld = lead
        if min_lead < lead:
            clr = stepper.checker.clearance(q).distance
            ld = min_lead + (lead - min_lead) * min(max(clr / free_distance, 0.0), 1.0)
        sc = min(sc + rate, max(sc, float(s[i]) + ld), total)
        if sc >= total - 1e-12:
            err = float(np.linalg.norm(q - ref[-1]))
            if err <= tol:
                out.append(wps[-1].copy())
                return np.array(out), "converged"
            progress = total + err
            # settle: springs at the last waypoint and no pull (a saturating pull dithers around a
            # point it has reached); the field stays on until the arm stops closing in, then the
            # springs alone finish (the waypoint itself may lie inside the field)
            tau = stepper.forces(q, v, stepper.ee(q)).tau if field_on else zero
            q1, v1 = settle.step(q, v, tau)
        else:
            progress = 2.0 * total - float(s[i])
            j = int(np.searchsorted(s, sc))
            a = (sc - s[j - 1]) / (s[j] - s[j - 1]) if j > 0 and s[j] > s[j - 1] else 1.0
            qr = ref[j - 1] + a * (ref[j] - ref[j - 1]) if j > 0 else ref[0]
            track.set_rest(qr)
            q1, v1 = track.step(q, v, stepper.forces(q, v, stepper.ee(qr)).tau)
        if progress < best - 1e-4:
            best, last = progress, it
        elif it - last >= stall_window:
            if sc >= total - 1e-12 and field_on:
                field_on, last = False, it
            else:
                return None, "stalled"
        if not stepper.motion_free(q, q1):
            return None, "collision"
        q, v = q1, v1
        out.append(q.copy())
    return None, "max_iterations"


def refine_path(robot: Robot, obstacles: Sequence[Obstacle], path, *, config: PlannerConfig | None = None,
                allowed_contacts=(), lead: float = 1.0, min_lead: float = 0.1, free_distance: float = 0.05,
                rate: float = 0.1, resolution: float = CHECK_RESOLUTION, joint_tolerance: float = 1e-3,
                max_iterations: int = 5000) -> RefinedPath:
    """Refine any joint path with the virtual-force dynamics: smoother, more clearance, still valid.

    The approach -- the paper's "attractive force drives the end-effector
    along a preplanned path", with the joint springs resting on that path:

    * A reference configuration (the carrot) moves along the input path, at
      most ``rate`` [rad] of joint-space arc length per VF iteration and at
      most a lead ahead of the arm's progress along the path.  The lead is
      ``lead`` [rad] in free space and shrinks linearly to ``min_lead`` as the
      arm's exact clearance drops below ``free_distance`` [m]: the arm cuts
      corners far from obstacles and hugs the path near them.
    * Every iteration is one VF step (:meth:`vfplan_pin.planner.VirtualForcePlanner.step_forces`
      and eq (15)) with the springs resting at the carrot (critically damped
      stiffness, so the arm follows in joint space without overshoot), the
      end-effector pulled to the carrot's forward kinematics and the 3D-F2 field
      pushing the links off obstacles.  Inertia and damping round the path's
      corners; the field adds clearance.
    * When the carrot reaches a piece's last waypoint the pull is switched off
      (a saturating pull dithers around a point it has reached) and the
      springs settle the arm within ``joint_tolerance`` [rad] (the field off too
      once it stops the arm closing in); the waypoint is appended, so pieces
      join at input waypoints.
    * Each piece is checked densely with Coal (every ``resolution`` rad).  It
      is accepted if its clearance is > 0 and >= the input path's minimum
      clearance, and it is not less smooth than the input piece
      (:func:`smoothness`).  Otherwise it is retried with half the lead and
      with twice ``free_distance``, then split at its middle waypoint and both
      halves refined again.  A single input segment is kept as it is (a
      straight segment is already as smooth as a path can be).

    The default configuration is the paper preset with K_att =
    :data:`REFINE_ATTRACTION_N` (20 N instead of 200 N): the paper's pull
    reaches its full 200 N within a millimetre, so chasing a moving point with
    it makes the end-effector dither around the point; on Task 1 paths from
    RRTConnect that made the refined paths 20-100x less smooth.  Without any
    pull (springs and field only) the arm cut through the plate more often.

    Args:
        robot, obstacles, allowed_contacts: The problem.
        path: (N, nq) array or ``og.PathGeometric`` [rad].
        config: VF parameters (``None``: see above).
        lead, min_lead: Carrot lead in free space and at contact [rad].
        free_distance: Clearance [m] from which the full lead is used.
        rate: Carrot speed [rad per iteration].
        resolution: Dense-check spacing [rad] (at most 0.01).
        joint_tolerance: Convergence at a piece's end [rad].
        max_iterations: Iteration cap per piece and attempt.
    """
    t0 = time.perf_counter()
    n = robot.nq
    p_in = _as_array(path, n)
    resolution = min(float(resolution), CHECK_RESOLUTION)
    if config is None:
        base = PlannerConfig()
        config = base.replace(attraction=dataclasses.replace(base.attraction, k_att=REFINE_ATTRACTION_N))
    stepper = _VFStepper(robot, obstacles, config, allowed_contacts, resolution)
    chk = stepper.checker
    keep = [0] + [i for i in range(1, len(p_in)) if np.linalg.norm(p_in[i] - p_in[i - 1]) > 1e-9]
    wps = p_in[keep]
    before = check_path(chk, p_in, resolution)
    sm_before = smoothness(p_in)
    if len(wps) < 2:
        return RefinedPath(p_in.copy(), p_in, before.valid, before.min_clearance_m, before.min_clearance_m,
                           sm_before, sm_before, 0.0, 0.0, time_s=time.perf_counter() - t0,
                           message="a single configuration: nothing to refine")
    threshold = max(before.min_clearance_m, 0.0)
    k_track = _tracking_stiffness(stepper.config, n, 1.0)

    attempts = ((lead, free_distance), (lead / 2, free_distance), (lead, 2 * free_distance))

    def run_piece(a: int, b: int) -> np.ndarray | None:
        if b - a < 2:
            return None
        original = smoothness(wps[a:b + 1])
        for ld, fd in attempts:
            piece, _ = _pursue(stepper, wps[a:b + 1], lead=ld, min_lead=min(min_lead, ld), free_distance=fd,
                               rate=rate, k_track=k_track, tol=joint_tolerance, max_iterations=max_iterations)
            if piece is None:
                continue
            c = check_path(chk, piece, resolution)
            if c.valid and c.min_clearance_m >= threshold and smoothness(piece) <= original + 1e-12:
                return piece
        return None

    pieces: list[np.ndarray] = []
    stats = {"refined": 0, "kept": 0}

    def refine(a: int, b: int) -> None:
        piece = run_piece(a, b)
        if piece is None and b - a > 1:
            m = (a + b) // 2
            refine(a, m)
            refine(m, b)
            return
        if piece is None:
            piece = wps[a:b + 1]
            stats["kept"] += 1
        else:
            stats["refined"] += 1
        pieces.append(piece if not pieces else piece[1:])

    refine(0, len(wps) - 1)
    out = np.vstack(pieces)
    after = check_path(chk, out, resolution)
    if not after.valid or after.min_clearance_m < threshold:
        # only possible when the input itself fails the check: return it untouched
        out, after = p_in.copy(), before
        stats = {"refined": 0, "kept": len(wps) - 1}
    sm_after = smoothness(out)
    if stats["refined"] and sm_after > sm_before and after.min_clearance_m < before.min_clearance_m + 1e-4:
        # each refined piece was smoother, but their junctions made the whole path less so, for
        # less than 0.1 mm of clearance: keep the input
        out, after, sm_after = p_in.copy(), before, sm_before
        stats = {"refined": 0, "kept": len(wps) - 1}
    msg = (f"refined {stats['refined']} piece(s), kept {stats['kept']} input segment(s); clearance "
           f"{before.min_clearance_m * 1000:.1f} -> {after.min_clearance_m * 1000:.1f} mm, smoothness "
           f"{sm_before:.3g} -> {sm_after:.3g} rad^2")
    return RefinedPath(out, p_in, bool(after.valid), before.min_clearance_m, after.min_clearance_m,
                       sm_before, sm_after, path_length(p_in), path_length(out), stats["refined"],
                       stats["kept"], time.perf_counter() - t0, msg)
