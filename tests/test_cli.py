"""The ``vfplan`` command line, end to end, as a product.

Three runs go through a real process (``python -m vfplan_pin.cli``, the
installed console script, and one from a foreign working directory); the rest
call :func:`vfplan_pin.cli.main` in-process, which is the same code path.
"""

from __future__ import annotations

import copy
import csv
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from vfplan_pin.cli.main import main

REPO = Path(__file__).resolve().parent.parent
TASK1 = REPO / "scenarios" / "paper_task1.yaml"
BASE = yaml.safe_load(TASK1.read_text(encoding="utf-8"))
TARGET = (0.57, 0.0, 0.50)
TOL = 0.005
HEADER = "step,joint1,joint2,joint3,joint4,joint5,joint6,ee_x,ee_y,ee_z"

METRIC_TYPES = {
    "scenario": str,
    "robot": str,
    "method": str,
    "status": str,
    "success": bool,
    "iterations": int,
    "targets_reached": int,
    "compute_time_s": float,
    "time_per_iteration_us": float,
    "travel_distance_m": float,
    "final_error_m": float,
    "min_clearance_m": float,
    "collision_free": bool,
}


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env.pop("VFPLAN_ROBOTS", None)  # robots must be found relative to the package
    return env


def _run(argv: list[str], cwd: Path, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run(argv, cwd=cwd, env=_env(), capture_output=True, text=True, timeout=timeout)


def _console_script() -> Path | None:
    cand = Path(sys.executable).parent / "vfplan"
    if cand.is_file():
        return cand
    found = shutil.which("vfplan")
    return Path(found) if found else None


def _read_traj(path: Path) -> tuple[list[str], list[list[float]]]:
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    return rows[0], [[float(x) for x in r] for r in rows[1:]]


def _write_scenario(tmp: Path, data: dict, name: str = "scenario.yaml") -> Path:
    p = tmp / name
    p.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return p


def _dot_entries(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


# ---------------------------------------------------------------- real processes


@pytest.fixture(scope="module")
def task1_run(tmp_path_factory):
    """``python -m vfplan_pin.cli plan scenarios/paper_task1.yaml --out DIR``."""
    work = tmp_path_factory.mktemp("task1")
    out = work / "result"
    proc = _run([sys.executable, "-m", "vfplan_pin.cli", "plan", str(TASK1), "--out", str(out)], cwd=work)
    return proc, out


def test_plan_exit_code_and_summary(task1_run):
    proc, out = task1_run
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    text = proc.stdout
    for label in ("status", "reached", "iterations", "compute time", "time/iter", "travel", "final err",
                  "clearance"):
        assert label in text, f"{label!r} missing from stdout:\n{text}"
    # the paper's numbers next to ours
    assert "164" in text and "1525" in text
    assert str(out) in text


def test_metrics_json(task1_run):
    proc, out = task1_run
    assert proc.returncode == 0, proc.stderr
    m = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    for key, typ in METRIC_TYPES.items():
        assert key in m, key
        assert type(m[key]) is typ, f"{key}: {type(m[key]).__name__}, expected {typ.__name__}"
    assert m["scenario"] == "paper_task1"
    assert m["robot"] == "denso_vs6556"
    assert m["method"] == "vf"
    assert m["status"] == "reached"
    assert m["success"] is True
    assert m["collision_free"] is True
    assert m["targets_reached"] == 1
    assert m["iterations"] > 0
    assert 0 < m["compute_time_s"] < 60
    assert 0 < m["time_per_iteration_us"] < 1e6
    assert m["time_per_iteration_us"] * 1e-6 * m["iterations"] <= m["compute_time_s"] * 1.5
    assert 0 < m["travel_distance_m"] < 20
    assert 0 <= m["final_error_m"] <= TOL
    assert 0 < m["min_clearance_m"] < 5
    _, rows = _read_traj(out / "trajectory.csv")
    assert m["iterations"] == len(rows) - 1


def test_trajectory_csv(task1_run):
    proc, out = task1_run
    assert proc.returncode == 0, proc.stderr
    text = (out / "trajectory.csv").read_text(encoding="utf-8")
    assert text.splitlines()[0] == HEADER
    header, rows = _read_traj(out / "trajectory.csv")
    assert len(rows) >= 2
    for k, r in enumerate(rows):
        assert len(r) == len(header)
        assert r[0] == k
        assert all(math.isfinite(x) for x in r)
    # start row is the scenario's start
    assert rows[0][1:7] == pytest.approx([math.radians(d) for d in BASE["start_deg"]], abs=1e-9)
    last_ee = rows[-1][7:10]
    err = math.dist(last_ee, TARGET)
    assert err <= TOL
    m = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    assert err == pytest.approx(m["final_error_m"], abs=1e-6)
    travel = sum(math.dist(a[7:10], b[7:10]) for a, b in zip(rows, rows[1:]))
    assert travel == pytest.approx(m["travel_distance_m"], abs=1e-6)


def test_console_script_same_result(task1_run, tmp_path):
    exe = _console_script()
    if exe is None:
        pytest.skip("vfplan console script not installed")
    _, out_m = task1_run
    out = tmp_path / "result"
    proc = _run([str(exe), "plan", str(TASK1), "--out", str(out)], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "164" in proc.stdout and "1525" in proc.stdout
    # deterministic across processes and entry points
    assert (out / "trajectory.csv").read_bytes() == (out_m / "trajectory.csv").read_bytes()


def test_default_out_dir_is_results_name_under_cwd(tmp_path):
    scen = _write_scenario(tmp_path, copy.deepcopy(BASE), "copy_of_task1.yaml")
    proc = _run([sys.executable, "-m", "vfplan_pin.cli", "plan", scen.name, "--quiet"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    out = tmp_path / "results" / "paper_task1"
    assert (out / "metrics.json").is_file()
    assert (out / "trajectory.csv").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["copy_of_task1.yaml", "results"]
    assert sorted(p.name for p in (tmp_path / "results").iterdir()) == ["paper_task1"]


# ---------------------------------------------------------------- in-process


def test_quiet_prints_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["plan", str(TASK1), "--out", str(out), "--quiet"]) == 0
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err == ""
    assert (out / "metrics.json").is_file()


def test_exit_1_when_planned_but_not_successful(tmp_path, capsys):
    data = copy.deepcopy(BASE)
    data["planner"]["max_iterations"] = 5
    scen = _write_scenario(tmp_path, data)
    out = tmp_path / "out"
    assert main(["plan", str(scen), "--out", str(out)]) == 1
    captured = capsys.readouterr()
    assert "max_iterations" in captured.out
    m = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    assert m["status"] == "max_iterations"
    assert m["success"] is False
    assert m["iterations"] == 5
    _, rows = _read_traj(out / "trajectory.csv")
    assert len(rows) == m["iterations"] + 1


def test_method_vf_accepted(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["plan", str(TASK1), "--out", str(out), "--method", "vf", "--quiet"]) == 0
    assert json.loads((out / "metrics.json").read_text(encoding="utf-8"))["method"] == "vf"


def test_method_unknown_is_usage_error(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["plan", str(TASK1), "--out", str(out), "--method", "nope"]) == 2
    (line,) = capsys.readouterr().err.splitlines()  # one line, not argparse's usage block
    assert line == "vfplan: error: <command line>: --method: one of: vf, vf-exact, hybrid, ompl (got 'nope')"
    assert not out.exists()


def test_result_folder_atomic_and_replaced(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["plan", str(TASK1), "--out", str(out), "--quiet"]) == 0
    assert _dot_entries(tmp_path) == []
    files = [".vfplan-result", "metrics.json", "timed_trajectory.csv", "trajectory.csv"]
    assert sorted(p.name for p in out.iterdir()) == files
    first = (out / "trajectory.csv").read_bytes()

    (out / "stale.txt").write_text("a file of the user's\n", encoding="utf-8")  # not vfplan's: never deleted
    assert main(["plan", str(TASK1), "--out", str(out), "--quiet"]) == 2
    assert sorted(p.name for p in out.iterdir()) == sorted([*files, "stale.txt"])
    (out / "stale.txt").unlink()
    assert main(["plan", str(TASK1), "--out", str(out), "--quiet"]) == 0  # vfplan's own folder: replaced
    assert _dot_entries(tmp_path) == []
    assert sorted(p.name for p in out.iterdir()) == files
    # determinism: same scenario, byte-identical trajectory
    assert (out / "trajectory.csv").read_bytes() == first


def test_two_runs_byte_identical(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["plan", str(TASK1), "--out", str(a), "--quiet"]) == 0
    assert main(["plan", str(TASK1), "--out", str(b), "--quiet"]) == 0
    assert (a / "trajectory.csv").read_bytes() == (b / "trajectory.csv").read_bytes()


@pytest.mark.parametrize("bad_name", ["ABSOLUTE", "../escaped", ".."], ids=["absolute", "dotdot-sub", "dotdot"])
def test_scenario_name_cannot_write_outside_results(tmp_path, monkeypatch, capsys, bad_name):
    """The default folder is results/<name>/: a name must not reach (or replace) anything outside it.

    Refusing the name (exit 2, one line) or keeping the folder under results/ are both fine.
    """
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "keep.txt").write_text("precious\n", encoding="utf-8")
    work = tmp_path / "work"
    work.mkdir()
    data = copy.deepcopy(BASE)
    data["name"] = str(victim) if bad_name == "ABSOLUTE" else bad_name
    scen = _write_scenario(work, data)
    monkeypatch.chdir(work)
    try:
        rc = main(["plan", str(scen), "--quiet"])
    except Exception as exc:  # noqa: BLE001 - a traceback is the failure being tested
        pytest.fail(f"uncaught {type(exc).__name__}: {exc}")
    err = capsys.readouterr().err
    assert rc in (0, 2), err
    if rc == 2:
        assert len(err.splitlines()) == 1 and "name" in err
    assert (victim / "keep.txt").is_file(), f"{victim} was replaced by a result folder"
    assert (victim / "keep.txt").read_text(encoding="utf-8") == "precious\n"
    assert sorted(p.name for p in victim.iterdir()) == ["keep.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["victim", "work"]
    assert sorted(p.name for p in work.iterdir()) in (["scenario.yaml"], ["results", "scenario.yaml"])
