"""`vfplan plan` times every plan with Ruckig: files, metrics keys, scaling, limits."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from vfplan_pin import TimingLimits, load_robot
from vfplan_pin.cli.main import main

REPO = Path(__file__).resolve().parent.parent
TASK1 = REPO / "scenarios" / "paper_task1.yaml"
KEYS = ("duration_s", "max_velocity_ratio", "max_acceleration_ratio", "max_jerk_ratio", "path_deviation_rad",
        "timed_min_clearance_m", "timing_method", "timing_tolerance_rad", "limit_check_rate_hz", "limit_violations")


@pytest.fixture(scope="module")
def task1_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("t") / "task1"
    assert main(["plan", str(TASK1), "--out", str(out), "--quiet"]) == 0
    return out


def test_plan_writes_the_timed_trajectory(task1_out):
    m = json.loads((task1_out / "metrics.json").read_text())
    for k in KEYS:
        assert k in m and m[k] is not None, k
    assert m["duration_s"] > 0
    for k in ("max_velocity_ratio", "max_acceleration_ratio", "max_jerk_ratio"):
        assert 0 < m[k] <= 1.0
    assert m["timed_min_clearance_m"] > 0 and m["path_deviation_rad"] <= 0.01 * (1 + 1e-9)
    assert m["timing_method"] == "blend" and m["limit_violations"] == 0 and m["limit_check_rate_hz"] == 1000.0
    from vfplan_pin.adapters.toppra_ref import toppra_available

    if toppra_available():  # the lower bound on the same path, beside ours
        assert 0 < m["duration_topp_ra_s"] < m["duration_s"]
    else:
        assert "duration_topp_ra_s" not in m
    rows = list(csv.reader((task1_out / "timed_trajectory.csv").read_text().splitlines()))
    header = rows[0]
    joints = load_robot("denso_vs6556").joint_names
    assert header == ["t", *(f"q_{j}" for j in joints), *(f"qd_{j}" for j in joints), *(f"qdd_{j}" for j in joints)]
    data = np.array(rows[1:], float)
    t = data[:, 0]
    assert t[0] == 0.0 and t[-1] == pytest.approx(m["duration_s"])
    assert np.allclose(np.diff(t)[:-1], 1 / 250.0)  # the control rate (the last step ends exactly at the end)
    traj = np.array(list(csv.reader((task1_out / "trajectory.csv").read_text().splitlines()))[1:], float)
    np.testing.assert_allclose(data[0, 1:7], traj[0, 1:7], atol=1e-9)  # starts at the start
    np.testing.assert_allclose(data[-1, 1:7], traj[-1, 1:7], atol=1e-9)  # ends at the end
    np.testing.assert_allclose(data[-1, 7:], 0.0, atol=1e-9)  # at rest
    lim = TimingLimits.for_robot(load_robot("denso_vs6556"))
    assert np.all(np.abs(data[:, 7:13]) <= np.array(lim.velocity) * (1 + 1e-6))
    assert np.all(np.abs(data[:, 13:19]) <= np.array(lim.acceleration) * (1 + 1e-6))


def test_scaling_from_the_cli_and_the_scenario(tmp_path, task1_out):
    base = json.loads((task1_out / "metrics.json").read_text())["duration_s"]
    assert main(["plan", str(TASK1), "--out", str(tmp_path / "a"), "--quiet", "--acceleration-scale", "0.25"]) == 0
    slow = json.loads((tmp_path / "a" / "metrics.json").read_text())
    assert slow["duration_s"] > 1.3 * base and slow["acceleration_scale"] == 0.25
    data = yaml.safe_load(TASK1.read_text())
    data["timing"] = {"acceleration_scale": 0.25, "rate_hz": 100}
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(data))
    assert main(["plan", str(f), "--out", str(tmp_path / "b"), "--quiet"]) == 0
    m = json.loads((tmp_path / "b" / "metrics.json").read_text())
    assert m["duration_s"] == pytest.approx(slow["duration_s"], rel=1e-9) and m["rate_hz"] == 100


def test_timing_method_and_tolerance_from_the_cli_and_the_scenario(tmp_path, task1_out):
    blend = json.loads((task1_out / "metrics.json").read_text())
    assert main(["plan", str(TASK1), "--out", str(tmp_path / "r"), "--quiet", "--timing", "rest-to-rest",
                 "--timing-tolerance", "0.005"]) == 0
    rest = json.loads((tmp_path / "r" / "metrics.json").read_text())
    assert rest["timing_method"] == "rest-to-rest" and rest["timing_tolerance_rad"] == 0.005
    assert rest["duration_s"] > 1.3 * blend["duration_s"] and rest["path_deviation_rad"] <= 0.005 * (1 + 1e-9)
    data = yaml.safe_load(TASK1.read_text())
    data["timing"] = {"method": "rest-to-rest", "tolerance": 0.005}
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(data))
    assert main(["plan", str(f), "--out", str(tmp_path / "b"), "--quiet"]) == 0
    m = json.loads((tmp_path / "b" / "metrics.json").read_text())
    assert m["duration_s"] == pytest.approx(rest["duration_s"], rel=1e-9) and m["timing_method"] == "rest-to-rest"


def test_timing_method_names_agree():
    from vfplan_pin.adapters.timing import METHODS
    from vfplan_pin.config import TIMING_METHODS

    assert TIMING_METHODS == METHODS


def test_bad_scale_is_one_line(tmp_path, capfd):
    assert main(["plan", str(TASK1), "--out", str(tmp_path / "x"), "--velocity-scale", "1.5"]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--velocity-scale" in err[0]
    assert not (tmp_path / "x").exists()


def test_robot_files_declare_timing_limits():
    for name, nq in (("denso_vs6556", 6), ("ur5", 6), ("panda", 7)):
        r = load_robot(name)
        assert len(r.extra["acceleration_limits"]) == nq and len(r.extra["jerk_limits"]) == nq
    assert load_robot("panda").extra["acceleration_limits"] == (15, 7.5, 10, 12.5, 15, 20, 20)
