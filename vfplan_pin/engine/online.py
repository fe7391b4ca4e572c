"""The engine at the control rate: one virtual-force step per control cycle, from the arm's measured state.

Offline (:mod:`~vfplan_pin.engine.loop`) the paper's dynamics (eq (15)) *are*
the arm: the state steps in pseudo-time dt and the path is timed afterwards.
Online, the arm is real and limited; each cycle:

1. kinematics and Jacobians at the arm's measured (q, qd) (qd in rad/s of
   real time, so Er of eq (10) is a real speed ratio; with a
   :class:`~vfplan_pin.model.scene_motion.MovingScene` it is the link's speed
   relative to each obstacle, see
   :meth:`~vfplan_pin.forces.ellipsoid_force.EllipsoidFieldForce.enable_relative_velocity`);
2. F_att towards the current target, the 3D-F2 field, eq (24), tau (eqs (1)-(24)); with a joint push
   (``joint_push_n_m`` > 0, the ``online`` profile's), a torque off the joints' position limits in the
   end effector's null space (:func:`joint_push`);
3. one implicit step of eq (15) from (q, v) to q+, where v is the arm's
   measured velocity in eq (15)'s pseudo-time, ``qd T / dt`` (the virtual arm is
   re-anchored at the real one every cycle, so the forces always act on it);
4. the joint velocity that makes the real arm do that step in one control
   period: ``qd* = (q+ - q) / T``, i.e. one step of pseudo-time dt per cycle of
   real time T.  It is scaled down uniformly (the direction kept) to the
   velocity limits, and per joint so that the arm can still brake before a
   joint limit (``|qd_i| <= sqrt(2 a_i d_i)``).

What turns ``qd*`` into a command that keeps the acceleration and jerk limits
is the caller's (Ruckig's online mode, an adapter: the core imports none).
After the last target is reached the pull stays on it (the arm holds the goal
while obstacles keep moving).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vfplan_pin._jit import njit
from vfplan_pin.engine.loop import Engine
from vfplan_pin.engine.references import Command, TargetSequence
from vfplan_pin.engine.result import Target
from vfplan_pin.errors import ConfigError
from vfplan_pin.forces.arguments import number, vector

__all__ = ["OnlineStepper", "CycleCost", "COST_PARTS", "HaltGuard"]

#: The parts of a cycle's cost, in order (seconds each): moving the scene (and the ghosts of a look-ahead);
#: the stepper's kinematics, distances, forces and eq (15) dynamics; the command filter; HaltGuard; the
#: safety layer (its kinematics, rows and QP); the other arms' capsules (several arms); and the rest of
#: the cycle's wall time (the loop's own bookkeeping), so that the parts add up to the cycle.
COST_PARTS = ("scene", "kinematics", "distances", "forces", "dynamics", "filter", "guard", "safety", "arms",
              "other")


@dataclass
class CycleCost:
    """Wall time of one cycle's stepper parts [s] (the loop measures the other parts of :data:`COST_PARTS`)."""

    kinematics: float = 0.0
    distances: float = 0.0
    forces: float = 0.0
    dynamics: float = 0.0


