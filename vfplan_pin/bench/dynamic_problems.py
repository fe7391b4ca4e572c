"""The dynamic benchmark's problem families (seeded; the same seed, the same problems).

Every problem stands the robot on a 1.2 m bench (:data:`BENCH`, the robot's base
allowed to touch it), with one moving obstacle and one end-effector target (5 mm
tolerance).  Two families (:data:`FAMILIES`):

``random`` (:func:`make_problems`, issue 15; 50 per robot): a random
collision-free start and goal configuration (joints within +-pi, the UR5's
shoulder lift in [-pi, 0]; the target is the goal's end-effector position), at
least 0.3 m apart at the end-effector; one moving obstacle, a box (0.08-0.2 m
sides) or a capsule (radius 0.04-0.1 m, 0.15-0.4 m long) that crosses the
straight line between the two end-effector positions:

* ``crossing`` (4 in 5): a linear motion at 0.1-1.0 m/s through a point of
  that line at a time of 0.5-2.5 s, in a random horizontal direction; it comes
  from at least 0.15 m away from the arm at t = 0 and leaves;
* ``returning`` (1 in 5): a sinusoid across the same point, amplitude
  0.25-0.45 m and a period giving a peak speed of 0.1-1.0 m/s: an obstacle that
  keeps coming back.

``ready-crossing`` (:func:`make_ready_crossings`, issue 23; 40 per robot): the
arm starts from its ready pose (:data:`READY`), the target is the end-effector
position of a random free configuration (as above) at least 0.3 m away; a box
0.05-0.15 m on a side moves horizontally at 0.1-1.0 m/s and its centre crosses
the straight end-effector path at the point a fraction u in [0.3, 0.7] along it,
at the moment the free-running end effector is there.  The free-running end
effector is a straight-line Cartesian interpolation at the end-effector servo
speed of the reactive controllers (:func:`servo_time`: ``v = min(K e, 0.7 m/s)``
with K = 1 /s, the law of NEO and rtb's ``p_servo`` that the NEO peer runs; it
matches that peer's free runs within 0.1 s, and it does not change when a
controller's code does).  The box is at least 0.1 m from the arm at t = 0, and
its path keeps 5 cm from the bodies of the base and the first joint (which no
controller can move out of its way; :func:`_base_path_clear`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from vfplan_pin.engine.problem import Problem
from vfplan_pin.io.scenario import build_problem, parse_scenario

__all__ = ["BENCH", "DynamicProblem", "FAMILIES", "FAMILY_SIZE", "READY", "make_problems", "make_family",
           "make_ready_crossings", "servo_time", "BASE_PATH_S", "BASE_PATH_STEP_S"]

#: The field constants of the benchmark's ``vf`` methods (the problems' ``planner`` block): a field
#: stronger than the pull (the paper's Kf 100 N < Katt 200 N lets the pull win outside D_min, so a
#: crossing obstacle meets an arm that is still being pulled at it).
ONLINE_PLANNER = {"method": "vf", "field": {"k_f": 300.0}, "attraction": {"k_att": 100.0}}
#: The bench every problem stands the robot on, an obstacle spec (a 1.2 m x 1.2 m x 5 cm box, top at z = 0).
BENCH = {"name": "bench", "type": "box", "size": [1.2, 1.2, 0.05], "position": [0.0, 0.0, -0.025]}
#: The ready poses [rad], Pinocchio joint order.  Panda: example-robot-data's SRDF reference configuration
#: (group state ``default``, Franka's ready pose).  UR5: example-robot-data's SRDF has none; rtb's UR5
#: configuration ``q1`` (upper arm up, forearm level, tool down; rtb's ``qr`` in this URDF's joint
#: conventions points the stretched arm at the bench).
READY = {
    "panda": (0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398),
    "ur5": (0.0, -math.pi / 2, math.pi / 2, 0.0, math.pi / 2, 0.0),
}
#: The free-running end effector's servo: gain [1/s] and speed cap [m/s] (NEO's, see :func:`servo_time`).
SERVO_GAIN = 1.0
SERVO_MAX_SPEED = 0.7


@dataclass
class DynamicProblem:
    """One seeded dynamic problem.

    Attributes:
        robot: Robot name.
        index: Its index in the robot's set of its family (its seed is derived from it).
        kind: ``crossing`` or ``returning``.
        speed: The obstacle's (peak) speed [m/s].
        scenario: The scenario mapping (as a scenario file would hold it).
        q_goal: The goal configuration the target came from [rad].
        family: ``random`` or ``ready-crossing``.
        info: How it was made (``ready-crossing``: the crossing fraction, time [s] and point [m]).
    """

    robot: str
    index: int
    kind: str
    speed: float
    scenario: dict
    q_goal: list[float]
    family: str = "random"
    info: dict = field(default_factory=dict)

    def problem(self) -> Problem:
        """Build the problem from its scenario (the source names the family, robot and index)."""
        source = f"<dynamic {self.family} {self.robot} #{self.index}>"
        return build_problem(parse_scenario(self.scenario, source=source))


#: Sampling ranges [rad] beyond the joint limits clipped to +-pi: the UR5's shoulder lift keeps the upper arm
#: above the bench (with +-2 pi limits, a goal across the bench is a joint-space component of its own).
SAMPLE_RANGES = {"ur5": {1: (-math.pi, 0.0)}}


def _free_configuration(robot, checker, rng: np.random.Generator, margin: float = 0.0):
    lo = np.maximum(robot.lower, -math.pi)
    hi = np.minimum(robot.upper, math.pi)
    for j, (a, b) in SAMPLE_RANGES.get(robot.name, {}).items():
        lo[j], hi[j] = max(lo[j], a), min(hi[j], b)
    for _ in range(2000):
        q = rng.uniform(lo, hi)
        ee = robot.ee_position(q)
        r = math.hypot(ee[0], ee[1])
        if ee[2] < 0.12 or not 0.3 <= r <= 0.75:
            continue
        if checker.in_collision(q, margin=margin):
            continue
        return q
    raise RuntimeError("no free configuration found")  # not reached for the shipped robots


def _bench_checker(robot_name: str):
    from vfplan_pin.io.robot_file import load_robot
    from vfplan_pin.model.collision import CollisionChecker
    from vfplan_pin.model.obstacles import ObstacleSpec, Pose, build_obstacle

    robot = load_robot(robot_name)
    bench = build_obstacle(ObstacleSpec(name="bench", type="box", size=(1.2, 1.2, 0.05),
                                        pose=Pose(position=(0.0, 0.0, -0.025))))
    return robot, CollisionChecker(robot, [bench])


def _mover_clearance(sc: dict, q) -> float | None:
    """The arm's least distance to the obstacle ``mover`` at t = 0 [m] (``None``: the scene does not build)."""
    from vfplan_pin.model.collision import CollisionChecker

    try:
        pb = build_problem(parse_scenario(sc, source="<generator>"))
    except Exception:  # the start touches the obstacle at t = 0
        return None
    ch = CollisionChecker(pb.robot, pb.obstacles, pb.scenario.allowed_contacts, self_collision=False)
    return min(d for _, o, d in ch.pair_distances(q) if o == "mover")


