"""``vfplan bench mbm``: every method on the MotionBenchMaker problems, re-checked with Coal.

For one robot (Panda or UR5) and the chosen scene families, each problem is
read from the data's ``problems.tar.bz2`` (in place; :mod:`vfplan_pin.io.moveit`),
made into a :class:`~vfplan_pin.engine.problem.Problem` from :func:`~vfplan_pin.io.moveit.mbm_robot`
(no robot or scenario file involved) and:

1. **checked**: a problem counts only when its start and goal are within the
   joint limits and collision-free under our exact Coal model (robot against
   the scene, and self-collision with the data's SRDF pairs disabled);
2. **planned** by every method on the same problem: ``vf``, ``vf-exact``,
   ``hybrid``, ``ompl`` (:data:`vfplan_pin.registry.METHODS`, through
   :func:`~vfplan_pin.api.make_planner`) and, if installed, ``pyroboplan`` (its RRT-Connect,
   on the same robot model and the same Coal scene, our checker's
   ``GeometryModel``, at the same 0.01 rad motion-check resolution and a
   budget of about the same time as OMPL's; its path is not shortcut, see
   :func:`~vfplan_pin.bench.mbm.peers.run_pyroboplan`);
3. **re-checked** here, whatever the method claims: the path is densified to
   <= 0.01 rad (:func:`vfplan_pin.model.paths.densify`) and every configuration is
   tested with :meth:`CollisionChecker.path_clearance` and the joint limits; a
   run succeeds when that passes and the path ends within 0.01 rad (every
   joint) of the goal.

The parts: :mod:`~vfplan_pin.bench.mbm.settings` (the names and the budgets),
:mod:`~vfplan_pin.bench.mbm.problems` (one problem, the re-check),
:mod:`~vfplan_pin.bench.mbm.peers` (the ``plain`` floor and pyroboplan),
:mod:`~vfplan_pin.bench.mbm.runner` (running methods, problems and the whole
benchmark, resumable) and :mod:`~vfplan_pin.bench.mbm.report` (statistics, Markdown,
OMPL's log format, SQLite); the command is :mod:`vfplan_pin.cli.bench`.

Outputs in ``--out DIR``: ``results.md`` (printed too), ``results.json``
(``{"robot", "valid_problems", "methods": {M: {"success_rate",
"median_time_s", "p95_time_s", ..., "families": {F: {...}}}}, "problems":
[...]}``), ``benchmark.log`` in OMPL's benchmark log format (one experiment,
one run per valid problem and method) and ``benchmark.db``, the SQLite
database ``ompl.tools.readBenchmarkLog`` makes of it (for Planner Arena).

Times are wall-clock seconds of the planner's ``plan`` call (for ``ompl``
that includes ``plan_global``'s certification), less its reported-clearance
pass (the distances that fill ``PlanResult.clearance_m``, ``check_time_s``,
recorded apart as ``clearance_report_time_s``); medians and 95th percentiles
are over the successful runs.  ``plain`` (:func:`~vfplan_pin.bench.mbm.peers.run_plain`) is the floor:
RRTConnect and ``simplifyMax`` with boolean checks and no certification, what
a plain script on the same libraries does.

**Budgets are counted in iterations, not seconds**, so that a result does not
depend on the machine's speed or load: the VF methods stop after
``--max-iterations`` steps (or on a stall), each OMPL solve (``ompl``, and
every global plan of ``hybrid``) after ``--ompl-iterations`` RRTConnect
iterations (termination-condition polls, :attr:`HybridParams.ompl_iterations
<vfplan_pin.config.HybridParams.ompl_iterations>` handed to
:func:`~vfplan_pin.adapters.ompl.global_plan.plan_global`; measured here, where nothing is
found, with broad-phase boolean checks at MoveIt's resolution: 1,500 iterations
last about 0.15 s; the default 20,000 about 2 s, of the order of the anchors'
budgets of 5 s), and pyroboplan after ``--peer-iterations`` RRT iterations
(1000 = 1.4-2.1 s here).  ``--time-limit`` is only a wall-clock safety cap per
plan (30 s); a run that reaches it (or the VF wall-clock budget, ``vf_time_s``)
is flagged (``time_cap_hit``) and is the only kind whose outcome can depend on timing.

A run's ``status`` is a :class:`~vfplan_pin.engine.result.Status` value
(``reached``, ``stalled``, ``collision``, ``max_iterations``, ``time_limit``,
``unreachable``, ``no_path``; pyroboplan: ``reached`` or ``no_path``), or
:data:`CRASHED` (``error``) for a method that raised instead of returning a
result (reported, never a crashed benchmark).
With ``--ompl-iterations 0 --peer-iterations 0`` the budgets are wall-clock
seconds (``--time-limit``), as OMPL and pyroboplan have them.

``--workers N`` runs problems in N spawned processes; every problem's seed
comes from ``--seed`` and the problem's own name, never from the worker, so
the results, all but the times, are those of ``--workers 1``.  ``--executor
ray [--address ADDR]`` runs them as Ray tasks instead, with the same results
(:mod:`vfplan_pin.bench.executors`); either way a worker that dies mid-problem
is replaced and the problem run again.
"""

from __future__ import annotations

import importlib
from typing import Any

#: Each name of the package, by the part that defines it (imported when first used: the command line
#: builds its parser without loading the planners).
_PARTS = {
    "PYROBOPLAN_MISSING": "peers",
    "pyroboplan_available": "peers",
    "run_plain": "peers",
    "run_pyroboplan": "peers",
    "CRASHED": "settings",
    "FLOOR_METHODS": "settings",
    "GOAL_TOLERANCE": "settings",
    "METHODS": "settings",
    "OWN_METHODS": "settings",
    "PEER_METHODS": "settings",
    "RESOLUTION": "settings",
    "BenchSettings": "settings",
    "load_mbm_problem": "problems",
    "problem_seed": "settings",
    "recheck": "problems",
    "fmt_time": "report",
    "log_to_sqlite": "report",
    "markdown_table": "report",
    "ompl_log_text": "report",
    "strip_timing": "report",
    "summarize": "report",
    "check_counts": "runner",
    "check_out_dir": "runner",
    "init_worker": "runner",
    "planner_config": "runner",
    "run_bench": "runner",
    "run_method": "runner",
    "run_own": "runner",
    "run_problem": "runner",
    "settings_from_dict": "runner",
}


def __getattr__(name: str) -> Any:
    if name in _PARTS:
        return getattr(importlib.import_module(f"vfplan_pin.bench.mbm.{_PARTS[name]}"), name)
    raise AttributeError(f"module 'vfplan_pin.bench.mbm' has no attribute {name!r}")


__all__ = [
    "METHODS",
    "OWN_METHODS",
    "PEER_METHODS",
    "FLOOR_METHODS",
    "CRASHED",
    "RESOLUTION",
    "GOAL_TOLERANCE",
    "PYROBOPLAN_MISSING",
    "BenchSettings",
    "problem_seed",
    "load_mbm_problem",
    "recheck",
    "run_problem",
    "run_method",
    "run_own",
    "planner_config",
    "run_plain",
    "run_pyroboplan",
    "pyroboplan_available",
    "settings_from_dict",
    "run_bench",
    "check_out_dir",
    "check_counts",
    "init_worker",
    "summarize",
    "markdown_table",
    "ompl_log_text",
    "log_to_sqlite",
    "strip_timing",
    "fmt_time",
]
