"""Every flag of every command, given a bad value: exit 2, one line naming the flag, nothing planned or written.

In-process through :func:`vfplan_pin.cli.main.main`.  Planning is made impossible
(``build_problem``, the registry's ``make_planner`` and the benchmark's ``run_bench``
raise if called), so a case passes only when its value is refused before anything
is planned; nothing may appear in ``tmp_path`` but what the case put there.  A value
argparse itself refuses (a choice, a type, an unknown flag, a missing argument) gets
the same one line (``vfplan_pin.cli.main._Parser``); ``by_argparse`` marks those cases.
"""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest

from vfplan_pin import api
from vfplan_pin.bench import mbm
from vfplan_pin.cli import plan as plan_cmd
from vfplan_pin.io import scenario

cli = importlib.import_module("vfplan_pin.cli.main")  # the module (vfplan_pin.cli.main is also its function's name)

REPO = Path(__file__).resolve().parent.parent
TASK1 = str(REPO / "scenarios" / "paper_task1.yaml")
OUT = "{out}"  # replaced by tmp_path / "out"
OCCUPIED = "{occupied}"  # replaced by a folder holding a file that is not a vfplan result
NOWHERE = "{nowhere}"  # replaced by a folder that does not exist
BENCH = ["bench", "mbm", "--out", OUT, "--quiet"]

# (id, argv, the flag the error must name, argparse's own error?)
CASES = [
    # -- plan
    ("plan-rate-0", ["plan", TASK1, "--out", OUT, "--rate", "0"], "--rate", False),
    ("plan-rate-huge", ["plan", TASK1, "--out", OUT, "--rate", "1e9"], "--rate", False),
    ("plan-rate-nan", ["plan", TASK1, "--out", OUT, "--rate", "nan"], "--rate", False),
    ("plan-rate-text", ["plan", TASK1, "--out", OUT, "--rate", "fast"], "--rate", True),
    ("plan-velocity-scale-0", ["plan", TASK1, "--out", OUT, "--velocity-scale", "0"], "--velocity-scale", False),
    ("plan-velocity-scale-2", ["plan", TASK1, "--out", OUT, "--velocity-scale", "2"], "--velocity-scale", False),
    ("plan-acceleration-scale-neg", ["plan", TASK1, "--out", OUT, "--acceleration-scale", "-0.5"],
     "--acceleration-scale", False),
    ("plan-acceleration-scale-inf", ["plan", TASK1, "--out", OUT, "--acceleration-scale", "inf"],
     "--acceleration-scale", False),
    ("plan-timing-unknown", ["plan", TASK1, "--out", OUT, "--timing", "fast"], "--timing", False),
    ("plan-timing-tolerance-neg", ["plan", TASK1, "--out", OUT, "--timing-tolerance", "-0.01"], "--timing-tolerance",
     False),
    ("plan-timing-tolerance-nan", ["plan", TASK1, "--out", OUT, "--timing-tolerance", "nan"], "--timing-tolerance",
     False),
    ("plan-timing-tolerance-text", ["plan", TASK1, "--out", OUT, "--timing-tolerance", "small"],
     "--timing-tolerance", True),
    ("plan-global-planner-unknown", ["plan", TASK1, "--out", OUT, "--method", "hybrid", "--global-planner", "NoSuch"],
     "--global-planner", False),
    ("plan-global-planner-refused", ["plan", TASK1, "--out", OUT, "--global-planner", "LBKPIECE1"],
     "--global-planner", False),
    ("plan-method", ["plan", TASK1, "--out", OUT, "--method", "nope"], "--method", True),
    ("plan-out-occupied", ["plan", TASK1, "--out", OCCUPIED], "--out", False),
    ("plan-unknown-flag", ["plan", TASK1, "--out", OUT, "--colour", "red"], "--colour", True),
    # -- view (its flags are choices)
    ("view-method", ["view", TASK1, "--method", "nope"], "--method", True),
    ("view-geometry", ["view", TASK1, "--geometry", "wireframe"], "--geometry", True),
    # -- validate (no flags of its own)
    ("validate-unknown-flag", ["validate", TASK1, "--out", OUT], "--out", True),
    # -- compare
    ("compare-methods-unknown", ["compare", TASK1, "--out", OUT, "--methods", "vf,rrt"], "--methods", False),
    ("compare-methods-repeated", ["compare", TASK1, "--out", OUT, "--methods", "vf,vf"], "--methods", False),
    ("compare-methods-empty", ["compare", TASK1, "--out", OUT, "--methods", ","], "--methods", False),
    ("compare-out-occupied", ["compare", TASK1, "--out", OCCUPIED], "--out", False),
    # -- covers
    ("covers-samples-few", ["covers", "denso_vs6556", "--samples", "5"], "--samples", False),
    ("covers-samples-many", ["covers", "denso_vs6556", "--samples", "10000000"], "--samples", False),
    ("covers-samples-text", ["covers", "denso_vs6556", "--samples", "many"], "--samples", True),
    # -- import-moveit
    ("import-out-suffix", ["import-moveit", "scene.yaml", "request.yaml", "-o", "{out}.txt"], "-o", False),
    ("import-data", ["import-moveit", "scene.yaml", "request.yaml", "--data", NOWHERE, "-o", "{out}.yaml"],
     "--data", False),
    ("import-data-robot", ["import-moveit", "scene.yaml", "request.yaml", "--robot", "panda", "--data", NOWHERE,
                           "-o", "{out}.yaml"], "--data", False),
    ("import-robot", ["import-moveit", "scene.yaml", "request.yaml", "--robot", "kuka", "-o", "{out}.yaml"],
     "--robot", True),
    # -- bench mbm
    ("bench-limit-0", BENCH + ["--limit", "0"], "--limit", False),
    ("bench-limit-text", BENCH + ["--limit", "ten"], "--limit", True),
    ("bench-workers-0", BENCH + ["--workers", "0"], "--workers", False),
    ("bench-seed-neg", BENCH + ["--seed", "-1"], "--seed", False),
    ("bench-families-empty", BENCH + ["--families", ",,"], "--families", False),
    ("bench-families-repeated", BENCH + ["--families", "box,box"], "--families", False),
    ("bench-methods-unknown", BENCH + ["--methods", "vf,rrt"], "--methods", False),
    ("bench-methods-repeated", BENCH + ["--methods", "ompl,ompl"], "--methods", False),
    ("bench-max-iterations-0", BENCH + ["--max-iterations", "0"], "--max-iterations", False),
    ("bench-ompl-iterations-neg", BENCH + ["--ompl-iterations", "-1"], "--ompl-iterations", False),
    ("bench-peer-iterations-neg", BENCH + ["--peer-iterations", "-5"], "--peer-iterations", False),
    ("bench-time-limit-0", BENCH + ["--time-limit", "0"], "--time-limit", False),
    ("bench-time-limit-nan", BENCH + ["--time-limit", "nan"], "--time-limit", False),
    ("bench-time-limit-inf", BENCH + ["--time-limit", "inf"], "--time-limit", False),
    ("bench-max-replans-101", BENCH + ["--max-replans", "101"], "--max-replans", False),
    ("bench-robot", BENCH + ["--robot", "kuka"], "--robot", True),
    ("bench-data", BENCH + ["--data", NOWHERE], "--data", False),
    ("bench-out-occupied", ["bench", "mbm", "--out", OCCUPIED, "--quiet"], "--out", False),
    ("bench-executor", BENCH + ["--executor", "dask"], "--executor", True),
    ("bench-address-without-ray", BENCH + ["--address", "10.0.0.1:6379"], "--address", False),
    ("bench-address-empty", BENCH + ["--executor", "ray", "--address", " "], "--address", False),
]