def make_problems(robot_name: str, n: int, seed: int = 0) -> list[DynamicProblem]:
    """The ``random`` family: ``n`` seeded problems for ``robot_name`` (see the module docstring)."""
    robot, checker = _bench_checker(robot_name)
    out: list[DynamicProblem] = []
    for i in range(n):
        rng = np.random.default_rng([seed, i, 15])
        while True:
            qs = _free_configuration(robot, checker, rng)
            qg = _free_configuration(robot, checker, rng)
            a, b = robot.ee_position(qs), robot.ee_position(qg)
            if np.linalg.norm(a - b) >= 0.3:
                break
        kind = "returning" if i % 5 == 4 else "crossing"
        speed = float(rng.uniform(0.1, 1.0))
        shape: dict[str, object]
        if rng.random() < 0.5:
            size = rng.uniform(0.08, 0.2, 3)
            shape = {"type": "box", "size": [float(x) for x in size]}
            half_h = float(size[2]) / 2
        else:
            rad, length = float(rng.uniform(0.04, 0.1)), float(rng.uniform(0.15, 0.4))
            shape = {"type": "capsule", "radius": rad, "length": length}
            half_h = rad + length / 2
        cross = a + rng.uniform(0.3, 0.7) * (b - a)
        cross[2] = max(cross[2], half_h + 0.03)
        ang = rng.uniform(0, 2 * math.pi)
        d = np.array([math.cos(ang), math.sin(ang), 0.0])
        spec: dict = {"name": "mover", **shape}
        ok = False
        for _ in range(50):
            if kind == "crossing":
                t_c = float(rng.uniform(0.5, 2.5))
                p0 = cross - d * speed * t_c
                spec.update(position=[float(x) for x in p0],
                            motion={"type": "linear", "velocity": [float(x) for x in d * speed]})
            else:
                amp = float(rng.uniform(0.25, 0.45))
                period = 2 * math.pi * amp / speed
                phase = float(rng.uniform(0, period))
                spec.update(position=[float(x) for x in cross],
                            motion={"type": "sinusoid", "amplitude": [float(x) for x in d * amp],
                                    "period": period, "phase": phase})
            sc = {"name": f"dyn_{robot_name}_{i}", "robot": robot_name, "start": [float(x) for x in qs],
                  "obstacles": [BENCH, spec], "targets": [{"position": [float(x) for x in b], "tolerance": 0.005}],
                  "planner": ONLINE_PLANNER}
            clr = _mover_clearance(sc, qs)
            if clr is not None and clr > 0.15:
                ok = True
                break
            ang = rng.uniform(0, 2 * math.pi)
            d = np.array([math.cos(ang), math.sin(ang), 0.0])
        if not ok:  # no direction kept the arm clear at t = 0: the problem is left out (and counted)
            continue
        out.append(DynamicProblem(robot=robot_name, index=i, kind=kind, speed=speed, scenario=sc,
                                  q_goal=[float(x) for x in qg]))
    return out


