"""Refining a certified joint path with the 3D-F2 field: an elastic band (Quinlan and Khatib, 1993).

The VF layer of the hybrid method and :func:`vfplan_pin.adapters.ompl.refine.refine_path`.
A global path from OMPL is short but grazes obstacles (simplified paths pass
0.0-0.4 mm from them), while the paper's field balances the pull about 50 mm
out: a VF layer that chases such a path stalls.  So the layer does not chase
it: it bends it.

**The force model is the paper's.**  The path is resampled into a band of
configurations ``q_i`` (about :data:`BAND_SPACING_RAD` apart).  On each, the
3D-F2 field of eqs (10)-(14) (the robot's ellipsoids, Coal's obstacle points,
eq (13)'s direction) acts on the links, and eqs (17)-(21) turn it into joint
torques ``tau_i = sum J^T F_rep``, exactly as in the planner's loop
(:class:`~vfplan_pin.forces.assemble.ForceAssembly`, no attraction).  The
band's speed ratio Er of eq (10) is a constant, :data:`BAND_ER` (a band has no
speed; Er = 0 would make the field a step at D_min).  The band moves by the
overdamped limit of eq (15) (inertia neglected, damping ``beta``):

    beta dq_i/dt = tau_i + k (q_{i-1} - 2 q_i + q_{i+1})

the second term being the band's internal contraction (springs between
neighbours: it keeps the band short and smooth).  One explicit step per
iteration, the repulsion scaled so that a fully pushed link moves at most
:data:`BAND_STEP_RAD`.  The ends stay fixed.

**Never worse.**  The band replaces the input only if it is certified
(boolean, every 0.01 rad, self-collision included), at most 1.1x the input's
length, not less smooth (:func:`~vfplan_pin.model.paths.summed_squared_jerk`, the summed squared
jerk of the path's geometry), and
clear of everything by a margin the input is not: the largest of
:data:`MARGINS_M` the band passes while the input fails it (boolean queries
with Coal's security margin, no distance computed).  Otherwise the input is
kept as it is.  So the result is valid, never longer than 1.1x, never less
smooth, and never closer to the obstacles than the input.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vfplan_pin.engine.loop import Engine
from vfplan_pin.forces.arguments import count, number, real_array, within_limits
from vfplan_pin.model.fast_validity import existing_fast_validity
from vfplan_pin.model.paths import (
    CHECK_RESOLUTION,
    certify_path,
    corner_waypoints,
    densify,
    path_length,
    summed_squared_jerk,
)

__all__ = ["BandReport", "refine_band", "BAND_SPACING_RAD", "BAND_ER", "BAND_STEP_RAD", "NEAR_M", "MARGINS_M"]

#: Joint-space spacing of the band's configurations [rad].
BAND_SPACING_RAD = 0.15
#: The band's speed ratio Er (eq (10)) [-]: D_max = D_min + Er |L| on every link.
BAND_ER = 0.5
#: The largest step a fully pushed band configuration makes per iteration [rad].
BAND_STEP_RAD = 0.02
#: The lever arm [m] at which a full push Kf moves a joint by ``step_rad`` per iteration (measured: 0.2 m,
#: a stronger push, proved a clearance on fewer MotionBenchMaker paths, 7 of 20 against 9 of 20).
LEVER_M = 1.0
#: The field acts on a band configuration only when an obstacle is within this distance of the robot [m]
#: (one boolean broad-phase query with this security margin, robot against scene); beyond, the internal
#: springs alone move it.
NEAR_M = 0.05
#: The clearances [m] a refined piece may prove that its input piece does not, largest first.
MARGINS_M = (0.03, 0.02, 0.01, 0.005, 0.002, 0.001, 0.0005, 0.00025, 0.0001)


@dataclass
class BandReport:
    """What the band did.

    Attributes:
        pieces: Pieces considered (the whole path: 1).
        refined_pieces: Pieces replaced by the band.
        refined_length_fraction: Fraction of the input's length that was replaced [-].
        margin_after_m: Per refined piece, the margin [m] the input failed and the band passed (the
            clearance before was below it, after at least it).
        length_before_rad, length_after_rad: Joint-space lengths [rad].
        smoothness_before, smoothness_after: :func:`~vfplan_pin.model.paths.summed_squared_jerk` [rad^-3].
        iterations: Band iterations.
    """

    pieces: int = 0
    refined_pieces: int = 0
    refined_length_fraction: float = 0.0
    margin_after_m: list[float] = field(default_factory=list)
    length_before_rad: float = 0.0
    length_after_rad: float = 0.0
    smoothness_before: float = 0.0
    smoothness_after: float = 0.0
    iterations: int = 0


def refine_band(engine: Engine, path: np.ndarray, *, iterations: int = 10, spacing: float = BAND_SPACING_RAD,
                contraction: float = 0.25, step_rad: float = BAND_STEP_RAD, er: float = BAND_ER,
                near: float | None = None,
                margins: tuple[float, ...] = MARGINS_M,
                resolution: float = CHECK_RESOLUTION) -> tuple[np.ndarray, BandReport]:
    """Bend a certified joint path away from obstacles with the 3D-F2 field (see the module docstring).

    Args:
        engine: The engine whose robot, field and collision checker are used (no attraction).
        path: (N, nq) certified waypoints [rad].
        iterations: Band iterations.
        spacing: Joint spacing of the band's configurations [rad].
        contraction: The internal springs' step gain, in (0, 0.5] (0.5: each configuration moves to its
            neighbours' midpoint).
        step_rad: Largest step of a fully pushed configuration per iteration [rad].
        er: The band's Er of eq (10).
        margins: The clearances a refined piece may prove [m], largest first.
        resolution: Certification spacing [rad].

    Returns:
        ``(path, report)``: the refined path (waypoints; the input's own where it was kept).

    Raises:
        ConfigError: ``path`` not an (N, nq) array of finite joint positions within the joint limits, or a
            parameter out of its range (the ranges above; ``near``, ``margins`` >= 0 [m]).
    """
    n = engine.robot.nq
    p = real_array(path, "refine_band.path", (None, n), f"finite joint positions [rad], shape (N, {n})")
    within_limits(p, engine.robot.lower, engine.robot.upper, "refine_band.path", engine.robot.joint_names)
    iterations = count(iterations, "refine_band.iterations", "an integer >= 0")
    spacing = number(spacing, "refine_band.spacing", "a finite joint spacing > 0 [rad]", low=0.0, low_open=True)
    contraction = number(contraction, "refine_band.contraction", "a gain in (0, 0.5]", low=0.0, high=0.5,
                         low_open=True)
    step_rad = number(step_rad, "refine_band.step_rad", "a finite step > 0 [rad]", low=0.0, low_open=True)
    er = number(er, "refine_band.er", "a speed ratio Er in [0, 1] (eq (10))", low=0.0, high=1.0)
    near = NEAR_M if near is None else number(near, "refine_band.near", "a finite distance >= 0 [m]", low=0.0)
    margins = tuple(number(m, "refine_band.margins", "finite clearances >= 0 [m]", low=0.0) for m in margins)
    resolution = number(resolution, "refine_band.resolution", "a finite joint spacing > 0 [rad]", low=0.0,
                        low_open=True)
    rep = BandReport(length_before_rad=path_length(p), smoothness_before=summed_squared_jerk(p))
    if len(p) < 2:
        rep.length_after_rad, rep.smoothness_after = rep.length_before_rad, rep.smoothness_before
        return p.copy(), rep
    robot, checker = engine.robot, engine.checker
    kin, assembly = engine.kinematics, engine.assembly
    data = robot.model.createData()
    # the band: the path's corners (a densified input comes back as its waypoints), every segment
    # resampled at most ``spacing`` apart
    band = densify(corner_waypoints(p), spacing)
    fixed = np.zeros(len(band), dtype=bool)
    fixed[[0, len(band) - 1]] = True
    zero = np.zeros(robot.nq)
    kf = float(assembly.field.params.k_f)
    # a link pushed with Kf at LEVER_M from a joint moves that joint by step_rad per iteration
    gain = step_rad / (kf * LEVER_M)
    lo, hi = robot.lower, robot.upper
    done = 0
    # the boolean queries through the checker's sphere filter where it has one: the same answers, Coal
    # asked only what the spheres cannot prove (model/fast_validity.py)
    fv = existing_fast_validity(checker)
    for _ in range(iterations):
        done += 1
        tau = np.zeros_like(band)
        close = np.zeros(len(band), dtype=bool)
        # the field only where something is within NEAR_M (a boolean query, all the band's inner
        # configurations at once where the spheres serve); beyond, the springs alone
        if fv is not None:
            close[1:-1] = fv.in_collision_many(band[1:-1], near, scene_only=True)
        else:
            close[1:-1] = [checker.in_collision(x, near, scene_only=True) for x in band[1:-1]]
        for i in np.flatnonzero(close):
            state = kin._state(data, band[i], zero)  # band[i] is finite: the checked input, moved and clipped
            state.er = er
            tau[i] = assembly._step(state, None).tau
        lap = np.zeros_like(band)
        lap[1:-1] = band[:-2] - 2.0 * band[1:-1] + band[2:]
        move = contraction * lap + gain * tau
        np.clip(move, -step_rad, step_rad, out=move)
        move[fixed] = 0.0
        new = np.clip(band + move, lo, hi)
        # a configuration never moves into a collision (one that had NEAR_M of clearance and moves less
        # than that cannot: no check)
        moved = close.copy()
        moved[1:-1] |= checker.sweep_bounds(band[1:-1], new[1:-1]) >= near
        ask = np.flatnonzero(moved)
        if len(ask):
            hit = (fv.in_collision_many(new[ask]) if fv is not None
                   else np.array([checker.in_collision(x) for x in new[ask]], dtype=bool))
            new[ask[hit]] = band[ask[hit]]
        largest = float(np.max(np.abs(new - band)))
        band = new
        if largest < 1e-4:
            break
    rep.iterations = done
    band[0], band[-1] = p[0], p[-1]
    too_long = path_length(band) > 1.1 * rep.length_before_rad + 1e-12
    # (passing a margin m > 0 certifies the band as well: no separate check at 0)
    if too_long or summed_squared_jerk(band) > rep.smoothness_before * (1 + 1e-12) + 1e-12:
        rep.length_after_rad, rep.smoothness_after = rep.length_before_rad, rep.smoothness_before
        return p.copy(), rep
    for m in margins:  # the largest clearance the band proves and the input does not
        if not certify_path(checker, band, resolution, stop_at_first=True, margin=m):
            if certify_path(checker, p, resolution, stop_at_first=True, margin=m):
                rep.refined_pieces = rep.pieces = 1
                rep.refined_length_fraction = 1.0
                rep.margin_after_m.append(m)
                rep.length_after_rad, rep.smoothness_after = path_length(band), summed_squared_jerk(band)
                return band, rep
            break  # the input is as clear as the band at this margin: nothing proven, keep it
    rep.pieces = 1
    rep.length_after_rad, rep.smoothness_after = rep.length_before_rad, rep.smoothness_before
    return p.copy(), rep
