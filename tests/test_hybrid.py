"""The hybrid method (OMPL's certified path + the VF layer's elastic band) and the ompl baseline."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from vfplan_pin import CollisionChecker, Status, build_problem, load_scenario, make_planner, parse_scenario, plan
from vfplan_pin.adapters.ompl import densify
from vfplan_pin.cli.main import main
from vfplan_pin.engine.band import refine_band
from vfplan_pin.methods.hybrid import HybridPlanner
from vfplan_pin.model.paths import certify_path, path_length, summed_squared_jerk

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
    assert res.info.ompl_time_s > 0 and res.info.ompl_solves >= 2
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


def test_a_failed_global_plan_is_tried_again(monkeypatch):
    """When the first global plan finds nothing, hybrid plans again with a new seed (ompl does not)."""
    from vfplan_pin.adapters import ompl as vo

    sc = load_scenario(SCENARIOS / "ur5_box.yaml")
    pb = build_problem(_method(sc, "hybrid"))
    pl: HybridPlanner = make_planner(pb)
    real = vo.plan_global
    seeds = []

    def fail_first(*a, **k):
        seeds.append(k["seed"])
        gp = real(*a, **k)
        return dataclasses.replace(gp, status=Status.NO_PATH) if len(seeds) == 1 else gp

    monkeypatch.setattr(vo, "plan_global", fail_first)
    res = pl.plan(pb.start, pb.targets)
    assert res.success and res.info.replans == 1 and len(set(seeds)) == 2
    seeds.clear()
    om = make_planner(pb, "ompl")
    assert not om.plan(pb.start, pb.targets).success and len(seeds) == 1


@pytest.mark.parametrize("name", ["paper_task1", "ur5_box", "panda_box"])
def test_hybrid_never_loses_to_its_seed(name):
    """Same seed and budget: hybrid solves what ompl solves, and its path is certified, no longer than 1.1x,
    no less smooth, and at least as clear."""
    sc = load_scenario(SCENARIOS / f"{name}.yaml")
    om = plan(_method(sc, "ompl"))
    pb = build_problem(_method(sc, "hybrid"))
    pl = make_planner(pb)
    hy = pl.plan(pb.start, pb.targets)
    assert om.success and hy.success
    assert not certify_path(pb.checker, hy.path)
    assert path_length(hy.path) <= 1.1 * path_length(om.path) + 1e-9
    assert summed_squared_jerk(hy.path) <= summed_squared_jerk(om.path) * (1 + 1e-9) + 1e-12
    assert hy.min_clearance_m >= om.min_clearance_m - 1e-6
    assert 0.0 <= hy.info.vf_refined_fraction <= 1.0
    assert hy.info.vf_refined_fraction + hy.info.vf_kept_fraction == pytest.approx(1.0)


def test_the_band_keeps_the_input_unless_it_proves_more_clearance():
    """refine_band: a refined path passes a margin the input fails; with no room to prove it, the input stays."""
    sc = load_scenario(SCENARIOS / "paper_task1.yaml")
    pb = build_problem(_method(sc, "ompl"))
    om = make_planner(pb).plan(pb.start, pb.targets)
    pl = make_planner(pb, "hybrid")
    waypoints = om.path[:: max(1, len(om.path) // 6)]
    waypoints = np.vstack([waypoints, om.path[-1:]])
    out, rep = refine_band(pl.vf.engine, waypoints)
    assert not certify_path(pb.checker, out)
    if rep.refined_pieces:
        m = rep.margin_after_m[0]
        assert not certify_path(pb.checker, out, margin=m) and certify_path(pb.checker, waypoints, margin=m)
    else:
        np.testing.assert_array_equal(out, waypoints)
    out0, rep0 = refine_band(pl.vf.engine, waypoints, margins=())
    np.testing.assert_array_equal(out0, waypoints)
    assert rep0.refined_pieces == 0


def test_ompl_method_is_the_global_path_alone():
    sc = load_scenario(SCENARIOS / "paper_task1.yaml")
    pb = build_problem(_method(sc, "ompl"))
    pl = make_planner(pb)
    res = pl.plan(pb.start, pb.targets)
    assert res.method == "ompl" and res.success
    steps = np.linalg.norm(np.diff(res.path, axis=0), axis=1)
    assert steps.max() <= 0.01 + 1e-9  # densified at the resolution it was checked at
    assert res.final_error_m <= 0.005


def test_cli_hybrid_metrics_and_compare(tmp_path, capsys):
    out = tmp_path / "h"
    assert main(["plan", str(SCENARIOS / "ur5_box.yaml"), "--method", "hybrid", "--out", str(out), "--quiet"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    for k in ("global_planner", "ompl_time_s", "replans", "vf_refined_fraction", "vf_kept_fraction"):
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
