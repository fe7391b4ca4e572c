"""Validity checks that ask Coal only what the spheres cannot prove: the same answers, sooner.

:class:`FastValidity` wraps a :class:`~vfplan_pin.model.collision.CollisionChecker`
and answers its boolean question (:meth:`~vfplan_pin.model.collision.CollisionChecker.in_collision`)
in three steps (:func:`vfplan_pin.model.sphere_kernels.classify`, compiled):

1. the outer spheres (:mod:`vfplan_pin.model.spheres`) of every checked pair
   are clear of each other by more than the margin: **free**;
2. an inner sphere overlaps a primitive obstacle or another link's inner
   sphere: **in collision** (the solids Coal tests overlap);
3. otherwise the checker's own exact Coal query, unchanged.

So every answer is Coal's (``tests/test_fast_validity.py`` compares them on
many thousands of states per robot, including those OMPL asks about on
MotionBenchMaker problems).  Whole edges and paths are classified in one
compiled call (:meth:`FastValidity.motion_valid`, :meth:`FastValidity.classify_many`);
Coal then sees only their undecided states, in order, until one fails.

Pairs are the checker's own (its ``geometry_model.collisionPairs``: allowed
contacts left out, self pairs from the SRDF), obstacles are read where the
checker has them, and a moved obstacle
(:meth:`~vfplan_pin.model.collision.CollisionChecker.obstacles_moved`) is
picked up at the next query.  A robot whose joints are not revolute or
prismatic with one coordinate each is left to Coal alone (:attr:`FastValidity.supported`).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import coal
import numpy as np
import pinocchio as pin

from vfplan_pin import _jit
from vfplan_pin.model import sphere_kernels as sk
from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.model.hull_check import HullCheck
from vfplan_pin.model.obstacles import POINTS_OCTREE_RESOLUTION
from vfplan_pin.model.spheres import RobotSpheres, robot_spheres

__all__ = ["FastValidity", "fast_validity", "existing_fast_validity", "bisection_order", "joint_chain"]

_JOINT_KINDS = {"JointModelRX": sk.J_RX, "JointModelRY": sk.J_RY, "JointModelRZ": sk.J_RZ,
                "JointModelRevoluteUnaligned": sk.J_R, "JointModelPX": sk.J_PX, "JointModelPY": sk.J_PY,
                "JointModelPZ": sk.J_PZ, "JointModelPrismaticUnaligned": sk.J_P}
#: Triangles (meshes) or points (clouds) per bounding ball of an obstacle that is neither a primitive nor a hull.
CHUNK = 24


def joint_chain(model: pin.Model) -> dict[str, np.ndarray] | None:
    """The arrays of :func:`~vfplan_pin.model.sphere_kernels.forward_kinematics` for ``model``.

    ``parent``, ``kind``, ``iq`` (nj,), ``R0`` (nj, 3, 3), ``p0`` (nj, 3) (Pinocchio's joint placements) and
    ``axis`` (nj, 3); ``None`` when a joint is not revolute or prismatic with one coordinate.
    """
    nj = model.njoints
    parent = np.zeros(nj, dtype=np.int64)
    kind = np.zeros(nj, dtype=np.int64)
    axis = np.zeros((nj, 3))
    R0 = np.zeros((nj, 3, 3))
    p0 = np.zeros((nj, 3))
    iq = np.zeros(nj, dtype=np.int64)
    R0[0] = np.eye(3)
    for j in range(1, nj):
        jm = model.joints[j]
        name = jm.shortname()
        if name not in _JOINT_KINDS or jm.nq != 1:
            return None
        kind[j] = _JOINT_KINDS[name]
        if kind[j] in (sk.J_R, sk.J_P):
            axis[j] = np.asarray(jm.extract().axis, float)
        parent[j] = int(model.parents[j])
        R0[j] = model.jointPlacements[j].rotation
        p0[j] = model.jointPlacements[j].translation
        iq[j] = jm.idx_q
    return {"parent": parent, "kind": kind, "iq": iq, "R0": R0, "p0": p0, "axis": axis}


def bisection_order(nd: int) -> np.ndarray:
    """The states 1 to ``nd`` of an edge in the order OMPL's discrete motion check tests them (``nd``, midpoints)."""
    out = [nd]
    queue = [(1, nd - 1)] if nd >= 2 else []
    while queue:
        a, b = queue.pop(0)
        mid = (a + b) // 2
        out.append(mid)
        if a < mid:
            queue.append((a, mid - 1))
        if b > mid:
            queue.append((mid + 1, b))
    return np.array(out, dtype=np.int64)


def _ball_of(centres: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, float]:
    """A ball containing balls ``(centres, radii)``: centred on their bounding box [m]."""
    lo = np.min(centres - radii[:, None], axis=0)
    hi = np.max(centres + radii[:, None], axis=0)
    c = 0.5 * (lo + hi)
    return c, float(np.max(np.linalg.norm(centres - c, axis=1) + radii)) * (1 + 1e-12) + 1e-12


def _chunk_balls(points: np.ndarray, groups: list[np.ndarray], slack: float) -> tuple[np.ndarray, np.ndarray]:
    """One ball per group of ``points`` (n, k, 3 as groups of k): it contains them, plus ``slack`` [m]."""
    centres, radii = [], []
    for g in groups:
        p = points[g].reshape(-1, 3)
        c = 0.5 * (p.min(axis=0) + p.max(axis=0))
        centres.append(c)
        radii.append(float(np.max(np.linalg.norm(p - c, axis=1))) * (1 + 1e-12) + 1e-12 + slack)
    return np.array(centres).reshape(-1, 3), np.array(radii)


def _spatial_groups(keys: np.ndarray, size: int) -> list[np.ndarray]:
    """Indices of ``keys`` (n, 3) in groups of ``size`` neighbours (sorted along a space-filling order)."""
    lo, hi = keys.min(axis=0), keys.max(axis=0)
    cell = np.floor((keys - lo) / max(float(np.max(hi - lo)), 1e-9) * 1023).astype(np.int64)
    code = np.zeros(len(keys), dtype=np.int64)
    for bit in range(10):  # Morton code: interleave the bits of the three cell indices
        for ax in range(3):
            code |= ((cell[:, ax] >> bit) & 1) << (3 * bit + ax)
    order = np.argsort(code, kind="stable")
    return [order[i:i + size] for i in range(0, len(order), size)]


class FastValidity:
    """Sphere-filtered validity of one :class:`~vfplan_pin.model.collision.CollisionChecker`: Coal's answers.

    Not thread-safe (it owns scratch arrays); OMPL's checker locks around it.

    Args:
        checker: The collision checker whose question is answered (its pairs, obstacles and margins).
        spheres: The robot's fitted spheres (default :func:`~vfplan_pin.model.spheres.robot_spheres`).

    Attributes:
        supported: ``False``: the robot's joints are not all one-coordinate revolute or prismatic joints;
            every answer is then Coal's query alone.
        states: States classified by the spheres; ``coal_states``: of those, decided by Coal.
    """

    def __init__(self, checker: CollisionChecker, spheres: RobotSpheres | None = None):
        self.checker = checker
        robot = checker.robot
        self.states = 0
        self.coal_states = 0
        self._orders: dict[int, np.ndarray] = {}
        self.supported = self._build_kinematics(robot.model)
        if not self.supported:
            return
        _jit.warm_up("spheres")  # the sphere kernels, compiled (or loaded from numba's cache) once per process
        self.spheres = spheres if spheres is not None else robot_spheres(robot)
        self._build_geometry()
        self._build_pairs()
        #: the exact tier, inside the same compiled pass: the pairs the spheres leave undecided measured on the
        #: shapes themselves (:mod:`vfplan_pin.model.hull_check`)
        self.hulls = HullCheck(checker, len(self._seg_pairs["self_pairs"]))
        self._HF, self._HI = self.hulls.HF, self.hulls.HI
        self._version = -1
        self._nb = 0
        self._refresh()

    # ------------------------------------------------------------------ building
    def _build_kinematics(self, model: pin.Model) -> bool:
        chain = joint_chain(model)
        if chain is None:
            return False
        self._seg_kin = chain
        self._nj = model.njoints
        self._nq = model.nq
        return True

    def _build_geometry(self) -> None:
        """Every sphere (coarse ones first in each tree, then their fine children; bounding balls) on its joint."""
        chk = self.checker
        objs = chk.geometry_model.geometryObjects
        n_robot = len(chk.robot.collision_model.geometryObjects)
        joint_of: list[int] = []
        local: list[np.ndarray] = []
        outer: list[float] = []
        inner: list[float] = []
        child: list[tuple[int, int]] = []

        def add(j: int, c: np.ndarray, ro: np.ndarray, ri: np.ndarray, kids: np.ndarray | None = None) -> int:
            s0 = len(outer)
            joint_of.extend([j] * len(ro))
            local.extend(np.asarray(c, float).reshape(-1, 3))
            outer.extend(np.asarray(ro, float).tolist())
            inner.extend(np.asarray(ri, float).tolist())
            child.extend([(-1, -1)] * len(ro) if kids is None else [tuple(k) for k in kids])
            return s0

        def add_tree(j: int, M: pin.SE3, tree) -> tuple[int, int, np.ndarray, np.ndarray]:
            nc, nf = len(tree.coarse_outer), len(tree.fine_outer)
            if nc == 0:
                return 0, 0, np.zeros((0, 3)), np.zeros(0)
            coarse = tree.coarse @ M.rotation.T + M.translation
            fine = tree.fine @ M.rotation.T + M.translation
            c0 = len(outer)
            f0 = c0 + nc
            add(j, coarse, tree.coarse_outer, tree.coarse_inner, tree.children + f0)
            add(j, fine, tree.fine_outer, tree.fine_inner)
            assert len(outer) == f0 + nf
            return c0, c0 + nc, coarse, tree.coarse_outer

        g_solid = np.zeros((n_robot, 2), dtype=np.int64)
        g_surf = np.zeros((n_robot, 2), dtype=np.int64)
        balls: list[tuple[int, np.ndarray, float]] = []
        for i in range(n_robot):
            go = objs[i]
            j, M = int(go.parentJoint), go.placement
            gs = self.spheres.geometries[i]
            *g_solid[i], c1, r1 = add_tree(j, M, gs.solid)
            *g_surf[i], c2, r2 = add_tree(j, M, gs.surface)
            allc, allr = np.vstack([c1, c2]), np.concatenate([r1, r2])
            if len(allr) == 0:  # not fitted: Coal's own bounding ball of the geometry
                geom = go.geometry
                geom.computeLocalAABB()
                allc = M.act(np.asarray(geom.aabb_center, float))[None, :]
                allr = np.array([float(geom.aabb_radius)])
            c, r = _ball_of(allc, allr)
            balls.append((j, c, r))
        g_ball = np.array([add(j, c, np.array([r]), np.zeros(1)) for j, c, r in balls], dtype=np.int64)
        body_ball = np.full(self._nj, -1, dtype=np.int64)
        order = sorted(range(n_robot), key=lambda i: int(objs[i].parentJoint))
        body_geoms = np.zeros((self._nj, 2), dtype=np.int64)
        for j in range(self._nj):
            mine = [k for k, i in enumerate(order) if int(objs[i].parentJoint) == j]
            if not mine:
                continue
            body_geoms[j] = (mine[0], mine[-1] + 1)
            c, r = _ball_of(np.array([balls[order[k]][1] for k in mine]), np.array([balls[order[k]][2] for k in mine]))
            body_ball[j] = add(j, c, np.array([r]), np.zeros(1))
        self._n_robot = n_robot
        n = len(outer)
        self._seg_geo = {"sph_joint": np.array(joint_of, dtype=np.int64), "sph_c": np.array(local, float).reshape(n, 3),
                         "sph_r": np.array(outer), "sph_i": np.array(inner),
                         "sph_child": np.array(child, dtype=np.int64).reshape(n, 2), "g_solid": g_solid,
                         "g_surf": g_surf, "g_ball": g_ball, "body_ball": body_ball, "body_geoms": body_geoms,
                         "body_order": np.array(order, dtype=np.int64)}
        self._ns = n

    def _build_pairs(self) -> None:
        chk = self.checker
        n_robot = self._n_robot
        n_parts = len(chk.geometry_model.geometryObjects) - n_robot
        active = np.zeros((n_robot, n_parts), dtype=np.int64)
        self_pairs = []
        mesh_pairs = set(chk._self_mesh)
        for k, pair in enumerate(chk.geometry_model.collisionPairs):
            a, b = sorted((int(pair.first), int(pair.second)))
            if b >= n_robot:
                active[a, b - n_robot] = 1
            else:
                self_pairs.append((a, b, int(k in mesh_pairs)))
        objs = chk.geometry_model.geometryObjects
        body_active = np.zeros((self._nj, n_parts), dtype=np.int64)
        for i in range(n_robot):
            body_active[int(objs[i].parentJoint)] |= active[i]
        # pairs that can prove a collision (solids on both sides) first
        self_pairs.sort(key=lambda t: t[2])
        self._seg_pairs = {"active": active, "body_active": body_active,
                           "self_pairs": np.array(self_pairs, dtype=np.int64).reshape(-1, 3)}
        self._n_parts = n_parts

    def _parts(self) -> dict[str, np.ndarray]:
        """The obstacle parts where the checker has them now."""
        chk = self.checker
        objs = chk.geometry_model.geometryObjects
        n = self._n_parts
        pk = np.full(n, sk.KIND_UNKNOWN, dtype=np.int64)
        pR = np.tile(np.eye(3), (n, 1, 1))
        pt = np.zeros((n, 3))
        pp = np.zeros((n, 3))
        pb = np.zeros((n, 2), dtype=np.int64)
        pball = np.zeros((n, 4))
        bcs: list[np.ndarray] = []
        brs: list[np.ndarray] = []
        nb = 0
        point_parts = {g: ob.points for ob, gs in zip(chk.obstacles, chk._obstacle_geoms) for g in gs}
        for m in range(n):
            go = objs[self._n_robot + m]
            geom, M = go.geometry, go.placement
            pR[m], pt[m] = M.rotation, M.translation
            geom.computeLocalAABB()
            pball[m, :3] = M.act(np.asarray(geom.aabb_center, float))
            pball[m, 3] = float(geom.aabb_radius)
            swept = float(geom.getSweptSphereRadius()) if hasattr(geom, "getSweptSphereRadius") else 0.0
            if swept != 0.0:
                continue  # a rounded shape: left to Coal
            balls = None
            if isinstance(geom, coal.Box):
                pk[m], pp[m] = sk.KIND_BOX, np.asarray(geom.halfSide, float)
            elif isinstance(geom, coal.Sphere):
                pk[m], pp[m, 0] = sk.KIND_SPHERE, float(geom.radius)
            elif isinstance(geom, coal.Cylinder):
                pk[m], pp[m, :2] = sk.KIND_CYLINDER, (float(geom.radius), float(geom.halfLength))
            elif isinstance(geom, coal.Capsule):
                pk[m], pp[m, :2] = sk.KIND_CAPSULE, (float(geom.radius), float(geom.halfLength))
            elif isinstance(geom, coal.BVHModelBase) and geom.num_tris > 0:
                V = np.asarray(geom.vertices(), float) @ M.rotation.T + M.translation
                T = np.array([[t[0], t[1], t[2]] for t in (geom.tri_indices(i) for i in range(geom.num_tris))])
                tris = V[T]
                balls = _chunk_balls(tris, _spatial_groups(tris.mean(axis=1), CHUNK), 0.0)
            elif isinstance(geom, coal.OcTree) and point_parts.get(self._n_robot + m) is not None:
                pts = np.asarray(point_parts[self._n_robot + m], float)
                # an occupied voxel (side res) holds a point: each of its points is within res * sqrt(3) of it
                res = float(geom.getResolution()) if hasattr(geom, "getResolution") else POINTS_OCTREE_RESOLUTION
                balls = _chunk_balls(pts, _spatial_groups(pts, CHUNK), res * math.sqrt(3.0))
            if balls is not None:
                c, r = balls
                pk[m], pb[m] = sk.KIND_BALLS, (nb, nb + len(r))
                bcs.append(c)
                brs.append(r)
                nb += len(r)
        self._nb = nb
        return {"pk": pk, "pR": pR, "pt": pt, "pp": pp, "pb": pb, "pball": pball,
                "bc": np.vstack(bcs) if bcs else np.zeros((0, 3)), "br": np.concatenate(brs) if brs else np.zeros(0)}

    def _refresh(self) -> None:
        """(Re)lay the buffers when the checker's obstacles moved (or at the start)."""
        version = getattr(self.checker, "scene_version", 0)
        if version == self._version:
            return
        self.hulls.refresh()
        self._version = version
        seg = {**self._seg_kin, **self._seg_geo, **self._seg_pairs, **self._parts()}
        nj, ns = self._nj, self._ns
        seg.update({"R": np.zeros((nj, 3, 3)), "p": np.zeros((nj, 3)), "world": np.zeros((ns, 3)), "w": np.zeros(3),
                    "q": np.zeros(self._nq), "stamp": np.zeros(ns, dtype=np.int64), "tick": np.zeros(1, np.int64),
                    "cand": np.zeros(ns, dtype=np.int64)})
        sizes = {"nj": nj, "ns": ns, "ng": self._n_robot, "np": self._n_parts, "nb": self._nb,
                 "nsp": len(self._seg_pairs["self_pairs"]), "nq": self._nq}
        I_parts, F_parts = [np.zeros(sk.N_HEADER, dtype=np.int64)], []
        header = I_parts[0]
        off_i, off_f = sk.N_HEADER, 0
        for name in sk.SEGMENTS_I:
            a = np.ascontiguousarray(seg[name], dtype=np.int64).ravel()
            header[sk._I[name]] = off_i
            I_parts.append(a)
            off_i += len(a)
        for name in sk.SEGMENTS_F:
            a = np.ascontiguousarray(seg[name], dtype=float).ravel()
            header[sk._F[name]] = off_f
            F_parts.append(a)
            off_f += len(a)
        for name, v in sizes.items():
            header[sk._S[name]] = v
        self._I = np.concatenate(I_parts)
        self._F = np.concatenate(F_parts)

    # ------------------------------------------------------------------ queries
    def classify(self, q, margin: float = 0.0, scene_only: bool = False) -> int:
        """``VALID`` (0), ``INVALID`` (1) or ``UNDECIDED`` (2) for ``q`` [rad], clearance ``margin`` [m]."""
        if not self.supported:
            return sk.UNDECIDED
        self._refresh()
        self.states += 1
        return int(sk.classify(np.asarray(q, float), float(margin), bool(scene_only), self._F, self._I, self._HF,
                               self._HI))

    def in_collision(self, q, margin: float = 0.0, scene_only: bool = False) -> bool:
        """The checker's :meth:`~vfplan_pin.model.collision.CollisionChecker.in_collision`, the same answer."""
        r = self.classify(q, margin, scene_only)
        if r == sk.VALID:
            return False
        if r == sk.INVALID:
            return True
        return self.exact_in_collision(q, margin, scene_only)

    def exact_in_collision(self, q, margin: float = 0.0, scene_only: bool = False) -> bool:
        """Coal's answer for a state the filter left undecided (counted in ``coal_states``)."""
        self.coal_states += 1
        return self.checker.in_collision(q, margin, scene_only)

    def classify_many(self, Q, margin: float = 0.0, stop_at_invalid: bool = False,
                      scene_only: bool = False) -> np.ndarray:
        """The three-way answer of every row of ``Q`` (n, nq), in one compiled call (``UNDECIDED`` past a stop)."""
        Q = np.ascontiguousarray(Q, dtype=float)
        out = np.full(len(Q), sk.UNDECIDED, dtype=np.int64)
        if not self.supported or len(Q) == 0:
            return out
        self._refresh()
        done = sk.classify_many(Q, float(margin), bool(scene_only), self._F, self._I, self._HF, self._HI, out,
                               bool(stop_at_invalid))
        self.states += int(done)
        return out

    def first_unproven_piece(self, qa: np.ndarray, qb: np.ndarray, n_sub: int, piece: float) -> int:
        """The first of ``n_sub`` equal pieces of ``qa -> qb`` not proven free (1-based; 0: all are).

        One compiled call (:func:`~vfplan_pin.model.sphere_kernels.first_unproven_piece`); ``qa``, ``qb``:
        float arrays of ``nq``.
        """
        self._refresh()
        s = int(sk.first_unproven_piece(qa, qb, int(n_sub), float(piece), self._F, self._I, self._HF, self._HI))
        self.states += n_sub if s == 0 else s
        return s

    def in_collision_many(self, Q, margin: float = 0.0, scene_only: bool = False) -> np.ndarray:
        """:meth:`in_collision` of every row of ``Q`` (n, nq), as a boolean array (the same answers).

        One compiled call for all, then the checker's Coal query for each row the spheres leave undecided.
        """
        Q = np.ascontiguousarray(Q, dtype=float)
        status = self.classify_many(Q, margin, scene_only=scene_only)
        hit = status == sk.INVALID
        for k in np.flatnonzero(status == sk.UNDECIDED):
            hit[k] = self.exact_in_collision(Q[k], margin, scene_only)
        return hit

    def first_collision(self, Q, margin: float = 0.0, end: int | None = None) -> int:
        """The first row of ``Q[:end]`` (n, nq) in collision at ``margin`` (the checker's answer), or ``end``.

        The rows are classified in order by one compiled call up to the first one not proven free; a
        proven collision ends the scan, an undecided row goes to the checker's Coal query and the scan goes
        on after it: the same rows are asked of Coal, in the same order, as when every row is classified
        first, and nothing after the first collision is looked at.
        """
        Q = np.ascontiguousarray(Q, dtype=float)
        end = len(Q) if end is None else int(end)
        if not self.supported:
            return next((i for i in range(end) if self.checker.in_collision(Q[i], margin)), end)
        self._refresh()
        k = 0
        while k < end:
            r = int(sk.first_unproven(Q, k, end, float(margin), self._F, self._I, self._HF, self._HI))
            if r < 0:
                self.states += end - k
                return end
            i = r >> 1
            self.states += i + 1 - k
            if r & 1:
                return i
            if self.exact_in_collision(Q[i], margin):
                return i
            k = i + 1
        return end

    def motion_valid(self, q1, q2, nd: int, margin: float = 0.0,
                     decide: Callable[[np.ndarray], bool] | None = None) -> bool:
        """OMPL's discrete motion check of ``q1 -> q2`` with ``nd`` segments: are ``q2`` and the states between valid?

        The ``nd - 1`` states between, and the same answer as checking them one by one.

        The states are classified in one compiled call, in OMPL's order, up to the first one not proven
        free: a proven collision ends the check, an undecided state goes to ``decide`` (default: not
        :meth:`CollisionChecker.in_collision` at ``margin``) and the scan goes on after it.
        """
        q1 = np.asarray(q1, float)
        q2 = np.asarray(q2, float)
        nd = max(int(nd), 1)
        order = self._orders.get(nd)
        if order is None:
            order = self._orders[nd] = bisection_order(nd)
        if decide is None:
            def decide(q, m=float(margin)):
                return not self.checker.in_collision(q, m)
        if not self.supported:
            return all(decide(self._state(q1, q2, int(i), nd)) for i in order)
        self._refresh()
        k = 0
        while True:
            r = int(sk.classify_edge(q1, q2, nd, order, k, float(margin), self._F, self._I, self._HF, self._HI))
            if r < 0:
                self.states += nd - k
                return True
            pos = r >> 1
            self.states += pos + 1 - k
            if r & 1:
                return False
            self.coal_states += 1
            if not decide(self._state(q1, q2, int(order[pos]), nd)):
                return False
            k = pos + 1

    @staticmethod
    def _state(q1: np.ndarray, q2: np.ndarray, i: int, nd: int) -> np.ndarray:
        """State i of nd on the edge, exactly as OMPL's ``RealVectorStateSpace::interpolate`` makes it."""
        return q2.copy() if i == nd else q1 + (q2 - q1) * (i / nd)

    def sphere_centres(self, q) -> np.ndarray:
        """World centres (n, 3) [m] of every sphere (trees and bounding balls) at ``q`` (for tests)."""
        g = self._seg_geo
        out = np.zeros((self._ns, 3))
        k = self._seg_kin
        sk.sphere_centres(np.asarray(q, float), k["parent"], k["kind"], k["axis"], k["R0"], k["p0"], k["iq"],
                          g["sph_joint"], g["sph_c"], np.zeros((self._nj, 3, 3)), np.zeros((self._nj, 3)), out)
        return out

    @property
    def coal_share(self) -> float:
        """Share of the classified states Coal had to decide."""
        return self.coal_states / self.states if self.states else 0.0


def fast_validity(checker: CollisionChecker) -> FastValidity:
    """The :class:`FastValidity` of ``checker`` (built once, kept on the checker)."""
    fv = getattr(checker, "_fast_validity", None)
    if fv is None:
        fv = FastValidity(checker)
        checker._fast_validity = fv
    return fv


def existing_fast_validity(checker: CollisionChecker | None) -> FastValidity | None:
    """The :class:`FastValidity` of ``checker`` if one was built for it and it supports the robot, else ``None``.

    Built by :func:`fast_validity`; ``None`` also for no checker.  Nothing is fitted here: callers use
    the spheres where a planner set them up.
    """
    fv = getattr(checker, "_fast_validity", None)
    return fv if fv is not None and fv.supported else None
