"""Scenario files: one planning problem in YAML, validated into frozen objects.

The schema is documented in ``scenarios/README.md``.  Every error is a
:class:`~vfplan_pin.errors.ScenarioError` naming the file, the key path and what
was expected; the CLI prints it as one line and exits with code 2.
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vfplan_pin.config import OnlineOptions, PlannerConfig, TimingOptions
from vfplan_pin.engine.problem import Problem
from vfplan_pin.engine.result import Target
from vfplan_pin.errors import ConfigError, ScenarioError
from vfplan_pin.io.config_yaml import config_from_node, keys_set, planner_config_from_node
from vfplan_pin.io.robot_file import load_robot
from vfplan_pin.io.schema import Node, load_yaml
from vfplan_pin.model.collision import CollisionChecker
from vfplan_pin.model.motion import MAX_MOTION_TIME_S, MOTION_TYPES, Motion
from vfplan_pin.model.obstacles import OBSTACLE_TYPES, Obstacle, ObstacleSpec, Pose, build_obstacle
from vfplan_pin.model.robot import Robot, reach_bound

__all__ = ["ArmSpec", "Scenario", "load_scenario", "parse_scenario", "build_problem", "MAX_EXTENT"]

#: Largest obstacle extent or coordinate accepted [m].
MAX_EXTENT = 100.0
MAX_OBSTACLES = 10_000
MAX_TARGETS = 1_000

_SCENARIO_NAME_RE = re.compile(r"^\w[\w.-]*$")
_TOP_KEYS = {"name", "description", "arms", "robot", "start", "start_deg", "obstacles", "targets", "planner",
             "allowed_contacts", "paper_reference", "notes", "timing", "online"}
_COMMON_OB = {"name", "type", "position", "orientation", "motion"}
#: ``motion.type`` -> the keys its block may have (besides ``type``).
_MOTION_KEYS = {
    "linear": {"velocity", "angular_velocity"},
    "waypoints": {"times", "positions", "orientations", "loop"},
    "sinusoid": {"amplitude", "period", "phase"},
}
#: Largest speed, amplitude or displacement accepted in a ``motion:`` block [m/s, rad/s, m] (each number;
#: the peak speeds of a whole motion are bounded by :data:`vfplan_pin.model.motion.MAX_SPEED_M_S`).
MAX_MOTION = 100.0
#: How far a quaternion's norm may be from 1 (it is then normalised): values rounded to 2 decimals pass,
#: anything else is refused (a typing error, not a rotation).
QUATERNION_NORM_TOLERANCE = 0.01
#: Most waypoints in a ``motion:`` block.
MAX_WAYPOINTS = 100_000
_OB_KEYS = {
    "box": {"size"},
    "plate": {"size", "holes"},
    "sphere": {"radius"},
    "cylinder": {"radius", "length"},
    "capsule": {"radius", "length"},
    "mesh": {"file", "scale"},
    "points": {"file"},
}


@dataclass(frozen=True, kw_only=True)
class ArmSpec:
    """One arm of a multi-arm scenario (``arms:``).

    Attributes:
        name: The arm's name (prefixes its columns and its links in reports: ``left:wrist_1_link``).
        robot: Robot name or robot-file path.
        base: World pose of the robot's base [m, quaternion xyzw].
        start: Start configuration [rad].
        targets: End-effector targets in the world, visited in order.
    """

    name: str
    robot: str
    base: Pose
    start: tuple[float, ...]
    targets: tuple[Target, ...]
    start_key: str = "start"


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """A planning problem as a scenario file states it.

    Attributes:
        name: Scenario name (also the default output folder name).
        robot: Robot name or robot-file path.
        start: Start configuration [rad].
        obstacles: Obstacle specifications.
        targets: End-effector targets, visited in order.
        planner: Planner parameters.
        allowed_contacts: Extra (link, obstacle) pairs allowed to touch.
        paper_reference: What the paper reports for this task, if it is one
            (``{"iterations": 164, "travel_distance_mm": 1525}``).
        timing: How ``vfplan plan`` times the path (``timing:``).
        online: How ``vfplan run`` runs it (``online:``; its flags override these).
        source: The file it was read from.
        arms: The arms of a multi-arm scenario (``arms:``; empty: one arm, the top level's).  With
            arms, ``robot``, ``start`` and ``targets`` repeat arm 0's, and :func:`build_problem`
            refuses the scenario (``vfplan run`` builds it with
            :func:`vfplan_pin.io.multi_arm.build_multi_problem`).
        start_key: The key the file gave the start with, ``start`` [rad] or ``start_deg`` [deg]
            (errors about the start name it, in its unit).
        planner_keys: The dotted paths of the :class:`~vfplan_pin.config.PlannerConfig` fields the file's
            ``planner:`` set (``field.k_f``): an online run's profile supplies the others
            (:func:`~vfplan_pin.config.profile_planner`); ``None``: every field was chosen (a
            scenario made in Python, whose ``planner`` is used as it is).
        online_keys: The :class:`~vfplan_pin.config.OnlineOptions` fields the file's ``online:`` set
            (``vfplan run --profile`` keeps them and takes the named profile's for the others).
    """

    name: str
    robot: str
    start: tuple[float, ...]
    obstacles: tuple[ObstacleSpec, ...] = ()
    targets: tuple[Target, ...]
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    allowed_contacts: tuple[tuple[str, str], ...] = ()
    paper_reference: dict | None = None
    description: str = ""
    timing: TimingOptions = field(default_factory=lambda: TimingOptions())
    online: OnlineOptions = field(default_factory=lambda: OnlineOptions())
    source: str = "<api>"
    arms: tuple[ArmSpec, ...] = ()
    start_key: str = "start"
    planner_keys: frozenset[str] | None = None
    online_keys: frozenset[str] = frozenset()

    def moving_obstacles(self) -> list[int]:
        """Indices of the obstacles that carry a ``motion`` (empty: a static scene)."""
        return [i for i, ob in enumerate(self.obstacles) if ob.motion is not None]

    def frozen_at(self, t: float) -> Scenario:
        """The scene frozen at time ``t`` [s]: each moving obstacle made static where it is then.

        This is how a plan "against the obstacles at t" is asked for
        explicitly (planners refuse a scene that moves: see
        :meth:`vfplan_pin.engine.problem.Problem.require_static`).
        """
        return dataclasses.replace(self, obstacles=tuple(ob.at_time(t) for ob in self.obstacles))


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file (syntax and types; see :func:`build_problem` for the rest)."""
    p = Path(path)
    data = load_yaml(p, ScenarioError)
    return parse_scenario(data, source=str(p), base_dir=p.resolve().parent)


def parse_scenario(data: object, source: str = "<api>", base_dir: Path | None = None) -> Scenario:
    """Validate a scenario mapping (as loaded from YAML)."""
    root = Node(data, source, "", ScenarioError)
    root.mapping(_TOP_KEYS)
    base_dir = base_dir or Path.cwd()
    name = root["name"].string()
    if len(name) > 200 or not _SCENARIO_NAME_RE.match(name) or name in (".", ".."):
        raise root["name"].fail("a plain name of at most 200 letters, digits, '_', '.' or '-' "
                                "(it names the result folder)", name)
    arms: tuple[ArmSpec, ...] = ()
    if (arms_node := root.get("arms")) is not None:
        for key in ("robot", "start", "start_deg", "targets"):
            if root.has(key):
                raise root[key].fail("no top-level robot, start or targets in a scenario with arms: "
                                     "each arm has its own (arms[i].robot, arms[i].start, arms[i].targets)")
        arms = _parse_arms(arms_node)
        robot, start, targets = arms[0].robot, arms[0].start, list(arms[0].targets)
        start_key = arms[0].start_key
    else:
        robot = root["robot"].string()
        start = _parse_start(root)
        start_key = "start_deg" if root.has("start_deg") else "start"
        targets = _parse_targets(root["targets"])

    obstacles = []
    names: set[str] = set()
    ob_node = root.get("obstacles")
    for on in (ob_node.sequence(0, MAX_OBSTACLES) if ob_node is not None else []):
        spec = _parse_obstacle(on, base_dir)
        if spec.name in names:
            raise on["name"].fail("a unique obstacle name", spec.name)
        names.add(spec.name)
        obstacles.append(spec)

    planner = planner_config_from_node(root.get("planner"))
    allowed = []
    if (an := root.get("allowed_contacts")) is not None:
        for pn in an.sequence():
            a, b = pn.sequence(2, 2)
            allowed.append((a.string(), b.string()))
    ref = None
    if (rn := root.get("paper_reference")) is not None:
        rn.mapping({"iterations", "travel_distance_mm", "compute_time_s"})
        ref = {k: v.number(min_value=0.0) for k, v in rn.items()}
    desc = root["description"].string() if root.get("description") else ""
    timing = config_from_node(TimingOptions, root.get("timing"))
    online = config_from_node(OnlineOptions, root.get("online"))
    return Scenario(name=name, robot=robot, start=start, obstacles=tuple(obstacles), targets=tuple(targets),
                    planner=planner, allowed_contacts=tuple(allowed), paper_reference=ref,
                    description=desc, timing=timing, online=online, source=source, arms=arms, start_key=start_key,
                    planner_keys=keys_set(PlannerConfig, root.get("planner")),
                    online_keys=keys_set(OnlineOptions, root.get("online")))


def _parse_start(node: Node) -> tuple[float, ...]:
    """``start`` [rad] or ``start_deg`` [deg] of a mapping (the top level or an arm), in radians."""
    if node.has("start") and node.has("start_deg"):
        raise node["start"].fail("either start (rad) or start_deg, not both")
    if node.has("start_deg"):
        return tuple(math.radians(x) for x in node["start_deg"].vector(max_abs=1e4))
    if node.has("start"):
        return node["start"].vector(max_abs=1e3)
    raise node.error(node.file, node._child_path("start_deg"), "a required key, missing (or start, in radians)")


def _parse_targets(node: Node) -> list[Target]:
    """A ``targets:`` list (the top level's or an arm's)."""
    targets = []
    for tn in node.sequence(1, MAX_TARGETS):
        tn.mapping({"position", "tolerance", "name", "configuration", "configuration_deg", "joint_tolerance"})
        tol = tn["tolerance"].number(positive=True, max_value=1.0) if tn.get("tolerance") else 0.005
        conf = None
        if tn.get("configuration") is not None and tn.get("configuration_deg") is not None:
            raise tn["configuration"].fail("either configuration (rad) or configuration_deg, not both")
        if tn.get("configuration") is not None:
            conf = tn["configuration"].vector(max_abs=1e3)
        elif tn.get("configuration_deg") is not None:
            conf = tuple(math.radians(x) for x in tn["configuration_deg"].vector(max_abs=1e4))
        if conf is None:
            pos = tn["position"].vector(3, max_abs=MAX_EXTENT)
        elif tn.get("position") is not None:
            raise tn["position"].fail("no position with a configuration (it is the configuration's FK)")
        else:
            pos = (0.0, 0.0, 0.0)  # filled with the forward kinematics by build_problem
        jtol = tn["joint_tolerance"].number(positive=True, max_value=1.0) if tn.get("joint_tolerance") else 0.01
        targets.append(Target(position=pos, tolerance=tol, configuration=conf, joint_tolerance=jtol))
    return targets


#: An arm's keys (``arms:``, scenarios/README.md).
_ARM_KEYS = {"name", "robot", "base", "start", "start_deg", "targets"}
MAX_ARMS = 8


def _parse_arms(node: Node) -> tuple[ArmSpec, ...]:
    """The ``arms:`` list: each arm's name, robot, base pose, start and targets."""
    arms: list[ArmSpec] = []
    for an in node.sequence(1, MAX_ARMS):
        an.mapping(_ARM_KEYS)
        name = an["name"].string()
        if len(name) > 64 or not _SCENARIO_NAME_RE.match(name):
            raise an["name"].fail("a plain name of at most 64 letters, digits, '_', '.' or '-' "
                                  "(it prefixes the arm's columns)", name)
        if any(a.name == name for a in arms):
            raise an["name"].fail("a unique arm name", name)
        robot = an["robot"].string()
        pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
        quat: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
        if (bn := an.get("base")) is not None:
            bn.mapping({"position", "orientation"})
            if (pn := bn.get("position")) is not None:
                pos = pn.vector(3, max_abs=MAX_EXTENT)
            if (qn := bn.get("orientation")) is not None:
                quat = _quaternion(qn)
        arms.append(ArmSpec(name=name, robot=robot, base=Pose(position=pos, quaternion=quat),
                            start=_parse_start(an), targets=tuple(_parse_targets(an["targets"])),
                            start_key="start_deg" if an.has("start_deg") else "start"))
    return tuple(arms)


def _parse_obstacle(on: Node, base_dir: Path) -> ObstacleSpec:
    on.mapping()
    name = on["name"].string()
    if len(name) > 200:
        raise on["name"].fail("a name of at most 200 characters")
    tnode = on["type"]
    if not isinstance(tnode.value, str) or tnode.value not in OBSTACLE_TYPES:
        raise tnode.fail(f"an obstacle type, one of: {', '.join(OBSTACLE_TYPES)}", tnode.value)
    t = tnode.value
    on.mapping(_COMMON_OB | _OB_KEYS[t])
    pos = on["position"].vector(3, max_abs=MAX_EXTENT) if on.get("position") else (0.0, 0.0, 0.0)
    quat = (0.0, 0.0, 0.0, 1.0)
    if (qn := on.get("orientation")) is not None:
        quat = _quaternion(qn)
    kw: dict = {"name": name, "type": t, "pose": Pose(position=pos, quaternion=quat)}
    if (mn := on.get("motion")) is not None:
        if t == "points":
            raise mn.fail("no motion on a points obstacle (a cloud is a static sensor snapshot; "
                          "use a primitive or a mesh for a moving part)")
        kw["motion"] = _parse_motion(mn)

    def extent(key: str, n: int | None = None):
        node = on[key]
        if n is None:
            return node.number(positive=True, max_value=MAX_EXTENT, what="a length [m]")
        return node.vector(n, positive=True, max_abs=MAX_EXTENT)

    if t in ("box", "plate"):
        kw["size"] = extent("size", 3)
    if t in ("sphere", "cylinder", "capsule"):
        kw["radius"] = extent("radius")
    if t in ("cylinder", "capsule"):
        kw["length"] = extent("length")
    if t == "plate":
        holes = []
        _, w, h = kw["size"]
        hn = on.get("holes")
        for hole in hn.sequence(0, 1000) if hn is not None else []:
            hole.mapping({"center", "size"})
            c = hole["center"].vector(2, max_abs=MAX_EXTENT)
            s = hole["size"].vector(2, positive=True, max_abs=MAX_EXTENT)
            if abs(c[0]) + s[0] / 2 > w / 2 + 1e-12 or abs(c[1]) + s[1] / 2 > h / 2 + 1e-12:
                raise hole.fail("a hole inside the plate's width (y) and height (z)")
            holes.append((c, s))
        kw["holes"] = tuple(holes)
    if t in ("mesh", "points"):
        fnode = on["file"]
        f = Path(fnode.string())
        kw["file"] = str(f if f.is_absolute() else (base_dir / f))
    if t == "mesh" and (sn := on.get("scale")) is not None:
        if isinstance(sn.value, list):
            kw["scale"] = sn.vector(3, positive=True, max_abs=1e4)
        else:
            factor = sn.number(positive=True, max_value=1e4)
            kw["scale"] = (factor, factor, factor)
    try:
        return ObstacleSpec(**kw)
    except ValueError as exc:
        raise on.fail(str(exc)) from None


def _quaternion(node: Node) -> tuple[float, float, float, float]:
    """A rotation ``[x, y, z, w]``: a unit quaternion to within :data:`QUATERNION_NORM_TOLERANCE`, normalised."""
    x, y, z, w = node.vector(4, max_abs=1e6)
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if norm < 1e-9:
        raise node.fail("a quaternion [x, y, z, w] that is not all zero")
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        raise node.fail(f"a unit quaternion [x, y, z, w] (norm within {QUATERNION_NORM_TOLERANCE:g} of 1; "
                        "it is then normalised)", f"norm {norm:.6g}")
    return x / norm, y / norm, z / norm, w / norm


def _parse_motion(mn: Node) -> Motion:
    """An obstacle's ``motion:`` block (scenarios/README.md), checked key by key, into a :class:`Motion`."""
    mn.mapping()
    tnode = mn["type"]
    if not isinstance(tnode.value, str) or tnode.value not in MOTION_TYPES:
        raise tnode.fail(f"a motion type, one of: {', '.join(MOTION_TYPES)}", tnode.value)
    kind = tnode.value
    mn.mapping({"type"} | _MOTION_KEYS[kind])
    kw: dict = {}
    if kind == "linear":
        kw["velocity"] = mn["velocity"].vector(3, max_abs=MAX_MOTION)
        if (n := mn.get("angular_velocity")) is not None:
            kw["angular_velocity"] = n.vector(3, max_abs=MAX_MOTION)
    elif kind == "sinusoid":
        kw["amplitude"] = mn["amplitude"].vector(3, max_abs=MAX_MOTION)
        kw["period"] = mn["period"].number(positive=True, max_value=MAX_MOTION_TIME_S, what="a period [s]")
        if (n := mn.get("phase")) is not None:
            kw["phase"] = n.number(min_value=-MAX_MOTION_TIME_S, max_value=MAX_MOTION_TIME_S, what="a time [s]")
    else:
        tn = mn["times"]
        times = tn.vector(nonnegative=True, max_abs=MAX_MOTION_TIME_S, min_len=2)
        if len(times) > MAX_WAYPOINTS:
            raise tn.fail(f"at most {MAX_WAYPOINTS} times", len(times))
        for i in range(1, len(times)):
            if not times[i] > times[i - 1]:
                raise tn.fail("strictly increasing times [s]", f"{times[i]:g} after {times[i - 1]:g}")
        n_pts = len(times)

        def per_time(key: str, width: int) -> tuple[tuple[float, ...], ...]:
            node = mn[key]
            items = node.sequence()
            if len(items) != n_pts:
                raise node.fail(f"one item per time ({n_pts})", f"{len(items)} items")
            return tuple(it.vector(width, max_abs=MAX_MOTION) if width == 3 else _quaternion(it) for it in items)

        kw["times"] = times
        kw["positions"] = per_time("positions", 3)
        if mn.get("orientations") is not None:
            kw["orientations"] = per_time("orientations", 4)
        if (n := mn.get("loop")) is not None:
            kw["loop"] = n.boolean()
    try:
        return MOTION_TYPES[kind](**kw)
    except ConfigError as exc:  # what only the whole block shows: a looped path that is not closed
        key = exc.field.split("[", 1)[0]
        node = mn.get(key) if key in _MOTION_KEYS[kind] else None
        raise (node or mn).fail(exc.expected, exc.got) from None


def build_problem(scenario: Scenario, *, robot: Robot | None = None, key_prefix: str = "",
                  obstacles: list[Obstacle] | None = None) -> Problem:
    """Load the robot and obstacle geometry and check the problem is well posed.

    Args:
        scenario: A one-arm scenario (a multi-arm one is refused: see
            :func:`vfplan_pin.io.multi_arm.build_multi_problem`, which calls this per arm).
        robot: The robot to use instead of loading ``scenario.robot`` (a placed arm).
        key_prefix: Prefix of the key paths in errors (``arms[1].``).
        obstacles: The scene's geometry, already built from ``scenario.obstacles`` (shared by arms).

    Raises:
        InputError: unknown robot, wrong number of joints, start outside the
            limits or in collision, a target out of reach, unreadable files.
    """
    src = scenario.source
    if scenario.arms:
        raise ScenarioError(src, "arms", "a one-arm scenario here (vfplan run executes a multi-arm one; "
                                         "vfplan plan plans one arm)", f"{len(scenario.arms)} arms")
    kp = key_prefix
    if robot is None:
        robot = load_robot(scenario.robot, src, f"{kp}robot")
    key = f"{kp}{scenario.start_key}"  # the key the file used, and its unit
    deg = scenario.start_key == "start_deg"
    unit = (lambda x: f"{math.degrees(x):.2f}") if deg else (lambda x: f"{x:.4f}")  # noqa: E731
    q = np.asarray(scenario.start, float)
    if q.shape != (robot.nq,):
        raise ScenarioError(src, key, f"{robot.nq} joint values for {robot.name} ({', '.join(robot.joint_names)})",
                            f"{q.size} values")
    for i, jn in enumerate(robot.joint_names):
        if not robot.lower[i] - 1e-9 <= q[i] <= robot.upper[i] + 1e-9:
            raise ScenarioError(src, f"{key}[{i}]",
                                f"{jn} within its limits [{unit(robot.lower[i])}, {unit(robot.upper[i])}] "
                                f"{'deg' if deg else 'rad'}", f"{unit(q[i])} {'deg' if deg else 'rad'}")
    # moving obstacles are placed where they are at t = 0 (their spec keeps the motion)
    if obstacles is None:
        obstacles = [build_obstacle(spec, src, f"obstacles[{i}]", t=0.0) for i, spec in enumerate(scenario.obstacles)]
    names = {o.name for o in obstacles}
    for i, (_link, ob) in enumerate(scenario.allowed_contacts):
        if ob not in names:
            raise ScenarioError(src, f"allowed_contacts[{i}]",
                                f"an obstacle name; obstacles: {', '.join(sorted(names))}", ob)
    targets = []
    for i, t in enumerate(scenario.targets):
        if t.configuration is not None:
            qg = np.asarray(t.configuration, float)
            key_t = f"{kp}targets[{i}].configuration"
            if qg.shape != (robot.nq,):
                raise ScenarioError(src, key_t, f"{robot.nq} joint values for {robot.name}", f"{qg.size} values")
            if not robot.within_limits(qg):
                j = int(np.argmax((qg < robot.lower - 1e-9) | (qg > robot.upper + 1e-9)))
                raise ScenarioError(src, f"{key_t}[{j}]", f"{robot.joint_names[j]} within its limits",
                                    f"{math.degrees(qg[j]):.2f} deg")
            t = dataclasses.replace(t, position=tuple(robot.ee_position(qg)))
        targets.append(t)
    scenario = dataclasses.replace(scenario, targets=tuple(targets))
    reach, base = reach_bound(robot)
    for i, t in enumerate(scenario.targets):
        d = float(np.linalg.norm(np.asarray(t.position) - base))
        if d > reach + t.tolerance:
            raise ScenarioError(src, f"{kp}targets[{i}].position",
                                f"a point within the reach of {robot.name} ({reach:.3f} m from its first joint)",
                                f"{d:.3f} m away")
    checker = CollisionChecker(robot, obstacles, scenario.allowed_contacts)
    c = checker.clearance(q)
    if c.distance <= 0.0:
        at_t0 = " and of the obstacles at t = 0" if scenario.moving_obstacles() else ""
        raise ScenarioError(src, key, f"a start configuration free of collision (self-collision included{at_t0})",
                            c.describe())
    for i, t in enumerate(scenario.targets):
        if t.configuration is not None:
            c = checker.clearance(np.asarray(t.configuration, float))
            if c.distance <= 0.0:
                raise ScenarioError(src, f"{kp}targets[{i}].configuration",
                                    "a goal configuration free of collision (self-collision included)", c.describe())
    return Problem(scenario=scenario, robot=robot, obstacles=obstacles, start=q, targets=scenario.targets,
                   checker=checker, planner=scenario.planner, planner_keys=scenario.planner_keys,
                   allowed_contacts=tuple(scenario.allowed_contacts),
                   name=scenario.name, source=src, moving=tuple(scenario.moving_obstacles()))