class HaltGuard:
    """MoveIt Servo's collision check, against the static scene and the arm itself: slow down, then halt.

    The field has no term for the arm's own links, and a cover resting on the
    bench it is mounted on holds it off only as far as D_min.  Each cycle this
    guard asks the exact checker (boolean, Coal's security margin, self-collision
    included; moving obstacles left to the field) whether the state the desired
    velocity reaches in ``lookahead_s`` comes within ``margin_m`` of anything, and
    scales the velocity by the largest of 1, 1/2, 1/4 that does not (0 when none
    does).  A state already within the margin may move, as long as the state ahead
    does not touch (the field is pushing it out).

    Args:
        checker: The arm against the static obstacles, self-collision included.
        lookahead_s: How far ahead the desired velocity is followed [s].
        margin_m: The clearance to keep [m].
    """

    FRACTIONS = (1.0, 0.5, 0.25)

    def __init__(self, checker, lookahead_s: float = 0.3, margin_m: float = 0.01):
        self.checker = checker
        self.lookahead = number(lookahead_s, "HaltGuard.lookahead_s", "a finite time >= 0 [s]", low=0.0)
        self.margin = number(margin_m, "HaltGuard.margin_m", "a finite distance >= 0 [m]", low=0.0)
        self.halts = 0
        self.slowdowns = 0
        self._n = checker.robot.nq

    def scale(self, q: np.ndarray, qd: np.ndarray) -> float:
        """The factor [0, 1] for the desired joint velocity ``qd`` [rad/s] at ``q`` [rad].

        Raises :class:`ConfigError` unless ``q`` and ``qd`` are ``nq`` finite values.
        """
        q = vector(q, self._n, "HaltGuard.scale.q", "finite joint positions [rad], one per joint")
        qd = vector(qd, self._n, "HaltGuard.scale.qd", "finite joint velocities [rad/s], one per joint")
        ch, m = self.checker, self.margin
        if not ch.in_collision(q + self.lookahead * qd, margin=m):
            return 1.0
        if ch.in_collision(q, margin=m):  # already within the margin: it may move, but not into contact
            if not ch.in_collision(q + self.lookahead * qd):
                return 1.0
            m = 0.0
        for f in self.FRACTIONS[1:]:
            if not ch.in_collision(q + (f * self.lookahead) * qd, margin=m):
                self.slowdowns += 1
                return f
        self.halts += 1
        return 0.0


