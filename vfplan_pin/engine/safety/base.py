"""The safety layer's contract: each member yields rows ``G qd <= h`` for one control cycle.

Constraints are a family (as mink's ``Limit``): a member has one method,
``compute_qp_inequalities(cycle, dt) -> Constraint(G, h)``, and one assembler
(:class:`~vfplan_pin.engine.safety.layer.SafetyLayer`) stacks the rows of every
member and hands them to one small QP.  What every member needs of the cycle,
the arm's commanded state, its kinematics and how far it would travel while
braking, is computed once per cycle in :class:`SafetyCycle`.

Conventions: ``qd`` is the joint velocity [rad/s] Ruckig is asked for this cycle;
``J`` is Pinocchio's world-frame joint Jacobian ``data.J`` (6, nv), linear part
first, so the velocity of a world point p carried by body b is
``sum_{i in support(b)} (J_lin[:, i] + J_ang[:, i] x p) qd_i``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import coal
import numpy as np
import pinocchio as pin

from vfplan_pin._jit import njit
from vfplan_pin.engine.safety import braking
from vfplan_pin.engine.safety.sphere_bounds import SphereBounds
from vfplan_pin.errors import ConfigError
from vfplan_pin.forces.base import support_matrix
from vfplan_pin.model.collision import geometry_reach
from vfplan_pin.model.robot import Robot

__all__ = ["Constraint", "SafetyLimit", "SafetyCycle", "DamperParams", "geometry_levers", "pair_levers"]


class Constraint(NamedTuple):
    """Rows ``G qd <= h`` of one member for one cycle.

    Attributes:
        G: (m, nv) [m/rad] or [-].
        h: (m,) [m/s] or [rad/s].
    """

    G: np.ndarray
    h: np.ndarray

    @staticmethod
    def empty(nv: int) -> Constraint:
        """No rows, over ``nv`` joint velocities."""
        return Constraint(np.zeros((0, nv)), np.zeros(0))


class SafetyLimit(Protocol):
    """A member of the safety layer (mink's ``Limit``): rows for one cycle.

    Attributes:
        name: For the layer's statistics (rows per member, unsatisfiable rows).
        soft: Whether the layer may pay for violating these rows when the rows of all members
            conflict (the dampers; joint limits are hard). Optional: ``False`` when absent.
    """

    name: str

    def compute_qp_inequalities(self, cycle: SafetyCycle, dt: float) -> Constraint:
        """The rows ``G qd <= h`` this member asks of the joint velocity ``qd`` [rad/s] for this cycle.

        Args:
            cycle: The arm's state and kinematics this cycle (updated by the layer first).
            dt: The control period [s].
        """
        ...


def _number(owner: str, name: str, v: object, lo: float, lo_open: bool = False) -> float:
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(float(v))
    ok = ok and (float(v) > lo if lo_open else float(v) >= lo)  # type: ignore[arg-type]
    if not ok:
        raise ConfigError(f"{owner}.{name}", f"a finite number {'>' if lo_open else '>='} {lo:g}", v)
    return float(v)  # type: ignore[arg-type]


@dataclass(frozen=True, kw_only=True)
class DamperParams:
    """A velocity damper's constants (Faverjon and Tournassoud 1987; NEO's obstacle constraint).

    ``d_dot >= -xi (d - d_s - m) / (d_i - d_s)`` for every pair closer than ``d_i + m``, where
    ``m`` is the pair's stopping margin this cycle (see :mod:`~vfplan_pin.engine.safety.braking`).

    Attributes:
        di: Influence distance d_i [m].
        ds: Stopping distance d_s [m] (the clearance kept, before the margin).
        xi: Gain xi [m/s]: the approach speed allowed at d = d_i.
        max_margin: Cap on the margin's catch-up distance [m] (the gap an obstacle closing in gains
            while the point speeds up; a point the joints can hardly move along the normal would need
            an unbounded one; capped rows are counted).
        max_brake_margin: Cap on the margin's braking travel [m] (the arm's own momentum: a fast arm
            needs it, so that the damper starts slowing it down far enough out).
        brake: Add the stopping margin (False: the plain damper, as NEO's integrated velocities).
        curvature: The share of the braking travel's second-order remainder bound kept in the margin
            (:func:`~vfplan_pin.engine.safety.braking.approach_travel`; 1: the sound bound on the
            witness point's travel, which grows with the square of the joints' braking travel and
            at speed asks every row near the bench to retreat; 0: first order, the default).
    """

    di: float = 0.3
    ds: float = 0.05
    xi: float = 1.0
    max_margin: float = 0.3
    brake: bool = True
    curvature: float = 0.0
    max_brake_margin: float = 1.0

    def __post_init__(self) -> None:
        ds = _number("DamperParams", "ds", self.ds, 0.0)
        di = _number("DamperParams", "di", self.di, 0.0, lo_open=True)
        if not di > ds:
            raise ConfigError("DamperParams.di", f"an influence distance > ds = {ds:g} m", di)
        _number("DamperParams", "xi", self.xi, 0.0, lo_open=True)
        _number("DamperParams", "max_margin", self.max_margin, 0.0)
        _number("DamperParams", "curvature", self.curvature, 0.0)
        _number("DamperParams", "max_brake_margin", self.max_brake_margin, 0.0)
        object.__setattr__(self, "ds", ds)
        object.__setattr__(self, "di", di)
        object.__setattr__(self, "xi", float(self.xi))
        object.__setattr__(self, "max_margin", float(self.max_margin))
        object.__setattr__(self, "curvature", float(self.curvature))
        object.__setattr__(self, "max_brake_margin", float(self.max_brake_margin))


@njit
def _bounds(qd, lo, hi):
    """``(sum_i max(-lo_i, hi_i), sum_i |qd_i|)``: the braking extent [rad] and the joints' speed sum [rad/s]."""
    e = 0.0
    s = 0.0
    for i in range(qd.shape[0]):
        e += max(-lo[i], hi[i])
        s += abs(qd[i])
    return e, s


def geometry_levers(robot: Robot, reach: np.ndarray | None = None) -> np.ndarray:
    """Per collision geometry: a bound on its distance from any joint origin that moves it [m].

    ``reach``: the robot's :func:`~vfplan_pin.model.collision.geometry_reach`, when the caller has it.

    The largest of its :func:`~vfplan_pin.model.collision.geometry_reach` over the joints (the
    chain of joint offsets from that joint down to the geometry's, plus the farthest reach of its
    local box from its own joint): no configuration puts a point of the geometry further from the
    joint (the lever ``rho`` of the braking remainder).  (Until 2026-12-22 the box's offset from
    the geometry's origin was left out: 0.29 m instead of 0.50 m for the UR5's upper arm.)
    """
    return (geometry_reach(robot) if reach is None else reach).max(axis=1, initial=0.0)


def pair_levers(reach: np.ndarray, a: int, b: int | None = None) -> np.ndarray:
    """(nv,) a bound on ``|n^T (J_a - J_b)_i|`` [m/rad] for geometry ``a`` against ``b`` (or a side of its own).

    ``reach`` is the robot's :func:`~vfplan_pin.model.collision.geometry_reach`.  The rate, per joint
    velocity, at which joint i can change the distance of a pair: geometry a's reach against anything
    that joint does not carry with it.  A joint that carries both geometries of a self pair moves them
    rigidly, so their distance keeps (0); one that carries only one of them, that one's reach.
    """
    if b is None:
        return reach[a].copy()
    ra, rb = reach[a], reach[b]
    return np.where((ra > 0.0) & (rb > 0.0), 0.0, ra + rb)


class SafetyCycle:
    """One cycle of one arm, computed once and shared by every member.

    Owns its Pinocchio ``Data`` and ``GeometryData`` (the Model/Data split) and one Coal
    transform per collision geometry (set lazily, once per cycle, by :meth:`transform`).

    Args:
        robot: The arm.
        velocity_limit, acceleration_limit, jerk_limit: Per joint [rad/s], [rad/s^2], [rad/s^3]:
            the limits the command filter keeps (Ruckig's).
        period_s: The control period [s].
        latency_s: How long a new command takes to act [s] (default one control period).
        sphere_bounds: Place the links' outer spheres each cycle, so that the dampers ask Coal only
            about the pairs the spheres cannot prove out of reach
            (:mod:`~vfplan_pin.engine.safety.sphere_bounds`; the same rows).

    Attributes:
        q, qd, qdd: The commanded state of this cycle [rad, rad/s, rad/s^2].
        t: Its time [s].
        data: ``computeJointJacobians`` done at ``q`` (so ``data.oMi`` too); ``J`` is ``data.J``.
        gdata: Geometry placements at ``q`` (updated when :meth:`transform` is first asked).
        lim: (5, nv): rows ``lo``, ``hi``, ``vlim``, ``alim``, ``jlim`` (views of it are attributes too).
        lo, hi, t_stop: Per joint, the extremes of its displacement [rad] while it brakes to rest from
            (qd, qdd) after the latency, and the time that takes [s]
            (:func:`~vfplan_pin.engine.safety.braking.braking_extremes`).
        extent: ``sum_i max(-lo_i, hi_i)`` [rad].
        qd_sum: ``sum_i |qd_i|`` [rad/s]; with ``a_sum`` (``sum_i a_i``), :meth:`speed_bound`.
        support: (njoints, nv) 0/1: the joints that move each body.
        levers: Per collision geometry, :func:`geometry_levers` [m].
        spheres: The links' outer spheres at ``q`` (``None``: off, or not supported for this robot).
    """

    def __init__(self, robot: Robot, velocity_limit: np.ndarray, acceleration_limit: np.ndarray,
                 jerk_limit: np.ndarray, period_s: float, latency_s: float | None = None,
                 sphere_bounds: bool = True):
        self.robot = robot
        self.model = robot.model
        nv = robot.model.nv
        # rows: the braking extremes lo, hi [rad], then the velocity, acceleration and jerk limits
        self.lim = np.zeros((5, nv))
        self.lim[2] = self._limits("velocity_limit", velocity_limit, nv)
        self.lim[3] = self._limits("acceleration_limit", acceleration_limit, nv)
        self.lim[4] = self._limits("jerk_limit", jerk_limit, nv)
        self.lo, self.hi, self.vlim, self.alim, self.jlim = self.lim
        self.period = _number("SafetyCycle", "period_s", period_s, 0.0, lo_open=True)
        self.latency = self.period if latency_s is None else _number("SafetyCycle", "latency_s", latency_s, 0.0)
        self.data = robot.model.createData()
        self.gdata = pin.GeometryData(robot.collision_model)
        self.support = support_matrix(robot.model)
        geoms = robot.collision_model.geometryObjects
        self.geometry_joint = np.array([int(g.parentJoint) for g in geoms], dtype=np.int64)
        self.levers = geometry_levers(robot)
        self._tf = [coal.Transform3s() for _ in geoms]
        self._placed = np.zeros(len(geoms), dtype=bool)
        self.q = np.zeros(nv)
        self.qd = np.zeros(nv)
        self.qdd = np.zeros(nv)
        self.t = 0.0
        self.t_stop = np.zeros(nv)
        self.extent = 0.0
        self.qd_sum = 0.0
        self.a_sum = float(np.sum(self.alim))
        self.J = self.data.J
        self._geometry_placed = False
        self.spheres: SphereBounds | None = None
        if sphere_bounds:
            sb = SphereBounds(robot)
            self.spheres = sb if sb.supported else None

    @staticmethod
    def _limits(name: str, v: np.ndarray, nv: int) -> np.ndarray:
        a = np.asarray(v, float).reshape(-1)
        if a.shape != (nv,) or not np.all(np.isfinite(a) & (a > 0)):
            raise ConfigError(f"SafetyCycle.{name}", f"{nv} positive finite limits", a.tolist())
        return a

    def update(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, t: float = 0.0) -> None:
        """Kinematics, geometry placements and the braking extremes at the commanded state."""
        self.q[:] = q
        self.qd[:] = qd
        self.qdd[:] = qdd
        self.t = float(t)
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, self.q)
        self.J = data.J
        self._placed[:] = False
        self._geometry_placed = False
        braking.braking_extremes(self.qd, self.qdd, self.alim, self.jlim, self.latency, self.lo, self.hi,
                                 self.t_stop)
        self.extent, self.qd_sum = _bounds(self.qd, self.lo, self.hi)
        if self.spheres is not None:
            self.spheres.update(self.q)

    def transform(self, k: int) -> coal.Transform3s:
        """The Coal transform of collision geometry ``k`` at ``q`` (this cycle's, set on first use)."""
        tf = self._tf[k]
        if not self._placed[k]:
            if not self._geometry_placed:
                pin.updateGeometryPlacements(self.model, self.data, self.robot.collision_model, self.gdata)
                self._geometry_placed = True
            M = self.gdata.oMg[k]
            tf.setRotation(M.rotation)
            tf.setTranslation(M.translation)
            self._placed[k] = True
        return tf

    def speed_bound(self, elapsed: float) -> float:
        """Bound ``sum_i |qd_i|`` [rad/s] over the last ``elapsed`` seconds [s].

        A joint velocity changes by at most ``a_i elapsed`` in them, so a point of geometry k has
        moved by at most ``levers[k] * speed_bound * elapsed`` [m].
        """
        return self.qd_sum + self.a_sum * elapsed

    def sweep_bound(self, k: int) -> float:
        """A bound on how far any point of geometry ``k`` moves while the arm brakes [m] (no direction)."""
        rho = float(self.levers[k])
        return rho * self.extent + rho * self.extent * self.extent
