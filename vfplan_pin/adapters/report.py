"""A self-contained HTML report of one plan: a 3D replay, the plots, the metrics.

``report.html`` needs no server and no network: it embeds meshcat's viewer
bundle (``meshcat/viewer/dist/main.min.js``, three.js inside) and the scene as
meshcat's own msgpack commands (base64), fed to ``viewer.handle_command_bytearray``
in order, which is what meshcat's ``static_html()`` does with the commands a
running server recorded.  Here :func:`scene_commands` builds those commands
locally, and :mod:`vfplan_pin.adapters.viewer` sends the same list to a live server.

The scene: the obstacles (box and plate parts, spheres, cylinders, capsules,
meshes, point clouds), the targets (green spheres), the end-effector path (an
orange tube), the robot links (URDF primitives, visual meshes or collision
hulls), and each cover's D_min and D_max ellipsoids riding on their links.
D_max has major axis ``L (Kp + Er)`` with Er = ``result.er`` of the step and
the confocal minor semi-axis ``b = sqrt(a^2 - (L/2)^2)``; both ellipsoids turn
red/orange at the steps where the field on their carrier is active
(``result.ellipsoid_force_n > 0``).  The replay is a meshcat animation (three.js
AnimationMixer) over at most ``max_frames`` steps of the path; the page adds a
play/pause button and a slider over the iterations (meshcat's own controls are
in its "Open Controls" panel too).  ``report.html#iteration=N`` opens paused at
iteration N.

meshcat's orbit controls always look at the world origin (this meshcat has no
command to move their target), so the scene under ``/meshcat`` is shifted to put
the middle of the workspace there, and the camera is placed relative to it.
"""

from __future__ import annotations

import base64
import html
import json
import math
import uuid
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pinocchio as pin

from vfplan_pin.engine.result import PlanResult

__all__ = [
    "COLORS",
    "MAX_FRAMES",
    "Scene",
    "scene_commands",
    "pack_commands",
    "report_html",
    "write_report",
    "meshcat_bundle_path",
    "chromium_args",
    "screenshot",
    "AUTO_VISUAL_TRIANGLES",
]

#: Scene colours, RGB in [0, 1] (the report test looks for ``link`` and ``dmin`` pixels).
COLORS: dict[str, tuple[float, float, float]] = {
    "link": (0.85, 0.85, 0.83),  # light grey robot links
    "link_dark": (0.30, 0.30, 0.33),  # links the URDF colours dark (e.g. the Denso base)
    "dmin": (0.62, 0.22, 0.90),  # violet D_min, field off
    "dmin_active": (1.00, 0.12, 0.10),  # red D_min, field on
    "dmax": (0.62, 0.22, 0.90),
    "dmax_active": (1.00, 0.55, 0.00),  # orange D_max, field on
    "obstacle": (0.78, 0.60, 0.40),  # tan
    "target": (0.10, 0.80, 0.25),  # green
    "path": (1.00, 0.62, 0.05),  # orange
    "points": (0.55, 0.40, 0.25),
}
OPACITY = {"dmin": 0.35, "dmin_active": 0.55, "dmax": 0.12, "dmax_active": 0.22}
#: Default cap on the animation frames (the path is subsampled evenly; target steps are kept).
MAX_FRAMES = 300
MAX_CLOUD_POINTS = 50_000  #: point-cloud obstacles are subsampled to this many points
AUTO_VISUAL_TRIANGLES = 250_000  #: ``geometry="auto"``: visual meshes up to this many triangles, else hulls
_UUID_NS = uuid.UUID("6f1c4a52-54a4-4b8e-9a33-2b8c1e0a7d10")


