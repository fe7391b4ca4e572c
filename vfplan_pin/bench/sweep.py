"""``vfplan sweep SWEEP.yaml``: planner parameters swept over scenarios and MotionBenchMaker problems.

A sweep file names the problems, the methods and the parameters::

    name: field_constants
    seed: 0                      # MotionBenchMaker seeds (as `vfplan bench mbm --seed`), random samples
    methods: [vf, hybrid]
    scenarios: [../scenarios/paper_task1.yaml]      # relative to the sweep file
    mbm:                                            # MotionBenchMaker families: the first `limit` problems
      - {robot: panda, family: box, limit: 2}
    parameters:                                     # by config path: SECTION.FIELD
      field.k_f: [50, 100, 200]                     # a grid axis
      attraction.k_att: {log_uniform: [20, 500], samples: 16}   # random (also `uniform`)
    budgets: {max_iterations: 2000, ompl_iterations: 20000}     # MotionBenchMaker problems only

**Config paths** are the fields of the frozen objects of :mod:`vfplan_pin.config`
under the scenario's ``planner:`` names: ``attraction``
(:class:`~vfplan_pin.config.AttractionParams`), ``field``, ``dynamics``,
``termination``, ``hybrid``; a field's underscores may be left out
(``field.kf`` is ``field.k_f``).  ``ellipsoids.kp`` sets Kp of every ellipsoid
of the robot (> 1; the robot files give one per ellipsoid).

**Points.** The grid axes are crossed; the random axes share one ``samples``
count and are drawn together (``numpy.random.default_rng(seed)``, values
rounded to 6 significant digits, to integers for integer fields), then crossed
with the grid.  Every point is checked against the config objects before
anything runs: an unknown path, a bad value or an unknown key is one line
naming the file and the key, exit code 2, nothing written.

**Runs.** One job per (point, problem), plain data only (the point, the
scenario file's text or the MotionBenchMaker problem's name, the methods, the
budgets), on the executor of ``--executor`` (:mod:`vfplan_pin.bench.executors`).
A scenario keeps its own ``planner:`` block (seed and budgets), the point
applied on top; a MotionBenchMaker problem gets the bench's budgets and seed
(:func:`vfplan_pin.bench.mbm.settings.problem_seed`), the point on top, so a point of
default values reproduces ``vfplan plan`` and ``vfplan bench mbm``.  Every
path is re-checked by the bench's own checker (:func:`vfplan_pin.bench.mbm.problems.recheck`):
a run succeeds when the planner says so (scenarios; MotionBenchMaker: the path
ends at the goal) and the densified path is collision-free and within the limits.

**Outputs** (``--out DIR``, written at the end, all at once): ``sweep.csv`` (one
row per point, problem and method, every metric), ``summary.md`` (per point and
method: success rate, median time, clearance and path length over the
successful runs, sorted by success then time) and ``sweep.html`` (self-contained:
success rate and median time against each swept parameter, PNGs inlined).
"""

from __future__ import annotations

import base64
import copy
import csv
import dataclasses
import io
import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vfplan_pin.bench.executors import Executor, Job
from vfplan_pin.config import (
    AttractionParams,
    DynamicsParams,
    FieldParams,
    HybridParams,
    PlannerConfig,
    TerminationParams,
)
from vfplan_pin.errors import ConfigError, InputError
from vfplan_pin.io.result_dir import write_result_dir
from vfplan_pin.params import Rule, RuleViolation, rules_of

__all__ = [
    "SECTIONS",
    "Axis",
    "MbmFamily",
    "SweepSpec",
    "resolve_path",
    "load_sweep",
    "apply_point",
    "run_sweep",
    "summarize_points",
    "summary_markdown",
    "sweep_csv",
    "sweep_html",
]

#: Config path sections: the scenario's ``planner:`` names and their config objects.
SECTIONS: dict[str, type] = {"attraction": AttractionParams, "field": FieldParams, "dynamics": DynamicsParams,
                             "termination": TerminationParams, "hybrid": HybridParams}
