"""``vfplan sweep SWEEP.yaml``: planner parameters swept over scenarios and MotionBenchMaker problems."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from vfplan_pin.bench.executors import EXECUTORS
from vfplan_pin.errors import InputError
from vfplan_pin.io.result_dir import check_result_dir, out_path_arg

__all__ = ["add_parser", "cmd_sweep"]


def add_parser(sub) -> None:
    """Add ``sweep`` to the ``vfplan`` sub-command parsers."""
    ps = sub.add_parser("sweep", help="sweep planner parameters over scenarios and MotionBenchMaker families; "
                        "writes DIR/sweep.csv, summary.md, sweep.html")
    ps.add_argument("sweep", type=Path, help="a sweep file (see sweeps/field_constants.yaml)")
    ps.add_argument("--executor", choices=EXECUTORS, default="local",
                    help="local: this process or a process pool (default); ray: Ray tasks")
    ps.add_argument("--address", default=None, help="--executor ray: a running Ray cluster (default: a local one)")
    ps.add_argument("--workers", type=int, default=1, help="parallel processes, or num_cpus of a local Ray")
    ps.add_argument("--out", type=out_path_arg, default=None, help="output folder (default results/sweep-<name>/)")
    ps.add_argument("--data", default=None, help="MotionBenchMaker data folder (default: the file's data:, "
                    "$VFPLAN_MBM_DATA or ../shared/data/motionbenchmaker)")
    ps.add_argument("--quiet", action="store_true", help="print only the summary")
    ps.set_defaults(func=cmd_sweep)


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run ``vfplan sweep``; raises :class:`InputError` on bad input (exit 2 in the CLI)."""
    from vfplan_pin.bench.executors import make_executor
    from vfplan_pin.bench.mbm import init_worker
    from vfplan_pin.bench.sweep import load_sweep, run_sweep

    if args.out is not None:
        check_result_dir(args.out)  # nothing of the user's replaced: refused before any work
    if args.workers < 1:
        raise InputError("<command line>", "--workers", "an integer >= 1", args.workers)
    executor = make_executor(args.executor, args.workers, address=args.address, initializer=init_worker)
    spec = load_sweep(args.sweep, args.data)
    out = args.out or Path("results") / f"sweep-{spec.name}"
    check_result_dir(out)

    def progress(done, total, rows):
        if not args.quiet:
            what = ", ".join(f"{r['method']} {'ok' if r['success'] else r['status']}" for r in rows)
            print(f"[{done}/{total}] point {rows[0]['point']} {rows[0]['problem']}: {what}  | "
                  f"{executor.counts.text()}", file=sys.stderr, flush=True)

    with executor:
        rows = run_sweep(spec, executor, out, progress)
    print((out / "summary.md").read_text(encoding="utf-8"), end="")
    print(f"written    {out}/sweep.csv, summary.md, sweep.html ({len(rows)} rows)")
    if executor.counts.failed:
        print(f"vfplan sweep: {executor.counts.failed} job(s) not run (their worker died every time)",
              file=sys.stderr)
        return 1
    return 0
