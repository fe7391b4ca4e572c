"""`vfplan bench mbm --executor ray` on a cluster started the way a user starts one, losing a node mid-run.

Two Ray nodes on this machine, each started with ``ray start`` in a session of
its own (``start_new_session``), so that every process of a node (its raylet,
agents and workers, which make process groups of their own) shares the session
id of the ``ray start`` that made it::

    ray start --head --node-ip-address 127.0.0.1 --port P --num-cpus 1 --include-dashboard false ...
    ray start --address 127.0.0.1:P --node-ip-address 127.0.0.2 --num-cpus 1 ...
    vfplan bench mbm ... --executor ray --address 127.0.0.1:P

The bench's driver (on the head node, 127.0.0.1) runs 2 problems on the two
CPUs, one on each node.  As soon as a job has started in a worker of the second node (its
``VFPLAN_JOB_STARTED`` mark names a process of that node's session), that node
is stopped as ``ray stop`` stops one: SIGTERM to its processes, SIGKILL after a
grace period; the test knows them by their session id, never by name.  The run
must end with exit 0, nothing failed, at least one job retried, and the
results of ``--executor local`` byte for byte (after ``strip_timing``).  The
cluster is shut down the same way at the end, also when the test fails.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from vfplan_pin.bench import executors
from vfplan_pin.bench.mbm import strip_timing
from vfplan_pin.cli.main import main

REPO = Path(__file__).resolve().parent.parent
DATA = Path(os.environ.get("VFPLAN_MBM_DATA", REPO.parent / "shared" / "data" / "motionbenchmaker"))
RAY = Path(sys.executable).with_name("ray")
pytestmark = [
    pytest.mark.skipif(not DATA.is_dir(), reason=f"MotionBenchMaker data not found at {DATA}"),
    pytest.mark.skipif(not executors.ray_available() or not RAY.is_file(),
                       reason="ray not installed (pip install .[cluster])"),
]
ARGS = ["bench", "mbm", "--robot", "panda", "--families", "box", "--limit", "2", "--methods", "vf", "--seed", "3",
        "--data", str(DATA)]
#: Ray's own node-failure detection, shortened (the defaults take ~15 s to call a silent node dead).
RAY_ENV = {"RAY_USAGE_STATS_ENABLED": "0", "RAY_health_check_initial_delay_ms": "1000",
           "RAY_health_check_period_ms": "500", "RAY_health_check_timeout_ms": "1000",
           "RAY_health_check_failure_threshold": "4"}
START_TIMEOUT_S = 120
RUN_TIMEOUT_S = 300


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _session(sid: int) -> list[int]:
    """The live processes of session ``sid`` (one Ray node: its ``ray start`` made the session)."""
    out = []
    for name in os.listdir("/proc"):
        if name.isdigit():
            try:
                if os.getsid(int(name)) == sid:
                    out.append(int(name))
            except OSError:  # gone meanwhile
                pass
    return out


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


def _stop_node(sid: int, grace_s: float = 5.0) -> None:
    """Stop one node as ``ray stop`` does (SIGTERM, then SIGKILL after ``grace_s``), by its session id only."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        pids = [p for p in _session(sid) if p != os.getpid()]
        for pid in pids:
            try:
                os.kill(pid, sig)
            except OSError:
                pass
        t0 = time.monotonic()
        while _live(pids) and time.monotonic() - t0 < grace_s:
            time.sleep(0.1)
        if not _live(pids):
            return


def _live(pids: list[int]) -> list[int]:
    alive = []
    for pid in pids:
        try:
            stat = Path(f"/proc/{pid}/stat").read_text()
        except OSError:
            continue
        if stat.rsplit(")", 1)[1].split()[0] != "Z":  # a zombie is dead (its parent has not reaped it yet)
            alive.append(pid)
    return alive