#: Robot parameters a sweep may set (``ellipsoids.kp``: every ellipsoid's Kp).
ROBOT_PATHS = ("ellipsoids.kp",)
_TOP_KEYS = {"name", "description", "seed", "methods", "scenarios", "mbm", "parameters", "budgets", "data"}
_BUDGET_KEYS = ("max_iterations", "vf_time_s", "ompl_iterations", "time_limit_s", "max_replans")
_DISTRIBUTIONS = ("log_uniform", "uniform")
#: Most runs (points x problems) a sweep may ask for; counted before any point is built.
MAX_RUNS = 1_000_000
#: Per-run metrics in ``sweep.csv``, in order.
METRICS = ("status", "success", "reported_success", "collision_free", "within_limits", "at_goal", "time_s",
           "iterations", "replans", "min_clearance_m", "joint_length_rad", "cartesian_length_m", "jerk",
           "duration_s", "goal_error_rad", "time_cap_hit", "message")


@dataclass(frozen=True)
class Axis:
    """One swept parameter.

    Attributes:
        path: Its canonical config path (``field.k_f``).
        values: Grid values (``None`` for a random axis).
        distribution: ``log_uniform`` or ``uniform`` (random axes).
        low, high: The random range.
        samples: Random samples.
        integer: Values are rounded to integers (the field is an integer).
    """

    path: str
    values: tuple | None = None
    distribution: str | None = None
    low: float = 0.0
    high: float = 0.0
    samples: int = 0
    integer: bool = False

    @property
    def log_scale(self) -> bool:
        """Plot against a logarithmic axis."""
        if self.distribution is not None:
            return self.distribution == "log_uniform"
        nums = [v for v in self.values or () if isinstance(v, (int, float)) and not isinstance(v, bool)]
        return bool(nums) and min(nums) > 0 and max(nums) / min(nums) >= 10


@dataclass(frozen=True)
class MbmFamily:
    """The first ``limit`` problems of one MotionBenchMaker family."""

    robot: str
    family: str
    limit: int
    data_dir: str
    indices: tuple[int, ...]


@dataclass(frozen=True)
class SweepSpec:
    """A checked sweep file.

    Attributes:
        name: The sweep's name (default output folder ``results/sweep-<name>``).
        source: The file.
        seed: MotionBenchMaker seeds and random samples.
        methods: Methods to run on every problem.
        scenarios: Scenario files (absolute paths).
        mbm: MotionBenchMaker families.
        axes: The swept parameters.
        points: Every parameter point, ``{path: value}``.
        budgets: The bench settings of MotionBenchMaker problems
            (:class:`~vfplan_pin.bench.mbm.settings.BenchSettings`).
    """

    name: str
    source: str
    seed: int
    methods: tuple[str, ...]
    scenarios: tuple[str, ...]
    mbm: tuple[MbmFamily, ...]
    axes: tuple[Axis, ...]
    points: tuple[dict, ...]
    budgets: dict

    def problems(self) -> list[dict]:
        """Every problem, as the plain data a job carries."""
        out: list[dict] = []
        for path in self.scenarios:
            text = Path(path).read_text(encoding="utf-8")
            out.append({"kind": "scenario", "source": path, "text": text})
        for fam in self.mbm:
            out += [{"kind": "mbm", "robot": fam.robot, "family": fam.family, "index": i, "data_dir": fam.data_dir}
                    for i in fam.indices]
        return out


# ----------------------------------------------------------------------
# config paths and points
def _fields(cls: type) -> dict[str, Rule]:
    return rules_of(cls)


