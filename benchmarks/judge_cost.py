"""The space-time judge's cost, sampled against sound, and cycle 0 with and without the warm-up.

    .venv/bin/python benchmarks/judge_cost.py [--scenario scenarios/dynamic_panda_walker.yaml] [--repeats 3]

1. One ``vfplan run`` (the scenario's defaults: 250 Hz, 10 s, 1 kHz check), then on its trajectory,
   alternately ``--repeats`` times each: the sampled judge (Coal at every 1 kHz sample, what the judge
   was before issue 21) and the sound one (:func:`vfplan_pin.model.space_time.space_time_check` with
   the run's Ruckig track).  Medians and their ratio, measured in the same process.
2. Cycle 0 against the median cycle, in a fresh process per run (nothing compiled or cached
   beforehand but numba's on-disk cache), ``--repeats`` runs with the warm-up before t = 0 and as many
   without it (``warm_up`` replaced by a no-op), alternately.

Hold the machine-wide lock: ``flock /tmp/vfplan-bench.lock .venv/bin/python benchmarks/judge_cost.py``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

_CHILD = """
import json, sys
import numpy as np
import vfplan_pin.methods.online as online
from vfplan_pin.io.scenario import build_problem, load_scenario
if sys.argv[2] == "off":
    online.warm_up = lambda *a, **k: None
pb = build_problem(load_scenario(sys.argv[1]))
r = online.run_online(pb, online.OnlineOptions(duration_s=2.0))
c = r.cost_s.sum(axis=1)
print(json.dumps({"cycle0_us": float(c[0] * 1e6), "median_us": float(np.median(c) * 1e6),
                  "warm_up_s": r.extra["warm_up_s"]}))
"""


def judges(scenario: str, repeats: int) -> dict:
    from vfplan_pin.io.scenario import build_problem, load_scenario
    from vfplan_pin.methods.online import OnlineOptions, run_online
    from vfplan_pin.model.scene_motion import MovingScene
    from vfplan_pin.model.space_time import space_time, space_time_check

    pb = build_problem(load_scenario(scenario))
    r = run_online(pb, OnlineOptions())
    sub = int(round(r.options.check_rate_hz / r.options.rate_hz))
    times = np.arange((len(r.times) - 1) * sub + 1) * (r.period_s / sub)
    qs = r.track.grid_q
    scene = MovingScene(pb.obstacles)
    scene.attach(pb.checker)

    def sampled():
        def gen():
            for t, q in zip(times, qs, strict=True):
                scene.update(float(t))
                c = pb.checker.clearance(q)
                yield c.distance, (c.link, c.obstacle)
        return space_time(times, gen())

    def sound():
        return space_time_check(pb.checker, scene, times, qs, r.track)

    ts: dict[str, list[float]] = {"sampled": [], "sound": []}
    last = {}
    for _ in range(repeats):
        for name, fn in (("sampled", sampled), ("sound", sound)):
            t0 = time.perf_counter()
            last[name] = fn()
            ts[name].append(time.perf_counter() - t0)
    scene.update(0.0)
    med = {k: statistics.median(v) for k, v in ts.items()}
    return {"samples": len(times), "refined": last["sound"].refined,
            "sampled_min_mm": last["sampled"].min_clearance_m * 1e3,
            "sound_lower_bound_mm": last["sound"].min_clearance_m * 1e3, "status": str(r.status),
            "sampled_s": med["sampled"], "sound_s": med["sound"],
            "ratio_sound_to_sampled": med["sound"] / med["sampled"],
            "all_s": ts}


def cycle0(scenario: str, repeats: int) -> dict:
    runs: dict[str, list[dict]] = {"on": [], "off": []}
    for _ in range(repeats):
        for mode in ("on", "off"):
            out = subprocess.run([sys.executable, "-c", _CHILD, scenario, mode], capture_output=True, text=True,
                                 check=True, cwd=ROOT)
            runs[mode].append(json.loads(out.stdout.strip().splitlines()[-1]))
    res = {}
    for mode, rs in runs.items():
        res[mode] = {"cycle0_us_median": statistics.median(r["cycle0_us"] for r in rs),
                     "cycle_median_us_median": statistics.median(r["median_us"] for r in rs),
                     "cycle0_over_median": statistics.median(r["cycle0_us"] / r["median_us"] for r in rs),
                     "runs": rs}
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "dynamic_panda_walker.yaml"))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", default=None, help="also write the numbers here")
    args = ap.parse_args(argv)
    j = judges(args.scenario, args.repeats)
    print(f"judge on {Path(args.scenario).name} (10 s at 250 Hz, {j['samples']} samples at 1 kHz, {j['status']}):")
    print(f"  sampled {j['sampled_s'] * 1e3:.0f} ms, sound {j['sound_s'] * 1e3:.0f} ms (medians of {args.repeats}); "
          f"ratio {j['ratio_sound_to_sampled']:.2f}; {j['refined']} checks between samples; least sample "
          f"{j['sampled_min_mm']:.2f} mm, proven lower bound {j['sound_lower_bound_mm']:.2f} mm")
    c = cycle0(args.scenario, args.repeats)
    for mode, label in (("off", "without warm-up"), ("on", "with warm-up")):
        r = c[mode]
        print(f"  cycle 0 {label}: {r['cycle0_us_median']:.0f} us, median cycle {r['cycle_median_us_median']:.0f} us "
              f"(cycle 0 / median {r['cycle0_over_median']:.1f}x, fresh process, median of {args.repeats})")
    if args.json:
        Path(args.json).write_text(json.dumps({"judge": j, "cycle0": c}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
