"""The 3D-F2 ellipsoid field on a robot: eqs (10)-(14) applied to every covered link.

The equations themselves are in :mod:`~vfplan_pin.forces.eq10_14_ellipsoid_field`
(scalar, the reference) and :mod:`~vfplan_pin.forces.kernels` (compiled, all
pairs at once; tested against the reference).  This class finds the obstacle
points (:mod:`~vfplan_pin.forces.proximity`) and hands them to the kernel.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from vfplan_pin.config import FieldParams
from vfplan_pin.errors import ConfigError
from vfplan_pin.forces import kernels
from vfplan_pin.forces.arguments import check_robot, index, number, real_array
from vfplan_pin.forces.base import FieldActivity, ForceArrays, RobotState, support_matrix
from vfplan_pin.forces.proximity import ObstacleProximity
from vfplan_pin.model.obstacles import Obstacle
from vfplan_pin.model.robot import Robot

__all__ = ["EllipsoidFieldForce", "ER_MODES"]

#: How Er of eq (10) is read with moving obstacles (:meth:`EllipsoidFieldForce.enable_relative_velocity`):
#: ``"approach"``: the relative velocity's component towards the obstacle, 0 when receding;
#: ``"magnitude"``: ``|v_rel|``; ``"paper"``: the end-effector's own speed, one Er for the state (eq (10) as
#: the paper writes it).
ER_MODES = {"paper": 0, "magnitude": kernels.ER_MAGNITUDE, "approach": kernels.ER_APPROACH}


class EllipsoidFieldForce:
    """Eqs (10)-(14): repulsion of the 3D-F2 field, one force per (ellipsoid, obstacle).

    A :class:`~vfplan_pin.forces.base.Field` whose carriers are the robot's
    ellipsoids.  Each force comes from the obstacle's most-penetrating point
    (see :mod:`vfplan_pin.forces.proximity`) and acts at the foot of its
    perpendicular on the link segment.  Eq (24) is applied by the assembler
    (:mod:`vfplan_pin.forces.eq24_dmin_cancellation`) from the activity this
    field reports.

    Args:
        robot: The robot and its covers.
        obstacles: The scene.
        params: Kf, the Er -> 0 threshold.
        allowed_contacts: Accepted for the field contract (every field is built alike); the
            ellipsoids push from every obstacle (allowed contacts concern the collision check).
        skip_obstacles: Indices of ``obstacles`` that push nothing (kept in the list, so that an
            obstacle's index and twist row stay the scene's): the online run leaves the static
            scene to its safety layer this way (``OnlineOptions.static_in_field``).
        kf_scale: Per obstacle, a factor on its pushes (eq (12)'s Kf times it; default 1 each):
            the online run's Kf for the static scene (``OnlineOptions.static_k_f_n``).

    Raises:
        ConfigError: a robot whose Vmax or covers break eqs (10)-(11) (coincident foci, Kp <= 1;
            :func:`~vfplan_pin.forces.arguments.check_robot`), or ``params`` not a :class:`FieldParams`.
    """

    def __init__(self, robot: Robot, obstacles: Sequence[Obstacle], params: FieldParams,
                 allowed_contacts: Sequence[tuple[str, str]] = (), *, skip_obstacles: Sequence[int] = (),
                 kf_scale: Sequence[float] | np.ndarray | None = None):
        check_robot(robot)
        if not isinstance(params, FieldParams):
            raise ConfigError("EllipsoidFieldForce.params", "a FieldParams", type(params).__name__)
        self.robot = robot
        self.params = params
        self.obstacles = list(obstacles)
        self.kp = np.array([e.kp for e in robot.ellipsoids], dtype=float)
        self.carrier_kp = self.kp
        self.lengths = np.linalg.norm(robot.ellipsoid_foci[:, 1] - robot.ellipsoid_foci[:, 0], axis=1)
        self.proximity = ObstacleProximity(self.obstacles, self.lengths, self.kp, skip=skip_obstacles)
        scale = np.ones(len(self.obstacles)) if kf_scale is None else np.asarray(kf_scale, dtype=float)
        if scale.shape != (len(self.obstacles),) or not np.all(np.isfinite(scale) & (scale >= 0.0)):
            raise ConfigError("EllipsoidFieldForce.kf_scale", f"{len(self.obstacles)} finite factors >= 0 "
                              "(one per obstacle)", scale.tolist())
        #: per obstacle, the factor on its pushes (``None``: all 1, nothing to do)
        self.kf_scale = scale if np.any(scale != 1.0) else None
        self.carrier_joints = tuple(robot.ellipsoid_joint)
        self.carrier_names = tuple(e.name for e in robot.ellipsoids)
        self._joints = np.array(self.carrier_joints, dtype=np.int64)
        cap = len(self.proximity._k)
        # output buffers, reused by every call (the engine uses a step's forces before the next step)
        self._bodies = np.zeros(cap, dtype=np.int64)
        self._points = np.zeros((cap, 3))
        self._forces = np.zeros((cap, 3))
        self._mags = np.zeros(cap)
        self._row_er = np.zeros(cap)  # the Er of each row (the kernel writes it)
        # relative velocities (moving obstacles): off until enable_relative_velocity
        self._relative = 0  # one of ER_MODES' values
        self._twists = np.zeros((max(1, len(self.obstacles)), 9))
        self._support = np.zeros((robot.model.njoints, robot.nq), dtype=np.int8)
        self._vmax = float(robot.vmax)
        self._shapes = ((len(self.carrier_joints), 2, 3), (6, robot.model.nv))

    def enable_relative_velocity(self, twists: np.ndarray, vmax: float | None = None, mode: str = "magnitude") -> None:
        """Er of eq (10) per (link, obstacle): the link's speed relative to the obstacle.

        ``mode`` (one of :data:`ER_MODES`): ``"magnitude"``, ``|V_link - V_ob| / V_max``
        (:func:`~vfplan_pin.forces.kernels.relative_er`); ``"approach"``, only the part of
        it that closes the gap between the link point and P_ob, 0 when they separate
        (:func:`~vfplan_pin.forces.kernels.approach_er`); ``"paper"``, the end-effector's
        own speed (eq (10) as written, the twists unused).

        ``twists`` (n_obstacles, 9) is read at every call (a
        :class:`~vfplan_pin.model.scene_motion.MovingScene`'s ``twists``, updated in place):
        each obstacle's linear velocity at its centre [m/s], angular velocity [rad/s] and
        centre [m].  A static obstacle's Er is then the link's own speed at the force's
        application point.  The culling reach uses Er = 1 (its bound).  ``vmax``: V_max of eq (10)
        [m/s] in the time the velocities are given in (default the robot file's).
        """
        if mode not in ER_MODES:
            raise ConfigError("EllipsoidFieldForce.er_mode", f"one of {', '.join(ER_MODES)}", mode)
        n = len(self.obstacles)
        key = "EllipsoidFieldForce.enable_relative_velocity"
        # not a copy: the array is the scene's, updated in place (a float64 (n, 9) array is taken as it is)
        tw = real_array(twists, f"{key}.twists", (n, 9), f"finite twists, shape ({n}, 9) (one row per obstacle)")
        if vmax is not None:
            vmax = number(vmax, f"{key}.vmax", "a finite speed > 0 [m/s]", low=0.0, low_open=True)
        self._twists = tw
        self._support = support_matrix(self.robot.model)
        self._relative = ER_MODES[mode]
        if vmax is not None:
            self._vmax = vmax

    def world_foci(self, data: pin.Data, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Eqs (8)-(9): the foci of ellipsoid ``k`` in the world [m] (frames placed)."""
        n = len(self.carrier_joints)
        k = index(k, n, "EllipsoidFieldForce.world_foci.k", f"an ellipsoid index in [0, {n})")
        a, b = self.robot.ellipsoid_frame_ids[k]
        return data.oMf[a].translation.copy(), data.oMf[b].translation.copy()

    def repulsion(self, state: RobotState) -> tuple[ForceArrays, FieldActivity]:
        """Every repulsion at ``state`` and what the field did on each ellipsoid.

        The returned forces are views into buffers that the next call reuses;
        rows whose part lost to another part of the same obstacle have zero force.
        ``state`` comes from this robot's :meth:`~vfplan_pin.forces.base.Kinematics.state`
        (checked there); a state of another robot raises :class:`ConfigError`.
        """
        if (state.foci.shape, state.J.shape) != self._shapes:
            raise ConfigError("EllipsoidFieldForce.repulsion.state", f"a state of {self.robot.name} (foci "
                              f"{self._shapes[0]}, J {self._shapes[1]})", f"foci {state.foci.shape}, J {state.J.shape}")
        n = len(self.carrier_joints)
        if n == 0:
            return ForceArrays.empty("field"), FieldActivity.idle(0)
        reaches = 0.5 * self.lengths * (self.kp + (1.0 if self._relative else state.er))
        c = self.proximity._candidates(state.foci, reaches, state.ellipsoid_rotation, state.ellipsoid_centre)
        m = len(c)
        act = FieldActivity(min_cx=np.empty(n), force=np.empty(n), in_dmax=np.empty(n, bool),
                            in_dmin=np.empty(n, bool), deepest_point=np.zeros((n, 3)))
        deepest_cx = np.empty(n)
        p = self.params
        bodies, points, forces = self._bodies[:m], self._points[:m], self._forces[:m]
        kernels.field_forces(state.foci, self.kp, self._joints, state.er, p.k_f, p.er_epsilon, c.k, c.obstacle,
                             c.point, c.distance, c.separation, self.proximity.centres, bodies, points,
                             forces, self._mags[:m], act.min_cx, act.force, act.in_dmax, deepest_cx,
                             act.deepest_point, self._relative, state.J, state.v, self._support, self._twists,
                             self._vmax, self._row_er[:m])
        np.less_equal(deepest_cx, self.kp, out=act.in_dmin)
        if self.kf_scale is not None and m:  # the carriers' summed repulsion, scaled with the pushes
            kernels.scale_pushes(forces, c.k, c.obstacle, self.kf_scale, act.force)
        return ForceArrays(bodies, points, forces, c.k, c.obstacle, "field"), act

    def compute(self, state: RobotState, target: np.ndarray) -> ForceArrays:
        """The repulsions of :meth:`repulsion` (``target`` is not used)."""
        return self.repulsion(state)[0]
