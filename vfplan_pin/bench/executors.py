"""Where a benchmark's jobs run: this process, a local process pool, or Ray.

A **job** is plain data: a key (``"box/3"``, for messages and fault injection)
and a payload that a module-level function turns into a JSON-ready record.  No
Pinocchio, Coal or OMPL object crosses a process boundary; every worker builds
its own from the payload.  An executor runs a list of jobs and yields one
:class:`Outcome` per job, in the order they finish::

    ex = make_executor("local", workers=2)
    for out in ex.run(run_one, jobs):
        ...  # out.index, out.result (or out.error when the job was given up)

* :class:`LocalExecutor` (``--executor local``, the default): ``workers == 1``
  runs the jobs here, one after the other; more runs them in a
  ``concurrent.futures.ProcessPoolExecutor`` of spawned processes.  A worker
  that dies mid-job breaks that pool; the unfinished jobs are then run again in
  a new one.  Which job killed the worker is found by the marker file each job
  leaves when it starts: the jobs that had started but not finished are re-run
  one at a time (a pool of one), so a job that kills its worker every time is
  identified and given up after ``max_retries`` deaths, without charging the
  jobs that merely ran beside it.
* :class:`RayExecutor` (``--executor ray``): one Ray task per job, with Ray's
  own ``max_retries`` for a worker that dies; a local Ray is started with
  ``num_cpus = workers`` (no dashboard, no usage statistics, on 127.0.0.1)
  unless ``address`` names a running cluster.  Ray is an optional extra
  (``pip install vfplan-pin[cluster]``).

Either way a job's result is taken once: a retried job's first attempt left no
result, so nothing is lost or counted twice.  The seeds come from the payload,
never from the worker, so the results do not depend on the executor.

For tests, ``VFPLAN_FAULT_JOB=KEY`` and ``VFPLAN_FAULT_MARK=FILE`` (read by
the process that runs the executor, handed to the workers with the jobs) make
the worker that starts job ``KEY`` exit at once (``os._exit``) the first time,
that is while ``FILE`` does not exist (it is created first); only in a worker
process, never in the process that runs the executor.  ``VFPLAN_JOB_STARTED=DIR``
(handed over the same way) makes every job attempt in a worker leave an empty
file ``DIR/<key with / as _>.<attempt>.<worker pid>`` when it starts, after its
attempt was counted: ``tests/test_ray_cluster.py`` waits for one from a worker
of the node it then stops.

On a cluster (``address``), the attempt counter (a Ray actor) is placed on the
driver's own node, so that losing another node loses only the tasks running
there, which Ray runs again elsewhere (``max_retries``).
"""

from __future__ import annotations

import importlib.util
import os
import signal
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vfplan_pin.errors import InputError

__all__ = [
    "EXECUTORS",
    "RAY_MISSING",
    "Job",
    "Outcome",
    "JobCounts",
    "Executor",
    "LocalExecutor",
    "RayExecutor",
    "ray_available",
    "make_executor",
]

#: The ``--executor`` names.
EXECUTORS: tuple[str, ...] = ("local", "ray")
#: What to do without Ray (the ``--executor ray`` error).
RAY_MISSING = "the optional Ray extra, not installed: pip install 'vfplan-pin[cluster]'"
#: Deaths of its worker after which a job is given up.
MAX_RETRIES = 3
FAULT_JOB_ENV = "VFPLAN_FAULT_JOB"
FAULT_MARK_ENV = "VFPLAN_FAULT_MARK"
STARTED_ENV = "VFPLAN_JOB_STARTED"
_IN_WORKER = False  # set in worker processes (fault injection happens only there)


@dataclass(frozen=True)
class Job:
    """One unit of work: plain, picklable data only.

    Attributes:
        key: A short name (``"box/3"``), unique in a run.
        payload: The function's argument (tuples, dicts, strings, numbers).
    """

    key: str
    payload: object


@dataclass(frozen=True)
class Outcome:
    """What became of one job.

    Attributes:
        index: The job's position in the list given to :meth:`Executor.run`.
        result: The function's return value (``None`` when the job was given up).
        error: Why the job was given up (``None`` on success).
        attempts: Times the job was started.
    """

    index: int
    result: object = None
    error: str | None = None
    attempts: int = 1


