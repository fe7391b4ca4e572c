"""The dynamic benchmark's summary (``summary.md``): per family and robot, each method against NEO in the same records.

Per family and robot, one row per method: success (``vfplan run``'s rule: reached, held at
the end, nothing touched), the runs that reached the goal once without touching anything
and those of them not held at the end; collisions, split by kind
(the arm moving ``towards`` what it touched, or ``at rest or receding``; see
:mod:`vfplan_pin.bench.dynamic_contact`) and by what was touched (the moving
obstacle, the static scene, the arm itself); runs that ended neither reached nor
touching; the median time to goal and the median minimum clearance of the
successes (to anything, and to the moving obstacle alone); the median over
runs of each run's cycle-time p99, and the missed cycles (compute time over the
period) summed over runs; the ``vs NEO`` columns divide by NEO's figure from
the same records.  Then success per speed band, the ``vf`` methods' cycle cost split
(the safety layer's part among them), and issue 23's targets (:func:`targets_table`),
each marked met or missed.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

__all__ = ["BANDS", "speed_band", "summarise", "targets_table"]

#: Speed bands [m/s] of the report.
BANDS = ((0.1, 0.4), (0.4, 0.7), (0.7, 1.0))
_ORDER = ("random", "ready-crossing")
#: Clearances this close [mm] count as equal in the targets (the table's rounding; the UR5's shoulder over its
#: bench, 24.0 mm, is many runs' minimum, measured to within 1e-6 mm differently).
CLEARANCE_TIE_MM = 0.05


def speed_band(speed: float) -> str:
    """The report's band of an obstacle speed [m/s], ``"lo-hi"`` of :data:`BANDS`, or ``">hi"`` above them."""
    for lo, hi in BANDS:
        if speed <= hi + 1e-9:
            return f"{lo:.1f}-{hi:.1f}"
    return f">{BANDS[-1][1]:.1f}"


def _median(xs) -> float | None:
    xs = [x for x in xs if x is not None]
    return float(np.median(xs)) if xs else None


def _f(x: float | None, prec: int) -> str:
    return "n/a" if x is None else f"{x:.{prec}f}"


def _ratio(x: float | None, ref: float | None) -> str:
    return "n/a" if x is None or not ref else f"{x / ref:.2f}"


def _family(r: dict) -> str:
    return r.get("family", "random")


def _touched(r: dict) -> str:
    """``moving``, ``static`` or ``self``: what a collision touched (from the contact, or its pair's name)."""
    c = r.get("contact") or {}
    if c.get("with"):
        return str(c["with"])
    other = (r.get("collision_pair") or ["", ""])[1]
    return "moving" if other == "mover" else "static" if other == "bench" else "self"


class _Stats:
    """One method's figures over its records."""

    def __init__(self, rs: Sequence[dict]):
        self.n = len(rs)
        self.ok = sum(bool(r["success"]) for r in rs)
        cols = [r for r in rs if r["collision"]]
        self.col = len(cols)
        kinds = [(r.get("contact") or {}).get("kind") for r in cols]
        self.towards = kinds.count("towards")
        self.rest = kinds.count("rest-or-receding")
        self.unknown = self.col - self.towards - self.rest
        touched = [_touched(r) for r in cols]
        self.moving, self.static, self.self_ = (touched.count(k) for k in ("moving", "static", "self"))
        self.not_reached = sum((not r["reached"]) and not r["collision"] for r in rs)
        # records before the success rule of vfplan run (reached and held) have no "held": reached counts
        self.reached = sum(bool(r["reached"]) and not r["collision"] for r in rs)
        self.not_held = sum(bool(r["reached"]) and not r["collision"] and not r.get("held", True) for r in rs)
        self.ttg = _median([r["time_to_goal_s"] for r in rs if r["success"]])
        self.clearance_mm = _median([r["min_clearance_m"] * 1e3 for r in rs if r["success"]])
        self.moving_mm = _median([r["min_clearance_moving_m"] * 1e3 for r in rs
                                  if r["success"] and r.get("min_clearance_moving_m") is not None])
        p99s = [r["cycle_p99_us"] for r in rs if r.get("cycle_p99_us") is not None]
        self.p99 = float(np.median(p99s)) if p99s else None
        self.missed = sum(r["missed_cycles"] or 0 for r in rs) if p99s else None