class Cluster:
    """Ray nodes started by ``ray start``, each in a session of its own; :meth:`shutdown` stops them all."""

    def __init__(self, root: Path):
        self.root = root
        self.env = {**os.environ, **RAY_ENV}
        self.env.pop("RAY_ADDRESS", None)
        self.sessions: dict[str, int] = {}
        self.port = _free_port()

    def start(self, name: str, *args: str) -> None:
        log = open(self.root / f"{name}.log", "w")  # noqa: SIM115 - closed below
        try:
            proc = subprocess.Popen([str(RAY), "start", "--num-cpus", "1", "--disable-usage-stats",
                                     "--object-store-memory", str(80 * 2**20), "--temp-dir", str(self.root / name),
                                     "--dashboard-agent-listen-port", str(_free_port()),
                                     "--metrics-export-port", str(_free_port()), *args],
                                    env=self.env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
            self.sessions[name] = proc.pid  # the session id of every process of this node
            rc = proc.wait(timeout=START_TIMEOUT_S)
        finally:
            log.close()
        assert rc == 0, f"ray start {name} failed:\n" + (self.root / f"{name}.log").read_text()[-3000:]

    def shutdown(self) -> None:
        for sid in self.sessions.values():
            _stop_node(sid)
        left = {n: _live(_session(sid)) for n, sid in self.sessions.items()}
        assert not any(left.values()), f"processes left behind: {left}"


@pytest.fixture
def cluster():
    root = Path(tempfile.mkdtemp(prefix="vfr-", dir="/tmp"))  # short: Ray's socket paths must stay < 108 bytes
    c = Cluster(root)
    try:
        yield c
    finally:
        try:
            c.shutdown()
        finally:
            shutil.rmtree(root, ignore_errors=True)


def _stripped(out: Path) -> str:
    return json.dumps(strip_timing(json.loads((out / "results.json").read_text())), sort_keys=True)


def test_bench_on_a_cluster_that_loses_a_node(cluster, tmp_path):
    cluster.start("head", "--head", "--node-ip-address", "127.0.0.1", "--port", str(cluster.port),
                  "--include-dashboard", "false")
    cluster.start("worker", "--address", f"127.0.0.1:{cluster.port}", "--node-ip-address", "127.0.0.2")
    worker_sid = cluster.sessions["worker"]
    started = tmp_path / "started"
    started.mkdir()
    out = tmp_path / "ray"
    bench = subprocess.Popen([sys.executable, "-m", "vfplan_pin.cli", *ARGS, "--executor", "ray",
                              "--address", f"127.0.0.1:{cluster.port}", "--out", str(out)],
                             cwd=tmp_path, env={**cluster.env, executors.STARTED_ENV: str(started)},
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        t0 = time.monotonic()
        on_worker = None
        while on_worker is None and bench.poll() is None and time.monotonic() - t0 < RUN_TIMEOUT_S:
            for mark in started.iterdir():
                pid = int(mark.name.rsplit(".", 1)[1])
                try:
                    if os.getsid(pid) == worker_sid:
                        on_worker = mark.name
                except OSError:  # that worker is gone already
                    pass
            time.sleep(0.05)
        assert on_worker is not None, "no job started on the second node before the run ended"
        _stop_node(worker_sid)  # mid-run: a job is running there
        assert not _live(_session(worker_sid))
        _, err = bench.communicate(timeout=RUN_TIMEOUT_S)
    finally:
        if bench.poll() is None:
            bench.kill()
            bench.communicate()
    assert bench.returncode == 0, err[-3000:]
    assert "Traceback" not in err
    progress = [line for line in err.splitlines() if line.startswith("[2/2]")]
    assert progress, err[-3000:]
    counts = progress[-1].split("|")[1]  # "2/2 done, 1 retried, 0 failed, ETA 0s"
    assert " 0 failed" in counts and "2/2 done" in counts, counts
    assert int(counts.split(" retried")[0].rsplit(" ", 1)[1]) >= 1, counts  # the lost node's job, run again
    res = json.loads((out / "results.json").read_text())
    assert res["failed_jobs"] == [] and res["settings_executor"] == f"ray at 127.0.0.1:{cluster.port}"

    local = tmp_path / "local"
    assert main([*ARGS, "--quiet", "--executor", "local", "--workers", "1", "--out", str(local)]) == 0
    assert _stripped(out) == _stripped(local)
