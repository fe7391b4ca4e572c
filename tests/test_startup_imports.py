"""What a start loads, and that compiling is never counted in a plan.

Fresh interpreters (subprocesses) look at ``sys.modules``:

* ``import vfplan_pin`` loads none of the heavy or optional packages, not even
  numpy; a name of the facade loads the module that defines it when first used;
* ``vfplan --help`` and ``vfplan validate`` load neither numba nor SciPy nor any
  optional adapter (OMPL, Ruckig, Meshcat, matplotlib, Ray);
* after the engine is built (which warms the kernels), planning compiles
  nothing: no kernel gains a signature, numba's cache is not even asked.

The times themselves are measured in ``benchmarks/startup.py``, not here.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import vfplan_pin
from vfplan_pin import _jit

REPO = Path(__file__).resolve().parent.parent
#: Never loaded by ``import vfplan_pin``.
HEAVY = ("numpy", "numba", "llvmlite", "scipy", "scipy.spatial", "yaml", "pinocchio", "coal", "ompl", "ruckig",
         "meshcat", "matplotlib", "ray", "toppra", "example_robot_data")
#: Never loaded by ``vfplan --help`` or ``vfplan validate`` (they need no kernel, no hull and no adapter).
NOT_FOR_CLI = ("numba", "llvmlite", "scipy", "ompl", "ruckig", "meshcat", "matplotlib", "ray", "toppra")


def _loaded(code: str) -> dict[str, bool]:
    """Run ``code`` in a fresh interpreter; which of HEAVY are in ``sys.modules`` afterwards."""
    probe = textwrap.dedent(code) + textwrap.dedent(f"""
        import json, sys
        print("\\n" + json.dumps({{m: m in sys.modules for m in {HEAVY!r}}}))
        """)
    res = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=REPO, timeout=300)
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout.strip().splitlines()[-1])


def test_import_vfplan_pin_loads_nothing_heavy():
    loaded = _loaded("import vfplan_pin")
    assert [m for m, v in loaded.items() if v] == []


def test_a_facade_name_loads_its_module_only():
    loaded = _loaded("from vfplan_pin import PlannerConfig, VfplanError; PlannerConfig()")
    assert [m for m, v in loaded.items() if v] == []
    loaded = _loaded("import vfplan_pin; vfplan_pin.load_robot")
    assert loaded["pinocchio"] and loaded["coal"] and loaded["yaml"]
    assert not loaded["numba"] and not loaded["scipy"] and not loaded["ompl"]


@pytest.mark.parametrize("argv", [["--help"], ["validate", str(REPO / "scenarios" / "paper_task1.yaml")]],
                         ids=["help", "validate"])
def test_cli_loads_no_compiler_and_no_adapter(argv):
    loaded = _loaded(f"""
        import sys
        sys.argv = ["vfplan", *{argv!r}]
        from vfplan_pin.cli.main import main
        try:
            code = main()
        except SystemExit as exc:  # --help
            code = exc.code
        assert code == 0, code
        """)
    assert [m for m in NOT_FOR_CLI if loaded[m]] == []


def test_facade_serves_every_name_and_lists_them():
    assert set(vfplan_pin._LAZY) | {"__version__"} == set(vfplan_pin.__all__)
    assert set(vfplan_pin.__all__) <= set(dir(vfplan_pin))
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        vfplan_pin.no_such_name  # noqa: B018


@pytest.mark.skipif(not _jit.JIT, reason="VFPLAN_JIT=0: nothing is compiled")
def test_planning_compiles_nothing_after_the_warm_up():
    """Every method and both dynamics modes, in a fresh process: the engine's warm-up compiled all they call;
    an online run (the safety layer on, and the paper profile's guard) compiles nothing after its warm-up."""
    code = textwrap.dedent("""
        import dataclasses
        from vfplan_pin import OnlineOptions, build_problem, load_scenario, make_planner, run_online
        from vfplan_pin import _jit

        def state():
            return {k.py_func.__name__: (len(k.dispatcher.signatures), dict(k.dispatcher.stats.cache_hits),
                                         dict(k.dispatcher.stats.cache_misses)) for k in _jit._KERNELS}

        scenario = load_scenario("scenarios/paper_task1.yaml")
        problem = build_problem(scenario)
        planners = [make_planner(problem, m) for m in ("vf", "vf-exact", "hybrid")]
        rigid = scenario.planner.replace(dynamics=dataclasses.replace(scenario.planner.dynamics, mode="rigid_body"))
        planners.append(make_planner(problem, "vf", config=rigid))
        walker = build_problem(load_scenario("scenarios/dynamic_panda_walker.yaml"))
        before = state()
        for p in planners:
            assert p.plan(problem.start, problem.targets).iterations > 0
        after = state()
        assert after == before, {k: (before[k], after[k]) for k in before if before[k] != after[k]}
        # online: the run's own warm-up (before t = 0) compiles what the cycles call, the safety layer's too
        import vfplan_pin.methods.online_loop as loop
        warmed = []
        original = loop._warm_all
        def snapshot(*args, **kwargs):
            out = original(*args, **kwargs)
            warmed.append(state())
            return out
        loop._warm_all = snapshot
        for opt in (OnlineOptions(rate_hz=250, duration_s=0.5),
                    OnlineOptions(rate_hz=250, duration_s=0.5, profile="paper", extrapolate_s=0.5)):
            run_online(walker, opt)
            end = state()
            assert end == warmed[-1], {k: (warmed[-1][k], end[k]) for k in end if end[k] != warmed[-1][k]}
        assert all(k.warmed and k.dispatcher is not None for k in _jit._KERNELS)
        print(len(before))
        """)
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    assert int(res.stdout.split()[-1]) >= 8  # the kernels of forces/kernels.py and model/collision.py


def test_kernels_replace_themselves_in_their_module():
    from vfplan_pin.forces import kernels

    _jit.warm_up()
    assert type(kernels.field_forces).__name__ == ("CPUDispatcher" if _jit.JIT else "function")
    assert callable(kernels.field_forces.py_func)