class OnlineStepper:
    """One virtual-force step per control cycle for one arm (see the module docstring).

    Args:
        engine: The arm's engine (its field may use relative velocities).
        start: The arm's start configuration [rad] (the springs' rest, eq (15)).
        targets: End-effector targets, in order.
        period_s: The control period T [s].
        velocity_limit, acceleration_limit: Per joint [rad/s], [rad/s^2] (the braking rule).
        velocity_margin: The fraction of the velocity limit ``qd*`` may use (the filter's headroom).
        joint_push_n_m: The joint-limit push at the limit [N m] (:func:`joint_push`; 0: none, the paper).
        joint_push_band_rad: Where it acts, from each limit [rad].

    Raises:
        ConfigError: a period or limit that is not finite and > 0, a margin outside (0, 1], a
            ``start`` that is not ``nq`` finite values, or no targets.
    """

    def __init__(self, engine: Engine, start: np.ndarray, targets: Sequence[Target], period_s: float,
                 velocity_limit: np.ndarray, acceleration_limit: np.ndarray, velocity_margin: float = 0.95, *,
                 joint_push_n_m: float = 0.0, joint_push_band_rad: float = 0.3):
        key, n = "OnlineStepper", engine.robot.nq
        self.joint_push_n_m = number(joint_push_n_m, f"{key}.joint_push_n_m", "a torque >= 0 [N m]", low=0.0)
        self.joint_push_band_rad = number(joint_push_band_rad, f"{key}.joint_push_band_rad", "a band > 0 [rad]",
                                          low=0.0, low_open=True)
        self.period = number(period_s, f"{key}.period_s", "a finite period > 0 [s]", low=0.0, low_open=True)
        margin = number(velocity_margin, f"{key}.velocity_margin", "a fraction in (0, 1]", low=0.0, high=1.0,
                        low_open=True)
        vlim = vector(velocity_limit, n, f"{key}.velocity_limit", f"{n} finite joint speed limits > 0 [rad/s]")
        alim = vector(acceleration_limit, n, f"{key}.acceleration_limit",
                      f"{n} finite joint acceleration limits > 0 [rad/s^2]")
        for name, lim in (("velocity_limit", vlim), ("acceleration_limit", alim)):
            if not np.all(lim > 0):
                raise ConfigError(f"{key}.{name}", f"{n} finite limits > 0", lim.tolist())
        if not len(targets):
            raise ConfigError(f"{key}.targets", "one target or more", 0)
        self.engine = engine
        self.robot = engine.robot
        self._n = n
        self.vlim = vlim * margin
        self.alim = alim.copy()
        self._lower = np.ascontiguousarray(self.robot.lower, dtype=float)
        self._upper = np.ascontiguousarray(self.robot.upper, dtype=float)
        self.dyn = engine.dynamics(start)
        self._push_weight = np.ones(n)  # the push's projection: unweighted (see joint_push)
        self.reference = TargetSequence(targets, None, self.dyn.stiffness.copy(), self.dyn.inertia.copy())
        self.final_goal = np.asarray(targets[-1].position, float)
        self.reached = False
        self.data = engine.robot.model.createData()
        self.cost = CycleCost()
        field = engine.assembly.field
        self._proximity = getattr(field, "proximity", None)

    def retarget(self, targets: Sequence[Target], rests: Sequence[np.ndarray]) -> None:
        """Drive through ``targets`` from now on, the springs at ``rests[i]`` while heading for target i.

        The hybrid's reading of intermediate goals; the last target should be the goal.

        Raises :class:`ConfigError` for no targets, or rests that are not one per target.
        """
        self.reference = TargetSequence(targets, rests, self.dyn.stiffness.copy(), self.dyn.inertia.copy())
        self.dyn.set_rest(rests[0])
        self.final_goal = np.asarray(targets[-1].position, float)
        self.reached = False

    def warm_up(self, q: np.ndarray) -> None:
        """One force evaluation at ``q`` at rest, with no effect on the run (compiles the kernels first)."""
        state = self.engine.kinematics.state(self.data, q, np.zeros(self.robot.nq))
        self.engine.assembly.step(state, self.final_goal, True)

    def step(self, k: int, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Cycle ``k``: the desired joint velocity ``qd*`` [rad/s] at the measured state (q [rad], qd [rad/s]).

        Fills :attr:`cost` (kinematics, distances, forces, dynamics) and sets
        ``reached`` once the last target has been reached (it stays set).

        Raises:
            ConfigError: ``q`` or ``qd`` not ``nq`` finite values (a measured state is checked every
                cycle: about 2 us of the cycle).
        """
        clock = time.perf_counter
        eng = self.engine
        c = self.cost
        t0 = clock()
        q = vector(q, self._n, "OnlineStepper.step.q", "finite measured joint positions [rad], one per joint")
        qd = vector(qd, self._n, "OnlineStepper.step.qd", "finite measured joint velocities [rad/s], one per joint")
        state = eng.kinematics._state(self.data, q, qd)
        t1 = clock()
        cmd: Command | None
        if self.reached:
            cmd = None
        else:
            cmd = self.reference.command(k, q, state)
            if cmd is not None:
                if cmd.rest is not None:
                    self.dyn.set_rest(cmd.rest)
                if cmd.stiffness is not None:
                    self.dyn.set_stiffness(cmd.stiffness)
            else:
                self.reached = True
        target = self.final_goal if cmd is None else cmd.target
        prox = self._proximity
        d0 = prox.seconds if prox is not None else 0.0
        step = eng.assembly._step(state, target, True)
        t2 = clock()
        dist = (prox.seconds - d0) if prox is not None else 0.0
        v = qd * (self.period / self.dyn.dt)  # the arm's velocity, in eq (15)'s pseudo-time
        tau = step.tau
        qc = np.ascontiguousarray(q)
        if self.joint_push_n_m > 0.0:
            joint_push(qc, self._lower, self._upper, self.joint_push_band_rad,
                       self.joint_push_n_m, state.J, eng.kinematics.support, self.robot.ee_joint, state.ee,
                       self._push_weight, tau)
        q1, _ = self.dyn._step(q, v, tau)
        qd_des = np.empty(self._n)
        _command(qc, q1, self.period, self.vlim, self._lower, self._upper, self.alim, qd_des)
        t3 = clock()
        c.kinematics = t1 - t0
        c.distances = dist
        c.forces = (t2 - t1) - dist
        c.dynamics = t3 - t2
        return qd_des



@njit(warm="(f8[::1], f8[::1], f8, f8[::1], f8[::1], f8[::1], f8[::1], f8[::1])")
def _command(q, q1, period, vlim, lower, upper, alim, out):
    """The cycle's desired joint velocity from eq (15)'s step ``q -> q1`` [rad], into ``out`` [rad/s].

    ``(q1 - q) / T``, scaled down uniformly (the step's direction kept) so that no joint exceeds
    ``vlim``; then each joint braked before its limit: ``|qd_i| <= sqrt(2 a_i d_i)``, ``d_i`` [rad]
    the room left towards its motion (0 beyond the limit).
    """
    n = q.shape[0]
    peak = 0.0
    for i in range(n):
        out[i] = (q1[i] - q[i]) / period
        r = abs(out[i]) / vlim[i]
        if r > peak:
            peak = r
    if peak > 1.0:
        for i in range(n):
            out[i] /= peak
    for i in range(n):
        room = upper[i] - q[i] if out[i] > 0 else q[i] - lower[i]
        cap = math.sqrt(2.0 * alim[i] * max(room, 0.0))
        x = out[i]
        if x < -cap:
            x = -cap
        if x > cap:
            x = cap
        out[i] = x


@njit(warm="(f8[::1], f8[::1], f8[::1], f8, f8, f8[::1, :], i1[:, ::1], i8, f8[::1], f8[::1], f8[::1])")
def joint_push(q, lower, upper, band, k, J, support, ee_joint, ee, w, tau):
    """Add to ``tau`` [N m] a push of the joints near their position limits, in the end effector's null space.

    The push: ``t0_i = k (band - d_i) / band`` [N m] away from a limit ``d_i < band`` [rad] from
    joint i (both sides when the range is narrower than two bands), 0 elsewhere.  Projected into the
    null space of the end effector's position Jacobian ``J_p`` (3, nv) under the weight
    ``W = diag(w)``::

        tau += t0 - J_p^T (J_p W J_p^T + eps I)^{-1} J_p W t0,     so  J_p W (tau_added) = 0 (up to eps)

    (the joint-range criterion of Liegeois 1977, as a torque projected as in Khatib 1987).  With
    ``W`` eq (15)'s inverse inertia the projection is dynamically consistent (the end effector feels
    nothing of the push to first order); the stepper passes ``w = 1`` (the plain pseudo-inverse, so
    the end effector feels a little of it), which freed 4 of 6 pinned Panda runs against 3 with the
    inertia weight (README, "Moving obstacles").  ``J`` is the world-frame joint Jacobian (6, nv),
    ``support`` the bodies' support matrix, ``ee`` the end effector's world position [m] carried by
    joint ``ee_joint``.
    """
    n = q.shape[0]
    t0 = np.zeros(n)
    any_push = False
    for i in range(n):
        dlo = q[i] - lower[i]
        dhi = upper[i] - q[i]
        if dlo < band:
            t0[i] += k * (band - dlo) / band
            any_push = True
        if dhi < band:
            t0[i] -= k * (band - dhi) / band
            any_push = True
    if not any_push:
        return
    Jp = np.zeros((3, n))
    px, py, pz = ee[0], ee[1], ee[2]
    for i in range(n):
        if support[ee_joint, i] == 0:
            continue
        wx, wy, wz = J[3, i], J[4, i], J[5, i]
        Jp[0, i] = J[0, i] + wy * pz - wz * py
        Jp[1, i] = J[1, i] + wz * px - wx * pz
        Jp[2, i] = J[2, i] + wx * py - wy * px
    A = np.zeros((3, 3))
    b = np.zeros(3)
    for r in range(3):
        for c in range(3):
            s = 0.0
            for i in range(n):
                s += Jp[r, i] * w[i] * Jp[c, i]
            A[r, c] = s
        s = 0.0
        for i in range(n):
            s += Jp[r, i] * w[i] * t0[i]
        b[r] = s
    eps = 1e-9 * (A[0, 0] + A[1, 1] + A[2, 2]) + 1e-12
    for r in range(3):
        A[r, r] += eps
    y = np.linalg.solve(A, b)
    for i in range(n):
        tau[i] += t0[i] - (Jp[0, i] * y[0] + Jp[1, i] * y[1] + Jp[2, i] * y[2])
