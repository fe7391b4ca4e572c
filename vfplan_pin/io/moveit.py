"""MoveIt planning problems (MotionBenchMaker) as vfplan scenarios and robots.

MotionBenchMaker (Chamzas et al., RA-L 2022) ships 7 scene families x 100
problems for the Panda and the UR5 as MoveIt messages in YAML: a planning
scene (``world.collision_objects``: ``box`` primitives given by their full
extents, ``cylinder`` primitives as ``[height, radius]``, ``sphere`` as
``[radius]``; poses as position + xyzw quaternion, in the frame of the robot's
root link) and a motion plan request (``start_state.joint_state`` and a
joint-space goal in ``goal_constraints[0].joint_constraints``).

* :func:`import_moveit` turns one scene + request into a scenario mapping
  (what :func:`vfplan_pin.io.scenario.parse_scenario` reads): obstacles as ``box``,
  ``cylinder`` (MoveIt ``[height, radius]`` -> our ``radius``, ``length``) and
  ``sphere``, world poses (an object's ``pose`` composed with its
  ``primitive_poses``, as MoveIt >= 1.1 does), ``start`` in the robot's joint
  order and ``targets: [{configuration: [...]}]`` from the goal constraints.
* :func:`mbm_robot` builds a :class:`~vfplan_pin.model.robot.Robot` from the data's own
  URDFs (collision meshes only: they are the display model too), meshes as
  convex hulls and fitted ellipsoid covers, as :mod:`vfplan_pin.model.robot` does for
  a robot file without ellipsoids.
* :class:`ProblemArchive` reads ``problems.tar.bz2`` in place (members are
  read into memory once per process; nothing is extracted to disk).
* :func:`write_import` (``vfplan import-moveit``, :mod:`vfplan_pin.cli.import_moveit`) writes a
  scenario file and the robot file it names.

The data is never copied: it is read from its folder, ``--data DIR``,
``$VFPLAN_MBM_DATA`` or ``<repo>/../shared/data/motionbenchmaker``.

Modelling choices (each measured or forced by the data):

* **Base.** The URDF root link is at the world origin (MoveIt's fixed virtual
  joint; every request's ``multi_dof_joint_state`` is the identity).  The UR5
  URDF mounts ``base_link`` 0.9144 m above its root (``offset_joint``), and the
  scenes are built for that: with the offset 693 of the 700 UR5 problems have a
  valid start and goal under our exact model and the goals reach into the
  shelves and boxes; without it the arm would sit under the scenes.
* **End-effector frame** (what the VF attraction pulls; joint goals are what
  counts here): the flange of each arm, ``panda_link8`` (0.107 m past joint 7)
  and ``tool0`` on the UR5 (its standard flange frame, under the force-torque
  sensor and the Robotiq gripper).
* **Fingers and gripper.** The data's URDFs already fix the Panda's fingers
  (0.065 m, as in the problems) and the Robotiq joints; any joint the request
  does not plan is locked at its neutral value with ``pin.buildReducedModel``.
* **Self-collision is not modelled**: our checker tests the robot against the
  scene only (the SRDFs' disabled pairs are not needed for that).
"""

from __future__ import annotations

import io
import math
import os
import re
import tarfile
from collections.abc import Mapping, Sequence
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import yaml

from vfplan_pin.errors import InputError
from vfplan_pin.io.mbm_robots import DATA_ENV, MBM_ROBOTS, MbmRobotSpec
from vfplan_pin.io.result_dir import check_out_file, check_out_path, write_temp_beside

__all__ = [
    "DATA_ENV",
    "MBM_ROBOTS",
    "MbmRobotSpec",
    "ProblemArchive",
    "default_data_dir",
    "resolve_data_dir",
    "mbm_robot",
    "problem_archive",
    "import_moveit",
    "robot_file_text",
    "write_import",
]

_NAME_RE = re.compile(r"[^\w.-]+")


# ----------------------------------------------------------------------
# the data folder
def default_data_dir() -> Path:
    """``$VFPLAN_MBM_DATA``, else ``<repo>/../shared/data/motionbenchmaker``."""
    env = os.environ.get(DATA_ENV)
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[3] / "shared" / "data" / "motionbenchmaker"


