"""Planner Arena's plot from the bench's own results: ``vfplan bench arena RESULTS_DIR --out PNG``.

Planner Arena (plannerarena.org) plots, per planner, the fraction of problems
solved against the time budget.  This draws the same from ``vfplan bench mbm``
result folders (their ``results.json``): one panel per robot, one curve per
method; at budget ``t`` a method's fraction is the number of valid problems it
solved (the bench's re-check passed) in at most ``t`` seconds, over the valid
problems.

The bench's budgets are iterations, not seconds, so the curve is read off the
measured times of the successful runs: a run that succeeded in 0.3 s counts
from ``t = 0.3 s`` on.  It is the fraction solved *within* ``t`` under the
run's own iteration budget, not a rerun at a budget of ``t`` (a rerun could
solve more: a failure at the iteration budget might have succeeded later).
Several folders of one robot (e.g. a Panda run split by families) are pooled.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from vfplan_pin.bench.mbm.report import read_results
from vfplan_pin.errors import InputError
from vfplan_pin.io.result_dir import atomic_write_text, check_out_file, out_path_arg

__all__ = ["load_results", "solved_curves", "arena_png", "add_parser", "run"]


def load_results(dirs: list[Path]) -> dict[str, list[dict]]:
    """``{robot: [valid problem records, ...]}`` of ``vfplan bench mbm`` folders or ``results.json`` files.

    An archived ``results.json.gz`` is read too (:func:`~vfplan_pin.bench.mbm.report.read_results`).
    """
    by_robot: dict[str, list[dict]] = {}
    for d in dirs:
        try:
            res = read_results(d)
            robot, records = res["robot"], res["records"]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise InputError("<command line>", "RESULTS_DIR", "a `vfplan bench mbm` folder with its results.json "
                             f"({type(exc).__name__})", str(d)) from None
        by_robot.setdefault(robot, []).extend(r for r in records if r.get("valid"))
    return by_robot


def solved_curves(records: list[dict], budgets: np.ndarray) -> dict[str, np.ndarray]:
    """Per method, the fraction of ``records`` solved within each budget [s] of ``budgets``."""
    methods: list[str] = []
    for r in records:
        methods += [m for m in r["runs"] if m not in methods]
    n = len(records)
    out = {}
    for m in methods:
        times = np.sort([run["time_s"] for r in records if (run := r["runs"].get(m)) and run.get("success")
                         and run.get("time_s") is not None])
        out[m] = np.searchsorted(times, budgets, side="right") / n if n else np.zeros(len(budgets))
    return out


def arena_png(by_robot: dict[str, list[dict]], title: str | None = None) -> bytes:
    """The PNG: one panel per robot, fraction solved against the time budget (log scale), one curve per method."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    robots = sorted(by_robot)
    fig = Figure(figsize=(5.5 * len(robots), 4.0), dpi=100)
    axes = fig.subplots(1, len(robots), squeeze=False)[0]
    for ax, robot in zip(axes, robots):
        recs = by_robot[robot]
        times = [run["time_s"] for r in recs for run in r["runs"].values()
                 if run.get("success") and run.get("time_s")]
        lo = min(times) / 2 if times else 1e-3
        hi = max(times) * 2 if times else 1.0
        budgets = np.logspace(math.log10(lo), math.log10(hi), 400)
        for m, frac in solved_curves(recs, budgets).items():
            ax.step(budgets, 100 * frac, where="post", label=f"{m} ({100 * frac[-1]:.0f} %)")
        ax.set_xscale("log")
        ax.set_ylim(-2, 102)
        ax.set_xlabel("time budget [s]")
        ax.set_ylabel("problems solved [%]")
        ax.set_title(f"{robot}: {len(recs)} valid problems")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": PNG_SOFTWARE})
    return buf.getvalue()


#: The PNG ``Software`` text of the plot: how ``--out`` recognises a file it may replace.
PNG_SOFTWARE = "vfplan bench arena"


def _ours(head: bytes) -> bool:
    """A PNG that ``vfplan bench arena`` wrote (its ``tEXt`` chunk ``Software`` is :data:`PNG_SOFTWARE`)."""
    return head.startswith(b"\x89PNG") and b"tEXtSoftware\x00" + PNG_SOFTWARE.encode() in head


def add_parser(sub) -> None:
    """Add ``arena`` to the ``vfplan bench`` sub-command parsers."""
    pa = sub.add_parser("arena", help="Planner Arena's plot (fraction solved against the time budget, per robot) "
                        "from `vfplan bench mbm` result folders")
    pa.add_argument("results", type=Path, nargs="+", help="bench result folders (their results.json)")
    pa.add_argument("--out", type=out_path_arg, required=True,
                    help="the PNG to write (a new file, or one this command wrote)")
    pa.add_argument("--title", default=None, help="a title above the panels")


def run(args: argparse.Namespace) -> int:
    """Run ``vfplan bench arena``; bad input raises :class:`InputError` (exit 2), nothing written."""
    if args.out.suffix.lower() != ".png":
        raise InputError("<command line>", "--out", "a .png file", str(args.out))
    check_out_file(args.out, "--out", _ours, "a PNG file")
    if not args.out.resolve().parent.is_dir():
        raise InputError("<command line>", "--out", "a file in an existing folder", str(args.out))
    by_robot = load_results(list(args.results))
    if not any(by_robot.values()):
        raise InputError("<command line>", "RESULTS_DIR", "results with at least one valid problem",
                         [str(p) for p in args.results])
    png = arena_png(by_robot, args.title)
    atomic_write_text(args.out, png)  # a temporary file beside it, renamed: never left behind
    print(f"written    {args.out} ({', '.join(f'{r}: {len(v)} problems' for r, v in sorted(by_robot.items()))})")
    return 0
