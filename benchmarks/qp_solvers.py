"""The safety layer's QP solvers on recorded cycles: proxsuite's dense ProxQP against DAQP (issue 23).

    flock /tmp/vfplan-bench.lock .venv/bin/python -m benchmarks qp [--problems 4] [--duration 10]

1. ``vfplan run``'s loop with the safety layer on the first problems of the dynamic
   benchmark (both robots, its settings), recording every QP the layer solved
   (the cycles where the VF step's velocity broke a row: H, g, G, h in order), its
   own QP and the soft QP of the cycles where the rows conflicted, apart;
2. the recorded sequence replayed, per run, through a fresh solver of each kind
   (set up once, then updated and warm-started from the previous cycle, as in
   the loop), each solve timed alone; the solutions compared.

Prints per robot the median and p99 solve time [us] of each solver, their ratio
(same run), how often each found no solution, and the largest difference between
the two solutions.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from vfplan_pin.adapters.qp import SOLVERS
from vfplan_pin.bench.dynamic import ONLINE_TIME_SCALE, make_problems
from vfplan_pin.engine.safety import SafetyParams
from vfplan_pin.methods.online import OnlineOptions, run_online


class Recording:
    """A solver that records the problems it is given and solves them with another."""

    def __init__(self, inner):
        self.inner = inner
        self.name = f"recording {inner.name}"
        self.problems: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []

    def solve(self, H, g, G, h):
        self.problems.append((H.copy(), g.copy(), G.copy(), h.copy()))
        return self.inner.solve(H, g, G, h)


def replay(problems, name: str, nv: int, repeats: int = 3) -> tuple[np.ndarray, list]:
    """Each problem's best-of-``repeats`` solve time [s] (each repeat a fresh solver over the whole sequence)."""
    best = np.full(len(problems), np.inf)
    xs: list = []
    for _ in range(repeats):
        s = SOLVERS[name](nv)
        xs = []
        for k, (H, g, G, h) in enumerate(problems):
            t0 = time.perf_counter()
            x = s.solve(H, g, G, h)
            best[k] = min(best[k], time.perf_counter() - t0)
            xs.append(x)
    return best, xs


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks qp", description=__doc__.split("\n\n")[0])
    ap.add_argument("--robots", default="ur5,panda")
    ap.add_argument("--problems", type=int, default=4, help="dynamic problems per robot (default 4)")
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds per run (default 10)")
    ap.add_argument("--weight", default="identity", choices=("identity", "inertia"))
    args = ap.parse_args(argv)
    names = sorted(SOLVERS)
    print(f"QP solvers on recorded safety-layer cycles ({args.problems} dynamic problems per robot, "
          f"{args.duration:g} s at 250 Hz, weight {args.weight}); best of 3 replays per cycle")
    for rb in [r for r in args.robots.split(",") if r]:
        problems = []
        import vfplan_pin.methods.online as online

        made: list[Recording] = []

        def recording(name: str, nv: int, made: list[Recording] = made) -> Recording:  # both of the layer's solvers
            made.append(Recording(SOLVERS["daqp"](nv)))
            return made[-1]

        plain = online.make_qp_solver
        online.make_qp_solver = recording
        try:
            for dp in make_problems(rb, args.problems):
                pb = dp.problem()
                made.clear()
                run_online(pb, OnlineOptions(rate_hz=250.0, duration_s=args.duration,
                                             time_scale=ONLINE_TIME_SCALE, extrapolate_s=0.5),
                           safety=SafetyParams(weight=args.weight))
                for rec in made:  # the layer's own QP, then the soft one
                    if rec.problems:
                        nv = len(rec.problems[0][1])
                        problems.append((nv, [p for p in rec.problems if len(p[1]) == nv]))
        finally:
            online.make_qp_solver = plain
        times: dict[str, list[float]] = {n: [] for n in names}
        fails = {n: 0 for n in names}
        diff = 0.0
        rows = []
        for nv, seq in problems:
            sols = {}
            for n in names:
                t, xs = replay(seq, n, nv)
                times[n].extend(t.tolist())
                fails[n] += sum(x is None for x in xs)
                sols[n] = xs
            rows.extend(len(h) for _, _, _, h in seq)
            for a, b in zip(*(sols[n] for n in names)):
                if a is not None and b is not None:
                    diff = max(diff, float(np.max(np.abs(a - b))))
        count = len(times[names[0]])
        print(f"\n{rb}: {count} QPs, the layer's and the soft ones ({np.median(rows) if rows else 0:.0f} rows median, "
              f"{max(rows, default=0)} max)")
        print("| solver | median [us] | p99 [us] | no solution |")
        print("|---|---|---|---|")
        med = {}
        for n in names:
            t = np.array(times[n]) * 1e6
            med[n] = float(np.median(t)) if len(t) else float("nan")
            print(f"| {n} | {med[n]:.1f} | {np.percentile(t, 99) if len(t) else float('nan'):.1f} | {fails[n]} |")
        if len(names) == 2:
            a, b = names
            print(f"median ratio {a}/{b}: {med[a] / med[b]:.2f}; largest solution difference {diff:.2e} rad/s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