def resolve_data_dir(data_dir: str | Path | None = None, robot: str | None = None,
                     source: str = "<command line>", key_path: str = "--data") -> Path:
    """The data folder, checked: it must hold ``<robot>/<robot>.urdf`` (and the problems archive)."""
    d = Path(data_dir) if data_dir is not None else default_data_dir()
    robots = [robot] if robot else list(MBM_ROBOTS)
    if not d.is_dir():
        raise InputError(source, key_path, f"a MotionBenchMaker data folder (with {', '.join(robots)}/); "
                         f"set --data or ${DATA_ENV}", str(d))
    for r in robots:
        spec = MBM_ROBOTS[r]
        if not (d / r / spec.urdf).is_file():
            raise InputError(source, key_path, f"a MotionBenchMaker data folder holding {r}/{spec.urdf}", str(d))
    return d.resolve()


def _spec(robot: str, source: str = "<command line>", key_path: str = "--robot") -> MbmRobotSpec:
    if robot not in MBM_ROBOTS:
        raise InputError(source, key_path, f"a MotionBenchMaker robot, one of: {', '.join(MBM_ROBOTS)}", robot)
    return MBM_ROBOTS[robot]


# ----------------------------------------------------------------------
# robots
def mbm_robot(name: str, data_dir: str | Path | None = None):
    """The MotionBenchMaker Panda or UR5 as a :class:`~vfplan_pin.model.robot.Robot` (cached per process).

    The model is the data's URDF with its collision meshes (also used as the
    visual model: no visual meshes are shipped), meshes replaced by convex
    hulls for checking, joints outside the planning group locked, and one
    fitted least-volume ellipsoid per moving link (:func:`vfplan_pin.model.covers.fit_covers`).
    """
    spec = _spec(name)
    d = resolve_data_dir(data_dir, name)
    return _mbm_robot_cached(spec.name, str(d))


@lru_cache(maxsize=8)
def _mbm_robot_cached(name: str, data_dir: str):
    from vfplan_pin.model.covers import fit_covers
    from vfplan_pin.model.robot import Robot, hull_geometries
    from vfplan_pin.model.self_collision import self_pairs

    spec = MBM_ROBOTS[name]
    root = Path(data_dir) / name
    urdf = str(root / spec.urdf)
    try:
        model = pin.buildModelFromUrdf(urdf)
        cmodel = pin.buildGeomFromUrdf(model, urdf, pin.GeometryType.COLLISION, package_dirs=[str(root)])
        vmodel = pin.buildGeomFromUrdf(model, urdf, pin.GeometryType.COLLISION, package_dirs=[str(root)])
    except Exception as exc:  # pinocchio raises ValueError/RuntimeError with long texts
        raise InputError(urdf, "", f"a URDF Pinocchio can parse ({str(exc).splitlines()[0][:120]})") from None
    missing = [j for j in spec.joints if not model.existJointName(j)]
    if missing:
        raise InputError(urdf, "", f"a URDF with the joints {', '.join(spec.joints)}", f"missing {missing}")
    lock = [j for j in model.names[1:] if j not in spec.joints]
    if lock:
        q_ref = pin.neutral(model)
        for j in lock:
            if j in spec.locked:
                q_ref[model.joints[model.getJointId(j)].idx_q] = spec.locked[j]
        model, (cmodel, vmodel) = pin.buildReducedModel(model, [cmodel, vmodel],
                                                        [model.getJointId(j) for j in lock], q_ref)
    if tuple(model.names[1:]) != spec.joints:
        raise InputError(urdf, "", f"the joints in the order {', '.join(spec.joints)}", list(model.names[1:]))
    meshes = hull_geometries(cmodel)
    srdf = root / f"{name}.srdf"  # the data's own SRDF: its disabled self-collision pairs
    pairs = self_pairs(model, cmodel, srdf if srdf.is_file() else None)
    kw = dict(name=f"mbm_{name}", model=model, collision_model=cmodel, visual_model=vmodel,
              ee_frame=spec.ee_frame, vmax=spec.vmax, allowed_contacts=frozenset(), source=urdf,
              self_pairs=pairs, srdf=str(srdf) if srdf.is_file() else None, meshes=meshes)
    robot = Robot(ellipsoids=(), **kw)
    return Robot(ellipsoids=tuple(fit_covers(robot)), extra={"fitted_covers": True, "mbm": name}, **kw)


