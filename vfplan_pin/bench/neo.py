"""NEO as an external peer: a reactive QP controller for the dynamic-obstacle benchmark.

NEO (J. Haviland and P. Corke, "NEO: A Novel Expeditious Optimisation Algorithm
for Reactive Motion Control of Manipulators", IEEE RA-L 6(2), 2021,
arXiv:2010.08686) solves one strictly convex quadratic programme per control
cycle for the joint velocities ``qd`` and a slack ``delta``::

    min_x   1/2 x^T Q x + c^T x,      x = [qd (n) [rad/s], delta (3) [m/s]]
    s.t.    J_v(q) qd + delta = nu                    (the differential-kinematics equality)
            A_in x <= b_in                            (velocity dampers: obstacles, joint limits)
            -qd_max <= qd <= qd_max,  |delta| <= 10   (velocity limits, bounded slack)

with ``Q = diag(lambda_q I_n, C_eps I_3)`` and ``C_eps = 1 / e`` (``e`` the
end-effector error [m]), and ``c = [-J_m, 0]`` with ``J_m = dm/dq`` the
manipulability Jacobian of Yoshikawa's ``m = sqrt(det(J J^T))`` (the paper's
linear cost term, which maximises ``m``; ``J`` is the full 6 x n world-frame
Jacobian, as in rtb's example).

The obstacle damper (Faverjon and Tournassoud's velocity damper, the paper's
obstacle-avoidance constraint) for a (robot link, obstacle part) pair at signed
distance ``d`` [m] within the influence distance ``d_i``::

    d_dot >= -xi (d - d_s) / (d_i - d_s),    d_dot = J_d qd - n^T v_o
    <=>  -J_d qd <= xi (d - d_s) / (d_i - d_s) - n^T v_o

where ``n`` is the unit world-frame normal from the obstacle to the link,
``J_d = n^T J_p`` (``J_p`` the world-frame translational Jacobian of the link's
body at its closest point, 3 x n [m/rad]) and ``v_o`` [m/s] the velocity of the
obstacle's closest point: the paper's extension to moving obstacles (the
obstacle's approach speed ``n^T v_o`` tightens the damper; rtb 1.5's
``link_collision_damper`` adds the same term as ``norm_h @ shape.v``).  The
joint-limit damper has the same form on each joint within ``joint_di_rad`` of a
limit (rtb's ``Robot.joint_velocity_damper``, gain 1)::

    -qd_i <= (q_i - q_lo_i - p_s) / (p_i - p_s),    qd_i <= (q_hi_i - q_i - p_s) / (p_i - p_s)

Here NEO servos the end-effector **position only**: ``J_v`` is the 3 linear
rows of the world-frame end-effector Jacobian and ``delta`` has 3 components;
the orientation is free.  ``nu = gain * (target - ee)`` [m/s], its norm capped
at :attr:`NeoParams.max_ee_speed` (rtb's holistic examples scale the command by
``0.7 / e`` beyond 0.5 m).

What comes from where:

* roboticstoolbox-python 1.5: the URDF (the robot file's own example-robot-data
  URDF, read by ``URDF_file``; no network), the end-effector forward kinematics,
  its Jacobian (``ETS.eval``, ``ETS.jacob0``) and Hessian (``ETS.hessian0``)
  for ``J_m``; the joint-limit damper follows ``Robot.joint_velocity_damper``
  (checked against it in the tests).
* Coal: the signed distances and nearest points between the robot's convex
  collision geometry (the hulls the project checks with, ``robot.collision_model``)
  and each obstacle part, through one cached ``coal.ComputeDistance`` per pair
  and transforms updated in place.
* Pinocchio (``robot.model``): the link-point Jacobians ``J_p`` and the geometry
  placements (one ``computeJointJacobians`` per cycle).  rtb 1.5's
  ``link_collision_damper`` is not used: it multiplies a world normal by a
  Jacobian in the shape's own frame at the shape's origin.
* qpsolvers (``solve_qp(..., solver="quadprog")``): the QP.

Collision pairs: every (moving robot geometry, obstacle part) pair, less the allowed
contacts and the robot's mounting surface (the obstacle its base may touch, e.g. the
bench) for the bodies of the first :attr:`NeoParams.mount_exempt_joints` joints: the
UR5's shoulder hull sits 24 mm above its bench, inside ``d_s``, whatever the
joints do, so its damper made every cycle infeasible (the authors' examples start
the dampers at the first moving link; a deployment does not treat the plate the arm
is bolted to as an obstacle of its shoulder).  Damper rows whose distance the
joints cannot change measurably (less than 1e-6 m/s at full speed) are left out.

Infeasibility: the slack makes the equality always satisfiable, but the
dampers, the joint-limit dampers and the speed limits can conflict (a box coming
at two links at once, a joint near its limit in the way of the escape).  The
published method has no answer then; this peer keeps the obstacle dampers as
published, velocity term included, and gives way in this order (each such cycle is
counted in :attr:`NeoRun.infeasible_cycles`):

1. the joint-limit dampers with a stopping angle of 0 (a joint still stops at its limit);
2. the obstacle dampers elastic: one slack per damper row, its square weighted by
   :data:`ELASTIC_WEIGHT` (the least violation, in the same escape directions;
   counted in :attr:`NeoRun.elastic_cycles`, the violated pairs in
   :attr:`NeoRun.unsatisfiable_pairs`);
3. if quadprog still reports no solution (not seen), zero velocity
   (:attr:`NeoRun.stopped_cycles`).

An earlier fallback clipped every damper at 0 ("do not approach any further"):
that drops the obstacle's velocity term, so the arm held still and was hit (4 of
the 100 random problems, issue 23).  Point-cloud
obstacles are not supported.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, NamedTuple

import coal
import numpy as np
import pinocchio as pin

from vfplan_pin.model.obstacles import ObstacleSpec, build_obstacle
from vfplan_pin.model.robot import Robot

__all__ = ["NeoParams", "NeoRun", "NeoStep", "NeoController", "neo_available", "run_neo", "rtb_robot", "ELASTIC_WEIGHT"]

#: Bound on each slack component [m/s] (rtb's NEO example: 10).
SLACK_BOUND = 10.0
#: Weight of the squared violation of the obstacle dampers in the elastic fallback (see the module docstring).
ELASTIC_WEIGHT = 1e6
#: Bound on each damper's violation there [m/s].
ELASTIC_BOUND = 100.0
#: Damper rows whose distance the joints can change by less than this [m/s] at full speed are left out.
_MIN_RATE = 1e-6


def _joint_depth(model: pin.Model, joint: int) -> int:
    """How many joints from the world down to ``joint`` (1 for the first joint of the chain)."""
    depth = 0
    while joint > 0:
        depth += 1
        joint = int(model.parents[joint])
    return depth


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` of two 3-vectors (np.cross costs ~10 us of argument handling per call)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


class NeoStep(NamedTuple):
    """One control cycle's result.

    Attributes:
        qd: Commanded joint velocities [rad/s].
        outcome: 0: NEO's QP solved; 1: infeasible, solved with the joint-limit dampers' stopping angle at 0;
            2: solved with elastic obstacle dampers; 3: that failed too, ``qd = 0`` (see the module docstring).
        min_distance: Least signed distance among the pairs measured [m] (``inf``: none within ``di``).
        ee: End-effector position at ``q`` [m] (rtb).
        unsatisfiable: The pairs (indices into ``NeoController.pair_names``) whose damper the elastic
            solution violated (outcome 2).
    """

    qd: np.ndarray
    outcome: int
    min_distance: float
    ee: np.ndarray
    unsatisfiable: list[int]


@dataclass(frozen=True, kw_only=True)
class NeoParams:
    """NEO's parameters; the defaults are the authors' (paper and rtb examples).

    Attributes:
        lambda_q: Weight of the joint-velocity norm in the QP cost (``lambda_q I_n`` in ``Q``) [-].
        slack_weight: Weight ``C_eps`` of the slack norm [-]; ``None``: the authors' ``1 / e``,
            ``e`` the current end-effector position error [m] (floored at 1e-5 m).
        di: Influence distance ``d_i`` of the obstacle dampers [m].
        ds: Stopping distance ``d_s`` [m].
        xi: Damper gain ``xi`` [m/s].
        gain: End-effector servo gain [1/s]: ``nu = gain * (target - ee)``.
        joint_di_rad: Influence angle ``p_i`` of the joint-limit dampers [rad] (rtb examples: 0.9).
        joint_ds_rad: Stopping angle ``p_s`` of the joint-limit dampers [rad] (rtb examples: 0.05).
        max_ee_speed: Cap on ``|nu|`` [m/s]; ``None``: no cap.
        manipulability: Include the manipulability term ``c = [-J_m, 0]``.
        mount_exempt_joints: The bodies of the first this many joints (the shoulder) are not paired with
            the robot's mounting surface, the obstacle its base may touch (``allowed_contacts``): their
            height over it is fixed by the mount, as the authors' examples start the dampers at the
            first moving link (0: pair every moving body with it).
    """

    lambda_q: float = 0.01
    slack_weight: float | None = None
    di: float = 0.3
    ds: float = 0.05
    xi: float = 1.0
    gain: float = 1.0
    joint_di_rad: float = 0.9
    joint_ds_rad: float = 0.05
    max_ee_speed: float | None = 0.7
    manipulability: bool = True
    mount_exempt_joints: int = 2

    def __post_init__(self) -> None:
        if not (self.di > self.ds >= 0.0):
            raise ValueError(f"NeoParams: expected di > ds >= 0, got di={self.di}, ds={self.ds}")
        if not (self.joint_di_rad > self.joint_ds_rad >= 0.0):
            raise ValueError("NeoParams: expected joint_di_rad > joint_ds_rad >= 0")
        if not self.lambda_q > 0.0 or (self.slack_weight is not None and not self.slack_weight > 0.0):
            raise ValueError("NeoParams: lambda_q and slack_weight must be > 0 (a strictly convex QP)")


@dataclass
class NeoRun:
    """One closed-loop NEO run.

    Attributes:
        t: (n,) time of each state [s], ``t[0] = 0``, spacing ``1 / rate_hz``.
        q: (n, nq) joint positions [rad]; ``q[k+1] = q[k] + qd[k] / rate_hz``.
        qd: (n-1, nq) commanded joint velocities [rad/s].
        cycle_us: (n-1,) wall time of each cycle's controller computation [us]: obstacle transforms,
            kinematics, distances, Jacobians, QP (and its re-solve on infeasibility).
        infeasible_cycles: Cycles in which NEO's QP as posed had no solution (then solved by the
            fallback of the module docstring).
        reached_time_s: First time the end-effector was within tolerance of the target [s], or ``None``.
        status: ``"completed"`` or a short error text.
        stopped_cycles: Cycles where even the elastic QP failed and zero velocity was commanded.
        min_distance: (n-1,) least signed distance [m] over the pairs the controller measured each
            cycle (``inf`` when none was within ``di``).
        unsatisfiable_pairs: ``"link/obstacle"`` -> cycles in which the elastic solution violated that
            pair's damper (counted in ``elastic_cycles``).
        elastic_cycles: Cycles solved with elastic obstacle dampers (the fallback's step 2).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    cycle_us: np.ndarray
    infeasible_cycles: int
    reached_time_s: float | None
    status: str
    stopped_cycles: int = 0
    min_distance: np.ndarray | None = None
    unsatisfiable_pairs: dict[str, int] = field(default_factory=dict)
    elastic_cycles: int = 0


def neo_available() -> bool:
    """True when roboticstoolbox-python and qpsolvers with quadprog import."""
    try:
        import qpsolvers
        import roboticstoolbox  # noqa: F401
    except Exception:  # an optional extra: any import failure means "not available"
        return False
    return "quadprog" in qpsolvers.available_solvers


def _robot_urdf(robot: Robot) -> Path:
    """The URDF the robot file names (``example-robot-data:<path>`` or a path next to the robot file)."""
    import yaml

    from vfplan_pin.io.robot_file import erd_share_dir

    src = Path(robot.source)
    s = str(yaml.safe_load(src.read_text(encoding="utf-8"))["urdf"])
    if s.startswith("example-robot-data:"):
        return erd_share_dir() / "example-robot-data" / "robots" / s.split(":", 1)[1]
    p = Path(s)
    return p if p.is_absolute() else (src.parent / p).resolve()


@lru_cache(maxsize=8)
def _rtb_from_urdf(urdf: str) -> Any:
    import roboticstoolbox as rtb
    from roboticstoolbox.models.URDF.URDFRobot import URDF_file
    from xacrodoc import packages

    from vfplan_pin.io.robot_file import erd_share_dir

    try:
        # example-robot-data's URDFs name their meshes package://example-robot-data/...
        packages.update_package_cache({"example-robot-data": str(erd_share_dir() / "example-robot-data")})
    except Exception:  # no example-robot-data installed: a local URDF may still load
        pass
    elinks, name, _ = URDF_file(Path(urdf))
    return rtb.Robot(elinks, name=name)


def rtb_robot(robot: Robot) -> Any:
    """Rtb's ``Robot`` of the same URDF as ``robot`` (cached per URDF; read from disk, no network)."""
    return _rtb_from_urdf(str(_robot_urdf(robot)))


class NeoController:
    """NEO for one robot and scene: built once, then :meth:`~vfplan_pin.bench.neo.NeoController.step` per control cycle.

    Args:
        robot: The robot (its collision hulls, limits, end-effector frame).
        obstacles: The obstacle specifications (static or with a ``motion``).
        params: NEO's parameters.
        allowed_contacts: (link, obstacle) pairs left out, on top of ``robot.allowed_contacts``.
        velocity_limits: Joint speed limits [rad/s]; ``None``: ``robot.velocity_limit``.
    """

    def __init__(self, robot: Robot, obstacles: Sequence[ObstacleSpec], params: NeoParams = NeoParams(), *,
                 allowed_contacts: Sequence[tuple[str, str]] = (),
                 velocity_limits: np.ndarray | Sequence[float] | None = None):
        self.robot = robot
        self.params = params
        n = robot.nq
        self.n = n
        vl = robot.velocity_limit if velocity_limits is None else np.asarray(velocity_limits, float)
        if vl.shape != (n,) or not np.all(vl > 0):
            raise ValueError(f"velocity_limits: expected {n} positive speeds [rad/s], got {vl}")
        self.qd_max = np.array(vl, float)

        # --- rtb: the end-effector chain of the same URDF
        self.rtb = rtb_robot(robot)
        self.ets = self.rtb.ets(end=robot.ee_frame)
        if self.ets.n != n:
            raise ValueError(f"rtb's chain to {robot.ee_frame} has {self.ets.n} joints, the robot {n}")
        # ETS joint k -> pinocchio q index (through the joints' child link names)
        links, _, _ = self.rtb.get_path(end=robot.ee_frame)
        chain = [lk.name for lk in links if lk.isjoint]
        perm = []
        for name in chain:
            fid = robot.model.getFrameId(name)
            if fid >= len(robot.model.frames):
                raise ValueError(f"rtb's joint link {name!r} is not a Pinocchio frame")
            perm.append(int(robot.model.joints[robot.model.frames[fid].parentJoint].idx_q))
        self.perm = np.array(perm, dtype=int)
        self.lower = np.array(robot.lower, float)
        self.upper = np.array(robot.upper, float)

        # --- Pinocchio: kinematics of the link points, geometry placements
        self.data = robot.model.createData()
        self.gdata = pin.GeometryData(robot.collision_model)

        # --- Coal: robot geometries x obstacle parts, functors cached, transforms updated in place
        allowed = set(robot.allowed_contacts) | {tuple(p) for p in allowed_contacts}
        self.specs = list(obstacles)
        geoms = robot.collision_model.geometryObjects
        self._geom_ids: list[int] = []
        self._geom_tf: list[coal.Transform3s] = []
        self._geom_centre: list[np.ndarray] = []
        radii = []
        for i, g in enumerate(geoms):
            if int(g.parentJoint) == 0:
                continue  # fixed to the world: no joint moves it
            g.geometry.computeLocalAABB()
            self._geom_ids.append(i)
            self._geom_tf.append(coal.Transform3s())
            self._geom_centre.append(np.array(g.geometry.aabb_center, float))
            radii.append(float(g.geometry.aabb_radius))
        self._geom_radius = np.array(radii)
        self._geom_joint = [int(geoms[i].parentJoint) for i in self._geom_ids]
        self._obstacles = []
        self._part_tf: list[coal.Transform3s] = []
        self._part_rel: list[pin.SE3] = []  # part placement relative to its obstacle's pose
        self._part_of: list[int] = []
        self._part_shape: list[Any] = []
        lo: list[np.ndarray] = []
        hi: list[np.ndarray] = []
        for oi, spec in enumerate(self.specs):
            if spec.type == "points":
                raise ValueError(f"obstacle {spec.name!r}: point clouds are not supported by the NEO peer")
            ob = build_obstacle(spec, t=0.0)
            self._obstacles.append(ob)  # keeps the Coal shapes alive
            pose0_inv = spec.pose_at(0.0).se3().inverse()
            for shape, pl in zip(ob.shapes, ob.placements):
                shape.computeLocalAABB()
                self._part_rel.append(pose0_inv * pl)
                self._part_tf.append(coal.Transform3s(pl.rotation, pl.translation))
                self._part_of.append(oi)
                self._part_shape.append(shape)
                lo.append(np.array(shape.aabb_local.min_, float))
                hi.append(np.array(shape.aabb_local.max_, float))
        self._part_lo = np.array(lo).reshape(-1, 3)
        self._part_hi = np.array(hi).reshape(-1, 3)
        self._moving = [oi for oi, s in enumerate(self.specs) if s.motion is not None]
        self.pairs: list[tuple[int, int]] = []  # (index into _geom_ids, part index)
        self.pair_names: list[tuple[str, str]] = []
        self._functors = []
        # the mounting surface: what a link fixed to the world (the base) may touch; the bodies of the
        # first params.mount_exempt_joints joints do not see it (their place over it is the mount's)
        base_links = {robot.geometry_link[i] for i, g in enumerate(geoms) if int(g.parentJoint) == 0}
        self.mounts = sorted({ob for (lk, ob) in allowed if lk in base_links})
        self.exempt_links = sorted({robot.geometry_link[gi] for gi, j in zip(self._geom_ids, self._geom_joint)
                                    if _joint_depth(robot.model, j) <= params.mount_exempt_joints})
        for gk, gi in enumerate(self._geom_ids):
            link = robot.geometry_link[gi]
            for pk, oi in enumerate(self._part_of):
                name = self.specs[oi].name
                if (link, name) in allowed or (name in self.mounts and link in self.exempt_links):
                    continue
                self.pairs.append((gk, pk))
                self.pair_names.append((link, name))
                self._functors.append(coal.ComputeDistance(geoms[gi].geometry, self._part_shape[pk]))
        self._pair_g = np.array([p[0] for p in self.pairs], dtype=int)
        self._pair_p = np.array([p[1] for p in self.pairs], dtype=int)
        self._req = coal.DistanceRequest()  # nearest points always come with the distance (Coal 3)
        self._req.enable_signed_distance = True
        self._res = coal.DistanceResult()
        self._gc = np.zeros((len(self._geom_ids), 3))
        self._pR = np.zeros((len(self._part_of), 3, 3))  # world rotation and translation of each part
        self._pt = np.zeros((len(self._part_of), 3))
        self._twist = [(np.zeros(3), np.zeros(3)) for _ in self.specs]
        self._obstacle_centre = [np.array(s.pose_at(0.0).position, float) for s in self.specs]
        self._update_parts(0.0, first=True)

    # ------------------------------------------------------------------ kinematics (rtb)

    def rtb_q(self, q: np.ndarray) -> np.ndarray:
        """``q`` (Pinocchio order) in the order of rtb's end-effector chain."""
        return np.asarray(q, float)[self.perm]

    def ee_position(self, q: np.ndarray) -> np.ndarray:
        """End-effector position [m] by rtb's forward kinematics."""
        return np.asarray(self.ets.eval(self.rtb_q(q)))[:3, 3].copy()

    def ee_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Rtb's 6 x n world-frame end-effector Jacobian (linear rows first), columns in Pinocchio order."""
        J = np.empty((6, self.n))
        J[:, self.perm] = self.ets.jacob0(self.rtb_q(q))
        return J

    def manipulability_jacobian(self, q: np.ndarray, J: np.ndarray | None = None) -> np.ndarray:
        """``J_m = dm/dq`` (n,) of ``m = sqrt(det(J J^T))`` from rtb's Hessian (as rtb's ``jacobm``)."""
        qr = self.rtb_q(q)
        Je = self.ets.jacob0(qr) if J is None else J[:, self.perm]
        H = self.ets.hessian0(qr, J0=Je)  # (n, 6, n): H[i] = dJ/dq_i
        A = Je @ Je.T
        det = float(np.linalg.det(A))
        out = np.zeros(self.n)
        if det <= 1e-18:
            return out  # singular: no gradient to follow
        m = math.sqrt(det)
        B = np.linalg.solve(A, Je)  # A^-1 J
        out[self.perm] = m * np.tensordot(H, B, axes=([1, 2], [0, 1]))
        return out

    def joint_damper(self, q: np.ndarray, stop_rad: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Joint-limit dampers as rows ``A qd <= b`` (rtb's ``joint_velocity_damper``, both limits).

        Args:
            stop_rad: The stopping angle ``p_s`` [rad]; ``None``: ``params.joint_ds_rad``.  The rows
                (the joints within ``p_i`` of a limit) do not depend on it.
        """
        p = self.params
        ps = p.joint_ds_rad if stop_rad is None else float(stop_rad)
        q = np.asarray(q, float)
        lo_gap, hi_gap = q - self.lower, self.upper - q
        scale = 1.0 / (p.joint_di_rad - ps)
        rows, b = [], []
        for i in np.flatnonzero(lo_gap <= p.joint_di_rad).tolist():
            r = np.zeros(self.n)
            r[i] = -1.0
            rows.append(r)
            b.append((lo_gap[i] - ps) * scale)
        for i in np.flatnonzero(hi_gap <= p.joint_di_rad).tolist():
            r = np.zeros(self.n)
            r[i] = 1.0
            rows.append(r)
            b.append((hi_gap[i] - ps) * scale)
        if not rows:
            return np.zeros((0, self.n)), np.zeros(0)
        return np.array(rows), np.array(b)

    # ------------------------------------------------------------------ distances (Coal) and J_d (Pinocchio)

    def _update_parts(self, t: float, first: bool = False) -> None:
        """Move the obstacle parts' Coal transforms to time ``t`` [s], in place; read the twists."""
        moving = range(len(self.specs)) if first else self._moving
        if not moving:
            return
        poses = {oi: self.specs[oi].pose_at(t).se3() for oi in moving}
        for oi in moving:
            spec = self.specs[oi]
            self._obstacle_centre[oi] = np.array(poses[oi].translation)
            if spec.motion is not None:
                v, w = spec.motion.twist(t)
                self._twist[oi] = (np.asarray(v, float), np.asarray(w, float))
        for pk, oi in enumerate(self._part_of):
            if oi in poses:
                M = poses[oi] * self._part_rel[pk]
                R, p = M.rotation, M.translation
                self._part_tf[pk].setRotation(R)
                self._part_tf[pk].setTranslation(p)
                self._pR[pk] = R
                self._pt[pk] = p

    def _kinematics(self, q: np.ndarray) -> None:
        model = self.robot.model
        pin.computeJointJacobians(model, self.data, q)  # also the forward kinematics
        pin.updateGeometryPlacements(model, self.data, self.robot.collision_model, self.gdata)
        oMg = self.gdata.oMg
        for gk, gi in enumerate(self._geom_ids):
            M = oMg[gi]
            R, p = M.rotation, M.translation
            self._geom_tf[gk].setRotation(R)
            self._geom_tf[gk].setTranslation(p)
            self._gc[gk] = R @ self._geom_centre[gk] + p

    def damper_rows(self, q: np.ndarray, t: float = 0.0, *, kinematics: bool = True,
                    within: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[int]]:
        """The obstacle dampers at ``q`` and time ``t`` [s].

        Args:
            kinematics: Update the obstacle transforms and the robot kinematics first (``False``: the
                caller has).
            within: Keep the pairs closer than this [m]; ``None``: ``params.di``.

        Returns:
            ``(d [m] (k,), J_d (k, n) [m/rad], n^T v_o [m/s] (k,), pair indices)`` for the pairs whose
            signed distance is below ``within``; ``J_d = n^T J_p``, the gradient of ``d`` in ``q``.
        """
        if kinematics:
            self._update_parts(t)
            self._kinematics(np.asarray(q, float))
        di = self.params.di if within is None else within
        if not self.pairs:
            return np.zeros(0), np.zeros((0, self.n)), np.zeros(0), []
        # broad phase: each geometry's bounding sphere against each part's local bounding box
        gap = np.empty((len(self._geom_ids), len(self._part_of)))
        for pk in range(len(self._part_of)):
            local = (self._gc - self._pt[pk]) @ self._pR[pk]
            outside = local - np.clip(local, self._part_lo[pk], self._part_hi[pk])
            gap[:, pk] = np.sqrt((outside * outside).sum(axis=1)) - self._geom_radius
        cand = np.flatnonzero(gap[self._pair_g, self._pair_p] < di).tolist()
        ds, rows, vn, idx = [], [], [], []
        req, res = self._req, self._res
        model, data = self.robot.model, self.data
        for k in cand:
            gk, pk = self.pairs[k]
            res.clear()
            d = float(self._functors[k](self._geom_tf[gk], self._part_tf[pk], req, res))
            if d >= di:
                continue
            p_link = res.getNearestPoint1()
            nrm = -np.asarray(res.normal)  # Coal's normal points from o1 (link) to o2 (obstacle)
            j = self._geom_joint[gk]
            Jj = pin.getJointJacobian(model, data, j, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            r = p_link - data.oMi[j].translation
            # v_p = v_j + w x r  ->  n^T v_p = n^T v_j + (r x n)^T w
            row = nrm @ Jj[:3] + _cross(r, nrm) @ Jj[3:]
            oi = self._part_of[pk]
            v_o = 0.0
            if self.specs[oi].motion is not None:
                v, w = self._twist[oi]
                p_ob = res.getNearestPoint2()
                v_o = float(nrm @ (v + _cross(w, p_ob - self._obstacle_centre[oi])))
            ds.append(d)
            rows.append(row)
            vn.append(v_o)
            idx.append(k)
        if not rows:
            return np.zeros(0), np.zeros((0, self.n)), np.zeros(0), []
        return np.array(ds), np.array(rows), np.array(vn), idx

    # ------------------------------------------------------------------ one control cycle

    def step(self, q: np.ndarray, t: float, target: np.ndarray) -> NeoStep:
        """One NEO cycle at state ``q`` [rad], time ``t`` [s], towards the position ``target`` [m]."""
        from qpsolvers import solve_qp

        p = self.params
        n = self.n
        q = np.asarray(q, float)
        qr = self.rtb_q(q)
        ee = np.asarray(self.ets.eval(qr))[:3, 3]
        err = np.asarray(target, float) - ee
        e = float(np.linalg.norm(err))
        nu = p.gain * err
        if p.max_ee_speed is not None and p.gain * e > p.max_ee_speed:
            nu *= p.max_ee_speed / (p.gain * e)
        Je = np.empty((6, n))
        Je[:, self.perm] = self.ets.jacob0(qr)

        Q = np.zeros((n + 3, n + 3))
        Q[:n, :n] = p.lambda_q * np.eye(n)
        Q[n:, n:] = (1.0 / max(e, 1e-5) if p.slack_weight is None else p.slack_weight) * np.eye(3)
        c = np.zeros(n + 3)
        if p.manipulability:
            c[:n] = -self.manipulability_jacobian(q, Je)
        Aeq = np.hstack([Je[:3], np.eye(3)])

        Aj, bj = self.joint_damper(q)
        d, Jd, vn, idx = self.damper_rows(q, t)
        bo = p.xi * (d - p.ds) / (p.di - p.ds) - vn
        keep = np.abs(Jd) @ self.qd_max >= _MIN_RATE  # rows the joints cannot change measurably: left out
        Jd, bo, kept = Jd[keep], bo[keep], [idx[i] for i in np.flatnonzero(keep).tolist()]
        ub = np.concatenate([self.qd_max, np.full(3, SLACK_BOUND)])
        dmin = float(d.min()) if len(d) else math.inf
        m, mj = len(bo), len(bj)

        def solve(bj_: np.ndarray) -> np.ndarray | None:
            G = np.zeros((mj + m, n + 3))
            G[:mj, :n] = Aj
            G[mj:, :n] = -Jd
            h = np.concatenate([bj_, bo])
            return solve_qp(Q, c, G if len(h) else None, h if len(h) else None, Aeq, nu, lb=-ub, ub=ub,
                            solver="quadprog")

        # 0: NEO's QP as published
        x = solve(bj)
        if x is not None:
            return NeoStep(np.clip(x[:n], -self.qd_max, self.qd_max), 0, dmin, ee, [])
        # 1: the joint-limit dampers with a stopping angle of 0 (a joint still stops at its limit)
        x = solve(self.joint_damper(q, stop_rad=0.0)[1]) if mj else None
        if x is not None:
            return NeoStep(np.clip(x[:n], -self.qd_max, self.qd_max), 1, dmin, ee, [])
        # 2: the obstacle dampers elastic (least squares violation, weight ELASTIC_WEIGHT), same rows
        bj0 = self.joint_damper(q, stop_rad=0.0)[1]
        N = n + 3 + m
        Qe = np.zeros((N, N))
        Qe[:n + 3, :n + 3] = Q
        Qe[n + 3:, n + 3:] = ELASTIC_WEIGHT * np.eye(m)
        ce = np.concatenate([c, np.zeros(m)])
        G = np.zeros((mj + m, N))
        G[:mj, :n] = Aj
        G[mj:, :n] = -Jd
        G[mj:, n + 3:] = -np.eye(m)
        h = np.concatenate([bj0, bo])
        lbe = np.concatenate([-ub, np.zeros(m)])
        ube = np.concatenate([ub, np.full(m, ELASTIC_BOUND)])
        x = solve_qp(Qe, ce, G, h, np.hstack([Aeq, np.zeros((3, m))]), nu, lb=lbe, ub=ube, solver="quadprog")
        if x is None:
            return NeoStep(np.zeros(n), 3, dmin, ee, kept)
        violated = [kept[i] for i in np.flatnonzero(x[n + 3:] > 1e-6).tolist()]
        return NeoStep(np.clip(x[:n], -self.qd_max, self.qd_max), 2, dmin, ee, violated)


def run_neo(robot: Robot, obstacles: Sequence[ObstacleSpec], start: np.ndarray, target: np.ndarray, *,
            rate_hz: float = 250.0, duration_s: float = 20.0, tolerance: float = 0.005,
            velocity_limits: np.ndarray | Sequence[float] | None = None, params: NeoParams = NeoParams(),
            allowed_contacts: Sequence[tuple[str, str]] = (), stop_at_goal: bool = False) -> NeoRun:
    """Run NEO in closed loop from ``start`` towards the end-effector position ``target``.

    Each cycle ``k`` reads the obstacles where they are at ``t_k = k / rate_hz`` [s], solves
    NEO's QP (:class:`NeoController`) and integrates ``q[k+1] = q[k] + qd[k] / rate_hz``
    (a perfect velocity-controlled arm).  Position servoing only; see the module docstring
    for the QP, what each library provides, and what happens on infeasibility.

    Args:
        robot: The robot.
        obstacles: Obstacle specifications (``motion`` allowed).
        start: Start configuration [rad], (nq,).
        target: End-effector target position [m] in the world, (3,).
        rate_hz: Control rate [Hz].
        duration_s: Simulated time [s].
        tolerance: Reached when ``|ee - target| <= tolerance`` [m].
        velocity_limits: Joint speed limits [rad/s]; ``None``: ``robot.velocity_limit``.
        params: NEO's parameters.
        allowed_contacts: (link, obstacle) pairs left out, with ``robot.allowed_contacts``.
        stop_at_goal: End the run at the first state within tolerance.

    Returns:
        The :class:`NeoRun`; ``status`` is ``"completed"`` or the error that ended the run early
        (the arrays then hold the states up to it).

    Raises:
        ValueError: ``start`` or ``target`` of the wrong shape, a non-positive rate or duration.
    """
    q0 = np.asarray(start, float)
    tgt = np.asarray(target, float)
    if q0.shape != (robot.nq,) or tgt.shape != (3,):
        raise ValueError(f"run_neo: expected start ({robot.nq},) and target (3,), got {q0.shape}, {tgt.shape}")
    if not (rate_hz > 0 and duration_s > 0):
        raise ValueError("run_neo: rate_hz and duration_s must be > 0")
    n_cycles = int(round(duration_s * rate_hz))
    dt = 1.0 / rate_hz
    qs = np.zeros((n_cycles + 1, robot.nq))
    qds = np.zeros((n_cycles, robot.nq))
    cyc = np.zeros(n_cycles)
    dmin = np.full(n_cycles, math.inf)
    qs[0] = q0
    infeasible = elastic = stopped = 0
    unsat_pairs: dict[str, int] = {}
    reached: float | None = None
    status = "completed"
    k = 0
    try:
        ctl = NeoController(robot, obstacles, params, allowed_contacts=allowed_contacts,
                            velocity_limits=velocity_limits)
    except Exception as exc:  # a scene the peer cannot handle: reported, not raised, for the bench
        status = f"error: {type(exc).__name__}: {str(exc)[:200]}"
        return NeoRun(t=np.zeros(1), q=qs[:1], qd=qds[:0], cycle_us=cyc[:0], infeasible_cycles=0,
                      reached_time_s=None, status=status, min_distance=dmin[:0])
    perf = time.perf_counter
    try:
        while k < n_cycles:
            t = k * dt
            t0 = perf()
            qd, outcome, dm, ee, unsat = ctl.step(qs[k], t, tgt)
            cyc[k] = (perf() - t0) * 1e6
            for i in unsat:
                key = "/".join(ctl.pair_names[i])
                unsat_pairs[key] = unsat_pairs.get(key, 0) + 1
            if reached is None and float(np.linalg.norm(ee - tgt)) <= tolerance:
                reached = t
                if stop_at_goal:
                    break
            infeasible += outcome >= 1
            elastic += outcome >= 2
            stopped += outcome == 3
            dmin[k] = dm
            qds[k] = qd
            qs[k + 1] = qs[k] + qd * dt
            k += 1
        else:
            if reached is None and float(np.linalg.norm(robot.ee_position(qs[k]) - tgt)) <= tolerance:
                reached = k * dt
    except Exception as exc:  # Coal/quadprog failures end the run; the states so far are kept
        status = f"error at t={k * dt:.3f} s: {type(exc).__name__}: {str(exc)[:200]}"
    return NeoRun(t=np.arange(k + 1) * dt, q=qs[:k + 1].copy(), qd=qds[:k].copy(), cycle_us=cyc[:k].copy(),
                  infeasible_cycles=int(infeasible), reached_time_s=reached, status=status,
                  stopped_cycles=int(stopped), min_distance=dmin[:k].copy(), unsatisfiable_pairs=unsat_pairs,
                  elastic_cycles=int(elastic))
