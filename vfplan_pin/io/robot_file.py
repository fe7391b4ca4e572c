"""Robot files: a URDF plus what the paper needs beyond it, loaded into a :class:`Robot`.

A robot file (``robots/<name>/robot.yaml``; the shipped ones are found in the
installed package or the checkout, :mod:`vfplan_pin.io.shipped`) names the URDF and declares the
end-effector frame, Vmax of eq (10), and the link ellipsoids of the 3D-F2 field
(foci P1, P2 in a link frame, and Kp); the schema is in ``robots/README.md``.

URDFs come either from this repository (a path relative to the robot file) or
from the installed ``example-robot-data`` (``urdf: example-robot-data:<path>``),
whose files live under ``<site-packages>/cmeel.prefix/share`` (version 6 has no
Python module).  Nothing is fetched from the network.
"""

from __future__ import annotations

import os
import re
import sys
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from vfplan_pin.errors import RobotError
from vfplan_pin.io.schema import Node, load_yaml
from vfplan_pin.io.shipped import shipped_dir
from vfplan_pin.model.covers import fit_covers
from vfplan_pin.model.robot import EllipsoidSpec, Robot, hull_geometries
from vfplan_pin.model.self_collision import self_pairs

__all__ = ["load_robot", "resolve_robot_file", "robot_names", "robots_dir", "erd_share_dir"]

_NAME_RE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")


def robots_dir() -> Path:
    """The folder of shipped robots: ``$VFPLAN_ROBOTS``, else the installed package's (or the checkout's)."""
    env = os.environ.get("VFPLAN_ROBOTS")
    if env:
        return Path(env)
    return shipped_dir("robots")


def robot_names() -> list[str]:
    """The shipped robots, by name."""
    d = robots_dir()
    if not d.is_dir():
        return []
    return sorted(p.parent.name for p in d.glob("*/robot.yaml"))


def erd_share_dir() -> Path:
    """``cmeel.prefix/share`` of the installed example-robot-data (contains ``example-robot-data/``)."""
    candidates = []
    for base in {sys.prefix, *sys.path}:
        candidates.append(Path(base) / "cmeel.prefix" / "share")
        candidates.append(Path(base) / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}"
                          / "site-packages" / "cmeel.prefix" / "share")
    for c in candidates:
        if (c / "example-robot-data" / "robots").is_dir():
            return c
    raise RobotError("<install>", "urdf", "an installed example-robot-data>=6 (pip install example-robot-data)")


def resolve_robot_file(name_or_path: str, source: str = "<api>", key_path: str = "robot") -> Path:
    """A shipped robot name (``robots/<name>/robot.yaml``) or an explicit path to a robot file."""
    p = Path(name_or_path)
    if name_or_path.endswith((".yaml", ".yml")) or os.sep in name_or_path or "/" in name_or_path:
        if not p.is_file():
            raise RobotError(source, key_path, "a readable robot file", name_or_path)
        return p.resolve()
    if not _NAME_RE.match(name_or_path):
        raise RobotError(source, key_path, f"a robot name; known robots: {', '.join(robot_names())}", name_or_path)
    f = robots_dir() / name_or_path / "robot.yaml"
    if not f.is_file():
        raise RobotError(source, key_path, f"a known robot; known robots: {', '.join(robot_names())}", name_or_path)
    return f.resolve()


def load_robot(name_or_path: str, source: str = "<api>", key_path: str = "robot") -> Robot:
    """Load a robot by shipped name (``denso_vs6556``, ``ur5``, ``panda``) or robot-file path.

    Raises:
        RobotError: unknown name, malformed robot file, unknown frame.
    """
    f = resolve_robot_file(name_or_path, source, key_path)
    explicit = f.parent.parent.resolve() != robots_dir().resolve()
    return _load_robot_cached(str(f), f.stat().st_mtime_ns, explicit)


@lru_cache(maxsize=16)
def _load_robot_cached(file: str, _mtime: int, explicit: bool) -> Robot:
    return _load_robot_file(Path(file), explicit)


