"""Ctrl-C during `vfplan bench mbm` leaves no half-written folder, and `--resume` finishes the run identically."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from vfplan_pin.bench.mbm import strip_timing
from vfplan_pin.cli.main import main

REPO = Path(__file__).resolve().parent.parent
DATA = Path(os.environ.get("VFPLAN_MBM_DATA", REPO.parent / "shared" / "data" / "motionbenchmaker"))
pytestmark = pytest.mark.skipif(not DATA.is_dir(), reason=f"MotionBenchMaker data not found at {DATA}")
ARGS = ["bench", "mbm", "--robot", "panda", "--families", "box", "--limit", "12", "--methods", "vf",
        "--data", str(DATA), "--quiet"]


def test_interrupt_then_resume(tmp_path):
    out = tmp_path / "b"
    proc = subprocess.Popen([sys.executable, "-m", "vfplan_pin.cli", *ARGS, "--out", str(out)], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    ckpt = tmp_path / ".b.partial.jsonl"
    t0 = time.time()
    while time.time() - t0 < 60:  # wait until at least one problem is checkpointed
        if ckpt.exists() and len(ckpt.read_text().splitlines()) >= 2:
            break
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=60)
    if out.exists():  # it finished before the signal: then it must be complete
        assert (out / "results.json").is_file() and (out / "benchmark.db").is_file()
        pytest.skip("the run finished before the interrupt")
    assert ckpt.exists()
    assert not any(p.name.startswith(".bench-") for p in tmp_path.iterdir())
    # without --resume the unfinished run is not silently overwritten
    assert main([*ARGS, "--out", str(out)]) == 2
    assert main([*ARGS, "--out", str(out), "--resume"]) == 0
    assert not ckpt.exists()
    resumed = json.loads((out / "results.json").read_text())
    assert resumed["resumed_problems"] >= 1
    fresh = tmp_path / "f"
    assert main([*ARGS, "--out", str(fresh)]) == 0
    a, b = strip_timing(resumed), strip_timing(json.loads((fresh / "results.json").read_text()))
    a.pop("resumed_problems", None)
    b.pop("resumed_problems", None)
    assert a == b