@dataclass
class JobCounts:
    """Live counters of a run, for progress output.

    Attributes:
        total: Jobs in the run.
        done: Jobs with a result.
        failed: Jobs given up (their worker died ``max_retries + 1`` times).
        retried: Job starts that were repeats (a worker died, or a pool broke under it).
        worker_deaths: Worker processes (or Ray task attempts) that died.
    """

    total: int
    done: int = 0
    failed: int = 0
    retried: int = 0
    worker_deaths: int = 0
    t0: float = field(default_factory=time.perf_counter)

    def eta_s(self) -> float | None:
        """Estimated seconds left, from this run's rate so far (``None`` before the first result)."""
        finished = self.done + self.failed
        if finished == 0:
            return None
        return (time.perf_counter() - self.t0) / finished * max(self.total - finished, 0)

    def text(self) -> str:
        """``"12/40 done, 1 retried, 0 failed, ETA 1m05s"``."""
        eta = self.eta_s()
        return (f"{self.done}/{self.total} done, {self.retried} retried, {self.failed} failed, "
                f"ETA {'?' if eta is None else _duration(eta)}")


def _duration(s: float) -> str:
    s = int(round(s))
    if s < 60:
        return f"{s}s"
    if s < 3600:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s // 3600}h{s % 3600 // 60:02d}m"


#: The driver's test hooks, handed to the workers with each job: ``(fault job, fault mark, started folder)``.
Hooks = tuple[str | None, str | None, str | None]


def _fault_hook() -> Hooks:
    """``($VFPLAN_FAULT_JOB, $VFPLAN_FAULT_MARK, $VFPLAN_JOB_STARTED)`` of the driver (see the module docstring)."""
    return os.environ.get(FAULT_JOB_ENV), os.environ.get(FAULT_MARK_ENV), os.environ.get(STARTED_ENV)


def _mark_started(key: str, attempt: int, fault: Hooks) -> None:
    """The test hook: leave ``<started folder>/<key>.<attempt>.<pid>`` (see the module docstring)."""
    folder = fault[2]
    if _IN_WORKER and folder:
        Path(folder, f"{key.replace('/', '_')}.{attempt}.{os.getpid()}").touch()


