"""The method registry, the exception tree and the parameter objects' validation."""

from __future__ import annotations

import dataclasses
import pickle
from pathlib import Path

import pytest

from vfplan_pin import api, registry
from vfplan_pin.config import METHOD_NAMES, HybridParams, PlannerConfig, TerminationParams, TimingOptions
from vfplan_pin.engine.planner import Planner
from vfplan_pin.errors import ConfigError, InputError, OutputError, ScenarioError, VfplanError
from vfplan_pin.forces.ellipsoid_force import EllipsoidFieldForce
from vfplan_pin.forces.exact_field import ExactDistanceForce
from vfplan_pin.io.scenario import build_problem, load_scenario, parse_scenario
from vfplan_pin.methods.hybrid import HybridInfo, HybridPlanner, OmplOnlyPlanner
from vfplan_pin.methods.vf import VirtualForcePlanner

REPO = Path(__file__).resolve().parent.parent
TASK1 = REPO / "scenarios" / "paper_task1.yaml"


@pytest.fixture(scope="module")
def task1():
    return build_problem(load_scenario(TASK1))


# ----------------------------------------------------------------------
# the registry
def test_registry_is_the_one_table_of_methods():
    assert tuple(registry.METHODS) == METHOD_NAMES == ("vf", "vf-exact", "hybrid", "ompl")
    spec = registry.METHODS
    assert spec["vf"].planner_class() is spec["vf-exact"].planner_class() is VirtualForcePlanner
    assert spec["hybrid"].planner_class() is HybridPlanner and spec["ompl"].planner_class() is OmplOnlyPlanner
    assert spec["vf-exact"].field_class() is ExactDistanceForce
    assert all(spec[m].field_class() is EllipsoidFieldForce for m in ("vf", "hybrid", "ompl"))
    with pytest.raises(TypeError):
        registry.METHODS["rrt"] = spec["vf"]  # read-only


@pytest.mark.parametrize("method", METHOD_NAMES)
def test_make_planner_gives_each_method_its_planner_and_field(task1, method):
    planner = api.make_planner(task1, method)
    assert isinstance(planner, Planner)  # the one contract
    assert type(planner) is registry.METHODS[method].planner_class()
    assert planner.method == method and planner.config.method == method
    engine = planner.engine if hasattr(planner, "engine") else planner.vf.engine
    assert type(engine.assembly.field) is registry.METHODS[method].field_class()
    assert task1.planner.method == "vf"  # the problem's parameters are not rewritten


def test_make_planner_defaults_and_config(task1):
    p = api.make_planner(task1)  # the public signature: the problem's planner.method
    assert type(p) is VirtualForcePlanner and p.config is task1.planner
    cfg = task1.planner.replace(seed=7, termination=TerminationParams(max_iterations=5))
    p = api.make_planner(task1, "vf-exact", config=cfg)
    assert p.config.method == "vf-exact" and p.config.seed == 7 and p.config.termination.max_iterations == 5
    p = api.make_planner(task1, config=cfg.replace(method="hybrid"))  # config.method when no method
    assert type(p) is HybridPlanner
    res = api.plan(task1, "vf")
    assert res.method == "vf" and res.success and res.info is None


def test_hybrid_result_carries_its_typed_info(task1):
    cfg = task1.planner.replace(hybrid=HybridParams(ompl_iterations=3000, band_iterations=2))
    res = api.make_planner(task1, "hybrid", config=cfg).plan(task1.start, task1.targets)
    assert isinstance(res.info, HybridInfo) and res.info.vf_layer and res.info.ompl_solves >= 1
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.info.replans = 3  # type: ignore[misc]
    m = res.info.metrics()
    assert m["ompl_solves"] == res.info.ompl_solves and m["vf_band"]["iterations"] == 2
    assert res.time_per_iteration_us is None  # a followed global path has no VF iterations to time
    ompl = api.make_planner(task1, "ompl", config=cfg).plan(task1.start, task1.targets)
    assert isinstance(ompl.info, HybridInfo) and not ompl.info.vf_layer


def test_make_planner_unknown_method_lists_the_known_ones(task1):
    with pytest.raises(ConfigError, match=r"make_planner\.method: expected one of vf, vf-exact, hybrid, ompl, "
                                          r"got 'rrt'"):
        api.make_planner(task1, "rrt")
    with pytest.raises(ValueError):  # a ConfigError is a ValueError
        api.make_planner(task1, "")


# ----------------------------------------------------------------------
# the exception tree
def test_exception_tree():
    assert issubclass(ConfigError, VfplanError) and issubclass(ConfigError, ValueError)
    assert not issubclass(ConfigError, InputError)
    assert issubclass(OutputError, InputError)
    from vfplan_pin.io import output

    assert output.OutputError is OutputError  # still importable where it was


