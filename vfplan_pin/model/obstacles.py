"""Obstacles: specifications (what a scenario says) and Coal geometry (what we compute with).

Every obstacle is made of one or more convex *parts* (Coal shapes with a world
pose), or of a point cloud.  A ``plate`` (a box with rectangular through-holes)
is decomposed exactly into boxes.  Coal objects are kept referenced by their
:class:`Obstacle` for as long as it lives: a temporary Coal shape passed to C++
and then dropped by Python is freed under Coal's feet and crashes later.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from vfplan_pin.errors import ScenarioError
from vfplan_pin.model.motion import Motion

__all__ = [
    "Pose",
    "ObstacleSpec",
    "Obstacle",
    "OBSTACLE_TYPES",
    "MAX_POINTS",
    "MAX_MESH_TRIANGLES",
    "build_obstacle",
    "plate_boxes",
    "obstacle_poses",
]

#: The obstacle types a scenario may give (``obstacles[i].type``).
OBSTACLE_TYPES: tuple[str, ...] = ("box", "plate", "sphere", "cylinder", "capsule", "mesh", "points")

#: Documented caps on hostile sizes: a larger cloud or mesh is refused with an InputError.
MAX_POINTS = 2_000_000
MAX_MESH_TRIANGLES = 500_000

#: Voxel size [m] of the Coal octree used for exact checks against point clouds.
POINTS_OCTREE_RESOLUTION = 0.005


@dataclass(frozen=True, kw_only=True)
class Pose:
    """A rigid placement in the world: position [m] and unit quaternion (x, y, z, w)."""

    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quaternion: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)

    def __post_init__(self) -> None:
        q = np.asarray(self.quaternion, dtype=float)
        n = float(np.linalg.norm(q))
        if not (len(q) == 4 and np.all(np.isfinite(q)) and n > 1e-9):
            raise ValueError("Pose.quaternion: expected 4 finite numbers, not all zero")
        object.__setattr__(self, "quaternion", tuple(float(x) for x in q / n))
        object.__setattr__(self, "position", tuple(float(x) for x in self.position))

    @property
    def rotation(self) -> np.ndarray:
        """The rotation matrix of the quaternion (world from local)."""
        x, y, z, w = self.quaternion
        return pin.Quaternion(w, x, y, z).matrix()

    def se3(self) -> pin.SE3:
        """The pose as a Pinocchio ``SE3``."""
        return pin.SE3(self.rotation, np.asarray(self.position, dtype=float))

    @classmethod
    def from_matrix(cls, position: np.ndarray, rotation: np.ndarray) -> Pose:
        """The pose of a position [m] and a rotation matrix."""
        x, y, z, w = (float(c) for c in pin.Quaternion(np.asarray(rotation, dtype=float)).coeffs())  # Eigen: xyzw
        px, py, pz = (float(c) for c in position)
        return cls(position=(px, py, pz), quaternion=(x, y, z, w))


@dataclass(frozen=True, kw_only=True)
class ObstacleSpec:
    """One obstacle as a scenario declares it.  Sizes are full extents [m].

    Attributes:
        name: Unique name (used in allowed-contact lists and reports).
        type: One of :data:`OBSTACLE_TYPES`.
        pose: World placement of the obstacle's local frame (its centre).
        size: box / plate full extents (x, y, z) [m].
        radius: sphere, cylinder, capsule radius [m].
        length: cylinder, capsule length along local z [m].
        holes: plate holes, ((cy, cz), (w, h)) each, relative to the plate centre [m].
        file: mesh or points file (absolute, resolved by the scenario loader).
        scale: mesh scale (3 factors).
        motion: How the obstacle moves (:mod:`vfplan_pin.model.motion`), a
            displacement from ``pose``; ``None``: static.
    """

    name: str
    type: str
    pose: Pose = field(default_factory=Pose)
    size: tuple[float, float, float] | None = None
    radius: float | None = None
    length: float | None = None
    holes: tuple[tuple[tuple[float, float], tuple[float, float]], ...] = ()
    file: str | None = None
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    motion: Motion | None = None

    def pose_at(self, t: float) -> Pose:
        """The world pose at time ``t`` [s] from the start of the motion (static: :attr:`pose`).

        Raises:
            ConfigError: ``t`` negative or not finite (a moving obstacle).
        """
        if self.motion is None:
            return self.pose
        p, r = self.motion.pose(t, self.pose.position, self.pose.rotation)
        return Pose.from_matrix(p, r)

    def at_time(self, t: float) -> ObstacleSpec:
        """A static copy placed where this obstacle is at time ``t`` [s] (the scene frozen at t)."""
        if self.motion is None:
            return self
        return dataclasses.replace(self, pose=self.pose_at(t), motion=None)


def obstacle_poses(specs: Sequence[ObstacleSpec], t: float) -> list[Pose]:
    """Where each obstacle is at time ``t`` [s]: the sensor's view of the scene now.

    Static obstacles keep their pose.  This is what an online loop reads each
    cycle; it allocates small :class:`Pose` objects, no Coal geometry (the loop
    moves its Coal transforms to these poses).

    Raises:
        ConfigError: ``t`` negative or not finite, with a moving obstacle.
    """
    return [s.pose_at(t) for s in specs]


def plate_boxes(
    size: tuple[float, float, float],
    holes: tuple[tuple[tuple[float, float], tuple[float, float]], ...],
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Decompose a plate with rectangular through-holes into boxes.

    The plate is ``size = (t, w, h)`` (thickness along local x); holes are
    ``((cy, cz), (hw, hh))`` in the plate's y-z plane.  Cuts along every hole
    edge make a grid whose solid cells are merged row by row.

    Returns:
        A list of ``(centre, full_size)`` pairs in the plate frame [m].
    """
    t, w, h = size
    ys = {-w / 2, w / 2}
    zs = {-h / 2, h / 2}
    for (cy, cz), (hw, hh) in holes:
        for y in (cy - hw / 2, cy + hw / 2):
            ys.add(min(max(y, -w / 2), w / 2))
        for z in (cz - hh / 2, cz + hh / 2):
            zs.add(min(max(z, -h / 2), h / 2))
    ys_s, zs_s = sorted(ys), sorted(zs)

    def solid(y: float, z: float) -> bool:
        return not any(abs(y - cy) < hw / 2 and abs(z - cz) < hh / 2 for (cy, cz), (hw, hh) in holes)

    rows: list[tuple[float, float, list[tuple[float, float]]]] = []
    for z0, z1 in zip(zs_s[:-1], zs_s[1:]):
        if z1 - z0 <= 1e-12:
            continue
        spans: list[tuple[float, float]] = []
        for y0, y1 in zip(ys_s[:-1], ys_s[1:]):
            if y1 - y0 <= 1e-12 or not solid((y0 + y1) / 2, (z0 + z1) / 2):
                continue
            if spans and abs(spans[-1][1] - y0) < 1e-12:
                spans[-1] = (spans[-1][0], y1)
            else:
                spans.append((y0, y1))
        # merge with the previous row when the spans are identical
        if rows and rows[-1][2] == spans and abs(rows[-1][1] - z0) < 1e-12:
            rows[-1] = (rows[-1][0], z1, spans)
        else:
            rows.append((z0, z1, spans))
    boxes = []
    for z0, z1, spans in rows:
        for y0, y1 in spans:
            boxes.append((np.array([0.0, (y0 + y1) / 2, (z0 + z1) / 2]), np.array([t, y1 - y0, z1 - z0])))
    return boxes


