"""Degenerate and malformed inputs to the public functions of ``forces/``, ``engine/`` and the VF planner.

The rule (issue 22, item 3): every public function returns finite values or raises
:class:`~vfplan_pin.errors.ConfigError` / :class:`~vfplan_pin.errors.InputError` naming the argument.
A malformed argument (wrong shape, wrong dtype, not a number) must be refused, not accepted: a compiled
kernel given a too-short array reads past its end and returns garbage that *looks* finite.

Used by ``tests/test_degenerate.py`` (one test per case) and runnable as a census::

    .venv/bin/python tests/degenerate_cases.py            # kernels compiled
    VFPLAN_JIT=0 .venv/bin/python tests/degenerate_cases.py

which prints each case's outcome and the number that break the rule.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vfplan_pin.config import AttractionParams, DynamicsParams, FieldParams, PlannerConfig
from vfplan_pin.errors import ConfigError, InputError

REPO = Path(__file__).resolve().parent.parent
NAN, INF = math.nan, math.inf

#: outcomes that keep the rule
GOOD = ("finite", "refused")


@dataclass(frozen=True)
class Case:
    """One call: ``call()`` must give finite values or raise ConfigError/InputError.

    Attributes:
        name: What is degenerate.
        call: The call (no arguments).
        must_refuse: A malformed argument: only a ConfigError/InputError keeps the rule.
        allow_inf: Attribute names (or ``"*"``) where ``+inf`` is a documented sentinel ("none"); by
            default ``min_cx``, a field's smallest Cx (``inf``: no obstacle near).
    """

    name: str
    call: Callable[[], object]
    must_refuse: bool = False
    allow_inf: tuple[str, ...] = ("min_cx",)


def _finite(x, allow: tuple[str, ...], key: str = "") -> bool:
    """Every number reachable from ``x`` is finite (``+inf`` allowed under the keys in ``allow``)."""
    ok_inf = "*" in allow or key in allow
    if x is None or isinstance(x, (str, bool)):
        return True
    if isinstance(x, (int, float, np.number)):
        v = float(x)
        return math.isfinite(v) or (ok_inf and v == math.inf)
    if isinstance(x, np.ndarray):
        if x.dtype.kind not in "fc":
            return True
        a = np.asarray(x, float)
        return bool(np.all(np.isfinite(a) | ((a == np.inf) if ok_inf else False)))
    if dataclasses.is_dataclass(x):
        return all(_finite(getattr(x, f.name), allow, f.name) for f in dataclasses.fields(x))
    if isinstance(x, dict):
        return all(_finite(v, allow, str(k)) for k, v in x.items())
    if isinstance(x, (list, tuple)):
        return all(_finite(v, allow, key) for v in x)
    return True  # other objects (a planner, a dynamics object): nothing numeric to read


def outcome(case: Case) -> tuple[str, str]:
    """``(kind, detail)``: kind is ``finite``, ``refused`` (ConfigError/InputError), ``nonfinite``,
    ``accepted`` (a malformed argument went through) or ``error`` (any other exception)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = case.call()
    except (ConfigError, InputError) as e:
        return "refused", f"{type(e).__name__}: {e}"
    except Exception as e:  # noqa: BLE001 - the census reports whatever escapes
        return "error", f"{type(e).__name__}: {str(e).splitlines()[0][:100] if str(e) else ''}"
    if not _finite(r, case.allow_inf):
        return "nonfinite", "NaN or inf in the result"
    if case.must_refuse:
        return "accepted", "a malformed argument was accepted (the result looks finite)"
    return "finite", ""


# --------------------------------------------------------------------------- fixtures (built once)
@functools.cache
def problem():
    from vfplan_pin.io.scenario import build_problem, load_scenario

    return build_problem(load_scenario(REPO / "scenarios" / "paper_task1.yaml"))


@functools.cache
def planner():
    from vfplan_pin.methods.vf import VirtualForcePlanner

    pb = problem()
    return VirtualForcePlanner(pb.robot, pb.obstacles, pb.scenario.planner)


def robot():
    return problem().robot


