"""Running the bench: one method on one problem (re-checked), one problem, the whole benchmark (resumable)."""

from __future__ import annotations

import dataclasses
import json
import os
import time
from pathlib import Path

import numpy as np

from vfplan_pin import api
from vfplan_pin.bench.executors import Executor, Job, LocalExecutor
from vfplan_pin.bench.mbm.peers import PYROBOPLAN_MISSING, pyroboplan_available, run_plain, run_pyroboplan
from vfplan_pin.bench.mbm.problems import _f, load_mbm_problem, recheck
from vfplan_pin.bench.mbm.report import log_to_sqlite, markdown_table, ompl_log_text, summarize
from vfplan_pin.bench.mbm.settings import CRASHED, BenchSettings, problem_seed
from vfplan_pin.engine.result import Status
from vfplan_pin.errors import InputError
from vfplan_pin.io.result_dir import check_result_dir, write_result_dir

__all__ = ["planner_config", "run_own", "run_method", "run_problem", "settings_from_dict", "run_bench",
           "check_out_dir", "check_counts", "init_worker"]

def planner_config(problem, method: str, seed: int, s: BenchSettings):
    """The planner parameters a bench run of ``method`` is given: the problem's, with the bench's budgets and seed."""
    from vfplan_pin.config import TerminationParams

    cfg = problem.planner
    term = TerminationParams(max_iterations=s.max_iterations, stall_window=cfg.termination.stall_window,
                             stall_tolerance=cfg.termination.stall_tolerance, max_time_s=s.vf_time_s)
    hyb = dataclasses.replace(cfg.hybrid, time_limit_s=s.time_limit_s, max_replans=s.max_replans,
                              ompl_iterations=s.ompl_iterations if s.ompl_iterations > 0 else None)
    return cfg.replace(seed=seed, termination=term, hybrid=hyb)


def run_own(problem, method: str, seed: int, s: BenchSettings, config=None) -> tuple[np.ndarray, dict]:
    """One of our methods on one problem, timed; ``config`` (default: the bench's budgets) is what it is given."""
    if config is None:
        config = planner_config(problem, method, seed, s)
    planner = api.make_planner(problem, method, config=config)
    from vfplan_pin.model.fast_validity import existing_fast_validity

    # the sphere filter's counters on the planner's checker (shared by the methods run on this problem)
    fv = existing_fast_validity(getattr(planner, "checker", None))
    n0 = (fv.states, fv.coal_states) if fv is not None else (0, 0)
    t0 = time.perf_counter()
    res = planner.plan(problem.start, problem.targets)
    # the plan, without the reported-clearance pass that follows it (distances; check_time_s, reported apart)
    wall = time.perf_counter() - t0 - res.check_time_s
    info = res.info.metrics() if res.info is not None else {}  # what the method measured, from the result alone
    vf_loop = info.get("vf_layer", True)  # the VF loop ran (vf, vf-exact, hybrid), not the global path alone
    counted = (lambda key: int(info[key]) if key in info else None)  # noqa: E731 - summed over the solves
    return res.path, {
        "status": str(res.status),
        "reported_success": bool(res.success),
        "time_s": wall,
        "compute_time_s": float(res.compute_time_s),
        "iterations": int(res.iterations) if vf_loop else None,
        "replans": counted("replans") if vf_loop else None,
        "time_per_iteration_us": res.time_per_iteration_us,
        "ompl_time_s": float(info["ompl_time_s"]) if "ompl_time_s" in info else None,
        "ompl_solves": counted("ompl_solves"),
        "ompl_iterations": counted("ompl_iterations") if s.ompl_iterations > 0 else None,
        "ompl_budget_exhausted": counted("ompl_budget_exhausted"),
        "time_cap_hit": bool(counted("ompl_time_cap_hits")) or res.status is Status.TIME_LIMIT,
        "clearance_report_time_s": float(res.check_time_s),
        "message": res.message,
        # states the sphere filter classified during the plan, and of those, how many Coal decided
        "sphere_states": fv.states - n0[0] if fv is not None else None,
        "coal_states": fv.coal_states - n0[1] if fv is not None else None,
    }



def run_problem(settings: BenchSettings, family: str, index: int) -> dict:
    """Check one problem and run every method on it; a JSON-ready record."""
    seed = problem_seed(settings.seed, settings.robot, family, index)
    problem, goal, validity, checker = load_mbm_problem(settings.robot, family, index, settings.data_dir)
    rec = {"family": family, "index": index, "seed": seed, **validity, "runs": {}}
    if not validity["valid"]:
        return rec
    for m in settings.methods:
        rec["runs"][m] = run_method(problem, m, seed, settings, checker, goal)
    return rec


