"""How well the 3D-F2 ellipsoids cover the links, and fitting covers for any URDF.

The paper covers each link with an ellipsoid D_min (foci P1, P2, major axis
Kp |L|) and never checks how close that comes to the real geometry.  Here:

* :func:`link_surface_points` samples the collision surfaces of one link
  (every Coal shape attached to its joint: box, sphere, cylinder, capsule,
  convex hull), in the joint frame, area-weighted and seeded;
* :func:`coverage` is the fraction of those points inside D_min (Cx <= Kp);
* :func:`volume_ratio` compares the ellipsoid's volume with the volume of the
  link's convex hull;
* :func:`fit_cover` finds the foci (along the points' principal axis) and Kp
  of the least-volume D_min that contains all of the points; with a fixed Kp
  (the paper's) it finds the smallest such ellipsoid.

The ellipsoid in its own frame (centre, major axis along the foci) has semi-
axes ``a = Kp L / 2`` and ``b = sqrt(a^2 - (L/2)^2)``; a point at axial offset
``x`` and radial distance ``r`` is inside when ``x^2/a^2 + r^2/b^2 <= 1``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from vfplan_pin.model.robot import EllipsoidSpec, Robot

__all__ = [
    "CoverReport",
    "link_surface_points",
    "joint_link_name",
    "coverage",
    "ellipsoid_volume",
    "volume_ratio",
    "fit_cover",
    "fit_covers",
    "cover_report",
    "KP_MIN",
    "KP_MAX",
]

#: Bounds on a fitted Kp.  Below: the unconstrained least-volume cover of a slender
#: link is a needle (for a cylinder of half-length h the optimum has a = sqrt(3) h,
#: Kp -> 1), whose tips reach 70 % of the link's length past its ends; on the UR5
#: (Kp = 1.02-1.04) they reached through the bench under the arm and pinned the
#: field on.  1.15 is the paper's Kp for two of its three covers.  Above: a round
#: link gets a fatter-than-needed prolate cover instead of foci that almost
#: coincide (the D_max margin L*Er vanishes with L).
KP_MIN = 1.15
KP_MAX = 2.0


def _distance_ratio(p_ob: np.ndarray, p1: np.ndarray, p2: np.ndarray) -> np.ndarray:
    """Eq (11), Cx = (|R1| + |R2|) / |L|, of the points ``p_ob`` (N, 3).

    The same as :func:`vfplan_pin.forces.eq10_14_ellipsoid_field.distance_ratio`, which the model
    layer may not import.
    """
    p_ob = np.asarray(p_ob, float)
    L = float(np.linalg.norm(np.asarray(p2, float) - np.asarray(p1, float)))
    r1 = np.linalg.norm(p_ob - p1, axis=-1)
    r2 = np.linalg.norm(p_ob - p2, axis=-1)
    return (r1 + r2) / L


def _xyz(p: Sequence[float]) -> tuple[float, float, float]:
    x, y, z = p
    return (x, y, z)


def _sample_shape(geom, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` points on the surface of a Coal shape, in its own frame."""
    if isinstance(geom, coal.Box):
        h = np.asarray(geom.halfSide, float)
        areas = np.array([h[1] * h[2], h[1] * h[2], h[0] * h[2], h[0] * h[2], h[0] * h[1], h[0] * h[1]])
        face = rng.choice(6, size=n, p=areas / areas.sum())
        pts = rng.uniform(-h, h, (n, 3))
        axis = face // 2
        sign = np.where(face % 2 == 0, 1.0, -1.0)
        pts[np.arange(n), axis] = sign * h[axis]
        return pts
    if isinstance(geom, coal.Sphere):
        v = rng.normal(size=(n, 3))
        return geom.radius * v / np.linalg.norm(v, axis=1, keepdims=True)
    if isinstance(geom, (coal.Cylinder, coal.Capsule)):
        r, hl = float(geom.radius), float(geom.halfLength)
        capsule = isinstance(geom, coal.Capsule)
        side = 2 * math.pi * r * 2 * hl
        ends = 4 * math.pi * r * r if capsule else 2 * math.pi * r * r
        n_side = int(round(n * side / (side + ends)))
        th = rng.uniform(0, 2 * math.pi, n_side)
        side_pts = np.column_stack([r * np.cos(th), r * np.sin(th), rng.uniform(-hl, hl, n_side)])
        m = n - n_side
        if capsule:
            v = rng.normal(size=(m, 3))
            v = r * v / np.linalg.norm(v, axis=1, keepdims=True)
            v[:, 2] += np.where(v[:, 2] >= 0, hl, -hl)
            end_pts = v
        else:
            rr = r * np.sqrt(rng.uniform(0, 1, m))
            th = rng.uniform(0, 2 * math.pi, m)
            end_pts = np.column_stack([rr * np.cos(th), rr * np.sin(th), np.where(rng.uniform(size=m) < 0.5, hl, -hl)])
        return np.vstack([side_pts, end_pts])
    if hasattr(geom, "points") and hasattr(geom, "num_points"):  # a convex hull
        verts = np.asarray(geom.points(), float)
        hull = _convex_hull(verts)
        tri = verts[hull.simplices]
        area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
        k = rng.choice(len(tri), size=n, p=area / area.sum())
        u, v = rng.uniform(size=(2, n))
        flip = u + v > 1
        u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
        t = tri[k]
        return t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])
    raise TypeError(f"cannot sample the surface of a {type(geom).__name__}")