def _maybe_die(key: str, fault: Hooks) -> None:
    """The test hook: exit this worker process on job ``fault[0]``, once (see the module docstring)."""
    job, mark, _ = fault
    if not _IN_WORKER or job != key or not mark:
        return
    try:
        fd = os.open(mark, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return
    os.close(fd)
    os._exit(17)


def _exit_quietly(signum, frame) -> None:  # pragma: no cover - runs in a pool worker
    os._exit(130)


def _worker_init(initializer: Callable[[], None] | None) -> None:
    global _IN_WORKER
    _IN_WORKER = True
    # a Ctrl-C at the terminal reaches the whole process group: the driver reports it, a worker just ends
    # (no traceback of its own; the pool breaks and the driver, interrupted too, stops waiting for it)
    signal.signal(signal.SIGINT, _exit_quietly)
    if initializer is not None:
        initializer()


def _call_local(fn: Callable, job: Job, index: int, marks: str, fault: Hooks) -> object:
    """One job in a pool worker: leave the "started" marker, then run it."""
    Path(marks, str(index)).touch()
    _mark_started(job.key, len(list(Path(marks).parent.glob(f"*/{index}"))), fault)
    _maybe_die(job.key, fault)
    return fn(job.payload)


class Executor:
    """Runs jobs; one :class:`Outcome` per job, as they finish.

    Attributes:
        name: ``local`` or ``ray``.
        workers: Parallel workers.
        counts: The counters of the current (or last) :meth:`run`.
    """

    name = "executor"

    def __init__(self, workers: int = 1, *, max_retries: int = MAX_RETRIES,
                 initializer: Callable[[], None] | None = None):
        if workers < 1:
            raise InputError("<command line>", "--workers", "an integer >= 1", workers)
        self.workers = int(workers)
        self.max_retries = int(max_retries)
        self.initializer = initializer
        self.counts = JobCounts(0)

    def run(self, fn: Callable[[Any], Any], jobs: Sequence[Job]) -> Iterator[Outcome]:
        """Run ``fn(job.payload)`` for every job (``fn`` a module-level function)."""
        raise NotImplementedError

    def describe(self) -> str:
        """One line for the log: what runs the jobs."""
        return self.name

    def open(self) -> None:
        """Connect or start what runs the jobs (:class:`RayExecutor`: Ray), so that a bad address fails early."""

    def close(self) -> None:
        """Release what :meth:`open` took (:class:`RayExecutor`: a Ray it started is shut down)."""

    def __enter__(self) -> Executor:
        self.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class LocalExecutor(Executor):
    """This process (``workers == 1``) or a pool of spawned processes that survives dead workers."""

    name = "local"

    def run(self, fn: Callable[[Any], Any], jobs: Sequence[Job]) -> Iterator[Outcome]:
        """Run ``fn`` on every job, here or in the pool; each job's :class:`Outcome`, as jobs finish."""
        self.counts = c = JobCounts(len(jobs))
        if self.workers == 1 or len(jobs) <= 1:
            for i, job in enumerate(jobs):
                res = fn(job.payload)
                c.done += 1
                yield Outcome(i, res)
            return
        import concurrent.futures as cf  # here, not with the module: `vfplan --help` imports this module
        import multiprocessing as mp

        fault = _fault_hook()
        pending = set(range(len(jobs)))
        attempts = dict.fromkeys(pending, 0)
        deaths = dict.fromkeys(pending, 0)
        suspects: set[int] = set()  # started but unfinished when a pool of several broke: re-run one at a time
        idle_breaks = 0
        ctx = mp.get_context("spawn")
        with tempfile.TemporaryDirectory(prefix="vfplan-jobs-") as tmp:
            rnd = 0
            while pending:
                rnd += 1
                batch = sorted(suspects & pending) if suspects else sorted(pending)
                size = 1 if suspects else min(self.workers, len(batch))
                marks = Path(tmp, str(rnd))
                marks.mkdir()
                broken = False
                finished_this_round = 0
                with cf.ProcessPoolExecutor(size, mp_context=ctx, initializer=_worker_init,
                                            initargs=(self.initializer,)) as pool:
                    futs = {pool.submit(_call_local, fn, jobs[i], i, str(marks), fault): i for i in batch}
                    for fut in cf.as_completed(futs):
                        i = futs[fut]
                        try:
                            res = fut.result()
                        except cf.process.BrokenProcessPool:
                            broken = True
                            continue
                        self._started(i, attempts)
                        pending.discard(i)
                        suspects.discard(i)
                        finished_this_round += 1
                        c.done += 1
                        yield Outcome(i, res, attempts=attempts[i])
                if not broken:
                    continue
                c.worker_deaths += 1
                started = {i for i in batch if i in pending and (marks / str(i)).exists()}
                for i in started:
                    self._started(i, attempts)
                if size == 1 and len(started) == 1:  # alone in its pool: this job killed its worker
                    (i,) = started
                    deaths[i] += 1
                    if deaths[i] > self.max_retries:
                        pending.discard(i)
                        suspects.discard(i)
                        c.failed += 1
                        yield Outcome(i, None, f"its worker process died {deaths[i]} times", attempts[i])
                    continue
                suspects = started if size > 1 else suspects
                idle_breaks = 0 if (started or finished_this_round) else idle_breaks + 1
                if idle_breaks > self.max_retries:  # pools die before any job starts: give the rest up
                    for i in sorted(pending):
                        c.failed += 1
                        yield Outcome(i, None, "the worker processes died before starting it", attempts[i])
                    pending.clear()


    def _started(self, i: int, attempts: dict[int, int]) -> None:
        """Count a start of job ``i`` (a repeat is a retry)."""
        attempts[i] += 1
        if attempts[i] > 1:
            self.counts.retried += 1


def ray_available() -> bool:
    """Is the optional ``ray`` package importable?"""
    return importlib.util.find_spec("ray") is not None


def _ray_job(fn: Callable, job: Job, counter, fault: Hooks, init: Callable[[], None] | None) -> tuple[object, int]:
    """One job in a Ray worker: count the attempt (on the driver's counter actor), then run it."""
    import ray

    global _IN_WORKER
    _IN_WORKER = True
    attempt = int(ray.get(counter.start.remote(job.key)))  # first: an attempt lost in the initializer counts
    _mark_started(job.key, attempt, fault)
    if init is not None:
        init()
    _maybe_die(job.key, fault)
    return fn(job.payload), attempt


class _AttemptCounter:
    """A Ray actor: how many times each job was started (a retry is a start after the first)."""

    def __init__(self) -> None:
        self.starts: dict[str, int] = {}

    def start(self, key: str) -> int:
        self.starts[key] = self.starts.get(key, 0) + 1
        return self.starts[key]

    def repeats(self) -> int:
        return sum(n - 1 for n in self.starts.values())


class RayExecutor(Executor):
    """One Ray task per job (``max_retries`` for dead workers), on a local Ray or the cluster at ``address``.

    Args:
        workers: ``num_cpus`` of the local Ray it starts (with ``address``: ignored, the cluster's own).
        address: A running cluster (``HOST:PORT``, ``ray://HOST:PORT`` or ``auto``); ``None``: start one.
        max_retries: Ray's task retries on a dead worker.
        initializer: Run once per worker process before its first job.
    """

    name = "ray"

    def __init__(self, workers: int = 1, *, address: str | None = None, max_retries: int = MAX_RETRIES,
                 initializer: Callable[[], None] | None = None):
        super().__init__(workers, max_retries=max_retries, initializer=initializer)
        if not ray_available():
            raise InputError("<command line>", "--executor", RAY_MISSING, "ray")
        self.address = address
        self._ray: Any = None  # the ray module, once open
        self._owns_ray = False

    def describe(self) -> str:
        """Where the jobs run, in words (for the results)."""
        return f"ray at {self.address}" if self.address else f"ray (local, num_cpus={self.workers})"

    def open(self) -> None:
        """Connect to Ray (or start a local one)."""
        if self._ray is None:
            self._ray, self._owns_ray = self._start()

    def close(self) -> None:
        """Shut down the Ray this executor started (a cluster it only joined is left running)."""
        if self._ray is not None and self._owns_ray:
            self._ray.shutdown()
        self._ray, self._owns_ray = None, False

    def _start(self):
        import logging

        import ray

        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
        if ray.is_initialized():
            return ray, False
        kwargs: dict = {"include_dashboard": False, "log_to_driver": False, "logging_level": logging.ERROR,
                        "configure_logging": False}
        if self.address:
            try:
                ray.init(address=self.address, **kwargs)
            except Exception as exc:  # ConnectionError, ValueError, ... of an unreachable or bad address
                raise InputError("<command line>", "--address", f"a running Ray cluster ({type(exc).__name__}: "
                                 f"{str(exc).splitlines()[0] if str(exc) else ''})", self.address) from None
        else:
            # the workers import this very vfplan_pin (not another install of it), whatever their cwd
            root = str(Path(__file__).resolve().parents[2])
            path = os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH", "")) if p)
            ray.init(num_cpus=self.workers, _node_ip_address="127.0.0.1", object_store_memory=100 * 2**20,
                     runtime_env={"env_vars": {"PYTHONPATH": path, "RAY_USAGE_STATS_ENABLED": "0"}}, **kwargs)
        return ray, True

    def run(self, fn: Callable[[Any], Any], jobs: Sequence[Job]) -> Iterator[Outcome]:
        """Run ``fn`` on every job as Ray tasks; each job's :class:`Outcome`, as jobs finish."""
        self.counts = c = JobCounts(len(jobs))
        if not jobs:
            return
        opened_here = self._ray is None
        self.open()
        ray = self._ray
        try:
            from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

            # on the driver's node: the counter outlives the loss of any other node of a cluster
            here = NodeAffinitySchedulingStrategy(ray.get_runtime_context().get_node_id(), soft=False)
            counter = ray.remote(num_cpus=0, scheduling_strategy=here)(_AttemptCounter).remote()
            init = self.initializer

            def job_fn(f, job, cnt, fault):  # defined here: Ray pickles it by value, the initializer with it
                return _ray_job(f, job, cnt, fault, init)

            task = ray.remote(num_cpus=1, max_retries=self.max_retries)(job_fn)
            fault = _fault_hook()
            refs = {task.remote(fn, job, counter, fault): i for i, job in enumerate(jobs)}
            while refs:
                ready, _ = ray.wait(list(refs), num_returns=1, timeout=1.0)
                c.retried = int(ray.get(counter.repeats.remote()))
                for ref in ready:
                    i = refs.pop(ref)
                    try:
                        res, attempt = ray.get(ref)
                    except (ray.exceptions.WorkerCrashedError, ray.exceptions.NodeDiedError,
                            ray.exceptions.LocalRayletDiedError) as exc:
                        c.failed += 1
                        yield Outcome(i, None, f"its Ray worker died {self.max_retries + 1} times "
                                      f"({type(exc).__name__})", self.max_retries + 1)
                        continue
                    except ray.exceptions.RayTaskError as exc:  # the job raised: as the local pool does
                        raise exc.as_instanceof_cause() from None
                    c.done += 1
                    c.worker_deaths += attempt - 1
                    yield Outcome(i, res, attempts=attempt)
            c.retried = int(ray.get(counter.repeats.remote()))
        finally:
            if opened_here:
                self.close()


def make_executor(name: str, workers: int = 1, *, address: str | None = None,
                  initializer: Callable[[], None] | None = None, max_retries: int = MAX_RETRIES) -> Executor:
    """The executor called ``name`` (``local`` or ``ray``); bad input raises :class:`InputError`."""
    if name not in EXECUTORS:
        raise InputError("<command line>", "--executor", f"one of: {', '.join(EXECUTORS)}", name)
    if address is not None and name != "ray":
        raise InputError("<command line>", "--address", "only with --executor ray", address)
    if address is not None and not address.strip():
        raise InputError("<command line>", "--address", "HOST:PORT, ray://HOST:PORT or auto", address)
    if name == "ray":
        return RayExecutor(workers, address=address, initializer=initializer, max_retries=max_retries)
    return LocalExecutor(workers, initializer=initializer, max_retries=max_retries)