@pytest.fixture
def no_planning(monkeypatch):
    """Anything that would plan raises instead."""

    def refuse(*args, **kwargs):
        raise AssertionError("planning started before the bad flag was refused")

    monkeypatch.setattr(scenario, "build_problem", refuse)
    monkeypatch.setattr(api, "make_planner", refuse)
    monkeypatch.setattr(mbm, "run_bench", refuse)


@pytest.mark.parametrize(("argv", "flag", "by_argparse"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_flag_exit_2_one_line_nothing_written(tmp_path, monkeypatch, capsys, no_planning, argv, flag,
                                                  by_argparse):
    monkeypatch.chdir(tmp_path)  # a default output folder (results/...) would land here
    occupied = tmp_path / "occupied"
    occupied.mkdir()
    (occupied / "keep.txt").write_text("not a vfplan result\n", encoding="utf-8")
    subs = {OUT: str(tmp_path / "out"), OCCUPIED: str(occupied), NOWHERE: str(tmp_path / "nowhere")}
    argv = [subs.get(a, a.replace(OUT, str(tmp_path / "out"))) for a in argv]
    capsys.readouterr()
    rc = cli.main(argv)  # argparse's own refusals too: one line, exit 2, no SystemExit
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, f"expected one line on stderr, got:\n{err}"
    line = lines[0]
    assert line.startswith(f"vfplan: error: {cli.COMMAND_LINE}: {flag}: ") and "(got " in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["occupied"], "something was written"
    assert sorted(p.name for p in occupied.iterdir()) == ["keep.txt"]


def test_global_planner_error_names_the_known_planners(tmp_path, capsys, no_planning):
    """`vfplan plan scenarios/paper_task1.yaml --method hybrid --global-planner NoSuch`: exit 2, the known names."""
    rc = cli.main(["plan", TASK1, "--method", "hybrid", "--global-planner", "NoSuch", "--out", str(tmp_path / "o")])
    assert rc == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("vfplan: error: <command line>: --global-planner: an OMPL geometric planner, one of: ")
    assert "RRTConnect" in line and "PRM" in line and line.endswith("(got 'NoSuch')")
    assert "LBKPIECE1" not in line  # refused planners are not offered


def test_timing_flags_map_timing_options_fields():
    """Each TimingOptions field has its flag, and the flag exists on `vfplan plan`."""
    import dataclasses

    from vfplan_pin.config import TimingOptions

    assert set(plan_cmd.TIMING_FLAGS) == {f.name for f in dataclasses.fields(TimingOptions)}
    plan_help = cli._parser()._subparsers._group_actions[0].choices["plan"].format_help()
    for _, flag in plan_cmd.TIMING_FLAGS.values():
        assert flag in plan_help
