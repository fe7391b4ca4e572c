"""The dampers' filters (issue 23): pair levers and sphere bounds are bounds, and they change no row."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from vfplan_pin.bench.dynamic import make_family
from vfplan_pin.config import OnlineOptions
from vfplan_pin.engine.safety import DamperParams, SafetyParams
from vfplan_pin.engine.safety import layer as layer_module
from vfplan_pin.engine.safety.base import geometry_levers
from vfplan_pin.engine.safety.dampers import ObstacleDamper, SelfDamper, _PairDamper
from vfplan_pin.engine.safety.sphere_bounds import SphereBounds, _spheres_box, _spheres_spheres
from vfplan_pin.io.scenario import build_problem, parse_scenario
from vfplan_pin.methods.online import run_online

BENCH = {"name": "bench", "type": "box", "size": [1.2, 1.2, 0.05], "position": [0, 0, -0.025]}
POST = {"name": "post", "type": "box", "size": [0.1, 0.1, 0.5], "position": [0.45, -0.3, 0.25]}
STARTS = {"panda": [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785], "ur5": [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]}


@pytest.fixture(scope="module", params=["panda", "ur5"])
def scene(request):
    spec = {"name": "bounds", "robot": request.param, "start": STARTS[request.param], "obstacles": [BENCH, POST],
            "targets": [{"position": [0.4, 0.0, 0.3]}]}
    pb = build_problem(parse_scenario(spec, source="<test>"))
    wide = DamperParams(di=0.3, ds=0.0)
    return pb, ObstacleDamper(pb.robot, pb.obstacles, wide, allowed_contacts=pb.scenario.allowed_contacts), \
        SelfDamper(pb.robot, wide)


def _distances(member: _PairDamper, model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    pin.forwardKinematics(model, data, q)
    pin.updateGeometryPlacements(model, data, member.geometry_model, member.geometry_data)
    return np.array([pin.computeDistance(member.geometry_model, member.geometry_data, k).min_distance
                     for k in range(member.n_pairs)])


def test_geometry_levers_reach_the_far_side_of_each_box():
    """Each geometry's lever is at least its local box's centre, placed, plus the box's radius (the UR5's
    upper arm: its box is centred 0.21 m along it, which the lever once left out)."""
    from vfplan_pin.io.robot_file import load_robot

    for name in ("panda", "ur5"):
        r = load_robot(name)
        levers = geometry_levers(r)
        for k, g in enumerate(r.collision_model.geometryObjects):
            if int(g.parentJoint) == 0:
                continue
            g.geometry.computeLocalAABB()
            far = np.linalg.norm(g.placement.act(np.asarray(g.geometry.aabb_center))) + g.geometry.aabb_radius
            assert levers[k] >= far - 1e-12


def test_pair_levers_bound_each_joints_rate_of_coals_distance(scene):
    """|d distance / d q_i| (central differences of Coal's distance) is within the pair's lever of joint i."""
    pb, obstacles, self_pairs = scene
    model = pb.robot.model
    data = model.createData()
    rng = np.random.default_rng(5)
    h = 1e-3
    checked = 0
    for _ in range(6):
        q = np.asarray(STARTS[pb.robot.name]) + rng.normal(size=model.nq) * 0.4
        for member in (obstacles, self_pairs):
            for i in range(model.nv):
                e = np.zeros(model.nv)
                e[i] = h
                rate = (_distances(member, model, data, q + e) - _distances(member, model, data, q - e)) / (2 * h)
                assert np.all(np.abs(rate) <= member._lever[:, i] + 2e-3), (member.name, i)
                checked += int(np.count_nonzero(rate))
    assert checked > 100  # the bound was tested where the distance does move


def test_sphere_bounds_clear_only_pairs_beyond_their_reach(scene):
    """A pair the spheres clear at reach r (their bound >= r: self pairs on the hulls, obstacle parts by their
    world boxes) is at least r away by Coal's distance, and its bound is below that distance; most pairs well
    beyond r are cleared."""
    pb, obstacles, self_pairs = scene
    model = pb.robot.model
    data = model.createData()
    sb = SphereBounds(pb.robot)
    assert sb.supported and len(sb.radii) > 0
    rng = np.random.default_rng(8)
    far, far_cleared = 0, 0
    for _ in range(20):
        q = np.asarray(STARTS[pb.robot.name]) + rng.normal(size=model.nq) * 0.6
        sb.update(q)
        for member in (obstacles, self_pairs):
            d = _distances(member, model, data, q)
            for k in range(member.n_pairs):
                a = int(member._geom_a[k])
                a0, a1 = sb.coarse[a]
                b = int(member._geom_b[k])
                for reach in (0.05, 0.15, 0.3):
                    if b >= 0:
                        lb = _spheres_spheres(a0, a1, sb.coarse[b, 0], sb.coarse[b, 1], sb.children, sb.centres,
                                              sb.radii, reach)
                    else:
                        p = int(member._box_part[k])
                        lb = _spheres_box(a0, a1, sb.children, sb.centres, sb.radii, member._box_lo[p],
                                          member._box_hi[p], reach)
                    if lb >= reach:
                        assert lb <= d[k] + 1e-9, (member.name, k, reach)
                    if d[k] >= reach + 0.03:
                        far += 1
                        far_cleared += lb >= reach
    assert far > 100 and far_cleared >= 0.8 * far


def test_the_filters_change_no_row_and_measure_fewer_pairs(monkeypatch):
    """An online crossing run: every pair measured every cycle, against the temporal and sphere filters: the same
    commands bit for bit, with fewer Coal queries."""
    built = []
    init = layer_module.SafetyLayer.__init__

    def keep(self, *a, **k):
        init(self, *a, **k)
        built.append(self)

    monkeypatch.setattr(layer_module.SafetyLayer, "__init__", keep)
    pb = make_family("ready-crossing", "panda", 1, 0)[0].problem()
    runs = {}
    for exhaustive in (True, False):
        monkeypatch.setattr(_PairDamper, "exhaustive", exhaustive)
        r = run_online(pb, OnlineOptions(rate_hz=250, duration_s=3.0, check_rate_hz=1000))
        dampers = [m for m in built[-1].members if isinstance(m, _PairDamper)]
        runs[exhaustive] = (r.q.copy(), sum(m.candidates - m.sphere_cleared for m in dampers),
                            sum(m.sphere_cleared for m in dampers), sum(m.rows for m in dampers))
    assert np.array_equal(runs[True][0], runs[False][0])
    assert runs[True][3] == runs[False][3] > 0
    assert runs[False][2] > 0  # the spheres cleared pairs the temporal bound left
    assert runs[False][1] < 0.5 * runs[True][1]


def test_safety_params_still_build_without_spheres():
    """A cycle without the sphere bounds (``sphere_bounds=False``) gives the same rows."""
    from vfplan_pin.adapters.qp import make_qp_solver
    from vfplan_pin.adapters.timing import TimingLimits
    from vfplan_pin.engine.safety import SafetyCycle, build_safety_layer

    spec = {"name": "bounds", "robot": "ur5", "start": STARTS["ur5"], "obstacles": [BENCH, POST],
            "targets": [{"position": [0.4, 0.0, 0.3]}]}
    pb = build_problem(parse_scenario(spec, source="<test>"))
    lim = TimingLimits.for_robot(pb.robot)
    measured = []
    for spheres in (True, False):
        cyc = SafetyCycle(pb.robot, np.array(lim.velocity), np.array(lim.acceleration), np.array(lim.jerk), 0.004,
                          sphere_bounds=spheres)
        assert (cyc.spheres is not None) == spheres
        layer = build_safety_layer(pb.robot, pb.obstacles, make_qp_solver("daqp", 6),
                                   velocity_limit=np.array(lim.velocity), acceleration_limit=np.array(lim.acceleration),
                                   jerk_limit=np.array(lim.jerk), period_s=0.004, params=SafetyParams(), cycle=cyc)
        q = np.array(STARTS["ur5"]) + np.array([0.0, 0.9, -0.5, 0.0, 0.0, 0.0])  # the upper arm near the post's side
        layer.update(q, np.full(6, 0.8), np.zeros(6), 0.0)
        c = layer.build()
        dampers = [m for m in layer.members if isinstance(m, _PairDamper)]
        pairs = {(m.name, int(m._which[r])): float(m._d[r]) for m in dampers for r in range(m._m)}
        measured.append((c, pairs, sum(m.convex_queries for m in dampers)))
    # with the spheres (the compiled kinematics) the convex pairs are measured by GJK (model/gjk.py), without
    # them by Coal: the same pairs in reach, at the same distances to GJK's tolerance, and as many rows (a
    # row's witness points, and so its G, may differ where the nearest features are parallel faces)
    (c0, p0, n_convex), (c1, p1, n_coal_only) = measured
    assert n_convex > 0 and n_coal_only == 0
    assert p0.keys() == p1.keys() and len(p0) > 0
    for k in p0:
        assert abs(p0[k] - p1[k]) < 1e-6, k
    assert c0.G.shape == c1.G.shape
