"""Holding the goal online: eq (2)'s near-constant pull chatters about the target; the capture radius settles it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vfplan_pin.config import PROFILES, AttractionParams, OnlineOptions, PlannerConfig
from vfplan_pin.forces.eq01_04_attraction import attraction_magnitude
from vfplan_pin.io.scenario import build_problem, parse_scenario
from vfplan_pin.methods.online import run_online


def test_capture_radius_scales_the_pull_linearly():
    paper = AttractionParams()
    cap = AttractionParams(capture_radius_m=0.02)
    for s in (0.0, 0.001, 0.01, 0.0199):
        assert attraction_magnitude(s, cap) == pytest.approx(attraction_magnitude(s, paper) * s / 0.02)
    for s in (0.02, 0.05, 1.0):
        assert attraction_magnitude(s, cap) == attraction_magnitude(s, paper)
    assert attraction_magnitude(0.01, paper) > 0.99 * paper.k_att  # eq (2): all but constant off the target


#: The UR5 from its ready pose to a point 0.35 m away, the bench only: nothing disturbs the hold.
SCENE = {
    "name": "hold", "robot": "ur5", "start": [0, -1.5708, 1.5708, -1.5708, -1.5708, 0],
    "obstacles": [{"name": "bench", "type": "box", "size": [1.2, 1.2, 0.05], "position": [0, 0, -0.025]}],
    "targets": [{"position": [0.45, -0.35, 0.30], "tolerance": 0.005}],
    "allowed_contacts": [["base_link", "bench"]],
}


def _hold_error(capture: float) -> tuple[float, float]:
    pb = build_problem(parse_scenario(SCENE, source="<hold>"))
    base = PlannerConfig()
    cfg = base.replace(field=dataclasses.replace(base.field, k_f=300.0),
                       attraction=dataclasses.replace(base.attraction, k_att=100.0, capture_radius_m=capture))
    r = run_online(pb, OnlineOptions(duration_s=12.0, profile="paper", time_scale=4.0), config=cfg)
    err = np.array([np.linalg.norm(pb.robot.ee_position(q) - np.asarray(SCENE["targets"][0]["position"]))
                    for q in r.q])
    late = r.times >= 8.0
    return float(err[late].max()), float(err.min())


def test_the_capture_radius_holds_the_goal_where_eq2_chatters():
    chatter, reached = _hold_error(0.0)
    assert reached <= 0.005 < chatter  # eq (2) alone: it gets there, then swings out of the tolerance
    held, _ = _hold_error(PROFILES["online"]["planner"]["attraction.capture_radius_m"])  # the online profile's
    assert held <= 0.005


def test_capture_damping_is_minus_c_v_inside_the_radius_only_and_capped():
    from vfplan_pin.forces.eq01_04_attraction import _attractive_force

    params = AttractionParams(k_att=100.0, capture_radius_m=0.005, capture_damping_n_s_m=300.0)
    plain = dataclasses.replace(params, capture_damping_n_s_m=0.0)
    target = np.array([0.4, 0.0, 0.3])
    v = np.array([0.01, -0.02, 0.005])
    inside = target + np.array([0.002, 0.0, 0.0])
    assert np.allclose(_attractive_force(target, inside, params, v),
                       _attractive_force(target, inside, plain, v) - 300.0 * v)
    outside = target + np.array([0.02, 0.0, 0.0])  # beyond the radius: eq (2) alone
    assert np.array_equal(_attractive_force(target, outside, params, v), _attractive_force(target, outside, plain))
    fast = np.array([3.0, 0.0, 0.0])  # 900 N of damping asked: capped at K_att
    d = _attractive_force(target, inside, params, fast) - _attractive_force(target, inside, plain)
    assert np.linalg.norm(d) == pytest.approx(100.0) and d[0] < 0
    assert np.allclose(_attractive_force(target, target, params, v), -300.0 * v)  # at the target: damping only


#: The UR5 from its ready pose (the dynamic benchmark's) to a high target, the bench only: with the
#: capture radius alone it rings about the goal behind Ruckig's lag (ready-crossing UR5 #10, whose box
#: has gone by 2 s in); the capture damping settles it.
RING = {
    "name": "ring", "robot": "ur5", "start": [0, -1.5707963267948966, 1.5707963267948966, 0, 1.5707963267948966, 0],
    "obstacles": [{"name": "bench", "type": "box", "size": [1.2, 1.2, 0.05], "position": [0, 0, -0.025]}],
    "targets": [{"position": [0.25552474345050125, -0.21839958543290425, 0.9232209438991112], "tolerance": 0.005}],
}


def _ring_error(damping: float) -> float:
    pb = build_problem(parse_scenario(RING, source="<ring>"))
    prof = PROFILES["online"]["planner"]
    base = PlannerConfig()
    cfg = base.replace(field=dataclasses.replace(base.field, k_f=prof["field.k_f"]),
                       attraction=dataclasses.replace(base.attraction, k_att=prof["attraction.k_att"],
                                                      capture_radius_m=prof["attraction.capture_radius_m"],
                                                      capture_damping_n_s_m=damping,
                                                      capture_damping_radius_m=prof["attraction.capture_damping_radius_m"]))
    r = run_online(pb, OnlineOptions(duration_s=18.0), config=cfg)
    err = np.array([np.linalg.norm(pb.robot.ee_position(q) - np.asarray(RING["targets"][0]["position"]))
                    for q in r.q])
    assert err.min() <= 0.005  # reached either way
    return float(err[r.times >= 14.0].max())


def test_the_capture_damping_settles_what_the_radius_alone_rings():
    assert _ring_error(0.0) > 0.005  # the linear well alone: the swing grows out of the tolerance
    assert _ring_error(PROFILES["online"]["planner"]["attraction.capture_damping_n_s_m"]) <= 0.002


def test_the_damping_acts_within_its_own_radius_when_wider():
    from vfplan_pin.forces.eq01_04_attraction import _attractive_force, damping_radius

    params = AttractionParams(k_att=100.0, capture_radius_m=0.005, capture_damping_n_s_m=300.0,
                              capture_damping_radius_m=0.025)
    assert damping_radius(params) == 0.025
    assert damping_radius(dataclasses.replace(params, capture_damping_radius_m=0.0)) == 0.005  # 0: the well's
    plain = dataclasses.replace(params, capture_damping_n_s_m=0.0)
    target, v = np.zeros(3), np.array([0.0, 0.1, 0.0])
    for s, damped in ((0.004, True), (0.02, True), (0.03, False)):
        p = np.array([s, 0.0, 0.0])
        d = _attractive_force(target, p, params, v) - _attractive_force(target, p, plain, v)
        np.testing.assert_allclose(d, -300.0 * v if damped else np.zeros(3))
