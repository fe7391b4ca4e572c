"""Fuzzed command lines, ``motion:`` blocks and sweep files, in-process (Hypothesis, derandomized).

The rule is the scenario files' (tests/test_fuzz.py): every input ends in exit 0 or 1, or exit 2
with one line ``vfplan: error: ...`` and nothing written; never a traceback.  Work itself is
not run here: the first step past the checks (building a problem, planning, running a sweep or a
benchmark, drawing) raises :class:`Reached`, which counts as "accepted".  Examples per target
(:data:`EXAMPLES`): 40 command lines per subcommand (10 subcommands), 60 ``motion:`` blocks, 60
sweep files, about 30 s in all; ``VFPLAN_FUZZ_CLI_SCALE=20`` runs 20 times as many.
"""

from __future__ import annotations

import importlib
import math
import os
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vfplan_pin.model.motion import MAX_ANGULAR_SPEED_RAD_S, MAX_SPEED_M_S, MIN_PERIOD_S, SinusoidMotion

cli = importlib.import_module("vfplan_pin.cli.main")

REPO = Path(__file__).resolve().parent.parent
TASK1 = str(REPO / "scenarios" / "paper_task1.yaml")
WALKER = str(REPO / "scenarios" / "dynamic_panda_walker.yaml")
PANDA_BOX = REPO / "scenarios" / "panda_box.yaml"
BENCH_RESULTS = str(REPO / "benchmarks" / "results" / "mbm10_panda")
_SCALE = float(os.environ.get("VFPLAN_FUZZ_CLI_SCALE", "1"))
#: Examples per target.
EXAMPLES = {name: max(1, int(n * _SCALE)) for name, n in (("flags", 40), ("motion", 60), ("sweep", 60))}


