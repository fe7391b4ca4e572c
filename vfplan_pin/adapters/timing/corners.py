"""Corner reduction and joint-space distances: which waypoints a timed path keeps, and how far it strays.

Ramer-Douglas-Peucker in joint space (:func:`reduce_corners`): a waypoint is kept where the chord
between kept neighbours would pass more than the tolerance [rad, Euclidean] from the planned
path; the kept polyline and the planned one are then within the tolerance of each other both
ways.  :func:`chord_deviation` is how far each kept chord is from the waypoints it replaces.
"""

from __future__ import annotations

import numpy as np

__all__ = ["reduce_corners", "chord_deviation"]

_MERGE_TOL = 1e-12  # consecutive waypoints closer than this [rad, every joint] are one waypoint


def _dedupe(path: np.ndarray, tol: float = _MERGE_TOL) -> np.ndarray:
    """Consecutive waypoints within ``tol`` [rad, every joint] merged; the path's first and last stay exact."""
    if len(path) < 2:
        return path
    # a waypoint is kept when it moved from the one before it (a run of sub-tol steps, each merged, stays
    # within a few tol of where it started)
    keep = np.concatenate([[True], np.max(np.abs(np.diff(path, axis=0)), axis=1) > tol])
    keep = np.flatnonzero(keep)
    if keep[-1] != len(path) - 1:  # the end merged into the waypoint before it: end on the path's end
        if len(keep) > 1:
            keep[-1] = len(path) - 1
        else:
            keep = np.append(keep, len(path) - 1)
    return path[keep]


def _point_segment_distance(pts: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    L2 = float(ab @ ab)
    if L2 == 0.0:
        return np.linalg.norm(pts - a, axis=1)
    s = np.clip((pts - a) @ ab / L2, 0.0, 1.0)
    return np.linalg.norm(pts - a - s[:, None] * ab, axis=1)


def reduce_corners(path: np.ndarray, tol: float) -> np.ndarray:
    """Indices of the waypoints Ramer-Douglas-Peucker keeps at tolerance ``tol`` [rad].

    Every dropped waypoint is within ``tol`` (joint-space Euclidean distance)
    of the chord between the kept waypoints around it; the first and the last
    are always kept.  ``tol = 0`` keeps every waypoint that is not exactly on
    the chord of its kept neighbours.
    """
    path = np.asarray(path, dtype=float)
    n = len(path)
    if n <= 2:
        return np.arange(n)
    keep = np.zeros(n, dtype=bool)
    keep[0] = keep[-1] = True
    stack = [(0, n - 1)]
    while stack:
        i, j = stack.pop()
        if j - i < 2:
            continue
        d = _point_segment_distance(path[i + 1:j], path[i], path[j])
        k = int(np.argmax(d))
        if d[k] > tol:
            m = i + 1 + k
            keep[m] = True
            stack.append((i, m))
            stack.append((m, j))
    return np.flatnonzero(keep)


def _polyline_distance(points: np.ndarray, poly: np.ndarray, chunk: int = 256) -> np.ndarray:
    """Distance from each point to the polyline ``poly`` (joint space, Euclidean)."""
    points = np.asarray(points, float)
    poly = np.asarray(poly, float)
    if len(poly) == 1:
        return np.linalg.norm(points - poly[0], axis=1)
    a, ab = poly[:-1], np.diff(poly, axis=0)
    L2 = np.einsum("ij,ij->i", ab, ab)
    L2s = np.where(L2 > 0, L2, 1.0)
    out = np.empty(len(points))
    for s in range(0, len(points), chunk):
        p = points[s:s + chunk]
        rel = p[:, None, :] - a[None, :, :]  # (m, S, nq)
        u = np.clip(np.einsum("msk,sk->ms", rel, ab) / L2s, 0.0, 1.0)
        u = np.where(L2 > 0, u, 0.0)
        d = np.linalg.norm(rel - u[..., None] * ab[None], axis=2)
        out[s:s + chunk] = d.min(axis=1)
    return out


def chord_deviation(path: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Per chord of the kept waypoints ``path[idx]``: how far [rad] the waypoints between its ends are from it.

    The largest distance of the original waypoints between the chord's ends (0 for a chord between neighbours).
    """
    out = np.zeros(max(len(idx) - 1, 0))
    for k, (i, j) in enumerate(zip(idx[:-1], idx[1:], strict=True)):
        if j - i >= 2:
            out[k] = float(np.max(_point_segment_distance(path[i + 1:j], path[i], path[j])))
    return out
