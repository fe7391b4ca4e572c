"""Argument checks at the public boundary of the core: shape, dtype and finiteness, once per call.

The compiled kernels (:mod:`~vfplan_pin.forces.kernels`) read their arrays without bounds
checks, so an array one value short is read past its end and gives garbage that looks finite
(uncompiled, ``VFPLAN_JIT=0``, the same call raises ``IndexError``); a NaN goes through every
equation and comes out as an all-NaN torque.  So every public function of ``forces/`` and
``engine/`` checks what it is given here, before any kernel sees it, and raises
:class:`~vfplan_pin.errors.ConfigError` naming the argument and what was expected::

    Kinematics.state.v: expected 6 finite joint velocities [rad/s], got 'shape (5,)'

**Cost.**  A check of one small array costs about 1 us, about 1 % of an iteration of the VF
loop (~100 us).  So a loop checks its inputs once, when it starts
(:meth:`~vfplan_pin.engine.loop.Engine.run`, :func:`~vfplan_pin.engine.band.refine_band`),
and then calls the unchecked twins of the public methods (``Kinematics._state``,
``ForceAssembly._step``, ``SpringDamperDynamics._step``, ``ObstacleProximity._candidates``)
at every iteration: what they get is the loop's own state, finite by construction.

:func:`check_robot` holds the rules a robot's covers and Vmax obey (eqs (10)-(11)), for robots
built through the API (a robot file is refused with the same rules by
:mod:`vfplan_pin.io.robot_file`).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Sequence

import numpy as np

from vfplan_pin.errors import ConfigError

__all__ = ["MIN_FOCAL_DISTANCE_M", "ErrorFactory", "real_array", "int_array", "vector", "point", "number", "index",
           "count", "within_limits", "LIMIT_SLACK_RAD", "check_robot"]

#: Foci closer than this [m] are one point (the robot file's rule, ``distinct foci p1 and p2``).
MIN_FOCAL_DISTANCE_M = 1e-6

#: Builds the exception of a failed check from ``(key, expected, got)`` (default :class:`ConfigError`).
ErrorFactory = Callable[[str, str, object], Exception]

_REAL_KINDS = "iuf"  # integer, unsigned, float: what a float64 array may be made from
_F64 = np.dtype(np.float64)
_SMALL = 64  # up to this many values, finiteness is checked on a Python list (~5x faster than np.isfinite)
_isfinite = math.isfinite


def _all_finite(a: np.ndarray) -> bool:
    """No NaN and no infinity in ``a``.

    Small arrays: the sum of their values is finite exactly when every value is (a NaN or an
    infinity makes it NaN or infinite), unless finite values overflow it: only then each value
    is tested.
    """
    if a.size > _SMALL:
        return bool(np.isfinite(a).all())
    values = a.ravel().tolist()
    return _isfinite(sum(values)) or all(map(_isfinite, values))


def _got(a: np.ndarray) -> object:
    """What to show of a non-finite array: its values when few, else the first bad value and where."""
    if a.size <= 8:
        return a.tolist()
    at = tuple(int(i) for i in np.argwhere(~np.isfinite(a))[0])
    return f"{a.flat[np.ravel_multi_index(at, a.shape)]} at {list(at)} of an array of shape {a.shape}"


def real_array(x: object, key: str, shape: Sequence[int | None], expected: str, *, finite: bool = True,
               error: ErrorFactory = ConfigError) -> np.ndarray:
    """``x`` as a float64 array of ``shape`` (``None``: any length on that axis).

    Returns ``x`` itself when it already is a float64 array (no copy, whatever its memory layout:
    the kernels take any); other real dtypes are converted to a new C-contiguous float64 array.
    Raises ``error(key, expected, got)`` for anything else: another shape, a non-numeric dtype
    (strings, objects, complex, bool), or, with ``finite``, a NaN or an infinity.
    """
    try:
        a = np.asarray(x)
    except (TypeError, ValueError):  # ragged nested sequences
        raise error(key, expected, f"a {type(x).__name__} numpy cannot read as an array") from None
    if a.dtype.kind not in _REAL_KINDS:
        raise error(key, expected, f"an array of {a.dtype}" if a.dtype.kind != "O" else _short(x))
    if a.ndim != len(shape) or any(n is not None and n != m for n, m in zip(shape, a.shape)):
        raise error(key, expected, f"shape {a.shape}")
    if a.dtype is not _F64:
        a = np.ascontiguousarray(a, dtype=np.float64)
    if finite and not _all_finite(a):
        raise error(key, expected, _got(a))
    return a


def int_array(x: object, key: str, shape: Sequence[int | None], expected: str, dtype: type,
              *, error: ErrorFactory = ConfigError) -> np.ndarray:
    """``x`` as a C-contiguous integer array of ``dtype`` and ``shape`` (a kernel's index or flag array)."""
    a = np.asarray(x)
    if a.dtype.kind not in "iub" or a.ndim != len(shape) or any(n is not None and n != m
                                                                 for n, m in zip(shape, a.shape)):
        raise error(key, expected, f"shape {a.shape}, dtype {a.dtype}")
    return np.ascontiguousarray(a, dtype=dtype)


def _short(x: object) -> object:
    """A refused value as it is when a number, else its repr cut to 60 characters."""
    if isinstance(x, numbers.Number):
        return x
    text = repr(x)
    return text if len(text) <= 60 else text[:57] + "..."


def vector(x: object, n: int, key: str, expected: str, *, error: ErrorFactory = ConfigError) -> np.ndarray:
    """``x`` as ``n`` finite float64 values (see :func:`real_array`; about 0.3 us for a float64 array)."""
    if type(x) is np.ndarray and x.dtype is _F64 and x.shape == (n,) and n <= _SMALL:  # the common case, first
        values = x.tolist()
        if _isfinite(sum(values)) or all(map(_isfinite, values)):  # see _all_finite
            return x
    return real_array(x, key, (n,), expected, error=error)


def point(x: object, key: str, *, error: ErrorFactory = ConfigError) -> np.ndarray:
    """``x`` as a point or vector of 3 finite coordinates."""
    return vector(x, 3, key, "3 finite coordinates", error=error)


def number(x: object, key: str, expected: str, *, low: float = -math.inf, high: float = math.inf,
           low_open: bool = False, high_open: bool = False, error: ErrorFactory = ConfigError) -> float:
    """``x`` as a finite float within ``[low, high]`` (``low_open``/``high_open``: excluding that end)."""
    if isinstance(x, bool) or not isinstance(x, numbers.Real):
        raise error(key, expected, _short(x))
    v = float(x)
    if not math.isfinite(v) or v < low or v > high or (low_open and v == low) or (high_open and v == high):
        raise error(key, expected, v)
    return v


def index(j: object, n: int, key: str, expected: str, *, error: ErrorFactory = ConfigError) -> int:
    """``j`` as an integer in ``[0, n)``."""
    if isinstance(j, bool) or not isinstance(j, numbers.Integral) or not 0 <= int(j) < n:
        raise error(key, expected, _short(j))
    return int(j)


def count(x: object, key: str, expected: str, *, low: int = 0, error: ErrorFactory = ConfigError) -> int:
    """``x`` as an integer >= ``low``."""
    if isinstance(x, bool) or not isinstance(x, numbers.Integral) or int(x) < low:
        raise error(key, expected, _short(x))
    return int(x)


#: How far [rad] a configuration may stand outside the joint limits and still count as within them.
LIMIT_SLACK_RAD = 1e-6


def within_limits(q: np.ndarray, lower: np.ndarray, upper: np.ndarray, key: str, names: Sequence[str] = (),
                  *, error: ErrorFactory = ConfigError) -> None:
    """Every row of ``q`` (one configuration, or an (N, nq) path) within [lower, upper] (+- :data:`LIMIT_SLACK_RAD`).

    A loop started far outside them would sample its first motion, to the clamped state, at 0.01 rad
    for ever; so the loops refuse it.
    """
    bad = (q < lower - LIMIT_SLACK_RAD) | (q > upper + LIMIT_SLACK_RAD)
    if bad.any():
        at = tuple(int(i) for i in np.argwhere(bad)[0])
        i = at[-1]
        name = names[i] if i < len(names) else f"joint {i}"
        raise error(key, f"joint positions within the joint limits ({name}: [{lower[i]:.6g}, {upper[i]:.6g}] rad)",
                    f"{float(q[at]):.6g} rad at {list(at)}")


def check_robot(robot) -> None:
    """Vmax and the 3D-F2 covers of ``robot`` obey eqs (10)-(11), or :class:`ConfigError`.

    * Vmax (eq (10)'s denominator) is a finite speed > 0 [m/s].
    * Every cover has distinct foci (|P1 P2| >= :data:`MIN_FOCAL_DISTANCE_M`).  Eqs (10)-(14) do
      not extend to P1 = P2: the major axis of D_min is ``Kp |L|``, so a zero-length cover is the
      point P1, eq (11) divides by ``|L| = 0``, and the link it is on would get no repulsion at all,
      silently.  We refuse it (the robot file does too) rather than read it as a sphere, which the
      paper does not define (a sphere needs a radius; ``Kp |L|`` gives none).
    * Kp is finite and > 1 (D_min contains its focal segment; eq (12) switches at Cx = Kp >= 1).

    Args:
        robot: The :class:`~vfplan_pin.model.robot.Robot`.
    """
    vmax = robot.vmax
    if not (isinstance(vmax, numbers.Real) and math.isfinite(vmax) and float(vmax) > 0):
        raise ConfigError("Robot.vmax", "the end-effector's top speed Vmax of eq (10), a finite number > 0 [m/s]",
                          vmax)
    foci = np.asarray(robot.ellipsoid_foci, float).reshape(-1, 2, 3)
    for k, e in enumerate(robot.ellipsoids):
        key = f"Robot.ellipsoids[{k}]"
        if not np.all(np.isfinite(foci[k])):
            raise ConfigError(key, "finite foci p1, p2 [m]", foci[k].tolist())
        if float(np.linalg.norm(foci[k, 1] - foci[k, 0])) < MIN_FOCAL_DISTANCE_M:
            raise ConfigError(key, f"distinct foci p1 and p2 (at least {MIN_FOCAL_DISTANCE_M:g} m apart: a "
                                   "zero-length cover is a point and repels nothing, eq (11))",
                              f"{e.name}: p1 = p2 = {list(e.p1)}")
        if not (isinstance(e.kp, numbers.Real) and math.isfinite(e.kp) and float(e.kp) > 1.0):
            raise ConfigError(key, "Kp > 1 (the major axis Kp |P1 P2| of D_min must exceed the focal distance)",
                              e.kp)