def resolve_path(path: str) -> str:
    """The canonical config path of ``path`` (``field.kf`` -> ``field.k_f``); raises :class:`ConfigError`."""
    if path in ROBOT_PATHS:
        return path
    parts = path.split(".") if isinstance(path, str) else []
    known = ", ".join(sorted(SECTIONS)) + ", " + ", ".join(ROBOT_PATHS)
    if len(parts) != 2 or parts[0] not in SECTIONS:
        raise ConfigError("parameters", f"a config path SECTION.FIELD, SECTION one of: {known}", path)
    section, name = parts
    fields = _fields(SECTIONS[section])
    if name in fields:
        return path
    loose = {f.replace("_", ""): f for f in fields}
    if name.replace("_", "") in loose:
        return f"{section}.{loose[name.replace('_', '')]}"
    raise ConfigError(f"parameters.{path}", f"a field of {section} ({SECTIONS[section].__name__}): "
                      f"{', '.join(fields)}", name)


def apply_point(config: PlannerConfig, point: dict) -> PlannerConfig:
    """``config`` with the point's planner values set (its ``ellipsoids.*`` values are the robot's).

    Raises:
        ConfigError: a value the config objects refuse (``key`` names the field).
    """
    changes: dict[str, dict] = {}
    for path, value in point.items():
        if path in ROBOT_PATHS:
            continue
        section, name = path.split(".")
        changes.setdefault(section, {})[name] = value
    parts = {section: dataclasses.replace(getattr(config, section), **kw) for section, kw in changes.items()}
    return config.replace(**parts) if parts else config


def _robot_with_point(robot, point: dict):
    """A copy of ``robot`` with the point's ``ellipsoids.kp`` (the cached robot itself is left alone)."""
    if "ellipsoids.kp" not in point:
        return robot
    kp = float(point["ellipsoids.kp"])
    out = copy.copy(robot)
    out.ellipsoids = [dataclasses.replace(e, kp=kp) for e in robot.ellipsoids]
    return out


def _sig6(x: float) -> float:
    return float(f"{x:.6g}")


def _axis(node, path: str) -> Axis:
    """One ``parameters`` entry: a list (grid) or ``{log_uniform|uniform: [lo, hi], samples: N}``."""
    integer = False
    if path not in ROBOT_PATHS:
        section, name = path.split(".")
        integer = rules_of(SECTIONS[section])[name].kind == "integer"
    if isinstance(node.value, list):
        items = node.sequence(min_len=1, max_len=1000)
        values = tuple(it.value for it in items)
        for it in items:
            if not isinstance(it.value, (int, float, str, bool)) or it.value is None:
                raise it.fail("a number, string or boolean", it.value)
        if len(set(map(repr, values))) != len(values):
            raise node.fail("distinct values", list(values))
        return Axis(path=path, values=values, integer=integer)
    if not isinstance(node.value, dict):
        raise node.fail("a list of values, or {log_uniform: [low, high], samples: N} (or uniform)", node.value)
    node.mapping({*_DISTRIBUTIONS, "samples"})
    dists = [d for d in _DISTRIBUTIONS if node.has(d)]
    if len(dists) != 1:
        raise node.fail("exactly one of log_uniform, uniform (and samples)", node.value)
    dist = dists[0]
    low, high = node[dist].vector(2)
    if not low < high or (dist == "log_uniform" and low <= 0):
        raise node[dist].fail("[low, high] with low < high" + (" and low > 0" if dist == "log_uniform" else ""),
                              [low, high])
    samples = node["samples"].integer(min_value=1, max_value=10_000)
    return Axis(path=path, distribution=dist, low=low, high=high, samples=samples, integer=integer)


def _points(axes: list[Axis], seed: int, node) -> list[dict]:
    grid = [a for a in axes if a.values is not None]
    rand = [a for a in axes if a.values is None]
    counts = {a.samples for a in rand}
    if len(counts) > 1:
        raise node.fail("the same samples count on every random parameter", sorted(counts))
    draws: list[dict] = [{}]
    if rand:
        rng = np.random.default_rng(seed)
        draws = []
        for _ in range(counts.pop()):
            d = {}
            for a in rand:
                u = float(rng.uniform())
                x = math.exp(math.log(a.low) + u * (math.log(a.high) - math.log(a.low))) \
                    if a.distribution == "log_uniform" else a.low + u * (a.high - a.low)
                d[a.path] = int(round(x)) if a.integer else _sig6(x)
            draws.append(d)
    out = []
    for combo in itertools.product(*(a.values or () for a in grid)):
        for d in draws:
            p = dict(zip((a.path for a in grid), combo))
            p.update(d)
            out.append({a.path: p[a.path] for a in axes})  # in the file's order
    return out