def run_method(problem, method: str, seed: int, settings: BenchSettings, checker, goal: np.ndarray | None,
               config=None) -> dict:
    """One method on one problem, re-checked with the bench's own ``checker``; a JSON-ready run record.

    ``goal``: the goal configuration the path must end at; ``None`` (a scenario, whose targets are
    end-effector positions): the path's own end stands for it, and the planner must report success.
    ``config``: our methods' planner config (default :func:`planner_config`'s).  A method that raises
    is a failed run (status ``crashed``), reported, not a crashed benchmark.
    """
    try:
        if method == "pyroboplan":
            if goal is None:
                raise ValueError("pyroboplan plans to a goal configuration")
            path, r = run_pyroboplan(problem, goal, checker, seed, settings)
        elif method == "plain":
            path, r = run_plain(problem, seed, settings)
        else:
            path, r = run_own(problem, method, seed, settings, config=config)
    except Exception as exc:
        path, r = None, {"status": CRASHED, "reported_success": False, "time_s": None, "compute_time_s": None,
                         "iterations": None, "replans": None, "time_per_iteration_us": None,
                         "ompl_time_s": None, "time_cap_hit": False,
                         "message": f"{type(exc).__name__}: {str(exc)[:200]}"}
    q = np.zeros((0, problem.robot.nq)) if path is None else np.asarray(path, float)
    end = goal if goal is not None else (q[-1] if len(q) else np.zeros(problem.robot.nq))
    chk = recheck(problem.robot, checker, q, end)
    r.update(chk)
    r["success"] = bool(chk["collision_free"] and chk["within_limits"] and chk["at_goal"]
                        and (goal is not None or r["reported_success"]))
    r["time_s"] = _f(r["time_s"])
    return r


def _task(args: tuple) -> dict:
    """One job of the bench: ``(settings as a dict, family, index)``, plain data only; its record."""
    settings, family, index = args
    if isinstance(settings, dict):
        settings = settings_from_dict(settings)
    return run_problem(settings, family, index)


def settings_from_dict(d: dict) -> BenchSettings:
    """The :class:`BenchSettings` of :meth:`BenchSettings.as_dict` (what a job carries)."""
    return BenchSettings(**{**d, "methods": tuple(d["methods"])})


def init_worker() -> None:
    """A worker process's set-up: OMPL's leak warnings at exit silenced."""
    from vfplan_pin.adapters.ompl import silence_leak_warnings

    silence_leak_warnings()



def check_out_dir(out: Path) -> None:
    """``--out``: absent, empty or a folder vfplan wrote (:func:`~vfplan_pin.io.result_dir.check_result_dir`)."""
    check_result_dir(out)


def check_counts(limit: int | None, workers: int) -> None:
    """``--limit`` and ``--workers``: integers >= 1 (:class:`~vfplan_pin.errors.InputError` otherwise)."""
    if limit is not None and limit < 1:
        raise InputError("<command line>", "--limit", "an integer >= 1", limit)
    if workers < 1:
        raise InputError("<command line>", "--workers", "an integer >= 1", workers)


def _checkpoint_path(out: Path) -> Path:
    return out.parent / f".{out.name}.partial.jsonl"


def _open_checkpoint(ckpt: Path | None, header: dict, resume: bool, outp: Path | None) -> dict[tuple[str, int], dict]:
    """The problems an interrupted run finished (``resume``), or a new checkpoint holding ``header``.

    Raises:
        InputError: a checkpoint without ``resume``, or one of other settings.
    """
    done: dict[tuple[str, int], dict] = {}
    if ckpt is not None and ckpt.exists():
        if not resume:
            raise InputError("<command line>", "--out", f"no unfinished run there, or --resume (found {ckpt.name})",
                             str(outp))
        lines = ckpt.read_text(encoding="utf-8").splitlines()
        if not lines or json.loads(lines[0]) != json.loads(json.dumps(header)):
            raise InputError("<command line>", "--resume", "the same settings as the interrupted run", str(ckpt))
        for line in lines[1:]:
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:  # a line cut by the interruption
                continue
            done[(rec["family"], int(rec["index"]))] = rec
    elif ckpt is not None:
        ckpt.parent.mkdir(parents=True, exist_ok=True)
        ckpt.write_text(json.dumps(header) + "\n", encoding="utf-8")
    return done


