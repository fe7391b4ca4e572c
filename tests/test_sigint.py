"""Ctrl-C during `vfplan plan` leaves either a complete result folder or none."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("delay", [1.2, 2.0, 3.5])  # after the ~0.5 s of imports
def test_sigint_mid_run(tmp_path, delay):
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "vfplan_pin.cli", "plan", str(REPO / "scenarios" / "paper_task2_unseeded.yaml"),
         "--method", "hybrid", "--out", str(out), "--quiet"],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]
    assert leftovers == []  # no temporary folder left behind
    assert "Traceback" not in err
    if out.exists():  # the run finished before the signal: complete
        assert proc.returncode in (0, 1)
        json.loads((out / "metrics.json").read_text())
        assert (out / "trajectory.csv").stat().st_size > 0 and (out / "timed_trajectory.csv").stat().st_size > 0
    else:
        assert proc.returncode == 130
        assert err.strip().splitlines()[-1].startswith("vfplan: interrupted")
