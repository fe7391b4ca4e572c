"""Bad input, as the CLI user meets it.

The spec: "Bad input gets one clear line that names the file, the key path, and
what was expected, with exit code 2.  Nothing is written."

Every case writes a scenario file into ``tmp_path`` (the paper's Task 1
scenario, mutated) and runs ``vfplan plan FILE --out tmp_path/out`` in-process.
stderr is captured at the file-descriptor level (``capfd``), so that anything a
C++ library prints past Python counts against the one-line rule too.  The same
file is then given to ``vfplan validate``, which must print the same line.
"""

from __future__ import annotations

import copy
import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from vfplan_pin.cli.main import main

REPO = Path(__file__).resolve().parent.parent
TASK1 = REPO / "scenarios" / "paper_task1.yaml"
TASK1_TEXT = TASK1.read_text(encoding="utf-8")
BASE = yaml.safe_load(TASK1_TEXT)

# a place for extra obstacles that is far from the arm and its path
FAR = [-0.6, -0.6, 1.6]


def _mut(fn):
    data = copy.deepcopy(BASE)
    fn(data)
    return data


def _pop(key):
    return lambda d: d.pop(key)


def _set(key, value):
    return lambda d: d.__setitem__(key, value)


def _add_obstacle(**ob):
    return lambda d: d["obstacles"].append(ob)


def _ob(i, **kw):
    return lambda d: d["obstacles"][i].update(kw)


def _target(**kw):
    return lambda d: d["targets"][0].update(kw)


def _moving(motion):
    """Task 1 with a third obstacle, far from the arm, that carries ``motion`` (obstacles[2].motion)."""
    return _mut(_add_obstacle(name="mover", type="box", size=[0.1, 0.1, 0.1], position=FAR, motion=motion))


_WP3 = {"type": "waypoints", "times": [0, 1, 2], "positions": [[0, 0, 0], [0, 0.1, 0], [0, 0, 0]]}


def _task1_text(old: str, new: str) -> str:
    assert old in TASK1_TEXT
    return TASK1_TEXT.replace(old, new)


def _aux_garbage_mesh(tmp: Path) -> None:
    (tmp / "garbage.stl").write_bytes(bytes(range(256)) * 16)


def _aux_npy_10x2(tmp: Path) -> None:
    np.save(tmp / "flat.npy", np.zeros((10, 2)))


def _aux_npy_pickled(tmp: Path) -> None:
    # an object array of the right shape: only a pickle can hold it
    arr = np.empty((10, 3), dtype=object)
    arr[:] = 0.25
    np.save(tmp / "pickled.npy", arr, allow_pickle=True)


def _aux_npy_pickled_1d(tmp: Path) -> None:
    arr = np.empty(3, dtype=object)
    arr[:] = [1.0, "x", None]
    np.save(tmp / "pickled1d.npy", arr, allow_pickle=True)


# Box enclosing the Denso's wrist and flange at the Task 1 start pose
# (the home pose: the end-effector is at about (0.370, 0, 0.615)).
CAGE_CENTRE = (0.37, 0.0, 0.615)
CAGE_SIZE = (0.2, 0.2, 0.2)

