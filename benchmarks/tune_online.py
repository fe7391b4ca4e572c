"""Tuning ``vfplan run``'s online defaults (issue 23, item 4) on problems the benchmark does not report.

    .venv/bin/python -m benchmarks tune [--seed 1] [--problems 6] [--configs a,b,...] \\
        [--out benchmarks/results/tune_online] [--resume]

The problems: the dynamic benchmark's two families (``random`` and ``ready-crossing``) drawn with
``--seed`` (default 1; the reported benchmark is seed 0, so no tuning problem is a reported one),
the first ``--problems`` of each family per robot.  Every configuration runs at 250 Hz for 20 s,
judged by ``run_online``'s own sound space-time check (self-collision included); success is
``vfplan run``'s: reached and held at the end, nothing touched (``reached once`` beside it).

A configuration (:data:`CONFIGS`) is a set of :class:`~vfplan_pin.config.OnlineOptions` fields on
top of the problem's field constants (the problems' ``planner:`` block: Kf 300 N, Katt 100 N).
Outcomes are simulated time: they do not depend on the machine's load, so this may run niced
without the bench lock; its cycle times are not reported.

Writes OUT/runs.jsonl and OUT/summary.md (per configuration: success, reached once, collisions by
kind, not reached, median min clearance of the successes, per family and robot and in total).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from vfplan_pin.bench import dynamic as dyn
from vfplan_pin.bench.dynamic_problems import make_family

#: Every configuration sets every field it is about (none is left to a profile, whose values are tuned here).
_B = {"time_scale": 4.0, "safety": False, "er_mode": "magnitude", "extrapolate_s": 0.0}
_S = {**_B, "safety": True}
_SA = {**_S, "er_mode": "approach", "extrapolate_s": 0.5}
#: The configurations tried: name -> OnlineOptions fields.
CONFIGS: dict[str, dict] = {
    "vf-extrapolate": {**_B, "extrapolate_s": 0.5},
    "safe-mag-x0": _S,
    "safe-mag-x05": {**_S, "extrapolate_s": 0.5},
    "safe-app-x0": {**_S, "er_mode": "approach"},
    "safe-app-x05": _SA,
    "safe-app-x05-ts3": {**_SA, "time_scale": 3.0},
    "safe-app-x05-ts6": {**_SA, "time_scale": 6.0},
    "safe-app-x05-di04": {**_SA, "moving_di_m": 0.4},
    "safe-app-x05-ds08": {**_SA, "moving_ds_m": 0.08},
    "safe-app-x05-xi2": {**_SA, "moving_xi_m_s": 2.0},
    "safe-app-x05-xi05": {**_SA, "moving_xi_m_s": 0.5},
    "vf-app-x05": {**_B, "er_mode": "approach", "extrapolate_s": 0.5},
    # the joint push (stop 29), on top of the online profile (every other field the profile's, i.e. the defaults)
    "online-push0": {"joint_push_n_m": 0.0},
    "online-push100": {"joint_push_n_m": 100.0, "joint_push_band_rad": 0.3},
    "online-push200": {"joint_push_n_m": 200.0, "joint_push_band_rad": 0.3},
    "online-push100-b05": {"joint_push_n_m": 100.0, "joint_push_band_rad": 0.5},
}
FAMILIES = ("random", "ready-crossing")


def _run_options(fields: dict):
    """``run_online``'s options and keyword arguments for a configuration's fields."""
    from vfplan_pin.config import OnlineOptions

    return OnlineOptions(rate_hz=250.0, duration_s=20.0, check_rate_hz=1000.0, **fields)


def run(dp, name: str) -> dict:
    """One configuration on one problem, judged by ``run_online``'s own check."""
    from vfplan_pin.bench.dynamic_contact import contact_kind
    from vfplan_pin.methods.online import run_online

    pb = dp.problem()
    t0 = time.perf_counter()
    r = run_online(pb, _run_options(CONFIGS[name]))
    wall = time.perf_counter() - t0
    chk = r.check
    contact = None
    if chk.collision_time_s is not None:
        fine_t = np.arange(len(chk.clearance_m)) * (1.0 / r.options.check_rate_hz)
        contact = contact_kind(pb, fine_t, dyn._fine_of_online(r, int(round(r.options.check_rate_hz / 250.0))),
                               chk.collision_time_s, tuple(chk.collision_pair or ("", "")))
    return {"family": dp.family, "robot": dp.robot, "index": dp.index, "kind": dp.kind, "speed": dp.speed,
            "config": name, "status": str(r.status), "success": r.success, "reached_once": r.reached_once,
            "collision": chk.collision_time_s is not None, "contact": contact,
            "min_clearance_m": float(chk.min_clearance_m), "time_to_goal_s": r.time_to_goal_s,
            "safety": r.extra.get("safety"), "wall_s": wall}


