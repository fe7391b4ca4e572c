"""Ctrl-C at any moment of `vfplan plan`: one line, exit 130, no traceback, no partial result folder.

Both entry points are covered: the ``vfplan`` script and ``python -m
vfplan_pin.cli``.  The test never guesses when a phase runs: the command appends each phase it
enters to ``$VFPLAN_PHASE_FILE`` (``imports``, ``compile``, ``plan``,
``timing``, ``write``; see :mod:`vfplan_pin.cli`), and the test sends SIGINT
as soon as the phase it wants is there.  A CPU-bound process runs beside it,
so that the command is as slow as on a loaded machine.  ``compile`` runs
against an empty numba cache (``NUMBA_CACHE_DIR``), so that there is something
to interrupt.

Where the phase is long (imports, compile, plan) the command must have been
interrupted: exit 130, the one line, no result folder.  ``timing`` and
``write`` can end before the signal arrives; then the folder must be complete
(and the exit code that of the plan), else absent.  Never a traceback, never
death by the signal (-2), never a temporary folder left.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from vfplan_pin._jit import COMPILE_NOTICE
from vfplan_pin.cli import INTERRUPTED
from vfplan_pin.io.output import write_result_dir

REPO = Path(__file__).resolve().parent.parent
VFPLAN = str(Path(sys.executable).with_name("vfplan"))
WAIT_S = 180  # for the phase to come (a loaded machine); never a delay before the signal
#: (phase, entry point, method, scenario, must the signal find the command still running?)
CASES = [
    ("imports", "script", "vf", "paper_task1.yaml", True),
    ("imports", "module", "vf", "paper_task1.yaml", True),
    ("compile", "module", "vf", "paper_task1.yaml", True),
    ("plan", "script", "hybrid", "paper_task2_unseeded.yaml", True),
    ("timing", "module", "vf", "paper_task2.yaml", False),
    ("write", "script", "vf", "paper_task2.yaml", False),
]


@pytest.fixture
def busy_cpu():
    """A CPU-bound process beside the command for the whole test."""
    burner = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        yield
    finally:
        burner.kill()
        burner.wait()


@pytest.mark.parametrize(("phase", "entry", "method", "scenario", "must_interrupt"), CASES,
                         ids=[f"{c[0]}-{c[1]}" for c in CASES])
def test_sigint_in_each_phase(tmp_path, busy_cpu, entry, phase, method, scenario, must_interrupt):
    out = tmp_path / "out"
    phases = tmp_path / "phases"
    env = {**os.environ, "VFPLAN_PHASE_FILE": str(phases)}
    if phase == "compile":
        env["NUMBA_CACHE_DIR"] = str(tmp_path / "numba-cache")  # empty: a cold compile
    cmd = [VFPLAN] if entry == "script" else [sys.executable, "-m", "vfplan_pin.cli"]
    proc = subprocess.Popen([*cmd, "plan", str(REPO / "scenarios" / scenario), "--method", method, "--out", str(out)],
                            cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        t0 = time.monotonic()
        while time.monotonic() - t0 < WAIT_S and proc.poll() is None:
            if phases.exists() and phase in phases.read_text().split():
                break
            time.sleep(0.002)
        seen = phases.read_text().split() if phases.exists() else []
        assert phase in seen, f"phase {phase!r} never came (phases: {seen}, exit {proc.poll()})"
        proc.send_signal(signal.SIGINT)
        stdout, err = proc.communicate(timeout=WAIT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert "Traceback" not in err and "Exception ignored" not in err, err
    hidden = [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]
    assert hidden == [], f"temporary files left: {hidden}"
    if proc.returncode == 130:
        lines = err.strip().splitlines()
        assert lines == [INTERRUPTED] or (phase == "compile" and lines == [COMPILE_NOTICE, INTERRUPTED]), err
        if out.exists():  # interrupted after the folder was renamed into place (while printing): complete
            assert not must_interrupt
            _complete(out)
        return
    assert not must_interrupt, f"exit {proc.returncode} (phases {seen}): {err}"
    assert proc.returncode in (0, 1), f"exit {proc.returncode}: {err}"  # finished before the signal came
    _complete(out)


def _complete(out: Path) -> None:
    json.loads((out / "metrics.json").read_text())
    for name in ("trajectory.csv", "timed_trajectory.csv"):
        assert (out / name).stat().st_size > 0, name


def test_interrupted_write_leaves_no_folder(tmp_path, monkeypatch):
    """A Ctrl-C between two files of a result folder: neither the folder nor its temporary copy is left."""
    real_open = open
    calls = []

    def interrupting_open(path, *args, **kwargs):
        calls.append(str(path))
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real_open(path, *args, **kwargs)

    monkeypatch.setattr("builtins.open", interrupting_open)
    with pytest.raises(KeyboardInterrupt):
        write_result_dir(tmp_path / "out", {"metrics.json": "{}\n", "trajectory.csv": "step\n"})
    monkeypatch.undo()
    assert len(calls) == 2
    assert list(tmp_path.iterdir()) == []
