"""A small seeded sample of the soak (`python -m benchmarks soak` runs the long one)."""

from __future__ import annotations

import numpy as np
import pytest

from vfplan_pin.bench.soak import random_problem, soak, soak_one


def test_soak_sample_has_no_violations():
    out = soak(per_robot=2)
    assert out["runs"] == 3 * 4 * 2
    assert out["violations"] == []
    assert set(out["status_counts"]) == {f"{r}/{m}" for r in ("denso_vs6556", "ur5", "panda")
                                         for m in ("vf", "vf-exact", "hybrid", "ompl")}


def test_random_problems_are_seeded():
    a, b = random_problem("ur5", 5), random_problem("ur5", 5)
    np.testing.assert_array_equal(a.start, b.start)
    assert a.targets == b.targets
    assert [o.spec for o in a.obstacles] == [o.spec for o in b.obstacles]
    assert not np.array_equal(random_problem("ur5", 6).start, a.start)


def test_a_false_collision_free_claim_is_caught(monkeypatch):
    """The soak's own check must be able to fail: a planner that lies is reported."""
    from vfplan_pin.engine.result import PlanResult

    monkeypatch.setattr(PlanResult, "collision_free", property(lambda self: True))
    pb = random_problem("denso_vs6556", 0)
    # a path straight through the first box: the dense re-check must flag it
    box = pb.obstacles[1].placements[0].translation
    from vfplan_pin.model import ik

    sol = ik.solve_ik(pb.robot, box, None, seed=0)
    if not sol.ok:
        pytest.skip("the box centre is out of reach for this draw")
    import vfplan_pin.bench.soak as soak_mod

    real = soak_mod.make_planner

    class Liar:
        def __init__(self, problem):
            self.inner = real(problem)

        def plan(self, start, targets):
            res = self.inner.plan(start, targets)
            res.path = np.array([start, sol.q])
            res.ee_path = np.array([res.ee_path[0], res.ee_path[-1]])
            return res

    monkeypatch.setattr(soak_mod, "make_planner", Liar)
    r = soak_one("denso_vs6556", 0, "vf")
    assert any("dense re-check collides" in v for v in r["violations"])
