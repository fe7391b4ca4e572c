"""Each parameter rule is declared once: Python, a scenario file and the CLI accept exactly the same values.

For every field of every config object a scenario reaches (``planner:``,
``timing:``, ``online:``), probe values around its declared rule are given
both ways, to the dataclass and to the YAML reader, and the two must agree
value for value: both accept (and store the same value), or both refuse,
the file naming the key path and the object naming ``Class.field``.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from vfplan_pin.config import OnlineOptions, PlannerConfig, TimingOptions
from vfplan_pin.errors import ConfigError, ScenarioError
from vfplan_pin.io.scenario import parse_scenario
from vfplan_pin.params import KINDS, Rule, RuleViolation, describe, flat_nested, nested_of, param, rules_of

#: The scenario blocks and the config object each one reads.
BLOCKS = {"planner": PlannerConfig, "timing": TimingOptions, "online": OnlineOptions}


def _fields(cls, key_prefix: str, obj_prefix: tuple[str, ...] = ()):
    """``(class, field, rule, yaml key path, path of nested objects from the block's object)`` of every field."""
    flat = flat_nested(cls)
    for name, rule in rules_of(cls).items():
        yield cls, name, rule, f"{key_prefix}.{name}", obj_prefix
    for name, sub in nested_of(cls).items():
        prefix = key_prefix if name in flat else f"{key_prefix}.{name}"
        yield from _fields(sub, prefix, obj_prefix + (name,))


ALL_FIELDS = [f for block, cls in BLOCKS.items() for f in _fields(cls, block)]


def _probes(rule: Rule) -> list:
    """Values around the rule: its bounds, just outside them, the wrong types, NaN and infinity, none."""
    out: list = [None, "x", True, [1.0], {"a": 1}, float("nan"), float("inf"), -float("inf")]
    lo = rule.gt if rule.gt is not None else rule.ge
    hi = rule.lt if rule.lt is not None else rule.le
    for b in (lo, hi):
        if b is not None:
            out += [b, b - 1e-9 * max(1.0, abs(b)), b + 1e-9 * max(1.0, abs(b)), b - 1, b + 1]
    out += [0, 1, 2, 0.5, 1.5, -1, 1e300]
    if rule.kind == "integer":
        out += [int(lo) if lo is not None else 0, int(hi) if hi is not None else 10, 3]
    if rule.kind in ("vector", "number_or_vector"):
        out += [[], [0.0, 1.0], [1.0, float("nan")], [-1.0, 2.0], [1.0, "a"]]
    for c in rule.choices or ():
        out += [c]
    return out


def _python(cls, name, value):
    try:
        obj = cls(**{name: value})
    except ConfigError as exc:
        return "refused", exc
    return "accepted", getattr(obj, name)


def _scenario(block: str, mapping: dict) -> dict:
    return {"name": "t", "robot": "denso_vs6556", "start_deg": [120, 0, 90, 0, 90, 0],
            "targets": [{"position": [0.57, 0, 0.5]}], block: mapping}


def _yaml(block: str, key_path: str, obj_path: tuple[str, ...], name: str, value):
    keys = key_path.split(".")[1:]
    mapping: dict = {}
    node = mapping
    for k in keys[:-1]:
        node = node.setdefault(k, {})
    node[keys[-1]] = value
    try:
        sc = parse_scenario(_scenario(block, mapping), source="s.yaml")
    except ScenarioError as exc:
        return "refused", exc
    obj = getattr(sc, block)
    for part in obj_path:
        obj = getattr(obj, part)
    return "accepted", getattr(obj, name)


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return type(a) is type(b) and a == b


@pytest.mark.parametrize(("cls", "name", "rule", "key_path", "obj_path"), ALL_FIELDS,
                         ids=[f[3] for f in ALL_FIELDS])
def test_every_field_has_the_same_rule_in_python_and_in_a_file(cls, name, rule, key_path, obj_path):
    block = key_path.split(".")[0]
    for value in _probes(rule):
        if rule.check == "ompl_planner" and isinstance(value, str):
            continue  # a name OMPL must know: checked by the reader only (test_registry)
        py, got_py = _python(cls, name, value)
        if value is None:  # in a file, an empty key is an absent one (the default)
            assert _yaml(block, key_path, obj_path, name, value)[0] == "accepted"
            continue
        yml, got_yml = _yaml(block, key_path, obj_path, name, value)
        assert py == yml, f"{key_path} = {value!r}: Python {py} ({got_py}), file {yml} ({got_yml})"
        if py == "accepted":
            assert _same(got_py, got_yml), f"{key_path} = {value!r}: {got_py!r} != {got_yml!r}"
        else:
            assert f"{cls.__name__}." in str(got_py)  # the object names Class.field (or the rule across fields)
            assert str(got_yml).startswith(f"s.yaml: {key_path}") or str(got_yml).startswith("s.yaml: " + block), \
                str(got_yml)


def test_every_config_field_is_declared():
    """No config field escapes its rule: every field is a declared parameter or a nested object."""
    def walk(cls):
        declared = set(rules_of(cls)) | set(nested_of(cls))
        assert {f.name for f in dataclasses.fields(cls)} == declared, cls.__name__
        for sub in nested_of(cls).values():
            walk(sub)
    for cls in BLOCKS.values():
        walk(cls)


def test_the_disagreements_of_old_are_gone():
    """The rules that used to differ between a file and the API (issue 22)."""
    assert parse_scenario(_scenario("planner", {"hybrid": {"path_margin_m": 0}})).planner.hybrid.path_margin_m == 0.0
    with pytest.raises(ConfigError, match="DynamicsParams.dt"):  # the API caps dt as the file does
        PlannerConfig().dynamics.__class__(dt=11.0)
    with pytest.raises(ScenarioError, match=r"planner\.dynamics\.dt: a number in \(0, 10\] \[s\]"):
        parse_scenario(_scenario("planner", {"dynamics": {"dt": 11.0}}))


def test_flat_keys_and_cross_field_rules_name_their_key():
    sc = parse_scenario(_scenario("planner", {"max_iterations": 7, "stall_window": 3}))
    assert sc.planner.termination.max_iterations == 7 and sc.planner.termination.stall_window == 3
    with pytest.raises(ScenarioError, match=r"s\.yaml: online\.check_rate_hz: a whole multiple of the control rate"):
        parse_scenario(_scenario("online", {"rate_hz": 300, "check_rate_hz": 1000}), source="s.yaml")
    with pytest.raises(ScenarioError, match=r"planner\.termination: a known key"):
        parse_scenario(_scenario("planner", {"termination": {"max_iterations": 3}}))


def test_rule_words_and_help_texts():
    assert Rule(kind="number", gt=0.0, le=1.0).expected() == "a number in (0, 1]"
    assert Rule(kind="integer", ge=1).expected() == "an integer >= 1"
    assert Rule(kind="number", gt=0.0, unit="s", optional=True).expected() == "a number > 0 [s], or null (none)"
    assert Rule(kind="choice", choices=(True, False, "support")).expected() == "one of: true, false, 'support'"
    assert describe(TimingOptions, "rate_hz") == "a number in (0, 100000] [Hz] (default 250)"
    with pytest.raises(RuleViolation):
        Rule(kind="choice", choices=(True, False)).coerce(1)  # 1 is not True here
    with pytest.raises(ConfigError):
        Rule(kind="nothing")
    assert set(KINDS) >= {r.kind for *_, r, _, _ in ALL_FIELDS}


def test_param_infers_its_kind():
    @dataclasses.dataclass(frozen=True, kw_only=True)
    class P:
        a: float = param(1.0, gt=0)
        b: int = param(2, ge=0)
        c: bool = param(True)
        d: str = param("x", choices=("x", "y"))

    kinds = {n: r.kind for n, r in rules_of(P).items()}
    assert kinds == {"a": "number", "b": "integer", "c": "boolean", "d": "string"}


def test_the_schema_example_in_scenarios_readme_is_a_valid_file():
    """scenarios/README.md's example names only keys the reader knows, with values its rules accept."""
    import re
    from pathlib import Path

    import yaml

    text = (Path(__file__).resolve().parent.parent / "scenarios" / "README.md").read_text(encoding="utf-8")
    block = re.search(r"```yaml\n(.*?)```", text, re.S)
    assert block, "scenarios/README.md has a yaml example"
    data = yaml.safe_load(block.group(1))
    data["obstacles"] = [ob for ob in data["obstacles"] if ob["type"] not in ("mesh", "points")]  # no files here
    sc = parse_scenario(data, source="scenarios/README.md")
    assert sc.planner.hybrid.band_iterations == data["planner"]["hybrid"]["band_iterations"]
    assert sc.online.rate_hz == data["online"]["rate_hz"]
