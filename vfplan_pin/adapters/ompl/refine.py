"""Refining any joint path (an array or an ``og.PathGeometric``) with the virtual-force dynamics."""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vfplan_pin.adapters.ompl.planner import _tracking_stiffness, _VFStepper
from vfplan_pin.adapters.ompl.space import _as_array
from vfplan_pin.config import PlannerConfig
from vfplan_pin.model.obstacles import Obstacle
from vfplan_pin.model.paths import CHECK_RESOLUTION, check_path, densify, path_length, smoothness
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


def _pursue(stepper: _VFStepper, wps: np.ndarray, *, lead: float, rate: float, k_track, tol: float,
            max_iterations: int, stall_window: int = 60, min_lead: float | None = None,
            free_distance: float = 0.05) -> tuple[np.ndarray | None, str]:
    """VF motion along the polyline ``wps`` by carrot following.

    Returns ``(states, reason)``; ``states`` is ``None`` when a step collides
    (``collision``), the arm stops progressing (``stalled``) or the iteration
    cap is hit (``max_iterations``).
    """
    n = stepper.robot.nq
    min_lead = lead if min_lead is None else min_lead
    ref = densify(wps, min(0.02, min_lead / 4))
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ref, axis=0), axis=1))])
    total = float(s[-1])
    q, v = wps[0].copy(), np.zeros(n)
    track = stepper.dynamics(ref[0], k_track)
    settle = stepper.dynamics(ref[-1], k_track)
    zero = np.zeros(n)
    out = [q.copy()]
    i, sc = 0, 0.0
    best, last = math.inf, 0  # progress: remaining arc length, then distance to the end
    field_on = True
    for it in range(max_iterations):
        win = ref[i:i + 64]
        i += int(np.argmin(np.sum((win - q) ** 2, axis=1)))  # the arm's progress along the path (monotone)
        ld = lead
        if min_lead < lead:
            clr = stepper.checker.clearance(q).distance
            ld = min_lead + (lead - min_lead) * min(max(clr / free_distance, 0.0), 1.0)
        sc = min(sc + rate, max(sc, float(s[i]) + ld), total)
        if sc >= total - 1e-12:
            err = float(np.linalg.norm(q - ref[-1]))
            if err <= tol:
                out.append(wps[-1].copy())
                return np.array(out), "converged"
            progress = total + err
            # settle: springs at the last waypoint and no pull (a saturating pull dithers around a
            # point it has reached); the field stays on until the arm stops closing in, then the
            # springs alone finish (the waypoint itself may lie inside the field)
            tau = stepper.forces(q, v, stepper.ee(q)).tau if field_on else zero
            q1, v1 = settle.step(q, v, tau)
        else:
            progress = 2.0 * total - float(s[i])
            j = int(np.searchsorted(s, sc))
            a = (sc - s[j - 1]) / (s[j] - s[j - 1]) if j > 0 and s[j] > s[j - 1] else 1.0
            qr = ref[j - 1] + a * (ref[j] - ref[j - 1]) if j > 0 else ref[0]
            track.set_rest(qr)
            q1, v1 = track.step(q, v, stepper.forces(q, v, stepper.ee(qr)).tau)
        if progress < best - 1e-4:
            best, last = progress, it
        elif it - last >= stall_window:
            if sc >= total - 1e-12 and field_on:
                field_on, last = False, it
            else:
                return None, "stalled"
        if not stepper.motion_free(q, q1):
            return None, "collision"
        q, v = q1, v1
        out.append(q.copy())
    return None, "max_iterations"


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
    * Every iteration is one VF step (:meth:`vfplan_pin.planner.VirtualForcePlanner.step_forces`
      and eq (15)) with the springs resting at the carrot (critically damped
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
    stepper = _VFStepper(robot, obstacles, config, allowed_contacts, resolution)
    chk = stepper.checker
    keep = [0] + [i for i in range(1, len(p_in)) if np.linalg.norm(p_in[i] - p_in[i - 1]) > 1e-9]
    wps = p_in[keep]
    before = check_path(chk, p_in, resolution)
    sm_before = smoothness(p_in)
    if len(wps) < 2:
        return RefinedPath(p_in.copy(), p_in, before.valid, before.min_clearance_m, before.min_clearance_m,
                           sm_before, sm_before, 0.0, 0.0, time_s=time.perf_counter() - t0,
                           message="a single configuration: nothing to refine")
    threshold = max(before.min_clearance_m, 0.0)
    k_track = _tracking_stiffness(stepper.config, n, 1.0)

    attempts = ((lead, free_distance), (lead / 2, free_distance), (lead, 2 * free_distance))

    def run_piece(a: int, b: int) -> np.ndarray | None:
        if b - a < 2:
            return None
        original = smoothness(wps[a:b + 1])
        for ld, fd in attempts:
            piece, _ = _pursue(stepper, wps[a:b + 1], lead=ld, min_lead=min(min_lead, ld), free_distance=fd,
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
