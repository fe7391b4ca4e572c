"""The per-joint limits a timed trajectory keeps: :class:`TimingLimits` (velocity, acceleration, jerk).

From a robot (:meth:`TimingLimits.for_robot`: the URDF's velocity limits, the robot file's
acceleration and jerk limits or the fallbacks below), scaled like MoveIt's scaling factors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vfplan_pin.errors import ConfigError

__all__ = ["TimingLimits", "FALLBACK_ACCELERATION_TIME_S", "FALLBACK_JERK_TIME_S"]

#: Fallback when a robot file has no ``acceleration_limits``: a joint reaches its
#: full URDF speed in this time, i.e. acceleration = velocity / 0.2 s.  Arms of
#: the Denso / UR / Panda class do it in 0.1-0.3 s at their hardware limits
#: (Panda: 0.15-0.29 s from Franka's published velocity and acceleration
#: limits); 0.2 s is within that range, and a robot file should override it
#: with the vendor's figure where one exists.
FALLBACK_ACCELERATION_TIME_S = 0.2
#: Fallback when a robot file has no ``jerk_limits``: the acceleration ramps to
#: its limit in this time, i.e. jerk = acceleration / 0.05 s.  A jerk-limited
#: ramp of length T acts on the acceleration like a moving average of length T,
#: whose first spectral zero is at 1/T = 20 Hz, around the first structural
#: mode of arms of this size, so the motion does not excite it; Franka's
#: published jerk limits (2 ms ramps) are protective bounds, not a target.
FALLBACK_JERK_TIME_S = 0.05


def _positive_tuple(name: str, values) -> tuple[float, ...]:
    try:
        t = tuple(float(x) for x in np.asarray(values, dtype=float).reshape(-1))
    except (TypeError, ValueError):
        raise ConfigError(f"TimingLimits.{name}", "a sequence of numbers", values) from None
    if not t:
        raise ConfigError(f"TimingLimits.{name}", "at least one joint", values)
    for i, x in enumerate(t):
        if not (math.isfinite(x) and x > 0.0):
            raise ConfigError(f"TimingLimits.{name}[{i}]", "a finite number > 0", x)
    return t


def _scale(name: str, s: float) -> float:
    s = float(s)
    if not (math.isfinite(s) and 0.0 < s <= 1.0):
        raise ConfigError(name, "a number in (0, 1]", s)
    return s


@dataclass(frozen=True, kw_only=True)
class TimingLimits:
    """Per-joint limits a timed trajectory must respect.

    Attributes:
        velocity: Maximum |joint speed| per joint [rad/s].
        acceleration: Maximum |joint acceleration| per joint [rad/s^2].
        jerk: Maximum |joint jerk| per joint [rad/s^3].
        source: Where each came from (for reports).
    """

    velocity: tuple[float, ...]
    acceleration: tuple[float, ...]
    jerk: tuple[float, ...]
    source: str = "explicit"

    def __post_init__(self) -> None:
        v = _positive_tuple("velocity", self.velocity)
        a = _positive_tuple("acceleration", self.acceleration)
        j = _positive_tuple("jerk", self.jerk)
        if not len(v) == len(a) == len(j):
            raise ConfigError("TimingLimits", "one velocity, acceleration and jerk value per joint each",
                              f"{len(v)}, {len(a)} and {len(j)} values")
        object.__setattr__(self, "velocity", v)
        object.__setattr__(self, "acceleration", a)
        object.__setattr__(self, "jerk", j)

    @property
    def nq(self) -> int:
        """Number of joints."""
        return len(self.velocity)

    def scaled(self, velocity_scale: float = 1.0, acceleration_scale: float = 1.0) -> TimingLimits:
        """These limits scaled like MoveIt's velocity and acceleration scaling factors.

        As ``max_velocity_scaling_factor`` and ``max_acceleration_scaling_factor`` (both in (0, 1]); jerk
        is scaled by the acceleration factor, so the jerk ramps keep their duration.
        """
        vs = _scale("velocity_scale", velocity_scale)
        acs = _scale("acceleration_scale", acceleration_scale)
        src = self.source
        if vs != 1.0 or acs != 1.0:
            src += f"; scaled: velocity x{vs:g}, acceleration and jerk x{acs:g}"
        return TimingLimits(velocity=tuple(x * vs for x in self.velocity),
                            acceleration=tuple(x * acs for x in self.acceleration),
                            jerk=tuple(x * acs for x in self.jerk), source=src)

    @classmethod
    def for_robot(cls, robot, velocity_scale: float = 1.0, acceleration_scale: float = 1.0) -> TimingLimits:
        """The limits of a :class:`~vfplan_pin.model.robot.Robot`.

        Velocity from the URDF (``robot.velocity_limit``); acceleration and
        jerk from the robot file (``acceleration_limits``, ``jerk_limits``),
        or where it has none: acceleration = velocity /
        :data:`FALLBACK_ACCELERATION_TIME_S`, jerk = acceleration /
        :data:`FALLBACK_JERK_TIME_S`.  Then scaled (see :meth:`scaled`).

        Raises:
            ConfigError: a URDF velocity limit is zero or missing, or a scale is
                outside (0, 1] (a ``ValueError``).
        """
        v = np.asarray(robot.velocity_limit, dtype=float)
        if v.size == 0 or not np.all(np.isfinite(v) & (v > 0)):
            raise ConfigError("TimingLimits.for_robot", f"a positive URDF velocity limit for every joint of "
                              f"{robot.name}", v.tolist())
        src = ["velocity: URDF"]
        a = robot.extra.get("acceleration_limits")
        if a is None:
            a = v / FALLBACK_ACCELERATION_TIME_S
            src.append(f"acceleration: velocity / {FALLBACK_ACCELERATION_TIME_S:g} s (fallback)")
        else:
            src.append("acceleration: robot file")
        a = np.asarray(a, dtype=float)
        j = robot.extra.get("jerk_limits")
        if j is None:
            j = a / FALLBACK_JERK_TIME_S
            src.append(f"jerk: acceleration / {FALLBACK_JERK_TIME_S:g} s (fallback)")
        else:
            src.append("jerk: robot file")
        base = cls(velocity=tuple(v), acceleration=tuple(a), jerk=tuple(np.asarray(j, dtype=float)),
                   source="; ".join(src))
        return base.scaled(velocity_scale, acceleration_scale)
