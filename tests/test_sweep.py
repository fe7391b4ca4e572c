"""`vfplan sweep`: the shipped tiny sweep end to end, its points, and every kind of bad sweep file.

The tiny sweep (``sweeps/tiny.yaml``: the paper's Task 1, ``vf``, 3 x 2 points) needs no
MotionBenchMaker data, so it also checks in CI that a local Ray gives the rows of the
local executor (timing columns aside).
"""

from __future__ import annotations

import csv
import io
import re
from pathlib import Path

import pytest

from vfplan_pin.bench import executors, sweep
from vfplan_pin.cli.main import main

REPO = Path(__file__).resolve().parent.parent
TINY = REPO / "sweeps" / "tiny.yaml"
TASK1 = REPO / "scenarios" / "paper_task1.yaml"


def _rows(out: Path) -> list[dict]:
    return list(csv.DictReader(io.StringIO((out / "sweep.csv").read_text())))


def _untimed(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if "time" not in k} for r in rows]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("sweep") / "tiny"
    assert main(["sweep", str(TINY), "--out", str(out), "--quiet"]) == 0
    return out


def test_tiny_sweep_writes_csv_summary_html(tiny):
    assert sorted(p.name for p in tiny.iterdir()) == [".vfplan-result", "summary.md", "sweep.csv", "sweep.html"]
    rows = _rows(tiny)
    assert len(rows) == 6  # 3 Kf x 2 random Katt, one problem, one method
    assert list(rows[0])[:5] == ["point", "field.k_f", "attraction.k_att", "problem", "method"]
    assert {"success", "time_s", "min_clearance_m", "joint_length_rad", "status"} <= set(rows[0])
    assert sorted({r["field.k_f"] for r in rows}) == ["100", "200", "50"]
    assert len({r["attraction.k_att"] for r in rows}) == 2
    assert {r["problem"] for r in rows} == {"paper_task1"}
    # the defaults' run (Kf 100) at a sampled Katt succeeds: the re-check passed it
    assert any(r["success"] == "True" and r["field.k_f"] == "100" for r in rows)
    md = (tiny / "summary.md").read_text()
    table = [line for line in md.splitlines() if re.match(r"\| \d+ \|", line)]
    assert len(table) == 6
    rates = [float(line.split("|")[7].strip().rstrip(" %")) for line in table]
    assert rates == sorted(rates, reverse=True)  # sorted by success first
    html = (tiny / "sweep.html").read_text()
    assert html.count("data:image/png;base64,") == 2  # one figure per swept parameter
    assert "http://" not in html and "https://" not in html  # self-contained


def test_points_are_seeded_grid_times_random(tmp_path):
    a, b = sweep.load_sweep(TINY), sweep.load_sweep(TINY)
    assert a.points == b.points and len(a.points) == 6
    other = tmp_path / "s.yaml"
    other.write_text(TINY.read_text().replace("seed: 0", "seed: 1").replace("../scenarios", str(TASK1.parent)))
    assert sweep.load_sweep(other).points != a.points
    assert all(100 <= p["attraction.k_att"] <= 400 for p in a.points)


def test_config_paths_map_to_the_config_objects():
    assert sweep.resolve_path("field.kf") == "field.k_f"
    assert sweep.resolve_path("attraction.k_att") == "attraction.k_att"
    assert sweep.resolve_path("hybrid.bandIterations".lower()) == "hybrid.band_iterations"
    cfg = sweep.apply_point(sweep.PlannerConfig(), {"field.k_f": 50, "attraction.k_att": 80.0, "ellipsoids.kp": 1.2})
    assert cfg.field.k_f == 50 and cfg.attraction.k_att == 80.0 and cfg.dynamics == sweep.DynamicsParams()


@pytest.mark.skipif(not executors.ray_available(), reason="ray not installed (pip install .[cluster])")
def test_ray_sweep_same_rows_as_local(tiny, tmp_path):
    out = tmp_path / "r"
    assert main(["sweep", str(TINY), "--executor", "ray", "--workers", "2", "--out", str(out), "--quiet"]) == 0
    assert _untimed(_rows(out)) == _untimed(_rows(tiny))


BAD = [
    ("unknown-section", "parameters: {fields.kf: [1, 2]}", "parameters.fields.kf", "SECTION one of"),
    ("unknown-field", "parameters: {field.kq: [1, 2]}", "parameters.field.kq", "a field of field (FieldParams): k_f"),
    ("bad-value", "parameters: {field.k_f: [100, -5]}", "parameters.field.k_f",
     "FieldParams.k_f: a number > 0 [N] (got -5)"),
    ("bad-integer", "parameters: {termination.max_iterations: [10, 2.5]}", "parameters.termination.max_iterations",
     "an integer in [1, 10000000] (got 2.5)"),
    ("bad-kp", "parameters: {ellipsoids.kp: [1.2, 0.9]}", "parameters.ellipsoids.kp", "Kp > 1"),
    ("bad-range", "parameters: {attraction.k_att: {log_uniform: [0, 10], samples: 3}}",
     "parameters.attraction.k_att.log_uniform", "low > 0"),
    ("bad-dist-key", "parameters: {attraction.k_att: {normal: [1, 10], samples: 3}}",
     "parameters.attraction.k_att.normal", "a known key"),
    ("samples-differ", "parameters: {attraction.k_att: {uniform: [1, 10], samples: 3}, "
     "field.k_f: {uniform: [1, 10], samples: 4}}", "parameters", "the same samples count"),
    ("no-parameters", "parameters: {}", "parameters", "at least one parameter"),
    ("unknown-key", "parameters: {field.k_f: [1]}\ncolour: red", "colour", "a known key"),
    ("bad-method", "parameters: {field.k_f: [1]}", "methods[0]", "one of: vf"),
    ("duplicate", "parameters: {field.kf: [1], field.k_f: [2]}", "parameters.field.k_f", "one entry per parameter"),
]


@pytest.mark.parametrize(("body", "key", "expected"), [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_sweep_file_exit_2_one_line_nothing_written(tmp_path, monkeypatch, capsys, body, key, expected):
    monkeypatch.chdir(tmp_path)
    f = tmp_path / "bad.yaml"
    methods = "[rrt]" if key == "methods[0]" else "[vf]"
    f.write_text(f"name: bad\nmethods: {methods}\nscenarios: [{TASK1}]\n{body}\n")
    rc = main(["sweep", str(f), "--out", str(tmp_path / "out")])
    assert rc == 2
    err = capsys.readouterr().err
    (line,) = err.splitlines()
    assert line.startswith(f"vfplan: error: {f}: {key}: "), line
    assert expected in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml"]


def test_sweep_bad_flags_exit_2(tmp_path, capsys):
    assert main(["sweep", str(TINY), "--workers", "0", "--out", str(tmp_path / "o")]) == 2
    assert "--workers: an integer >= 1" in capsys.readouterr().err
    assert main(["sweep", str(TINY), "--address", "h:1", "--out", str(tmp_path / "o")]) == 2
    assert "--address: only with --executor ray" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