def _groups(records: Sequence[dict]):
    fams = sorted({_family(r) for r in records}, key=lambda f: (_ORDER.index(f) if f in _ORDER else 99, f))
    for fam in fams:
        for rb in sorted({r["robot"] for r in records if _family(r) == fam}):
            yield fam, rb, [r for r in records if _family(r) == fam and r["robot"] == rb]


def _methods(rs: Sequence[dict], order: Sequence[str]) -> list[str]:
    present = {r["method"] for r in rs}
    return [m for m in order if m in present] + sorted(present - set(order))


def summarise(records: Sequence[dict], order: Sequence[str] = ()) -> str:
    """The markdown summary of ``records`` (see the module docstring); methods in ``order`` first, in that order."""
    lines: list[str] = []
    last_fam = None
    for fam, rb, rs in _groups(records):
        if fam != last_fam:
            lines += [f"## Family `{fam}`", ""]
            last_fam = fam
        methods = _methods(rs, order)
        st = {m: _Stats([r for r in rs if r["method"] == m]) for m in methods}
        neo = st.get("neo")
        n_prob = len({r["index"] for r in rs})
        lines += [f"### {fam}: {rb} ({n_prob} problems)", "",
                  "| method | success (reached and held) | vs NEO | reached once, nothing touched | not held | "
                  "collisions | towards | at rest or receding | with the moving "
                  "obstacle | static | self | not reached | median time to goal [s] | vs NEO | median min clearance "
                  "of successes [mm] | vs NEO | to the moving obstacle [mm] | cycle p99 [us] (median over runs) "
                  "| vs NEO | missed cycles |",
                  "|---|" + "---|" * 19]
        for m in methods:
            s = st[m]
            towards = f"{s.towards}" + (f" (+{s.unknown} unknown)" if s.unknown else "")
            lines.append(
                f"| {m} | {s.ok}/{s.n} | {_ratio(s.ok, neo.ok if neo else None)} | {s.reached} | {s.not_held} | "
                f"{s.col} | {towards} | {s.rest} | "
                f"{s.moving} | {s.static} | {s.self_} | {s.not_reached} | {_f(s.ttg, 2)} | "
                f"{_ratio(s.ttg, neo.ttg if neo else None)} | {_f(s.clearance_mm, 1)} | "
                f"{_ratio(s.clearance_mm, neo.clearance_mm if neo else None)} | {_f(s.moving_mm, 1)} | "
                f"{_f(s.p99, 0)} | "
                f"{_ratio(s.p99, neo.p99 if neo else None)} | {'n/a' if s.missed is None else s.missed} |")
        kinds = sorted({r["kind"] for r in rs})
        lines += ["", "Success by speed band [m/s]" + (" and kind" if len(kinds) > 1 else "") + ":", "",
                  "| method | " + " | ".join(f"{lo:.1f}-{hi:.1f}" for lo, hi in BANDS)
                  + "".join(f" | {k}" for k in kinds if len(kinds) > 1) + " |",
                  "|---|" + "---|" * (len(BANDS) + (len(kinds) if len(kinds) > 1 else 0))]
        for m in methods:
            mr = [r for r in rs if r["method"] == m]
            cells = []
            for lo, hi in BANDS:
                b = [r for r in mr if r["band"] == f"{lo:.1f}-{hi:.1f}"]
                cells.append(f"{sum(r['success'] for r in b)}/{len(b)}")
            if len(kinds) > 1:
                for k in kinds:
                    b = [r for r in mr if r["kind"] == k]
                    cells.append(f"{sum(r['success'] for r in b)}/{len(b)}")
            lines.append(f"| {m} | " + " | ".join(cells) + " |")
        lines += _cost_table(rs, methods)
        lines.append("")
    lines += targets_table(records, order)
    return "\n".join(lines)


