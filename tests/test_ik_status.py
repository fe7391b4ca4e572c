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


def test_ik_through_the_sphere_filter_gives_the_same_solutions():
    """Where the checker has the robot's spheres, IK's collision test goes through them: the same answers."""
    from pathlib import Path

    import numpy as np

    from vfplan_pin import build_problem, load_scenario
    from vfplan_pin.model.collision import CollisionChecker
    from vfplan_pin.model.fast_validity import fast_validity

    pb = build_problem(load_scenario(Path(__file__).resolve().parent.parent / "scenarios" / "ur5_box.yaml"))
    target = pb.targets[0].position
    runs = []
    for with_spheres in (False, True):
        chk = CollisionChecker(pb.robot, pb.obstacles)
        fv = fast_validity(chk) if with_spheres else None
        res = solve_ik(pb.robot, target, chk, seed=3, n_solutions=4, restarts=60, margin=0.01)
        runs.append(res)
        if fv is not None:
            assert fv.states > 0  # the filter was asked
    a, b = runs
    assert a.status == b.status and a.n_converged == b.n_converged and a.n_in_collision == b.n_in_collision
    assert len(a.solutions) == len(b.solutions) > 0
    assert all(np.array_equal(x, y) for x, y in zip(a.solutions, b.solutions, strict=True))
    assert a.clearances_m == b.clearances_m