def _check_point(point: dict, node, keys: dict[str, str]) -> None:
    """Check every value of a point as ``vfplan plan`` checks a scenario's ``planner:``.

    Through the config objects' rules, and an OMPL planner name by what OMPL offers.

    ``node`` is the ``parameters`` mapping, ``keys`` its key of each canonical path.
    """
    try:
        apply_point(PlannerConfig(), point)
    except ConfigError as exc:
        path = next((p for p in point if p.split(".")[-1] == exc.field), None)
        where = node[keys[path]] if path is not None else node
        raise where.fail(f"{exc.key}: {exc.expected}", exc.got) from None
    if "hybrid.global_planner" in point:
        from vfplan_pin.io.ompl_names import global_planner_problem

        name = point["hybrid.global_planner"]
        try:
            why = global_planner_problem(name) if isinstance(name, str) else "an OMPL planner name"
        except ImportError:  # pragma: no cover - OMPL is a dependency
            why = None
        if why is not None:
            raise node[keys["hybrid.global_planner"]].fail(why, name)
    if "ellipsoids.kp" in point:
        kp = point["ellipsoids.kp"]
        if isinstance(kp, bool) or not isinstance(kp, (int, float)) or not (1.0 < kp < float("inf")):
            raise node[keys["ellipsoids.kp"]].fail("Kp > 1 for every ellipsoid", kp)


def load_sweep(path: str | Path, data_dir: str | None = None) -> SweepSpec:
    """Read and check a sweep file (every point included); raises :class:`InputError` naming the key."""
    from vfplan_pin.bench.mbm import OWN_METHODS
    from vfplan_pin.io.schema import Node, load_yaml

    p = Path(path)
    src = str(p)
    root = Node(load_yaml(p), src)
    root.mapping(_TOP_KEYS)
    name = root["name"].string()
    if not all(c.isalnum() or c in "_.-" for c in name) or name in (".", ".."):
        raise root["name"].fail("a plain name (letters, digits, '_', '.', '-'): it names the result folder", name)
    seed = root["seed"].integer(min_value=0) if root.get("seed") is not None else 0
    methods = tuple(n.string(OWN_METHODS) for n in root["methods"].sequence(min_len=1))
    if len(set(methods)) != len(methods):
        raise root["methods"].fail("distinct methods", list(methods))
    base = p.resolve().parent
    scenarios = _scenario_files(root.get("scenarios"), base)
    if root.get("data") is not None:
        d = Path(root["data"].string())
        data_dir = data_dir or str(d if d.is_absolute() else base / d)
    fams = _mbm_families(root.get("mbm"), data_dir)
    if not scenarios and not fams:
        raise root.fail("scenarios or mbm: at least one problem")
    pn = root["parameters"].mapping()
    axes, seen = _axes(pn)
    n_points = math.prod(len(a.values) for a in axes if a.values is not None)  # counted before anything is built
    n_points *= max({a.samples for a in axes if a.values is None}, default=1)
    n_runs = n_points * (len(scenarios) + sum(len(f.indices) for f in fams))
    if n_runs > MAX_RUNS:
        raise pn.fail(f"at most {MAX_RUNS:,} runs (points x problems)", f"{n_points:,} points, {n_runs:,} runs")
    points = _points(axes, seed, pn)
    for pt in points:
        _check_point(pt, pn, seen)
    return SweepSpec(name=name, source=src, seed=seed, methods=methods, scenarios=tuple(scenarios),
                     mbm=tuple(fams), axes=tuple(axes), points=tuple(points), budgets=_budgets(root.get("budgets")))