# (id, scenario data or YAML text, auxiliary-file writer or None,
#  key path that must appear, regex of what was expected (case-insensitive))
CASES = [
    # -- missing keys
    ("missing-targets", _mut(_pop("targets")), None, "targets", r"required|missing"),
    ("missing-robot", _mut(_pop("robot")), None, "robot", r"required|missing"),
    ("missing-name", _mut(_pop("name")), None, "name", r"required|missing"),
    ("missing-start", _mut(_pop("start_deg")), None, "start_deg", r"required|missing"),
    ("missing-obstacle-size", _mut(lambda d: d["obstacles"][1].pop("size")), None,
     "obstacles[1].size", r"required|missing"),
    # -- wrong types
    ("start-string", _mut(_set("start_deg", "abc")), None, "start_deg", r"list|number"),
    ("obstacles-mapping", _mut(_set("obstacles", {})), None, "obstacles", r"list"),
    ("size-with-string", _mut(_ob(0, size=[1.2, "wide", 0.05])), None, "obstacles[0].size", r"number"),
    ("tolerance-negative", _mut(_target(tolerance=-1)), None, "targets[0].tolerance", r"> ?0|positive"),
    ("top-level-list", "- name: paper_task1\n- robot: denso_vs6556\n", None, "<root>", r"mapping"),
    ("empty-file", "", None, "<root>", r"mapping"),
    # -- unknown names
    ("unknown-robot", _mut(_set("robot", "no_such_robot")), None, "robot",
     r"denso_vs6556.*panda.*ur5"),
    ("unknown-obstacle-type", _mut(_ob(0, type="blob")), None, "obstacles[0].type",
     r"box.*plate.*sphere.*cylinder.*capsule.*mesh.*points"),
    ("unknown-top-level-key", _mut(_set("colour", "red")), None, "colour", r"known key"),
    ("unknown-obstacle-key", _mut(_ob(0, colour="red")), None, "obstacles[0].colour", r"known key"),
    # -- the start
    ("five-joints", _mut(_set("start_deg", [120, 0, 90, 0, 90])), None, "start_deg", r"\b6\b"),
    ("start-beyond-limit", _mut(_set("start_deg", [120, 150, 90, 0, 90, 0])), None, "start_deg[1]",
     r"joint2.*limit"),
    ("start-in-collision",
     _mut(_add_obstacle(name="cage", type="box", size=list(CAGE_SIZE), position=list(CAGE_CENTRE))), None,
     "start_deg", r"collision"),
    # -- targets
    ("target-out-of-reach", _mut(_target(position=[5, 0, 0.5])), None, "targets[0].position", r"reach"),
    # -- unreadable files
    ("mesh-missing", _mut(_add_obstacle(name="m", type="mesh", file="no_such.stl", position=FAR)), None,
     "obstacles[2].file", r"mesh"),
    ("mesh-garbage", _mut(_add_obstacle(name="m", type="mesh", file="garbage.stl", position=FAR)),
     _aux_garbage_mesh, "obstacles[2].file", r"mesh"),
    ("points-missing", _mut(_add_obstacle(name="p", type="points", file="no_such.npy")), None,
     "obstacles[2].file", r"points|N x 3"),
    ("points-10x2", _mut(_add_obstacle(name="p", type="points", file="flat.npy")), _aux_npy_10x2,
     "obstacles[2].file", r"N x 3"),
    ("points-pickled", _mut(_add_obstacle(name="p", type="points", file="pickled.npy")), _aux_npy_pickled,
     "obstacles[2].file", r"N x 3|point"),
    ("points-pickled-1d", _mut(_add_obstacle(name="p", type="points", file="pickled1d.npy")),
     _aux_npy_pickled_1d, "obstacles[2].file", r"N x 3|point"),
    # -- YAML itself
    ("yaml-unclosed", "name: [unclosed\n", None, "line", r"YAML"),
    ("yaml-duplicate-key", TASK1_TEXT + "name: again\n", None, "name", r"duplicate"),
    # -- non-finite numbers
    ("nan-position", _task1_text("[0.57, 0, 0.50]", "[.nan, 0, 0.50]"), None, "targets[0].position", r"finite"),
    ("inf-position", _task1_text("[0.57, 0, 0.50]", "[0.57, .inf, 0.50]"), None, "targets[0].position",
     r"finite"),
    ("minus-inf-size", _task1_text("[0.01, 0.9, 0.8]", "[0.01, -.inf, 0.8]"), None, "obstacles[1].size",
     r"finite"),
    ("nan-start", _task1_text("[0, 0, 90, 0, 90, 0]", "[0, .nan, 90, 0, 90, 0]"), None, "start_deg",
     r"finite"),
    # -- consistency
    ("duplicate-obstacle-name", _mut(_ob(1, name="bench")), None, "obstacles[1].name", r"unique"),
    ("hole-outside-plate", _mut(lambda d: d["obstacles"][1]["holes"][0].update(center=[0, 0.40])), None,
     "obstacles[1].holes[0]", r"inside"),
    # -- the planner: block
    ("unknown-method", _mut(lambda d: d["planner"].update(method="rrt")), None, "planner.method",
     r"vf.*vf-exact.*hybrid.*ompl"),
    ("unknown-global-planner", _mut(lambda d: d["planner"].update(hybrid={"global_planner": "NoSuch"})), None,
     "planner.hybrid.global_planner", r"OMPL geometric planner, one of: .*RRTConnect.*\(got 'NoSuch'\)"),
    ("refused-global-planner", _mut(lambda d: d["planner"].update(hybrid={"global_planner": "LBKPIECE1"})), None,
     "planner.hybrid.global_planner", r"last valid state"),
    ("ompl-iterations-zero", _mut(lambda d: d["planner"].update(hybrid={"ompl_iterations": 0})), None,
     "planner.hybrid.ompl_iterations", r"an integer in \[1, 1000000000\], or null"),
    ("preset-removed", _mut(lambda d: d["planner"].update(preset="paper")), None, "planner", r"preset"),
    ("rate-too-high", _mut(_set("timing", {"rate_hz": 1.0e6})), None, "timing.rate_hz",
     r"a number in \(0, 100000\] \[Hz\]"),
    ("velocity-scale-zero", _mut(_set("timing", {"velocity_scale": 0})), None, "timing.velocity_scale",
     r"a number in \(0, 1\]"),
    ("timing-method-unknown", _mut(_set("timing", {"method": "fast"})), None, "timing.method",
     r"one of: blend, rest-to-rest, waypoints \(got 'fast'\)"),
    ("timing-tolerance-negative", _mut(_set("timing", {"tolerance": -0.1})), None, "timing.tolerance",
     r"a number in \[0, 1\] \[rad\]"),
    ("timing-tolerance-text", _mut(_set("timing", {"tolerance": "small"})), None, "timing.tolerance", r"number"),
    # -- an obstacle's motion: block (issue 15)
    ("motion-not-mapping", _moving([0, 0.1, 0]), None, "obstacles[2].motion", r"mapping"),
    ("motion-type-missing", _moving({"velocity": [0, 0.1, 0]}), None, "obstacles[2].motion.type",
     r"required|missing"),
    ("motion-type-unknown", _moving({"type": "teleport"}), None, "obstacles[2].motion.type",
     r"motion type, one of: linear, waypoints, sinusoid \(got 'teleport'\)"),
    ("motion-unknown-key", _moving({"type": "linear", "velocity": [0, 0.1, 0], "speed": 1}), None,
     "obstacles[2].motion.speed", r"known key.*angular_velocity, type, velocity"),
    ("motion-key-of-another-type", _moving({"type": "linear", "velocity": [0, 0.1, 0], "period": 2}), None,
     "obstacles[2].motion.period", r"known key"),
    ("motion-velocity-missing", _moving({"type": "linear"}), None, "obstacles[2].motion.velocity",
     r"required|missing"),
    ("motion-velocity-two", _moving({"type": "linear", "velocity": [0, 0.1]}), None, "obstacles[2].motion.velocity",
     r"3 finite numbers \(got '2 items'\)"),
    ("motion-angular-nan", _moving({"type": "linear", "velocity": [0, 0, 0], "angular_velocity": [0, math.nan, 0]}),
     None, "obstacles[2].motion.angular_velocity", r"finite"),
    ("motion-times-not-increasing", _moving({**_WP3, "times": [0, 2, 2]}), None, "obstacles[2].motion.times",
     r"strictly increasing"),
    ("motion-times-decreasing", _moving({**_WP3, "times": [0, 2, 1]}), None, "obstacles[2].motion.times",
     r"strictly increasing.*1 after 2"),
    ("motion-times-negative", _moving({**_WP3, "times": [-1, 0, 1]}), None, "obstacles[2].motion.times",
     r"non-negative"),
    ("motion-times-one", _moving({**_WP3, "times": [0], "positions": [[0, 0, 0]]}), None,
     "obstacles[2].motion.times", r"empty|at least|list"),
    ("motion-positions-count", _moving({**_WP3, "positions": [[0, 0, 0], [0, 0.1, 0]]}), None,
     "obstacles[2].motion.positions", r"one item per time \(3\).*2 items"),
    ("motion-position-length", _moving({**_WP3, "positions": [[0, 0, 0], [0, 0.1], [0, 0, 0]]}), None,
     "obstacles[2].motion.positions[1]", r"3 finite numbers"),
    ("motion-orientations-count", _moving({**_WP3, "orientations": [[0, 0, 0, 1]]}), None,
     "obstacles[2].motion.orientations", r"one item per time \(3\)"),
    ("motion-orientation-zero", _moving({**_WP3, "orientations": [[0, 0, 0, 1], [0, 0, 0, 0], [0, 0, 0, 1]]}),
     None, "obstacles[2].motion.orientations[1]", r"not all zero"),
    ("motion-loop-open", _moving({**_WP3, "positions": [[0, 0, 0], [0, 0.1, 0], [0, 0.2, 0]], "loop": True}),
     None, "obstacles[2].motion.positions", r"closed path"),
    ("motion-loop-open-orientation",
     _moving({**_WP3, "orientations": [[0, 0, 0, 1], [0, 0, 0, 1], [0, 0, 0.6, 0.8]], "loop": True}), None,
     "obstacles[2].motion.orientations", r"closed path"),
    ("motion-loop-not-bool", _moving({**_WP3, "loop": "yes"}), None, "obstacles[2].motion.loop", r"true or false"),
    ("motion-period-zero", _moving({"type": "sinusoid", "amplitude": [0, 0.1, 0], "period": 0}), None,
     "obstacles[2].motion.period", r"period \[s\] > 0"),
    ("motion-period-negative", _moving({"type": "sinusoid", "amplitude": [0, 0.1, 0], "period": -1}), None,
     "obstacles[2].motion.period", r"> 0"),
    ("motion-period-missing", _moving({"type": "sinusoid", "amplitude": [0, 0.1, 0]}), None,
     "obstacles[2].motion.period", r"required|missing"),
    ("motion-phase-text", _moving({"type": "sinusoid", "amplitude": [0, 0.1, 0], "period": 2, "phase": "late"}),
     None, "obstacles[2].motion.phase", r"time \[s\]"),
    ("motion-amplitude-huge", _moving({"type": "sinusoid", "amplitude": [0, 1e3, 0], "period": 2}), None,
     "obstacles[2].motion.amplitude", r"within \+-100"),
    ("moving-start-in-collision",
     _mut(_add_obstacle(name="cage", type="box", size=list(CAGE_SIZE), position=list(CAGE_CENTRE),
                        motion={"type": "linear", "velocity": [0, 1, 0]})), None,
     "start_deg", r"collision.*obstacles at t = 0"),
]


