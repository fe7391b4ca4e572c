"""Refining any joint path (an array or an ``og.PathGeometric``) with the virtual-force dynamics."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vfplan_pin.adapters.ompl.space import _as_array
from vfplan_pin.config import PlannerConfig
from vfplan_pin.engine.build import build_engine
from vfplan_pin.engine.eq15_dynamics import critical_stiffness
from vfplan_pin.engine.loop import Engine, StopRule
from vfplan_pin.engine.references import Carrot
from vfplan_pin.engine.result import Status
from vfplan_pin.model.obstacles import Obstacle
from vfplan_pin.model.paths import CHECK_RESOLUTION, check_path, path_length, smoothness
from vfplan_pin.model.robot import Robot


# ----------------------------------------------------------------------
# path refinement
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
        pieces_refined: Pieces (runs of input segments) replaced by VF motion.
        segments_kept: Input segments kept as they were (the VF motion failed the check there).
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


#: K_att [N] of :func:`refine_path`'s default configuration (the paper's is 200 N).
REFINE_ATTRACTION_N = 20.0


def _pursue(engine: Engine, wps: np.ndarray, *, lead: float, rate: float, k_track: np.ndarray, tol: float,
            max_iterations: int, stall_window: int = 60, min_lead: float | None = None,
            free_distance: float = 0.05) -> tuple[np.ndarray | None, str]:
    """VF motion along the polyline ``wps`` by carrot following (:class:`~vfplan_pin.engine.references.Carrot`).

    Returns ``(states, reason)``; ``states`` is ``None`` when a step collides
    (``collision``), the arm stops progressing (``stalled``) or the iteration
    cap is hit (``max_iterations``).
    """
    robot, checker = engine.robot, engine.checker
    data = robot.model.createData()
    carrot = Carrot(wps, lead=lead, min_lead=lead if min_lead is None else min_lead, rate=rate,
                    free_distance=free_distance, tol=tol, clearance=lambda q: checker.clearance(q).distance,
                    forward=lambda q: np.asarray(robot.ee_position(q, data), float))
    stop = StopRule(max_iterations=max_iterations, stall_window=stall_window, stall_tolerance=1e-4,
                    keep_colliding_step=False)
    out, trace = engine.run(wps[0], carrot, stop, rest=carrot.ref[0], stiffness=k_track)
    if out.status is not Status.REACHED:
        return None, str(out.status)
    return np.vstack([np.array(trace.path), wps[-1][None, :]]), "converged"


def refine_path(robot: Robot, obstacles: Sequence[Obstacle], path, *, config: PlannerConfig | None = None,
                allowed_contacts=(), lead: float = 1.0, min_lead: float = 0.1, free_distance: float = 0.05,
                rate: float = 0.1, resolution: float = CHECK_RESOLUTION, joint_tolerance: float = 1e-3,
                max_iterations: int = 5000) -> RefinedPath:
    """Refine any joint path with the virtual-force dynamics: smoother, more clearance, still valid.

    The approach -- the paper's "attractive force drives the end-effector
    along a preplanned path", with the joint springs resting on that path:

    * A reference configuration (the carrot) moves along the input path, at
      most ``rate`` [rad] of joint-space arc length per VF iteration and at
      most a lead ahead of the arm's progress along the path.  The lead is
      ``lead`` [rad] in free space and shrinks linearly to ``min_lead`` as the
      arm's exact clearance drops below ``free_distance`` [m]: the arm cuts
      corners far from obstacles and hugs the path near them.
    * Every iteration is one VF step of the engine (:class:`~vfplan_pin.engine.loop.Engine`,
      eqs (1)-(24)) with the springs resting at the carrot (critically damped
      stiffness, so the arm follows in joint space without overshoot), the
      end-effector pulled to the carrot's forward kinematics and the 3D-F2 field
      pushing the links off obstacles.  Inertia and damping round the path's
      corners; the field adds clearance.
    * When the carrot reaches a piece's last waypoint the pull is switched off
      (a saturating pull dithers around a point it has reached) and the
      springs settle the arm within ``joint_tolerance`` [rad] (the field off too
      once it stops the arm closing in); the waypoint is appended, so pieces
      join at input waypoints.
    * Each piece is checked densely with Coal (every ``resolution`` rad).  It
      is accepted if its clearance is > 0 and >= the input path's minimum
      clearance, and it is not less smooth than the input piece
      (:func:`smoothness`).  Otherwise it is retried with half the lead and
      with twice ``free_distance``, then split at its middle waypoint and both
      halves refined again.  A single input segment is kept as it is (a
      straight segment is already as smooth as a path can be).

    The default configuration is the paper preset with K_att =
    :data:`REFINE_ATTRACTION_N` (20 N instead of 200 N): the paper's pull
    reaches its full 200 N within a millimetre, so chasing a moving point with
    it makes the end-effector dither around the point; on Task 1 paths from
    RRTConnect that made the refined paths 20-100x less smooth.  Without any
    pull (springs and field only) the arm cut through the plate more often.

    Args:
        robot, obstacles, allowed_contacts: The problem.
        path: (N, nq) array or ``og.PathGeometric`` [rad].
        config: VF parameters (``None``: see above).
        lead, min_lead: Carrot lead in free space and at contact [rad].
        free_distance: Clearance [m] from which the full lead is used.
        rate: Carrot speed [rad per iteration].
        resolution: Dense-check spacing [rad] (at most 0.01).
        joint_tolerance: Convergence at a piece's end [rad].
        max_iterations: Iteration cap per piece and attempt.
    """
    t0 = time.perf_counter()
    n = robot.nq
    p_in = _as_array(path, n)
    resolution = min(float(resolution), CHECK_RESOLUTION)
    if config is None:
        base = PlannerConfig()
        config = base.replace(attraction=dataclasses.replace(base.attraction, k_att=REFINE_ATTRACTION_N))
    engine = build_engine(robot, obstacles, config, allowed_contacts, step_check_rad=resolution)
    chk = engine.checker
    keep = [0] + [i for i in range(1, len(p_in)) if np.linalg.norm(p_in[i] - p_in[i - 1]) > 1e-9]
    wps = p_in[keep]
    before = check_path(chk, p_in, resolution)
    sm_before = smoothness(p_in)
    if len(wps) < 2:
        return RefinedPath(p_in.copy(), p_in, before.valid, before.min_clearance_m, before.min_clearance_m,
                           sm_before, sm_before, 0.0, 0.0, time_s=time.perf_counter() - t0,
                           message="a single configuration: nothing to refine")
    threshold = max(before.min_clearance_m, 0.0)
    k_track = critical_stiffness(config.dynamics, n, 1.0)

    attempts = ((lead, free_distance), (lead / 2, free_distance), (lead, 2 * free_distance))

    def run_piece(a: int, b: int) -> np.ndarray | None:
        if b - a < 2:
            return None
        original = smoothness(wps[a:b + 1])
        for ld, fd in attempts:
            piece, _ = _pursue(engine, wps[a:b + 1], lead=ld, min_lead=min(min_lead, ld), free_distance=fd,
                               rate=rate, k_track=k_track, tol=joint_tolerance, max_iterations=max_iterations)
            if piece is None:
                continue
            c = check_path(chk, piece, resolution)
            if c.valid and c.min_clearance_m >= threshold and smoothness(piece) <= original + 1e-12:
                return piece
        return None

    pieces: list[np.ndarray] = []
    stats = {"refined": 0, "kept": 0}

    def refine(a: int, b: int) -> None:
        piece = run_piece(a, b)
        if piece is None and b - a > 1:
            m = (a + b) // 2
            refine(a, m)
            refine(m, b)
            return
        if piece is None:
            piece = wps[a:b + 1]
            stats["kept"] += 1
        else:
            stats["refined"] += 1
        pieces.append(piece if not pieces else piece[1:])

    refine(0, len(wps) - 1)
    out = np.vstack(pieces)
    after = check_path(chk, out, resolution)
    if not after.valid or after.min_clearance_m < threshold:
        # only possible when the input itself fails the check: return it untouched
        out, after = p_in.copy(), before
        stats = {"refined": 0, "kept": len(wps) - 1}
    sm_after = smoothness(out)
    if stats["refined"] and sm_after > sm_before and after.min_clearance_m < before.min_clearance_m + 1e-4:
        # each refined piece was smoother, but their junctions made the whole path less so, for
        # less than 0.1 mm of clearance: keep the input
        out, after, sm_after = p_in.copy(), before, sm_before
        stats = {"refined": 0, "kept": len(wps) - 1}
    msg = (f"refined {stats['refined']} piece(s), kept {stats['kept']} input segment(s); clearance "
           f"{before.min_clearance_m * 1000:.1f} -> {after.min_clearance_m * 1000:.1f} mm, smoothness "
           f"{sm_before:.3g} -> {sm_after:.3g} rad^2")
    return RefinedPath(out, p_in, bool(after.valid), before.min_clearance_m, after.min_clearance_m,
                       sm_before, sm_after, path_length(p_in), path_length(out), stats["refined"],
                       stats["kept"], time.perf_counter() - t0, msg)
