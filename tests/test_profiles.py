"""The online run's profiles: what ``vfplan run`` uses with no flags, with ``--profile paper``, and with a
scenario's ``planner:`` and ``online:`` blocks (which override either profile, key by key)."""

from __future__ import annotations

import json

import pytest

from vfplan_pin.cli.main import main
from vfplan_pin.config import PROFILES, OnlineOptions, PlannerConfig, profile_planner
from vfplan_pin.errors import ConfigError
from vfplan_pin.io.scenario import parse_scenario

UR5_START = [0, -1.5708, 1.5708, -1.5708, -1.5708, 0]


def _scene(planner: dict | None = None, online: dict | None = None) -> dict:
    sc = {"name": "profiles", "robot": "ur5", "start": UR5_START,
          "obstacles": [{"name": "bench", "type": "box", "size": [1.2, 1.2, 0.05], "position": [0, 0, -0.025]}],
          "targets": [{"position": [0.45, -0.35, 0.30]}], "allowed_contacts": [["base_link", "bench"]]}
    if planner is not None:
        sc["planner"] = planner
    if online is not None:
        sc["online"] = online
    return sc


def _run(tmp_path, scene: dict, *flags: str) -> dict:
    """``vfplan run`` for 0.1 s on ``scene`` (written as YAML), its metrics."""
    import yaml

    path = tmp_path / "scene.yaml"
    path.write_text(yaml.safe_dump(scene))
    out = tmp_path / "out"
    if out.exists():
        import shutil

        shutil.rmtree(out)
    rc = main(["run", str(path), "--duration", "0.1", "--out", str(out), "--quiet", *flags])
    assert rc in (0, 1)
    return json.loads((out / "metrics.json").read_text())


def test_no_flags_use_the_online_profile(tmp_path):
    m = _run(tmp_path, _scene())
    prof = PROFILES["online"]
    assert m["options"]["profile"] == "online"
    for name, value in prof["online"].items():
        assert m["options"][name] == value
    assert m["field"] == {"k_f": prof["planner"]["field.k_f"], "k_att": prof["planner"]["attraction.k_att"]}
    assert m["options"]["safety"] is True and "safety" in m  # the layer ran
    assert m["cycle_cost_us"]["safety"]["median"] > 0


def test_profile_paper_gives_the_papers_constants(tmp_path):
    m = _run(tmp_path, _scene(), "--profile", "paper")
    assert m["options"]["profile"] == "paper"
    paper = PlannerConfig()
    assert m["field"] == {"k_f": paper.field.k_f, "k_att": paper.attraction.k_att} == {"k_f": 100.0, "k_att": 200.0}
    assert m["options"]["safety"] is False and "safety" not in m and "guard_halts" in m
    assert m["options"]["time_scale"] == PROFILES["paper"]["online"]["time_scale"]


def test_a_scenarios_planner_block_overrides_either_profile_key_by_key(tmp_path):
    scene = _scene(planner={"method": "vf", "field": {"k_f": 150.0}})
    online = _run(tmp_path, scene)
    assert online["field"] == {"k_f": 150.0, "k_att": PROFILES["online"]["planner"]["attraction.k_att"]}
    paper = _run(tmp_path, scene, "--profile", "paper")
    assert paper["field"] == {"k_f": 150.0, "k_att": 200.0}
    # a nested block sets its own keys only: the profile fills the block's others
    part = _run(tmp_path, _scene(planner={"attraction": {"k_s": 1.0e4}}))
    assert part["field"] == {"k_f": PROFILES["online"]["planner"]["field.k_f"],
                             "k_att": PROFILES["online"]["planner"]["attraction.k_att"]}


def test_a_scenarios_online_block_names_a_profile_and_keeps_its_keys_under_another(tmp_path):
    scene = _scene(online={"profile": "paper", "time_scale": 5.0})
    m = _run(tmp_path, scene)
    assert m["options"]["profile"] == "paper" and m["options"]["time_scale"] == 5.0
    assert m["options"]["safety"] is False and m["field"]["k_f"] == 100.0
    m = _run(tmp_path, scene, "--profile", "online")  # the flag wins over the file; the file's own keys stay
    assert m["options"]["profile"] == "online" and m["options"]["time_scale"] == 5.0
    assert m["options"]["safety"] is True and m["field"]["k_f"] == PROFILES["online"]["planner"]["field.k_f"]
    m = _run(tmp_path, scene, "--time-scale", "2", "--no-safety")  # flags over the file's keys
    assert m["options"]["time_scale"] == 2.0 and m["options"]["safety"] is False


def test_the_scenario_records_the_keys_it_set():
    sc = parse_scenario(_scene(planner={"max_iterations": 5, "field": {"k_f": 120.0}, "seed": None},
                               online={"er_mode": "magnitude"}), source="s.yaml")
    assert sc.planner_keys == frozenset({"termination.max_iterations", "field.k_f"})
    assert sc.online_keys == frozenset({"er_mode"})
    assert parse_scenario(_scene(), source="s.yaml").planner_keys == frozenset()


def test_options_fill_the_profile_fields():
    paper = OnlineOptions(profile="paper")
    for name, value in PROFILES["paper"]["online"].items():
        assert getattr(paper, name) == value
    assert OnlineOptions(profile="paper", time_scale=7.0).time_scale == 7.0
    assert OnlineOptions(predict_s=0.4).extrapolate_s == 0.0  # the profile's look-ahead yields to a prediction
    with pytest.raises(ConfigError, match="extrapolate_s"):
        OnlineOptions(predict_s=0.4, extrapolate_s=0.4)
    with pytest.raises(ConfigError, match="profile"):
        OnlineOptions(profile="fast")
    cfg = PlannerConfig()
    assert profile_planner("online", cfg, None) is cfg  # every field chosen: used as it is
    assert profile_planner("paper", cfg, frozenset()) == cfg
    assert profile_planner("online", cfg, frozenset()).field.k_f == PROFILES["online"]["planner"]["field.k_f"]
