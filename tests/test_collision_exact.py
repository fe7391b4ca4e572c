"""The boolean collision queries are exact: a deep penetration Coal's contact-free ``collide`` misses is found.

Coal 3.0.3's boolean ``collide`` without contacts keeps GJK's remaining distance when GJK stops within
its tolerance of the origin (``Collision``); that distance can be positive for shapes deep in each
other, and at margin 0 the pair is then called free.  On the MotionBenchMaker UR5
(``table_under_pick`` problem 2) at :data:`Q_MISSED` the convex hull of
``robotiq_85_left_finger_tip_link`` is 7.76 mm deep in the table's box, and such a query said free.
"""

from __future__ import annotations

import os
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest

from vfplan_pin.io import moveit
from vfplan_pin.model import sphere_kernels as sk

REPO = Path(__file__).resolve().parent.parent
DATA = Path(os.environ.get(moveit.DATA_ENV) or REPO.parent / "shared" / "data" / "motionbenchmaker")
needs_mbm = pytest.mark.skipif(not DATA.is_dir(), reason=f"MotionBenchMaker data not found at {DATA}")

#: The UR5 configuration [rad] where the contact-free boolean query missed a 7.76 mm penetration.
Q_MISSED = np.array([-1.38906, 1.05910, -2.46634, -2.12087, -1.11480, 1.56852])


@pytest.fixture(scope="module")
def ur5_table():
    from vfplan_pin.bench.mbm import load_mbm_problem

    problem, _goal, validity, chk = load_mbm_problem("ur5", "table_under_pick", 2)
    assert validity["valid"]
    return problem, chk


def _pair(chk, link: str, obstacle: str) -> int:
    return next(k for k, names in enumerate(chk._pair_names) if names == (link, obstacle))


@needs_mbm
def test_the_missed_penetration_is_a_collision(ur5_table):
    _, chk = ur5_table
    c = chk.clearance(Q_MISSED)
    assert (c.link, c.obstacle) == ("robotiq_85_left_finger_tip_link", "table_top")
    assert c.distance == pytest.approx(-7.7565e-3, abs=1e-6)
    assert chk.in_collision(Q_MISSED)
    assert chk.in_collision(Q_MISSED, scene_only=True)
    assert chk.in_collision(Q_MISSED, margin=1e-7)  # a margin within GJK's tolerance asks for contacts too
    assert chk.in_collision(Q_MISSED, margin=0.01)
    # a motion that ends there touches
    q0 = Q_MISSED + np.array([0.0, -0.3, 0.0, 0.0, 0.0, 0.0])
    assert chk.segment_in_collision(q0, Q_MISSED)


@needs_mbm
def test_the_pair_alone_with_our_requests(ur5_table):
    """The pair (a Convex and a Box) through the request our checker sets: a collision."""
    from vfplan_pin.model.collision import _set_boolean_request

    _, chk = ur5_table
    k = _pair(chk, "robotiq_85_left_finger_tip_link", "table_top")
    gm, gd = chk.geometry_model, chk.geometry_data
    pin.updateGeometryPlacements(chk.robot.model, chk.data, gm, gd, Q_MISSED)
    cp = gm.collisionPairs[k]
    a, b = gm.geometryObjects[cp.first].geometry, gm.geometryObjects[cp.second].geometry
    assert isinstance(a, coal.ConvexBase) and isinstance(b, coal.Box)
    Ma, Mb = gd.oMg[cp.first], gd.oMg[cp.second]
    ta, tb = coal.Transform3s(Ma.rotation, Ma.translation), coal.Transform3s(Mb.rotation, Mb.translation)
    req = _set_boolean_request(coal.CollisionRequest(), 0.0)
    assert req.security_margin == req.gjk_tolerance and not req.enable_contact
    res = coal.CollisionResult()
    assert coal.collide(a, ta, b, tb, req, res) == 1
    # Coal's own signed distance of the pair agrees: deep in
    dreq = coal.DistanceRequest()
    dreq.enable_signed_distance = True
    assert coal.distance(a, ta, b, tb, dreq, coal.DistanceResult()) == pytest.approx(-7.7565e-3, abs=1e-6)
    # a larger margin is kept as it is
    assert _set_boolean_request(coal.CollisionRequest(), 0.01).security_margin == 0.01


@needs_mbm
def test_boolean_answers_match_the_signed_distance_nearby(ur5_table):
    """Around the missed state: in collision exactly where Coal's signed distance is not positive."""
    _, chk = ur5_table
    rng = np.random.default_rng(24)
    Q = Q_MISSED + rng.uniform(-0.08, 0.08, (300, 6))
    n_hit = 0
    for q in Q:
        d = chk.clearance(q).distance
        if abs(d) < 1e-5:  # within Coal's tolerances of touching: either answer is Coal's
            continue
        hit = chk.in_collision(q)
        assert hit == (d < 0.0), f"in_collision {hit}, signed distance {d * 1e3:.3f} mm at q = {q.tolist()}"
        n_hit += hit
    assert 0 < n_hit < len(Q)  # both answers occur, so the comparison means something


@needs_mbm
def test_the_sphere_filter_agrees_at_the_missed_state(ur5_table):
    from vfplan_pin.model.fast_validity import fast_validity

    _, chk = ur5_table
    fv = fast_validity(chk)
    assert fv.classify(Q_MISSED, 0.0) in (sk.INVALID, sk.UNDECIDED)
    assert fv.in_collision(Q_MISSED)
