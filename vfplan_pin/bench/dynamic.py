"""The dynamic benchmark (``python -m benchmarks dynamic``): methods run on moving-obstacle problems, judged alike.

**Problems**: the families of :mod:`vfplan_pin.bench.dynamic_problems` (``random``,
50 per robot, issue 15; ``ready-crossing``, 40 per robot, issue 23), seeded.

**Methods**, each executed at the same control rate, from the same start:

* the ``vf`` methods (:data:`VF_METHODS`, one line each: the
  :class:`~vfplan_pin.config.OnlineOptions` fields it changes):
  :func:`~vfplan_pin.methods.online.run_online` with the problems' field
  constants (Kf 300 N, Katt 100 N); ``vf-safe``: ``vfplan run``'s defaults (the
  ``online`` profile: the safety layer, Er from the approach speed, its look-ahead
  and time scale; nothing set); the others the ``paper`` profile's online options
  (no safety layer, HaltGuard, Er from ``|v_rel|``) at time scale 4: ``vf``: the planner sees
  the obstacles only as they are now; ``vf-extrapolate``: the field also sees
  each moving obstacle where its present velocity takes it in
  :data:`LOOK_AHEAD_S` (sensor data only); ``vf-predict``: the same from the
  known motion (reported apart: it knows the future); ``vf-replan``:
  ``vf-extrapolate`` with the hybrid's global replanning from the current state
  when it stalls (:data:`REPLAN_STALL_S`); ``vf-paper``: ``vfplan run --profile paper``
  (the paper's field constants, its time scale);
* ``plan-once``: the hybrid planner on the scene frozen at t = 0, timed
  (``blend``) and executed open loop, ignoring the motion;
* ``ompl-replan``: RRTConnect from the current commanded state to the goal
  configuration every 100 ms against the scene frozen at that time (0.09 s
  budget), the latest path followed with the same Ruckig online filter as
  ``vf`` (a carrot 0.2 rad ahead on the path, gain 1 / 0.1 s); a replanning
  cycle's time includes its planning;
* ``neo``: NEO (:mod:`vfplan_pin.bench.neo`, the ``[neo]`` extra), its joint
  velocities integrated.

**Judge**, the same for all: the robot at t against the obstacles at t, Coal's
exact signed distance with self-collision, at 1 kHz
(:func:`~vfplan_pin.model.space_time.space_time_check`).  Success is ``vfplan run``'s
rule: the end-effector came within the tolerance, it is within it at the end
(held), and nothing ever touched; ``reached`` (once) is reported beside it.  A collision's
kind (the arm moving towards what it touched, or at rest / receding) and its
pair's class (moving obstacle, static, self) come from
:func:`~vfplan_pin.bench.dynamic_contact.contact_kind`.  The summary
(:mod:`vfplan_pin.bench.dynamic_summary`) sets each method against NEO in the
same records and against issue 23's targets.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vfplan_pin.bench import dynamic_summary
from vfplan_pin.bench.dynamic_problems import (
    BENCH,
    FAMILIES,
    FAMILY_SIZE,
    DynamicProblem,
    _free_configuration,
    make_family,
    make_problems,
    make_ready_crossings,
)
from vfplan_pin.bench.dynamic_summary import BANDS, speed_band
from vfplan_pin.engine.problem import Problem
from vfplan_pin.io.scenario import build_problem

__all__ = ["DynamicProblem", "FAMILIES", "METHODS", "VF_METHODS", "VfMethod", "make_family", "make_problems",
           "make_ready_crossings", "run_method", "speed_band", "summarise", "resume_records", "LOOK_AHEAD_S",
           "REPLAN_STALL_S"]

_ = (BENCH, BANDS, _free_configuration)  # re-exported for the tests and older callers

#: How far ahead ``vf-extrapolate`` and ``vf-predict`` let the field look [s].
LOOK_AHEAD_S = 0.5
#: ``vf-replan``: ``vf-extrapolate`` with the hybrid's global replanning after this long without progress [s].
REPLAN_STALL_S = 1.5
#: The benchmark's time scale of the ``vf`` methods (``vf-paper``: ``vfplan run``'s default).
ONLINE_TIME_SCALE = 4.0


@dataclass(frozen=True)
class VfMethod:
    """A ``vf`` method of the benchmark: the :class:`~vfplan_pin.config.OnlineOptions` fields it sets.

    Attributes:
        options: Field name -> value, on top of the benchmark's rate, duration and check rate.
        paper_constants: Run the paper's field constants (``PlannerConfig()``) instead of the problem's.
    """

    options: dict = field(default_factory=dict)
    paper_constants: bool = False


#: The ``vf`` methods before the safety layer: the ``paper`` profile's online options (no layer, HaltGuard, Er
#: from ``|v_rel|``) at the benchmark's time scale, with the problems' field constants.
_TS = {"profile": "paper", "time_scale": ONLINE_TIME_SCALE}
#: The ``vf`` methods, one line each (adding a configuration is one more line here).
VF_METHODS: dict[str, VfMethod] = {
    "vf-safe": VfMethod({}),
    "vf": VfMethod(_TS),
    "vf-extrapolate": VfMethod({**_TS, "extrapolate_s": LOOK_AHEAD_S}),
    "vf-predict": VfMethod({**_TS, "predict_s": LOOK_AHEAD_S}),
    "vf-replan": VfMethod({**_TS, "extrapolate_s": LOOK_AHEAD_S, "replan_stall_s": REPLAN_STALL_S}),
    "vf-paper": VfMethod({"profile": "paper"}, paper_constants=True),
}
#: Every method of the benchmark, in the summary's order: the ``vf`` ones, then the peers.
METHODS = (*VF_METHODS, "plan-once", "ompl-replan", "neo")


def summarise(records) -> str:
    """The summary of ``records`` (:func:`.dynamic_summary.summarise`), methods in :data:`METHODS` order."""
    return dynamic_summary.summarise(records, METHODS)


# ----------------------------------------------------------------------
def _fine(times: np.ndarray, qs: np.ndarray, sub: int) -> tuple[np.ndarray, np.ndarray]:
    """Linear interpolation of a control-rate trajectory to ``sub`` samples per period (velocity commands)."""
    n = len(times)
    ft = np.linspace(times[0], times[-1], (n - 1) * sub + 1)
    fq = np.column_stack([np.interp(ft, times, qs[:, j]) for j in range(qs.shape[1])])
    return ft, fq


def _judge(pb: Problem, ft: np.ndarray, fq: np.ndarray):
    from vfplan_pin.methods.online import space_time_check
    from vfplan_pin.model.collision import CollisionChecker
    from vfplan_pin.model.scene_motion import MovingScene

    checker = CollisionChecker(pb.robot, pb.obstacles, pb.scenario.allowed_contacts)
    scene = MovingScene(pb.obstacles)
    scene.attach(checker)
    chk = space_time_check(checker, scene, ft, fq)
    scene.update(0.0)
    return chk


def _moving_clearance(pb: Problem, ft: np.ndarray, fq: np.ndarray) -> float | None:
    """The arm's least signed distance to the moving obstacles over the judged trajectory [m] (``None``: none move)."""
    from vfplan_pin.methods.online import space_time_check
    from vfplan_pin.model.collision import CollisionChecker
    from vfplan_pin.model.scene_motion import MovingScene

    moving = [ob for ob in pb.obstacles if ob.spec.motion is not None]
    if not moving:
        return None
    checker = CollisionChecker(pb.robot, moving, pb.scenario.allowed_contacts, self_collision=False)
    scene = MovingScene(moving)
    scene.attach(checker)
    chk = space_time_check(checker, scene, ft, fq)
    scene.update(0.0)
    return float(chk.min_clearance_m)


