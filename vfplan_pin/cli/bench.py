"""``vfplan bench``: ``mbm`` (every method on MotionBenchMaker, re-checked with Coal) and ``arena`` (its plot)."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from vfplan_pin.bench.executors import EXECUTORS
from vfplan_pin.bench.mbm.settings import METHODS, BenchSettings
from vfplan_pin.cli.common import options_from_flags
from vfplan_pin.errors import InputError
from vfplan_pin.io.mbm_robots import DATA_ENV, MBM_ROBOTS
from vfplan_pin.io.result_dir import out_path_arg
from vfplan_pin.params import describe

__all__ = ["add_parser", "cmd_bench", "main", "BENCH_FLAGS"]

#: ``vfplan bench mbm``'s budget flags, by the :class:`~vfplan_pin.bench.mbm.settings.BenchSettings` field they set.
BENCH_FLAGS = {"seed": ("seed", "--seed"), "max_iterations": ("max_iterations", "--max-iterations"),
               "ompl_iterations": ("ompl_iterations", "--ompl-iterations"),
               "peer_iterations": ("peer_iterations", "--peer-iterations"),
               "time_limit_s": ("time_limit", "--time-limit"), "max_replans": ("max_replans", "--max-replans")}

def _csv(text: str, choices: tuple[str, ...] | None, flag: str) -> list[str]:
    items = [x.strip() for x in text.split(",") if x.strip()]
    if not items or len(set(items)) != len(items):
        raise InputError("<command line>", flag, "a comma-separated list of distinct names", text)
    if choices is not None:
        for x in items:
            if x not in choices:
                raise InputError("<command line>", flag, f"names from: {', '.join(choices)}", x)
    return items


def _add_mbm_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot", choices=sorted(MBM_ROBOTS), default="panda", help="robot (default panda)")
    p.add_argument("--families", default=None, help="comma-separated families (default: all 7)")
    p.add_argument("--limit", type=int, default=None, help="first N problems of each family (default: all 100)")
    p.add_argument("--methods", default=",".join(METHODS), help=f"comma-separated, from: {', '.join(METHODS)} "
                   "(default: all; pyroboplan is skipped when not installed)")
    p.add_argument("--workers", type=int, default=1,
                   help="parallel processes (default 1), or num_cpus of a local Ray; same results")
    p.add_argument("--executor", choices=EXECUTORS, default="local",
                   help="local: this process or a process pool (default); ray: Ray tasks, on a local Ray or the "
                        "cluster at --address (pip install vfplan-pin[cluster]); same results")
    p.add_argument("--address", default=None,
                   help="--executor ray: a running Ray cluster (HOST:PORT, ray://HOST:PORT, auto); default: "
                        "start a local one")
    p.add_argument("--seed", type=int, default=None, help=f"base seed: {describe(BenchSettings, 'seed')}")
    p.add_argument("--out", type=out_path_arg, default=None, help="output folder (default results/mbm-<robot>/)")
    p.add_argument("--data", default=None,
                   help=f"MotionBenchMaker data folder (default ${DATA_ENV} or ../shared/data/motionbenchmaker)")
    p.add_argument("--max-iterations", type=int, default=None,
                   help=f"VF iteration cap: {describe(BenchSettings, 'max_iterations')}")
    p.add_argument("--ompl-iterations", type=int, default=None,
                   help="RRTConnect iterations per OMPL solve (ompl, plain, hybrid), about 2 s here at the default "
                        f"when nothing is found; 0: no cap: {describe(BenchSettings, 'ompl_iterations')}")
    p.add_argument("--peer-iterations", type=int, default=None,
                   help="pyroboplan RRT iterations, 1000 = 1.4-2.1 s here; 0: no cap: "
                        f"{describe(BenchSettings, 'peer_iterations')}")
    p.add_argument("--time-limit", type=float, default=None,
                   help="wall-clock cap per OMPL solve / pyroboplan plan, the budget itself when the iteration "
                        f"budgets are 0: {describe(BenchSettings, 'time_limit_s')}")
    p.add_argument("--max-replans", type=int, default=None,
                   help=f"hybrid: OMPL replans when VF stalls: {describe(BenchSettings, 'max_replans')}")
    p.add_argument("--quiet", action="store_true", help="print only the table")
    p.add_argument("--resume", action="store_true",
                   help="continue an interrupted run into the same --out (its .partial.jsonl checkpoint)")


def add_parser(sub) -> None:
    """Add ``bench`` (with its ``mbm`` benchmark) to the ``vfplan`` sub-command parsers."""
    pb = sub.add_parser("bench", help="benchmarks: `vfplan bench mbm` runs every method on MotionBenchMaker")
    bsub = pb.add_subparsers(dest="bench_command", required=True)
    pm = bsub.add_parser("mbm", help="MotionBenchMaker problems (Panda or UR5): every method, re-checked with Coal;"
                         " writes results.md, results.json, benchmark.log, benchmark.db")
    _add_mbm_args(pm)
    from vfplan_pin.bench import arena

    arena.add_parser(bsub)  # vfplan bench arena RESULTS_DIR... --out PNG
    pb.set_defaults(func=cmd_bench)


def cmd_bench(args: argparse.Namespace) -> int:
    """Run ``vfplan bench mbm`` (or ``arena``); raises :class:`InputError` on bad input (exit 2 in the CLI)."""
    from vfplan_pin.bench.executors import make_executor
    from vfplan_pin.bench.mbm import (
        PYROBOPLAN_MISSING,
        check_counts,
        check_out_dir,
        fmt_time,
        init_worker,
        markdown_table,
        pyroboplan_available,
        run_bench,
    )
    from vfplan_pin.io.moveit import resolve_data_dir

    if getattr(args, "bench_command", "mbm") == "arena":
        from vfplan_pin.bench import arena

        return arena.run(args)

    if args.out is not None:
        check_out_dir(args.out)  # nothing of the user's replaced: refused before any work
    methods = _csv(args.methods, METHODS, "--methods")
    families = _csv(args.families, None, "--families") if args.families is not None else None
    settings = options_from_flags(BenchSettings, args, BENCH_FLAGS,
                                  base=BenchSettings(robot=args.robot, data_dir="", methods=tuple(methods)))
    check_counts(args.limit, args.workers)
    executor = make_executor(args.executor, args.workers, address=args.address, initializer=init_worker)
    out = args.out or Path("results") / f"mbm-{args.robot}"
    check_out_dir(out)
    settings = dataclasses.replace(settings, data_dir=str(resolve_data_dir(args.data, args.robot)))
    if "pyroboplan" in methods and not pyroboplan_available():
        print(f"vfplan bench: {PYROBOPLAN_MISSING}", file=sys.stderr)

    def progress(done, total, rec):
        if args.quiet:
            return
        if not rec["valid"]:
            what = f"invalid ({rec['reason']})"
        else:
            what = ", ".join(f"{m} {'ok' if r['success'] else r['status']} {fmt_time(r['time_s'])}"
                             for m, r in rec["runs"].items())
        print(f"[{done}/{total}] {rec['family']}/{rec['index']:04d}: {what}  | {executor.counts.text()}",
              file=sys.stderr, flush=True)

    with executor:  # Ray: connected (or started) before anything is written
        summary = run_bench(settings, families, args.limit, args.workers, out, progress, resume=args.resume,
                            executor=executor)
    print(markdown_table(summary), end="")
    print(f"written    {out}/results.md, results.json, benchmark.log, benchmark.db "
          f"(tables: {', '.join(summary.get('sqlite_tables', []))})")
    if summary["failed_jobs"]:
        print(f"vfplan bench: {len(summary['failed_jobs'])} problem(s) not run (their worker died every time); "
              "--resume tries them again", file=sys.stderr)
        return 1
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m vfplan_pin.bench mbm ...`` / ``python -m benchmarks mbm ...``: the same as ``vfplan bench mbm``."""
    ap = argparse.ArgumentParser(prog="vfplan bench", description="vfplan benchmarks")
    sub = ap.add_subparsers(dest="bench_command", required=True)
    _add_mbm_args(sub.add_parser("mbm", help="MotionBenchMaker problems"))
    from vfplan_pin.bench import arena

    arena.add_parser(sub)
    args = ap.parse_args(argv)
    try:
        return cmd_bench(args)
    except InputError as exc:
        print(f"vfplan: error: {exc}", file=sys.stderr)
        return 2

