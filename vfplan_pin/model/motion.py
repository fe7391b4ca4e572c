"""Prescribed motions of obstacles: where a moving obstacle is at time t, and how fast it moves.

One family, one contract (:class:`Motion`): a motion is a rigid *displacement* of
the obstacle from its declared pose (the scenario's ``position`` and
``orientation``), in the world frame::

    p(t) = p0 + d(t)          R(t) = dR(t) @ R0

where ``(p0, R0)`` is the declared pose and ``(d(t), dR(t))`` the motion's
displacement.  Rotations turn the obstacle about its own centre (the origin of
its local frame), so the twist of that centre does not depend on the declared
pose.  Times are seconds from the start of the motion (``t >= 0``).

Three kinds, as a scenario's ``motion:`` block names them:

* :class:`LinearMotion` (``linear``): constant linear and angular velocity.
* :class:`WaypointMotion` (``waypoints``): piecewise-linear positions and
  slerped orientations through timed waypoints, held at the ends or looped.
* :class:`SinusoidMotion` (``sinusoid``): ``d(t) = A sin(2 pi (t + phase) / T)``.

Quaternions are ``[x, y, z, w]``, as everywhere in the scenario files.

Every motion is checked when it is made against the bounds the judge of
``vfplan run`` relies on (:meth:`Motion.peak_speeds`): the peak linear speed
of its centre at most :data:`MAX_SPEED_M_S`, its peak angular speed at most
:data:`MAX_ANGULAR_SPEED_RAD_S`, a sinusoid's period at least
:data:`MIN_PERIOD_S` (:data:`CHECK_SAMPLES_PER_PERIOD` samples of the judge at
its default rate :data:`REFERENCE_CHECK_RATE_HZ`), and waypoints at least
:data:`MIN_WAYPOINT_INTERVAL_S` apart.
"""

from __future__ import annotations

import functools
import math
import numbers
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
import pinocchio as pin

from vfplan_pin.errors import ConfigError

__all__ = ["Motion", "LinearMotion", "WaypointMotion", "SinusoidMotion", "MOTION_TYPES", "MAX_MOTION_TIME_S",
           "MAX_SPEED_M_S", "MAX_ANGULAR_SPEED_RAD_S", "CHECK_SAMPLES_PER_PERIOD", "REFERENCE_CHECK_RATE_HZ",
           "MIN_PERIOD_S", "MIN_WAYPOINT_INTERVAL_S"]

#: Largest time accepted in a motion (waypoint times, a period, a phase) [s]: about 11.6 days.
MAX_MOTION_TIME_S = 1.0e6
#: Largest peak speed of a motion's centre [m/s] (scenarios/README.md: speeds within +-100).
MAX_SPEED_M_S = 100.0
#: Largest peak angular speed of a motion [rad/s].
MAX_ANGULAR_SPEED_RAD_S = 100.0
#: A sinusoid's period is at least this many samples of the space-time check ...
CHECK_SAMPLES_PER_PERIOD = 8
#: ... at its default rate [Hz] (``OnlineOptions.check_rate_hz``; ``vfplan run`` checks the rate it is given).
REFERENCE_CHECK_RATE_HZ = 1000.0
#: Shortest sinusoid period accepted [s]: 8 ms.
MIN_PERIOD_S = CHECK_SAMPLES_PER_PERIOD / REFERENCE_CHECK_RATE_HZ
#: Shortest time between two waypoints [s] (1 us: times closer than that are a typing error).
MIN_WAYPOINT_INTERVAL_S = 1e-6
#: Tolerance of the closure check of a looped waypoint path [m, and |quaternion dot| to 1].
_CLOSURE_TOL = 1e-9

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


def _real(v: object) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(float(v))


def _vec(key: str, v: object, n: int) -> tuple[float, ...]:
    """``v`` as ``n`` finite floats, or a ConfigError naming ``key``."""
    if not (isinstance(v, Sequence | np.ndarray) and not isinstance(v, str) and len(v) == n
            and all(_real(x) for x in v)):
        raise ConfigError(key, f"{n} finite numbers", v)
    return tuple(float(x) for x in v)