def _settings(target: str):
    return settings(max_examples=EXAMPLES[target], derandomize=True, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


class Reached(Exception):
    """The command got past every check to its work."""


@pytest.fixture
def no_work(monkeypatch):
    def reached(*a, **k):
        raise Reached

    from vfplan_pin import api
    from vfplan_pin.bench import arena, mbm, sweep
    from vfplan_pin.io import moveit, scenario
    from vfplan_pin.model import covers

    for mod, name in ((scenario, "build_problem"), (api, "make_planner"), (mbm, "run_bench"),
                      (sweep, "run_sweep"), (arena, "arena_png"), (moveit, "import_moveit"),
                      (covers, "cover_report")):
        monkeypatch.setattr(mod, name, reached)


def _run(argv: list[str], capfd, out: Path) -> int:
    try:
        rc = cli.main(argv)
    except Reached:
        rc = 0
    except SystemExit as exc:  # only --help and --version may exit
        assert exc.code == 0 and any(a in ("-h", "--help", "--version") for a in argv), argv
        rc = 0
    cap = capfd.readouterr()
    assert rc in (0, 1, 2), (argv, rc)
    assert "Traceback" not in cap.err and "Traceback" not in cap.out, cap.err
    if rc == 2:
        lines = cap.err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("vfplan: error: "), (argv, cap.err)
        assert not out.exists(), f"exit 2 but {out} was written"
    return rc


# ----------------------------------------------------------------------
# command lines: every subcommand's flags, with hostile values
VALUES = ["0", "-1", "1", "2", "3.5", "1e9", "1e-9", "1e-320", "1e308", "-1e308", "nan", "inf", "-inf", "", " ",
          "abc", "☃", "0x10", "1,2", ",", "vf", "vf,vf", "hybrid", "RRTConnect", "NoSuch", "panda", "ur5", "box",
          "local", "dask", ".", "..", "/", "/dev/null", "/dev/zero", "--quiet", "-", "10.0.0.1:6379"]
SUBCOMMANDS = {  # positionals, then the flags that take a value and those that do not
    "plan": ([TASK1], ["--out", "--method", "--global-planner", "--rate", "--velocity-scale",
                       "--acceleration-scale", "--timing", "--timing-tolerance"], ["--quiet", "--html"]),
    "view": ([TASK1], ["--method", "--geometry"], ["--open"]),
    "validate": ([TASK1], [], []),
    "compare": ([TASK1], ["--methods", "--out"], ["--quiet"]),
    "covers": (["denso_vs6556"], ["--samples"], ["--json", "--fit"]),
    "run": ([WALKER], ["--out", "--rate", "--duration", "--predict", "--extrapolate", "--replan-stall",
                       "--check-rate", "--time-scale", "--velocity-scale", "--acceleration-scale"],
            ["--html", "--quiet"]),
    "import-moveit": (["scene.yaml", "request.yaml"], ["--robot", "--data", "-o"], []),
    "bench mbm": ([], ["--robot", "--families", "--limit", "--methods", "--workers", "--executor", "--address",
                       "--seed", "--out", "--data", "--max-iterations", "--ompl-iterations", "--peer-iterations",
                       "--time-limit", "--max-replans"], ["--quiet", "--resume"]),
    "bench arena": ([BENCH_RESULTS], ["--out", "--title"], []),
    "sweep": ([str(REPO / "sweeps" / "tiny.yaml")], ["--executor", "--address", "--workers", "--out", "--data"],
              ["--quiet"]),
}


def _flags(command: str):
    pos, valued, bare = SUBCOMMANDS[command]
    one = st.one_of(st.tuples(st.sampled_from(valued or ["--nope"]), st.sampled_from(VALUES)),
                    st.tuples(st.sampled_from(bare or ["--nope"]), st.none()),
                    st.tuples(st.just("--nope"), st.text(max_size=5)))
    return st.lists(one, max_size=4).map(lambda fs: [command.split(), pos, fs])


@pytest.mark.parametrize("command", list(SUBCOMMANDS))
def test_fuzzed_flags_never_crash(tmp_path, monkeypatch, capfd, no_work, command):
    monkeypatch.chdir(tmp_path)  # defaults (results/...) and relative paths land here

    out = tmp_path / {"import-moveit": "o.yaml", "bench arena": "out.png"}.get(command, "o")
    out_flag = "-o" if command == "import-moveit" else "--out"

    @_settings("flags")
    @given(spec=_flags(command), drop=st.integers(min_value=0, max_value=12))
    def run(spec, drop):
        words, pos, fs = spec
        argv = [*words, *(pos[:-1] if drop == 0 and pos else pos)]  # sometimes a positional is missing
        for flag, value in fs:
            argv += [flag] if value is None else [flag, value]
        if command not in ("validate", "view", "covers") and not any(f in ("--out", "-o") for f, _ in fs):
            argv += [out_flag, str(out)]
        _run(argv, capfd, out)
        assert list(tmp_path.iterdir()) == [], argv  # refused, or stopped at its work: nothing written

    run()


# ----------------------------------------------------------------------
# motion: blocks
NUM = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                st.sampled_from([0.0, 1e-320, 1e-300, 1e-9, 0.008, 0.0079, 0.002, 1.0, 99.9, 100.0, 100.1, 1e6,
                                 -1.0, 1e308]),
                st.integers(min_value=-10, max_value=10))
VEC3 = st.one_of(st.lists(NUM, min_size=3, max_size=3), st.lists(NUM, max_size=5), NUM, st.text(max_size=3))
QUAT = st.one_of(st.lists(NUM, min_size=4, max_size=4), st.sampled_from([[0, 0, 0, 1], [0, 0, 2, 0],
                                                                          [0, -0.38, 0, 0.92], [0, 0, 0, 0]]))


@st.composite
def motions(draw):
    kind = draw(st.sampled_from(["linear", "sinusoid", "waypoints", "spiral", 7, None]))
    m: dict = {"type": kind}
    if kind == "linear":
        m["velocity"] = draw(VEC3)
        if draw(st.booleans()):
            m["angular_velocity"] = draw(VEC3)
    elif kind == "sinusoid":
        m["amplitude"] = draw(VEC3)
        m["period"] = draw(NUM)
        if draw(st.booleans()):
            m["phase"] = draw(NUM)
    elif kind == "waypoints":
        n = draw(st.integers(min_value=0, max_value=5))
        start = draw(st.sampled_from([0.0, 1.0, 1e-300]))
        steps = draw(st.lists(st.sampled_from([1e-300, 1e-7, 1e-6, 1e-3, 0.01, 0.5, 1.0, -1.0, 0.0]),
                              min_size=n, max_size=n))
        times = [start]
        for s in steps[1:]:
            times.append(times[-1] + s)
        m["times"] = draw(st.one_of(st.just(times), st.lists(NUM, max_size=4)))
        m["positions"] = draw(st.lists(VEC3, min_size=n, max_size=n + 1))
        if draw(st.booleans()):
            m["orientations"] = draw(st.lists(QUAT, min_size=n, max_size=n))
        if draw(st.booleans()):
            m["loop"] = draw(st.one_of(st.booleans(), NUM))
    if draw(st.integers(min_value=0, max_value=8)) == 0:
        m[draw(st.text(min_size=1, max_size=6))] = 1
    return m