def test_config_error_is_one_line_structured_and_picklable():
    e = ConfigError("TimingOptions.rate_hz", "a number in (0, 100000]", 0.0)
    assert str(e) == "TimingOptions.rate_hz: expected a number in (0, 100000], got 0.0"
    assert (e.key, e.field, e.expected, e.got) == ("TimingOptions.rate_hz", "rate_hz", "a number in (0, 100000]", 0.0)
    assert "\n" not in str(ConfigError("a\nb", "c\nd", "e\nf"))
    for err in (e, ConfigError("k", "x"), ScenarioError("f.yaml", "key", "a thing", 3)):
        back = pickle.loads(pickle.dumps(err))
        assert type(back) is type(err) and str(back) == str(err)


@pytest.mark.parametrize(("build", "key"), [
    (lambda: PlannerConfig(method="rrt"), "PlannerConfig.method"),
    (lambda: HybridParams(ompl_iterations=0), "HybridParams.ompl_iterations"),
    (lambda: HybridParams(ompl_iterations=1.5), "HybridParams.ompl_iterations"),
    (lambda: HybridParams(max_replans=101), "HybridParams.max_replans"),
    (lambda: HybridParams(time_limit_s=float("nan")), "HybridParams.time_limit_s"),
    (lambda: TerminationParams(max_iterations=0), "TerminationParams.max_iterations"),
    (lambda: TerminationParams(stall_window=1), "TerminationParams.stall_window"),
    (lambda: TerminationParams(max_time_s=-1.0), "TerminationParams.max_time_s"),
    (lambda: TimingOptions(rate_hz=0), "TimingOptions.rate_hz"),
    (lambda: TimingOptions(rate_hz=1e6), "TimingOptions.rate_hz"),
    (lambda: TimingOptions(velocity_scale=1.5), "TimingOptions.velocity_scale"),
    (lambda: TimingOptions(acceleration_scale=float("nan")), "TimingOptions.acceleration_scale"),
    (lambda: dataclasses.replace(TimingOptions(), rate_hz=-1.0), "TimingOptions.rate_hz"),  # replace checks too
])
def test_parameter_objects_raise_config_error(build, key):
    with pytest.raises(ConfigError) as exc:
        build()
    assert exc.value.key == key and str(exc.value).startswith(f"{key}: expected ")


def test_valid_parameters():
    assert HybridParams(ompl_iterations=1500).ompl_iterations == 1500 and HybridParams().ompl_iterations is None
    t = TimingOptions(velocity_scale=1, acceleration_scale=0.5, rate_hz=100)
    assert t.velocity_scale == 1.0 and isinstance(t.velocity_scale, float) and t.rate_hz == 100.0
    assert "preset" not in {f.name for f in dataclasses.fields(PlannerConfig)}


def test_timing_limits_raise_config_error():
    from vfplan_pin.adapters.timing import TimingLimits

    with pytest.raises(ConfigError, match=r"TimingLimits\.velocity\[1\]: expected a finite number > 0"):
        TimingLimits(velocity=(1.0, 0.0), acceleration=(1.0, 1.0), jerk=(1.0, 1.0))
    with pytest.raises(ConfigError, match="velocity_scale"):
        TimingLimits(velocity=(1.0,), acceleration=(1.0,), jerk=(1.0,)).scaled(velocity_scale=2.0)


# ----------------------------------------------------------------------
# the scenario's planner: block
def _scenario(planner: dict):
    return {"name": "t", "robot": "denso_vs6556", "start_deg": [120, 0, 90, 0, 90, 0],
            "targets": [{"position": [0.57, 0, 0.5]}], "planner": planner}


def test_planner_block_reads_ompl_iterations_and_checks_the_global_planner():
    sc = parse_scenario(_scenario({"hybrid": {"global_planner": "rrt", "ompl_iterations": 1500}}))
    assert sc.planner.hybrid.global_planner == "rrt" and sc.planner.hybrid.ompl_iterations == 1500
    with pytest.raises(ScenarioError, match=r"x\.yaml: planner\.hybrid\.global_planner: an OMPL geometric planner, "
                                            r"one of: .*RRTConnect.* \(got 'NoSuch'\)"):
        parse_scenario(_scenario({"hybrid": {"global_planner": "NoSuch"}}), source="x.yaml")
    with pytest.raises(ScenarioError, match=r"planner\.hybrid\.global_planner: a supported OMPL planner, not PDST"):
        parse_scenario(_scenario({"hybrid": {"global_planner": "pdst"}}))


def test_preset_is_gone():
    """The dead ``preset`` option was removed: the defaults are the paper's constants."""
    with pytest.raises(ScenarioError, match=r"planner"):
        parse_scenario(_scenario({"preset": "paper"}))


def test_ompl_names_are_the_adapters():
    from vfplan_pin.adapters.ompl import space
    from vfplan_pin.io import ompl_names

    assert ompl_names.planner_names() == space.planner_names()
    assert ompl_names.REFUSED_PLANNERS == space.REFUSED_PLANNERS
    for name in space.planner_names():
        assert ompl_names.global_planner_problem(name) is None
        assert ompl_names.global_planner_problem(name.lower()) is None  # case-insensitive, as ompl_planner
    for name in ("LBKPIECE1", "PDST", "NoSuch", ""):
        assert ompl_names.global_planner_problem(name) is not None