def robot_file_text(robot: str, data_dir: str | Path | None = None) -> str:
    """A robot file (``robots/README.md`` format) for a MotionBenchMaker robot, its URDF named absolutely."""
    spec = _spec(robot)
    d = resolve_data_dir(data_dir, robot)
    lines = [
        f"# MotionBenchMaker {robot} (written by `vfplan import-moveit`): the data's own URDF, read in place.",
        "# Only collision meshes ship with it; they are the visual model too. No ellipsoids: vfplan fits them.",
        f"name: mbm_{robot}",
        f"urdf: {d / robot / spec.urdf}",
        f"srdf: {d / robot / (robot + '.srdf')}",
        f"end_effector_frame: {spec.ee_frame}",
        f"vmax: {spec.vmax:g}",
    ]
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------
# the problems archive
class ProblemArchive:
    """``<data>/<robot>/problems.tar.bz2``, read in place (members held in memory, never extracted).

    Members are ``problems/<family>_<robot>/sceneNNNN.yaml`` and ``requestNNNN.yaml``.
    """

    def __init__(self, path: str | Path, robot: str):
        self.path = Path(path)
        self.robot = robot
        if not self.path.is_file():
            raise InputError(str(self.path), "", "a readable MotionBenchMaker problems.tar.bz2")
        try:
            self._files: dict[str, bytes] = {}
            with tarfile.open(self.path, "r:*") as tf:
                for member in tf.getmembers():
                    if member.isfile() and (fh := tf.extractfile(member)) is not None:
                        self._files[member.name] = fh.read()
        except (tarfile.TarError, OSError, EOFError) as exc:
            raise InputError(str(self.path), "", f"a readable tar archive ({exc})") from None
        pat = re.compile(rf"^problems/(.+)_{re.escape(robot)}/(scene|request)(\d+)\.yaml$")
        fams: dict[str, set[int]] = {}
        for n in self._files:
            m = pat.match(n)
            if m:
                fams.setdefault(m.group(1), set()).add(int(m.group(3)))
        self._families = {f: sorted(ix) for f, ix in sorted(fams.items())}

    def families(self) -> list[str]:
        """Family names without the robot suffix (``box``, ``cage``, ...), sorted."""
        return list(self._families)

    def indices(self, family: str) -> list[int]:
        """Problem numbers of a family (1-based, as in the file names), sorted."""
        return list(self._families.get(family, []))

    def member(self, family: str, index: int, kind: str) -> str:
        """The archive member name of one problem's scene or request."""
        return f"problems/{family}_{self.robot}/{kind}{index:04d}.yaml"

    def has(self, name: str) -> bool:
        """Does the archive hold a member of this name?"""
        return self._member_name(name) is not None

    def _member_name(self, name: str) -> str | None:
        name = name.lstrip("./")
        for cand in (name, f"problems/{name}"):
            if cand in self._files:
                return cand
        return None

    def read(self, name: str) -> Any:
        """A member parsed as YAML (safe loading)."""
        n = self._member_name(name)
        if n is None:
            raise InputError(str(self.path), name, "a member of the archive")
        loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
        try:
            return yaml.load(io.BytesIO(self._files[n]), Loader=loader)  # noqa: S506 - a SafeLoader
        except yaml.YAMLError as exc:
            raise InputError(f"{self.path}:{n}", "", f"well-formed YAML ({str(exc).splitlines()[0]})") from None

    def problem(self, family: str, index: int) -> tuple[dict, dict, str, str]:
        """``(scene, request, scene_name, request_name)`` of one problem; names are ``archive:member``."""
        s, r = self.member(family, index, "scene"), self.member(family, index, "request")
        return self.read(s), self.read(r), f"{self.path}:{s}", f"{self.path}:{r}"