def summarise(records: list[dict], order) -> str:
    def row(name: str, rs: list[dict]) -> str:
        ok = sum(r["success"] for r in rs)
        once = sum(r["reached_once"] for r in rs)
        col = [r for r in rs if r["collision"]]
        tw = sum((r.get("contact") or {}).get("kind") == "towards" for r in col)
        clr = [r["min_clearance_m"] * 1e3 for r in rs if r["success"]]
        nr = sum(r["status"] == "not_reached" for r in rs)
        return (f"| {name} | {ok}/{len(rs)} | {once} | {len(col)} | {tw} | {nr} | "
                f"{np.median(clr) if clr else float('nan'):.1f} |")

    head = ["| config | success (reached and held) | reached once | collisions | towards | not reached | "
            "median min clearance of successes [mm] |", "|---|---|---|---|---|---|---|"]
    lines = ["## All tuning problems", "", *head]
    names = [c for c in order if any(r["config"] == c for r in records)]
    for c in names:
        lines.append(row(c, [r for r in records if r["config"] == c]))
    for fam in FAMILIES:
        for rb in sorted({r["robot"] for r in records}):
            sub = [r for r in records if r["family"] == fam and r["robot"] == rb]
            if not sub:
                continue
            lines += ["", f"## {fam}, {rb}", "", *head]
            for c in names:
                rs = [r for r in sub if r["config"] == c]
                if rs:
                    lines.append(row(c, rs))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """``python -m benchmarks tune``: the configurations on the tuning problems; OUT/runs.jsonl, OUT/summary.md."""
    ap = argparse.ArgumentParser(prog="python -m benchmarks tune", description=main.__doc__)
    ap.add_argument("--robots", default="ur5,panda")
    ap.add_argument("--families", default=",".join(FAMILIES), help="problem families (default both)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--problems", type=int, default=6, help="problems per robot and family (default 6)")
    ap.add_argument("--configs", default=",".join(CONFIGS))
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results/tune_online"))
    ap.add_argument("--resume", action="store_true")
    args = ap.parse_args(argv)
    if args.seed == 0:
        print("python -m benchmarks tune: error: <command line>: --seed: expected a seed other than 0 (seed 0 is "
              "the reported benchmark's) (got 0)")
        return 2
    configs = [c for c in args.configs.split(",") if c]
    for c in configs:
        if c not in CONFIGS:
            print(f"python -m benchmarks tune: error: <command line>: --configs: expected names from "
                  f"{', '.join(CONFIGS)} (got {c!r})")
            return 2
    args.out.mkdir(parents=True, exist_ok=True)
    runs = args.out / "runs.jsonl"
    records = dyn.resume_records(runs, args.resume)
    done = {(r["family"], r["robot"], r["index"], r["config"], r.get("seed", args.seed)) for r in records}
    families = [f for f in args.families.split(",") if f]
    unknown = [f for f in families if f not in FAMILIES]
    if unknown or not families:
        ap.error(f"--families: some of {', '.join(FAMILIES)} (got {args.families!r})")
    for fam in families:
        for rb in [r for r in args.robots.split(",") if r]:
            for dp in make_family(fam, rb, args.problems, args.seed):
                for c in configs:
                    if (fam, rb, dp.index, c, args.seed) in done:
                        continue
                    rec = {**run(dp, c), "seed": args.seed}
                    records.append(rec)
                    with runs.open("a") as fh:
                        fh.write(json.dumps(rec) + "\n")
                    print(f"{fam:<14} {rb:<5} #{dp.index:<2} {dp.speed:4.2f} m/s {c:<20} {rec['status']:<12} "
                          f"clr {rec['min_clearance_m'] * 1e3:6.1f} mm ({rec['wall_s']:.1f} s)", flush=True)
    text = summarise(records, list(CONFIGS))
    (args.out / "summary.md").write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
