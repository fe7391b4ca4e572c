"""Our robots and Coal scenes as OMPL objects: state spaces, validity checking, conversions, planners by name."""

from __future__ import annotations

import atexit
import math
import os
import sys
import threading
from collections.abc import Sequence

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from vfplan_pin.io.ompl_names import REFUSED_PLANNERS, planner_names
from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.model.fast_validity import FastValidity, fast_validity
from vfplan_pin.model.ik import solve_ik
from vfplan_pin.model.obstacles import Obstacle
from vfplan_pin.model.paths import CHECK_RESOLUTION
from vfplan_pin.model.robot import Robot
from vfplan_pin.model.sphere_kernels import INVALID, VALID

#: How a state's validity is decided: ``coal`` (Coal's boolean query per state, as a plain script does) or
#: ``spheres`` (the robot's fitted spheres first, Coal for what they cannot prove: the same answers).
VALIDITY_MODES: tuple[str, ...] = ("coal", "spheres")
#: Planners whose motion checks are all boolean ``checkMotion(s1, s2)`` calls: they may use
#: :class:`BatchedMotionValidator` (others, such as KPIECE1, ask for the last valid state of a motion).
BATCHED_MOTION_PLANNERS: frozenset[str] = frozenset({"RRTConnect", "RRT", "RRTstar", "PRM"})

# This OMPL build logs Debug and Info lines by default; vfplan's users see warnings and errors only.
if ou.getLogLevel().value < ou.LOG_WARN.value:
    ou.setLogLevel(ou.LOG_WARN)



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
# space information
class CoalValidityChecker:
    """OMPL state validity: exact Coal test of the robot against the scene.

    A state is valid when no checked pair touches (robot against scene and
    self-collision: a boolean broad-phase query) and, if ``margin`` > 0, the
    exact clearance exceeds ``margin`` [m].  ``collision`` shares an existing
    :class:`~vfplan_pin.model.collision.CollisionChecker` (one per robot and scene).  Callable on an
    OMPL state (returns a Python ``bool``, as the bindings require) and on a
    numpy joint vector via :meth:`is_valid`.  Thread-safe (OMPL's Benchmark and
    PRM call it from worker threads).

    With ``validity="spheres"`` the robot's fitted spheres answer first
    (:class:`~vfplan_pin.model.fast_validity.FastValidity`: proven valid, proven in collision) and the
    same Coal test decides the rest: every answer is the same.

    Attributes:
        collision: The :class:`CollisionChecker` (its own Pinocchio/Coal data).
        margin: Required clearance [m].
        space: The OMPL state space (a Python reference, so it outlives the checker's users).
        calls: Number of states checked (one by one, and on the edges of :class:`BatchedMotionValidator`).
        fast: The sphere filter (``validity="spheres"``), else ``None``.
    """

    def __init__(self, robot: Robot, obstacles: Sequence[Obstacle], allowed_contacts=(), margin: float = 0.0,
                 collision: CollisionChecker | None = None, validity: str = "coal"):
        if validity not in VALIDITY_MODES:
            raise ValueError(f"validity: expected one of {', '.join(VALIDITY_MODES)}, got {validity!r}")
        self.robot = robot
        self.nq = robot.nq
        self.collision = collision if collision is not None else CollisionChecker(robot, obstacles, allowed_contacts)
        self.margin = float(margin)
        self.space = None
        self.calls = 0
        self.fast: FastValidity | None = fast_validity(self.collision) if validity == "spheres" else None
        #: held around every use of :attr:`collision` (OMPL may call from several threads)
        self.lock = threading.Lock()

    def coal_valid(self, q) -> bool:
        """Today's exact answer, Coal alone (call with :attr:`lock` held)."""
        if self.collision.in_collision(q):
            return False
        if self.margin > 0.0:
            return bool(self.collision.clearance(q).distance > self.margin)
        return True

    def is_valid(self, q) -> bool:
        """Whether joint configuration ``q`` [rad] is free: the spheres where they decide, Coal otherwise."""
        with self.lock:
            self.calls += 1
            fv = self.fast
            if fv is not None:
                r = fv.classify(q, self.margin)
                if r == VALID:
                    return True
                if r == INVALID:
                    return False
                fv.coal_states += 1
            return self.coal_valid(q)

    def __call__(self, state) -> bool:
        """OMPL's validity callback on a state (its first ``nq`` values): :meth:`is_valid`."""
        return self.is_valid(np.array(state[0:self.nq], dtype=float))