def variant(*, vmax: float | None = None, coincident: int | None = None, kp: float | None = None):
    """The Task 1 robot rebuilt through the public constructor with one cover or Vmax changed."""
    import pinocchio as pin

    from vfplan_pin.model.robot import EllipsoidSpec, Robot

    r = robot()
    ells = list(r.ellipsoids)
    if coincident is not None:
        e = ells[coincident]
        ells[coincident] = EllipsoidSpec(name=e.name, frame=e.frame, p1=e.p1, p2=e.p1, kp=e.kp)
    if kp is not None:
        ells = [EllipsoidSpec(name=e.name, frame=e.frame, p1=e.p1, p2=e.p2, kp=kp) for e in ells]
    return Robot(name=r.name, model=pin.Model(r.model), collision_model=r.collision_model,
                 visual_model=r.visual_model, ee_frame=r.ee_frame, vmax=r.vmax if vmax is None else vmax,
                 ellipsoids=tuple(ells), allowed_contacts=r.allowed_contacts, source=r.source,
                 self_pairs=r.self_pairs)


def q0():
    return np.array(problem().start, float)


def target0():
    return np.asarray(problem().targets[0].position, float)


def state(q=None, v=None):
    pl = planner()
    return pl.engine.kinematics.state(pl.robot.model.createData(), q0() if q is None else q,
                                      np.zeros(6) if v is None else v)


def step_forces(q=None, v=None, target=None):
    return planner().step_forces(q0() if q is None else q, np.zeros(6) if v is None else v,
                                 target0() if target is None else target)


def vf_of(r):
    """Plan-free use of a robot variant: build a planner and inspect one state (the forces of step 0)."""
    from vfplan_pin.methods.vf import VirtualForcePlanner

    pb = problem()
    pl = VirtualForcePlanner(r, pb.obstacles, pb.scenario.planner)
    q = q0()
    q[1] += 0.3  # somewhere the field acts
    return pl.step_forces(q, np.full(6, 0.2), target0())


def kin_of(r):
    from vfplan_pin.forces.base import Kinematics

    k = Kinematics(r)
    return k.state(r.model.createData(), q0(), np.full(6, 0.1))


def dyn():
    from vfplan_pin.engine.eq15_dynamics import SpringDamperDynamics

    r = robot()
    return SpringDamperDynamics(r.model, DynamicsParams(), q0(), r.lower, r.upper)


def engine_run(q=None, v=None):
    from vfplan_pin.engine.loop import StopRule
    from vfplan_pin.engine.references import TargetSequence

    pl = planner()
    d = pl.engine.dynamics(q0())
    ref = TargetSequence(problem().targets, None, d.stiffness, d.inertia)
    return pl.engine.run(q0() if q is None else q, ref, StopRule(max_iterations=3, stall_window=10,
                                                                 stall_tolerance=1e-3), v0=v)[0]


def band(path):
    from vfplan_pin.engine.band import refine_band

    return refine_band(planner().engine, path, iterations=1)


def online(q=None, qd=None, period=0.004):
    from vfplan_pin.engine.online import OnlineStepper

    pl = planner()
    st = OnlineStepper(pl.engine, q0(), problem().targets, period, np.ones(6), np.ones(6))
    return st.step(0, q0() if q is None else q, np.zeros(6) if qd is None else qd)


def torques_of(J=None, support=None, joint=None, point=None, force=None):
    from vfplan_pin.forces import base
    from vfplan_pin.forces.eq17_21_torques import torques

    ForceArrays = getattr(base, "ForceArrays", None) or base.PointForces  # its name before issue 22 (on main)
    support_matrix = base.support_matrix

    s = state()
    r = robot()
    pf = ForceArrays(np.array([r.ee_joint] if joint is None else joint, np.int64),
                     np.zeros((1, 3)) if point is None else point,
                     np.ones((1, 3)) if force is None else force, np.array([-1]), np.array([-1]), "x")
    return torques(s.J if J is None else J, support_matrix(r.model) if support is None else support,
                   [(pf, None)], r.nq)


def joint_torques_of(point, force, joint=None):
    from vfplan_pin.forces.eq17_21_torques import PointForce, joint_torques

    s = state()
    r = robot()
    return joint_torques(r.model, s.data, [PointForce(r.ee_joint if joint is None else joint, point, force)])


def proximity_of(foci=None, reaches=None):
    s = state()
    prox = planner().field.proximity
    return prox.candidates(s.foci if foci is None else foci, np.full(len(s.foci), 0.5) if reaches is None
                           else reaches, s.ellipsoid_rotation, s.ellipsoid_centre)


def _ik(target=(0.4, 0.1, 0.4), **kw):
    from vfplan_pin.model.ik import solve_ik

    r = solve_ik(robot(), target, None, **{"restarts": 2, **kw})
    return r.solutions, r.errors_m, r.clearances_m