def _scenario_files(node, base: Path) -> list[str]:
    """The ``scenarios`` list: each file checked as ``vfplan plan`` checks it, before any run."""
    from vfplan_pin.io.scenario import build_problem, load_scenario

    out = []
    for n in node.sequence() if node is not None else []:
        f = Path(n.string())
        f = f if f.is_absolute() else base / f
        if not f.is_file():
            raise n.fail("a scenario file (relative to the sweep file)", str(f))
        sc = load_scenario(f)  # its own errors name its own file
        # robot, geometry, start, targets, a static scene: as vfplan plan checks them, before any run
        build_problem(sc).require_static("a sweep (every point is planned, as vfplan plan does)")
        out.append(str(f))
    return out


def _mbm_families(node, data_dir: str | None) -> list[MbmFamily]:
    """The ``mbm`` list: each family's data found and its first ``limit`` problems."""
    from vfplan_pin.io.mbm_robots import MBM_ROBOTS
    from vfplan_pin.io.moveit import problem_archive, resolve_data_dir

    fams = []
    for n in node.sequence() if node is not None else []:
        n.mapping({"robot", "family", "limit"})
        robot = n["robot"].string(tuple(sorted(MBM_ROBOTS)))
        try:
            data = resolve_data_dir(data_dir, robot)
            arch = problem_archive(robot, data)
        except InputError as exc:
            raise n["robot"].fail(f"MotionBenchMaker data for {robot} ({exc.expected})", exc.got) from None
        family = n["family"].string(tuple(arch.families()))
        limit = n["limit"].integer(min_value=1, max_value=100_000)
        fams.append(MbmFamily(robot, family, limit, str(data), tuple(arch.indices(family)[:limit])))
    return fams


def _axes(pn) -> tuple[list[Axis], dict[str, str]]:
    """The ``parameters`` mapping: its axes, and the file's key of each canonical path."""
    axes = []
    seen: dict[str, str] = {}
    for key, child in pn.items():
        try:
            canon = resolve_path(key)
        except ConfigError as exc:
            raise child.fail(exc.expected, exc.got) from None
        if canon in seen:
            raise child.fail(f"one entry per parameter ({seen[canon]} is {canon} too)", key)
        seen[canon] = key
        axes.append(dataclasses.replace(_axis(child, canon), path=canon))
    if not axes:
        raise pn.fail("at least one parameter to sweep")
    return axes, seen


def _budgets(node) -> dict[str, Any]:
    """The ``budgets`` mapping: each value by its :class:`~vfplan_pin.bench.mbm.settings.BenchSettings` rule."""
    from vfplan_pin.bench.mbm.settings import BenchSettings

    if node is None:
        return {}
    rules = rules_of(BenchSettings)
    out: dict[str, Any] = {}
    for k, child in node.mapping(set(_BUDGET_KEYS)).items():
        try:
            out[k] = rules[k].coerce(child.value)
        except RuleViolation:
            raise child.fail(rules[k].expected(), child.value) from None
    return out


