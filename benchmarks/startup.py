"""Start-up time of the command and the package, against ``python -c "import numpy"`` in the same run.

Run from the repository root (under the machine-wide lock, see HELPER_RULES)::

    flock /tmp/vfplan-bench.lock .venv/bin/python benchmarks/startup.py              # 10 runs each
    flock /tmp/vfplan-bench.lock .venv/bin/python benchmarks/startup.py --compile    # and the kernels' warm-up

Each command is a fresh process (``subprocess``, wall time from start to exit),
run ``--runs`` times, interleaved round-robin so that a busy moment of the
machine falls on every command alike:

* ``python -c "import numpy"`` -- the yardstick;
* ``python -c "import vfplan_pin"``;
* ``vfplan --help``;
* ``vfplan validate scenarios/paper_task1.yaml`` (loads the robot and builds the scene: Pinocchio and Coal).

It prints the median wall time of each and its ratio to numpy's median of the
same run, and the same for the CPU time of the process (user + system; less
sensitive to other programs on a shared machine).
The target (issue 25) is at most 3x for ``import vfplan_pin`` and ``vfplan --help``.

``--compile`` also times :func:`vfplan_pin._jit.warm_up` in fresh processes
against an empty numba cache (``NUMBA_CACHE_DIR`` set to a new temporary
folder: the cold first run of a new install, ``--cold-runs`` times) and then
against the cache that run filled (warm: every later run), and the
``import numba`` part of it.  Neither is ever counted in a plan's compute time.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET_RATIO = 3.0
VFPLAN = str(Path(sys.executable).with_name("vfplan"))
WARM_UP = ("import time; t0 = time.perf_counter(); import numba; t1 = time.perf_counter(); "
           "import vfplan_pin.forces.kernels, vfplan_pin.model.collision; from vfplan_pin import _jit; "
           "t2, c2 = time.perf_counter(), time.process_time(); cold = _jit.kernels_cached() is False; "
           "_jit.warm_up(); print(time.perf_counter() - t2, t1 - t0, cold, time.process_time() - c2)")


def _commands() -> dict[str, list[str]]:
    py = sys.executable
    return {
        "import numpy": [py, "-c", "import numpy"],
        "import vfplan_pin": [py, "-c", "import vfplan_pin"],
        "vfplan --help": [VFPLAN, "--help"],
        "vfplan validate": [VFPLAN, "validate", str(ROOT / "scenarios" / "paper_task1.yaml")],
    }


def _run(cmd: list[str], env: dict[str, str]) -> tuple[float, float]:
    """Wall time and CPU time (user + system, of the child) of one fresh process [s]."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env, cwd=ROOT)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def startup(runs: int) -> dict[str, float]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    cmds = _commands()
    for cmd in cmds.values():  # once each first: the files in the OS cache, as for a user's second command
        _run(cmd, env)
    wall: dict[str, list[float]] = {name: [] for name in cmds}
    cpu: dict[str, list[float]] = {name: [] for name in cmds}
    for _ in range(runs):
        for name, cmd in cmds.items():
            w, c = _run(cmd, env)
            wall[name].append(w)
            cpu[name].append(c)
    med = {name: statistics.median(t) for name, t in wall.items()}
    med_cpu = {name: statistics.median(t) for name, t in cpu.items()}
    base, base_cpu = med["import numpy"], med_cpu["import numpy"]
    print(f"start-up, median of {runs} fresh processes each (interleaved); ratios to `import numpy` in this run")
    print(f"  {'command':<20} {'wall':>9} {'ratio':>7} {'cpu':>9} {'ratio':>7}  target (wall)")
    for name, m in med.items():
        target = f"<= {TARGET_RATIO:g}x" if name in ("import vfplan_pin", "vfplan --help") else ""
        print(f"  {name:<20} {m * 1e3:6.0f} ms {m / base:6.2f}x {med_cpu[name] * 1e3:6.0f} ms "
              f"{med_cpu[name] / base_cpu:6.2f}x  {target}")
    return med


def compile_times(cold_runs: int, warm_runs: int) -> None:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    cold, warm, numba_import, cold_cpu, warm_cpu = [], [], [], [], []
    cache = tempfile.mkdtemp(prefix="vfplan-numba-cache-")
    try:
        for i in range(cold_runs):
            shutil.rmtree(cache)
            os.mkdir(cache)
            out = subprocess.run([sys.executable, "-c", WARM_UP], check=True, capture_output=True, text=True,
                                 env={**env, "NUMBA_CACHE_DIR": cache}, cwd=ROOT).stdout.split()
            assert out[2] == "True", f"cold run {i}: the cache was not empty"
            cold.append(float(out[0]))
            cold_cpu.append(float(out[3]))
        for i in range(warm_runs):
            out = subprocess.run([sys.executable, "-c", WARM_UP], check=True, capture_output=True, text=True,
                                 env={**env, "NUMBA_CACHE_DIR": cache}, cwd=ROOT).stdout.split()
            assert out[2] == "False", f"warm run {i}: the cache was not found"
            warm.append(float(out[0]))
            warm_cpu.append(float(out[3]))
            numba_import.append(float(out[1]))
    finally:
        shutil.rmtree(cache, ignore_errors=True)
    c, w = statistics.median(cold), statistics.median(warm)
    cc, wc = statistics.median(cold_cpu), statistics.median(warm_cpu)
    print(f"kernels' warm-up (_jit.warm_up, fresh processes): cold (empty numba cache, median of {cold_runs}) "
          f"{c:.2f} s wall, {cc:.2f} s cpu; warm (cache filled, median of {warm_runs}) {w:.3f} s wall, "
          f"{wc:.3f} s cpu; cold / warm {c / w:.0f}x")
    print(f"  (and before it, `import numba`: {statistics.median(numba_import):.3f} s, not in either figure)")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="benchmarks/startup.py", description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10, help="fresh processes per command (default 10)")
    ap.add_argument("--compile", action="store_true", help="also time the kernels' warm-up, cold and warm")
    ap.add_argument("--cold-runs", type=int, default=3, help="cold warm-ups with --compile (default 3)")
    ap.add_argument("--warm-runs", type=int, default=5, help="warm warm-ups with --compile (default 5)")
    args = ap.parse_args(argv)
    if not Path(VFPLAN).is_file():
        print(f"benchmarks/startup.py: error: {VFPLAN}: the vfplan command of this Python (pip install -e .)",
              file=sys.stderr)
        return 2
    med = startup(args.runs)
    if args.compile:
        compile_times(args.cold_runs, args.warm_runs)
    worst = max(med["import vfplan_pin"], med["vfplan --help"]) / med["import numpy"]
    return 0 if worst <= TARGET_RATIO else 1


if __name__ == "__main__":
    sys.exit(main())
