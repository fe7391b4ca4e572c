"""Degenerate and non-finite input to the public core: a finite result, or ConfigError/InputError.

Issue 22, item 3.  Two parts:

* every case of the census in ``tests/degenerate_cases.py`` (101 named inputs: zero lengths,
  points on a focus or on the segment, coincident foci, Vmax 0, NaN, inf, wrong shapes and
  dtypes, out-of-range ids), one test each;
* Hypothesis over the same families, drawn: each argument is either well formed (the right shape,
  real, finite: values from a pool of edge cases) or malformed (NaN, inf, another length, another
  dtype); a malformed argument must be refused, a well-formed one must give finite values or be
  refused by a documented rule.

Everything runs twice: here with the kernels as they are (compiled unless ``VFPLAN_JIT=0``), and in
a subprocess with ``VFPLAN_JIT=0`` (:func:`test_the_same_uncompiled`), where a too-short array
raised ``IndexError`` instead of being read past its end.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from degenerate_cases import GOOD, Case, _finite, cases, census, outcome, planner, problem, q0, target0, variant
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vfplan_pin._jit import JIT
from vfplan_pin.config import AttractionParams
from vfplan_pin.errors import ConfigError, InputError

REPO = Path(__file__).resolve().parent.parent
#: examples per Hypothesis test (the uncompiled subprocess runs fewer: its kernels are plain Python)
EXAMPLES = int(os.environ.get("VFPLAN_DEGENERATE_EXAMPLES", "60"))
HYP = settings(max_examples=EXAMPLES, derandomize=True, deadline=None, database=None,
               suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

CASES = cases()


# --------------------------------------------------------------------------- the census, one test each
@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_census_case_keeps_the_rule(case: Case):
    kind, detail = outcome(case)
    assert kind in GOOD, f"{case.name}: {kind}: {detail}"


@pytest.mark.parametrize(("name", "says"), [
    ("robot with vmax 0: kinematics", "Robot.vmax: expected"),
    ("robot with coincident foci: step_forces", "Robot.ellipsoids[1]: expected distinct foci"),
    ("step_forces target NaN", "<api>: target: 3 finite coordinates"),
    ("step_forces q NaN", "<api>: q: 6 finite joint positions"),
    ("step_forces v 5 values", "<api>: v: 6 finite joint velocities [rad/s] for denso_vs6556 (got 'shape (5,)')"),
    ("state v 5 values", "Kinematics.state.v: expected 6 finite joint velocities"),
    ("dynamics tau 5 values", "SpringDamperDynamics.step.tau: expected 6"),
    ("point_jacobian joint out of range", "point_jacobian.joint: expected a joint id"),
    ("refine_band NaN path", "refine_band.path: expected finite joint positions [rad], shape (N, 6), got 'nan at [0"),
])
def test_refusals_name_the_argument_and_what_was_expected(name, says):
    case = next(c for c in CASES if c.name == name)
    kind, detail = outcome(case)
    assert kind == "refused" and says in detail, detail


def test_census_counts_a_crash_as_a_failure():
    """The census runs its cases in worker processes: a case that kills its process is reported, and the
    cases after it still run (``census(selftest=True, hang=True)`` also shows a case that never ends as
    ``hang``: 10 s more, so not here)."""
    rows = census(selftest=True)
    assert [(c.name, kind) for c, kind, _ in rows] == [("abort", "crash"), ("fine", "finite")]


# --------------------------------------------------------------------------- Hypothesis
#: edge values of a real argument (well formed: finite)
EDGES = [0.0, -0.0, 5e-324, 1e-300, 1e-12, 1e-9, 0.5, 1.0, -1.0, 1.15, 3.0, 1e6, -1e6, 1e150]
NON_FINITE = [math.nan, math.inf, -math.inf]
finite_value = st.one_of(st.sampled_from(EDGES), st.floats(min_value=-1e6, max_value=1e6))
any_value = st.one_of(finite_value, st.sampled_from(NON_FINITE))


@st.composite
def argument(draw, n: int, *, scale: float = 1.0):
    """``(value, well_formed)``: ``n`` reals, or something malformed (non-finite, other length, other dtype)."""
    kind = draw(st.sampled_from(["ok", "ok", "ok", "non-finite", "length", "dtype"]))
    if kind == "ok":
        return np.array(draw(st.lists(finite_value, min_size=n, max_size=n))) * scale, True
    if kind == "non-finite":
        vals = draw(st.lists(any_value, min_size=n, max_size=n))
        vals[draw(st.integers(0, n - 1))] = draw(st.sampled_from(NON_FINITE))
        return np.array(vals), False
    if kind == "length":
        m = draw(st.integers(0, n + 3).filter(lambda m: m != n))
        return np.array(draw(st.lists(finite_value, min_size=m, max_size=m))), False
    bad = draw(st.sampled_from(["complex", "str", "object", "2d", "bool"]))
    return {"complex": np.zeros(n, complex), "str": np.array(["0"] * n), "object": np.array([None] * n, object),
            "2d": np.zeros((1, n)), "bool": np.zeros(n, bool)}[bad], False


@st.composite
def link_and_point(draw):
    """Foci P1, P2 (sometimes equal) and P_ob (sometimes on a focus, on the segment, or on its line)."""
    p1 = np.array(draw(st.lists(finite_value, min_size=3, max_size=3)))
    p2 = p1.copy() if draw(st.booleans()) and draw(st.booleans()) else \
        p1 + np.array(draw(st.lists(finite_value, min_size=3, max_size=3)))
    where = draw(st.sampled_from(["p1", "p2", "on segment", "on line", "off"]))
    t = draw(st.sampled_from([0.0, 0.5, 1.0, 1e-12, 1 - 1e-12, -0.5, 2.0]))
    p_ob = {"p1": p1, "p2": p2, "on segment": p1 + min(max(t, 0.0), 1.0) * (p2 - p1),
            "on line": p1 + t * (p2 - p1),
            "off": np.array(draw(st.lists(finite_value, min_size=3, max_size=3)))}[where]
    return p1, p2, np.array(p_ob, float)


def keeps_rule(call, *, must_refuse: bool, allow_inf: tuple[str, ...] = ("min_cx",)) -> None:
    """Run ``call``: a ConfigError/InputError is fine; otherwise the result must be finite, and the input
    must have been well formed."""
    try:
        r = call()
    except (ConfigError, InputError):
        return
    assert not must_refuse, "a malformed argument was accepted"
    assert _finite(r, allow_inf), f"NaN or inf in {r!r}"[:400]


@HYP
@given(geom=link_and_point(), kp=any_value, er=any_value, kf=any_value, cx=any_value, vmax=any_value,
       speed=any_value)
def test_eqs_10_to_14_keep_the_rule(geom, kp, er, kf, cx, vmax, speed):
    from vfplan_pin.forces import eq10_14_ellipsoid_field as ef

    p1, p2, p_ob = geom
    coincident = bool(np.all(p1 == p2))
    keeps_rule(lambda: ef.distance_ratio(p_ob, p1, p2), must_refuse=False, allow_inf=("*",) if coincident else ())
    keeps_rule(lambda: ef.distance_ratio(np.vstack([p_ob, p1, p2]), p1, p2), must_refuse=False,
               allow_inf=("*",) if coincident else ())
    keeps_rule(lambda: ef.repulsion_direction(p_ob, p1, p2, fallback_from=p1), must_refuse=False)
    keeps_rule(lambda: ef.application_point(p_ob, p1, p2), must_refuse=False)
    keeps_rule(lambda: ef.repulsion_magnitude(cx, kp, er, kf), must_refuse=math.isnan(cx) or not all(
        math.isfinite(x) for x in (kp, er, kf)))
    keeps_rule(lambda: ef.speed_ratio(speed, vmax), must_refuse=not vmax > 0)


@HYP
@given(target=argument(3), ee=argument(3), s_t=any_value)
def test_eqs_1_to_4_keep_the_rule(target, ee, s_t):
    from vfplan_pin.forces import eq01_04_attraction as att

    (t, t_ok), (e, e_ok) = target, ee
    keeps_rule(lambda: att.attractive_force(t, e, AttractionParams()), must_refuse=not (t_ok and e_ok))
    keeps_rule(lambda: att.target_distance(t, e), must_refuse=not (t_ok and e_ok))
    keeps_rule(lambda: att.attraction_magnitude(s_t, AttractionParams()), must_refuse=math.isnan(s_t))


@HYP
@given(q=argument(6, scale=1e-6), v=argument(6, scale=1e-6), target=argument(3, scale=1e-6),
       tau=argument(6, scale=1e-4))
def test_step_forces_and_the_engine_pieces_keep_the_rule(q, v, target, tau):
    """step_forces, Kinematics.state, ForceAssembly.step and the eq (15) step (values scaled to [rad], [m])."""
    (qa, q_ok), (va, v_ok), (ta, t_ok), (tau_a, tau_ok) = q, v, target, tau
    pl = planner()
    if q_ok:
        qa = qa + q0()  # about the start, where the field acts
    if t_ok:
        ta = ta + target0()
    keeps_rule(lambda: pl.step_forces(qa, va, ta), must_refuse=not (q_ok and v_ok and t_ok))
    eng = pl.engine
    keeps_rule(lambda: eng.assembly.step(eng.kinematics.state(eng.data, qa, va), ta),
               must_refuse=not (q_ok and v_ok and t_ok))
    keeps_rule(lambda: eng.dynamics(q0()).step(qa, va, tau_a), must_refuse=not (q_ok and v_ok and tau_ok))


@settings(HYP, max_examples=max(5, EXAMPLES // 4))
@given(vmax=st.sampled_from([0.0, -1.0, 1e-300, 0.3, 1e300] + NON_FINITE),
       coincident=st.sampled_from([None, 0, 1, 2]), kp=st.sampled_from([None, 0.5, 1.0, 1.0 + 1e-9, 1.15]))
def test_robots_with_degenerate_covers_or_vmax_keep_the_rule(vmax, coincident, kp):
    """Vmax <= 0 or not finite, coincident foci, Kp <= 1: refused when the planner is built (never a NaN
    rotation, a ZeroDivisionError, or a link silently left without repulsion)."""
    from vfplan_pin.forces.exact_field import link_margins
    from vfplan_pin.methods.vf import VirtualForcePlanner

    bad = not (math.isfinite(vmax) and vmax > 0) or coincident is not None or (kp is not None and kp <= 1.0)
    r = variant(vmax=vmax, coincident=coincident, kp=kp)

    def inspect():
        pl = VirtualForcePlanner(r, problem().obstacles, problem().scenario.planner)
        q = q0()
        q[1] += 0.3
        return pl.step_forces(q, np.full(6, 0.2), target0())

    keeps_rule(inspect, must_refuse=bad)
    keeps_rule(lambda: link_margins(r, 20), must_refuse=coincident is not None or (kp is not None and kp <= 1.0))


@settings(HYP, max_examples=max(5, EXAMPLES // 4))
@given(q=argument(6, scale=1e-3), v=argument(6, scale=1e-3))
def test_engine_run_keeps_the_rule(q, v):
    from vfplan_pin.engine.loop import StopRule
    from vfplan_pin.engine.references import TargetSequence

    (qa, q_ok), (va, v_ok) = q, v
    if q_ok:
        qa = qa + q0()
    eng = planner().engine

    def run():
        d = eng.dynamics(q0())
        ref = TargetSequence(problem().targets, None, d.stiffness, d.inertia)
        out, trace = eng.run(qa, ref, StopRule(max_iterations=3, stall_window=10, stall_tolerance=1e-3), v0=va)
        return out.q, out.v, trace.path, trace.er, trace.carrier_force_n

    keeps_rule(run, must_refuse=not (q_ok and v_ok))


# --------------------------------------------------------------------------- the same, uncompiled
@pytest.mark.skipif(not JIT, reason="this process already runs the kernels uncompiled")
def test_the_same_uncompiled():
    """This module again in a subprocess with ``VFPLAN_JIT=0`` (the kernels' plain-Python ``py_func`` source)."""
    env = {**os.environ, "VFPLAN_JIT": "0", "VFPLAN_DEGENERATE_EXAMPLES": str(max(5, EXAMPLES // 3))}
    out = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", __file__],
                         capture_output=True, text=True, cwd=REPO, env=env)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-2000:]
    assert " passed" in out.stdout and "1 skipped" in out.stdout, out.stdout[-500:]


def test_vf_jit_flag_is_what_the_kernels_do():
    """The subprocess above really runs uncompiled: under VFPLAN_JIT=0 a kernel is its own py_func."""
    from vfplan_pin.forces import kernels

    assert (kernels.field_forces.py_func is kernels.field_forces) is (not JIT)