def _reach_time(pb: Problem, times: np.ndarray, qs: np.ndarray) -> float | None:
    tgt = np.asarray(pb.targets[-1].position)
    tol = float(pb.targets[-1].tolerance)
    data = pb.robot.model.createData()
    for t, q in zip(times, qs, strict=True):
        if np.linalg.norm(pb.robot.ee_position(q, data) - tgt) <= tol:
            return float(t)
    return None


def _record(pb: Problem, times, qs, cycle_s, chk, extra=None, fine=None) -> dict:
    """The judged run as a JSON-safe record.

    ``fine``: the judged trajectory ``(times, qs)``, for the contact's kind and the clearance to the moving
    obstacles (``min_clearance_moving_m``; the ``vf`` methods': Ruckig's reconstructed, see :func:`_fine_of_online`).
    """
    from vfplan_pin.bench.dynamic_contact import contact_kind

    t_goal = _reach_time(pb, times, qs)
    tgt = pb.targets[-1]
    held = bool(np.linalg.norm(pb.robot.ee_position(np.asarray(qs[-1], float)) - np.asarray(tgt.position))
                <= float(tgt.tolerance))
    cyc = np.asarray(cycle_s, float) * 1e6
    period = float(times[1] - times[0]) if len(times) > 1 else 0.0
    collided = chk.collision_time_s is not None
    contact = None
    if collided and fine is not None:
        contact = contact_kind(pb, fine[0], fine[1], chk.collision_time_s, tuple(chk.collision_pair))
    moving_clr = _moving_clearance(pb, fine[0], fine[1]) if fine is not None else None
    return {
        "success": bool(t_goal is not None and held and not collided),
        "reached": t_goal is not None,
        "held": held,
        "collision": collided,
        "collision_time_s": chk.collision_time_s,
        "collision_pair": list(chk.collision_pair) if chk.collision_pair else None,
        "contact": contact,
        "time_to_goal_s": t_goal,
        "min_clearance_m": float(chk.min_clearance_m),
        "min_clearance_moving_m": moving_clr,
        "cycle_median_us": float(np.median(cyc)) if len(cyc) else None,
        "cycle_p99_us": float(np.percentile(cyc, 99)) if len(cyc) else None,
        "missed_cycles": int(np.sum(cyc > period * 1e6)) if len(cyc) else None,
        **(extra or {}),
    }