# ----------------------------------------------------------------------
# one job: one point on one problem, every method
def _run_job(payload: tuple) -> list[dict]:
    """``(point id, point, problem, methods, seed, budgets)`` -> one row per method (plain data in, out)."""
    from vfplan_pin.bench import mbm

    pid, point, prob, methods, seed, budgets = payload
    if prob["kind"] == "mbm":
        settings = mbm.BenchSettings(robot=prob["robot"], data_dir=prob["data_dir"], methods=tuple(methods),
                                     seed=seed, **budgets)
        name = f"mbm/{prob['robot']}/{prob['family']}/{prob['index']:04d}"
        problem, goal, validity, checker = mbm.load_mbm_problem(prob["robot"], prob["family"], prob["index"],
                                                                prob["data_dir"])
        run_seed = mbm.problem_seed(seed, prob["robot"], prob["family"], prob["index"])
        if not validity["valid"]:
            return [{"point": pid, **point, "problem": name, "method": m, "status": "invalid_problem",
                     "success": False, "message": validity["reason"]} for m in methods]
    else:
        import yaml

        from vfplan_pin.io.scenario import build_problem, parse_scenario
        from vfplan_pin.model.collision import CollisionChecker

        sc = parse_scenario(yaml.safe_load(prob["text"]), source=prob["source"],
                            base_dir=Path(prob["source"]).parent)
        problem = build_problem(sc)
        settings = mbm.BenchSettings(robot=sc.robot, data_dir="", methods=tuple(methods), seed=seed)
        name, goal, run_seed = sc.name, None, sc.planner.seed
        checker = CollisionChecker(problem.robot, problem.obstacles, sc.allowed_contacts)
    robot = _robot_with_point(problem.robot, point)
    if robot is not problem.robot:
        problem = dataclasses.replace(problem, robot=robot)
    rows = []
    for m in methods:
        cfg = mbm.planner_config(problem, m, run_seed, settings) if prob["kind"] == "mbm" else problem.scenario.planner
        r = mbm.run_method(problem, m, run_seed, settings, checker, goal, config=apply_point(cfg, point))
        rows.append({"point": pid, **point, "problem": name, "method": m, **{k: r.get(k) for k in METRICS}})
    return rows


# ----------------------------------------------------------------------
# the run and its reports
def run_sweep(spec: SweepSpec, executor: Executor | None = None, out: str | Path | None = None,
              progress=None) -> list[dict]:
    """Run every (point, problem); write ``out`` (if given); the rows of ``sweep.csv``.

    Args:
        spec: A checked sweep (:func:`load_sweep`).
        executor: What runs the jobs (default: this process).
        out: Output folder (written at the end, whole; a previous sweep folder is replaced).
        progress: ``callable(done, total, rows)`` after each job.
    """
    from vfplan_pin.bench.executors import LocalExecutor
    from vfplan_pin.bench.mbm import init_worker

    executor = executor or LocalExecutor(1, initializer=init_worker)
    problems = spec.problems()
    payloads = [(k, pt, prob, spec.methods, spec.seed, spec.budgets)
                for k, pt in enumerate(spec.points) for prob in problems]
    jobs = [Job(f"{pl[0]}/{_problem_key(pl[2])}", pl) for pl in payloads]
    results: dict[int, list[dict]] = {}
    for n, outcome in enumerate(executor.run(_run_job, jobs)):
        if outcome.error is None:
            rows = list(outcome.result)  # type: ignore[call-overload]
        else:  # given up (its worker died every time): reported as such, per method
            k, pt = payloads[outcome.index][0], payloads[outcome.index][1]
            rows = [{"point": k, **pt, "problem": jobs[outcome.index].key, "method": m, "status": "not_run",
                     "success": False, "message": outcome.error} for m in spec.methods]
        results[outcome.index] = rows
        if progress:
            progress(n + 1, len(jobs), rows)
    all_rows = [r for i in range(len(jobs)) for r in results[i]]
    if out is not None:

        stats = summarize_points(spec, all_rows)
        write_result_dir(Path(out), {"sweep.csv": sweep_csv(spec, all_rows),
                                     "summary.md": summary_markdown(spec, stats),
                                     "sweep.html": sweep_html(spec, all_rows, stats)})
    return all_rows


def _problem_key(prob: dict) -> str:
    """``paper_task1`` (a scenario file's stem) or ``panda/box/3``: with the point id, a job's key."""
    if prob["kind"] == "mbm":
        return f"{prob['robot']}/{prob['family']}/{prob['index']}"
    return Path(prob["source"]).stem


def _median(v: list) -> float | None:
    v = [x for x in v if x is not None]
    return float(np.median(v)) if v else None


def _group_stats(rows: list[dict]) -> dict:
    ok = [r for r in rows if r.get("success")]
    return {"runs": len(rows), "solved": len(ok), "success_rate": len(ok) / len(rows) if rows else None,
            "median_time_s": _median([r.get("time_s") for r in ok]),
            "median_min_clearance_m": _median([r.get("min_clearance_m") for r in ok]),
            "median_joint_length_rad": _median([r.get("joint_length_rad") for r in ok]),
            "median_cartesian_length_m": _median([r.get("cartesian_length_m") for r in ok])}