def problem_archive(robot: str, data_dir: str | Path | None = None) -> ProblemArchive:
    """The (cached, per process) problems archive of a robot."""
    _spec(robot)
    d = resolve_data_dir(data_dir, robot)
    return _archive_cached(robot, str(d / robot / "problems.tar.bz2"))


@lru_cache(maxsize=4)
def _archive_cached(robot: str, path: str) -> ProblemArchive:
    return ProblemArchive(path, robot)


# ----------------------------------------------------------------------
# the importer
def _load(src: str | Path | Mapping, what: str) -> tuple[Any, str]:
    if isinstance(src, Mapping):
        return dict(src), f"<{what}>"
    from vfplan_pin.io.schema import load_yaml

    return load_yaml(src, InputError), str(src)


def _fail(file: str, path: str, expected: str, got: object = None) -> InputError:
    return InputError(file, path, expected, got)


def _get(d: Any, key: str, file: str, path: str, kind: type | tuple[type, ...] = object) -> Any:
    if not isinstance(d, Mapping):
        raise _fail(file, path, "a mapping", type(d).__name__)
    kp = f"{path}.{key}" if path else key
    if key not in d or d[key] is None:
        raise _fail(file, kp, "a required key, missing")
    v = d[key]
    if kind is not object and not isinstance(v, kind):
        names = kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)
        raise _fail(file, kp, f"a {names}", type(v).__name__)
    return v


def _numbers(v: Any, n: int | None, file: str, path: str, what: str, positive: bool = False) -> list[float]:
    ok = isinstance(v, (list, tuple)) and (n is None or len(v) == n) and all(
        isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(float(x)) for x in v)
    if ok and positive:
        ok = all(float(x) > 0 for x in v)
    if not ok:
        raise _fail(file, path, what, v)
    return [float(x) for x in v]


def _pose(p: Any, file: str, path: str) -> pin.SE3:
    pos = _numbers(_get(p, "position", file, path), 3, file, f"{path}.position", "3 finite numbers [m]")
    quat = _numbers(_get(p, "orientation", file, path), 4, file, f"{path}.orientation",
                    "a quaternion of 4 finite numbers [x, y, z, w]")
    n = math.sqrt(sum(x * x for x in quat))
    if n < 1e-9:
        raise _fail(file, f"{path}.orientation", "a quaternion [x, y, z, w] that is not all zero", quat)
    x, y, z, w = (c / n for c in quat)
    return pin.SE3(pin.Quaternion(w, x, y, z).matrix(), np.array(pos, float))


def _xyzw(R: np.ndarray) -> list[float]:
    q = pin.Quaternion(R)
    q.normalize()
    out = [float(q.x), float(q.y), float(q.z), float(q.w)]
    return [-c for c in out] if out[3] < 0 else out


def _robot_joints(robot: Any) -> tuple[tuple[str, ...], str]:
    """``(joint names, robot reference)`` of a Robot, an MBM robot name or a list of joint names."""
    if isinstance(robot, str):
        spec = _spec(robot, "<api>", "robot")
        return spec.joints, f"mbm_{robot}"
    if hasattr(robot, "joint_names"):
        return tuple(robot.joint_names), str(robot.name)
    joints = tuple(str(j) for j in robot)
    if not joints:
        raise InputError("<api>", "robot", "a Robot, a MotionBenchMaker robot name or joint names")
    return joints, "robot"


