"""The README's MotionBenchMaker table: solved / valid, median and p95 time per family and method.

Run from the repository root, on the folders that ``vfplan bench mbm`` wrote::

    .venv/bin/python benchmarks/mbm_table.py benchmarks/results/mbm_full_panda benchmarks/results/mbm_full_ur5

It reads each folder's ``results.json`` (or its gzipped copy, ``results.json.gz``; nothing is measured
again) and prints one markdown table per robot: a row per family (then all families), a column per method
with ``solved/valid, median, p95`` over the successful runs, as the bench itself computes them.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from vfplan_pin.bench.mbm.report import read_results, results_file


def _ms(x) -> str:
    if x is None:
        return "-"
    return f"{x * 1e3:.0f} ms" if x < 10 else f"{x:.1f} s"


def table(summary: dict) -> str:
    methods = [m for m in summary["methods"] if summary["methods"][m].get("runs")]
    fams = list(summary["families"])
    head = "| family | valid | " + " | ".join(methods) + " |"
    lines = [head, "| " + " | ".join(["---"] * (len(methods) + 2)) + " |"]

    def cell(e: dict) -> str:
        return f"{e['solved']}/{e['runs']}, {_ms(e.get('median_time_s'))}, {_ms(e.get('p95_time_s'))}"

    for f in fams:
        valid = summary["methods"][methods[0]]["families"][f]["runs"] if methods else 0
        lines.append(f"| {f} | {valid} | " + " | ".join(cell(summary["methods"][m]["families"][f]) for m in methods)
                     + " |")
    lines.append(f"| **all** | {summary['valid_problems']} | "
                 + " | ".join(cell(summary["methods"][m]) for m in methods) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("folders", nargs="+", type=Path, help="bench output folders (with results.json)")
    args = ap.parse_args(argv)
    for folder in args.folders:
        f = results_file(folder)
        if not f.is_file():
            print(f"mbm_table: {f}: no results.json (is the run finished?)", file=sys.stderr)
            return 2
        s = read_results(f)
        wall = s.get("wall_time_s")
        print(f"{s['robot']}: {s['valid_problems']} valid of {s['problems']} problems; "
              f"each cell: solved/valid, median, p95 (successful runs); wall time "
              f"{wall / 60:.0f} min with {s.get('settings_workers')} workers ({s.get('settings_executor')})")
        print()
        print(table(s))
        print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
