"""Joint-space goals (``targets: [{configuration: [...]}]``): the VF rule near the end, and validation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from vfplan_pin import ScenarioError, Status, build_problem, parse_scenario, plan

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def panda_goal():
    """A collision-free configuration of the Panda round the pillar: where its position plan ended.

    Then another posture of the same region, clear of the field (38.7 mm from the pillar): a goal posture
    inside some link's D_max is held off by the field and cannot be reached to 0.02 rad (the first offset
    tried, +0.3 rad on joint 5, put link 5 at Cx = 1.20 there after the head-on correction of eq (13)).
    """
    res = plan(REPO / "scenarios" / "panda_box.yaml")
    assert res.success
    return res.path[-1] + np.array([0.0, 0.0, 0.0, 0.0, -0.3, -0.2, 0.4])


def _joint_goal_scenario(q_goal, method="vf"):
    data = yaml.safe_load((REPO / "scenarios" / "panda_box.yaml").read_text())
    data["targets"] = [{"configuration": [float(x) for x in q_goal], "tolerance": 0.01, "joint_tolerance": 0.02}]
    data["planner"]["method"] = method
    return parse_scenario(data)


@pytest.mark.parametrize("method", ["vf", "hybrid"])
def test_joint_goal_is_reached_in_posture(panda_goal, method):
    sc = _joint_goal_scenario(panda_goal, method)
    pb = build_problem(sc)
    assert pb.targets[0].configuration is not None
    np.testing.assert_allclose(pb.targets[0].position, pb.robot.ee_position(panda_goal), atol=1e-12)
    res = plan(pb)
    assert res.status is Status.REACHED and res.success
    assert np.max(np.abs(res.path[-1] - panda_goal)) <= 0.02
    assert np.linalg.norm(res.ee_path[-1] - np.asarray(pb.targets[0].position)) <= 0.01


def test_joint_goal_validation(panda_goal):
    data = yaml.safe_load((REPO / "scenarios" / "panda_box.yaml").read_text())
    data["targets"] = [{"configuration": [0.0] * 5}]
    with pytest.raises(ScenarioError, match=r"targets\[0\]\.configuration.*7 joint values"):
        build_problem(parse_scenario(data))
    data["targets"] = [{"configuration": [0.0, 0, 0, 0.5, 0, 0, 0]}]  # panda_joint4 must be negative
    with pytest.raises(ScenarioError, match=r"targets\[0\]\.configuration\[3\].*panda_joint4"):
        build_problem(parse_scenario(data))
    data["targets"] = [{"configuration": [0.0] * 7, "position": [0.3, 0, 0.3]}]
    with pytest.raises(ScenarioError, match="no position with a configuration"):
        parse_scenario(data)