def summarize_points(spec: SweepSpec, rows: list[dict]) -> list[dict]:
    """Per (point, method): the point's values and :func:`_group_stats`, sorted by success then time."""
    out = []
    for k, pt in enumerate(spec.points):
        for m in spec.methods:
            st = _group_stats([r for r in rows if r["point"] == k and r["method"] == m])
            out.append({"point": k, "params": pt, "method": m, **st})
    return sorted(out, key=lambda s: (-(s["success_rate"] or 0.0), s["median_time_s"] if s["median_time_s"]
                                      is not None else math.inf, s["point"], spec.methods.index(s["method"])))


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ""
    return str(v)


def sweep_csv(spec: SweepSpec, rows: list[dict]) -> str:
    """``sweep.csv``: ``point``, one column per swept parameter, ``problem``, ``method``, every metric."""
    cols = ["point", *(a.path for a in spec.axes), "problem", "method", *METRICS]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in cols])
    return buf.getvalue()


def _fmt(x, scale: float = 1.0, prec: int = 1, unit: str = "") -> str:
    return "-" if x is None else f"{x * scale:.{prec}f}{unit}"


def _fmt_time(x) -> str:
    from vfplan_pin.bench.mbm import fmt_time as f

    return f(x)


def summary_markdown(spec: SweepSpec, stats: list[dict]) -> str:
    """``summary.md``: one table row per (point, method), best first."""
    n_problems = len(spec.scenarios) + sum(len(f.indices) for f in spec.mbm)
    probs = [Path(s).stem for s in spec.scenarios] + [f"{f.robot}/{f.family} x{len(f.indices)}" for f in spec.mbm]
    lines = [f"# Sweep {spec.name}: {len(spec.points)} points x {n_problems} problems x {len(spec.methods)} methods",
             "", f"Problems: {', '.join(probs)}. Seed {spec.seed}. Success: the planner's own verdict (scenarios) "
             "or the goal configuration reached (MotionBenchMaker), and the path densified to 0.01 rad "
             "collision-free and within the limits under the bench's own checker. Medians over the successful "
             "runs; path length in joint space. Sorted by success, then median time.", "",
             "| rank | point | " + " | ".join(a.path for a in spec.axes) + " | method | solved | success | "
             "median time | median clearance | median path length |",
             "| --- | --- | " + " | ".join("---" for _ in spec.axes) + " | --- | --- | --- | --- | --- | --- |"]
    for rank, s in enumerate(stats, 1):
        vals = " | ".join(_cell(s["params"][a.path]) for a in spec.axes)
        lines.append(f"| {rank} | {s['point']} | {vals} | {s['method']} | {s['solved']}/{s['runs']} | "
                     f"{_fmt(s['success_rate'], 100, 0, ' %')} | {_fmt_time(s['median_time_s'])} | "
                     f"{_fmt(s['median_min_clearance_m'], 1e3, 1, ' mm')} | "
                     f"{_fmt(s['median_joint_length_rad'], 1, 2, ' rad')} |")
    return "\n".join(lines) + "\n"


def _marginals(spec: SweepSpec, rows: list[dict], axis: Axis) -> dict[str, list[tuple]]:
    """Per method, ``(value, success rate, median time)`` over every run with that value of ``axis``."""
    out: dict[str, list[tuple]] = {}
    values = sorted({r[axis.path] for r in rows if axis.path in r}, key=lambda v: (str(type(v)), v))
    for m in spec.methods:
        pts = []
        for v in values:
            st = _group_stats([r for r in rows if r["method"] == m and r.get(axis.path) == v])
            pts.append((v, st["success_rate"], st["median_time_s"]))
        out[m] = pts
    return out


