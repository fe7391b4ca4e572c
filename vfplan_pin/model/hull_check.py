"""The checker's own shapes, measured exactly inside the sphere filter: what the spheres leave undecided.

The sphere filter (:mod:`vfplan_pin.model.fast_validity`) proves most states valid or invalid; the
rest went to Coal's boolean query, a Python call of 7-40 us.  Many of those states are undecided
only because the spheres stand off the shapes by a few millimetres: two links that always pass
within a margin's reach of each other (the Panda's link5 and link7, the UR5's forearm and wrist 2
at 1.4-2.2 cm: every state of a path certified at a 2 cm margin), or a link grazing an obstacle.

So each pair the spheres leave undecided is measured, in the same compiled pass, on the shapes
themselves, when both are convex polytopes (the links' hulls), boxes, spheres or capsules: GJK
(:mod:`vfplan_pin.model.gjk`, exact to 1e-9 m, its distances Coal's to 1e-8 m in
``tests/test_gjk.py``), the links placed by the sphere filter's compiled kinematics (Pinocchio's to
1e-12), warm-started from the pair's last answer (GJK ends at the same distance from any start):

* a pair more than ``margin + TOL_M`` apart is clear;
* a pair less than ``margin - TOL_M`` apart (not a mesh-backed self pair) is in contact at that
  margin: the state is invalid;
* anything else (a pair within :data:`TOL_M` of the margin, touching or overlapping shapes,
  another kind of shape such as a cylinder or a mesh, GJK not ending) leaves the state to Coal.

A self pair whose hulls stand for meshes (Coal decides it on the meshes when the hulls touch) is
clear when its hulls are, and never called in contact here.  The answer is Coal's: :data:`TOL_M`
is ten times Coal's own tolerance (its boolean query has a security margin of at least 1e-6 m);
``tests/test_hull_check.py`` compares the answers with Coal's on states along planned paths and
at random, with margins and for the scene alone.

The data are two flat buffers (``HF`` float64, ``HI`` int64, laid out by :class:`HullCheck`),
read by the sphere kernels (:mod:`vfplan_pin.model.sphere_kernels`) through :func:`unpack`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from vfplan_pin._jit import njit
from vfplan_pin.model import gjk

if TYPE_CHECKING:  # (the collision module imports the sphere kernels, which import this one)
    from vfplan_pin.model.collision import CollisionChecker

__all__ = ["HullCheck", "TOL_M", "unpack", "record", "decide_recorded"]

#: A pair this near [m] to the margin is left to Coal (ten times Coal's own tolerance of 1e-6 m).
TOL_M = 1e-5
#: The sphere kernels' three answers (``VALID``, ``INVALID``, ``UNDECIDED`` of
#: :mod:`vfplan_pin.model.sphere_kernels`; a test checks they agree).
VALID, INVALID, UNDECIDED = 0, 1, 2
_HEADER = 8  # HI[:8]: shapes, robot shapes, parts, vertices, adjacency entries, neighbours, self pairs, on


class HullCheck:
    """The buffers of the exact tier for a checker's shapes (see the module docstring).

    Shapes ``0 .. n_robot - 1`` are the robot's geometries, the others the obstacles' parts, in the
    checker's order (the sphere filter's part ``o`` is shape ``n_robot + o``).  Each undecided pair has
    a slot for its warm start: scene pair (g, o) ``g * n_parts + o``, the sphere filter's self pair k
    ``n_robot * n_parts + k``.

    Args:
        checker: The collision checker whose shapes are measured.
        n_self: How many self pairs the sphere filter checks.
    """

    def __init__(self, checker: CollisionChecker, n_self: int):
        self.checker = checker
        objs = checker.geometry_model.geometryObjects
        n = len(objs)
        self.n_robot = nr = len(checker.robot.collision_model.geometryObjects)
        self.n_parts = n_parts = n - nr
        table = gjk.ShapeTable([g.geometry for g in objs])
        joint = np.array([int(objs[i].parentJoint) for i in range(nr)], dtype=np.int64)
        R_local = np.array([objs[i].placement.rotation for i in range(nr)]).reshape(nr, 3, 3)
        t_local = np.array([objs[i].placement.translation for i in range(nr)]).reshape(nr, 3)
        n_slots = max(1, nr * n_parts + n_self)
        ints = [np.array([n, nr, n_parts, len(table.vertices), len(table.adjacency), len(table.neighbours), n_self, 1],
                         dtype=np.int64), table.kind, table.vrange.ravel(), joint, table.adjacency, table.neighbours,
                np.full(2 * n_slots, -1, dtype=np.int64), np.zeros(n_slots + 4, dtype=np.int64)]
        floats = [table.size.ravel(), table.radius, table.centre.ravel(), R_local.ravel(), t_local.ravel(),
                  np.zeros(9 * n), np.zeros(3 * n), table.vertices.ravel(), np.zeros(3 * n_slots), np.zeros(80)]
        self.HI = np.ascontiguousarray(np.concatenate(ints), dtype=np.int64)
        self.HF = np.ascontiguousarray(np.concatenate(floats), dtype=float)
        self._R, self._t = _placements(self.HF, self.HI)
        #: measure the undecided pairs (``False``: the sphere filter alone, every undecided state to Coal)
        self.enabled = True
        self._version = -1
        self.refresh()

    @property
    def enabled(self) -> bool:
        """Whether the undecided pairs are measured here (``False``: the sphere filter alone)."""
        return bool(self.HI[7])

    @enabled.setter
    def enabled(self, on: bool) -> None:
        self.HI[7] = 1 if on else 0

    def refresh(self) -> None:
        """Read the obstacles' placements again if the checker's ``scene_version`` changed."""
        version = self.checker.scene_version
        if version == self._version:
            return
        objs = self.checker.geometry_model.geometryObjects
        for i in range(self.n_robot, len(objs)):
            M = objs[i].placement
            self._R[i] = M.rotation
            self._t[i] = M.translation
        self._version = version


def _placements(HF: np.ndarray, HI: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Views of the shapes' world placements in ``HF`` (the obstacles' rows written by :meth:`HullCheck.refresh`)."""
    n, nr = int(HI[0]), int(HI[1])
    o = 3 * n + n + 3 * n + 9 * nr + 3 * nr
    return HF[o:o + 9 * n].reshape(n, 3, 3), HF[o + 9 * n:o + 12 * n].reshape(n, 3)