def run_method(dp: DynamicProblem, method: str, *, rate_hz: float = 250.0, duration_s: float = 20.0,
               check_rate_hz: float = 1000.0) -> dict:
    """Run ``method`` on one problem and judge it (a JSON-safe record)."""
    pb = dp.problem()
    sub = int(round(check_rate_hz / rate_hz))
    t0 = time.perf_counter()
    if method in VF_METHODS:
        from vfplan_pin.config import OnlineOptions, PlannerConfig
        from vfplan_pin.methods.online import run_online

        vm = VF_METHODS[method]
        r = run_online(pb, OnlineOptions(rate_hz=rate_hz, duration_s=duration_s, check_rate_hz=check_rate_hz,
                                         **vm.options),
                       config=PlannerConfig() if vm.paper_constants else None)
        fine_t = np.arange(len(r.check.clearance_m)) * (1.0 / check_rate_hz)
        rec = _record(pb, r.times, r.q, r.cycle_s, r.check,
                      {**{k: r.extra[k] for k in ("replans", "replans_found", "guard_halts", "safety", "safety_cost_us")
                          if k in r.extra}, "status": str(r.status), "cost_us": _cost_split(r.cost_s)},
                      fine=(fine_t, _fine_of_online(r, sub)))
    elif method == "plan-once":
        rec = _plan_once(dp, pb, rate_hz, duration_s, sub)
    elif method == "ompl-replan":
        rec = _ompl_replan(dp, pb, rate_hz, duration_s, sub)
    elif method == "neo":
        from vfplan_pin.bench import neo

        run = neo.run_neo(pb.robot, [ob.spec for ob in pb.obstacles], pb.start, np.asarray(pb.targets[-1].position),
                          rate_hz=rate_hz, duration_s=duration_s, tolerance=float(pb.targets[-1].tolerance),
                          allowed_contacts=pb.scenario.allowed_contacts)
        ft, fq = _fine(run.t, run.q, sub)
        rec = _record(pb, run.t, run.q, run.cycle_us * 1e-6, _judge(pb, ft, fq),
                      {"infeasible_cycles": int(run.infeasible_cycles), "elastic_cycles": int(run.elastic_cycles),
                       "neo_status": run.status}, fine=(ft, fq))
    else:
        raise ValueError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    return {"family": dp.family, "robot": dp.robot, "index": dp.index, "kind": dp.kind, "speed": dp.speed,
            "band": speed_band(dp.speed), "method": method, "wall_s": time.perf_counter() - t0, **rec}


