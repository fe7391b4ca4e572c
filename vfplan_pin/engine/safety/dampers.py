"""Velocity dampers (Faverjon and Tournassoud 1987), the constraint NEO puts on every close pair.

For every pair within the influence distance d_i, Coal gives the exact signed
distance d, the witness points and the normal; the distance changes at
``d_dot = n . (J_a(p_a) qd - v_b(p_b))`` and the damper keeps

    ``d_dot >= -xi (d - d_s - m) / (d_i - d_s)``        (the row ``-n^T J_a qd <= ... - n . v_b``)

so that d decays no faster than exponentially towards d_s + m.  ``m`` is the
pair's stopping margin this cycle (:mod:`~vfplan_pin.engine.safety.braking`):
how far the witness point can still travel towards the other side while the
joints brake within Ruckig's acceleration and jerk limits after one period of
latency, plus, when the other side closes in at ``w = n . v_b > 0``, the
distance it gains while the point speeds up to match it.  The obstacle's
velocity term makes an arm at rest step aside from something coming at it,
as NEO's does.  Three members:

* :class:`ObstacleDamper`: the arm's links against obstacles, static or moving
  (their velocity at the witness point from a
  :class:`~vfplan_pin.model.scene_motion.MovingScene`'s twists);
* :class:`SelfDamper`: the arm's self-collision pairs (both witness points move
  with ``qd``);
* :class:`ArmDamper`: the arm's links against another arm's, whose witness
  point moves at that arm's ``J qd``.

Collision geometry: the robot's convex hulls (as the exact checker's, whose
distance bounds the mesh's from below); a self pair whose hulls touch is
measured on its meshes.  Each member's pairs are those of its own
``pinocchio.GeometryModel``.  The pairs the cycle's bounds leave to measure are
measured in one compiled pass where both shapes are convex polytopes, boxes,
spheres or capsules (:mod:`vfplan_pin.model.gjk`: GJK, warm-started from the
pair's last cycle, on the arm's placements from the cycle's compiled
kinematics); the others, and every pair whose shapes touch or overlap, with
``pinocchio.computeDistance`` (Coal) on the placements of the cycle's
kinematics, as before (``convex = False``: Coal for every pair).  Nothing is
allocated per cycle but the rows returned.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import coal
import numpy as np
import pinocchio as pin

from vfplan_pin.engine.safety import rows, sphere_bounds
from vfplan_pin.engine.safety.base import Constraint, DamperParams, SafetyCycle, geometry_levers, pair_levers
from vfplan_pin.engine.safety.rows import NORMAL_FROM_POINTS
from vfplan_pin.errors import ConfigError
from vfplan_pin.model import gjk
from vfplan_pin.model.collision import geometry_reach
from vfplan_pin.model.obstacles import Obstacle
from vfplan_pin.model.robot import Robot

__all__ = ["ObstacleDamper", "SelfDamper", "ArmDamper", "PairReport", "PART_SPEED_FACTOR", "PART_SPEED_SLACK",
           "CONTROLLED_PRIORITY"]

#: How a moving part's speed bound over the last period is taken from its speeds at both ends: factor and
#: slack [m/s] (the motions' speeds are smooth or piecewise constant: a peak in between is covered).
PART_SPEED_FACTOR = 1.1
PART_SPEED_SLACK = 0.01
#: When the dampers conflict (:class:`~vfplan_pin.engine.safety.layer.SafetyLayer`'s soft QP), a row of a
#: pair that cannot move on its own (the static scene, the arm itself) costs this many times the row of a
#: moving obstacle or of another arm for the same violation [-].
CONTROLLED_PRIORITY = 100.0


class PairReport:
    """What a damper measured in its last cycle (for tests and inspection), in measured order.

    Attributes:
        names: (link, other) of each measured pair.
        d: Signed distances [m].
        normal: Unit normals from the other side to the link.
        point_a, point_b: Witness points on the link and on the other side [m].
        vb_n: ``n . v_b`` [m/s], the other side's own velocity along the normal.
        margin: Stopping margins [m].
        kept: The names of the pairs that gave a row.
    """

    def __init__(self, names, d, normal, point_a, point_b, vb_n, margin, kept):
        self.names = names
        self.d = d
        self.normal = normal
        self.point_a = point_a
        self.point_b = point_b
        self.vb_n = vb_n
        self.margin = margin
        self.kept = kept


class _PairDamper:
    """Buffers and the compiled row arithmetic shared by the dampers (one row per measured pair)."""

    name = "damper"
    #: the layer may pay for a damper's violation when the dampers conflict (joint limits stay hard)
    soft = True
    #: measure every pair every cycle, no bound (the reference the filters are tested against)
    exhaustive = False
    #: measure the pairs of convex shapes in one compiled pass (:mod:`vfplan_pin.model.gjk`), Coal the rest
    convex = True

    def __init__(self, params: DamperParams | Sequence[DamperParams], names: list[tuple[str, str]], nv: int,
                 body_a: Sequence[int], body_b: Sequence[int], rho: Sequence[float], ob: Sequence[int] | None = None,
                 *, lever: np.ndarray | Sequence[np.ndarray], body_o: Sequence[int] | None = None,
                 rho_o: Sequence[float] | None = None, part: Sequence[int] | None = None,
                 moving: Sequence[bool] | None = None):
        n = len(names)
        per_pair = [params] * n if isinstance(params, DamperParams) else list(params)
        self.params = per_pair[0] if per_pair else (params if isinstance(params, DamperParams) else DamperParams())
        self._names = names
        cap = max(n, 1)
        # temporal coherence: a lower bound of each pair's distance [m], lowered each cycle by how far
        # its sides can have moved (rows.candidates); -inf: unknown, measure
        self._d_lb = np.full(n, -np.inf)
        self._t_last: float | None = None
        # each pair's rate per joint velocity, bounded (base.pair_levers)
        self._lever = np.array(lever, dtype=float).reshape(n, nv)
        self._rho_o = np.zeros(n)
        if rho_o is not None:
            self._rho_o[:] = rho_o
        self._part = np.full(n, -1, dtype=np.int64)
        if part is not None:
            self._part[:] = part
        self._moving_pair = np.zeros(n, dtype=np.bool_)
        if moving is not None:
            self._moving_pair[:] = moving
        self._part_speed = np.zeros(1)
        self._pair_body_a = np.zeros(cap, dtype=np.int64)
        self._pair_body_a[:n] = body_a
        self._pair_body_b = np.full(cap, -1, dtype=np.int64)
        self._pair_body_b[:n] = body_b
        self._pair_rho = np.zeros(cap)
        self._pair_rho[:n] = rho
        self._pair_ob = np.full(cap, -1, dtype=np.int64)
        if ob is not None:
            self._pair_ob[:n] = ob
        self._pair_body_o = np.full(cap, -1, dtype=np.int64)
        if body_o is not None:
            self._pair_body_o[:n] = body_o
        self._pair_params = np.zeros((cap, 7))
        for k, q in enumerate(per_pair):
            self._pair_params[k] = (q.di, q.ds, q.xi, q.max_margin, float(q.brake), q.curvature, q.max_brake_margin)
        self._reach = np.zeros(cap)
        self._cand = np.zeros(cap, dtype=np.int64)
        self._which = np.zeros(cap, dtype=np.int64)
        self._pa = np.zeros((cap, 3))
        self._pb = np.zeros((cap, 3))
        self._n = np.zeros((cap, 3))
        self._d = np.zeros(cap)
        self._vb = np.zeros(cap)
        self._G = np.zeros((cap, nv))
        self._h = np.zeros(cap)
        self._margin = np.zeros(cap)
        self._kept_pairs = np.zeros(cap, dtype=np.int64)
        self._twists = np.zeros((1, 9))
        # the sphere bounds' view of each pair (sphere_bounds.filter_candidates; None: not bounded)
        self._geom_a: np.ndarray | None = None
        self._geom_b = np.zeros(0, dtype=np.int64)
        self._box_part = np.zeros(0, dtype=np.int64)
        self._box_lo = np.zeros((1, 3))
        self._box_hi = np.zeros((1, 3))
        self._m = 0
        self._kept = 0
        self._table: gjk.ShapeTable | None = None
        #: counters over the run: rows given; rows whose margin hit ``max_margin``; rows asking for more
        #: than the joints can do (relaxed, or left out when the joints cannot change them at all)
        self.rows = 0
        self.capped = 0
        self.unchangeable = 0
        #: pairs the temporal bound left to measure, and of those, the pairs the spheres proved out of reach
        self.candidates = 0
        self.sphere_cleared = 0
        #: pairs measured by the compiled convex distance, and by Coal
        self.convex_queries = 0
        self.coal_queries = 0

    def _convex_pairs(self, robot: Robot, shapes: list, shape_a: Sequence[int], shape_b: Sequence[int]) -> None:
        """Let :mod:`~vfplan_pin.model.gjk` measure the pairs of convex shapes (``shapes``: the arm's first).

        Pair p is shapes ``shape_a[p]`` (the arm's) and ``shape_b[p]``; a shape not the arm's is placed
        by the caller in ``_R_world``, ``_t_world``.
        """
        geoms = robot.collision_model.geometryObjects
        n_robot = len(geoms)
        n = len(self._names)
        cap = max(n, 1)
        self._table = gjk.ShapeTable(shapes)
        self._robot_shapes = np.arange(n_robot, dtype=np.int64)
        self._R_local = np.array([g.placement.rotation for g in geoms], float).reshape(n_robot, 3, 3)
        self._t_local = np.array([g.placement.translation for g in geoms], float).reshape(n_robot, 3)
        self._g_joint = np.array([int(g.parentJoint) for g in geoms], dtype=np.int64)
        self._R_world = np.tile(np.eye(3), (len(shapes), 1, 1))
        self._t_world = np.zeros((len(shapes), 3))
        self._shape_a = np.asarray(shape_a, dtype=np.int64).reshape(n)
        self._shape_b = np.asarray(shape_b, dtype=np.int64).reshape(n)
        self._warm = np.zeros((cap, 3))
        self._hint = np.full((cap, 2), -1, dtype=np.int64)
        self._cd = np.zeros(cap)
        self._cpa = np.zeros((cap, 3))
        self._cpb = np.zeros((cap, 3))
        self._cstatus = np.zeros(cap, dtype=np.int64)
        self._coal_pairs = np.zeros(cap, dtype=np.int64)

    def _measure_convex(self, cycle: SafetyCycle, n: int, other_placed: bool = True) -> tuple[int, int]:
        """Measure the candidates ``_cand[:n]`` of convex shapes: ``(rows written, pairs left to Coal)``.

        The pairs left to Coal are ``_coal_pairs[:k]``; without the compiled kinematics (no spheres for
        this robot, or ``other_placed`` false: none for the other side's), or with :attr:`convex` off,
        every candidate is.
        """
        sb = cycle.spheres
        T = self._table
        if T is None or sb is None or not other_placed or not self.convex:
            self._coal_pairs[:n] = self._cand[:n]
            self.coal_queries += n
            return 0, n
        m, k = rows.convex_measure(self._cand, n, self._shape_a, self._shape_b, T.kind, T.vrange, T.size, T.radius,
                                   T.vertices, T.adjacency, T.neighbours, T.centre, self._robot_shapes,
                                   self._R_local, self._t_local, self._g_joint, sb.joint_rotations,
                                   sb.joint_positions, self._R_world, self._t_world, self._warm, self._hint,
                                   self._cd, self._cpa, self._cpb, self._cstatus, self._d_lb, self._reach, self._d,
                                   self._which, self._pa, self._pb, self._coal_pairs)
        self.convex_queries += n - k
        self.coal_queries += k
        return m, k

    def _bound_pairs(self, geom_a: Sequence[int], geom_b: Sequence[int] | None = None,
                     box_part: Sequence[int] | None = None, n_boxes: int = 0) -> None:
        """Let the cycle's spheres bound the pairs.

        Each pair's geometry of this arm, and the other side's: a geometry of the same arm, or a box
        ``box_part`` of ``n_boxes`` (``_box_lo``, ``_box_hi``).
        """
        n = len(self._names)
        self._geom_a = np.asarray(geom_a, dtype=np.int64).reshape(n)
        self._geom_b = (np.full(n, -1, dtype=np.int64) if geom_b is None
                        else np.asarray(geom_b, dtype=np.int64).reshape(n))
        self._box_part = (np.zeros(n, dtype=np.int64) if box_part is None
                          else np.asarray(box_part, dtype=np.int64).reshape(n))
        self._box_lo = np.zeros((max(n_boxes, 1), 3))
        self._box_hi = np.zeros((max(n_boxes, 1), 3))

    @property
    def n_pairs(self) -> int:
        return len(self._names)

    def reset(self) -> None:
        """Forget the distance bounds: every pair is measured at the next cycle."""
        self._d_lb[:] = -np.inf
        self._t_last = None

    def warm_up(self, cycle: SafetyCycle) -> None:
        """Compile (or load) the sphere filter now: a first cycle with no pair near would leave it to a later one."""
        sb = cycle.spheres
        if sb is not None and self._geom_a is not None:
            sphere_bounds.filter_candidates(self._cand, 0, self._geom_a, self._geom_b, self._box_part, sb.coarse,
                                            sb.children, sb.centres, sb.radii, self._box_lo, self._box_hi,
                                            self._reach, self._d_lb)
        if self._table is not None:
            self._measure_convex(cycle, 0)
            self.coal_queries = 0

    def _candidates(self, cycle: SafetyCycle, other: SafetyCycle | None = None) -> int:
        """How many pairs need a distance this cycle (their indices in ``self._cand``)."""
        t = cycle.t
        elapsed = 0.0 if self._t_last is None else t - self._t_last
        if self._t_last is None or not 0.0 <= elapsed <= 2.5 * cycle.period:
            self._d_lb[:] = -np.inf  # the first cycle, or not the next one: measure everything
            elapsed = 0.0
        self._t_last = t
        speed_o = other.speed_bound(elapsed) if other is not None else 0.0
        if self.exhaustive:
            self._d_lb[:] = -np.inf
        n = rows.candidates(self._d_lb, self._lever, self._pair_rho, self._rho_o, self._part, self._part_speed,
                            self._moving_pair, elapsed, cycle.qd, cycle.alim, cycle.lo, cycle.hi, cycle.extent, speed_o,
                            self._pair_params, self._reach, self._cand)
        if self.exhaustive:  # every pair measured (tests: the filters must not change a row)
            self._reach[:] = np.inf
            self._cand[:len(self._names)] = np.arange(len(self._names))
            self.candidates += len(self._names)
            return len(self._names)
        sb = cycle.spheres
        if n and sb is not None and self._geom_a is not None:
            self.candidates += n
            left = sphere_bounds.filter_candidates(self._cand, n, self._geom_a, self._geom_b, self._box_part, sb.coarse,
                                                   sb.children, sb.centres, sb.radii, self._box_lo, self._box_hi,
                                                   self._reach, self._d_lb)
            self.sphere_cleared += n - left
            n = left
        return n

    def _measure(self, m: int, pair: int, res) -> None:
        """Row ``m`` from the Coal result ``res`` of pair ``pair`` (the link as ``o1``)."""
        d = res.min_distance
        self._d[m] = d
        self._which[m] = pair
        self._pa[m] = res.getNearestPoint1()
        self._pb[m] = res.getNearestPoint2()
        if d <= NORMAL_FROM_POINTS:  # touching or penetrating: Coal's normal (the kernel turns it round)
            self._n[m] = res.normal

    def _finish(self, cycle: SafetyCycle, m: int, other: SafetyCycle | None = None) -> Constraint:
        self._m = m
        if m == 0:
            self._kept = 0
            return Constraint.empty(cycle.model.nv)
        o = other or cycle
        kept, capped, unch = rows.damper_rows(cycle.J, cycle.support, m, self._which, self._d, self._pa, self._pb,
                                         self._n, self._pair_body_a, self._pair_body_b, self._pair_rho,
                                         self._pair_ob, self._twists, o.J, o.support, o.qd, self._pair_body_o,
                                         cycle.lim, cycle.latency, self._pair_params, self._G, self._h, self._margin,
                                         self._vb, self._kept_pairs)
        self._kept = kept
        self.rows += kept
        self.capped += capped
        self.unchangeable += unch
        return Constraint(self._G[:kept].copy(), self._h[:kept].copy())

    def row_priority(self) -> np.ndarray:
        """The weight of each row of the last cycle's violation when the dampers conflict [-].

        1 for a pair whose other side moves on its own (a moving obstacle, another arm),
        :data:`CONTROLLED_PRIORITY` for every other pair (the static scene, the arm itself): what the
        arm alone decides is given up last.  A moving obstacle that cannot be escaped may come
        closer; the arm is not driven into the bench or into itself to escape it.
        """
        kept = self._kept_pairs[:self._kept]
        return np.where(self._moving_pair[kept], 1.0, CONTROLLED_PRIORITY)

    def report(self) -> PairReport:
        """The pairs measured in the last cycle."""
        m = self._m
        names = self._names
        return PairReport([names[i] for i in self._which[:m].tolist()], self._d[:m].copy(), self._n[:m].copy(),
                          self._pa[:m].copy(), self._pb[:m].copy(), self._vb[:m].copy(), self._margin[:m].copy(),
                          [names[i] for i in self._kept_pairs[:self._kept].tolist()])


def _signed_model(gm: pin.GeometryModel) -> pin.GeometryData:
    gd = pin.GeometryData(gm)
    for req in gd.distanceRequests:
        req.enable_signed_distance = True  # negative distances are penetration depths
    return gd


class ObstacleDamper(_PairDamper):
    """The arm's links against obstacles: one damper row per (link geometry, obstacle part) pair in range.

    Args:
        robot: The arm.
        obstacles: The scene (as a :class:`~vfplan_pin.model.scene_motion.MovingScene` moves it).
        params: The damper's constants (of every obstacle, or of the static ones when ``moving_params``
            is given).
        moving_params: The constants of the moving obstacles (default ``params``).
        twists: (len(obstacles), 9), read every cycle: each obstacle's linear velocity at its centre
            [m/s], angular velocity [rad/s] and centre [m] (a
            :class:`~vfplan_pin.model.scene_motion.MovingScene`'s ``twists``); ``None``: the obstacles are
            taken as static.
        select: The indices of ``obstacles`` this member covers (default all).
        allowed_contacts: (link, obstacle) pairs left out, on top of the robot's own.
        name: For the layer's statistics.
    """

    def __init__(self, robot: Robot, obstacles: Sequence[Obstacle], params: DamperParams | None = None, *,
                 moving_params: DamperParams | None = None, twists: np.ndarray | None = None,
                 select: Iterable[int] | None = None, allowed_contacts: Iterable[tuple[str, str]] = (),
                 name: str = "obstacles"):
        self.name = name
        self.obstacles = list(obstacles)
        if twists is not None and np.shape(twists) != (len(self.obstacles), 9):
            raise ConfigError(f"{type(self).__name__}.twists", f"an array of shape ({len(self.obstacles)}, 9)",
                              np.shape(twists))
        self.twists = twists
        sel = list(range(len(self.obstacles))) if select is None else [int(i) for i in select]
        allowed = set(robot.allowed_contacts) | {tuple(p) for p in allowed_contacts}
        geoms = robot.collision_model.geometryObjects
        # one geometry model: the robot's geometry, then every obstacle part; one pair per (link, part)
        gm = pin.GeometryModel()
        for g in geoms:
            gm.addGeometryObject(pin.GeometryObject(g))
        self._parts: list[tuple[int, int, int]] = []  # (obstacle, part, geometry index)
        for oi in sel:
            ob = self.obstacles[oi]
            if ob.points is not None:
                raise ConfigError(f"{type(self).__name__}.obstacles[{oi}]", "geometric obstacles (no point cloud)",
                                  ob.name)
            for p, (shape, pl) in enumerate(zip(ob.shapes, ob.placements)):
                gi = gm.addGeometryObject(pin.GeometryObject(f"obstacle:{ob.name}:{p}", 0, 0, pl, shape))
                self._parts.append((oi, p, gi))
        moves = [twists is not None and self.obstacles[oi].spec.motion is not None for oi, _, _ in self._parts]
        self._moving = [part for part, mv in zip(self._parts, moves) if mv]
        self._moving_index = [k for k, mv in enumerate(moves) if mv]
        reach = geometry_reach(robot)
        levers = geometry_levers(robot, reach)
        pg, pp, names, body, rho, ob_row, lever = [], [], [], [], [], [], []
        for k, g in enumerate(geoms):
            if int(g.parentJoint) <= 0:
                continue  # fixed to the world: no joint moves it
            link = robot.geometry_link[k]
            for pi, (oi, _, gi) in enumerate(self._parts):
                name_ob = self.obstacles[oi].name
                if (link, name_ob) in allowed:
                    continue
                gm.addCollisionPair(pin.CollisionPair(k, gi))
                pg.append(k)
                pp.append(pi)
                names.append((link, name_ob))
                body.append(int(g.parentJoint))
                rho.append(float(levers[k]))
                lever.append(pair_levers(reach, k))
                ob_row.append(oi if moves[pi] else -1)
        # the pairs' Coal geometry; a moving part is placed in it when a cycle asks Coal (else GJK's tables)
        self.geometry_model = gm
        self.geometry_data = _signed_model(gm)
        # each moving part's lever about its obstacle's twist centre [m] (rigid: the same at any time)
        self._part_lever = np.zeros(max(len(self._parts), 1))
        for pi, (oi, p, _) in enumerate(self._parts):
            ob = self.obstacles[oi]
            centre = np.mean([pl.translation for pl in ob.placements], axis=0)
            shape = ob.shapes[p]
            shape.computeLocalAABB()
            local = np.asarray(shape.aabb_local.center(), float)
            self._part_lever[pi] = (float(np.linalg.norm(ob.placements[p].act(local) - centre))
                                    + float(shape.aabb_radius))
        p_static = params or DamperParams()
        p_moving = moving_params or p_static
        super().__init__([p_moving if moves[q] else p_static for q in pp], names, robot.model.nv, body,
                         [-1] * len(names), rho, ob_row, part=[q if moves[q] else -1 for q in pp],
                         moving=[moves[q] for q in pp], lever=lever)
        self.moving_params = p_moving
        self._bound_pairs(pg, box_part=pp, n_boxes=len(self._parts))
        for pi, (oi, p, _) in enumerate(self._parts):  # the world boxes (a moving part's again each cycle)
            self._box_lo[pi] = self.obstacles[oi].aabb_min[p]
            self._box_hi[pi] = self.obstacles[oi].aabb_max[p]
        self._part_speed = np.zeros(max(len(self._parts), 1))
        self._speed_now = np.zeros(max(len(self._parts), 1))
        if twists is not None:
            self._twists = twists
        part_geometry = [gi for _, _, gi in self._parts]
        self._convex_pairs(robot, [go.geometry for go in gm.geometryObjects], pg, [part_geometry[q] for q in pp])
        for oi, p, gi in self._parts:  # the parts' world placements (a moving part's again each cycle)
            pl = self.obstacles[oi].placements[p]
            self._R_world[gi] = pl.rotation
            self._t_world[gi] = pl.translation

    def compute_qp_inequalities(self, cycle: SafetyCycle, dt: float) -> Constraint:
        """Velocity-damper rows against the scene's obstacles (moving ones at their placement and twist now)."""
        if not self._names:
            return Constraint.empty(cycle.model.nv)
        gm, gd = self.geometry_model, self.geometry_data
        if self._moving:
            obs = self.obstacles
            tw = self._twists
            lo, hi = self._box_lo, self._box_hi
            R_world, t_world = self._R_world, self._t_world
            for (oi, k, gi), pi in zip(self._moving, self._moving_index):  # moved in place by the scene
                ob = obs[oi]
                pl = ob.placements[k]
                R_world[gi] = pl.rotation
                t_world[gi] = pl.translation
                lo[pi] = ob.aabb_min[k]
                hi[pi] = ob.aabb_max[k]
                t = tw[oi]
                s = (math.sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2])
                     + math.sqrt(t[3] * t[3] + t[4] * t[4] + t[5] * t[5]) * self._part_lever[pi])
                # the most it moved in the last period: the larger of its speeds then and now, with a
                # margin for a speed that peaks in between (a motion's speed is smooth or piecewise constant)
                self._part_speed[pi] = PART_SPEED_FACTOR * max(s, self._speed_now[pi]) + PART_SPEED_SLACK
                self._speed_now[pi] = s
        n = self._candidates(cycle)
        if n == 0:
            return self._finish(cycle, 0)
        m, k = self._measure_convex(cycle, n)
        if k:  # the pairs left to Coal, on the moving parts where they are now
            objs = gm.geometryObjects
            for oi, p, gi in self._moving:
                objs[gi].placement = self.obstacles[oi].placements[p]
            pin.updateGeometryPlacements(cycle.model, cycle.data, gm, gd)
            reach = self._reach
            compute = pin.computeDistance
            d_lb = self._d_lb
            for i in self._coal_pairs[:k].tolist():
                res = compute(gm, gd, i)
                d = res.min_distance
                d_lb[i] = d
                if d < reach[i]:
                    self._measure(m, i, res)
                    m += 1
        return self._finish(cycle, m)


class SelfDamper(_PairDamper):
    """The arm's self-collision pairs (its SRDF's): both witness points move with ``qd``.

    A pair whose hulls touch (d <= 0) is measured on its meshes (the hull of a curved
    link covers space its mesh leaves free); touching meshes count as d = 0.

    Args:
        robot: The arm (``robot.self_pairs``).
        params: The damper's constants (on the hulls, which bound the meshes: ``ds = 0`` keeps the
            meshes apart).
        name: For the layer's statistics.
    """

    def __init__(self, robot: Robot, params: DamperParams | None = None, *, name: str = "self"):
        self.name = name
        geoms = robot.collision_model.geometryObjects
        self._pairs = [(int(i), int(j)) for i, j in robot.self_pairs]
        gm = pin.GeometryModel()
        for g in geoms:
            gm.addGeometryObject(pin.GeometryObject(g))
        for i, j in self._pairs:
            gm.addCollisionPair(pin.CollisionPair(i, j))
        self.geometry_model = gm
        self.geometry_data = _signed_model(gm)
        self._meshes = [(robot.meshes.get(i), robot.meshes.get(j)) for i, j in self._pairs]
        self._has_mesh = [a is not None or b is not None for a, b in self._meshes]
        self._mesh_functors: dict[int, coal.ComputeDistance] = {}
        self._mesh_tf = (coal.Transform3s(), coal.Transform3s())
        self._mesh_req = coal.DistanceRequest()
        self._mesh_res = coal.DistanceResult()
        self._pi = np.array([i for i, _ in self._pairs], dtype=np.int64)
        self._pj = np.array([j for _, j in self._pairs], dtype=np.int64)
        reach = geometry_reach(robot)
        levers = geometry_levers(robot, reach)
        joints = [int(g.parentJoint) for g in geoms]
        names = [(robot.geometry_link[i], robot.geometry_link[j]) for i, j in self._pairs]
        #: how many pairs were measured on their meshes, over the run
        self.mesh_queries = 0
        super().__init__(params or DamperParams(di=0.05, ds=0.0, xi=0.5, max_margin=0.05), names, robot.model.nv,
                         [joints[i] for i, _ in self._pairs], [joints[j] for _, j in self._pairs],
                         [float(levers[i] + levers[j]) for i, j in self._pairs],
                         lever=[pair_levers(reach, i, j) for i, j in self._pairs])
        self._bound_pairs([i for i, _ in self._pairs], [j for _, j in self._pairs])
        self._convex_pairs(robot, [go.geometry for go in gm.geometryObjects], [i for i, _ in self._pairs],
                           [j for _, j in self._pairs])

    def compute_qp_inequalities(self, cycle: SafetyCycle, dt: float) -> Constraint:
        """Velocity-damper rows between the arm's own links (the pairs near enough to matter this cycle)."""
        if not self._pairs:
            return Constraint.empty(cycle.model.nv)
        n = self._candidates(cycle)
        if n == 0:
            return self._finish(cycle, 0)
        m, left = self._measure_convex(cycle, n)
        if left == 0:
            return self._finish(cycle, m)
        gm, gd = self.geometry_model, self.geometry_data
        pin.updateGeometryPlacements(cycle.model, cycle.data, gm, gd)
        reach = self._reach
        compute = pin.computeDistance
        d_lb = self._d_lb
        has_mesh = self._has_mesh
        for k in self._coal_pairs[:left].tolist():
            res = compute(gm, gd, k)
            d = res.min_distance
            mesh = d <= 0.0 and has_mesh[k]
            if mesh:
                res = self._mesh_distance(k)
                d = res.min_distance
            d_lb[k] = d
            if d < reach[k]:
                self._measure(m, k, res)
                if mesh and self._d[m] < 0.0:
                    self._d[m] = 0.0  # touching meshes (their depth is not computed)
                m += 1
        return self._finish(cycle, m)

    def _mesh_distance(self, k: int) -> coal.DistanceResult:
        """Pair ``k``'s distance on its meshes, where the geometry data has placed its hulls."""
        i, j = self._pairs[k]
        gd = self.geometry_data
        geoms = self.geometry_model.geometryObjects
        f = self._mesh_functors.get(k)
        if f is None:
            a = self._meshes[k][0] or geoms[i].geometry
            b = self._meshes[k][1] or geoms[j].geometry
            f = self._mesh_functors[k] = coal.ComputeDistance(a, b)
        ta, tb = self._mesh_tf
        Ma, Mb = gd.oMg[i], gd.oMg[j]
        ta.setRotation(Ma.rotation)
        ta.setTranslation(Ma.translation)
        tb.setRotation(Mb.rotation)
        tb.setTranslation(Mb.translation)
        self.mesh_queries += 1
        res = self._mesh_res
        res.clear()
        f(ta, tb, self._mesh_req, res)
        return res


class ArmDamper(_PairDamper):
    """The arm's links against another arm's collision geometry, moving at that arm's ``J qd``.

    Reads the other arm's :class:`~vfplan_pin.engine.safety.base.SafetyCycle` (its kinematics,
    placements and commanded velocity this cycle): update every arm's cycle before any arm's
    layer computes its rows.

    Args:
        robot: This arm.
        other: The other arm's cycle.
        params: The damper's constants.
        name: For the layer's statistics.
    """

    def __init__(self, robot: Robot, other: SafetyCycle, params: DamperParams | None = None, *, name: str = "arm"):
        self.name = name
        self.other = other
        mine = robot.collision_model.geometryObjects
        theirs = other.robot.collision_model.geometryObjects
        reach = geometry_reach(robot)
        levers = geometry_levers(robot, reach)
        levers_o = geometry_levers(other.robot)
        pa, pb, fun, names, body, body_o, rho, rho_o = [], [], [], [], [], [], [], []
        for i, gi in enumerate(mine):
            if int(gi.parentJoint) <= 0:
                continue
            for j, gj in enumerate(theirs):
                pa.append(i)
                pb.append(j)
                fun.append(coal.ComputeDistance(gi.geometry, gj.geometry))
                names.append((robot.geometry_link[i], f"{other.robot.name}:{other.robot.geometry_link[j]}"))
                body.append(int(gi.parentJoint))
                body_o.append(int(gj.parentJoint))
                rho.append(float(levers[i]))
                rho_o.append(float(levers_o[j]) if int(gj.parentJoint) > 0 else 0.0)
        self._ga = np.array(pa, dtype=np.int64)
        self._gb = np.array(pb, dtype=np.int64)
        self._functors = fun
        self._req = coal.DistanceRequest()
        self._req.enable_signed_distance = True
        self._res = coal.DistanceResult()
        super().__init__(params or DamperParams(), names, robot.model.nv, body, [-1] * len(names), rho,
                         body_o=body_o, rho_o=rho_o, moving=[True] * len(names),
                         lever=reach[self._ga])
        # the other arm's shapes after this arm's in the convex table, placed from its cycle's kinematics
        ng = len(mine)
        self._convex_pairs(robot, [g.geometry for g in mine] + [g.geometry for g in theirs], pa,
                           [ng + j for j in pb])
        self._theirs = np.arange(ng, ng + len(theirs), dtype=np.int64)
        self._R_local_o = np.array([g.placement.rotation for g in theirs], float).reshape(len(theirs), 3, 3)
        self._t_local_o = np.array([g.placement.translation for g in theirs], float).reshape(len(theirs), 3)
        self._g_joint_o = np.array([int(g.parentJoint) for g in theirs], dtype=np.int64)

    def compute_qp_inequalities(self, cycle: SafetyCycle, dt: float) -> Constraint:
        """Velocity-damper rows against the other arm's links, whose witness points move at its ``J qd``."""
        if not self._functors:
            return Constraint.empty(cycle.model.nv)
        o = self.other
        n = self._candidates(cycle, o)
        if n == 0:
            return self._finish(cycle, 0, other=o)
        if o.spheres is not None and cycle.spheres is not None and self.convex:
            gjk.place_shapes(self._theirs, self._R_local_o, self._t_local_o, self._g_joint_o,
                             o.spheres.joint_rotations, o.spheres.joint_positions, self._R_world, self._t_world)
        m, left = self._measure_convex(cycle, n, other_placed=o.spheres is not None)
        res, req = self._res, self._req
        reach = self._reach
        for k in self._coal_pairs[:left].tolist():
            i, j = int(self._ga[k]), int(self._gb[k])
            res.clear()
            d = float(self._functors[k](cycle.transform(i), o.transform(j), req, res))
            self._d_lb[k] = d
            if d < reach[k]:
                self._measure(m, k, res)
                m += 1
        return self._finish(cycle, m, other=o)