class BatchedMotionValidator(ob.MotionValidator):
    """OMPL's discrete motion check of a whole edge in one compiled call (the same answer, fewer callbacks).

    Checks what ``ompl::base::DiscreteMotionValidator`` checks: the end state and the
    ``validSegmentCount(s1, s2) - 1`` states between, ``s1 + (s2 - s1) * (i / n)`` (the start is valid by
    assumption), with :meth:`FastValidity.motion_valid
    <vfplan_pin.model.fast_validity.FastValidity.motion_valid>`: spheres for every state, then the
    checker's exact Coal answer for those the spheres leave undecided.  Only the boolean
    ``checkMotion(s1, s2)`` is provided: use it with :data:`BATCHED_MOTION_PLANNERS`.
    """

    def __init__(self, si: ob.SpaceInformation, checker: CoalValidityChecker):
        super().__init__(si)
        if checker.fast is None:
            raise ValueError("BatchedMotionValidator: the validity checker has no sphere filter (validity='spheres')")
        self.checker = checker
        self.space = si.getStateSpace()
        self.nq = checker.nq
        self.fast: FastValidity = checker.fast

    def checkMotion(self, s1, s2) -> bool:  # noqa: N802 (OMPL's name)
        """Whether the edge from ``s1`` to ``s2`` is free at OMPL's resolution (the end state included)."""
        n = self.nq
        q1 = np.array(s1[0:n], dtype=float)
        q2 = np.array(s2[0:n], dtype=float)
        nd = int(self.space.validSegmentCount(s1, s2))
        chk = self.checker
        with chk.lock:
            chk.calls += max(nd, 1)
            return bool(self.fast.motion_valid(q1, q2, nd, chk.margin, chk.coal_valid))


def space_information(robot: Robot, obstacles: Sequence[Obstacle], allowed_contacts=(),
                      resolution: float = CHECK_RESOLUTION, margin: float = 0.0,
                      collision: CollisionChecker | None = None, validity: str = "coal",
                      batched_motions: bool = False) -> tuple[ob.SpaceInformation, CoalValidityChecker]:
    """OMPL ``SpaceInformation`` for ``robot`` among ``obstacles`` (set up).

    Args:
        robot: The arm (one real dimension per joint, bounded by its limits).
        obstacles: The scene.
        allowed_contacts: Extra (link, obstacle) pairs allowed to touch.
        resolution: Largest joint-space distance [rad] (Euclidean) between two
            states OMPL's motion validator checks.  OMPL's setting is a fraction
            of the space's maximum extent, so we pass ``resolution / extent``.
        margin: Required clearance of a valid state [m].
        collision: The shared collision checker of this robot and scene (default: a new one).
        validity: ``coal`` (Coal per state) or ``spheres`` (:data:`VALIDITY_MODES`: the same answers).
        batched_motions: With ``spheres``, check each motion in one call (:class:`BatchedMotionValidator`;
            for :data:`BATCHED_MOTION_PLANNERS` only).

    Returns:
        ``(si, checker)``; keep ``checker`` (it holds the space, and the motion validator, too).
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
    checker = CoalValidityChecker(robot, obstacles, allowed_contacts, margin, collision, validity)
    checker.space = space
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(checker)
    si.setStateValidityCheckingResolution(min(1.0, resolution / space.getMaximumExtent()))
    if batched_motions and checker.fast is not None and checker.fast.supported:
        checker.motion_validator = BatchedMotionValidator(si, checker)  # type: ignore[attr-defined]
        si.setMotionValidator(checker.motion_validator)  # type: ignore[attr-defined]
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
def ompl_planner(name: str, si: ob.SpaceInformation) -> ob.Planner:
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
