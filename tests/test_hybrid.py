"""The hybrid method (OMPL intermediate goals + the VF layer) and the ompl baseline."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from vfplan_pin import CollisionChecker, Status, build_problem, load_scenario, make_planner, parse_scenario, plan
from vfplan_pin.adapters.ompl import densify
from vfplan_pin.cli.main import main
from vfplan_pin.engine.loop import RunOutcome
from vfplan_pin.methods.hybrid import HybridPlanner, cut_waypoints

REPO = Path(__file__).resolve().parent.parent
SCENARIOS = REPO / "scenarios"


def _method(sc, method, **hybrid):
    hyb = dataclasses.replace(sc.planner.hybrid, **hybrid)
    return dataclasses.replace(sc, planner=sc.planner.replace(method=method, hybrid=hyb))


def _dense_clear(pb, path) -> float:
    chk = CollisionChecker(pb.robot, pb.obstacles, pb.scenario.allowed_contacts)
    return float(np.min(chk.path_clearance(densify(path))))


@pytest.fixture(scope="module")
def unseeded():
    return load_scenario(SCENARIOS / "paper_task2_unseeded.yaml")


def test_vf_alone_stalls_on_task2_unseeded(unseeded):
    """The paper: without its hand-placed intermediate goal, the local method gets stuck."""
    res = plan(unseeded)
    assert res.status is Status.STALLED and not res.success


def test_hybrid_solves_task2_unseeded(unseeded):
    pb = build_problem(_method(unseeded, "hybrid"))
    pl = make_planner(pb)
    res = pl.plan(pb.start, pb.targets)
    assert res.status is Status.REACHED and res.success and res.targets_reached == 2
    assert _dense_clear(pb, res.path) > 0.0  # independent dense re-check between steps
    assert pl.info["intermediate_goals"] > 0 and pl.info["ompl_time_s"] > 0
    assert res.method == "hybrid"
    # target_steps are the real targets only, in order, each reached there
    assert len(res.target_steps) == 2 and res.target_steps == sorted(res.target_steps)
    for k, t in zip(res.target_steps, pb.targets):
        assert np.linalg.norm(res.ee_path[k] - np.asarray(t.position)) <= t.tolerance


def test_hybrid_is_deterministic(unseeded):
    pb = build_problem(_method(unseeded, "hybrid"))
    a = make_planner(pb).plan(pb.start, pb.targets)
    b = make_planner(pb).plan(pb.start, pb.targets)
    np.testing.assert_array_equal(a.path, b.path)


TRAP = {
    "name": "trap", "robot": "ur5", "start": [0, -1.5708, 1.5708, -1.5708, -1.5708, 0],
    "obstacles": [{"name": "bench", "type": "box", "size": [1.2, 1.2, 0.05], "position": [0, 0, -0.025]},
                  {"name": "wall", "type": "box", "size": [0.6, 0.04, 0.3], "position": [0.4, -0.15, 0.15]}],
    "targets": [{"position": [0.4, -0.35, 0.15]}],
    "allowed_contacts": [["base_link", "bench"]],
}


def test_a_wall_that_defeats_vf_is_solved_by_hybrid():
    """A wall across the way: vf runs the UR5's wrist into it; hybrid goes round (Task 2 unseeded is the stall trap)."""
    sc = parse_scenario(TRAP)
    assert not plan(sc).success
    pb = build_problem(_method(sc, "hybrid"))
    res = make_planner(pb).plan(pb.start, pb.targets)
    assert res.success and _dense_clear(pb, res.path) > 0.0


def test_stall_then_replan(monkeypatch):
    """When the VF layer stalls, OMPL plans again from where it stopped, and the run goes on."""
    sc = load_scenario(SCENARIOS / "ur5_box.yaml")
    pb = build_problem(_method(sc, "hybrid"))
    pl: HybridPlanner = make_planner(pb)
    real = pl.vf.run
    calls = []

    def stall_first(q, targets, rests=None, trace=None, keep_colliding_step=True):
        before = 0 if trace is None else trace.steps
        out, ref, trace = real(q, targets, rests, trace, keep_colliding_step)
        calls.append(np.array(q))
        if len(calls) == 1:  # pretend the first drive got stuck half-way
            trace.truncate(before + max(1, out.steps // 2))
            stuck = RunOutcome(status=Status.STALLED, q=trace.path[-1].copy(), v=np.zeros_like(q),
                               steps=trace.steps - before)
            return stuck, ref, trace
        return out, ref, trace

    monkeypatch.setattr(pl.vf, "run", stall_first)
    res = pl.plan(pb.start, pb.targets)
    assert res.success
    assert pl.info["replans"] == 1 and len(calls) == 2
    assert not np.allclose(calls[1], calls[0])  # the replan started where the first drive stopped
    assert any(np.allclose(calls[1], q) for q in res.path)  # ... which is on the returned path


def test_ompl_method_is_the_global_path_alone():
    sc = load_scenario(SCENARIOS / "paper_task1.yaml")
    pb = build_problem(_method(sc, "ompl"))
    pl = make_planner(pb)
    res = pl.plan(pb.start, pb.targets)
    assert res.method == "ompl" and res.success
    steps = np.linalg.norm(np.diff(res.path, axis=0), axis=1)
    assert steps.max() <= 0.01 + 1e-9  # densified at the resolution it was checked at
    assert res.final_error_m <= 0.005


def test_cut_waypoints_by_hand():
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])  # length 2
    w = cut_waypoints(path, 0.5)
    np.testing.assert_allclose(w, [[0.5, 0], [1, 0], [1, 0.5], [1, 1]])
    np.testing.assert_allclose(cut_waypoints(path, 5.0), [[1, 1]])


def test_cli_hybrid_metrics_and_compare(tmp_path, capsys):
    out = tmp_path / "h"
    assert main(["plan", str(SCENARIOS / "ur5_box.yaml"), "--method", "hybrid", "--out", str(out), "--quiet"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    for k in ("global_planner", "ompl_time_s", "replans", "intermediate_goals"):
        assert k in m
    assert m["global_planner"] == "RRTConnect" and m["method"] == "hybrid"
    rc = main(["compare", str(SCENARIOS / "ur5_box.yaml"), "--methods", "vf,hybrid,ompl", "--out", str(tmp_path / "c")])
    assert rc == 0
    table = json.loads((tmp_path / "c" / "compare.json").read_text())
    assert list(table) == ["vf", "hybrid", "ompl"]
    assert "ompl" in capsys.readouterr().out


def test_global_planner_by_name(tmp_path):
    sc = load_scenario(SCENARIOS / "panda_box.yaml")
    res = plan(_method(sc, "hybrid", global_planner="RRT"))
    assert res.success
    with pytest.raises(ValueError, match="LBKPIECE1"):
        plan(_method(sc, "hybrid", global_planner="LBKPIECE1"))
