"""The exact tier (the pairs the spheres leave undecided, measured on the shapes by GJK) answers Coal's answer.

On states along planned paths (where the arm grazes obstacles and its own links) and spread over the
joint space, on shipped scenes and MotionBenchMaker problems (Panda and UR5, whose SRDFs keep
mesh-backed self pairs), at margins 0, 1, 2 and 5 cm, with and without the self pairs: a state called
valid is free in Coal's boolean query at that margin, one called invalid is not, and the tier decides
states the spheres alone left to Coal.  Trusting the tier at a looser margin than asked is caught.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from vfplan_pin import api, build_problem, load_scenario
from vfplan_pin.io import moveit
from vfplan_pin.model import hull_check
from vfplan_pin.model import sphere_kernels as sk
from vfplan_pin.model.fast_validity import FastValidity
from vfplan_pin.model.paths import densify

REPO = Path(__file__).resolve().parent.parent
DATA = Path(os.environ.get(moveit.DATA_ENV) or REPO.parent / "shared" / "data" / "motionbenchmaker")
needs_mbm = pytest.mark.skipif(not DATA.is_dir(), reason=f"MotionBenchMaker data not found at {DATA}")
MARGINS = (0.0, 0.01, 0.02, 0.05)


def _states(problem, n: int, seed: int) -> np.ndarray:
    """Along an OMPL path (jittered by a few mrad), and uniform in the joint space."""
    r = problem.robot
    rng = np.random.default_rng(seed)
    path = densify(api.make_planner(problem, "ompl").plan(problem.start, problem.targets).path)
    along = path[rng.integers(0, len(path), n // 2)] + rng.normal(0.0, 0.003, (n // 2, r.nq))
    far = rng.uniform(r.lower, r.upper, (n - n // 2, r.nq))
    return np.clip(np.vstack([along, far]), r.lower, r.upper)


def _agree(problem, n: int, seed: int) -> tuple[int, int]:
    """Assert every proven answer is Coal's, with the tier; return (undecided without it, decided by it)."""
    chk = problem.checker
    fv = FastValidity(chk)
    Q = _states(problem, n, seed)
    without = decided = 0
    for margin in MARGINS:
        for scene_only in (False, True):
            fv.hulls.enabled = False
            alone = fv.classify_many(Q, margin, scene_only=scene_only)
            fv.hulls.enabled = True
            st = fv.classify_many(Q, margin, scene_only=scene_only)
            assert np.all(st[alone != sk.UNDECIDED] == alone[alone != sk.UNDECIDED])  # the spheres' proofs stay
            for i in np.flatnonzero(alone == sk.UNDECIDED):
                coal = chk.in_collision(Q[i], margin, scene_only)
                where = f"at {margin} m, scene only {scene_only}: {Q[i].tolist()}"
                assert st[i] != sk.VALID or not coal, f"called free, Coal finds a contact {where}"
                assert st[i] != sk.INVALID or coal, f"called in contact, Coal finds none {where}"
                without += 1
                decided += st[i] != sk.UNDECIDED
    return without, decided


def test_answers_are_the_sphere_kernels():
    assert (hull_check.VALID, hull_check.INVALID, hull_check.UNDECIDED) == (sk.VALID, sk.INVALID, sk.UNDECIDED)


@pytest.mark.parametrize("scenario", ["panda_box", "ur5_box"])
def test_shipped_scenes_agree_with_coal(scenario):
    without, decided = _agree(build_problem(load_scenario(REPO / "scenarios" / f"{scenario}.yaml")), 600, 1)
    assert without > 100 and decided > 0.3 * without


@needs_mbm
@pytest.mark.parametrize("robot, family, index", [("panda", "bookshelf_small", 1), ("panda", "cage", 2),
                                                  ("ur5", "box", 3), ("ur5", "table_pick", 1)])
def test_mbm_states_agree_with_coal(robot, family, index):
    from vfplan_pin.bench.mbm.problems import load_mbm_problem

    without, decided = _agree(load_mbm_problem(robot, family, index, str(DATA))[0], 600, 2)
    assert without > 100 and decided > 0.1 * without


def test_a_looser_margin_is_caught():
    """Answering at 1 mm less than asked calls free some states Coal finds within the margin (the test can fail)."""
    problem = build_problem(load_scenario(REPO / "scenarios" / "panda_box.yaml"))
    fv = FastValidity(problem.checker)
    Q = _states(problem, 1500, 3)
    margin = 0.01
    st = fv.classify_many(Q, margin - 0.001)
    wrong = sum(problem.checker.in_collision(q, margin) for q in Q[st == sk.VALID])
    assert wrong > 0
