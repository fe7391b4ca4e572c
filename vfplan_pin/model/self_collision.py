"""Self-collision: which pairs of a robot's own links are checked, from its SRDF or by sampling.

A robot's self-collision pairs are every pair of collision geometries on
different bodies, minus the pairs its SRDF disables (MoveIt's
``<disable_collisions>``: adjacent links, links that always or never touch),
read with Pinocchio's own ``removeCollisionPairs``.  Geometries on the same
body never count, and neither do adjacent bodies (a joint's parent and child:
their hulls meet at the joint by construction), whatever the SRDF says.

For a robot without an SRDF (the Denso here), :func:`sampled_disabled_pairs`
does what MoveIt's setup assistant does: it disables the adjacent pairs, the
pairs that touch at the default (zero) configuration, and the pairs that never
touch in ``n`` seeded random configurations within the joint limits.
:func:`srdf_text` writes the result as an SRDF, which is shipped and read
like any other (``robots/denso_vs6556/denso_vs6556.srdf``).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

__all__ = ["self_pairs", "adjacent_bodies", "sampled_disabled_pairs", "srdf_text"]


def adjacent_bodies(model: pin.Model) -> set[tuple[int, int]]:
    """Pairs (parent joint, child joint) of the model, the fixed base being joint 0."""
    return {(int(model.parents[j]), j) for j in range(1, model.njoints)}


def _sorted_pair(a: str, b: str) -> tuple[str, str]:
    return (a, b) if a <= b else (b, a)


def _body_pair(a: int, b: int) -> tuple[int, int]:
    return (a, b) if a <= b else (b, a)


def self_pairs(model: pin.Model, collision_model: pin.GeometryModel, srdf: str | Path | None = None,
               disabled_links: Iterable[tuple[str, str]] = ()) -> tuple[tuple[int, int], ...]:
    """The (geometry index, geometry index) pairs of a robot's self-collision check.

    Args:
        model, collision_model: The robot (the collision model is not changed).
        srdf: An SRDF whose ``disable_collisions`` are honoured (``None``: none).
        disabled_links: More (link, link) pairs to leave out.
    """
    gm = pin.GeometryModel()
    for g in collision_model.geometryObjects:
        gm.addGeometryObject(g)
    gm.addAllCollisionPairs()
    if srdf is not None:
        pin.removeCollisionPairs(model, gm, str(srdf), False)
    adjacent = {_body_pair(a, b) for a, b in adjacent_bodies(model)}
    links = [_link_of(model, g) for g in gm.geometryObjects]
    extra = {tuple(sorted(p)) for p in disabled_links}
    out = []
    for p in gm.collisionPairs:
        i, j = int(p.first), int(p.second)
        ja, jb = int(gm.geometryObjects[i].parentJoint), int(gm.geometryObjects[j].parentJoint)
        if ja == jb or _body_pair(ja, jb) in adjacent:
            continue
        if tuple(sorted((links[i], links[j]))) in extra:
            continue
        out.append((min(i, j), max(i, j)))
    return tuple(sorted(out))


def _link_of(model: pin.Model, g: pin.GeometryObject) -> str:
    pf = int(g.parentFrame)
    if 0 <= pf < len(model.frames):
        fr = model.frames[pf]
        while fr.type != pin.FrameType.BODY and 0 <= int(fr.parentFrame) < len(model.frames) \
                and int(fr.parentFrame) != pf:
            pf = int(fr.parentFrame)
            fr = model.frames[pf]
        return fr.name
    return model.names[int(g.parentJoint)]


def sampled_disabled_pairs(model: pin.Model, collision_model: pin.GeometryModel, n: int = 20_000,
                           seed: int = 0) -> list[tuple[str, str, str]]:
    """The link pairs MoveIt's setup assistant would disable, by sampling: ``(link, link, reason)``.

    Reasons: ``Adjacent`` (a joint's parent and child), ``Default`` (they touch
    at the zero configuration), ``Never`` (they touch in none of ``n`` seeded
    uniform configurations within the limits).  Exact Coal tests on the
    collision model as it is (convex hulls).
    """
    links = [_link_of(model, g) for g in collision_model.geometryObjects]
    body_link: dict[int, str] = {}
    for g, link in zip(collision_model.geometryObjects, links, strict=True):
        body_link.setdefault(int(g.parentJoint), link)
    gm = pin.GeometryModel()
    for g in collision_model.geometryObjects:
        gm.addGeometryObject(g)
    gm.addAllCollisionPairs()
    gd = pin.GeometryData(gm)
    data = model.createData()
    pairs = [(int(p.first), int(p.second)) for p in gm.collisionPairs]
    key = [_sorted_pair(links[i], links[j]) for i, j in pairs]
    out: dict[tuple[str, str], str] = {}
    for a, b in adjacent_bodies(model):
        if a in body_link and b in body_link and body_link[a] != body_link[b]:
            out[_sorted_pair(body_link[a], body_link[b])] = "Adjacent"
    same = {k for k in key if k[0] == k[1]}

    def touching(q: np.ndarray) -> set[tuple[str, str]]:
        pin.computeCollisions(model, data, gm, gd, q, False)
        return {key[k] for k, r in enumerate(gd.collisionResults) if r.isCollision()}

    for k in touching(pin.neutral(model)):
        out.setdefault(k, "Default")
    rng = np.random.default_rng(seed)
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    seen: set[tuple[str, str]] = set()
    for _ in range(int(n)):
        seen |= touching(rng.uniform(lo, hi))
    for k in set(key) - same - seen:
        out.setdefault(k, "Never")
    return sorted((a, b, why) for (a, b), why in out.items() if a != b)


def srdf_text(robot_name: str, disabled: Sequence[tuple[str, str, str]], note: str = "") -> str:
    """An SRDF with one ``<disable_collisions>`` per pair (MoveIt's format, read by Pinocchio)."""
    lines = ['<?xml version="1.0" encoding="utf-8"?>']
    if note:
        lines.append(f"<!-- {note} -->")
    lines.append(f'<robot name="{robot_name}">')
    for a, b, why in disabled:
        lines.append(f'  <disable_collisions link1="{a}" link2="{b}" reason="{why}"/>')
    lines.append("</robot>")
    return "\n".join(lines) + "\n"