def import_moveit(scene: str | Path | Mapping, request: str | Path | Mapping, robot: Any, *,
                  name: str | None = None, robot_ref: str | None = None, description: str | None = None,
                  scene_source: str | None = None, request_source: str | None = None) -> dict:
    """A MoveIt planning scene and motion plan request as a vfplan scenario mapping.

    Args:
        scene, request: YAML file paths, or the parsed mappings.
        robot: A :class:`~vfplan_pin.model.robot.Robot` (its ``joint_names`` give the joint
            order), a MotionBenchMaker robot name (``panda``, ``ur5``) or a
            sequence of joint names.
        name: Scenario name (default: from the scene file name).
        robot_ref: The scenario's ``robot:`` value (default: the robot's name).
        description: Free text (default: where it came from).
        scene_source, request_source: File names used in error messages when
            mappings are given.

    Returns:
        A mapping for :func:`vfplan_pin.io.scenario.parse_scenario`: ``name``, ``description``,
        ``robot``, ``start`` [rad], ``obstacles`` (``box`` with ``size``,
        ``cylinder`` with ``radius`` and ``length``, ``sphere`` with ``radius``;
        ``position`` [m], ``orientation`` xyzw), ``targets: [{configuration}]``.

    Raises:
        InputError: one line naming the file, the key path and what was expected.
    """
    sdata, sfile = _load(scene, "scene")
    rdata, rfile = _load(request, "request")
    sfile = scene_source or sfile
    rfile = request_source or rfile
    joints, ref = _robot_joints(robot)
    ref = robot_ref or ref
    if not isinstance(sdata, Mapping):
        raise _fail(sfile, "", "a MoveIt planning scene (a mapping with world.collision_objects)",
                    type(sdata).__name__)
    if not isinstance(rdata, Mapping):
        raise _fail(rfile, "", "a MoveIt motion plan request (a mapping with start_state and goal_constraints)",
                    type(rdata).__name__)

    for data, file, key in ((sdata, sfile, "robot_state"), (rdata, rfile, "start_state")):
        _require_fixed_base(data, file, key)
    obstacles = _obstacles(sdata, sfile)
    start = _start(rdata, rfile, joints)
    goal = _goal(rdata, rfile, joints)

    if name is None:
        name = Path(sfile.split(":")[-1]).stem if not sfile.startswith("<") else "moveit_problem"
        name = name.replace("scene", "problem") if name.startswith("scene") else name
    name = _NAME_RE.sub("_", name)[:200] or "moveit_problem"
    return {
        "name": name,
        "description": description or f"MoveIt problem imported from {sfile} and {rfile}",
        "robot": ref,
        "start": start,
        "obstacles": obstacles,
        "targets": [{"configuration": [goal[j] for j in joints]}],
    }


def _require_fixed_base(data: Mapping, file: str, key: str) -> None:
    """The robot's root at the origin: MoveIt's virtual joint (``key.multi_dof_joint_state``) must be the identity."""
    st = data.get(key) if isinstance(data, Mapping) else None
    mdj = st.get("multi_dof_joint_state") if isinstance(st, Mapping) else None
    tfs = mdj.get("transforms") if isinstance(mdj, Mapping) else None
    for i, t in enumerate(tfs or []):
        kp = f"{key}.multi_dof_joint_state.transforms[{i}]"
        tr = _numbers(_get(t, "translation", file, kp), 3, file, f"{kp}.translation", "3 finite numbers")
        rot = _numbers(_get(t, "rotation", file, kp), 4, file, f"{kp}.rotation", "4 finite numbers")
        if max(abs(x) for x in tr) > 1e-9 or abs(abs(rot[3]) - 1.0) > 1e-9:
            raise _fail(file, kp, "the identity (robot base at the origin; moving bases are not supported)",
                        {"translation": tr, "rotation": rot})


def _obstacles(sdata: Mapping, sfile: str) -> list[dict]:
    """The scene's collision objects as scenario obstacles (one per primitive)."""
    world = _get(sdata, "world", sfile, "", Mapping)
    cos = world.get("collision_objects") or []
    if not isinstance(cos, list):
        raise _fail(sfile, "world.collision_objects", "a list", type(cos).__name__)
    obstacles: list[dict] = []
    used: set[str] = set()
    for i, co in enumerate(cos):
        obstacles += _collision_object(co, sfile, f"world.collision_objects[{i}]", used)
    return obstacles