def _write_case(tmp_path: Path, content, aux) -> Path:
    if aux is not None:
        aux(tmp_path)
    path = tmp_path / "scenario.yaml"
    text = content if isinstance(content, str) else yaml.safe_dump(content, sort_keys=False)
    path.write_text(text, encoding="utf-8")
    return path


def _run(capfd, argv: list[str]) -> tuple[int, str, str]:
    capfd.readouterr()
    rc = main(argv)
    out, err = capfd.readouterr()
    return rc, out, err


def _check_one_line(err: str, path: Path, key: str, expected: str) -> str:
    assert "Traceback" not in err, err
    lines = err.splitlines()
    assert len(lines) == 1, f"expected one line on stderr, got {len(lines)}:\n{err}"
    line = lines[0]
    assert err == line + "\n"
    assert str(path) in line, line
    rest = line.split(str(path), 1)[1]  # what follows the file name (which may contain anything)
    assert key in rest, f"key path {key!r} not in: {line}"
    assert re.search(expected, rest, re.IGNORECASE), f"{expected!r} not in: {line}"
    return line


@pytest.mark.parametrize(("content", "aux", "key", "expected"), [c[1:] for c in CASES],
                         ids=[c[0] for c in CASES])
def test_bad_scenario_one_line_exit_2_nothing_written(tmp_path, capfd, content, aux, key, expected):
    path = _write_case(tmp_path, content, aux)
    before = sorted(p.name for p in tmp_path.iterdir())
    out_dir = tmp_path / "out"

    rc, out, err = _run(capfd, ["plan", str(path), "--out", str(out_dir)])
    assert rc == 2, err
    assert out == ""
    line = _check_one_line(err, path, key, expected)
    assert not out_dir.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == before, "something was written"

    rc, out, err = _run(capfd, ["validate", str(path)])
    assert rc == 2
    assert out == ""
    assert err.splitlines() == [line]