@_settings("motion")
@given(motion=motions(), target=st.sampled_from([1, 0]))
def test_fuzzed_motion_blocks_never_crash(tmp_path_factory, capfd, motion, target):
    tmp = tmp_path_factory.mktemp("motion")
    d = yaml.safe_load(PANDA_BOX.read_text())
    d["obstacles"][target]["motion"] = motion
    f = tmp / "m.yaml"
    try:
        f.write_text(yaml.safe_dump(d, allow_unicode=True))
    except (yaml.YAMLError, ValueError):
        return
    rc = _run(["validate", str(f)], capfd, tmp / "o")
    if rc == 0:  # accepted: within the documented bounds, and finite wherever it is asked
        from vfplan_pin.io.scenario import load_scenario

        m = load_scenario(f).obstacles[target].motion
        if m is None:
            return
        v, w = m.peak_speeds()
        assert v <= MAX_SPEED_M_S and w <= MAX_ANGULAR_SPEED_RAD_S, motion
        if isinstance(m, SinusoidMotion):
            assert m.period >= MIN_PERIOD_S
        for t in (0.0, 0.001, 1.0, 599.0):
            p, R = m.pose(t)
            assert all(math.isfinite(x) for x in p) and all(math.isfinite(x) for x in R.ravel())


# ----------------------------------------------------------------------
# sweep files
PATHS = ["field.k_f", "field.kf", "attraction.k_att", "attraction.k_s", "termination.max_iterations",
         "hybrid.global_planner", "hybrid.max_replans", "dynamics.dt", "dynamics.mode", "ellipsoids.kp",
         "field.nope", "nope.k_f", "k_f", "", "field.k_f.x"]
VALUE = st.one_of(NUM, st.sampled_from(["RRTConnect", "NoSuch", "paper", "", True, None, [], {}]))


@st.composite
def sweeps(draw):
    d: dict = {"name": draw(st.sampled_from(["s", "", "../up", "a b", 5]))}
    d["methods"] = draw(st.one_of(st.just(["vf"]), st.lists(st.sampled_from(["vf", "hybrid", "ompl", "rrt", 3]),
                                                            max_size=3)))
    d["scenarios"] = draw(st.lists(st.sampled_from([TASK1, WALKER, "nope.yaml", 4]), max_size=2))
    params: dict = {}
    for path in draw(st.lists(st.sampled_from(PATHS), max_size=3)):
        params[path] = draw(st.one_of(
            st.lists(VALUE, max_size=4),
            st.fixed_dictionaries({draw(st.sampled_from(["log_uniform", "uniform", "normal"])):
                                   st.lists(NUM, max_size=3), "samples": st.one_of(NUM, st.just(2))}),
            VALUE))
    d["parameters"] = params
    if draw(st.booleans()):
        d["budgets"] = {draw(st.sampled_from(["max_iterations", "vf_time_s", "colour"])): draw(NUM)}
    if draw(st.integers(min_value=0, max_value=5)) == 0:
        d["seed"] = draw(NUM)
    return d


@_settings("sweep")
@given(doc=sweeps())
def test_fuzzed_sweep_files_never_crash(tmp_path_factory, capfd, monkeypatch, doc):
    from vfplan_pin.bench import sweep

    def reached(*a, **k):
        raise Reached

    monkeypatch.setattr(sweep, "run_sweep", reached)
    tmp = tmp_path_factory.mktemp("sweep")
    f = tmp / "s.yaml"
    try:
        f.write_text(yaml.safe_dump(doc, allow_unicode=True))
    except (yaml.YAMLError, ValueError):
        return
    _run(["sweep", str(f), "--out", str(tmp / "o")], capfd, tmp / "o")