def _collision_object(co: Any, sfile: str, kp: str, used: set[str]) -> list[dict]:
    """One collision object's primitives as obstacles, named uniquely (``used``: the names taken)."""
    if not isinstance(co, Mapping):
        raise _fail(sfile, kp, "a collision object (a mapping)", type(co).__name__)
    oid = _get(co, "id", sfile, kp)
    if not isinstance(oid, (str, int)) or str(oid) == "":
        raise _fail(sfile, f"{kp}.id", "a non-empty name", oid)
    op = co.get("operation")
    if op not in (None, 0, "ADD", "add"):
        raise _fail(sfile, f"{kp}.operation", "ADD (0) or nothing", op)
    for unsupported in ("meshes", "planes"):
        if co.get(unsupported):
            raise _fail(sfile, f"{kp}.{unsupported}", "no meshes or planes (only box, cylinder and sphere "
                        "primitives are imported)", f"{len(co[unsupported])} {unsupported}")
    hdr = co.get("header")
    if isinstance(hdr, Mapping) and hdr.get("frame_id") not in (None, "", "world", "/world"):
        raise _fail(sfile, f"{kp}.header.frame_id", "the world frame ('' or world)", hdr.get("frame_id"))
    base = _pose(co["pose"], sfile, f"{kp}.pose") if co.get("pose") is not None else None
    prims = co.get("primitives") or []
    poses = co.get("primitive_poses") or []
    if not isinstance(prims, list) or not isinstance(poses, list):
        raise _fail(sfile, f"{kp}.primitives", "lists primitives and primitive_poses")
    if len(prims) != len(poses):
        raise _fail(sfile, f"{kp}.primitive_poses", f"one pose per primitive ({len(prims)})", len(poses))
    out = []
    base_name = _NAME_RE.sub("_", str(oid))[:190] or "object"
    for k, (pr, pp) in enumerate(zip(prims, poses)):
        oname = base_name if len(prims) == 1 else f"{base_name}_{k}"
        j = 1
        while oname in used:
            oname, j = f"{base_name}_{k}_{j}", j + 1
        used.add(oname)
        ob = {"name": oname, **_primitive(pr, sfile, f"{kp}.primitives[{k}]")}
        ppk = f"{kp}.primitive_poses[{k}]"
        local = _pose(pp, sfile, ppk)
        if base is None:  # as written (normalised by the scenario loader)
            ob["position"] = [float(x) for x in pp["position"]]
            ob["orientation"] = [float(x) for x in pp["orientation"]]
        else:
            w = base * local
            ob["position"] = [float(x) for x in w.translation]
            ob["orientation"] = _xyzw(w.rotation)
        out.append(ob)
    return out


def _primitive(pr: Any, sfile: str, pkp: str) -> dict[str, Any]:
    """A shape_msgs/SolidPrimitive as an obstacle's ``type`` and extents."""
    ptype = _get(pr, "type", sfile, pkp)
    if isinstance(ptype, int):  # shape_msgs/SolidPrimitive constants
        ptype = {1: "box", 2: "sphere", 3: "cylinder", 4: "cone"}.get(ptype, ptype)
    ptype = str(ptype).lower()
    dims = _get(pr, "dimensions", sfile, pkp)
    ob: dict[str, Any] = {"type": ptype}
    if ptype == "box":
        ob["size"] = _numbers(dims, 3, sfile, f"{pkp}.dimensions",
                              "3 positive finite numbers (box full extents [m])", positive=True)
    elif ptype == "cylinder":
        h, r = _numbers(dims, 2, sfile, f"{pkp}.dimensions",
                        "2 positive finite numbers (cylinder [height, radius] [m])", positive=True)
        ob["radius"], ob["length"] = r, h
    elif ptype == "sphere":
        (r,) = _numbers(dims, 1, sfile, f"{pkp}.dimensions", "1 positive finite number (sphere [radius] [m])",
                        positive=True)
        ob["radius"] = r
    else:
        raise _fail(sfile, f"{pkp}.type", "a primitive type, one of: box, cylinder, sphere", ptype)
    return ob