def run_bench(settings: BenchSettings, families: list[str] | None = None, limit: int | None = None,
              workers: int = 1, out: str | Path | None = None, progress=None, resume: bool = False,
              executor: Executor | None = None) -> dict:
    """Run the benchmark; write ``out`` (if given); the summary (``results.json`` content).

    Nothing half-written: every finished problem is appended to a checkpoint
    file beside ``out`` (``.<out>.partial.jsonl``); the result folder itself is
    written at the end, all at once (temporary folder, then rename), and the
    checkpoint removed.  Interrupted, the run leaves no result folder (or the
    previous complete one) and its checkpoint; ``resume=True`` then skips the
    problems already done, with identical results.

    Args:
        settings: Robot, data, methods, seed, budgets.
        families: Family names (default: all, sorted).
        limit: First ``limit`` problems of each family (default: all).
        workers: Processes (``spawn`` context); 1 runs in this process.
        out: Output folder.
        progress: ``callable(done, total, record)`` after each problem (``executor.counts`` has the
            retries and the ETA).
        resume: Continue from ``out``'s checkpoint (same settings required).
        executor: What runs the problems (:mod:`vfplan_pin.bench.executors`); default a
            :class:`~vfplan_pin.bench.executors.LocalExecutor` of ``workers`` processes.  A problem
            whose worker died every time it was tried is not checkpointed (``--resume`` tries it
            again) and is listed in ``failed_jobs``.
    """
    from vfplan_pin.io.moveit import problem_archive

    arch = problem_archive(settings.robot, settings.data_dir)
    known = arch.families()
    fams = known if not families else list(families)
    for f in fams:
        if f not in known:
            raise InputError("<command line>", "--families", f"families of {settings.robot}: {', '.join(known)}", f)
    check_counts(limit, workers)
    outp = Path(out) if out is not None else None
    if outp is not None:
        check_out_dir(outp)
    skipped: dict[str, str] = {}
    if "pyroboplan" in settings.methods and not pyroboplan_available():
        skipped["pyroboplan"] = PYROBOPLAN_MISSING
    run_settings = dataclasses.replace(settings, methods=tuple(m for m in settings.methods if m not in skipped))
    all_tasks = [(run_settings, f, i) for f in fams for i in arch.indices(f)[:limit]]
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    header = {"settings": dataclasses.asdict(run_settings), "families": fams, "limit": limit}
    ckpt = _checkpoint_path(outp) if outp is not None else None
    done = _open_checkpoint(ckpt, header, resume, outp)
    tasks = [t for t in all_tasks if (t[1], t[2]) not in done]
    t0 = time.perf_counter()
    new: dict[tuple[str, int], dict] = {}

    def record(rec: dict, k: int) -> None:
        new[(rec["family"], int(rec["index"]))] = rec
        if ckpt is not None:
            with open(ckpt, "a", encoding="utf-8") as fh:
                fh.write(json.dumps(rec, allow_nan=True) + "\n")
                fh.flush()
                os.fsync(fh.fileno())
        if progress:
            progress(len(done) + k + 1, len(all_tasks), rec)

    if executor is None:
        executor = LocalExecutor(workers, initializer=init_worker)
    jobs = [Job(f"{f}/{i}", (s.as_dict(), f, i)) for s, f, i in tasks]
    failed: list[dict] = []
    for k, outcome in enumerate(executor.run(_task, jobs)):
        _, f, i = tasks[outcome.index]
        if outcome.error is None:
            record(outcome.result, k)  # type: ignore[arg-type]
            continue
        rec = {"family": f, "index": i, "seed": problem_seed(settings.seed, settings.robot, f, i), "valid": False,
               "reason": f"not run: {outcome.error}", "start_clearance_m": None, "goal_clearance_m": None,
               "runs": {}}
        new[(f, i)] = rec  # reported, not checkpointed: --resume tries it again
        failed.append({"family": f, "index": i, "error": outcome.error})
        if progress:
            progress(len(done) + k + 1, len(all_tasks), rec)
    wall = time.perf_counter() - t0
    records = [done.get((f, i)) or new[(f, i)] for _, f, i in all_tasks]
    summary = summarize(records, settings, fams, skipped, wall)
    summary["settings_workers"] = workers
    summary["resumed_problems"] = len(done)
    summary["failed_jobs"] = failed
    summary["settings_executor"] = executor.describe()
    if outp is not None:
        import tempfile


        with tempfile.TemporaryDirectory(prefix=".bench-", dir=outp.parent) as tmp:
            log = Path(tmp) / "benchmark.log"
            log.write_text(ompl_log_text(summary), encoding="utf-8")
            summary["sqlite_tables"] = log_to_sqlite(log, Path(tmp) / "benchmark.db")
            files: dict[str, str | bytes] = {"results.md": markdown_table(summary),
                     "results.json": json.dumps(summary, indent=1, allow_nan=False) + "\n",
                     "benchmark.log": log.read_text(encoding="utf-8"),
                     "benchmark.db": (Path(tmp) / "benchmark.db").read_bytes()}
            write_result_dir(outp, files)  # replaces a previous complete bench folder whole
        if ckpt is not None and ckpt.exists() and not failed:  # kept with failed jobs: --resume runs them
            ckpt.unlink()
    return summary