def test_start_collision_case_really_collides():
    """The 'start-in-collision' box does enclose the end-effector at the start pose."""
    from vfplan_pin.io.robot_file import load_robot

    robot = load_robot(BASE["robot"])
    ee = robot.ee_position(np.radians(BASE["start_deg"]))
    assert np.all(np.abs(ee - np.asarray(CAGE_CENTRE)) < np.asarray(CAGE_SIZE) / 2)


def test_unchanged_task1_is_accepted():
    """The cases above are the paper's Task 1 with one thing wrong: Task 1 itself is fine."""
    assert main(["validate", str(TASK1)]) == 0


def test_missing_scenario_file(tmp_path, capfd):
    path = tmp_path / "no_such_scenario.yaml"
    rc, out, err = _run(capfd, ["plan", str(path), "--out", str(tmp_path / "out")])
    assert rc == 2
    assert out == ""
    _check_one_line(err, path, "<root>", r"readable")
    assert list(tmp_path.iterdir()) == []


def test_validate_good_file_prints_ok(tmp_path, capfd):
    path = _write_case(tmp_path, copy.deepcopy(BASE), None)
    rc, out, err = _run(capfd, ["validate", str(path)])
    assert rc == 0, err
    assert err == ""
    assert len(out.splitlines()) == 1
    assert str(path) in out and "ok" in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scenario.yaml"]
    assert not (tmp_path / "results").exists()
