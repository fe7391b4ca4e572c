"""Refining any joint path (an array or an ``og.PathGeometric``) with the 3D-F2 field: the hybrid's VF layer."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vfplan_pin.adapters.ompl.space import _as_array
from vfplan_pin.config import PlannerConfig
from vfplan_pin.engine.band import refine_band
from vfplan_pin.engine.build import build_engine
from vfplan_pin.forces.ellipsoid_force import EllipsoidFieldForce
from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.model.obstacles import Obstacle
from vfplan_pin.model.paths import CHECK_RESOLUTION, certify_path, densify
from vfplan_pin.model.robot import Robot


@dataclass
class RefinedPath:
    """The outcome of :func:`refine_path`.

    Attributes:
        path: The refined path (N, nq) [rad]; straight joint segments between rows.
        input_path: The path given (N0, nq) [rad].
        valid: The refined path passed the dense Coal check (clearance > 0 and
            >= the input's minimum clearance, or the input itself is returned).
        min_clearance_before_m, min_clearance_after_m: Dense-check minimum
            clearance [m] of the input and of the result.
        smoothness_before, smoothness_after: :func:`smoothness` [rad^2] (lower is smoother).
        length_before_rad, length_after_rad: Joint-space lengths [rad].
        pieces_refined: Pieces replaced by the band.
        segments_kept: Pieces kept as they were (the band could not prove itself clearer there).
        time_s: Wall time [s].
        message: One human line.
    """

    path: np.ndarray
    input_path: np.ndarray
    valid: bool
    min_clearance_before_m: float
    min_clearance_after_m: float
    smoothness_before: float
    smoothness_after: float
    length_before_rad: float
    length_after_rad: float
    pieces_refined: int = 0
    segments_kept: int = 0
    time_s: float = 0.0
    message: str = ""


def refine_path(robot: Robot, obstacles: Sequence[Obstacle], path, *, config: PlannerConfig | None = None,
                allowed_contacts=(), resolution: float = CHECK_RESOLUTION, iterations: int | None = None,
                checker: CollisionChecker | None = None, field: type = EllipsoidFieldForce) -> RefinedPath:
    """Refine any joint path with the 3D-F2 field: more clearance, no longer than 1.1x, no less smooth, valid.

    The hybrid method's VF layer (:func:`vfplan_pin.engine.band.refine_band`,
    whose docstring gives the model: an elastic band in the paper's field),
    for any ``og.PathGeometric`` or (N, nq) array.  The input should be
    certified (OMPL's, at 0.01 rad); the output is the band only where it is
    certified and provably clearer, otherwise the input as it is.  The report
    adds the exact minimum clearance of both (distances, every ``resolution``
    rad: for the report only).

    Args:
        robot, obstacles, allowed_contacts: The problem.
        path: (N, nq) array or ``og.PathGeometric`` [rad].
        config: Parameters (``config.field``: the field; ``config.hybrid``: the band's); ``None``: the defaults.
        resolution: Certification spacing [rad] (at most 0.01).
        iterations: Band iterations (default ``config.hybrid.band_iterations``).
        checker: The shared collision checker of this robot and scene (default: a new one).
        field: The band's repulsive field's class (the paper's ellipsoids).
    """
    t0 = time.perf_counter()
    n = robot.nq
    p_in = _as_array(path, n)
    resolution = min(float(resolution), CHECK_RESOLUTION)
    cfg = config or PlannerConfig()
    h = cfg.hybrid
    engine = build_engine(robot, obstacles, cfg, allowed_contacts, checker, field=field)
    chk = engine.checker
    out, rep = refine_band(engine, p_in, iterations=h.band_iterations if iterations is None else iterations,
                           spacing=h.band_spacing_rad, contraction=h.band_contraction, step_rad=h.band_step_rad,
                           er=h.band_er, resolution=resolution)
    before = float(np.min(chk.path_distances(densify(p_in, resolution)).overall))
    after = before if out is p_in or rep.refined_pieces == 0 else \
        float(np.min(chk.path_distances(densify(out, resolution)).overall))
    valid = not certify_path(chk, out, resolution)
    msg = (f"refined {rep.refined_length_fraction * 100:.0f} % of the path; clearance "
           f"{before * 1000:.1f} -> {after * 1000:.1f} mm, length {rep.length_before_rad:.3f} -> "
           f"{rep.length_after_rad:.3f} rad, smoothness {rep.smoothness_before:.3g} -> {rep.smoothness_after:.3g}")
    return RefinedPath(out, p_in, valid, before, after, rep.smoothness_before, rep.smoothness_after,
                       rep.length_before_rad, rep.length_after_rad, rep.refined_pieces,
                       rep.pieces - rep.refined_pieces, time.perf_counter() - t0, msg)
