"""Fuzzed scenario files through `vfplan validate` and `vfplan plan`, in-process.

Every file, valid or mutated (wrong types, missing keys, NaN and inf, huge and
negative sizes, empty lists, unknown keys, duplicate names, unicode names,
deep nesting, broken YAML), ends in success, or exit 2 with one line naming
the file; never a traceback.  CI runs ``FUZZ_EXAMPLES`` (default 500)
examples; ``VFPLAN_FUZZ_EXAMPLES=10000 pytest tests/test_fuzz.py`` runs more.
"""

from __future__ import annotations

import copy
import math
import os
from pathlib import Path

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vfplan_pin.cli.main import main

REPO = Path(__file__).resolve().parent.parent
BASE = yaml.safe_load((REPO / "scenarios" / "panda_box.yaml").read_text())
BASE["planner"]["max_iterations"] = 40  # keep each plan short: the point is robustness, not success
FUZZ_EXAMPLES = int(os.environ.get("VFPLAN_FUZZ_EXAMPLES", "500"))

WEIRD = [None, True, -1, 0, 1e308, -1e308, math.nan, math.inf, -math.inf, "", "x", "ümlaut ☃", [], {}, [[]],
         [1, 2], [math.nan] * 3, [1e9, 1e9, 1e9], [-0.1, 0.2, 0.3], {"a": {"b": {"c": {}}}}, "0.1", [None] * 3]


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


ALL_PATHS = [p for p in _paths(BASE) if p]


def _set(doc, path, value, delete=False):
    node = doc
    for k in path[:-1]:
        node = node[k]
    if delete:
        if isinstance(node, dict):
            node.pop(path[-1], None)
        else:
            node.pop(path[-1])
    else:
        node[path[-1]] = value


mutation = st.one_of(
    st.tuples(st.just("set"), st.sampled_from(ALL_PATHS), st.sampled_from(WEIRD)),
    st.tuples(st.just("delete"), st.sampled_from(ALL_PATHS), st.none()),
    st.tuples(st.just("unknown_key"), st.sampled_from([p for p in ALL_PATHS if len(p) <= 2] + [()]),
              st.text(min_size=1, max_size=8)),
    st.tuples(st.just("dup_name"), st.just(()), st.none()),
    st.tuples(st.just("unicode_name"), st.just(()), st.text(min_size=1, max_size=30)),
    st.tuples(st.just("deep"), st.sampled_from(ALL_PATHS), st.integers(min_value=5, max_value=400)),
    st.tuples(st.just("scale"), st.sampled_from(ALL_PATHS), st.floats(allow_nan=True, allow_infinity=True)),
)


def _mutate(doc, muts):
    for kind, path, arg in muts:
        try:
            if kind == "set":
                _set(doc, path, copy.deepcopy(arg))
            elif kind == "delete":
                _set(doc, path, None, delete=True)
            elif kind == "unknown_key":
                node = doc
                for k in path:
                    node = node[k]
                if isinstance(node, dict):
                    node[arg] = 1
            elif kind == "dup_name":
                doc["obstacles"].append(copy.deepcopy(doc["obstacles"][0]))
            elif kind == "unicode_name":
                doc["name"] = arg
                doc["obstacles"][0]["name"] = arg
            elif kind == "deep":
                v: object = 0
                for _ in range(arg):
                    v = [v]
                _set(doc, path, v)
            elif kind == "scale":
                node = doc
                for k in path[:-1]:
                    node = node[k]
                if isinstance(node[path[-1]], (int, float)) and not isinstance(node[path[-1]], bool):
                    node[path[-1]] = node[path[-1]] * arg
        except (KeyError, IndexError, TypeError, AttributeError):
            pass  # the path no longer exists after an earlier mutation
    return doc


def _dump(doc) -> str:
    try:
        return yaml.safe_dump(doc, allow_unicode=True, sort_keys=False)
    except (yaml.YAMLError, RecursionError):
        return "name: [unclosed\n"


def _check(tmp_path, text: str, capfd):
    f = tmp_path / "s.yaml"
    f.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    for argv in (["validate", str(f)], ["plan", str(f), "--out", str(out), "--quiet"]):
        rc = main(argv)
        cap = capfd.readouterr()
        assert rc in (0, 1, 2), (argv[0], rc)
        assert "Traceback" not in cap.err and "Traceback" not in cap.out
        if rc == 2:
            lines = cap.err.strip().splitlines()
            assert len(lines) == 1, cap.err
            assert str(f) in lines[0] or "<command line>" in lines[0] or str(out) in lines[0], lines[0]
            assert not out.exists()
        if argv[0] == "plan" and rc in (0, 1):
            assert (out / "metrics.json").is_file()
    if out.exists():
        import shutil

        shutil.rmtree(out)


@settings(max_examples=FUZZ_EXAMPLES, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(muts=st.lists(mutation, min_size=0, max_size=3), broken=st.integers(min_value=0, max_value=30))
def test_fuzzed_scenarios_never_crash(tmp_path, capfd, muts, broken):
    text = _dump(_mutate(copy.deepcopy(BASE), muts))
    if broken == 0:  # sometimes break the YAML itself
        text = text[: len(text) // 2] + "\n  - : ] {"
    elif broken == 1:
        text = "\t" + text
    _check(tmp_path, text, capfd)
