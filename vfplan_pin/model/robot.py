"""Robots: kinematics, inertias and collision geometry of a manipulator, plus its 3D-F2 covers.

One :class:`pinocchio.Model` per robot is shared; every consumer creates its
own ``Data``.  Robot collision meshes are replaced by their convex hulls (Coal
BVH meshes are about 50x slower in distance queries); a hull contains its mesh,
so distances are conservative.  Robot files are read by
:mod:`vfplan_pin.io.robot_file`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

__all__ = ["EllipsoidSpec", "Robot", "hull_geometries", "place_robot", "reach_bound"]


@dataclass(frozen=True, kw_only=True)
class EllipsoidSpec:
    """A D_min ellipsoid on a link (paper Fig. 2, eqs (8)-(11)).

    Attributes:
        name: Label for reports.
        frame: Pinocchio frame (usually a URDF link) the foci are given in.
        p1, p2: The foci P1, P2 in that frame [m].
        kp: Kp > 1; the major axis of D_min is Kp * |P1 P2| [-].
    """

    name: str
    frame: str
    p1: tuple[float, float, float]
    p2: tuple[float, float, float]
    kp: float


class Robot:
    """A manipulator ready for planning.

    One :class:`pinocchio.Model` is shared; every consumer creates its own
    ``Data`` (``robot.model.createData()``).

    Attributes:
        name: Robot name.
        model: Pinocchio model of the planned joints (locked joints removed).
        collision_model, visual_model: Pinocchio geometry models (meshes as convex hulls).
        ee_frame: End-effector frame name; ``ee_frame_id`` its id.
        vmax: Maximum end-effector linear speed Vmax [m/s], eq (10).
        ellipsoids: The 3D-F2 covers.
        ellipsoid_joint: Parent joint id per ellipsoid.
        ellipsoid_foci: Foci in the parent joint frame, shape (n_ell, 2, 3) [m].
        lower, upper: Joint position limits [rad].
        velocity_limit: Joint speed limits [rad/s] (from the URDF).
        allowed_contacts: Pairs (robot link, obstacle name) allowed to touch.
        source: The robot file it was loaded from.
        self_pairs: The self-collision pairs checked, as indices into ``collision_model``'s geometries
            (see :mod:`vfplan_pin.model.self_collision`); empty: no self-collision check.
        srdf: The SRDF they come from, if any.
        meshes: The original meshes of hull-replaced geometries (:func:`hull_geometries`).
    """

    def __init__(self, *, name: str, model: pin.Model, collision_model: pin.GeometryModel,
                 visual_model: pin.GeometryModel, ee_frame: str, vmax: float,
                 ellipsoids: tuple[EllipsoidSpec, ...], allowed_contacts: frozenset[tuple[str, str]],
                 source: str, extra: dict | None = None, self_pairs: tuple[tuple[int, int], ...] = (),
                 srdf: str | None = None, meshes: dict[int, object] | None = None):
        self.name = name
        self.model = model
        self.collision_model = collision_model
        self.visual_model = visual_model
        self.ee_frame = ee_frame
        self.vmax = float(vmax)
        self.ellipsoids = ellipsoids
        self.allowed_contacts = allowed_contacts
        self.source = source
        self.extra = extra or {}
        self.self_pairs = tuple((int(a), int(b)) for a, b in self_pairs)
        self.srdf = srdf
        # the original BVH mesh of each collision geometry replaced by its hull, by geometry index
        self.meshes = dict(meshes or {})
        self.ee_frame_id = model.getFrameId(ee_frame)
        fr = model.frames[self.ee_frame_id]
        self.ee_joint = int(fr.parentJoint)
        self.ee_offset = np.array(fr.placement.translation)
        joints, foci = [], []
        for e in ellipsoids:
            f = model.frames[model.getFrameId(e.frame)]
            joints.append(int(f.parentJoint))
            foci.append([f.placement.act(np.asarray(e.p1, float)), f.placement.act(np.asarray(e.p2, float))])
        self.ellipsoid_joint = tuple(joints)
        self.ellipsoid_foci = np.array(foci, dtype=float).reshape(len(ellipsoids), 2, 3)
        # the foci as operational frames, so one updateFramePlacements places them all
        ids = []
        for k, (j, (f1, f2)) in enumerate(zip(joints, self.ellipsoid_foci)):
            pair = []
            for n, f in ((1, f1), (2, f2)):
                name = f"vfplan_ellipsoid{k}_p{n}"
                if not model.existFrame(name):
                    model.addFrame(pin.Frame(name, j, pin.SE3(np.eye(3), f), pin.FrameType.OP_FRAME))
                pair.append(model.getFrameId(name))
            ids.append(tuple(pair))
        self.ellipsoid_frame_ids = tuple(ids)
        self.lower = np.array(model.lowerPositionLimit, dtype=float)
        self.upper = np.array(model.upperPositionLimit, dtype=float)
        self.velocity_limit = np.array(model.velocityLimit, dtype=float)
        self.joint_names = tuple(model.names[1:])
        # the link (body frame) name of each collision geometry
        self.geometry_link = tuple(
            _geometry_link(model, g) for g in collision_model.geometryObjects
        )

    @property
    def nq(self) -> int:
        """Number of planned joints."""
        return self.model.nq

    def ee_position(self, q: np.ndarray, data: pin.Data | None = None) -> np.ndarray:
        """End-effector position [m] in the world, eq (23)."""
        data = data or self.model.createData()
        pin.forwardKinematics(self.model, data, np.asarray(q, float))
        return data.oMi[self.ee_joint].act(self.ee_offset)

    def within_limits(self, q: np.ndarray, tol: float = 1e-9) -> bool:
        """Is ``q`` [rad] within the joint limits (to ``tol``)?"""
        q = np.asarray(q, float)
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, nq={self.nq}, ee={self.ee_frame!r}, ellipsoids={len(self.ellipsoids)})"


def _geometry_link(model: pin.Model, g: pin.GeometryObject) -> str:
    pf = int(g.parentFrame)
    if 0 <= pf < len(model.frames):
        fr = model.frames[pf]
        # walk fixed frames up to their body
        while fr.type != pin.FrameType.BODY and fr.parentFrame != pf and fr.parentFrame < len(model.frames):
            pf = int(fr.parentFrame)
            fr = model.frames[pf]
        return fr.name
    return model.names[int(g.parentJoint)]


def hull_geometries(gm: pin.GeometryModel) -> dict[int, object]:
    """Replace every BVH mesh by its convex hull (in place); the original meshes, by geometry index.

    The meshes are kept for self-collision: two hulls of neighbouring links can
    overlap where their meshes do not (a curved forearm's hull covers the space
    the wrist folds into), so a self pair whose hulls touch is decided by the
    meshes (see :mod:`vfplan_pin.model.collision`).
    """
    meshes: dict[int, object] = {}
    for i, g in enumerate(gm.geometryObjects):
        geom = g.geometry
        if hasattr(geom, "buildConvexHull") and hasattr(geom, "num_tris"):
            geom.buildConvexHull(True, "Qt")
            meshes[i] = geom
            g.geometry = geom.convex
    return meshes


def reach_bound(robot: Robot) -> tuple[float, np.ndarray]:
    """An upper bound on the end-effector's distance from the first joint's origin [m].

    The sum of the joint-to-joint offsets after the first joint plus the
    end-effector offset; no configuration can reach further.

    Returns:
        ``(reach [m], the first joint's origin [m])``.
    """
    m = robot.model
    base = np.asarray(m.jointPlacements[1].translation, float)
    total = sum(float(np.linalg.norm(m.jointPlacements[j].translation)) for j in range(2, m.njoints))
    total += float(np.linalg.norm(robot.ee_offset))
    return total, base


def place_robot(robot: Robot, base: pin.SE3, name: str | None = None) -> Robot:
    """A copy of ``robot`` standing at ``base`` (the world pose of its root frame); ``robot`` is unchanged.

    The base SE3 is applied once, to the Pinocchio model: every joint whose parent is the universe
    gets ``base * jointPlacement``, and every frame and geometry object (collision and visual)
    attached to the universe joint (but the world frame itself) gets ``base * placement``.
    Everything hung on a joint (the links, their geometry, the ellipsoid foci P1, P2 of
    eqs (8)-(9), the end-effector) moves along, so ``FK_placed(q) = base * FK(q)`` for every frame [m, rad].

    Args:
        robot: The robot as loaded (its model, shared and cached, is copied, not edited).
        base: World pose of the robot's base [m].
        name: The copy's name (default the robot's).
    """
    model = pin.Model(robot.model)
    for j in range(1, model.njoints):
        if int(model.parents[j]) == 0:
            model.jointPlacements[j] = base * model.jointPlacements[j]
    for i in range(1, len(model.frames)):  # frame 0 is the world itself ("universe"): it stays
        f = model.frames[i]
        if int(f.parentJoint) == 0:
            f.placement = base * f.placement
            model.frames[i] = f  # the list hands out copies
    geoms = []
    for gm in (robot.collision_model, robot.visual_model):
        copy = pin.GeometryModel()
        for g in gm.geometryObjects:
            go = pin.GeometryObject(g)  # shares the Coal geometry (never modified)
            if int(go.parentJoint) == 0:
                go.placement = base * go.placement
            copy.addGeometryObject(go)
        for pair in gm.collisionPairs:
            copy.addCollisionPair(pin.CollisionPair(pair.first, pair.second))
        geoms.append(copy)
    return Robot(name=name or robot.name, model=model, collision_model=geoms[0], visual_model=geoms[1],
                 ee_frame=robot.ee_frame, vmax=robot.vmax, ellipsoids=robot.ellipsoids,
                 allowed_contacts=robot.allowed_contacts, source=robot.source,
                 extra={**robot.extra, "base": base.homogeneous.tolist()}, self_pairs=robot.self_pairs,
                 srdf=robot.srdf, meshes=robot.meshes)