#: How far the box keeps from the bodies no joint can move out of its way (the base and the first joint's) [m],
#: over the run (:data:`BASE_PATH_S`, sampled every :data:`BASE_PATH_STEP_S`), the arm at its start.
BASE_PATH_CLEARANCE_M = 0.05
#: How long the box's path is checked against those bodies [s].
BASE_PATH_S = 20.0
#: The time step of that check [s].
BASE_PATH_STEP_S = 0.02


def _base_path_clear(sc: dict, q) -> bool:
    """Whether the moving box of scenario ``sc`` keeps :data:`BASE_PATH_CLEARANCE_M` from the arm's base bodies.

    The bodies of the base and of the first joint (the Panda's column, the UR5's shoulder) can only turn about
    the first axis: a box whose path runs through them meets every controller, whatever it does.
    """
    from vfplan_pin.model.collision import CollisionChecker
    from vfplan_pin.model.scene_motion import MovingScene

    pb = build_problem(parse_scenario(sc, source="<generator>"))
    robot = pb.robot
    mover = [ob for ob in pb.obstacles if ob.spec.motion is not None]
    base = {lk for g, lk in zip(robot.collision_model.geometryObjects, robot.geometry_link, strict=True)
            if int(g.parentJoint) <= 1}
    checker = CollisionChecker(robot, mover, self_collision=False)
    scene = MovingScene(mover)
    scene.attach(checker)
    try:
        for t in np.arange(0.0, BASE_PATH_S, BASE_PATH_STEP_S):
            scene.update(float(t))
            if any(d < BASE_PATH_CLEARANCE_M for lk, _, d in checker.pair_distances(q) if lk in base):
                return False
        return True
    finally:
        scene.update(0.0)