def resume_records(runs: Path, resume: bool) -> list[dict]:
    """The records of a ``runs.jsonl`` to resume from (``resume``), or none, the old file removed.

    Blank lines are skipped; the benchmark scripts' ``--resume`` (this module's, ``benchmarks/``'s).
    """
    if resume and runs.exists():
        return [json.loads(line) for line in runs.read_text().splitlines() if line.strip()]
    if runs.exists():
        runs.unlink()
    return []


def _cost_split(cost_s: np.ndarray) -> dict:
    """Per part of :data:`~vfplan_pin.engine.online.COST_PARTS`, the run's median and p99 [us]."""
    from vfplan_pin.engine.online import COST_PARTS

    us = np.asarray(cost_s, float) * 1e6
    return {name: {"median": float(np.median(us[:, i])), "p99": float(np.percentile(us[:, i], 99))}
            for i, name in enumerate(COST_PARTS)} if len(us) else {}


def _fine_of_online(r, sub: int) -> np.ndarray:
    """The judged trajectory of an online run at the check rate: Ruckig's own between the control states.

    ``run_online`` keeps only the control-rate states; between them the judge saw Ruckig's trajectory, which a
    cubic Hermite segment per cycle through the states and velocities at its ends reproduces closely (the judge's
    clearances again within 2 um on a Panda run; tests/test_bench_dynamic.py checks 0.1 mm).
    """
    n = len(r.times) - 1
    T = float(r.times[1] - r.times[0])
    s = np.arange(sub) / sub
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    out = np.empty((n * sub + 1, r.q.shape[1]))
    for k in range(n):
        out[k * sub:(k + 1) * sub] = (np.outer(h00, r.q[k]) + np.outer(h10 * T, r.qd[k])
                                      + np.outer(h01, r.q[k + 1]) + np.outer(h11 * T, r.qd[k + 1]))
    out[-1] = r.q[-1]
    return out


def _plan_once(dp: DynamicProblem, pb: Problem, rate_hz: float, duration_s: float, sub: int) -> dict:
    from vfplan_pin.adapters.timing import TimingLimits, time_path
    from vfplan_pin.api import make_planner
    from vfplan_pin.model.collision import CollisionChecker

    frozen = build_problem(pb.scenario.frozen_at(0.0))
    t0 = time.perf_counter()
    res = make_planner(frozen, "hybrid").plan(frozen.start, frozen.targets)
    plan_s = time.perf_counter() - t0
    n = int(round(duration_s * rate_hz))
    times = np.arange(n + 1) / rate_hz
    if not res.success:
        qs = np.tile(pb.start, (n + 1, 1))
    else:
        lim = TimingLimits.for_robot(pb.robot)
        timed = time_path(res.path, lim, rate_hz=rate_hz,
                          checker=CollisionChecker(frozen.robot, frozen.obstacles, frozen.scenario.allowed_contacts))
        qs = np.array([timed.state_at(min(float(t), timed.duration_s))[0] for t in times])
    ft = np.linspace(0.0, times[-1], n * sub + 1)
    if res.success:
        fq = np.array([timed.state_at(min(float(t), timed.duration_s))[0] for t in ft])
    else:
        fq = np.tile(pb.start, (len(ft), 1))
    return _record(pb, times, qs, [], _judge(pb, ft, fq), {"plan_time_s": plan_s, "planned": bool(res.success)},
                   fine=(ft, fq))