def _meshcat() -> SimpleNamespace:
    """Meshcat's Python modules, imported without its pyzmq deprecation warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import meshcat.animation as animation
        import meshcat.commands as commands
        import meshcat.geometry as geometry
        import meshcat.path as mpath
        import umsgpack
    return SimpleNamespace(g=geometry, c=commands, a=animation, Path=mpath.Path, umsgpack=umsgpack)


def meshcat_bundle_path() -> Path:
    """The installed meshcat viewer bundle (three.js, msgpack, dat.gui and the viewer)."""
    import importlib.util

    spec = importlib.util.find_spec("meshcat")
    if spec is None or not spec.submodule_search_locations:
        raise FileNotFoundError("meshcat is not installed (pip install meshcat)")
    p = Path(list(spec.submodule_search_locations)[0]) / "viewer" / "dist" / "main.min.js"
    if not p.is_file():
        raise FileNotFoundError(f"meshcat's viewer bundle is missing: {p}")
    return p


def _hex(rgb: Sequence[float]) -> int:
    r, g, b = (max(0, min(255, int(round(255 * float(x))))) for x in rgb[:3])
    return (r << 16) | (g << 8) | b


def _safe(name: str) -> str:
    return "".join(c if (c.isalnum() or c in "_-.") else "_" for c in str(name)) or "_"


# ----------------------------------------------------------------------
# geometry: Coal shapes -> meshcat geometries
def _rot_x90() -> np.ndarray:
    m = np.eye(4)
    m[1:3, 1:3] = [[0.0, -1.0], [1.0, 0.0]]  # y -> z: three.js cylinders run along y, Coal's along z
    return m


def _capsule_mesh(radius: float, half_length: float, n_lat: int = 12, n_lon: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """A capsule along z: two hemispheres of ``radius`` at z = +-half_length and the cylinder between."""
    half = max(1, n_lat // 2)
    rows = [(math.pi / 2 * i / half, half_length) for i in range(half + 1)]
    rows += [(math.pi / 2 * (1 + i / half), -half_length) for i in range(half + 1)]
    verts = []
    for th, dz in rows:
        z, r = radius * math.cos(th) + dz, radius * math.sin(th)
        verts += [(r * math.cos(2 * math.pi * j / n_lon), r * math.sin(2 * math.pi * j / n_lon), z)
                  for j in range(n_lon)]
    faces = []
    for i in range(len(rows) - 1):
        for j in range(n_lon):
            a, b = i * n_lon + j, i * n_lon + (j + 1) % n_lon
            faces += [(a, a + n_lon, b), (b, a + n_lon, b + n_lon)]
    return np.array(verts, float), np.array(faces, np.uint32)


def _tube_mesh(points: np.ndarray, radius: float, sides: int = 8) -> tuple[np.ndarray, np.ndarray] | None:
    """A tube of ``radius`` along a polyline (parallel-transported frames)."""
    pts = np.asarray(points, float)
    keep = [0]
    for i in range(1, len(pts)):
        if np.linalg.norm(pts[i] - pts[keep[-1]]) > 1e-4:
            keep.append(i)
    pts = pts[keep]
    if len(pts) < 2:
        return None
    tang = np.gradient(pts, axis=0)
    tang /= np.maximum(np.linalg.norm(tang, axis=1, keepdims=True), 1e-12)
    ref = np.array([0.0, 0.0, 1.0]) if abs(tang[0][2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    n = np.cross(tang[0], ref)
    n /= np.linalg.norm(n)
    verts = []
    for p, t in zip(pts, tang):
        n = n - float(n @ t) * t  # transport the normal along the curve
        nn = np.linalg.norm(n)
        n = n / nn if nn > 1e-9 else np.cross(t, ref) / max(np.linalg.norm(np.cross(t, ref)), 1e-9)
        b = np.cross(t, n)
        for s in range(sides):
            a = 2 * math.pi * s / sides
            verts.append(p + radius * (math.cos(a) * n + math.sin(a) * b))
    faces = []
    for k in range(len(pts) - 1):
        for s in range(sides):
            i0, i1 = k * sides + s, k * sides + (s + 1) % sides
            i2, i3 = i0 + sides, i1 + sides
            faces.append((i0, i1, i2))
            faces.append((i1, i3, i2))
    return np.array(verts, float), np.array(faces, np.uint32)


def _triangles(shape) -> tuple[np.ndarray, np.ndarray] | None:
    """Vertices and triangles of a Coal BVH mesh or convex polytope."""
    try:
        if hasattr(shape, "num_tris") and hasattr(shape, "vertices"):
            v = np.asarray(shape.vertices(), float).reshape(-1, 3)
            n = int(shape.num_tris)
            f = np.array([[shape.tri_indices(i)[k] for k in range(3)] for i in range(n)], np.uint32).reshape(-1, 3)
            return (v, f) if len(v) and len(f) else None
        if hasattr(shape, "num_polygons") and hasattr(shape, "points"):
            v = np.asarray(shape.points(), float).reshape(-1, 3)
            n = int(shape.num_polygons)
            fan: list[tuple[int, int, int]] = []
            for i in range(n):
                poly = shape.polygons(i)
                ids = [poly[k] for k in range(int(poly.size()))]
                fan.extend((ids[0], ids[k], ids[k + 1]) for k in range(1, len(ids) - 1))  # a fan
            f = np.array(fan, np.uint32).reshape(-1, 3)
            return (v, f) if len(v) and len(f) else None
    except Exception:  # an unexpected Coal type: no picture rather than no report
        return None
    return None


def _shape_geometry(mc: SimpleNamespace, shape) -> tuple[Any, np.ndarray] | None:
    """A meshcat geometry for a Coal shape and the intrinsic transform to put before it."""
    import coal

    eye = np.eye(4)
    if isinstance(shape, coal.Box):
        return mc.g.Box([float(x) for x in 2.0 * np.asarray(shape.halfSide)]), eye
    if isinstance(shape, coal.Sphere):
        return mc.g.Sphere(float(shape.radius)), eye
    if isinstance(shape, coal.Cylinder):
        return mc.g.Cylinder(2.0 * float(shape.halfLength), float(shape.radius)), _rot_x90()
    if isinstance(shape, coal.Capsule):
        v, f = _capsule_mesh(float(shape.radius), float(shape.halfLength))
        return mc.g.TriangularMeshGeometry(v, f), eye
    cone = getattr(coal, "Cone", None)
    if cone is not None and isinstance(shape, cone):
        return mc.g.Cylinder(2.0 * float(shape.halfLength), radiusTop=0.0,
                             radiusBottom=float(shape.radius)), _rot_x90()
    tri = _triangles(shape)
    if tri is not None:
        return mc.g.TriangularMeshGeometry(*tri), eye
    return None


# ----------------------------------------------------------------------
@dataclass
class Scene:
    """The meshcat commands of one plan's scene and replay.

    Attributes:
        commands: meshcat command objects in the order to apply them (the
            animation last); each has ``.lower()`` (send them to a live viewer
            as they are, or pack them with :func:`pack_commands`).
        frames: The path index (iteration) of each animation frame.
        fps: Animation keyframes per second; a keyframe's time is its iteration / fps.
        info: Per-frame data for the page (iteration, Er, clearance, active carriers).
        skipped: Names of obstacle parts or robot geometries that could not be drawn.
    """

    commands: list
    frames: list[int]
    fps: float
    info: dict
    skipped: list[str] = field(default_factory=list)


class _Uuids:
    """Deterministic uuids (meshcat draws random ones): the same plan gives the same file."""

    def __init__(self) -> None:
        self.n = 0

    def __call__(self, *elements) -> None:
        for e in elements:
            self.n += 1
            e.uuid = str(uuid.uuid5(_UUID_NS, str(self.n)))


def _frames(result: PlanResult, max_frames: int) -> list[int]:
    n = len(result.path)
    if n == 0:
        return []
    m = max(2, int(max_frames))
    idx = set(np.unique(np.round(np.linspace(0, n - 1, min(n, m))).astype(int)).tolist())
    idx |= {int(s) for s in result.target_steps if 0 <= s < n}
    if len(result.clearance_m) == n and n:
        idx.add(int(np.argmin(result.clearance_m)))
    return sorted(idx)


def _carrier_activity(problem, result: PlanResult) -> np.ndarray:
    """Per iteration and robot ellipsoid, whether the field on it is on, shape (iterations, n_ellipsoids)."""
    robot = problem.robot
    f = np.asarray(result.ellipsoid_force_n, float)
    n_it = f.shape[0] if f.ndim == 2 else 0
    act = np.zeros((n_it, len(robot.ellipsoids)), bool)
    if n_it == 0 or f.shape[1] == 0:
        return act
    names = list(result.carrier_names)
    joints = list(result.carrier_joints)
    for k, e in enumerate(robot.ellipsoids):
        cols = [c for c, nm in enumerate(names[: f.shape[1]]) if nm == e.name]
        if not cols:  # carriers are links (vf-exact): the ellipsoid of that link's joint
            cols = [c for c, j in enumerate(joints[: f.shape[1]]) if j == robot.ellipsoid_joint[k]]
        if cols:
            act[:, k] = np.any(f[:, cols] > 0.0, axis=1)
    return act


def _pick(arr: np.ndarray, i: int, default: float = 0.0) -> float:
    a = np.asarray(arr, float)
    if a.ndim != 1 or len(a) == 0:
        return default
    return float(a[min(i, len(a) - 1)])


def _camera(problem, result: PlanResult, positions: np.ndarray, fov_deg: float, azimuth_deg: float = 60.0,
            elevation_deg: float = 25.0, aspect: float = 1.8, margin: float = 1.08):
    """Camera target and offset [m] (world) that frame what the arm sweeps.

    The box around the joints, cover tips, end-effector path and targets over
    the replay (obstacles clipped to it grown by 5 cm, so a big bench does not
    push the camera away) is seen from the base's far side (opposite its first
    target), swung ``azimuth_deg`` to the right and ``elevation_deg`` up, at the
    distance where those points fit a view of ``fov_deg`` high and ``aspect``
    times as wide (with a ``margin``).
    """
    pts = [np.asarray(positions, float).reshape(-1, 3)]
    if len(result.ee_path):
        pts.append(np.asarray(result.ee_path, float))
    pts += [np.asarray(t.position, float)[None, :] for t in problem.targets]
    allp = np.vstack(pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    glo, ghi = lo - 0.05, hi + 0.05
    corners = []
    for ob in problem.obstacles:
        for a, b in zip(np.atleast_2d(ob.aabb_min), np.atleast_2d(ob.aabb_max)):
            a, b = np.maximum(a, glo), np.minimum(b, ghi)
            if np.all(b >= a):
                lo, hi = np.minimum(lo, a), np.maximum(hi, b)
                corners += [[x, y, z] for x in (a[0], b[0]) for y in (a[1], b[1]) for z in (a[2], b[2])]
    if corners:
        allp = np.vstack([allp, np.array(corners)])
    target = 0.5 * (lo + hi)
    base = positions.reshape(-1, 3)[0] if len(positions) else np.zeros(3)
    goal = np.asarray(problem.targets[0].position, float) if problem.targets else target
    u = goal[:2] - base[:2]
    u = u / np.linalg.norm(u) if np.linalg.norm(u) > 1e-6 else np.array([1.0, 0.0])
    az = math.atan2(-u[1], -u[0]) + math.radians(azimuth_deg)
    el = math.radians(elevation_deg)
    d = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])  # target -> camera
    right = np.cross(-d, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, -d)
    tv = math.tan(math.radians(fov_deg) / 2.0)
    th = tv * aspect
    need = 0.3
    r = allp - target
    depth = r @ d
    need = max(need, float(np.max(depth + np.abs(r @ up) / tv)), float(np.max(depth + np.abs(r @ right) / th)))
    return target, d * need * margin


def scene_commands(problem, result: PlanResult, *, max_frames: int = MAX_FRAMES, geometry: str = "auto",
                   camera: tuple[Sequence[float], Sequence[float]] | None = None, play: bool = True,
                   duration_s: float | None = None, fov_deg: float = 40.0, azimuth_deg: float = 60.0,
                   elevation_deg: float = 25.0,
                   obstacle_motion: Callable[[int], Mapping[str, Sequence[np.ndarray]]] | None = None) -> Scene:
    """Build the meshcat commands of a plan's scene and its replay.

    Args:
        problem: The :class:`~vfplan_pin.engine.problem.Problem` (robot, obstacles, targets).
        result: Its :class:`~vfplan_pin.engine.result.PlanResult`.
        max_frames: At most this many animation frames (the path is subsampled
            evenly; target steps and the closest step are kept).
        geometry: Robot links to draw: ``"visual"``, ``"collision"`` (the convex
            hulls the planner checks) or ``"auto"`` (visual up to
            :data:`AUTO_VISUAL_TRIANGLES` triangles, else collision).
        camera: ``(target, position)`` in world coordinates [m]; default: fitted to the workspace.
        play: Start the replay at once.
        duration_s: Replay length [s]; default ``clamp(iterations / 20, 5, 20)``.
        fov_deg: Vertical field of view of the camera [deg].
        azimuth_deg, elevation_deg: Default camera direction: from behind the
            robot's base (opposite its first target), swung ``azimuth_deg``
            to the right, ``elevation_deg`` up.
        obstacle_motion: For a moving scene: step i -> {obstacle name: the world placement (4, 4) of
            each of its parts at that step}; the replay moves them with the arm, in sync.
    """
    sb = _SceneBuilder(problem)
    sb.setup()
    part_intr = sb.obstacles(problem.obstacles)
    sb.targets_and_path(problem.targets, result)
    joint_path = sb.robot_links(geometry)
    ell_paths, ell_dims = sb.covers(joint_path)
    frames = _frames(result, max_frames)
    n_it = max(1, len(result.path) - 1)
    if duration_s is None:
        duration_s = min(20.0, max(5.0, n_it / 20.0))
    fps = max(1.0, n_it / float(duration_s))
    anim, positions, info = sb.replay(result, frames, fps, joint_path, ell_paths, ell_dims, part_intr,
                                      _carrier_activity(problem, result), obstacle_motion)
    if camera is None:
        target, offset = _camera(problem, result, np.array(positions), fov_deg, azimuth_deg, elevation_deg)
    else:
        target = np.asarray(camera[0], float)
        offset = np.asarray(camera[1], float) - target
    sb.camera(target, offset, fov_deg)
    if len(frames) >= 2:
        sb.cmds.append(_set_animation(sb.mc, anim, play=play))
    info.update({
        "fps": fps,
        "iterations": int(max(0, len(result.path) - 1)),
        "ellipsoids": [e.name for e in problem.robot.ellipsoids],
        "targets": [int(s) for s in result.target_steps],
    })
    return Scene(commands=sb.cmds, frames=frames, fps=fps, info=info, skipped=sb.skipped)


class _SceneBuilder:
    """The meshcat commands of one scene, part by part (what :func:`scene_commands` assembles)."""

    def __init__(self, problem):
        self.mc = _meshcat()
        self.g, self.c, self.P = self.mc.g, self.mc.c, self.mc.Path
        self.uid = _Uuids()
        self.robot = problem.robot
        self.model = self.robot.model
        self.data = self.model.createData()
        self.cmds: list = []
        self.skipped: list[str] = []

    def mat(self, color_key: str | Sequence[float], opacity: float = 1.0, **kw):
        rgb = COLORS[color_key] if isinstance(color_key, str) else color_key
        return self.g.MeshPhongMaterial(color=_hex(rgb), opacity=float(opacity), **kw)

    def path_of(self, s: str):
        return self.P(tuple(s.strip("/").split("/")))

    def set_object(self, path: str, geom, material, matrix: np.ndarray | None = None, kind: str = "mesh") -> None:
        g = self.g
        obj = g.Points(geom, material) if kind == "points" else g.Mesh(geom, material)
        self.uid(obj, geom, material)
        self.cmds.append(self.c.SetObject(obj, path=self.path_of(path)))
        if matrix is not None:
            self.cmds.append(self.c.SetTransform(np.asarray(matrix, float), self.path_of(path)))

    def setup(self) -> None:
        """The viewer: no grid (the bench top is at z = 0), no axes."""
        self.cmds.append(self.c.SetProperty("visible", False, self.path_of("/Grid")))
        self.cmds.append(self.c.SetProperty("visible", False, self.path_of("/Axes")))

    def obstacles(self, obstacles) -> dict[tuple[str, int], np.ndarray]:
        """Every obstacle part (clouds as points); each drawn part's shape-to-mesh transform."""
        g = self.g
        part_intr: dict[tuple[str, int], np.ndarray] = {}
        for ob in obstacles:
            base = f"/meshcat/obstacles/{_safe(ob.name)}"
            if ob.points is not None:
                pts = np.asarray(ob.points, float)
                if len(pts) > MAX_CLOUD_POINTS:
                    pts = pts[np.random.default_rng(0).choice(len(pts), MAX_CLOUD_POINTS, replace=False)]
                col = np.tile(np.asarray(COLORS["points"], np.float32)[:, None], (1, len(pts)))
                geom = g.PointsGeometry(pts.T.astype(np.float32), col)
                self.set_object(f"{base}/points", geom, g.PointsMaterial(size=0.006), kind="points")
                continue
            for k, (shape, pl) in enumerate(zip(ob.shapes, ob.placements)):
                conv = _shape_geometry(self.mc, shape)
                if conv is None:
                    self.skipped.append(f"{ob.name}[{k}]")
                    continue
                geom, intr = conv
                self.set_object(f"{base}/part{k}", geom, self.mat("obstacle"), pl.homogeneous @ intr)
                part_intr[(ob.name, k)] = intr
        return part_intr

    def targets_and_path(self, targets, result: PlanResult) -> None:
        """The targets, and the end-effector path as a tube."""
        for k, t in enumerate(targets):
            m = np.eye(4)
            m[:3, 3] = t.position
            self.set_object(f"/meshcat/targets/t{k + 1}", self.g.Sphere(0.014), self.mat("target"), m)
        if len(result.ee_path) >= 2:
            ee = np.asarray(result.ee_path, float)
            if len(ee) > 2000:
                ee = ee[np.unique(np.round(np.linspace(0, len(ee) - 1, 2000)).astype(int))]
            tube = _tube_mesh(ee, 0.005)
            if tube is not None:
                self.set_object("/meshcat/path/ee", self.g.TriangularMeshGeometry(*tube), self.mat("path"), np.eye(4))

    def robot_links(self, geometry: str) -> dict[int, str]:
        """The links, grouped per joint (the groups are what the replay moves); each joint's group path."""
        robot, model = self.robot, self.model
        gm = robot.visual_model
        if geometry not in ("auto", "visual", "collision"):
            raise ValueError(f"geometry: expected 'auto', 'visual' or 'collision', got {geometry!r}")
        if geometry == "collision":
            gm = robot.collision_model
        elif geometry == "auto":
            n_tri = sum(int(getattr(go.geometry, "num_tris", 0)) for go in robot.visual_model.geometryObjects)
            if n_tri > AUTO_VISUAL_TRIANGLES or len(robot.visual_model.geometryObjects) == 0:
                gm = robot.collision_model
        joint_path = {j: f"/meshcat/robot/{_safe(model.names[j])}" for j in range(model.njoints)}
        for go in gm.geometryObjects:
            conv = _shape_geometry(self.mc, go.geometry)
            if conv is None:
                self.skipped.append(go.name)
                continue
            geom, intr = conv
            rgb = np.asarray(go.meshColor, float)[:3]
            key = "link_dark" if float(np.sum(rgb)) < 1.5 else "link"
            self.set_object(f"{joint_path[int(go.parentJoint)]}/{_safe(go.name)}", geom, self.mat(key),
                            go.placement.homogeneous @ intr)
        return joint_path

    def covers(self, joint_path: dict[int, str]) -> tuple[list[str], list[tuple[float, float]]]:
        """The covers' D_min and D_max on their joints; each cover's path and (focal length [m], Kp)."""
        robot, g = self.robot, self.g
        ell_paths, ell_dims = [], []
        for k, e in enumerate(robot.ellipsoids):
            f1, f2 = robot.ellipsoid_foci[k]
            L = float(np.linalg.norm(f2 - f1))
            u = (f2 - f1) / L
            ref = np.array([0.0, 0.0, 1.0]) if abs(u[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
            v = np.cross(u, ref)
            v /= np.linalg.norm(v)
            w = np.cross(u, v)
            m = np.eye(4)
            m[:3, :3] = np.column_stack([u, v, w])
            m[:3, 3] = 0.5 * (f1 + f2)
            base = f"{joint_path[robot.ellipsoid_joint[k]]}/cover_{_safe(e.name)}"
            self.cmds.append(self.c.SetTransform(m, self.path_of(base)))
            a = 0.5 * L * e.kp
            b = math.sqrt(max(a * a - 0.25 * L * L, 0.0))
            self.set_object(f"{base}/dmin", g.Sphere(1.0), self.mat("dmin", OPACITY["dmin"], depthWrite=False),
                            np.diag([a, b, b, 1.0]))
            self.set_object(f"{base}/dmax", g.Sphere(1.0), self.mat("dmax", OPACITY["dmax"], depthWrite=False))
            ell_paths.append(base)
            ell_dims.append((L, float(e.kp)))
        return ell_paths, ell_dims

    def replay(self, result: PlanResult, frames, fps: float, joint_path, ell_paths, ell_dims, part_intr, active,
               obstacle_motion) -> tuple[Any, list[np.ndarray], dict[str, Any]]:
        """The initial pose and the animation: ``(animation, points the camera must see, per-frame info)``."""
        model, data, robot = self.model, self.data, self.robot
        anim = self.mc.a.Animation(default_framerate=fps)
        root = SimpleNamespace(path=self.P(("meshcat",)))
        positions: list[np.ndarray] = []
        info: dict[str, Any] = {"it": [], "er": [], "clr": [], "act": []}
        ell_names = [e.name for e in robot.ellipsoids]
        clr = np.asarray(result.clearance_m, float)
        for fi, i in enumerate(frames):
            pin.forwardKinematics(model, data, np.asarray(result.path[i], float))
            fr = anim.at_frame(root, i)
            for j in range(1, model.njoints):
                M = data.oMi[j].homogeneous
                fr[joint_path[j][len("/meshcat/"):]].set_transform(M)
                positions.append(data.oMi[j].translation.copy())
                if fi == 0:
                    self.cmds.append(self.c.SetTransform(M, self.path_of(joint_path[j])))
            for k in range(len(robot.ellipsoids)):  # the covers' tips, so the camera sees them whole
                oMj = data.oMi[robot.ellipsoid_joint[k]]
                f1, f2 = robot.ellipsoid_foci[k]
                mid, half = 0.5 * (f1 + f2), 0.5 * ell_dims[k][1] * (f2 - f1)
                positions += [oMj.act(mid + half), oMj.act(mid - half)]
            if obstacle_motion is not None:
                self._move_obstacles(fr, obstacle_motion(i), part_intr)
            er = _pick(result.er, i) if i < len(result.path) else 0.0
            on = active[min(i, len(active) - 1)] if len(active) else np.zeros(len(ell_paths), bool)
            self._cover_frame(fr, fi, er, on, ell_paths, ell_dims)
            info["it"].append(int(i))
            info["er"].append(round(er, 4))
            info["clr"].append(round(float(clr[i]) * 1e3, 2) if i < len(clr) and math.isfinite(clr[i]) else None)
            info["act"].append([ell_names[k] for k in range(len(ell_paths)) if on[k]])
        return anim, positions, info

    @staticmethod
    def _move_obstacles(fr, placements: Mapping[str, Sequence[np.ndarray]], part_intr) -> None:
        for oname, mats in placements.items():
            for k, M in enumerate(mats):
                pintr = part_intr.get((oname, k))
                if pintr is not None:
                    fr[f"obstacles/{_safe(oname)}/part{k}"].set_transform(np.asarray(M, float) @ pintr)

    def _cover_frame(self, fr, fi: int, er: float, on, ell_paths, ell_dims) -> None:
        """One frame of the covers: D_max's size from Er (eq (11)), the colours of the active ones."""
        for k, (base, (L, kp)) in enumerate(zip(ell_paths, ell_dims)):
            a = 0.5 * L * (kp + er)
            b = math.sqrt(max(a * a - 0.25 * L * L, 0.0))
            rel = base[len("/meshcat/"):]
            fr[f"{rel}/dmax"].set_property("scale", "vector3", [a, b, b])
            fr[f"{rel}/dmax"].set_property("visible", "boolean", bool(er > 1e-3))
            for part, key in (("dmin", "dmin"), ("dmax", "dmax")):
                k2 = key + ("_active" if on[k] else "")
                o = fr[f"{rel}/{part}/<object>"]
                o.set_property("material.color", "color", list(COLORS[k2]))
                o.set_property("material.opacity", "number", OPACITY[k2])
            if fi == 0:
                self.cmds.append(self.c.SetTransform(np.diag([a, b, b, 1.0]), self.path_of(f"{base}/dmax")))
                self.cmds.append(self.c.SetProperty("visible", bool(er > 1e-3), self.path_of(f"{base}/dmax")))

    def camera(self, target: np.ndarray, offset: np.ndarray, fov_deg: float) -> None:
        """The camera ``offset`` [m] from ``target``, which is moved to the origin."""
        # meshcat's orbit controls always look at (and turn about) the world origin, and it has no command to
        # move their target: so the scene moves instead, with the target at the origin
        shift = np.eye(4)
        shift[:3, 3] = -target
        self.cmds.append(self.c.SetTransform(shift, self.path_of("/meshcat")))
        cam_obj = self.path_of("/Cameras/default/rotated/<object>")
        # the camera lives in meshcat's y-up frame "rotated" (world x, y, z -> x, z, -y)
        self.cmds.append(self.c.SetProperty("position", [float(offset[0]), float(offset[2]), float(-offset[1])],
                                            cam_obj))
        self.cmds.append(self.c.SetProperty("fov", float(fov_deg), cam_obj))


def _set_animation(mc: SimpleNamespace, anim, *, play: bool):
    """Meshcat's SetAnimation, filed under its own path.

    A live meshcat server replays its scene tree to a new browser depth-first,
    and files a SetAnimation under its ``path``; meshcat's own (``""``, the root)
    would come first, before the objects it animates exist.  Under
    ``/vfplan_animation`` it comes after them.
    """
    base: Any = mc.c.SetAnimation

    class SetAnimationAt(base):
        __slots__ = ()

        def lower(self):
            d = super().lower()
            d["path"] = "/vfplan_animation"
            return d

    return SetAnimationAt(anim, play=play, repetitions=1)


def pack_commands(commands: Iterable) -> list[bytes]:
    """Each command as meshcat sends it over its websocket: msgpack of ``.lower()``."""
    mc = _meshcat()
    return [mc.umsgpack.packb(cmd.lower()) for cmd in commands]


# ----------------------------------------------------------------------
def _page_template() -> str:
    """The report page, a ``%``-format template shipped as package data (``adapters/templates/report.html``)."""
    from importlib.resources import files

    return (files("vfplan_pin.adapters") / "templates" / "report.html").read_text(encoding="utf-8")


def _css(rgb: Sequence[float]) -> str:
    return f"#{_hex(rgb):06x}"


def _metric_rows(metrics: dict) -> str:
    rows = []

    def fmt(k: str, v) -> str:
        if isinstance(v, bool) or v is None:
            return html.escape(str(v))
        if isinstance(v, float):
            if k.endswith("_m"):
                return f"{v:.6g} m ({v * 1e3:.1f} mm)"
            if k.endswith("_s"):
                return f"{v:.6g} s"
            if k.endswith("_us"):
                return f"{v:.1f} us"
            return f"{v:.6g}"
        if isinstance(v, dict):
            return "<br>".join(f"{html.escape(str(a))}: {fmt(str(a), b)}" for a, b in v.items())
        if isinstance(v, (list, tuple)):
            return html.escape(", ".join(str(x) for x in v)) or "-"
        return html.escape(str(v))

    for k, v in metrics.items():
        cls = ' class="num"' if isinstance(v, (int, float)) and not isinstance(v, bool) else ""
        rows.append(f"<tr><th>{html.escape(str(k))}</th><td{cls}>{fmt(str(k), v)}</td></tr>")
    return "\n".join(rows)


_CAPTIONS = {
    "joint_angles.png": "Joint angles against the iteration (the paper's Fig. 7); dashed: a target reached.",
    "force_field.png": "|F_rep| against Cx for several Er, this robot's Kf and Kp (the paper's Fig. 3, eq (12)).",
    "clearance.png": "Exact minimum clearance (Coal) per step, and the field force on each carrier.",
    "forces.png": "Attractive and total repulsive force magnitudes per iteration.",
}


def report_html(problem, result: PlanResult, metrics: dict | None = None,
                pngs: Sequence[Path | str] | Mapping[str, bytes] = (), *,
                scene: Scene | None = None, title: str | None = None, **scene_kw) -> str:
    """The text of ``report.html`` (see :func:`write_report`).

    ``pngs``: PNG files, or ``{file name: PNG bytes}`` (:func:`vfplan_pin.adapters.plots.plot_pngs`), so a
    caller can put the page and the plots into one atomic result folder.
    """
    scene = scene or scene_commands(problem, result, **scene_kw)
    metrics = dict(metrics or {})
    packed = [base64.b64encode(b).decode("ascii") for b in pack_commands(scene.commands)]
    bundle = meshcat_bundle_path().read_text(encoding="utf-8")
    if "</script" in bundle.lower():  # cannot happen with meshcat 0.3.2's bundle; guard the page anyway
        bundle = bundle.replace("</script", "<\\/script").replace("</SCRIPT", "<\\/SCRIPT")
    name = getattr(getattr(problem, "scenario", None), "name", "plan")
    title = title or f"vfplan report: {name}"
    ok = result.success
    header = (f"<b>{html.escape(str(name))}</b> &nbsp; {html.escape(problem.robot.name)}, method "
              f"{html.escape(result.method)} &nbsp; <span class=\"{'ok' if ok else 'bad'}\">"
              f"{html.escape(str(result.status))}</span>: {html.escape(result.message)} &nbsp; "
              f"{result.iterations} iterations, travel {result.travel_distance_m * 1e3:.0f} mm, "
              f"min clearance {result.min_clearance_m * 1e3:.1f} mm")
    parts = []
    if pngs:
        figs = []
        items = pngs.items() if isinstance(pngs, Mapping) else ((Path(p).name, Path(p)) for p in pngs)
        for fname, content in items:
            data = content if isinstance(content, (bytes, bytearray)) else Path(content).read_bytes()
            b64 = base64.b64encode(bytes(data)).decode("ascii")
            cap = _CAPTIONS.get(fname, fname)
            figs.append(f'<figure><img alt="{html.escape(fname)}" src="data:image/png;base64,{b64}">'
                        f"<figcaption>{html.escape(fname)}: {html.escape(cap)}</figcaption></figure>")
        parts.append("<h2>Plots</h2>\n<div class=\"plots\">\n" + "\n".join(figs) + "\n</div>")
    if metrics:
        parts.append("<h2>Metrics</h2>\n<table>\n" + _metric_rows(metrics) + "\n</table>")
    notes = [
        f"Replay: {len(scene.frames)} frames of {result.iterations + 1} steps, {scene.fps:.3g} iterations per second."
        " Drag to orbit, scroll to zoom, right-drag to pan;"
        " meshcat's own panel (\"Open Controls\") has the scene tree.",
        "D_min (violet) has major axis L Kp; D_max has major axis L (Kp + Er), Er of that step, and the same foci;"
        " both turn red/orange while the field on their link is on.",
    ]
    if scene.skipped:
        notes.append("Not drawn (unsupported geometry): " + ", ".join(scene.skipped))
    parts.append("\n".join(f'<p class="note">{html.escape(t)}</p>' for t in notes))
    return _page_template() % {
        "title": html.escape(title),
        "header": header,
        "iterations": int(scene.info.get("iterations", result.iterations)),
        "body": "\n".join(parts),
        "bundle": bundle,
        "info": json.dumps(scene.info, separators=(",", ":"), allow_nan=False),
        "commands": json.dumps(packed, separators=(",", ":")),
        "c_link": _css(COLORS["link"]), "c_dmin": _css(COLORS["dmin"]), "c_act": _css(COLORS["dmin_active"]),
        "c_obs": _css(COLORS["obstacle"]), "c_tgt": _css(COLORS["target"]), "c_path": _css(COLORS["path"]),
    }


def write_report(path: Path | str, problem, result: PlanResult, metrics: dict | None = None,
                 pngs: Sequence[Path | str] | Mapping[str, bytes] = (), **scene_kw) -> Path:
    """Write ONE self-contained ``report.html``: the 3D replay, the PNGs (inlined), the metrics table.

    Args:
        path: The file to write (its folder is created); written atomically.
        problem: The :class:`~vfplan_pin.engine.problem.Problem`.
        result: Its plan.
        metrics: ``metrics.json``'s content (:func:`~vfplan_pin.io.output.metrics_dict`), shown as a table.
        pngs: PNG files to embed (e.g. :func:`vfplan_pin.adapters.plots.write_plots`' paths), or
            ``{file name: PNG bytes}`` (:func:`vfplan_pin.adapters.plots.plot_pngs`).
        **scene_kw: Passed to :func:`scene_commands` (``max_frames``, ``geometry``, ``camera``, ...).

    Returns:
        The path written.
    """
    text = report_html(problem, result, metrics, pngs, **scene_kw)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)
    return path


# ----------------------------------------------------------------------
def chromium_args(url: str, png: Path | str, profile_dir: Path | str, *, window: tuple[int, int] = (1280, 900),
                  virtual_time_ms: int = 3000, chromium: str = "chromium", offline: bool = True,
                  extra: Sequence[str] = ()) -> list[str]:
    """A headless Chromium command line that renders ``url`` (WebGL by SwiftShader) into ``png``.

    Without a virtual-time budget only meshcat's first frame (the grid) would be captured.  The
    flags keep Chromium quiet on the network (no QUIC, background or component-update requests) and
    in a fresh profile ``profile_dir``; ``offline`` also makes every host unreachable
    (``MAP * ~NOTFOUND``, which catches 127.0.0.1 too: use ``offline=False`` for the live viewer).
    """
    return [chromium, "--headless", "--no-sandbox", "--enable-unsafe-swiftshader",
            f"--virtual-time-budget={int(virtual_time_ms)}", "--disable-quic", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync",
            f"--user-data-dir={profile_dir}", f"--window-size={int(window[0])},{int(window[1])}", "--hide-scrollbars",
            *(["--host-resolver-rules=MAP * ~NOTFOUND"] if offline else []), *extra, f"--screenshot={png}", url]


def screenshot(html_path: Path | str, png: Path | str, *, iteration: int | None = None,
               window: tuple[int, int] = (1280, 900), chromium: str | None = None, timeout_s: float = 120.0) -> Path:
    """Render a report (optionally paused at ``iteration``) with headless Chromium into ``png``.

    Raises:
        FileNotFoundError: no ``chromium`` on the PATH.
        RuntimeError: Chromium failed or wrote no image.
    """
    import shutil
    import subprocess
    import tempfile

    exe = chromium or shutil.which("chromium") or shutil.which("chromium-browser")
    if not exe:
        raise FileNotFoundError("chromium is not installed (Debian: apt-get install -y chromium)")
    url = Path(html_path).resolve().as_uri() + (f"#iteration={int(iteration)}" if iteration is not None else "")
    png = Path(png).resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="vfplan-chromium-") as profile:
        proc = subprocess.run(chromium_args(url, png, profile, window=window, chromium=exe),
                              stdin=subprocess.DEVNULL, capture_output=True, text=True, errors="replace",
                              timeout=timeout_s)
    if proc.returncode != 0 or not png.is_file():
        raise RuntimeError(f"chromium failed ({proc.returncode}) on {url}: {proc.stderr[-500:]}")
    return png
