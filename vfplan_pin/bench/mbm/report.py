"""The bench's statistics and reports: per method and family, paired ratios, Markdown, OMPL's benchmark log, SQLite."""

from __future__ import annotations

import contextlib
import gzip
import io
import json
import math
import os
import platform
import sqlite3
import time
from pathlib import Path

import numpy as np

from vfplan_pin.bench.mbm.settings import CRASHED, GOAL_TOLERANCE, RESOLUTION, BenchSettings
from vfplan_pin.engine.result import Status

__all__ = ["summarize", "markdown_table", "ompl_log_text", "log_to_sqlite", "strip_timing", "fmt_time", "results_file",
           "read_results"]

#: OMPL's planner status enum (``ompl::base::PlannerStatus``), as its benchmark logs write it.
_STATUS_ENUM = ["Unknown status", "Invalid start", "Invalid goal", "Unrecognized goal type", "Timeout",
                "Approximate solution", "Exact solution", "Crash", "Unknown status", "Unknown status"]
#: Our statuses as OMPL's (keyed by the status strings the records hold): an unfinished VF run left an
#: approximate solution, a spent budget is OMPL's timeout, IK failing on the goal an invalid goal.
_STATUS_CODE = {str(Status.REACHED): 6, str(Status.STALLED): 5, str(Status.COLLISION): 5,
                str(Status.MAX_ITERATIONS): 5, str(Status.TIME_LIMIT): 4, str(Status.NO_PATH): 4,
                str(Status.UNREACHABLE): 2, CRASHED: 7}
#: Statuses of a run that stopped short with a path (OMPL's "approximate solution").
_APPROXIMATE = frozenset(str(x) for x in (Status.STALLED, Status.COLLISION, Status.MAX_ITERATIONS))


def _stats(runs: list[dict]) -> dict:
    n = len(runs)
    ok = [r for r in runs if r["success"]]
    times = [r["time_s"] for r in ok if r.get("time_s") is not None]

    def med(key):
        v = [r[key] for r in ok if r.get(key) is not None]
        return float(np.median(v)) if v else None

    statuses: dict[str, int] = {}
    for r in runs:
        if not r["success"]:
            key = r["status"] if r["status"] != str(Status.REACHED) else "reached_but_rejected"
            statuses[key] = statuses.get(key, 0) + 1
    reps = [r["replans"] for r in runs if r.get("replans") is not None]
    clr = [r["min_clearance_m"] for r in ok if r.get("min_clearance_m") is not None]
    return {
        "runs": n,
        "solved": len(ok),
        "success_rate": (len(ok) / n) if n else None,
        "median_time_s": float(np.median(times)) if times else None,
        "p95_time_s": float(np.percentile(times, 95)) if times else None,
        "median_joint_length_rad": med("joint_length_rad"),
        "median_cartesian_length_m": med("cartesian_length_m"),
        "median_min_clearance_m": float(np.median(clr)) if clr else None,
        "min_clearance_m": float(np.min(clr)) if clr else None,
        "median_jerk": med("jerk"),
        "median_duration_s": med("duration_s"),
        "median_iterations": med("iterations"),
        "total_replans": int(sum(reps)) if reps else None,
        "claimed_but_rejected": sum(1 for r in runs if r["reported_success"] and not r["success"]),
        "time_cap_hits": sum(1 for r in runs if r.get("time_cap_hit")),
        "failures": dict(sorted(statuses.items())),
    }


def _self_pair_names(settings: BenchSettings) -> tuple[tuple[str, str], ...]:
    """The (link, link) self-collision pairs checked for the bench's robot."""
    from vfplan_pin.io.moveit import mbm_robot
    from vfplan_pin.model.collision import CollisionChecker

    return CollisionChecker(mbm_robot(settings.robot, settings.data_dir), []).self_pair_names