def _ompl_replan(dp: DynamicProblem, pb: Problem, rate_hz: float, duration_s: float, sub: int,
                 every_s: float = 0.1, budget_s: float = 0.09) -> dict:
    from vfplan_pin.adapters.ompl import plan_global
    from vfplan_pin.adapters.online_filter import OnlineFilter
    from vfplan_pin.adapters.timing import TimingLimits
    from vfplan_pin.model.collision import CollisionChecker
    from vfplan_pin.model.obstacles import build_obstacle
    from vfplan_pin.model.scene_motion import MovingScene

    robot = pb.robot
    lim = TimingLimits.for_robot(robot)
    vlim = np.asarray(lim.velocity) * 0.95
    period = 1.0 / rate_hz
    filt = OnlineFilter(lim, period, pb.start)
    # the planner's own copy of the scene, moved to each replanning time
    obs = [build_obstacle(ob.spec) for ob in pb.obstacles]
    scene = MovingScene(obs)
    checker = CollisionChecker(robot, obs, pb.scenario.allowed_contacts)
    scene.attach(checker)
    q_goal = np.asarray(dp.q_goal)
    n = int(round(duration_s * rate_hz))
    every = max(1, int(round(every_s * rate_hz)))
    Q = np.empty((n + 1, robot.nq))
    Q[0] = pb.start
    fine = np.empty((n * sub + 1, robot.nq))
    fine[0] = pb.start
    cycle = np.zeros(n)
    path: np.ndarray | None = None
    plans = fails = 0
    clock = time.perf_counter
    data = robot.model.createData()
    tgt = np.asarray(pb.targets[-1].position)
    for k in range(n):
        t = k * period
        c0 = clock()
        near_goal = np.linalg.norm(robot.ee_position(filt.q, data) - tgt) <= float(pb.targets[-1].tolerance)
        if k % every == 0 and not near_goal:
            scene.update(t)
            g = plan_global(robot, obs, filt.q.copy(), q_goal, time_limit=budget_s, seed=k,
                            allowed_contacts=pb.scenario.allowed_contacts, checker=checker)
            plans += 1
            if g.status.value == "reached" and len(g.path) >= 2:
                path = np.asarray(g.path, float)
            else:
                fails += 1
                path = None  # no certified path in the current scene: stop
        qd_des = np.zeros(robot.nq)
        if path is not None:
            qd_des = _carrot_velocity(path, filt.q, vlim)
        filt.update(qd_des)
        cycle[k] = clock() - c0
        Q[k + 1] = filt.q
        at = k * sub
        for j in range(1, sub):
            fine[at + j] = filt.within_cycle(j * period / sub)
        fine[at + sub] = filt.q
    times = np.arange(n + 1) * period
    ft = np.arange(n * sub + 1) * (period / sub)
    return _record(pb, times, Q, cycle, _judge(pb, ft, fine), {"replans": plans, "replan_failures": fails},
                   fine=(ft, fine))


def _carrot_velocity(path: np.ndarray, q: np.ndarray, vlim: np.ndarray, lookahead: float = 0.2,
                     gain: float = 10.0) -> np.ndarray:
    """Joint velocity towards the point ``lookahead`` rad further along ``path`` than its point nearest ``q``."""
    seg = np.diff(path, axis=0)
    lens = np.linalg.norm(seg, axis=1)
    best, s_best, acc = math.inf, 0.0, 0.0
    for i in range(len(seg)):
        L = lens[i]
        u = 0.0 if L == 0 else float(np.clip((q - path[i]) @ seg[i] / (L * L), 0.0, 1.0))
        d = float(np.linalg.norm(path[i] + u * seg[i] - q))
        if d < best:
            best, s_best = d, acc + u * L
        acc += L
    s = min(s_best + lookahead, acc)
    cum = np.concatenate([[0.0], np.cumsum(lens)])
    i = int(np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1))
    u = 0.0 if lens[i] == 0 else (s - cum[i]) / lens[i]
    carrot = path[i] + min(max(u, 0.0), 1.0) * seg[i]
    v = gain * (carrot - q)
    peak = float(np.max(np.abs(v) / vlim))
    return v / peak if peak > 1.0 else v