def _start(rdata: Mapping, rfile: str, joints: Sequence[str]) -> list[float]:
    """The request's start state, the planned joints in order [rad]."""
    st = _get(rdata, "start_state", rfile, "", Mapping)
    js = _get(st, "joint_state", rfile, "start_state", Mapping)
    names = _get(js, "name", rfile, "start_state.joint_state", list)
    pos = _numbers(_get(js, "position", rfile, "start_state.joint_state"), None, rfile,
                   "start_state.joint_state.position", "a list of finite joint positions")
    if len(names) != len(pos):
        raise _fail(rfile, "start_state.joint_state.position", f"one position per name ({len(names)})", len(pos))
    given = dict(zip((str(n) for n in names), pos))
    missing = [j for j in joints if j not in given]
    if missing:
        raise _fail(rfile, "start_state.joint_state.name", f"every planned joint ({', '.join(joints)})",
                    f"missing {', '.join(missing)}")
    return [given[j] for j in joints]


def _goal(rdata: Mapping, rfile: str, joints: Sequence[str]) -> dict[str, float]:
    """The request's joint-space goal (its first constraint set), by joint name [rad]."""
    gcs = _get(rdata, "goal_constraints", rfile, "", list)
    if not gcs:
        raise _fail(rfile, "goal_constraints", "at least one goal constraint set")
    jcs = _get(gcs[0], "joint_constraints", rfile, "goal_constraints[0]", list)
    for other in ("position_constraints", "orientation_constraints", "visibility_constraints"):
        if gcs[0].get(other):
            raise _fail(rfile, f"goal_constraints[0].{other}", "joint constraints only (a joint-space goal)")
    goal: dict[str, float] = {}
    for i, jc in enumerate(jcs):
        kp = f"goal_constraints[0].joint_constraints[{i}]"
        jn = str(_get(jc, "joint_name", rfile, kp))
        (p,) = _numbers([_get(jc, "position", rfile, kp)], 1, rfile, f"{kp}.position", "a finite joint position")
        if jn in goal:
            raise _fail(rfile, f"{kp}.joint_name", "each joint once", jn)
        goal[jn] = p
    missing = [j for j in joints if j not in goal]
    if missing:
        raise _fail(rfile, "goal_constraints[0].joint_constraints",
                    f"a constraint for every planned joint ({', '.join(joints)})", f"missing {', '.join(missing)}")
    return goal


def infer_robot(scene: Mapping, file: str = "<scene>") -> str:
    """The MotionBenchMaker robot of a scene, from its ``robot_model_name``."""
    rmn = scene.get("robot_model_name") if isinstance(scene, Mapping) else None
    for n, spec in MBM_ROBOTS.items():
        if rmn in spec.model_names:
            return n
    raise _fail(file, "robot_model_name", f"a known robot model ({', '.join(MBM_ROBOTS)}); or give --robot", rmn)


# ----------------------------------------------------------------------
# the command
def _read_input(path: str, robot: str | None, data_dir: str | None, what: str) -> tuple[Any, str]:
    """A scene or request: a file on disk, else a member of the robot's problems archive."""
    p = Path(path)
    if p.is_file():
        from vfplan_pin.io.schema import load_yaml

        return load_yaml(p, InputError), str(p)
    robots = [robot] if robot else list(MBM_ROBOTS)
    for r in robots:
        try:
            arch = problem_archive(r, data_dir)
        except InputError:
            continue
        if arch.has(path):
            return arch.read(path), f"{arch.path}:{arch._member_name(path)}"
    raise InputError(path, "", f"a readable MoveIt {what} YAML file (or a member of the data's "
                     "problems.tar.bz2, e.g. problems/box_panda/scene0001.yaml)")


#: The first line of a scenario file ``vfplan import-moveit`` writes (how ``-o`` recognises one it may replace).
SCENARIO_HEADER = "# Imported by `vfplan import-moveit`"
#: What the first line of a robot file it writes contains.
ROBOT_HEADER_MARK = "(written by `vfplan import-moveit`)"


def _ours(head: bytes) -> bool:
    """A file ``vfplan import-moveit`` wrote: a scenario or robot file whose first line says so."""
    first = head.split(b"\n", 1)[0].decode("utf-8", "replace")
    return first.startswith(SCENARIO_HEADER) or (first.startswith("# ") and ROBOT_HEADER_MARK in first)


