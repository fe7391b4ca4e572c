"""Moving the scene in place: each cycle, every moving obstacle goes to where it is at time t.

An online loop reads the obstacles' poses every control cycle.  Building new
Coal geometry per cycle would allocate (and Coal objects dropped by Python
under C++'s feet crash later), so a :class:`MovingScene` moves the geometry
that exists: each part's ``pin.SE3`` placement and ``coal.Transform3s`` are
overwritten, and its world bounding box is recomputed from the part's local
box (centre ``R c + p``, half extents ``|R| h``: the bounds of its eight
corners).  The consumers that copied placements (the collision checker's
geometry model, the field's proximity culling) are told which obstacles
moved (:meth:`MovingScene.attach`), and the field reads each obstacle's
twist from :attr:`MovingScene.twists` (its velocity term Er, eq (10), is
relative to the obstacle).

Poses come from each obstacle's :class:`~vfplan_pin.model.motion.Motion`
(seconds of real time from the start of the motion).  ``lookahead_s`` places
the obstacles where they will be ``lookahead_s`` later (the ``--predict``
mode of ``vfplan run``, which knows the motion; 0 by default: only what a
sensor sees now).  ``extrapolate_s`` instead places them where their present
twist alone would take them in that time (``--extrapolate``: a constant-velocity
guess from what a sensor sees now, pose and velocity, no knowledge of the motion).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol

import numpy as np

from vfplan_pin.errors import ConfigError
from vfplan_pin.model.obstacles import Obstacle

__all__ = ["MovingScene", "SceneConsumer"]


class SceneConsumer(Protocol):
    """Something that copied obstacle placements and must hear when they change."""

    def obstacles_moved(self, indices: Sequence[int]) -> None:
        """Obstacles ``indices`` have new placements: copy them."""


def _rotation(rotvec: np.ndarray) -> np.ndarray:
    """The rotation matrix of a rotation vector [rad] (Rodrigues)."""
    th = float(np.linalg.norm(rotvec))
    if th < 1e-12:
        return np.eye(3)
    k = rotvec / th
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(th) * K + (1.0 - math.cos(th)) * (K @ K)


class MovingScene:
    """Moves the moving obstacles of a scene to their poses at time t, in place.

    Args:
        obstacles: The scene, as built at ``built_at`` [s] (``build_problem`` builds at t = 0).
        lookahead_s: Place obstacles where they are this long after the time asked [s] (>= 0).
        extrapolate_s: Then move them on with their twist of that time for this long [s] (>= 0).
        built_at: The time the obstacles' current placements belong to [s] (read by the first
            scene made over an obstacle; later scenes reuse its part offsets, wherever it is).

    Attributes:
        moving: Indices of the obstacles that move.
        twists: (n_obstacles, 9): each obstacle's linear velocity [m/s], angular velocity [rad/s]
            (world frame) and the point the linear velocity is given at (its centre) [m], at the
            last :meth:`update`; static obstacles: zero velocity.

    Raises:
        ConfigError: a point-cloud obstacle moves, or ``lookahead_s`` is negative.
    """

    def __init__(self, obstacles: Sequence[Obstacle], lookahead_s: float = 0.0, built_at: float = 0.0,
                 extrapolate_s: float = 0.0):
        if not (lookahead_s >= 0.0 and np.isfinite(lookahead_s)):
            raise ConfigError("MovingScene.lookahead_s", "a finite time >= 0 [s]", lookahead_s)
        if not (extrapolate_s >= 0.0 and np.isfinite(extrapolate_s)):
            raise ConfigError("MovingScene.extrapolate_s", "a finite time >= 0 [s]", extrapolate_s)
        self.obstacles = list(obstacles)
        self.lookahead_s = float(lookahead_s)
        self.extrapolate_s = float(extrapolate_s)
        self.moving = [i for i, ob in enumerate(self.obstacles) if ob.spec.motion is not None]
        self.twists = np.zeros((len(self.obstacles), 9))
        self._parts: dict[int, list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = {}
        for i, ob in enumerate(self.obstacles):
            self.twists[i, 6:] = (np.mean([pl.translation for pl in ob.placements], axis=0)
                                  if ob.points is None else ob.points.mean(axis=0))
        for i in self.moving:
            ob = self.obstacles[i]
            if ob.points is not None:
                raise ConfigError(f"obstacles[{i}].motion", "a static point cloud (clouds do not move)",
                                  ob.name)
            parts = ob._scene_locals
            if parts is None:  # the first scene over this obstacle: it is still where it was built
                pose0 = ob.spec.pose_at(built_at).se3()
                inv = pose0.inverse()
                parts = []
                for shape, pl in zip(ob.shapes, ob.placements, strict=True):
                    local = inv * pl
                    aabb = shape.aabb_local
                    lo, hi = np.asarray(aabb.min_), np.asarray(aabb.max_)
                    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                                        for z in (lo[2], hi[2])])
                    parts.append((local.rotation.copy(), local.translation.copy(), corners))
                ob._scene_locals = parts  # every later scene moves the parts the same way, wherever they are
            self._parts[i] = parts
        self._consumers: list[SceneConsumer] = []
        self._base = {i: (np.array(self.obstacles[i].spec.pose.position, dtype=float),
                          self.obstacles[i].spec.pose.rotation) for i in self.moving}
        # per moving obstacle and part: whether the part sits at the obstacle's own frame (then it is placed
        # at the pose itself), and its local box as centre and half extents (the world box is then
        # centre +- |R| half: the bounds of the box's eight corners, in two products)
        self._at_origin = {i: [bool(np.array_equal(lr, np.eye(3)) and not np.any(lp)) for lr, lp, _ in self._parts[i]]
                           for i in self.moving}
        self._boxes = {i: [(0.5 * (c.min(axis=0) + c.max(axis=0)), 0.5 * (c.max(axis=0) - c.min(axis=0)))
                           for _, _, c in self._parts[i]] for i in self.moving}
        # an obstacle that never turns keeps its rotation R0: per part, everything but the translation is
        # fixed, made once here (the same products the general case makes each cycle); its rotations are
        # written on the first update only
        self._fixed: dict[int, list[tuple[np.ndarray, np.ndarray | None, np.ndarray, np.ndarray]]] = {}
        for i in self.moving:
            motion = self.obstacles[i].spec.motion
            assert motion is not None
            if not motion.translates_only:
                continue
            R0 = np.asarray(self._base[i][1], dtype=float)
            fixed = []
            for k, (lr, lp, _) in enumerate(self._parts[i]):
                Rk, off = (R0, None) if self._at_origin[i][k] else (R0 @ lr, R0 @ lp)
                centre, half = self._boxes[i][k]
                fixed.append((Rk, off, Rk @ centre, np.abs(Rk) @ half))
            self._fixed[i] = fixed
        self._rotations_written = False
        self.time = built_at

    def point_speed_bounds(self) -> np.ndarray:
        """Per obstacle, how fast [m/s] any of its points can move at any time.

        ``|v| + |w| R`` (its motion's peak speeds, :meth:`~vfplan_pin.model.motion.Motion.peak_speeds`;
        ``R`` the farthest corner of a part's box from the obstacle's centre); 0 for a static one.  Look-ahead moves the
        obstacles elsewhere, not faster; extrapolation is not bounded here (the judge's scene has none).
        """
        out = np.zeros(len(self.obstacles))
        for i in self.moving:
            motion = self.obstacles[i].spec.motion
            assert motion is not None
            v, w = motion.peak_speeds()
            radius = max((float(np.max(np.linalg.norm(corners @ lr.T + lp, axis=1)))
                          for lr, lp, corners in self._parts[i]), default=0.0)
            out[i] = v + w * radius
        return out

    def attach(self, consumer: SceneConsumer) -> None:
        """Tell ``consumer`` (``obstacles_moved(indices)``) after every :meth:`update`."""
        self._consumers.append(consumer)

    def update(self, t: float) -> None:
        """Move every moving obstacle to its pose at ``t + lookahead_s`` [s] and record its twist."""
        ts = float(t) + self.lookahead_s
        self.time = float(t)
        first = not self._rotations_written
        self._rotations_written = True
        for i in self.moving:
            ob = self.obstacles[i]
            motion = ob.spec.motion
            assert motion is not None
            p0, r0 = self._base[i]
            fixed = self._fixed.get(i)
            if fixed is not None:
                self._translate(ob, fixed, p0 + motion.translation(ts), motion.twist(ts)[0], i, first)
                continue
            p, R = motion.pose(ts, p0, r0)
            v, w = motion.twist(ts)
            if self.extrapolate_s > 0.0:  # a constant-twist guess from the state at ts alone
                s_ = self.extrapolate_s
                p = p + v * s_
                if w.any():  # no spin: the rotation stays (Rodrigues' identity, exactly)
                    R = _rotation(w * s_) @ R
            tw = self.twists[i]
            tw[0:3] = v
            tw[3:6] = w
            tw[6:9] = p
            at_origin, boxes = self._at_origin[i], self._boxes[i]
            for k, (lr, lp, _) in enumerate(self._parts[i]):
                if at_origin[k]:
                    Rk, pk = R, p
                else:
                    Rk = R @ lr
                    pk = R @ lp + p
                pl = ob.placements[k]
                pl.rotation = Rk
                pl.translation = pk
                tf = ob.transforms[k]
                tf.setRotation(Rk)
                tf.setTranslation(pk)
                centre, half = boxes[k]
                c = Rk @ centre + pk
                e = np.abs(Rk) @ half
                ob.aabb_min[k] = c - e
                ob.aabb_max[k] = c + e
        if self.moving:
            for c in self._consumers:
                c.obstacles_moved(self.moving)

    def _translate(self, ob: Obstacle, fixed: list, p: np.ndarray, v: np.ndarray, i: int, first: bool) -> None:
        """:meth:`update` of obstacle ``i``, which never turns: at ``p`` [m], moving at ``v`` [m/s]."""
        if self.extrapolate_s > 0.0:
            p = p + v * self.extrapolate_s
        tw = self.twists[i]
        tw[0:3] = v
        tw[3:6] = 0.0
        tw[6:9] = p
        lo, hi = ob.aabb_min, ob.aabb_max
        for k, (Rk, off, bc, e) in enumerate(fixed):
            pk = p if off is None else off + p
            pl = ob.placements[k]
            tf = ob.transforms[k]
            if first:
                pl.rotation = Rk
                tf.setRotation(Rk)
            pl.translation = pk
            tf.setTranslation(pk)
            c = bc + pk
            lo[k] = c - e
            hi[k] = c + e