def _key(r: dict) -> tuple[str, str, int, str]:
    return (r.get("family", "random"), r["robot"], r["index"], r["method"])


def main(argv: list[str] | None = None) -> int:
    """``python -m benchmarks dynamic``: run the methods on the seeded problems; write runs.jsonl and summary.md."""
    import argparse

    ap = argparse.ArgumentParser(prog="python -m benchmarks dynamic", description=main.__doc__)
    ap.add_argument("--robots", default="ur5,panda")
    ap.add_argument("--families", default=",".join(FAMILIES),
                    help=f"problem families (default all: {', '.join(FAMILIES)})")
    ap.add_argument("--problems", type=int, default=None,
                    help="problems per robot and family (default " +
                    ", ".join(f"{k} {v}" for k, v in FAMILY_SIZE.items()) + ")")
    ap.add_argument("--methods", default=",".join(METHODS))
    ap.add_argument("--duration", type=float, default=20.0, help="simulated seconds per run (default 20)")
    ap.add_argument("--rate", type=float, default=250.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results/dynamic"))
    ap.add_argument("--resume", action="store_true", help="skip the runs already in OUT/runs.jsonl")
    args = ap.parse_args(argv)
    err = "python -m benchmarks dynamic: error: <command line>: "
    methods = [m for m in args.methods.split(",") if m]
    for m in methods:
        if m not in METHODS:
            print(f"{err}--methods: expected methods from {', '.join(METHODS)} (got {m!r})")
            return 2
    families = [f for f in args.families.split(",") if f]
    for f in families:
        if f not in FAMILIES:
            print(f"{err}--families: expected families from {', '.join(FAMILIES)} (got {f!r})")
            return 2
    if args.problems is not None and args.problems < 1:
        print(f"{err}--problems: expected a whole number >= 1 (got {args.problems})")
        return 2
    if "neo" in methods:
        from vfplan_pin.bench import neo

        if not neo.neo_available():
            print(f"{err}--methods: neo needs the [neo] extra "
                  "(pip install -e '.[neo]'): roboticstoolbox-python and qpsolvers[quadprog]")
            return 2
    args.out.mkdir(parents=True, exist_ok=True)
    runs = args.out / "runs.jsonl"
    records = resume_records(runs, args.resume)
    done = {_key(r) for r in records}
    for fam in families:
        for rb in [r for r in args.robots.split(",") if r]:
            for dp in make_family(fam, rb, args.problems, args.seed):
                for m in methods:
                    if (fam, rb, dp.index, m) in done:
                        continue
                    rec = run_method(dp, m, rate_hz=args.rate, duration_s=args.duration)
                    records.append(rec)
                    with runs.open("a") as fh:
                        fh.write(json.dumps(rec) + "\n")
                    c = rec["contact"] or {}
                    tag = ("ok " if rec["success"] else "COL" if rec["collision"] else
                           "nh " if rec["reached"] else "nr ")
                    print(f"{fam:<14} {rb} #{dp.index:<3} {dp.kind:<9} {dp.speed:4.2f} m/s {m:<14} {tag} "
                          f"{(c.get('kind') or '') + '/' + (c.get('with') or '') if c else '':<24} "
                          f"ttg {_f(rec['time_to_goal_s'], 2):>5} clr {rec['min_clearance_m'] * 1e3:6.1f} mm "
                          f"p99 {_f(rec['cycle_p99_us'], 0):>6} us  ({rec['wall_s']:.1f} s)", flush=True)
    text = summarise(records)
    (args.out / "summary.md").write_text(text + "\n")
    print(text)
    return 0


def _f(x: float | None, prec: int) -> str:
    return "n/a" if x is None else f"{x:.{prec}f}"