def _cost_table(rs: Sequence[dict], methods: Sequence[str]) -> list[str]:
    """The cycle's cost split of the ``vf`` methods: per part, the median over runs of each run's median and p99."""
    have = [m for m in methods if any(r["method"] == m and r.get("cost_us") for r in rs)]
    if not have:
        return []
    parts = list(next(r["cost_us"] for r in rs if r.get("cost_us")))
    out = ["", "Cycle cost split [us], median over runs of each run's median / p99 (the parts add up to the cycle; "
           "`safety` is the safety layer):", "",
           "| method | " + " | ".join(parts) + " | cycle p99 |", "|---|" + "---|" * (len(parts) + 1)]
    for m in have:
        mr = [r for r in rs if r["method"] == m and r.get("cost_us")]
        cells = []
        for p in parts:
            med = _median([r["cost_us"][p]["median"] for r in mr])
            p99 = _median([r["cost_us"][p]["p99"] for r in mr])
            cells.append(f"{_f(med, 0)} / {_f(p99, 0)}")
        out.append(f"| {m} | " + " | ".join(cells) + f" | {_f(_median([r['cycle_p99_us'] for r in mr]), 0)} |")
    return out


_Check = Callable[[_Stats, _Stats], tuple[str, bool | None]]


def _cmp(value: float | None, bound: float | None, ok: bool | None, text: str) -> tuple[str, bool | None]:
    return (text, None if value is None or bound is None else ok)


def _targets(family: str) -> list[tuple[str, _Check]]:
    """Issue 23's targets for ``family``: (label, check(method stats, NEO stats) -> (cell text, met))."""
    both: list[tuple[str, _Check]] = [
        ("median min clearance of successes >= NEO's",
         lambda s, n: _cmp(s.clearance_mm, n.clearance_mm,
                           s.clearance_mm is not None and n.clearance_mm is not None
                           and s.clearance_mm >= n.clearance_mm - CLEARANCE_TIE_MM, f"{_f(s.clearance_mm, 1)} mm")),
        ("cycle p99 <= half of NEO's",
         lambda s, n: _cmp(s.p99, n.p99, s.p99 is not None and n.p99 is not None and s.p99 <= 0.5 * n.p99,
                           f"{_f(s.p99, 0)} us ({_ratio(s.p99, n.p99)}x)")),
        ("0 missed cycles", lambda s, n: _cmp(s.missed, 0, s.missed == 0, f"{s.missed}")),
    ]
    if family == "ready-crossing":
        return [("success >= NEO's", lambda s, n: (f"{s.ok}/{s.n}", s.ok >= n.ok)),
                ("0 collisions", lambda s, n: (f"{s.col}", s.col == 0))] + both
    return [("success >= 1.2x NEO's", lambda s, n: (f"{s.ok}/{s.n} ({_ratio(s.ok, n.ok)}x)", s.ok >= 1.2 * n.ok)),
            ("collisions <= half of NEO's", lambda s, n: (f"{s.col} ({_ratio(s.col, n.col)}x)", s.col <= 0.5 * n.col)),
            ("0 collisions moving towards",
             lambda s, n: (f"{s.towards}" + (f" (+{s.unknown} unknown)" if s.unknown else ""),
                           None if s.unknown else s.towards == 0))] + both


def targets_table(records: Sequence[dict], order: Sequence[str] = ()) -> list[str]:
    """Issue 23's targets, per family, robot and method other than NEO, each met or missed (NEO's own figure beside)."""
    groups = [(fam, rb, rs) for fam, rb, rs in _groups(records) if any(r["method"] == "neo" for r in rs)]
    if not groups:
        return []
    methods = [m for m in _methods(records, order) if m != "neo"]
    lines = ["## Targets (issue 23; against NEO in the same records)", "",
             "| family | robot | target | neo | " + " | ".join(methods) + " |",
             "|---|---|---|---|" + "---|" * len(methods)]
    for fam, rb, rs in groups:
        neo = _Stats([r for r in rs if r["method"] == "neo"])
        for label, check in _targets(fam):
            cells = []
            for m in methods:
                mr = [r for r in rs if r["method"] == m]
                if not mr:
                    cells.append("n/a")
                    continue
                text, ok = check(_Stats(mr), neo)
                cells.append(f"{text} {'met' if ok else 'missed' if ok is not None else 'n/a'}")
            lines.append(f"| {fam} | {rb} | {label} | {check(neo, neo)[0]} | " + " | ".join(cells) + " |")
    lines.append("")
    return lines