def _paired_time_ratio(valid: list[dict], a: str, b: str, family: str | None) -> float | None:
    """Geometric mean of time(a) / time(b) over the problems both solved (one family, or all)."""
    logs = []
    for rec in valid:
        if family is not None and rec["family"] != family:
            continue
        ra, rb = rec["runs"].get(a), rec["runs"].get(b)
        if ra and rb and ra["success"] and rb["success"] and ra.get("time_s") and rb.get("time_s"):
            logs.append(math.log(ra["time_s"] / rb["time_s"]))
    return math.exp(sum(logs) / len(logs)) if logs else None


#: The paired time ratios reported (issue 24's targets: ompl at most 0.35x plain, hybrid at most 1.3x ompl).
_PAIRS = (("ompl", "plain"), ("hybrid", "ompl"))


def _paired(valid: list[dict], methods: dict, families: list[str]) -> dict:
    """Per pair ``a_over_b`` of :data:`_PAIRS` both run: the paired time ratio and its problem count.

    Overall and per family.
    """
    out: dict = {}
    for a, b in _PAIRS:
        if a not in methods or b not in methods:
            continue
        per = {}
        for f in [None, *families]:
            n = sum(1 for rec in valid if (f is None or rec["family"] == f)
                    and all(rec["runs"].get(m, {}).get("success") and rec["runs"][m].get("time_s") for m in (a, b)))
            per["all" if f is None else f] = {"ratio": _paired_time_ratio(valid, a, b, f), "problems": n}
        out[f"{a}_over_{b}"] = per
    return out


def _coal_share(valid: list[dict], methods: dict, families: list[str]) -> dict:
    """Per method with a sphere filter: the share of the states it classified that Coal decided.

    Overall and per family (``sphere_states``, ``coal_states`` of its runs).
    """
    out: dict = {}
    for m in methods:
        per = {}
        for f in [None, *families]:
            runs = [rec["runs"][m] for rec in valid if m in rec["runs"] and (f is None or rec["family"] == f)
                    and rec["runs"][m].get("sphere_states") is not None]
            n = sum(r["sphere_states"] for r in runs)
            per["all" if f is None else f] = {"states": n, "coal_states": sum(r["coal_states"] for r in runs),
                                              "share": sum(r["coal_states"] for r in runs) / n if n else None}
        if per["all"]["states"]:
            out[m] = per
    return out


def _ratios(methods: dict, valid: list[dict], families: list[str]) -> dict:
    """Per method and family, its medians over ``ompl``'s (``plain``: paired time ratios, ompl over plain)."""
    if "ompl" not in methods:
        return {}
    keys = {"time": "median_time_s", "min_clearance": "median_min_clearance_m", "joint_length":
            "median_joint_length_rad", "jerk": "median_jerk", "duration": "median_duration_s"}
    out: dict = {}
    for m, e in methods.items():
        if m == "ompl":
            continue
        per = {}
        for f in families:
            me, oe = e["families"][f], methods["ompl"]["families"][f]
            r: dict = {"solved": me["solved"], "ompl_solved": oe["solved"]}
            for k, key in keys.items():
                a, b = me.get(key), oe.get(key)
                r[k] = (a / b) if a is not None and b else None
            if m == "plain":  # the floor: how much slower ompl is, paired
                r["time"] = r["ompl_over_plain_paired_time"] = _paired_time_ratio(valid, "ompl", "plain", f)
            per[f] = r
        out[m] = per
    return out