class Obstacle:
    """Runtime geometry of one obstacle.

    Attributes:
        spec: The specification it was built from.
        shapes: Coal collision geometries of the parts (kept alive here).
        placements: World placement (``pin.SE3``) of each part.
        aabb_min, aabb_max: World axis-aligned bounds per part, shape (n_parts, 3) [m].
        points: World points (N, 3) for ``points`` obstacles, else ``None``.
        kdtree: A ``scipy.spatial.cKDTree`` over ``points`` (points obstacles only).
    """

    def __init__(self, spec: ObstacleSpec, shapes: list, placements: list[pin.SE3],
                 points: np.ndarray | None = None):
        self.spec = spec
        self.name = spec.name
        self.shapes = shapes
        self.placements = placements
        self.transforms = [coal.Transform3s(p.rotation, p.translation) for p in placements]
        self.points = points
        #: each moving part's offset from the obstacle's pose (rotation, translation, local box corners),
        #: recorded by the first :class:`~vfplan_pin.model.scene_motion.MovingScene` made over it
        self._scene_locals: list | None = None
        self.kdtree = None
        if points is not None:
            from scipy.spatial import cKDTree

            self.kdtree = cKDTree(points)
            lo, hi = points.min(axis=0), points.max(axis=0)
            self.aabb_min, self.aabb_max = lo[None, :], hi[None, :]
        else:
            los, his = [], []
            for shape, pl in zip(shapes, placements):
                shape.computeLocalAABB()
                aabb = shape.aabb_local
                lo, hi = np.asarray(aabb.min_), np.asarray(aabb.max_)
                corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
                w = corners @ pl.rotation.T + pl.translation
                los.append(w.min(axis=0))
                his.append(w.max(axis=0))
            self.aabb_min, self.aabb_max = np.array(los), np.array(his)

    @property
    def n_parts(self) -> int:
        """Number of Coal shapes the obstacle is made of."""
        return len(self.shapes)

    def __repr__(self) -> str:
        return f"Obstacle({self.name!r}, {self.spec.type}, parts={self.n_parts})"


def _se3_mul(pose: pin.SE3, local_centre: np.ndarray) -> pin.SE3:
    return pose * pin.SE3(np.eye(3), local_centre)


