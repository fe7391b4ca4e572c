"""The collision layer: exact robot-vs-scene and self-collision checks with Coal, through Pinocchio.

The robot's collision geometry (URDF primitives, meshes as convex hulls) and
every obstacle part are put in one :class:`pinocchio.GeometryModel`, with one
collision pair per (robot geometry, obstacle part) except the pairs a robot or
scenario file allows to touch (e.g. the base on the bench), plus the robot's
self-collision pairs (:attr:`~vfplan_pin.model.robot.Robot.self_pairs`, from
its SRDF; see :mod:`vfplan_pin.model.self_collision`).  Pinocchio then loops
over the pairs in C++.

The right query for each question:

* "is this state / this motion free?" is boolean, through Pinocchio's broad
  phase (:meth:`CollisionChecker.in_collision`,
  :meth:`CollisionChecker.segment_in_collision`; the naive manager, which
  measured fastest on our scenes of about 20 objects, see ``python -m
  benchmarks collision``);
* distances only where a distance is the answer: the reported clearance
  (:meth:`CollisionChecker.path_distances`), the exact-distance field,
  margins.

Boolean queries are exact to GJK's tolerance (1e-6 m): Coal's boolean ``collide`` without contact
computation counts GJK's ``Collision`` answer (the origin within the tolerance of GJK's simplex) at the
distance GJK stopped at, which can be a small positive number for shapes that penetrate deeply (Coal
3.0.3: a convex hull of the UR5's finger tip 7.76 mm deep in a table box was reported free at margin
0).  So every boolean query's security margin is at least that tolerance (``_set_boolean_request``):
GJK's ``Collision`` is then always a collision, as it is with contacts (EPA's depth), without EPA's
cost; pairs within the tolerance of touching count as touching.

Signed distances: negative values are penetration depths (Coal's EPA for
convex shapes).  Point-cloud obstacles are Coal octrees of voxel size
:data:`~vfplan_pin.model.obstacles.POINTS_OCTREE_RESOLUTION`, so their distances are
exact to the voxel, not to the point.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import coal
import numpy as np
import pinocchio as pin

from vfplan_pin._jit import njit
from vfplan_pin.model.obstacles import Obstacle
from vfplan_pin.model.robot import Robot
from vfplan_pin.model.sphere_kernels import VALID as _SPHERES_VALID

__all__ = ["Clearance", "CollisionChecker", "PathDistances", "geometry_reach", "joint_reach"]


def _chain_length(model: pin.Model, ancestor: int, joint: int) -> float:
    """Sum of the joint offsets from ``ancestor`` down to ``joint`` [m] (0 when equal)."""
    total = 0.0
    j = joint
    while j != ancestor and j > 0:
        total += float(np.linalg.norm(model.jointPlacements[j].translation))
        j = int(model.parents[j])
    return total


def geometry_reach(robot: Robot) -> np.ndarray:
    """(n_geometries, nv): how far [m] any point of each collision geometry is from each joint's origin, at most.

    0 for a joint that does not carry it; 1 for a prismatic joint that does (a point moves as fast as
    the joint).

    A point of geometry g then moves at most ``sum_i R[g, i] |qd_i|`` [m/s] (revolute joints: its
    distance to joint i's axis is at most its distance to joint i's origin).  Each geometry's
    farthest point from its parent joint is bounded by its local box's centre, placed, plus the
    box's radius; the distance from an ancestor joint by the chain of joint offsets between them.
    """
    model = robot.model
    geoms = robot.collision_model.geometryObjects
    reach = np.zeros((len(geoms), model.nv))
    for k, g in enumerate(geoms):
        geom = g.geometry
        geom.computeLocalAABB()
        j = int(g.parentJoint)
        centre = g.placement.act(np.asarray(geom.aabb_center, float))  # the box's centre in the joint frame
        reach_local = float(np.linalg.norm(centre)) + float(geom.aabb_radius)
        # every joint carrying this body: distance to that joint's origin, bounded by the chain
        while j > 0:
            iv = model.joints[j].idx_v
            reach[k, iv] = 1.0 if "Prismatic" in model.joints[j].shortname() else \
                reach_local + _chain_length(model, j, int(g.parentJoint))
            j = int(model.parents[j])
    return reach


def joint_reach(robot: Robot) -> np.ndarray:
    """Per velocity index: how far [m] any point of the robot's collision geometry is from that joint's origin.

    At most (:func:`geometry_reach`, the largest over the geometries): a point of the robot moves
    at most ``sum_i r_i |qd_i|`` [m/s].
    """
    reach = geometry_reach(robot)
    return reach.max(axis=0) if len(reach) else np.zeros(robot.model.nv)


def _set_boolean_request(req: coal.CollisionRequest, margin: float) -> coal.CollisionRequest:
    """Set ``req`` for an exact boolean query at security margin ``margin`` [m] (in place; returned).

    The margin is at least GJK's tolerance (1e-6 m): when GJK stops within its tolerance of the origin
    (``Collision``: the shapes touch or penetrate, or are within the tolerance of touching) without
    contacts, Coal keeps GJK's remaining distance ``d`` (``0 <= d <= tolerance``) and ``d - margin``
    decides, so at margin 0 a deep penetration can be reported free (Coal 3.0.3); at the tolerance it
    is a collision, as with contacts (EPA's distance is never positive), without running EPA.  A pair
    GJK proves apart is more than the tolerance apart, so it stays free.
    """
    req.security_margin = max(float(margin), float(req.gjk_tolerance))
    req.enable_contact = False
    return req


@njit(warm="(f8[::1], f8[::1], f8[::1])")
def _sweep_bound(radii, qa, qb):
    """``sum_i r_i |qb_i - qa_i|`` [m]: how far any point of the robot moves along qa -> qb at most."""
    s = 0.0
    for i in range(qa.shape[0]):
        s += radii[i] * abs(qb[i] - qa[i])
    return s


@njit(warm="(f8[::1], f8[:, ::1], f8[:, ::1], f8[::1])")
def _sweep_bounds(radii, qa, qb, out):
    """:func:`_sweep_bound` of every row pair, into ``out`` (the same sums in the same order)."""
    for k in range(qa.shape[0]):
        out[k] = _sweep_bound(radii, qa[k], qb[k])


@dataclass(frozen=True)
class Clearance:
    """The closest checked pair at one configuration.

    Attributes:
        distance: Signed distance [m]; negative when they penetrate.
        link: Robot link name.
        obstacle: Obstacle name, or for a self-collision pair the other link's name.
        self_collision: The pair is two links of the robot.
    """

    distance: float
    link: str
    obstacle: str
    self_collision: bool = False

    def describe(self) -> str:
        """``link touches obstacle`` / ``link touches link (self-collision)``, with the depth."""
        what = f"{self.link} touches {self.obstacle}" + (" (self-collision)" if self.self_collision else "")
        if self.distance < 0.0:
            return f"{what}, depth {-self.distance * 1000:.1f} mm"
        return what


class PathDistances(NamedTuple):
    """Exact distances along a path (:meth:`CollisionChecker.path_distances`).

    Attributes:
        overall: (N,) smallest signed distance over every checked pair, self-collision included [m].
        per_body: (N, n_bodies) smallest distance of each moving body to the scene [m].
        self_distance: (N,) smallest distance between two links of the robot [m] (``inf``: no pair).
    """

    overall: np.ndarray
    per_body: np.ndarray
    self_distance: np.ndarray


class CollisionChecker:
    """Exact clearance between a robot and a fixed scene.

    Build one per (robot, scene) and share it: it owns its Pinocchio and Coal
    data and broad-phase managers (not thread-safe; OMPL's validity checker
    locks around it).

    Args:
        robot: The robot (its model is shared; this checker owns its Data).
        obstacles: The scene.
        allowed_contacts: Extra (link, obstacle) pairs that may touch; the
            robot's own ``allowed_contacts`` are always included.
        self_collision: Also check the robot's self-collision pairs (default).
    """

    def __init__(self, robot: Robot, obstacles: Sequence[Obstacle],
                 allowed_contacts: Iterable[tuple[str, str]] = (), self_collision: bool = True):
        self.robot = robot
        self.obstacles = list(obstacles)
        allowed = set(robot.allowed_contacts) | set(allowed_contacts)
        gm = pin.GeometryModel()
        self._links: list[str] = []
        joints: list[int] = []
        for g, link in zip(robot.collision_model.geometryObjects, robot.geometry_link):
            gm.addGeometryObject(pin.GeometryObject(g))
            self._links.append(link)
            joints.append(int(g.parentJoint))
        n_robot = len(self._links)
        self._obstacle_of: list[str] = []
        ob_index: list[int] = []
        #: per obstacle: the geometry indices of its parts (for :meth:`obstacles_moved`)
        self._obstacle_geoms: list[list[int]] = []
        for oi, ob in enumerate(self.obstacles):
            geoms = []
            for k, (shape, pl) in enumerate(zip(ob.shapes, ob.placements)):
                go = pin.GeometryObject(f"obstacle:{ob.name}:{k}", 0, 0, pl, shape)
                geoms.append(gm.addGeometryObject(go))
                self._obstacle_of.append(ob.name)
                ob_index.append(oi)
            self._obstacle_geoms.append(geoms)
        self._pair_names: list[tuple[str, str]] = []
        pair_joint, pair_obstacle = [], []
        for i in range(n_robot):
            for j, oname in enumerate(self._obstacle_of):
                if (self._links[i], oname) in allowed:
                    continue
                gm.addCollisionPair(pin.CollisionPair(i, n_robot + j))
                self._pair_names.append((self._links[i], oname))
                pair_joint.append(joints[i])
                pair_obstacle.append(ob_index[j])
        n_scene = len(self._pair_names)
        if self_collision:
            for i, j in robot.self_pairs:
                gm.addCollisionPair(pin.CollisionPair(i, j))
                self._pair_names.append((self._links[i], self._links[j]))
                pair_joint.append(-1)
                pair_obstacle.append(-1)
        #: per collision pair: the robot joint whose body it is on, and the obstacle index (-1, -1: self pair)
        self.pair_joint = np.array(pair_joint, dtype=int)
        self.pair_obstacle = np.array(pair_obstacle, dtype=int)
        #: per collision pair: is it a self-collision pair (two links of the robot)
        self.is_self_pair = np.arange(len(self._pair_names)) >= n_scene
        #: the self-collision pairs checked, as distinct (link, link) names
        self.self_pair_names = tuple(dict.fromkeys(self._pair_names[n_scene:]))
        # self pairs whose hulls stand for meshes: decided by the meshes when the hulls touch
        self._self_mesh: dict[int, tuple[object, object, int, int]] = {}
        if self_collision:
            geoms = robot.collision_model.geometryObjects
            for k, (i, j) in enumerate(robot.self_pairs):
                if i in robot.meshes or j in robot.meshes:
                    self._self_mesh[n_scene + k] = (robot.meshes.get(i, geoms[i].geometry),
                                                    robot.meshes.get(j, geoms[j].geometry), i, j)
        self._self_mesh_index = np.array(sorted(self._self_mesh), dtype=int)
        self._mesh_tf = (coal.Transform3s(), coal.Transform3s())
        self._mesh_requests: dict[float, coal.CollisionRequest] = {}
        self._mesh_result = coal.CollisionResult()
        self._is_mesh_pair = np.isin(np.arange(len(self._pair_names)), self._self_mesh_index)
        #: the moving bodies (joint ids) that have collision geometry, in order
        self.body_joints = tuple(sorted({j for j in joints if j > 0}))
        self.geometry_model = gm
        #: bumped by :meth:`obstacles_moved` (filters that copy the obstacles' poses re-read them)
        self.scene_version = 0
        self._sweep: tuple[np.ndarray, object] | None = None
        #: the proven sphere filter of this checker (a :class:`~vfplan_pin.model.fast_validity.FastValidity`,
        #: set by :func:`~vfplan_pin.model.fast_validity.fast_validity`), which :meth:`segment_in_collision` asks
        #: first; ``None``: Coal alone
        self._fast_validity: Any = None
        #: per security margin: (geometry data, broad phase, callback) of the boolean queries
        self._margin_tools: dict[tuple[float, bool], tuple[pin.GeometryData, Any, Any]] = {}
        self.data = robot.model.createData()
        self.geometry_data = pin.GeometryData(gm)
        for req in self.geometry_data.distanceRequests:
            req.enable_signed_distance = True  # negative distances are penetration depths
        for req in self.geometry_data.collisionRequests:
            _set_boolean_request(req, 0.0)  # exact to GJK's tolerance (see the module's docstring)

    @property
    def n_pairs(self) -> int:
        """The number of checked pairs (robot against obstacles, and the SRDF's self pairs)."""
        return len(self._pair_names)

    def obstacles_moved(self, indices: Sequence[int]) -> None:
        """Copy the current placements of obstacles ``indices`` into the geometry model (in place).

        Called by a :class:`~vfplan_pin.model.scene_motion.MovingScene` after it moved them; every
        query after this (boolean, distances, the broad phase) sees the obstacles where they are now.
        """
        objs = self.geometry_model.geometryObjects
        self.scene_version += 1  # a sphere filter over this checker reads the obstacles again
        for oi in indices:
            for g, pl in zip(self._obstacle_geoms[oi], self.obstacles[oi].placements, strict=True):
                objs[g].placement = pl

    def pair_bounds(self, q: np.ndarray) -> tuple[Clearance, np.ndarray]:
        """:meth:`clearance` at ``q`` and every checked pair's distance [m], a lower bound each.

        Exact for every pair nearer than the least; a mesh-backed self pair may keep its hulls'
        distance, which is never more than its meshes'.
        """
        c = self.clearance(q)
        if not self._pair_names:
            return c, np.zeros(0)
        d = self._distance_array()
        if self._self_mesh:
            d = self._refined(d, ~self._is_mesh_pair)
        return c, d

    def pair_geometries(self) -> tuple[np.ndarray, np.ndarray]:
        """Per checked pair: the robot geometry index of its first body, and of its second (-1: an obstacle)."""
        n_robot = len(self._links)
        first, second = [], []
        for cp in self.geometry_model.collisionPairs:
            first.append(int(cp.first))
            second.append(int(cp.second) if int(cp.second) < n_robot else -1)
        return np.array(first, dtype=int), np.array(second, dtype=int)

    def clearance(self, q: np.ndarray) -> Clearance:
        """Minimum signed distance over all checked pairs at ``q``."""
        if not self._pair_names:
            return Clearance(float("inf"), "", "")
        k = pin.computeDistances(self.robot.model, self.data, self.geometry_model, self.geometry_data,
                                 np.asarray(q, float))
        d = float(self.geometry_data.distanceResults[k].min_distance)
        if k in self._self_mesh:  # the closest hulls stand for meshes: the meshes decide
            dist = self._refined(self._distance_array(), ~self._is_mesh_pair)
            k = int(np.argmin(dist))
            d = float(dist[k])
        link, ob = self._pair_names[k]
        return Clearance(d, link, ob, bool(self.is_self_pair[k]))

    def _distance_array(self) -> np.ndarray:
        return np.fromiter((r.min_distance for r in self.geometry_data.distanceResults), float,
                           count=len(self._pair_names))

    def _refined(self, d: np.ndarray, exact: np.ndarray) -> np.ndarray:
        """``d`` with its minimum made exact on the meshes: the least of ``d[exact]`` and the self pairs' meshes.

        A hull's distance is a lower bound of its mesh's, so the mesh-backed self pairs are measured on
        their meshes in ascending hull distance until the next hull is no nearer than the least exact
        distance found (``exact``: the pairs whose distance counts and is exact already). Pairs left
        unmeasured keep their hull distance, which is at least that minimum.
        """
        best = float(d[exact].min()) if exact.any() else float("inf")
        ks = self._self_mesh_index
        for k in ks[np.argsort(d[ks], kind="stable")].tolist():
            if d[k] >= best:
                break
            d[k] = self._mesh_distance(k)
            best = min(best, float(d[k]))
        return d

    def _mesh_poses(self, k: int, gd: pin.GeometryData | None = None):
        """The meshes of self pair ``k`` and their placements (Coal transforms of this checker, reused)."""
        a, b, i, j = self._self_mesh[k]
        oMg = (gd or self.geometry_data).oMg
        Ma, Mb = oMg[i], oMg[j]
        ta, tb = self._mesh_tf
        ta.setRotation(Ma.rotation)
        ta.setTranslation(Ma.translation)
        tb.setRotation(Mb.rotation)
        tb.setTranslation(Mb.translation)
        return a, ta, b, tb

    def _mesh_collides(self, k: int, gd: pin.GeometryData | None = None, margin: float = 0.0) -> bool:
        """Do the meshes of self pair ``k`` touch, or come within ``margin`` [m]?

        With a margin, a boolean query with Coal's security margin: ``False`` proves the margin on the
        true shapes, about 13x cheaper than the meshes' distance on the UR5 (the same answer on 1,600
        pairs tried).  The request per margin and the result are this checker's own, reused (an online
        loop asks every cycle).
        """
        a, ta, b, tb = self._mesh_poses(k, gd)
        req = self._mesh_requests.get(margin)
        if req is None:
            req = self._mesh_requests[margin] = _set_boolean_request(coal.CollisionRequest(), margin)
        res = self._mesh_result
        res.clear()
        return coal.collide(a, ta, b, tb, req, res) > 0

    def _mesh_distance(self, k: int, gd: pin.GeometryData | None = None) -> float:
        if self._mesh_collides(k, gd):
            return 0.0  # touching or penetrating (mesh-mesh depth is not computed): not free
        a, ta, b, tb = self._mesh_poses(k, gd)
        return float(coal.distance(a, ta, b, tb, coal.DistanceRequest(), coal.DistanceResult()))

    def pair_distances(self, q: np.ndarray) -> list[tuple[str, str, float]]:
        """Signed distance of every checked (link, obstacle) pair at ``q``."""
        pin.computeDistances(self.robot.model, self.data, self.geometry_model, self.geometry_data,
                             np.asarray(q, float))
        return [(a, b, float(r.min_distance))
                for (a, b), r in zip(self._pair_names, self.geometry_data.distanceResults)]

    def in_collision(self, q: np.ndarray, margin: float = 0.0, scene_only: bool = False) -> bool:
        """True when any checked pair touches or penetrates at ``q`` (boolean, through the broad phase).

        Exact to GJK's tolerance: a pair within 1e-6 m of touching counts as touching (see the module's
        docstring: Coal's own boolean query at margin 0 can call a deep penetration free).

        With ``margin`` [m] > 0: when any pair is closer than ``margin`` (Coal's security margin; a
        query as cheap as the plain one), i.e. ``False`` proves a clearance of at least ``margin``.
        ``scene_only``: the robot against the scene alone, no self-collision pair.
        """
        if not self._pair_names:
            return False
        key = (margin, scene_only)
        tool = self._margin_tools.get(key)
        if tool is None:
            gd = self.geometry_data
            if margin != 0.0 or scene_only:
                gd = pin.GeometryData(self.geometry_model)
                for req in gd.collisionRequests:
                    _set_boolean_request(req, margin)
                if scene_only:
                    for pair in np.flatnonzero(self.is_self_pair).tolist():
                        gd.deactivateCollisionPair(pair)
            # the broad phase inflates each object's box by its pairs' security margin
            tool = self._margin_tools[key] = (
                gd, pin.BroadPhaseManager_NaiveCollisionManager(self.robot.model, self.geometry_model, gd),
                pin.CollisionCallBackDefault(self.geometry_model, gd, True))
        gd, bp, cb = tool
        q = np.asarray(q, float)
        if not self._self_mesh or scene_only:
            return bool(pin.computeCollisions(self.robot.model, self.data, bp, q, True))
        # the first colliding pair; while it is a self pair whose hulls touch but whose meshes do not,
        # set it aside and ask the broad phase again (the placements stay as updated)
        hit = pin.computeCollisions(self.robot.model, self.data, bp, cb, q)
        if not hit:
            return False
        aside = []
        try:
            while hit:
                k = int(cb.collisionPairIndex)
                # a mesh-backed self pair: do its meshes touch, or come within the margin?
                if k not in self._self_mesh or self._mesh_collides(k, gd, margin):
                    return True
                gd.deactivateCollisionPair(k)
                aside.append(k)
                hit = pin.computeCollisions(bp, cb)
            return False
        finally:
            for k in aside:
                gd.activateCollisionPair(k)

    #: Security margin [m] of :meth:`segment_in_collision`'s one-call test.
    SWEEP_MARGIN = 0.02

    def segment_in_collision(self, qa: np.ndarray, qb: np.ndarray, resolution: float = 0.01) -> bool:
        """Does the straight joint motion qa -> qb touch anything?

        No point of the robot moves further than ``B = sum_i r_i |qb_i - qa_i|``
        during the motion (``r_i``: the largest distance from joint i to any
        geometry it carries).  The motion is cut into ``ceil(B / m)`` equal
        pieces (``m`` = :data:`SWEEP_MARGIN`); a piece whose end configuration,
        with the robot inflated by ``m``, touches nothing is free as a whole
        (one broad-phase call).  A piece whose inflated end touches something
        is tested exactly at its end and at configurations ``resolution`` [rad]
        apart (Euclidean, as OMPL's motion checks).

        The bound holds for a self pair too: the relative motion of two links comes from the
        joints between them, each counted once in ``B``.  With the robot's fitted spheres
        (:attr:`_fast_validity`), a piece whose end has every outer sphere more than the piece's
        own bound ``B / ceil(B / m)`` (at most ``m``) from everything it is checked against is
        free without the broad phase (the spheres contain the geometry), and the exact tests
        go through the same filter (the same answers as Coal's).
        """
        qa = np.asarray(qa, float)
        qb = np.asarray(qb, float)
        if not self._pair_names:
            return False
        if self._sweep is None:
            self._sweep = self._build_sweep()
        radii, bp_margin = self._sweep
        model, data = self.robot.model, self.data
        fv = self._fast_validity
        if fv is not None and not fv.supported:
            fv = None
        exact = self.in_collision if fv is None else fv.in_collision
        bound = _sweep_bound(radii, qa, qb)
        n_sub = max(1, int(math.ceil(bound / self.SWEEP_MARGIN - 1e-12)))
        piece = bound / n_sub  # how far any point moves along one piece, relative to any other link too [m]
        first = 1
        if fv is not None:  # the pieces before the first one whose end the outer spheres do not prove clear
            first = fv.first_unproven_piece(qa, qb, n_sub, piece)
            if first == 0:
                return False
        d = qb - qa
        sub = d / n_sub
        m = max(1, int(math.ceil(math.sqrt(float(sub @ sub)) / resolution - 1e-12)))
        for s in range(first, n_sub + 1):
            q_end = qb if s == n_sub else qa + s * sub
            if fv is not None and s > first and fv.classify(q_end, piece) == _SPHERES_VALID:
                continue  # the whole piece is free (proven by the outer spheres)
            if not pin.computeCollisions(model, data, bp_margin, q_end, True):
                continue  # the whole piece is free
            if exact(q_end):
                return True
            q0 = qa + (s - 1) * sub
            if any(exact(q0 + (k / m) * sub) for k in range(1, m)):
                return True
        return False

    def sweep_bound(self, qa: np.ndarray, qb: np.ndarray) -> float:
        """An upper bound [m] on how far any point of the robot moves along the straight motion qa -> qb."""
        if self._sweep is None:
            self._sweep = self._build_sweep()
        return float(_sweep_bound(self._sweep[0], np.asarray(qa, float), np.asarray(qb, float)))

    def sweep_bounds(self, qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
        """:meth:`sweep_bound` of every row pair of ``qa`` and ``qb`` (n, nq) [m], in one compiled call."""
        if self._sweep is None:
            self._sweep = self._build_sweep()
        qa = np.ascontiguousarray(qa, dtype=float)
        qb = np.ascontiguousarray(qb, dtype=float)
        out = np.empty(len(qa))
        _sweep_bounds(self._sweep[0], qa, qb, out)
        return out

    def _build_sweep(self) -> tuple[np.ndarray, object]:
        model = self.robot.model
        radii = joint_reach(self.robot)
        gd = pin.GeometryData(self.geometry_model)
        for req in gd.collisionRequests:
            _set_boolean_request(req, self.SWEEP_MARGIN)
        # the broad phase inflates each object's box by its pairs' security margin; it refers to ``gd``
        # without owning it, so the checker keeps it alive
        self._sweep_data = gd
        return radii, pin.BroadPhaseManager_NaiveCollisionManager(model, self.geometry_model, gd)

    def path_clearance(self, path: np.ndarray) -> np.ndarray:
        """Minimum signed distance [m] at every configuration of ``path`` (N, nq)."""
        return np.array([self.clearance(q).distance for q in np.asarray(path, float)])

    def path_distances(self, path: np.ndarray) -> PathDistances:
        """Exact distances along a path, one ``computeDistances`` per configuration (see :class:`PathDistances`)."""
        path = np.asarray(path, float)
        nb = len(self.body_joints)
        overall = np.full(len(path), np.inf)
        per_body = np.full((len(path), nb), np.inf)
        self_d = np.full(len(path), np.inf)
        if not self._pair_names:
            return PathDistances(overall, per_body, self_d)
        masks = [self.pair_joint == j for j in self.body_joints]
        is_self = self.is_self_pair
        any_self = bool(is_self.any())
        for i, q in enumerate(path):
            pin.computeDistances(self.robot.model, self.data, self.geometry_model, self.geometry_data, q)
            d = self._distance_array()
            if self._self_mesh:  # the least self distance exact on the meshes (and with it the overall one)
                d = self._refined(d, is_self & ~self._is_mesh_pair)
            overall[i] = d.min()
            if any_self:
                self_d[i] = d[is_self].min()
            for k, m in enumerate(masks):
                if m.any():
                    per_body[i, k] = d[m].min()
        return PathDistances(overall, per_body, self_d)