@njit(inline="always")
def unpack(HF, HI):
    """Views of every segment of the exact tier's buffers (laid out by :class:`HullCheck`)."""
    n, nr, n_parts, nv, nadj, nnb, n_self = HI[0], HI[1], HI[2], HI[3], HI[4], HI[5], HI[6]
    n_slots = max(1, nr * n_parts + n_self)
    o = _HEADER
    kind = HI[o:o + n]
    o += n
    vrange = HI[o:o + 2 * n].reshape((n, 2))
    o += 2 * n
    joint = HI[o:o + nr]
    o += nr
    adjacency = HI[o:o + nadj]
    o += nadj
    neighbours = HI[o:o + nnb]
    o += nnb
    hint = HI[o:o + 2 * n_slots].reshape((n_slots, 2))
    o += 2 * n_slots
    rec = HI[o:o + n_slots + 4]
    f = 0
    size = HF[f:f + 3 * n].reshape((n, 3))
    f += 3 * n
    radius = HF[f:f + n]
    f += n
    centre = HF[f:f + 3 * n].reshape((n, 3))
    f += 3 * n
    R_local = HF[f:f + 9 * nr].reshape((nr, 3, 3))
    f += 9 * nr
    t_local = HF[f:f + 3 * nr].reshape((nr, 3))
    f += 3 * nr
    R = HF[f:f + 9 * n].reshape((n, 3, 3))
    f += 9 * n
    t = HF[f:f + 3 * n].reshape((n, 3))
    f += 3 * n
    vertices = HF[f:f + 3 * nv].reshape((nv, 3))
    f += 3 * nv
    warm = HF[f:f + 3 * n_slots].reshape((n_slots, 3))
    f += 3 * n_slots
    s = HF[f:f + 80]
    return (nr, n_parts, kind, vrange, joint, adjacency, neighbours, hint, rec, size, radius, centre, R_local, t_local,
            R, t, vertices, warm, s, HI[7])


@njit(inline="always")
def record(H, n_rec, slot, a, b):
    """Note pair ``slot`` (shapes ``a``, ``b``) for :func:`decide_recorded`; ``-1`` if GJK cannot measure it.

    Returns the new count of noted pairs.
    """
    kind, rec = H[2], H[8]
    if H[19] == 0 or kind[a] == gjk.K_NONE or kind[b] == gjk.K_NONE or n_rec >= rec.shape[0] - 4:
        return -1
    rec[n_rec] = slot
    return n_rec + 1