def _ef():
    from vfplan_pin.forces import eq10_14_ellipsoid_field as ef

    return ef


def _att():
    from vfplan_pin.forces import eq01_04_attraction as att

    return att


P1, P2 = np.zeros(3), np.array([0.0, 0.0, 0.3])
OFF = np.array([0.1, 0.0, 0.1])
AP = AttractionParams()


def cases() -> list[Case]:
    ef, att = _ef(), _att()
    c: list[Case] = [
        # eq (10)
        Case("speed_ratio vmax 0", lambda: ef.speed_ratio(0.5, 0.0)),
        Case("speed_ratio vmax inf", lambda: ef.speed_ratio(0.5, INF)),
        Case("speed_ratio speed NaN", lambda: ef.speed_ratio(NAN, 1.0)),
        Case("speed_ratio speed inf", lambda: ef.speed_ratio(INF, 1.0)),
        # eq (11)
        Case("distance_ratio point on a focus", lambda: ef.distance_ratio(P1, P1, P2)),
        Case("distance_ratio point on the segment", lambda: ef.distance_ratio(0.5 * P2, P1, P2)),
        Case("distance_ratio coincident foci", lambda: ef.distance_ratio(OFF, P1, P1), allow_inf=("*",)),
        Case("distance_ratio coincident foci, point on them", lambda: ef.distance_ratio(P1, P1, P1)),
        Case("distance_ratio NaN point", lambda: ef.distance_ratio([NAN, 0, 0], P1, P2), must_refuse=True),
        Case("distance_ratio inf point", lambda: ef.distance_ratio([INF, 0, 0], P1, P2), must_refuse=True),
        Case("distance_ratio 2-value point", lambda: ef.distance_ratio([0.1, 0.2], P1, P2), must_refuse=True),
        Case("distance_ratio empty point", lambda: ef.distance_ratio(np.zeros(0), P1, P2), must_refuse=True),
        Case("distance_ratio string point", lambda: ef.distance_ratio(["a", "b", "c"], P1, P2), must_refuse=True),
        # eq (12)
        Case("repulsion_magnitude Cx NaN", lambda: ef.repulsion_magnitude(NAN, 1.15, 0.5, 100.0),
             must_refuse=True),
        Case("repulsion_magnitude Er 0", lambda: ef.repulsion_magnitude(1.15, 1.15, 0.0, 100.0)),
        Case("repulsion_magnitude Er inf", lambda: ef.repulsion_magnitude(1.2, 1.15, INF, 100.0),
             must_refuse=True),
        Case("repulsion_magnitude negative Kp", lambda: ef.repulsion_magnitude(1.2, -1.0, 0.5, 100.0)),
        Case("repulsion_magnitude Cx -inf", lambda: ef.repulsion_magnitude(-INF, 1.15, 0.5, 100.0)),
        # eq (13)
        Case("repulsion_direction point on the segment", lambda: ef.repulsion_direction(0.5 * P2, P1, P2)),
        Case("repulsion_direction point on a focus", lambda: ef.repulsion_direction(P2, P1, P2)),
        Case("repulsion_direction coincident foci", lambda: ef.repulsion_direction(OFF, P1, P1)),
        Case("repulsion_direction coincident foci, point on them", lambda: ef.repulsion_direction(P1, P1, P1)),
        Case("repulsion_direction NaN point", lambda: ef.repulsion_direction([NAN, 0, 0], P1, P2),
             must_refuse=True),
        Case("repulsion_direction 2-value point", lambda: ef.repulsion_direction([0.1, 0.2], P1, P2),
             must_refuse=True),
        Case("application_point coincident foci", lambda: ef.application_point(OFF, P1, P1)),
        Case("application_point 2-value focus", lambda: ef.application_point(OFF, [0.0, 0.0], P2),
             must_refuse=True),
        # eqs (1)-(4)
        Case("target_distance NaN target", lambda: att.target_distance([NAN, 0, 0], P1), must_refuse=True),
        Case("target_distance 2-value target", lambda: att.target_distance([0.1, 0.2], P1), must_refuse=True),
        Case("attraction_magnitude S_t NaN", lambda: att.attraction_magnitude(NAN, AP), must_refuse=True),
        Case("attraction_magnitude S_t inf", lambda: att.attraction_magnitude(INF, AP)),
        Case("attraction_magnitude S_t < 0", lambda: att.attraction_magnitude(-1.0, AP)),
        Case("attractive_force target on the end-effector", lambda: att.attractive_force(OFF, OFF, AP)),
        Case("attractive_force NaN target", lambda: att.attractive_force(np.array([NAN, 0, 0]), OFF, AP),
             must_refuse=True),
        Case("attractive_force inf target", lambda: att.attractive_force(np.array([INF, 0, 0]), OFF, AP),
             must_refuse=True),
        Case("attractive_force 2-value target", lambda: att.attractive_force(np.array([0.1, 0.2]), OFF, AP),
             must_refuse=True),
        Case("attractive_force empty target", lambda: att.attractive_force(np.zeros(0), OFF, AP),
             must_refuse=True),
        # the robot's covers and Vmax, through the public constructors
        Case("robot with vmax 0: kinematics", lambda: kin_of(variant(vmax=0.0)), must_refuse=True),
        Case("robot with vmax NaN: kinematics", lambda: kin_of(variant(vmax=NAN)), must_refuse=True),
        Case("robot with vmax -1: step_forces", lambda: vf_of(variant(vmax=-1.0)), must_refuse=True),
        Case("robot with coincident foci: kinematics", lambda: kin_of(variant(coincident=1)), must_refuse=True),
        Case("robot with coincident foci: step_forces", lambda: vf_of(variant(coincident=1)),
             must_refuse=True),
        Case("robot with Kp = 1: vf-exact field", lambda: __import__(
            "vfplan_pin.forces.exact_field", fromlist=["link_margins"]).link_margins(variant(kp=1.0), 50),
             must_refuse=True),
        Case("robot with Kp = 0.5: step_forces", lambda: vf_of(variant(kp=0.5)), must_refuse=True),
        # Kinematics.state
        Case("state q NaN", lambda: state(q=np.full(6, NAN)), must_refuse=True),
        Case("state q inf", lambda: state(q=np.array([INF, 0, 0, 0, 0, 0])), must_refuse=True),
        Case("state q 5 values", lambda: state(q=np.zeros(5)), must_refuse=True),
        Case("state v 5 values", lambda: state(v=np.zeros(5)), must_refuse=True),
        Case("state v NaN", lambda: state(v=np.full(6, NAN)), must_refuse=True),
        Case("state q empty", lambda: state(q=np.zeros(0)), must_refuse=True),
        Case("state q (1, 6)", lambda: state(q=np.zeros((1, 6))), must_refuse=True),
        Case("state v int dtype", lambda: state(v=np.zeros(6, dtype=np.int64))),
        # step_forces (the planner's inspection entry point)
        Case("step_forces q NaN", lambda: step_forces(q=np.full(6, NAN)), must_refuse=True),
        Case("step_forces q inf", lambda: step_forces(q=np.full(6, INF)), must_refuse=True),
        Case("step_forces target NaN", lambda: step_forces(target=np.array([NAN, 0.3, 0.3])), must_refuse=True),
        Case("step_forces target inf", lambda: step_forces(target=np.array([INF, 0.3, 0.3])), must_refuse=True),
        Case("step_forces v NaN", lambda: step_forces(v=np.full(6, NAN)), must_refuse=True),
        Case("step_forces v inf", lambda: step_forces(v=np.full(6, INF)), must_refuse=True),
        Case("step_forces v 5 values", lambda: step_forces(v=np.zeros(5)), must_refuse=True),
        Case("step_forces v 7 values", lambda: step_forces(v=np.zeros(7)), must_refuse=True),
        Case("step_forces q 5 values", lambda: step_forces(q=np.zeros(5)), must_refuse=True),
        Case("step_forces target 2 values", lambda: step_forces(target=np.array([0.3, 0.3])), must_refuse=True),
        Case("step_forces q strings", lambda: step_forces(q=["a"] * 6), must_refuse=True),
        Case("step_forces q complex", lambda: step_forces(q=np.zeros(6, complex)), must_refuse=True),
        Case("step_forces target on the end-effector", lambda: step_forces(
            target=planner().robot.ee_position(q0()))),
        Case("step_forces huge v", lambda: step_forces(v=np.full(6, 1e300))),
        # assembly, torques, eq (24)
        Case("assembly.step target NaN", lambda: planner().engine.assembly.step(state(), np.full(3, NAN)),
             must_refuse=True),
        Case("assembly.step target 2 values", lambda: planner().engine.assembly.step(state(), np.zeros(2)),
             must_refuse=True),
        Case("torques J wrong shape", lambda: torques_of(J=np.zeros((6, 3))), must_refuse=True),
        Case("torques support wrong shape", lambda: torques_of(support=np.zeros((2, 6), np.int8)),
             must_refuse=True),
        Case("torques NaN force", lambda: torques_of(force=np.full((1, 3), NAN)), must_refuse=True),
        Case("torques joint out of range", lambda: torques_of(joint=[99]), must_refuse=True),
        Case("joint_torques NaN force", lambda: joint_torques_of(np.zeros(3), np.full(3, NAN)), must_refuse=True),
        Case("joint_torques joint out of range", lambda: joint_torques_of(np.zeros(3), np.ones(3), joint=99),
             must_refuse=True),
        Case("point_jacobian joint out of range", lambda: __import__(
            "vfplan_pin.forces.eq17_21_torques", fromlist=["point_jacobian"]).point_jacobian(
            robot().model, state().data, 99, np.zeros(3)), must_refuse=True),
        Case("proximity foci wrong shape", lambda: proximity_of(foci=np.zeros((2, 2, 3))), must_refuse=True),
        Case("proximity NaN reaches", lambda: proximity_of(reaches=np.full(len(robot().ellipsoids), NAN)),
             must_refuse=True),
        Case("relative velocity twists wrong shape", lambda: planner().field.enable_relative_velocity(
            np.zeros((1, 6))), must_refuse=True),
        Case("relative velocity vmax 0", lambda: planner().field.enable_relative_velocity(
            np.zeros((len(problem().obstacles), 9)), vmax=0.0), must_refuse=True),
        # eq (15)
        Case("dynamics tau NaN", lambda: dyn().step(q0(), np.zeros(6), np.full(6, NAN)), must_refuse=True),
        Case("dynamics tau 5 values", lambda: dyn().step(q0(), np.zeros(6), np.zeros(5)), must_refuse=True),
        Case("dynamics q 5 values", lambda: dyn().step(np.zeros(5), np.zeros(6), np.zeros(6)), must_refuse=True),
        Case("dynamics v inf", lambda: dyn().step(q0(), np.full(6, INF), np.zeros(6)), must_refuse=True),
        Case("dynamics negative stiffness", lambda: dyn().set_stiffness(-np.ones(6)), must_refuse=True),
        Case("dynamics rest 5 values", lambda: dyn().set_rest(np.zeros(5)), must_refuse=True),
        Case("dynamics 5 inertias for 6 joints", lambda: __import__(
            "vfplan_pin.engine.eq15_dynamics", fromlist=["x"]).SpringDamperDynamics(
            robot().model, DynamicsParams(inertia=(1.0,) * 5), q0(), robot().lower, robot().upper),
             must_refuse=True),
        Case("critical_stiffness time 0", lambda: __import__(
            "vfplan_pin.engine.eq15_dynamics", fromlist=["x"]).critical_stiffness(DynamicsParams(), 6, 0.0),
             must_refuse=True),
        # the engine, the band, the online step
        Case("Engine.run q0 5 values", lambda: engine_run(q=np.zeros(5)), must_refuse=True),
        Case("Engine.run v0 NaN", lambda: engine_run(v=np.full(6, NAN)), must_refuse=True),
        Case("Engine.run q0 NaN", lambda: engine_run(q=np.full(6, NAN)), must_refuse=True),
        Case("Engine.run q0 1e9 rad outside the limits", lambda: engine_run(q=q0() + 1e9), must_refuse=True),
        Case("refine_band NaN path", lambda: band(np.full((3, 6), NAN)), must_refuse=True),
        Case("refine_band path of 5 joints", lambda: band(np.zeros((3, 5))), must_refuse=True),
        Case("refine_band path 1e9 rad outside the limits", lambda: band(np.vstack([q0(), q0() + 1e9])),
             must_refuse=True),
        Case("refine_band one-state path", lambda: band(q0()[None, :])),
        Case("OnlineStepper period 0", lambda: online(period=0.0), must_refuse=True),
        Case("OnlineStepper.step qd NaN", lambda: online(qd=np.full(6, NAN)), must_refuse=True),
        Case("OnlineStepper.step q 5 values", lambda: online(q=np.zeros(5)), must_refuse=True),
        # the plan entry point
        Case("plan start NaN", lambda: planner().plan(np.full(6, NAN), problem().targets), must_refuse=True),
        Case("plan start 5 values", lambda: planner().plan(np.zeros(5), problem().targets), must_refuse=True),
        Case("plan no targets", lambda: planner().plan(q0(), []), must_refuse=True),
        Case("Target NaN position", lambda: __import__("vfplan_pin.engine.result", fromlist=["Target"]).Target(
            position=(NAN, 0.0, 0.0)), must_refuse=True),
        Case("Target tolerance 0", lambda: __import__("vfplan_pin.engine.result", fromlist=["Target"]).Target(
            position=(0.3, 0.0, 0.3), tolerance=0.0), must_refuse=True),
        # IK (model/ik.py)
        Case("solve_ik NaN target", lambda: _ik(target=(NAN, 0.0, 0.3)), must_refuse=True),
        Case("solve_ik 2-value target", lambda: _ik(target=(0.3, 0.0)), must_refuse=True),
        Case("solve_ik tol 0", lambda: _ik(tol=0.0), must_refuse=True),
        Case("solve_ik q_init 5 values", lambda: _ik(q_init=np.zeros(5)), must_refuse=True),
        Case("solve_ik restarts 0", lambda: _ik(restarts=0), must_refuse=True),
        Case("PlannerConfig field Kf -1", lambda: PlannerConfig(field=FieldParams(k_f=-1.0)), must_refuse=True),
    ]
    return c


