"""What kind of contact a judged collision was: the arm moving towards what it touched, or not.

At the judge's first touching sample ``k`` (time ``t_k``,
:attr:`~vfplan_pin.model.space_time.SpaceTime.collision_time_s`) the pair that touched is measured
again with Coal at the sample before, ``k - 1``
(a positive distance, so the witness points and the normal are well defined;
the judge samples at 1 kHz):

* ``p_a`` (on the arm's link) and ``p_b`` (on the obstacle, or on the other link
  of a self pair): Coal's nearest points, over the parts of the two named bodies;
* ``n = (p_b - p_a) / |p_b - p_a|``: the unit normal **from the arm to the obstacle**;
* ``v_a = J(p_a) qd``: the velocity of the arm's witness point [m/s], with ``J``
  the world-frame Jacobian of the link's body at ``p_a`` (Pinocchio) and
  ``qd = (q_k - q_{k-1}) / (t_k - t_{k-1})`` the trajectory's joint velocity over the
  touching interval; the obstacle's own velocity is **not** in it;
* ``arm_approach = n . v_a`` [m/s]: how fast the arm's point moves towards the
  obstacle (for a self pair, ``n . (v_a - v_b)``, both points the arm's);
  ``obstacle_approach = -n . v_b`` [m/s]: how fast the obstacle's point comes at
  the arm (0 for a static obstacle).

The kind is ``towards`` when ``arm_approach > TOWARDS_MPS`` (the arm moved into
the contact), else ``rest-or-receding`` (the arm at rest or moving away: hit by
something it could not escape).  The pair's class: ``moving`` (an obstacle with a
motion), ``static`` or ``self``.
"""

from __future__ import annotations

import math

import coal
import numpy as np
import pinocchio as pin

from vfplan_pin.engine.problem import Problem

__all__ = ["TOWARDS_MPS", "contact_kind"]

#: The arm's approach speed above which a contact counts as the arm moving towards the obstacle [m/s]
#: (5 mm/s: well above the numerical noise of a held pose, well below any commanded motion).
TOWARDS_MPS = 0.005


def _link_parts(robot, data, gdata, link: str) -> list[tuple[object, pin.SE3, int]]:
    """(Coal geometry, world placement, parent joint) of each collision geometry of ``link``."""
    out = []
    for i, (g, lk) in enumerate(zip(robot.collision_model.geometryObjects, robot.geometry_link, strict=True)):
        if lk == link:
            out.append((robot.meshes.get(i, g.geometry), gdata.oMg[i], int(g.parentJoint)))
    return out


def _point_velocity(model, data, joint: int, point: np.ndarray, qd: np.ndarray) -> np.ndarray:
    if joint == 0:
        return np.zeros(3)
    J = pin.getJointJacobian(model, data, joint, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    tw = J @ qd
    return tw[:3] + np.cross(tw[3:], point - data.oMi[joint].translation)


def contact_kind(pb: Problem, times: np.ndarray, qs: np.ndarray, collision_time_s: float,
                 pair: tuple[str, str]) -> dict:
    """The contact's witness points, normal and approach speeds, and its kind (see the module docstring).

    Args:
        pb: The problem (its robot and obstacles; the obstacles are moved to the contact time and back to t = 0).
        times, qs: The judged trajectory, (N,) [s] and (N, nq) [rad].
        collision_time_s: The judge's first touching time [s] (one of ``times``).
        pair: What touched: (link, obstacle name) or (link, link).

    Returns:
        A JSON-safe mapping of ``kind``, ``with``, ``arm_approach_mps``, ``obstacle_approach_mps``, ``normal``
        (arm -> obstacle), ``arm_point``, ``obstacle_point`` [m], ``distance_m`` (at the sample before),
        ``time_s`` (that sample's time).
    """
    from vfplan_pin.model.scene_motion import MovingScene

    robot = pb.robot
    model = robot.model
    k = int(np.argmin(np.abs(np.asarray(times) - collision_time_s)))
    j0 = max(k - 1, 0)
    dt = float(times[k] - times[j0]) if k > j0 else 1.0
    qd = (qs[k] - qs[j0]) / dt if k > j0 else np.zeros(robot.nq)
    q = np.asarray(qs[j0], float)
    t = float(times[j0])
    data = model.createData()
    gdata = pin.GeometryData(robot.collision_model)
    pin.computeJointJacobians(model, data, q)
    pin.updateGeometryPlacements(model, data, robot.collision_model, gdata, q)
    link, other = pair
    obstacle = next((ob for ob in pb.obstacles if ob.name == other), None)
    scene = MovingScene(pb.obstacles)
    scene.update(t)
    try:
        a_parts = _link_parts(robot, data, gdata, link)
        if obstacle is not None:
            b_parts = [(s, pl, -1) for s, pl in zip(obstacle.shapes, obstacle.placements, strict=True)]
            with_ = "static" if obstacle.spec.motion is None else "moving"
        else:
            b_parts = _link_parts(robot, data, gdata, other)
            with_ = "self"
        req = coal.DistanceRequest()
        req.enable_signed_distance = True
        best: tuple[float, np.ndarray | None, np.ndarray | None, int, int] = (math.inf, None, None, 0, 0)
        normal = np.zeros(3)
        for ga, pa, ja in a_parts:
            for gb, pbl, jb in b_parts:
                res = coal.DistanceResult()
                d = coal.distance(ga, coal.Transform3s(pa.rotation, pa.translation), gb,
                                  coal.Transform3s(pbl.rotation, pbl.translation), req, res)
                if d < best[0]:
                    best = (float(d), np.array(res.getNearestPoint1()), np.array(res.getNearestPoint2()), ja, jb)
                    normal = np.array(res.normal, float)  # Coal: from the first shape to the second
        d, pa_, pb_, ja, jb = best
        if pa_ is None or pb_ is None:
            return {"kind": None, "with": with_}
        p_a, p_b = pa_, pb_
        gap = p_b - p_a
        size = float(np.linalg.norm(gap))
        n = gap / size if size > 1e-9 else normal / max(float(np.linalg.norm(normal)), 1e-12)
        v_a = _point_velocity(model, data, ja, p_a, qd)
        if with_ == "self":
            v_b = _point_velocity(model, data, jb, p_b, qd)
            arm = float(n @ (v_a - v_b))
        else:
            v_b = np.zeros(3)
            if obstacle is not None and obstacle.spec.motion is not None:
                v, w = obstacle.spec.motion.twist(t)
                centre = np.asarray(obstacle.spec.pose_at(t).position, float)
                v_b = np.asarray(v, float) + np.cross(np.asarray(w, float), p_b - centre)
            arm = float(n @ v_a)
        return {"kind": "towards" if arm > TOWARDS_MPS else "rest-or-receding", "with": with_,
                "arm_approach_mps": arm, "obstacle_approach_mps": float(-(n @ v_b)) if with_ != "self" else 0.0,
                "normal": [float(x) for x in n], "arm_point": [float(x) for x in p_a],
                "obstacle_point": [float(x) for x in p_b], "distance_m": d, "time_s": t}
    finally:
        scene.update(0.0)