def _load_robot_file(f: Path, explicit: bool = True) -> Robot:
    """Read a robot file.

    ``explicit``: the robot file was named by path (not by a shipped robot's name); only then may its
    ``urdf:`` be an absolute path outside its folder.
    """
    src = str(f)
    root = Node(load_yaml(f, RobotError), src, "", RobotError)
    root.mapping({"name", "urdf", "srdf", "end_effector_frame", "vmax", "ellipsoids", "locked_joints",
                  "allowed_contacts", "acceleration_limits", "jerk_limits", "notes"})
    name = root["name"].string()
    urdf_node = root["urdf"]
    urdf, package_dirs = _model_file(urdf_node, f, explicit, "URDF")
    srdf = None
    if (srdf_node := root.get("srdf")) is not None:
        srdf, _ = _model_file(srdf_node, f, explicit, "SRDF")
    try:
        model = pin.buildModelFromUrdf(str(urdf))
        cmodel = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.COLLISION, package_dirs=package_dirs)
    except Exception as exc:  # pinocchio raises ValueError/RuntimeError with long texts
        raise urdf_node.fail(f"a URDF Pinocchio can parse ({str(exc).splitlines()[0][:120]})") from None
    try:
        vmodel = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.VISUAL, package_dirs=package_dirs)
    except Exception:  # no visual meshes shipped (e.g. MotionBenchMaker): show the collision geometry
        vmodel = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.COLLISION, package_dirs=package_dirs)

    locked: dict[str, float] = {}
    if (ln := root.get("locked_joints")) is not None:
        for jn, v in ln.mapping().items():
            if not model.existJointName(jn):
                raise v.fail(f"a joint of the URDF; joints: {', '.join(model.names[1:])}")
            locked[jn] = v.number()
    if locked:
        q_ref = pin.neutral(model)
        ids = []
        for jn, angle in locked.items():
            jid = model.getJointId(jn)
            q_ref[model.joints[jid].idx_q] = angle
            ids.append(jid)
        model, (cmodel, vmodel) = pin.buildReducedModel(model, [cmodel, vmodel], ids, q_ref)
    meshes = hull_geometries(cmodel)

    frames = [fr.name for fr in model.frames]
    ee_node = root["end_effector_frame"]
    ee = ee_node.string()
    if not model.existFrame(ee):
        raise ee_node.fail(f"a frame of the URDF; e.g. {', '.join(frames[-5:])}", ee)
    vmax = root["vmax"].number(positive=True)

    ellipsoids = []
    if (en := root.get("ellipsoids")) is not None:
        for i, e in enumerate(en.sequence()):
            e.mapping({"name", "frame", "p1", "p2", "kp"})
            fr = e["frame"].string()
            if not model.existFrame(fr):
                raise e["frame"].fail("a frame of the URDF", fr)
            p1, p2 = e["p1"].vector(3, max_abs=100.0), e["p2"].vector(3, max_abs=100.0)
            if np.linalg.norm(np.subtract(p1, p2)) < 1e-6:
                raise e.fail("distinct foci p1 and p2")
            kp = e["kp"].number(min_value=1.0 + 1e-9, max_value=100.0, what="a number Kp")
            ename = e["name"].string() if e.get("name") else f"{fr}_{i}"
            ellipsoids.append(EllipsoidSpec(name=ename, frame=fr, p1=p1, p2=p2, kp=kp))

    allowed = set()
    if (an := root.get("allowed_contacts")) is not None:
        for pair in an.sequence():
            a, b = pair.sequence(2, 2)
            allowed.add((a.string(), b.string()))
    extra: dict[str, Any] = {}
    for key in ("acceleration_limits", "jerk_limits"):
        if (n := root.get(key)) is not None:
            extra[key] = n.vector(model.nq, positive=True)
    try:
        pairs = self_pairs(model, cmodel, srdf)
    except Exception as exc:  # pinocchio raises with long texts
        raise root["srdf"].fail(f"an SRDF Pinocchio can parse ({str(exc).splitlines()[0][:120]})") from None
    kw: dict[str, Any] = dict(name=name, model=model, collision_model=cmodel, visual_model=vmodel, ee_frame=ee,
                              vmax=vmax, allowed_contacts=frozenset(allowed), source=src, extra=extra,
                              self_pairs=pairs, srdf=None if srdf is None else str(srdf), meshes=meshes)
    robot = Robot(ellipsoids=tuple(ellipsoids), **kw)
    if root.get("ellipsoids") is None:
        # no covers declared: fit one least-volume D_min per moving link (see model/covers.py)
        extra["fitted_covers"] = True
        robot = Robot(ellipsoids=tuple(fit_covers(robot)), **kw)
    return robot


def _model_file(node: Node, robot_file: Path, explicit: bool, what: str) -> tuple[Path, list[str]]:
    """A URDF or SRDF named by a robot file, and the mesh search folders.

    ``example-robot-data:<path>``, a path inside the robot file's folder, or (robot files named by path
    only) an absolute path.
    """
    s = node.string()
    if s.startswith("example-robot-data:"):
        share = erd_share_dir()
        path = (share / "example-robot-data" / "robots" / s.split(":", 1)[1]).resolve()
        if share.resolve() not in path.parents:
            raise node.fail("a path inside example-robot-data's robots folder", s)
        dirs = [str(share)]
    elif Path(s).is_absolute() and explicit:
        # an absolute path is the user's explicit choice (as for scenario mesh and point files)
        path = Path(s).resolve()
        dirs = [str(path.parent)]
    else:
        path = (robot_file.parent / s).resolve()
        if robot_file.parent.resolve() not in path.parents:
            article = "an" if what == "SRDF" else "a"
            raise node.fail(f"{article} {what} path inside the robot file's folder, or an absolute path", s)
        dirs = [str(robot_file.parent)]
    if not path.is_file():
        raise node.fail(f"a readable {what} file", str(path))
    return path, dirs
