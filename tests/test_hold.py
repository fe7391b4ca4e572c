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