def _required(size: tuple[float, float, float] | None) -> tuple[float, float, float]:
    """``size`` of a box or plate spec, which the spec's validation guarantees is set."""
    if size is None:
        raise TypeError("a box or plate obstacle needs a size")
    return size


def build_obstacle(spec: ObstacleSpec, source: str = "<api>", key_path: str = "obstacles", *,
                   t: float = 0.0) -> Obstacle:
    """Build the Coal geometry of an obstacle, placed where it is at time ``t`` [s].

    A static obstacle is at its ``pose`` whatever ``t``; ``Obstacle.spec`` keeps
    the motion of a moving one.

    Raises:
        ScenarioError: unreadable or oversized mesh or points file.
    """
    pose = spec.pose_at(t).se3()
    kind = spec.type
    if kind == "box":
        return Obstacle(spec, [coal.Box(*_required(spec.size))], [pose])
    if kind == "plate":
        shapes, placements = [], []
        for centre, size in plate_boxes(_required(spec.size), spec.holes):
            shapes.append(coal.Box(*size))
            placements.append(_se3_mul(pose, centre))
        return Obstacle(spec, shapes, placements)
    if kind == "sphere":
        return Obstacle(spec, [coal.Sphere(spec.radius)], [pose])
    if kind == "cylinder":
        return Obstacle(spec, [coal.Cylinder(spec.radius, spec.length)], [pose])
    if kind == "capsule":
        return Obstacle(spec, [coal.Capsule(spec.radius, spec.length)], [pose])
    if kind == "mesh":
        return Obstacle(spec, [_load_mesh(spec, source, key_path)], [pose])
    if kind == "points":
        pts = load_points(spec.file, source, f"{key_path}.file")
        world = pts @ pose.rotation.T + pose.translation
        octree = coal.makeOctree(world, POINTS_OCTREE_RESOLUTION)
        return Obstacle(spec, [octree], [pin.SE3.Identity()], points=world)
    raise ScenarioError(source, f"{key_path}.type", f"one of: {', '.join(OBSTACLE_TYPES)}", kind)


def _load_mesh(spec: ObstacleSpec, source: str, key_path: str):
    path = Path(spec.file or "")
    if not path.is_file():
        raise ScenarioError(source, f"{key_path}.file", "a readable mesh file", str(path))
    try:
        loader = coal.MeshLoader()
        mesh = loader.load(str(path), np.asarray(spec.scale, dtype=float))
    except Exception:  # Coal raises a bare RuntimeError/ValueError with its build paths in it
        raise ScenarioError(source, f"{key_path}.file", "a mesh file Coal can read (STL, OBJ, DAE, ...)",
                            str(path)) from None
    n_tri = int(mesh.num_tris)
    if n_tri == 0:
        raise ScenarioError(source, f"{key_path}.file", "a mesh with at least one triangle", str(path))
    if n_tri > MAX_MESH_TRIANGLES:
        raise ScenarioError(source, f"{key_path}.file",
                            f"a mesh of at most {MAX_MESH_TRIANGLES} triangles", n_tri)
    return mesh


def load_points(file: str | None, source: str = "<api>", key_path: str = "file") -> np.ndarray:
    """Read an N x 3 point file: ``.npy`` (no pickle) or ``.xyz`` text."""
    path = Path(file or "")
    if not path.is_file():
        raise ScenarioError(source, key_path, "a readable points file (.npy or .xyz)", str(path))
    try:
        if path.suffix.lower() == ".npy":
            arr = np.load(path, allow_pickle=False, mmap_mode="r")
            if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] > MAX_POINTS:
                raise ValueError(f"shape {arr.shape}")
            pts = np.array(arr, dtype=float)
        elif path.suffix.lower() == ".xyz":
            if path.stat().st_size > MAX_POINTS * 80:
                raise ValueError("file too large")
            pts = np.loadtxt(path, dtype=float, ndmin=2, usecols=(0, 1, 2))
        else:
            raise ValueError("unknown suffix")
    except (ValueError, OSError) as exc:
        raise ScenarioError(source, key_path,
                            f"an N x 3 point file, .npy or .xyz, with 1 to {MAX_POINTS} points ({exc})",
                            str(path)) from None
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0 or len(pts) > MAX_POINTS:
        raise ScenarioError(source, key_path, f"an N x 3 point file with 1 to {MAX_POINTS} points", str(path))
    if not np.all(np.isfinite(pts)):
        raise ScenarioError(source, key_path, "finite point coordinates", str(path))
    return pts


def obstacle_volume_hint(spec: ObstacleSpec) -> float:
    """Rough volume [m^3] (used only for sanity checks and reports)."""
    if spec.type in ("box", "plate") and spec.size:
        return float(np.prod(spec.size))
    if spec.type == "sphere" and spec.radius:
        return 4.0 / 3.0 * math.pi * spec.radius**3
    return 0.0