def _same_file(a: Path, b: str | Path) -> bool:
    try:
        return Path(b).exists() and a.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def _check_outputs(out: Path, robot_file: Path, inputs: list[str]) -> None:
    """``-o`` and the robot file beside it: new, or files import-moveit wrote, and none of the inputs."""
    for path, what in ((out, "the scenario file to write"), (robot_file, "the robot file written beside it")):
        if any(_same_file(path, i) for i in inputs) or any(path.resolve() == Path(i).resolve() for i in inputs):
            raise InputError("<command line>", "-o", f"{what}: not one of the inputs (the scene or the request)",
                             str(path))
        check_out_file(path, "-o", _ours, what)


def write_import(scene: str | Path, request: str | Path, out: str | Path, robot: str | None = None,
                 data_dir: str | Path | None = None) -> tuple[Path, Path]:
    """Import a scene + request and write ``out`` (the scenario) and the robot file it names.

    The robot file is written next to the scenario as ``mbm_<robot>.robot.yaml``
    (its URDF named by absolute path: the data is read in place); the
    scenario's ``robot:`` is that file's absolute path.

    Both files are new or ones this command wrote (their first line says so), never one of the
    inputs; both are written to temporary files first and renamed into place together, so a
    failure leaves neither (nor half of the pair); their mode is ``0o666 & ~umask``.

    Returns:
        ``(scenario_path, robot_file_path)``.
    """
    from vfplan_pin.io.scenario import parse_scenario

    out = check_out_path(out, "-o")  # the flags first: nothing is read before they are known to be good
    if out.suffix.lower() not in (".yaml", ".yml"):
        raise InputError("<command line>", "-o", "an output file name ending in .yaml", str(out))
    if robot is not None:
        _spec(robot)
        _check_outputs(out, out.resolve().parent / f"mbm_{robot}.robot.yaml", [str(scene), str(request)])
    else:

        check_out_file(out, "-o", _ours, "the scenario file to write")
        if any(_same_file(out, i) or out.resolve() == Path(i).resolve() for i in (str(scene), str(request))):
            raise InputError("<command line>", "-o", "the scenario file to write: not one of the inputs "
                             "(the scene or the request)", str(out))
    if data_dir is not None and (robot is not None or not Path(data_dir).is_dir()):
        resolve_data_dir(data_dir, robot)  # raises: --data is not (this robot's) data folder
    sdata, sfile = _read_input(str(scene), robot, None if data_dir is None else str(data_dir), "scene")
    rdata, rfile = _read_input(str(request), robot, None if data_dir is None else str(data_dir), "request")
    robot = robot or infer_robot(sdata, sfile)
    spec = _spec(robot)
    robot_file = out.resolve().parent / f"mbm_{robot}.robot.yaml"
    _check_outputs(out, robot_file, [str(scene), str(request)])
    mapping = import_moveit(sdata, rdata, spec.joints, name=out.stem, robot_ref=str(robot_file),
                            scene_source=sfile, request_source=rfile,
                            description=f"MotionBenchMaker {robot} problem: {sfile} + {rfile}")
    parse_scenario(mapping, source=str(out))  # what we write must load
    text = (f"{SCENARIO_HEADER} (vfplan_pin/io/moveit.py); joint values in radians.\n"
            + yaml.safe_dump(mapping, sort_keys=False, default_flow_style=None, width=120))
    robot_text = robot_file_text(robot, data_dir)
    out.resolve().parent.mkdir(parents=True, exist_ok=True)
    tmp_robot = write_temp_beside(robot_file, robot_text)
    try:
        tmp_out = write_temp_beside(out, text)
    except BaseException:
        os.unlink(tmp_robot)
        raise
    # the pair into place: the robot file first (the scenario names it); if the scenario's rename
    # fails, the robot file's previous content (or its absence) is restored
    backup = None
    try:
        if robot_file.exists():
            backup = write_temp_beside(robot_file, robot_file.read_bytes())
        os.replace(tmp_robot, robot_file)
        try:
            os.replace(tmp_out, out)
        except BaseException:
            if backup is not None:
                os.replace(backup, robot_file)
                backup = None
            else:
                os.unlink(robot_file)
            raise
    finally:
        for t in (tmp_robot, tmp_out, backup):
            if t is not None and os.path.exists(t):
                os.unlink(t)
    return out, robot_file
