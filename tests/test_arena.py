"""`vfplan bench arena`: Planner Arena's fraction-solved-against-budget curves from bench results."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from vfplan_pin.bench import arena
from vfplan_pin.cli.main import main

REPO = Path(__file__).resolve().parent.parent
DATA = Path(os.environ.get("VFPLAN_MBM_DATA", REPO.parent / "shared" / "data" / "motionbenchmaker"))


def _rec(i: int, runs: dict, valid: bool = True) -> dict:
    return {"family": "box", "index": i, "valid": valid,
            "runs": {m: {"success": ok, "time_s": t} for m, (ok, t) in runs.items()}}


RECORDS = [_rec(1, {"a": (True, 0.1), "b": (True, 1.0)}), _rec(2, {"a": (True, 0.5), "b": (False, 0.2)}),
           _rec(3, {"a": (False, 2.0), "b": (True, 3.0)}), _rec(4, {"a": (True, 9.0)}, valid=False)]


def test_solved_curves_count_successes_within_each_budget():
    curves = arena.solved_curves([r for r in RECORDS if r["valid"]], np.array([0.05, 0.1, 0.6, 1.0, 5.0]))
    np.testing.assert_allclose(curves["a"], [0, 1 / 3, 2 / 3, 2 / 3, 2 / 3])  # the failure at 2 s never counts
    np.testing.assert_allclose(curves["b"], [0, 0, 0, 1 / 3, 2 / 3])


def test_arena_png_from_results_json(tmp_path, capsys):
    for name, robot in (("p", "panda"), ("u", "ur5")):
        (tmp_path / name).mkdir()
        (tmp_path / name / "results.json").write_text(json.dumps({"robot": robot, "records": RECORDS}))
    out = tmp_path / "arena.png"
    assert main(["bench", "arena", str(tmp_path / "p"), str(tmp_path / "u"), "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "panda: 3 problems, ur5: 3 problems" in capsys.readouterr().out


def test_an_archived_gzipped_results_json_is_read_as_the_plain_one(tmp_path):
    import gzip

    from vfplan_pin.bench.arena import load_results

    data = {"robot": "panda", "records": RECORDS}
    (tmp_path / "plain").mkdir()
    (tmp_path / "plain" / "results.json").write_text(json.dumps(data))
    (tmp_path / "packed").mkdir()
    (tmp_path / "packed" / "results.json.gz").write_bytes(gzip.compress(json.dumps(data).encode()))
    assert load_results([tmp_path / "packed"]) == load_results([tmp_path / "plain"])
    assert len(load_results([tmp_path / "packed" / "results.json.gz"])["panda"]) == 3


def test_arena_bad_input_exit_2_nothing_written(tmp_path, capsys):
    assert main(["bench", "arena", str(tmp_path / "none"), "--out", str(tmp_path / "a.png")]) == 2
    assert "RESULTS_DIR: a `vfplan bench mbm` folder" in capsys.readouterr().err
    assert main(["bench", "arena", str(tmp_path), "--out", str(tmp_path / "a.svg")]) == 2
    assert "--out: a .png file" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(not DATA.is_dir(), reason=f"MotionBenchMaker data not found at {DATA}")
def test_arena_on_a_small_bench_run(tmp_path):
    run = tmp_path / "b"
    assert main(["bench", "mbm", "--robot", "panda", "--families", "box", "--limit", "2", "--methods", "ompl",
                 "--data", str(DATA), "--out", str(run), "--quiet"]) == 0
    out = tmp_path / "arena.png"
    assert main(["bench", "arena", str(run), "--out", str(out)]) == 0
    assert out.stat().st_size > 5000