def _axis_png(spec: SweepSpec, rows: list[dict], axis: Axis) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 3.4), dpi=90)
    ax1, ax2 = fig.subplots(1, 2)
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool)
                  for v in {r.get(axis.path) for r in rows if axis.path in r})
    for m, pts in _marginals(spec, rows, axis).items():
        xs = [p[0] for p in pts] if numeric else list(range(len(pts)))
        style = "o-" if axis.values is not None else "o"
        ax1.plot(xs, [np.nan if p[1] is None else 100 * p[1] for p in pts], style, label=m)
        ax2.plot(xs, [np.nan if p[2] is None else p[2] for p in pts], style, label=m)
        if not numeric:
            for ax in (ax1, ax2):
                ax.set_xticks(xs, [str(p[0]) for p in pts])
    for ax, what in ((ax1, "success rate [%]"), (ax2, "median time [s] (solved runs)")):
        ax.set_xlabel(axis.path)
        ax.set_ylabel(what)
        ax.grid(True, alpha=0.3)
        if numeric and axis.log_scale:
            from matplotlib.ticker import NullFormatter, ScalarFormatter

            ax.set_xscale("log")
            ax.xaxis.set_major_formatter(ScalarFormatter())
            ax.xaxis.set_minor_formatter(NullFormatter())
    ax1.set_ylim(-5, 105)
    ax1.legend(fontsize=8)
    fig.suptitle(f"{spec.name}: against {axis.path} (every other parameter and problem pooled)", fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def sweep_html(spec: SweepSpec, rows: list[dict], stats: list[dict]) -> str:
    """``sweep.html``: the plots (PNG, inlined as base64) and the summary table; opens offline."""
    import html

    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>sweep {html.escape(spec.name)}</title>",
             "<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse;font-size:13px}"
             "td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}</style></head><body>",
             f"<h1>Sweep {html.escape(spec.name)}</h1>",
             f"<p>{len(spec.points)} points, methods {html.escape(', '.join(spec.methods))}; "
             f"source {html.escape(spec.source)}.</p>"]
    try:
        import matplotlib  # noqa: F401

        have_mpl = True
    except ImportError:
        have_mpl = False
    for a in spec.axes:
        parts.append(f"<h2>{html.escape(a.path)}</h2>")
        if have_mpl:
            b64 = base64.b64encode(_axis_png(spec, rows, a)).decode("ascii")
            parts.append(f"<img alt='success rate and median time against {html.escape(a.path)}' "
                         f"src='data:image/png;base64,{b64}'>")
        else:
            parts.append("<p>(no plot: matplotlib is not installed; pip install vfplan-pin[plot])</p>")
        parts.append("<table><tr><th>value</th><th>method</th><th>success</th><th>median time [s]</th></tr>")
        for m, pts in _marginals(spec, rows, a).items():
            for v, sr, mt in pts:
                parts.append(f"<tr><td>{html.escape(_cell(v))}</td><td>{html.escape(m)}</td>"
                             f"<td>{_fmt(sr, 100, 0, ' %')}</td><td>{_fmt(mt, 1, 4)}</td></tr>")
        parts.append("</table>")
    parts.append("<h2>Points, best first</h2><table><tr><th>point</th>"
                 + "".join(f"<th>{html.escape(a.path)}</th>" for a in spec.axes)
                 + "<th>method</th><th>solved</th><th>median time [s]</th><th>median clearance [mm]</th>"
                   "<th>median path length [rad]</th></tr>")
    for s in stats:
        parts.append(f"<tr><td>{s['point']}</td>" + "".join(f"<td>{html.escape(_cell(s['params'][a.path]))}</td>"
                                                           for a in spec.axes)
                     + f"<td>{html.escape(s['method'])}</td><td>{s['solved']}/{s['runs']}</td>"
                       f"<td>{_fmt(s['median_time_s'], 1, 4)}</td><td>{_fmt(s['median_min_clearance_m'], 1e3, 1)}</td>"
                       f"<td>{_fmt(s['median_joint_length_rad'], 1, 2)}</td></tr>")
    parts.append("</table></body></html>\n")
    return "\n".join(parts)


# ----------------------------------------------------------------------
# command line
