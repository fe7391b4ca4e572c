"""IK outcomes are an enum of their own (:class:`~vfplan_pin.model.ik.IKStatus`), read like the planner's Status."""

from __future__ import annotations

import json

import pytest

from vfplan_pin import ConfigError, load_robot
from vfplan_pin.engine.result import Status
from vfplan_pin.model.ik import IK_STATUSES, IKStatus, solve_ik


@pytest.fixture(scope="module")
def ur5():
    return load_robot("ur5")


def test_ik_status_is_an_enum_that_reads_as_its_value(ur5):
    ok = solve_ik(ur5, (0.4, 0.1, 0.4), seed=1)
    far = solve_ik(ur5, (3.0, 0.0, 0.5))
    assert ok.status is IKStatus.OK and ok.ok and ok.status == "ok"
    assert far.status is IKStatus.UNREACHABLE and not far.ok and far.status == "unreachable"
    assert str(far.status) == "unreachable" and f"{far.status}" == "unreachable"
    assert json.dumps({"status": far.status}) == '{"status": "unreachable"}'
    assert IK_STATUSES == ("ok", "unreachable", "no_collision_free")
    # like the planner's Status: a str enum printed as its value
    assert isinstance(Status.REACHED, str) and str(Status.REACHED) == "reached"


@pytest.mark.parametrize(("kwargs", "key"), [
    ({"target": (float("nan"), 0.0, 0.4)}, "solve_ik.target"),
    ({"target": (0.4, 0.1)}, "solve_ik.target"),
    ({"tol": 0.0}, "solve_ik.tol"),
    ({"restarts": 0}, "solve_ik.restarts"),
    ({"q_init": [0.0] * 5}, "solve_ik.q_init"),
])
def test_bad_ik_arguments_are_config_errors_naming_them(ur5, kwargs, key):
    args = {"target": (0.4, 0.1, 0.4), **kwargs}
    target = args.pop("target")
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        solve_ik(ur5, target, **args)