@njit(inline="always")
def _place(g, joint, R_local, t_local, Rj, pj, R, t):
    """World placement of robot shape ``g`` from its joint's (``Rj``, ``pj``), into ``R[g]``, ``t[g]``."""
    j = joint[g]
    for r in range(3):
        for c in range(3):
            R[g, r, c] = (Rj[j, r, 0] * R_local[g, 0, c] + Rj[j, r, 1] * R_local[g, 1, c]
                          + Rj[j, r, 2] * R_local[g, 2, c])
        t[g, r] = Rj[j, r, 0] * t_local[g, 0] + Rj[j, r, 1] * t_local[g, 1] + Rj[j, r, 2] * t_local[g, 2] + pj[j, r]


@njit(inline="always")
def decide_recorded(H, n_rec, self_pairs, margin, Rj, pj, hard):
    """The answer over the pairs noted by :func:`record`, measured on their shapes.

    ``INVALID`` if one is in contact, ``VALID`` if all are clear and ``hard`` is false (no pair left that
    GJK cannot measure), else ``UNDECIDED``.  ``self_pairs``: the sphere filter's (shape a, shape b,
    mesh-backed) rows; ``Rj``, ``pj``: the joints' world placements at the state.
    """
    (nr, n_parts, kind, vrange, joint, adjacency, neighbours, hint, rec, size, radius, centre, R_local, t_local,
     R, t, vertices, warm, s, _) = H
    W, A, B = s[0:12].reshape((4, 3)), s[12:24].reshape((4, 3)), s[24:36].reshape((4, 3))
    lam, pa_, pb_, mu = s[36:40], s[40:43], s[43:46], s[46:49]
    e, g3, b3 = s[49:58].reshape((3, 3)), s[58:67].reshape((3, 3)), s[67:70]
    wa, wb = s[70:73], s[73:76]
    idx = rec[rec.shape[0] - 4:]
    n_scene = nr * n_parts
    undecided = hard
    # the mesh-backed self pairs first (noted last): one whose hulls touch leaves the state undecided, and
    # then only a pair in contact could still decide it; within TOL_M of a zero margin that is not looked
    # for (the shapes would have to overlap by more than TOL_M: Coal decides those few)
    for sweep in range(2):
        for j in range(n_rec):
            slot = rec[n_rec - 1 - j] if sweep == 0 else rec[j]
            mesh = 0
            if slot >= n_scene:
                mesh = self_pairs[slot - n_scene, 2]
            if (mesh == 1) != (sweep == 0):
                continue
            if undecided and (mesh or margin <= TOL_M):
                continue  # nothing to learn: no pair can prove a contact here
            r = _measure(slot, n_scene, n_parts, nr, self_pairs, margin, Rj, pj, H, W, A, B, lam, pa_, pb_, idx, mu,
                         e, g3, b3, wa, wb)
            if r == INVALID:
                return INVALID
            if r == UNDECIDED:
                undecided = True
    return UNDECIDED if undecided else VALID


@njit(inline="always")
def _measure(slot, n_scene, n_parts, nr, self_pairs, margin, Rj, pj, H, W, A, B, lam, pa_, pb_, idx, mu, e, g3, b3,
             wa, wb):
    """The answer of one noted pair ``slot`` (:func:`decide_recorded`'s), measured by GJK on its shapes."""
    (_, _, kind, vrange, joint, adjacency, neighbours, hint, _, size, radius, centre, R_local, t_local, R, t, vertices,
     warm, _, _) = H
    mesh = 0
    if slot < n_scene:
        a, b = slot // n_parts, nr + slot % n_parts
        _place(a, joint, R_local, t_local, Rj, pj, R, t)
    else:
        k = slot - n_scene
        a, b, mesh = self_pairs[k, 0], self_pairs[k, 1], self_pairs[k, 2]
        _place(a, joint, R_local, t_local, Rj, pj, R, t)
        _place(b, joint, R_local, t_local, Rj, pj, R, t)
    core = gjk.core_distance(a, b, kind, vrange, size, vertices, adjacency, neighbours, centre, R, t, warm, hint,
                             slot, wa, wb, W, A, B, lam, pa_, pb_, idx, mu, e, g3, b3)
    if core < 0.0:  # touching, overlapping, or GJK did not end: Coal's
        warm[slot, 0] = warm[slot, 1] = warm[slot, 2] = 0.0
        return UNDECIDED
    dist = core - radius[a] - radius[b]
    if dist > margin + TOL_M:
        return VALID
    if dist < margin - TOL_M and mesh == 0:
        return INVALID
    return UNDECIDED