def summarize(records: list[dict], settings: BenchSettings, families: list[str], skipped: dict[str, str],
              wall_time_s: float | None = None) -> dict:
    """The ``results.json`` content."""
    valid = [r for r in records if r["valid"]]
    methods = {}
    for m in settings.methods:
        if m in skipped:
            continue
        runs = [r["runs"][m] for r in valid if m in r["runs"]]
        entry = _stats(runs)
        entry["families"] = {f: _stats([r["runs"][m] for r in valid if r["family"] == f and m in r["runs"]])
                             for f in families}
        methods[m] = entry
    return {
        "robot": settings.robot,
        "valid_problems": len(valid),
        "problems": len(records),
        "families": {f: {"problems": sum(1 for r in records if r["family"] == f),
                         "valid": sum(1 for r in valid if r["family"] == f)} for f in families},
        "invalid": [{"family": r["family"], "index": r["index"], "reason": r["reason"]}
                    for r in records if not r["valid"]],
        "validity_model": "exact Coal, robot collision meshes as convex hulls against the scene primitives; "
                          "self-collision: every pair of links but those the data's SRDF disables and adjacent "
                          "links, hulls first and the meshes where two hulls touch; joint limits",
        "self_collision_pairs": [list(p) for p in _self_pair_names(settings)],
        "success_rule": f"goal within {GOAL_TOLERANCE} rad on every joint, every configuration of the path "
                        f"densified to <= {RESOLUTION} rad collision-free (boolean exact Coal, self-collision "
                        "included, a checker built apart from the planner's) and within the limits",
        "time_rule": "wall-clock seconds of the planner's plan() call without its reported-clearance pass; "
                     "medians and p95 over successful runs",
        "methods": methods,
        "ratios": _ratios(methods, valid, families),
        "paired_time": _paired(valid, methods, families),
        "coal_share": _coal_share(valid, methods, families),
        "skipped_methods": skipped,
        "settings": settings.as_dict(),
        "wall_time_s": wall_time_s,
        "records": records,
    }


def _budget_text(cfg: dict) -> str:
    def it(n, what):
        return f"{n} {what} iterations (wall-clock cap {cfg['time_limit_s']:g} s)" if n > 0 else \
            f"{cfg['time_limit_s']:g} s"

    return (f"VF {cfg['max_iterations']} iterations; OMPL {it(cfg['ompl_iterations'], 'RRTConnect')} per solve; "
            f"pyroboplan {it(cfg['peer_iterations'], 'RRT')}; hybrid {cfg['max_replans']} replan(s)")


def _family_table(rows: dict, fams: list[str], label: str, intro: str, name, cell) -> list[str]:
    """A Markdown table of ``rows`` (name -> {"all" or family -> value}), one column per family; none if empty."""
    if not rows:
        return []
    out = ["", intro, "", f"| {label} | all | " + " | ".join(fams) + " |",
           "| --- | --- | " + " | ".join("---" for _ in fams) + " |"]
    for key, per in rows.items():
        out.append(f"| {name(key)} | " + " | ".join(cell(v) for v in per.values()) + " |")
    return out


def _fmt(x, scale=1.0, prec=1, unit=""):
    return "-" if x is None else f"{x * scale:.{prec}f}{unit}"


def fmt_time(x):
    """A time in seconds as milliseconds for the tables (``-`` when there is none)."""
    if x is None:
        return "-"
    if x < 1e-3:
        return f"{x * 1e6:.0f} us"
    if x < 1.0:
        return f"{x * 1e3:.0f} ms"
    return f"{x:.2f} s"