def servo_time(distance: float, fraction: float, gain: float = SERVO_GAIN,
               max_speed: float = SERVO_MAX_SPEED) -> float:
    """When a straight-line end effector servoed at ``v = min(gain e, max_speed)`` has covered ``fraction`` [s].

    Args:
        distance: Start-to-target distance ``L`` [m] (> 0).
        fraction: The part of it covered, in [0, 1).
        gain: ``K`` [1/s]; max_speed: the cap [m/s].

    Returns:
        ``t``: at the cap while the error ``e = L (1 - s)`` exceeds ``max_speed / gain``, exponential after.
    """
    e_cap = max_speed / gain
    e_end = distance * (1.0 - fraction)
    t_capped = max(0.0, distance - max(e_end, e_cap)) / max_speed
    return t_capped + (math.log(min(distance, e_cap) / e_end) / gain if e_end < e_cap else 0.0)


def make_ready_crossings(robot_name: str, n: int, seed: int = 0) -> list[DynamicProblem]:
    """The ``ready-crossing`` family: ``n`` seeded problems for ``robot_name`` (see the module docstring)."""
    robot, checker = _bench_checker(robot_name)
    qs = np.array(READY[robot_name], float)
    a = robot.ee_position(qs)
    out: list[DynamicProblem] = []
    for i in range(n):
        rng = np.random.default_rng([seed, i, 23])
        while True:
            qg = _free_configuration(robot, checker, rng)
            b = robot.ee_position(qg)
            if np.linalg.norm(b - a) >= 0.3:
                break
        speed = float(rng.uniform(0.1, 1.0))
        size = [float(x) for x in rng.uniform(0.05, 0.15, 3)]
        length = float(np.linalg.norm(b - a))
        for _ in range(200):  # a crossing point and direction that leave the arm clear at t = 0
            u = float(rng.uniform(0.3, 0.7))
            cross = a + u * (b - a)
            cross[2] = max(cross[2], size[2] / 2 + 0.03)
            t_c = servo_time(length, u)
            ang = rng.uniform(0, 2 * math.pi)
            d = np.array([math.cos(ang), math.sin(ang), 0.0])
            p0 = cross - d * speed * t_c
            spec = {"name": "mover", "type": "box", "size": size, "position": [float(x) for x in p0],
                    "motion": {"type": "linear", "velocity": [float(x) for x in d * speed]}}
            sc = {"name": f"ready_{robot_name}_{i}", "robot": robot_name, "start": [float(x) for x in qs],
                  "obstacles": [BENCH, spec], "targets": [{"position": [float(x) for x in b], "tolerance": 0.005}],
                  "planner": ONLINE_PLANNER}
            clr = _mover_clearance(sc, qs)
            if clr is not None and clr > 0.1 and _base_path_clear(sc, qs):
                break
        else:  # pragma: no cover - not reached for the shipped robots (checked by the tests)
            raise RuntimeError(f"ready-crossing {robot_name} #{i}: no crossing leaves the arm clear at t = 0")
        out.append(DynamicProblem(robot=robot_name, index=i, kind="crossing", speed=speed, scenario=sc,
                                  q_goal=[float(x) for x in qg], family="ready-crossing",
                                  info={"fraction": u, "crossing_time_s": t_c,
                                        "crossing_point": [float(x) for x in cross]}))
    return out


#: The families, their makers and their default sizes per robot.
FAMILIES = {"random": make_problems, "ready-crossing": make_ready_crossings}
#: Problems per robot of each family, by default.
FAMILY_SIZE = {"random": 50, "ready-crossing": 40}


def make_family(family: str, robot_name: str, n: int | None = None, seed: int = 0) -> list[DynamicProblem]:
    """``n`` (default :data:`FAMILY_SIZE`) seeded problems of ``family`` for ``robot_name``."""
    if family not in FAMILIES:
        raise ValueError(f"family: expected one of {', '.join(FAMILIES)}, got {family!r}")
    return FAMILIES[family](robot_name, FAMILY_SIZE[family] if n is None else n, seed)