def _check_time(t: float) -> float:
    if t.__class__ is float and 0.0 <= t < math.inf:  # the loops' call (a plain float): no more to check
        return t
    if not (_real(t) and float(t) >= 0.0):
        raise ConfigError("Motion.t", "a finite time >= 0 [s] from the start of the motion", t)
    return float(t)


def _quat_matrix(q: Sequence[float]) -> np.ndarray:
    x, y, z, w = q
    return pin.Quaternion(w, x, y, z).normalized().matrix()


class Motion(ABC):
    """A prescribed rigid motion of an obstacle (the base of the family).

    Subclasses implement :meth:`displacement` and :meth:`twist`; :meth:`pose`
    applies the displacement to a declared pose.
    """

    #: The name of the kind in a scenario's ``motion.type``.
    kind: ClassVar[str]

    @abstractmethod
    def displacement(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The displacement at time ``t`` from the declared pose.

        Args:
            t: Time from the start of the motion [s], ``>= 0``.

        Returns:
            ``(d, dR)``: the translation of the centre [m, world frame], shape (3,),
            and the rotation applied on the left of the declared rotation, (3, 3).
        """

    @abstractmethod
    def twist(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The velocity at time ``t`` (the time derivative of :meth:`pose`, analytic).

        Named ``twist`` rather than ``velocity`` because :class:`LinearMotion`
        has a ``velocity`` field.  A point ``x`` of the obstacle moves at
        ``v + w x (x - p(t))``.  At a waypoint time (a corner of the path)
        the segment that starts there is used.

        Args:
            t: Time from the start of the motion [s], ``>= 0``.

        Returns:
            ``(v, w)``: linear velocity of the obstacle's centre [m/s] and
            angular velocity [rad/s], both in the world frame, shape (3,).
        """

    @abstractmethod
    def peak_speeds(self) -> tuple[float, float]:
        """Upper bounds of the motion's speeds at any time: ``(|v| [m/s], |w| [rad/s])``.

        ``|v|`` bounds the speed of the obstacle's centre, ``|w|`` its angular speed; a point
        at distance ``r`` [m] from the centre moves at most ``|v| + |w| r``.
        """

    @property
    def translates_only(self) -> bool:
        """Whether ``dR(t)`` is the identity at every time (the obstacle never turns)."""
        return False

    def translation(self, t: float) -> np.ndarray:
        """The translation ``d(t)`` of :meth:`displacement` alone [m], shape (3,)."""
        return self.displacement(t)[0]

    def pose(self, t: float, base_position: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
             base_rotation: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The obstacle's pose at time ``t``: ``(p0 + d(t), dR(t) @ R0)``.

        Args:
            t: Time from the start of the motion [s], ``>= 0``.
            base_position: The declared position ``p0`` [m].
            base_rotation: The declared rotation ``R0`` (3, 3); ``None``: identity.

        Returns:
            ``(position [m] (3,), rotation matrix (3, 3))``, world frame.
        """
        d, dr = self.displacement(t)
        p = np.asarray(base_position, dtype=float) + d
        return p, dr if base_rotation is None else dr @ np.asarray(base_rotation, dtype=float)


@dataclass(frozen=True, kw_only=True)
class LinearMotion(Motion):
    """Constant velocity: ``d(t) = v t``, ``dR(t) = exp(t [w]x)`` (about the obstacle's centre).

    Attributes:
        velocity: Linear velocity ``v`` of the centre [m/s], world frame.
        angular_velocity: Angular velocity ``w`` [rad/s], world frame.
    """

    kind: ClassVar[str] = "linear"
    velocity: Vec3
    angular_velocity: Vec3 = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        """Raises: ConfigError: a vector that is not 3 finite numbers."""
        for name in ("velocity", "angular_velocity"):
            object.__setattr__(self, name, _vec(f"LinearMotion.{name}", getattr(self, name), 3))
        _check_speeds(self, "LinearMotion.velocity", "LinearMotion.angular_velocity")

    # the vectors as arrays, made once (not dataclass fields: equality and repr stay the declared ones)
    @functools.cached_property
    def _v(self) -> np.ndarray:
        return np.array(self.velocity)

    @functools.cached_property
    def _w(self) -> np.ndarray:
        return np.array(self.angular_velocity)

    @functools.cached_property
    def _still(self) -> bool:
        return not any(self.angular_velocity)

    def peak_speeds(self) -> tuple[float, float]:
        """See :meth:`Motion.peak_speeds`."""
        return float(np.linalg.norm(self.velocity)), float(np.linalg.norm(self.angular_velocity))

    @property
    def translates_only(self) -> bool:
        """See :attr:`Motion.translates_only`: no angular velocity."""
        return self._still

    def translation(self, t: float) -> np.ndarray:
        """See :meth:`Motion.translation`."""
        return self._v * _check_time(t)

    def displacement(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """See :meth:`Motion.displacement`."""
        t = _check_time(t)
        return self._v * t, np.eye(3) if self._still else pin.exp3(self._w * t)  # exp3(0) is the identity

    def twist(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """See :meth:`Motion.twist`."""
        _check_time(t)
        return self._v.copy(), self._w.copy()


@dataclass(frozen=True, kw_only=True)
class SinusoidMotion(Motion):
    """An oscillating translation: ``d(t) = A sin(2 pi (t + phase) / T)``, no rotation.

    With ``phase = 0`` the obstacle is at its declared pose at t = 0 and moves
    towards ``+A`` first; ``phase = T / 4`` starts it at ``+A``, at rest.

    Attributes:
        amplitude: ``A`` [m], world frame (the peak displacement, each way).
        period: ``T`` [s], > 0.
        phase: Time shift [s] (not an angle).
    """

    kind: ClassVar[str] = "sinusoid"
    amplitude: Vec3
    period: float
    phase: float = 0.0

    def __post_init__(self) -> None:
        """Check the motion.

        Raises:
            ConfigError: a bad amplitude, a period not in [MIN_PERIOD_S, MAX_MOTION_TIME_S], a bad phase,
                a peak speed ``2 pi |A| / T`` above :data:`MAX_SPEED_M_S`.
        """
        object.__setattr__(self, "amplitude", _vec("SinusoidMotion.amplitude", self.amplitude, 3))
        if not (_real(self.period) and MIN_PERIOD_S <= float(self.period) <= MAX_MOTION_TIME_S):
            raise ConfigError("SinusoidMotion.period",
                              f"a period in [{MIN_PERIOD_S:g}, {MAX_MOTION_TIME_S:g}] [s] (at least "
                              f"{CHECK_SAMPLES_PER_PERIOD} samples of the {REFERENCE_CHECK_RATE_HZ:g} Hz check)",
                              self.period)
        if not (_real(self.phase) and abs(float(self.phase)) <= MAX_MOTION_TIME_S):
            raise ConfigError("SinusoidMotion.phase", f"a time within +-{MAX_MOTION_TIME_S:g} [s]", self.phase)
        object.__setattr__(self, "period", float(self.period))
        object.__setattr__(self, "phase", float(self.phase))
        _check_speeds(self, "SinusoidMotion.period", "SinusoidMotion.period")

    def peak_speeds(self) -> tuple[float, float]:
        """See :meth:`Motion.peak_speeds`."""
        return 2.0 * math.pi * float(np.linalg.norm(self.amplitude)) / self.period, 0.0

    @property
    def translates_only(self) -> bool:
        """See :attr:`Motion.translates_only`: a sinusoid never turns."""
        return True

    def _angle(self, t: float) -> float:
        return 2.0 * math.pi * (_check_time(t) + self.phase) / self.period

    def displacement(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """See :meth:`Motion.displacement`."""
        return np.asarray(self.amplitude) * math.sin(self._angle(t)), np.eye(3)

    def twist(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """See :meth:`Motion.twist`."""
        omega = 2.0 * math.pi / self.period
        return np.asarray(self.amplitude) * (omega * math.cos(self._angle(t))), np.zeros(3)


@dataclass(frozen=True, kw_only=True)
class WaypointMotion(Motion):
    """Timed waypoints: positions interpolated linearly, orientations by slerp.

    Before the first time the obstacle holds the first waypoint; after the last
    it holds the last, unless ``loop``: then the path repeats with period
    ``times[-1] - times[0]``, and must be closed (the last waypoint equal to the
    first), since an obstacle cannot jump.  Slerp takes the shorter way round
    (``q`` and ``-q`` are the same rotation): on a segment,
    ``dR(t) = exp(s log(R1 R0^T)) R0`` with ``s`` from 0 to 1, at a constant
    angular velocity ``log(R1 R0^T) / (t1 - t0)``.

    Attributes:
        times: Waypoint times [s], at least 2, ``>= 0``, strictly increasing.
        positions: Displacement of the centre at each time [m], world frame.
        orientations: Rotation at each time, quaternions ``[x, y, z, w]``
            (normalised here), applied on the left of the declared
            orientation; ``None``: no rotation.
        loop: Repeat the path instead of holding the last waypoint.
    """

    kind: ClassVar[str] = "waypoints"
    times: tuple[float, ...]
    positions: tuple[Vec3, ...]
    orientations: tuple[Quat, ...] | None = None
    loop: bool = False
    _rotations: np.ndarray = field(init=False, repr=False, compare=False)
    _logs: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        """Raises: ConfigError: times not increasing, mismatched counts, a looped path that is not closed."""
        ts = self.times
        if not (isinstance(ts, Sequence | np.ndarray) and not isinstance(ts, str) and len(ts) >= 2
                and all(_real(x) for x in ts)):
            raise ConfigError("WaypointMotion.times", "at least 2 finite times [s]", ts)
        times = tuple(float(x) for x in ts)
        if times[0] < 0.0 or times[-1] > MAX_MOTION_TIME_S:
            raise ConfigError("WaypointMotion.times", f"times in [0, {MAX_MOTION_TIME_S:g}] [s]", ts)
        for i in range(1, len(times)):
            if not times[i] > times[i - 1]:
                raise ConfigError("WaypointMotion.times", "strictly increasing times [s]",
                                  f"{times[i]:g} after {times[i - 1]:g} at index {i}")
            if not times[i] - times[i - 1] >= MIN_WAYPOINT_INTERVAL_S:
                raise ConfigError("WaypointMotion.times", f"times at least {MIN_WAYPOINT_INTERVAL_S:g} s apart",
                                  f"{times[i]:.17g} after {times[i - 1]:.17g} at index {i}")
        n = len(times)
        if not (isinstance(self.positions, Sequence | np.ndarray) and len(self.positions) == n):
            raise ConfigError("WaypointMotion.positions", f"one position per time ({n})",
                              f"{len(self.positions) if isinstance(self.positions, Sequence) else self.positions}")
        positions = tuple(_vec(f"WaypointMotion.positions[{i}]", p, 3) for i, p in enumerate(self.positions))
        quats: tuple[Quat, ...] | None = None
        if self.orientations is not None:
            if not (isinstance(self.orientations, Sequence | np.ndarray) and len(self.orientations) == n):
                raise ConfigError("WaypointMotion.orientations", f"one quaternion per time ({n})",
                                  f"{len(self.orientations) if isinstance(self.orientations, Sequence) else '?'}")
            qs: list[Quat] = []
            for i, q in enumerate(self.orientations):
                v = np.asarray(_vec(f"WaypointMotion.orientations[{i}]", q, 4))
                norm = float(np.linalg.norm(v))
                if norm < 1e-9:
                    raise ConfigError(f"WaypointMotion.orientations[{i}]", "a quaternion [x, y, z, w], not all zero",
                                      q)
                qx, qy, qz, qw = (float(x) for x in v / norm)
                qs.append((qx, qy, qz, qw))
            quats = tuple(qs)
        if not isinstance(self.loop, bool):
            raise ConfigError("WaypointMotion.loop", "true or false", self.loop)
        if self.loop:
            if not np.allclose(positions[0], positions[-1], rtol=0.0, atol=_CLOSURE_TOL):
                raise ConfigError("WaypointMotion.positions",
                                  "a closed path with loop: the last position equal to the first "
                                  "(a looped obstacle cannot jump back)", f"{positions[0]} and {positions[-1]}")
            if quats is not None and abs(float(np.dot(quats[0], quats[-1]))) < 1.0 - _CLOSURE_TOL:
                raise ConfigError("WaypointMotion.orientations",
                                  "a closed path with loop: the last orientation equal to the first", quats[-1])
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "positions", positions)
        object.__setattr__(self, "orientations", quats)
        rots = np.array([_quat_matrix(q) for q in quats]) if quats is not None else np.tile(np.eye(3), (n, 1, 1))
        logs = np.array([pin.log3(rots[i + 1] @ rots[i].T) for i in range(n - 1)])
        object.__setattr__(self, "_rotations", rots)
        object.__setattr__(self, "_logs", logs)
        _check_speeds(self, "WaypointMotion.positions", "WaypointMotion.orientations")

    def _segment_speeds(self) -> tuple[np.ndarray, np.ndarray]:
        """Each segment's speed of the centre [m/s] and angular speed [rad/s]."""
        dt = np.diff(np.asarray(self.times))
        lin = np.linalg.norm(np.diff(np.asarray(self.positions), axis=0), axis=1) / dt
        ang = np.linalg.norm(self._logs, axis=1) / dt if len(self._logs) else np.zeros(len(dt))
        return lin, ang

    def peak_speeds(self) -> tuple[float, float]:
        """See :meth:`Motion.peak_speeds`."""
        lin, ang = self._segment_speeds()
        return float(lin.max()), float(ang.max())

    @property
    def translates_only(self) -> bool:
        """See :attr:`Motion.translates_only`: no orientations given."""
        return self.orientations is None

    @property
    def duration(self) -> float:
        """``times[-1] - times[0]`` [s]: the period of a looped path."""
        return self.times[-1] - self.times[0]

    def _segment(self, t: float) -> tuple[int, float, bool]:
        """``(segment i, fraction s in [0, 1], moving)`` at time ``t``."""
        t = _check_time(t)
        t0, t1 = self.times[0], self.times[-1]
        if t <= t0:
            return 0, 0.0, t == t0  # at t0 the first segment starts: its velocity
        if t >= t1:
            if not self.loop:
                return len(self.times) - 2, 1.0, False
            t = t0 + math.fmod(t - t0, t1 - t0)
        i = int(np.searchsorted(self.times, t, side="right")) - 1
        i = min(max(i, 0), len(self.times) - 2)
        a, b = self.times[i], self.times[i + 1]
        return i, min(max((t - a) / (b - a), 0.0), 1.0), True

    def displacement(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """See :meth:`Motion.displacement`."""
        i, s, _ = self._segment(t)
        p0, p1 = np.asarray(self.positions[i]), np.asarray(self.positions[i + 1])
        return p0 + s * (p1 - p0), pin.exp3(s * self._logs[i]) @ self._rotations[i]

    def twist(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """See :meth:`Motion.twist`."""
        i, _, moving = self._segment(t)
        if not moving:
            return np.zeros(3), np.zeros(3)
        dt = self.times[i + 1] - self.times[i]
        v = (np.asarray(self.positions[i + 1]) - np.asarray(self.positions[i])) / dt
        return v, self._logs[i] / dt


def _check_speeds(m: Motion, linear_key: str, angular_key: str) -> None:
    """Refuse a motion faster than :data:`MAX_SPEED_M_S` or :data:`MAX_ANGULAR_SPEED_RAD_S` at its peak."""
    v, w = m.peak_speeds()
    where = ""
    if isinstance(m, WaypointMotion):
        lin, ang = m._segment_speeds()
        i = int(np.argmax(lin)) if v > MAX_SPEED_M_S else int(np.argmax(ang))
        where = f" (segment {i}: {m.times[i]:g} s to {m.times[i + 1]:.17g} s)"
    if not v <= MAX_SPEED_M_S:
        how = {"linear": "|velocity|", "sinusoid": "2 pi |amplitude| / period",
               "waypoints": "segment length / duration"}[m.kind]
        raise ConfigError(linear_key, f"a peak speed {how} of at most {MAX_SPEED_M_S:g} m/s",
                          f"{v:.4g} m/s{where}")
    if not w <= MAX_ANGULAR_SPEED_RAD_S:
        how = "|angular_velocity|" if m.kind == "linear" else "segment angle / duration"
        raise ConfigError(angular_key, f"a peak angular speed {how} of at most {MAX_ANGULAR_SPEED_RAD_S:g} rad/s",
                          f"{w:.4g} rad/s{where}")


#: ``motion.type`` -> its class.
MOTION_TYPES: dict[str, type[Motion]] = {
    LinearMotion.kind: LinearMotion,
    WaypointMotion.kind: WaypointMotion,
    SinusoidMotion.kind: SinusoidMotion,
}