def markdown_table(summary: dict) -> str:
    """``results.md``: the overall table, then success and median time per family."""
    s = summary
    cfg = s["settings"]
    lines = [
        f"# MotionBenchMaker, {s['robot']}: {s['valid_problems']} valid of {s['problems']} problems",
        "",
        f"Valid = start and goal within the limits and collision-free under our exact Coal model "
        f"(robot against the scene, and self-collision: {len(s.get('self_collision_pairs', []))} link pairs). "
        f"Success = {s['success_rule']}. "
        f"Times: {s['time_rule']}. Budgets: {_budget_text(cfg)}. Seed {cfg['seed']}.",
        "",
        "| method | solved | success | median time | p95 time | joint length | Cartesian length | "
        "min clearance (median / worst) | iterations | replans | claimed, rejected by re-check |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for m, e in s["methods"].items():
        lines.append(
            f"| {m} | {e['solved']}/{e['runs']} | {_fmt(e['success_rate'], 100, 0, ' %')} | "
            f"{fmt_time(e['median_time_s'])} | {fmt_time(e['p95_time_s'])} | "
            f"{_fmt(e['median_joint_length_rad'], 1, 2, ' rad')} | "
            f"{_fmt(e['median_cartesian_length_m'], 1, 2, ' m')} | "
            f"{_fmt(e['median_min_clearance_m'], 1e3, 1)} / {_fmt(e['min_clearance_m'], 1e3, 1, ' mm')} | "
            f"{_fmt(e['median_iterations'], 1, 0)} | {'-' if e['total_replans'] is None else e['total_replans']} | "
            f"{e['claimed_but_rejected']} |")
    fams = list(s["families"])
    if s["methods"] and fams:
        lines += ["", "Per family: solved / valid, median time.", "",
                  "| family | valid | " + " | ".join(s["methods"]) + " |",
                  "| --- | --- | " + " | ".join("---" for _ in s["methods"]) + " |"]
        for f in fams:
            cells = []
            for e in s["methods"].values():
                fe = e["families"][f]
                cells.append(f"{fe['solved']}/{fe['runs']}, {fmt_time(fe['median_time_s'])}")
            lines.append(f"| {f} | {s['families'][f]['valid']}/{s['families'][f]['problems']} | "
                         + " | ".join(cells) + " |")
    ratios = s.get("ratios", {})
    if ratios:
        lines += ["", "Against `ompl` in the same run, per family: each method's median over `ompl`'s (over their "
                  "successful runs).  The `plain` row's time is the other way round, `ompl` over `plain`, the "
                  "geometric mean of the per-problem ratios on the problems both solved (the target is <= 1.2x).", "",
                  "| method | family | success | time | min clearance | joint length | jerk | timed duration |",
                  "| --- | --- | --- | --- | --- | --- | --- | --- |"]
        for m, per in ratios.items():
            for f, r in per.items():
                def x(k, r=r):
                    return "-" if r.get(k) is None else f"{r[k]:.2f}x"
                lines.append(f"| {m} | {f} | {r['solved']} vs {r['ompl_solved']} | {x('time')} | {x('min_clearance')} "
                             f"| {x('joint_length')} | {x('jerk')} | {x('duration')} |")
    lines += _family_table(
        s.get("paired_time", {}), fams, "ratio",
        "Paired time ratios, same run: the geometric mean of the per-problem ratios over the problems both "
        "methods solved (in brackets: how many); issue 24's targets: `ompl` at most 0.35x `plain`, `hybrid` at "
        "most 1.3x `ompl`.",
        lambda key: key.replace("_over_", " / "),
        lambda v: "-" if v["ratio"] is None else f"{v['ratio']:.2f}x ({v['problems']})")
    lines += _family_table(
        s.get("coal_share", {}), fams, "method",
        "Share of the states the sphere filter classified that Coal still had to decide (in brackets: the "
        "states classified).",
        lambda m: m,
        lambda v: "-" if v["share"] is None else f"{v['share'] * 100:.1f} % ({v['states']})")
    fails = {m: e["failures"] for m, e in s["methods"].items() if e["failures"]}
    if fails:
        lines += ["", "Failures by status: " + "; ".join(
            f"{m}: " + ", ".join(f"{k} {v}" for k, v in d.items()) for m, d in fails.items()) + "."]
    if s["invalid"]:
        lines += ["", f"Invalid problems ({len(s['invalid'])}): " + "; ".join(
            f"{i['family']}/{i['index']:04d} ({i['reason']})" for i in s["invalid"][:20])
            + (" ..." if len(s["invalid"]) > 20 else "") + "."]
    caps = {m: e["time_cap_hits"] for m, e in s["methods"].items() if e.get("time_cap_hits")}
    if caps:
        lines += ["", "Runs that reached the wall-clock cap (their outcome may depend on the machine's load): "
                  + ", ".join(f"{m} {n}" for m, n in caps.items()) + "."]
    for m, why in s["skipped_methods"].items():
        lines += ["", f"Skipped: {m}: {why}"]
    if s.get("wall_time_s") is not None:
        lines += ["", f"Wall time {s['wall_time_s']:.0f} s with {s['settings_workers']} worker(s)"
                  f" ({s.get('settings_executor', 'local')})." if "settings_workers" in s
                  else f"Wall time {s['wall_time_s']:.0f} s."]
    if s.get("failed_jobs"):
        lines += ["", f"Not run ({len(s['failed_jobs'])} problems, their worker died every time they were tried; "
                  "`--resume` tries them again): " + "; ".join(
                      f"{j['family']}/{j['index']:04d}" for j in s["failed_jobs"]) + "."]
    return "\n".join(lines) + "\n"


def _log_value(v) -> str:
    if v is None:
        return "nan"
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else "nan"
    return str(v)


def _planner_settings(method: str, cfg: dict) -> list[str]:
    """The per-planner "common properties" of the OMPL log: what each method was given."""
    vf = [f"max_iterations = {cfg['max_iterations']}", f"max_time_s = {cfg['vf_time_s']:g}", "stall_window = 150",
          "constants = paper (Section IV)"]
    out = {
        "vf": vf + ["field = 3D-F2 ellipsoids (fitted covers)"],
        "vf-exact": vf + ["field = exact Coal witness points"],
        "ompl": ["global_planner = RRTConnect", f"iterations_per_solve = {cfg['ompl_iterations']}",
                 f"time_cap_s = {cfg['time_limit_s']:g}", "motion_resolution = 0.005 x extent (MoveIt)",
                 "simplify = simplifyMax, certified every 0.01 rad (boolean), failing segments replanned"],
        "plain": ["global_planner = RRTConnect", f"iterations_per_solve = {cfg['ompl_iterations']}",
                  "motion_resolution = 0.005 x extent (MoveIt)", "simplify = simplifyMax, no certification"],
        "hybrid": ["global_planner = RRTConnect", f"iterations_per_solve = {cfg['ompl_iterations']}",
                   f"time_cap_s = {cfg['time_limit_s']:g}", f"max_replans = {cfg['max_replans']}",
                   f"max_iterations = {cfg['max_iterations']}", "waypoint_spacing_rad = 0.5"],
        "pyroboplan": ["planner = RRTPlanner rrt_connect bidirectional", f"iterations = {cfg['peer_iterations']}",
                       f"time_cap_s = {cfg['time_limit_s']:g}", f"max_step_size = {RESOLUTION}",
                       "max_connection_dist = 0.2 x joint-space extent", "shortcut = no"],
    }.get(method, [])
    return out + [f"recheck_resolution_rad = {RESOLUTION}"]


def ompl_log_text(summary: dict, hostname: str | None = None, date: str | None = None) -> str:
    """The run as an OMPL benchmark log (one experiment; per planner, one run per valid problem).

    Written in the format of ``ompl::tools::Benchmark::saveResultsToFile``, so
    that ``ompl.tools.readBenchmarkLog`` loads it into SQLite for Planner Arena.
    """
    s = summary
    cfg = s["settings"]
    fams = list(s["families"])
    valid = [r for r in s["records"] if r["valid"]]
    props = [("time", "REAL"), ("solved", "BOOLEAN"), ("correct solution", "BOOLEAN"), ("success", "BOOLEAN"),
             ("approximate solution", "BOOLEAN"), ("solution length", "REAL"), ("cartesian length", "REAL"),
             ("solution clearance", "REAL"), ("goal error", "REAL"), ("iterations", "INTEGER"),
             ("replans", "INTEGER"), ("status", "ENUM"), ("family", "ENUM"), ("problem", "INTEGER")]
    import ompl

    version = getattr(ompl, "__version__", None) or "2.0.1"
    out = [f"OMPL version {version}", f"Experiment mbm_{s['robot']}",
           "3 experiment properties",
           f"robot VARCHAR(64) = {s['robot']}",
           f"valid_problems INTEGER = {s['valid_problems']}",
           f"dense_check_resolution_rad REAL = {RESOLUTION}",
           f"Running on {hostname or platform.node() or 'unknown'}",
           f"Starting at {date or time.strftime('%Y-%m-%d %H:%M:%S')}",
           "<<<|",
           f"vfplan bench mbm: MotionBenchMaker {s['robot']}, families {', '.join(fams)}.",
           f"Valid problems: {s['valid_problems']} of {s['problems']} (exact Coal, robot vs scene and "
           "self-collision).",
           f"Success: {s['success_rule']}.",
           f"Settings: {json.dumps(cfg, sort_keys=True)}",
           "|>>>",
           "<<<|", f"{platform.platform()} {platform.processor()}".strip(), "|>>>",
           f"{cfg['seed']} is the random seed",
           f"{cfg['time_limit_s']:g} seconds per run",
           "0 MB per run",
           f"{len(valid)} runs per planner",
           f"{_log_value(float(s.get('wall_time_s') or 0.0))} seconds spent to collect the data",
           "2 enum types",
           "status|" + "|".join(_STATUS_ENUM),
           "family|" + "|".join(fams),
           f"{len(s['methods'])} planners"]
    for m in s["methods"]:
        common = _planner_settings(m, cfg)
        out += [m, f"{len(common)} common properties", *common, f"{len(props)} properties for each run"]
        out += [f"{n} {t}" for n, t in props]
        out.append(f"{len(valid)} runs")
        for rec in valid:
            r = rec["runs"].get(m)
            vals: list[object]
            if r is None:
                vals = [None] * len(props)
            else:
                vals = [r["time_s"], r["reported_success"], bool(r["collision_free"] and r["within_limits"]),
                        r["success"], bool(r["status"] in _APPROXIMATE),
                        r["joint_length_rad"], r["cartesian_length_m"], r["min_clearance_m"], r["goal_error_rad"],
                        r["iterations"], r["replans"], _STATUS_CODE.get(r["status"], 0), fams.index(rec["family"]),
                        rec["index"]]
            out.append("; ".join(_log_value(v) for v in vals) + "; ")
        out.append(".")
    return "\n".join(out) + "\n"


def log_to_sqlite(log_file: str | Path, db_file: str | Path) -> list[str]:
    """``ompl.tools.readBenchmarkLog`` + ``computeViews`` (the ompl package's own converter); the tables made."""
    from ompl import tools as ot

    db_file = Path(db_file)
    tmp = db_file.with_name(f".{db_file.name}.tmp-{os.getpid()}")
    if tmp.exists():
        tmp.unlink()
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # it prints one line per planner
            ot.readBenchmarkLog(str(tmp), [str(log_file)], False)
            ot.computeViews(str(tmp), False)
        os.replace(tmp, db_file)
    finally:
        if tmp.exists():
            tmp.unlink()
    with sqlite3.connect(db_file) as con:
        return [r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table' ORDER BY name")]


_TIMING_KEYS = ("time", "date")


def strip_timing(obj):
    """A copy of ``results.json`` without anything timing-dependent (keys containing ``time``).

    What must be identical between ``--workers 1`` and ``--workers N``, and between ``--executor local`` and
    ``--executor ray``.
    """
    if isinstance(obj, dict):
        return {k: strip_timing(v) for k, v in obj.items() if not any(t in k for t in _TIMING_KEYS)
                and k not in ("settings_workers", "settings_executor")}
    if isinstance(obj, list):
        return [strip_timing(v) for v in obj]
    return obj



def results_file(path: Path) -> Path:
    """The ``results.json`` of a bench folder, or its gzipped copy ``results.json.gz`` (archived runs).

    ``path`` may be the file itself; a folder with neither gives its ``results.json`` (missing).
    """
    path = Path(path)
    if not path.is_dir():
        return path
    plain, packed = path / "results.json", path / "results.json.gz"
    return packed if not plain.is_file() and packed.is_file() else plain


def read_results(path: Path) -> dict:
    """The ``results.json`` content of a bench folder or file (:func:`results_file`; ``.gz`` read as gzip).

    Raises:
        OSError, ValueError: the file is missing, unreadable or not JSON (the callers' one line).
    """
    f = results_file(path)
    raw = gzip.decompress(f.read_bytes()) if f.suffix == ".gz" else f.read_bytes()
    return json.loads(raw.decode("utf-8"))