def selftest_cases(hang: bool = False) -> list[Case]:
    """Cases that exercise the census itself: one kills its process (and, with ``hang``, one never ends)."""
    import os
    import time

    return [Case("abort", os.abort), Case("fine", lambda: 1.0)] + (
        [Case("sleep", lambda: time.sleep(600)), Case("after", lambda: math.nan)] if hang else [])


def census(selftest: bool = False, case_timeout_s: float = 60.0, start_s: float = 30.0, hang: bool = False
           ) -> list[tuple[Case, str, str]]:
    """Every case's outcome, each run in a worker process: a crash (e.g. a segfault in a native library
    reading out of bounds) is an outcome, ``crash``, and so is a case still running after
    ``case_timeout_s`` (``start_s`` more for a worker's first: it loads the robot), ``hang``; the worker
    then restarts after it.  ``selftest``: :func:`selftest_cases` (``hang``: with the case that never ends)."""
    import json
    import selectors
    import subprocess
    import sys
    import time

    all_cases = selftest_cases(hang) if selftest else cases()
    rows: list[tuple[Case, str, str]] = []
    while len(rows) < len(all_cases):
        argv = [sys.executable, __file__, "--worker", str(len(rows))]
        argv += (["--selftest"] if selftest else []) + (["--hang"] if hang else [])
        proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        assert proc.stdout is not None
        sel = selectors.DefaultSelector()
        sel.register(proc.stdout, selectors.EVENT_READ)
        deadline = time.monotonic() + case_timeout_s + start_s
        while len(rows) < len(all_cases):
            if not sel.select(timeout=max(deadline - time.monotonic(), 0.0)):
                proc.kill()
                rows.append((all_cases[len(rows)], "hang", f"still running after {case_timeout_s:g} s"))
                break
            line = proc.stdout.readline()
            if not line:  # the worker ended: finished, or died in the case it was running
                if proc.wait() != 0 and len(rows) < len(all_cases):
                    rows.append((all_cases[len(rows)], "crash", f"the process died (exit code {proc.returncode})"))
                break
            if line.startswith("{"):
                d = json.loads(line)
                rows.append((all_cases[d["i"]], d["kind"], d["detail"]))
                deadline = time.monotonic() + case_timeout_s
        proc.wait()
        proc.stdout.close()
    return rows


def _worker(start: int, selftest: bool, hang: bool) -> None:
    import json

    for i, case in enumerate(selftest_cases(hang) if selftest else cases()):
        if i >= start:
            kind, detail = outcome(case)
            print(json.dumps({"i": i, "kind": kind, "detail": detail}), flush=True)


if __name__ == "__main__":
    import sys

    if len(sys.argv) >= 3 and sys.argv[1] == "--worker":
        _worker(int(sys.argv[2]), "--selftest" in sys.argv, "--hang" in sys.argv)
        sys.exit(0)
    from vfplan_pin._jit import JIT

    rows = census()
    bad = [r for r in rows if r[1] not in GOOD]
    for case, kind, detail in rows:
        mark = "  " if kind in GOOD else "!!"
        print(f"{mark} {kind:9s} {case.name:50s} {detail[:110]}")
    print(f"\nkernels {'compiled' if JIT else 'uncompiled (VFPLAN_JIT=0)'}: {len(bad)} of {len(rows)} "
          f"degenerate inputs break the rule (finite result or ConfigError/InputError)")