def _convex_hull(points: np.ndarray):
    """Qhull's convex hull of ``points`` [m].

    ``scipy.spatial`` is imported here, when a cover is fitted or measured, not with the module (it takes
    about 0.3-0.9 s to import, more than any robot file needs).
    """
    from scipy.spatial import ConvexHull

    return ConvexHull(points)


def _corners(geom) -> np.ndarray:
    """Vertices of a box or hull, rims of a cylinder.

    An ellipsoid (convex) containing them contains the whole shape (box, hull) or nearly (cylinder rims at
    5 deg).
    """
    if isinstance(geom, coal.Box):
        h = np.asarray(geom.halfSide, float)
        return np.array([[sx * h[0], sy * h[1], sz * h[2]] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    if isinstance(geom, coal.Cylinder):
        th = np.linspace(0, 2 * math.pi, 72, endpoint=False)
        r, hl = float(geom.radius), float(geom.halfLength)
        ring = np.column_stack([r * np.cos(th), r * np.sin(th)])
        return np.vstack([np.column_stack([ring, np.full(72, z)]) for z in (-hl, hl)])
    if hasattr(geom, "points") and hasattr(geom, "num_points"):
        return np.asarray(geom.points(), float)
    return np.zeros((0, 3))


def _shape_area(geom) -> float:
    if isinstance(geom, coal.Box):
        h = np.asarray(geom.halfSide, float)
        return 8.0 * (h[0] * h[1] + h[1] * h[2] + h[0] * h[2])
    if isinstance(geom, coal.Sphere):
        return 4 * math.pi * geom.radius**2
    if isinstance(geom, coal.Cylinder):
        return 2 * math.pi * geom.radius * (2 * geom.halfLength + geom.radius)
    if isinstance(geom, coal.Capsule):
        return 2 * math.pi * geom.radius * 2 * geom.halfLength + 4 * math.pi * geom.radius**2
    verts = np.asarray(geom.points(), float)
    return float(_convex_hull(verts).area)


def link_surface_points(robot: Robot, joint: int, n: int = 4000, seed: int = 0) -> np.ndarray:
    """Points on the collision surfaces of joint ``joint``'s body, in that joint's frame [m].

    ``n`` points in all, shared between the shapes by surface area.  Empty
    (0, 3) when the body has no collision geometry.
    """
    rng = np.random.default_rng(seed + 7919 * joint)
    geoms = [g for g in robot.collision_model.geometryObjects if int(g.parentJoint) == joint]
    if not geoms:
        return np.zeros((0, 3))
    areas = np.array([_shape_area(g.geometry) for g in geoms])
    counts = np.maximum(1, np.round(n * areas / areas.sum()).astype(int))
    out = []
    for g, c in zip(geoms, counts):
        local = np.vstack([_sample_shape(g.geometry, int(c), rng), _corners(g.geometry)])
        pl: pin.SE3 = g.placement
        out.append(local @ pl.rotation.T + pl.translation)
    return np.vstack(out)


def joint_link_name(robot: Robot, joint: int) -> str:
    """The URDF link of a joint's body (the first body frame attached to it)."""
    for f in robot.model.frames:
        if int(f.parentJoint) == joint and f.type == pin.FrameType.BODY:
            return f.name
    return robot.model.names[joint]


def coverage(p1: np.ndarray, p2: np.ndarray, kp: float, points: np.ndarray) -> float:
    """Fraction of ``points`` inside D_min (Cx <= Kp, eq (11)); 1.0 when there are none."""
    if len(points) == 0:
        return 1.0
    return float(np.mean(_distance_ratio(points, p1, p2) <= kp + 1e-12))


def ellipsoid_volume(p1: np.ndarray, p2: np.ndarray, kp: float) -> float:
    """Volume of D_min [m^3]: 4/3 pi a b^2 with a = Kp L/2, b = sqrt(a^2 - (L/2)^2)."""
    c = 0.5 * float(np.linalg.norm(np.asarray(p2) - np.asarray(p1)))
    a = kp * c
    return 4.0 / 3.0 * math.pi * a * (a * a - c * c)


def volume_ratio(p1: np.ndarray, p2: np.ndarray, kp: float, points: np.ndarray) -> float:
    """Volume of D_min over the volume of the convex hull of ``points``."""
    if len(points) < 4:
        return math.inf
    return ellipsoid_volume(p1, p2, kp) / float(_convex_hull(points).volume)


def _axis_frame(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    centre = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centre, full_matrices=False)
    return centre, vt[0]


def fit_cover(points: np.ndarray, kp: float | None = None, kp_min: float = KP_MIN, kp_max: float = KP_MAX,
              n_offsets: int = 21, n_axes: int = 120) -> tuple[np.ndarray, np.ndarray, float]:
    """The least-volume D_min containing ``points``, foci on their principal axis.

    Args:
        points: (N, 3) points of one link, in its frame [m].
        kp: Fix Kp (e.g. the paper's 1.05); ``None`` fits it too, within [kp_min, kp_max].
        kp_min, kp_max: Bounds on a fitted Kp (see :data:`KP_MIN`).
        n_offsets: Centre offsets along the axis to try.
        n_axes: Semi-major axes to try per offset (free Kp only).

    Returns:
        ``(p1, p2, kp)`` in the frame of ``points``.  Every point satisfies
        Cx <= Kp (up to a relative 1e-9, widened to be sure).
    """
    pts = np.asarray(points, float)
    centre, u = _axis_frame(pts)
    rel = pts - centre
    x0 = rel @ u
    r2 = np.einsum("ij,ij->i", rel, rel) - x0 * x0
    r2 = np.maximum(r2, 0.0)
    span = float(x0.max() - x0.min()) or 1e-3
    best: tuple[float, float, float, float] | None = None
    for off in np.linspace(-0.15 * span, 0.15 * span, n_offsets):
        x = x0 - off
        xm = float(np.max(np.abs(x)))
        if kp is not None:
            # b^2 = a^2 (1 - 1/Kp^2) =: a^2 e;  x^2/a^2 + r^2/(a^2 e) <= 1  <=>  a^2 >= x^2 + r^2/e
            e = 1.0 - 1.0 / (kp * kp)
            a = math.sqrt(float(np.max(x * x + r2 / e))) * (1.0 + 1e-9)  # round-off: keep every point inside
            cand = (a * a * a * e, off, a, kp)
        else:
            e_min = 1.0 - 1.0 / (kp_min * kp_min)
            e_max = 1.0 - 1.0 / (kp_max * kp_max)
            axes = xm * np.geomspace(1.0 + 1e-6, 20.0, n_axes)  # candidate semi-major axes
            v, b2 = _cover_volumes(axes, x, r2, e_min, e_max)
            i = int(np.argmin(v))
            if np.isfinite(v[i]):  # refine between the neighbours of the best a
                axes = np.linspace(axes[max(i - 1, 0)], axes[min(i + 1, len(axes) - 1)], 81)
                v, b2 = _cover_volumes(axes, x, r2, e_min, e_max)
                i = int(np.argmin(v))
            cands = []
            if np.isfinite(v[i]):
                cands.append((float(v[i]), off, float(axes[i]), 1.0 / math.sqrt(1.0 - b2[i] / (axes[i] * axes[i]))))
            for k_fixed in (kp_min, kp_max):  # the bounds, solved exactly (tight)
                e = 1.0 - 1.0 / (k_fixed * k_fixed)
                a0 = math.sqrt(float(np.max(x * x + r2 / e))) * (1.0 + 1e-9)
                cands.append((a0 * a0 * a0 * e, off, a0, k_fixed))
            cand = min(cands)
        if best is None or cand[0] < best[0]:
            best = cand
    if best is None:
        raise ValueError("fit_cover: n_offsets must be at least 1")
    _, off, a, k = best
    c = a / k
    if kp is None:
        c *= 1.0 - 1e-9  # round-off: keep every point inside (a fixed, b grows)
        k = a / c
    mid = centre + off * u
    return mid - c * u, mid + c * u, float(k)


def _cover_volumes(a: np.ndarray, x: np.ndarray, r2: np.ndarray, e_min: float,
                   e_max: float) -> tuple[np.ndarray, np.ndarray]:
    """Volume (over 4/3 pi) of the least cover with semi-major axis ``a`` (each), and its b^2.

    ``x``, ``r2``: the points' axial offsets and squared radial distances.  The least b^2
    containing every point for each a; Kp < kp_min is fattened to kp_min, Kp > kp_max is inf.
    """
    b2 = np.max(r2[None, :] / (1.0 - (x * x)[None, :] / (a * a)[:, None]), axis=1)
    b2 = np.maximum(b2, a * a * e_min)
    return np.where(b2 <= a * a * e_max, a * b2, np.inf), b2


def fit_covers(robot: Robot, n: int = 4000, seed: int = 0, kp_min: float = KP_MIN,
               kp_max: float = KP_MAX) -> list[EllipsoidSpec]:
    """One fitted cover per moving body with collision geometry (robot files without ellipsoids).

    The first joint's body (the turntable on the base) gets none, as in the
    paper, whose covers start at the upper arm: it only spins about its own
    axis, so the field cannot move it away from anything, while eq (24) would
    switch off the attraction on that joint whenever the bench it stands on
    entered its D_min (measured on the UR5: it then never turned to the target).
    """
    out = []
    for j in range(2, robot.model.njoints):
        pts = link_surface_points(robot, j, n, seed)
        if len(pts) < 4:
            continue
        p1, p2, kp = fit_cover(pts, kp_min=kp_min, kp_max=kp_max)
        link = joint_link_name(robot, j)
        frame = robot.model.frames[robot.model.getFrameId(link)]
        # points are in the joint frame; express the foci in the link frame
        p1l, p2l = (frame.placement.actInv(p) for p in (p1, p2))
        out.append(EllipsoidSpec(name=f"{link}_fit", frame=link, p1=_xyz([float(v) for v in p1l]),
                                 p2=_xyz([float(v) for v in p2l]), kp=math.ceil(kp * 1e6) / 1e6))
    return out


@dataclass(frozen=True)
class CoverReport:
    """How one ellipsoid covers its link.

    Attributes:
        name, link, frame: The ellipsoid, its link, the frame its foci are in.
        p1, p2: Foci in that frame [m].
        kp: Kp.
        coverage: Fraction of the link's collision surface inside D_min.
        volume_ratio: Volume of D_min / volume of the link's convex hull.
        fitted: Whether the cover was fitted (robot file without ellipsoids).
    """

    name: str
    link: str
    frame: str
    p1: tuple[float, float, float]
    p2: tuple[float, float, float]
    kp: float
    coverage: float
    volume_ratio: float
    fitted: bool = False

    def as_dict(self) -> dict:
        """The report as plain data (tuples as lists), for JSON."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


def cover_report(robot: Robot, ellipsoids: list[EllipsoidSpec] | None = None, n: int = 4000,
                 seed: int = 0) -> list[CoverReport]:
    """Coverage and volume ratio of every cover of ``robot`` (or of ``ellipsoids``)."""
    specs = robot.ellipsoids if ellipsoids is None else ellipsoids
    fitted = bool(robot.extra.get("fitted_covers")) if ellipsoids is None else False
    out = []
    cache: dict[int, np.ndarray] = {}
    for e in specs:
        fr = robot.model.frames[robot.model.getFrameId(e.frame)]
        j = int(fr.parentJoint)
        if j not in cache:
            cache[j] = link_surface_points(robot, j, n, seed)
        pts = cache[j]
        p1 = fr.placement.act(np.asarray(e.p1, float))
        p2 = fr.placement.act(np.asarray(e.p2, float))
        out.append(CoverReport(name=e.name, link=joint_link_name(robot, j), frame=e.frame, p1=_xyz(e.p1),
                               p2=_xyz(e.p2), kp=e.kp, coverage=coverage(p1, p2, e.kp, pts),
                               volume_ratio=volume_ratio(p1, p2, e.kp, pts), fitted=fitted))
    return out
