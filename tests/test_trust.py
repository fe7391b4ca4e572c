"""Nothing lost, nothing falsely claimed (issue 21): output folders, obstacle speeds, resource limits.

Each case was a defect on the code before it: a user's files deleted by ``--out``, a
collision-free claim where a fast obstacle went through the arm between two samples, a
traceback or an exhausted memory where one line was due.  Hostile inputs run the CLI in a
subprocess under a 2 GiB address-space cap (:func:`capped`; a normal ``vfplan validate``
needs about 0.75 GiB of address space here and 0.3 GiB resident), so a regression fails fast
instead of exhausting the machine.
"""

from __future__ import annotations

import importlib
import json
import math
import os
import re
import resource
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from vfplan_pin.engine.result import Status
from vfplan_pin.io.scenario import build_problem, load_scenario, parse_scenario

cli = importlib.import_module("vfplan_pin.cli.main")
main = cli.main

REPO = Path(__file__).resolve().parent.parent
SCENARIOS = REPO / "scenarios"
TASK1 = SCENARIOS / "paper_task1.yaml"
PANDA_BOX = SCENARIOS / "panda_box.yaml"
WALKER = SCENARIOS / "dynamic_panda_walker.yaml"
DATA = Path(os.environ.get("VFPLAN_MBM_DATA") or REPO.parent / "shared" / "data" / "motionbenchmaker")
#: The marker of a result folder vfplan wrote (``vfplan_pin.io.output.MARKER``; spelled here so that this
#: file also runs, and fails, against the code before it).
MARKER = ".vfplan-result"
#: The address-space cap of the hostile-input subprocesses [bytes].
MEMORY_CAP = 2 * 1024 ** 3
LINE = re.compile(r"^vfplan: error: .+: .+")


def capped(argv: list[str], stdin: bytes | None = None, cwd: Path | None = None, timeout: float = 120.0):
    """``vfplan ARGV`` in a subprocess with at most :data:`MEMORY_CAP` of address space."""
    def limit():  # pragma: no cover - runs in the child
        resource.setrlimit(resource.RLIMIT_AS, (MEMORY_CAP, MEMORY_CAP))

    code = "import sys; from vfplan_pin.cli.main import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.run([sys.executable, "-c", code, *argv], input=stdin, capture_output=True, timeout=timeout,
                          preexec_fn=limit, cwd=cwd)


def capped_python(code: str, timeout: float = 120.0):
    """``python -c CODE`` in a subprocess with at most :data:`MEMORY_CAP` of address space."""
    def limit():  # pragma: no cover - runs in the child
        resource.setrlimit(resource.RLIMIT_AS, (MEMORY_CAP, MEMORY_CAP))

    return subprocess.run([sys.executable, "-c", code], capture_output=True, timeout=timeout, preexec_fn=limit)


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, f"expected one line, got:\n{err}"
    assert LINE.match(lines[0]) and "Traceback" not in err, lines[0]
    return lines[0]


@pytest.fixture
def no_work(monkeypatch):
    """Planning, running and benchmarking raise: a case passes only when refused before any work."""
    def refuse(*a, **k):
        raise AssertionError("work started before the refusal")

    from vfplan_pin import api
    from vfplan_pin.bench import mbm, sweep
    from vfplan_pin.io import scenario

    monkeypatch.setattr(scenario, "build_problem", refuse)
    monkeypatch.setattr(api, "make_planner", refuse)
    monkeypatch.setattr(mbm, "run_bench", refuse)
    monkeypatch.setattr(sweep, "run_sweep", refuse)


def _users_folder(tmp_path: Path, marker_name: str) -> Path:
    """A folder of the user's that looks like an old result folder: ``marker_name``, notes.txt, src/."""
    d = tmp_path / "myproj"
    (d / "src").mkdir(parents=True)
    (d / "src" / "main.c").write_text("int main(void) { return 0; }\n")
    (d / marker_name).write_text("{}\n")
    (d / "notes.txt").write_text("precious\n")
    return d


def _tree(d: Path) -> list[str]:
    return sorted(str(p.relative_to(d)) for p in d.rglob("*"))


# ----------------------------------------------------------------------
# result folders
@pytest.mark.parametrize(("argv", "marker"), [
    (["plan", str(TASK1)], "metrics.json"),
    (["compare", str(TASK1)], "compare.json"),
    (["run", str(WALKER), "--duration", "0.1"], "metrics.json"),
    (["sweep", str(REPO / "sweeps" / "tiny.yaml")], "summary.md"),
    (["bench", "mbm", "--limit", "1"], "results.json"),
], ids=["plan", "compare", "run", "sweep", "bench"])
def test_out_never_replaces_a_users_folder(tmp_path, capsys, no_work, argv, marker):
    """The issue's `mkdir -p myproj/src; echo '{}' > myproj/metrics.json; vfplan plan ... --out myproj`."""
    d = _users_folder(tmp_path, marker)
    before = _tree(d)
    assert main([*argv, "--out", str(d)]) == 2
    line = one_line(capsys.readouterr().err)
    assert "--out" in line and MARKER in line
    assert _tree(d) == before and (d / "notes.txt").read_text() == "precious\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["myproj"]


def test_out_replaces_only_what_vfplan_wrote(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["plan", str(TASK1), "--out", str(out), "--quiet"]) == 0
    marker = json.loads((out / MARKER).read_text())
    assert marker["tool"] == "vfplan" and marker["command"].startswith("vfplan plan ")
    assert sorted(marker["files"]) == sorted(p.name for p in out.iterdir() if p.name != MARKER)
    assert main(["plan", str(TASK1), "--out", str(out), "--quiet"]) == 0  # its own folder: replaced
    (out / "mine.txt").write_text("mine\n")
    assert main(["plan", str(TASK1), "--out", str(out), "--quiet"]) == 2  # one file of the user's: refused
    assert (out / "mine.txt").read_text() == "mine\n"
    (out / "mine.txt").unlink()
    (out / MARKER).write_text(json.dumps({**marker, "tool": "other"}))  # a marker not vfplan's
    assert main(["plan", str(TASK1), "--out", str(out), "--quiet"]) == 2
    capsys.readouterr()


@pytest.mark.parametrize("bad", ["", ".", "FILE", "FILE/sub", "CWD_PARENT"])
@pytest.mark.parametrize("command", ["plan", "run", "compare"])
def test_out_that_can_never_be_written_is_refused_before_work(tmp_path, monkeypatch, capsys, no_work, bad,
                                                             command):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    f = tmp_path / "afile"
    f.write_text("x\n")
    out = {"FILE": str(f), "FILE/sub": str(f / "sub"), "CWD_PARENT": str(tmp_path)}.get(bad, bad)
    scen = str(WALKER if command == "run" else TASK1)
    assert main([command, scen, "--out", out]) == 2
    line = one_line(capsys.readouterr().err)
    assert line.startswith("vfplan: error: <command line>: --out: ")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "work"] and f.read_text() == "x\n"
    assert list(work.iterdir()) == []


def test_result_files_respect_the_umask(tmp_path, capsys):
    old = os.umask(0o027)
    try:
        assert main(["plan", str(TASK1), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    finally:
        os.umask(old)
    for p in (tmp_path / "o").iterdir():
        assert stat.S_IMODE(p.stat().st_mode) == 0o640, p
    assert stat.S_IMODE((tmp_path / "o").stat().st_mode) == 0o750


# ----------------------------------------------------------------------
# import-moveit -o
needs_data = pytest.mark.skipif(not (DATA / "panda" / "problems.tar.bz2").is_file(),
                                reason="MotionBenchMaker data not found")
MBM_ARGS = ["problems/box_panda/scene0001.yaml", "problems/box_panda/request0001.yaml", "--data", str(DATA)]


@needs_data
def test_import_moveit_output_rules(tmp_path, capsys):
    out = tmp_path / "box.yaml"
    old = os.umask(0o022)
    try:
        assert main(["import-moveit", *MBM_ARGS, "-o", str(out)]) == 0
    finally:
        os.umask(old)
    robot_file = tmp_path / "mbm_panda.robot.yaml"
    for p in (out, robot_file):
        assert stat.S_IMODE(p.stat().st_mode) == 0o644, p  # was 0600: the umask ignored
    assert main(["import-moveit", *MBM_ARGS, "-o", str(out)]) == 0  # its own files: replaced
    user = tmp_path / "user.yaml"
    user.write_text("mine\n")
    assert main(["import-moveit", *MBM_ARGS, "-o", str(user)]) == 2  # not one it wrote
    assert user.read_text() == "mine\n"
    scene = tmp_path / "scene.yaml"
    scene.write_text(out.read_text())  # a scene file that starts as vfplan's own would: still an input
    assert main(["import-moveit", str(scene), MBM_ARGS[1], "--robot", "panda", "--data", str(DATA),
                 "-o", str(scene)]) == 2
    line = one_line(capsys.readouterr().err.splitlines()[-1])
    assert "not one of the inputs" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["box.yaml", "mbm_panda.robot.yaml", "scene.yaml",
                                                          "user.yaml"]


@needs_data
def test_import_moveit_failure_leaves_nothing(tmp_path, capsys, monkeypatch):
    """The scenario's rename fails after the robot file's: neither file is left (nor any temporary)."""
    real = os.replace
    calls = []

    def flaky(src, dst):
        calls.append(dst)
        if str(dst).endswith("box.yaml"):
            raise OSError(28, "No space left on device", str(dst))
        return real(src, dst)

    monkeypatch.setattr(os, "replace", flaky)
    assert main(["import-moveit", *MBM_ARGS, "-o", str(tmp_path / "box.yaml")]) == 2
    line = one_line(capsys.readouterr().err)
    assert "box.yaml" in line and ".tmp" not in line
    assert list(tmp_path.iterdir()) == [] and len(calls) == 2


# ----------------------------------------------------------------------
# bench arena --out
@needs_data
def test_arena_out_folder_named_png_leaves_no_temp(tmp_path, capsys):
    results = REPO / "benchmarks" / "results" / "mbm10_panda"
    d = tmp_path / "x.png"
    d.mkdir()
    assert main(["bench", "arena", str(results), "--out", str(d)]) == 2
    line = one_line(capsys.readouterr().err)
    assert ".tmp" not in line and "--out" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.png"] and list(d.iterdir()) == []
    png = tmp_path / "a.png"
    assert main(["bench", "arena", str(results), "--out", str(png)]) == 0
    assert main(["bench", "arena", str(results), "--out", str(png)]) == 0  # its own PNG: replaced
    other = tmp_path / "photo.png"
    other.write_bytes(b"\x89PNG\r\n\x1a\n not ours")
    assert main(["bench", "arena", str(results), "--out", str(other)]) == 2
    assert other.read_bytes() == b"\x89PNG\r\n\x1a\n not ours"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png", "photo.png", "x.png"]


# ----------------------------------------------------------------------
# hostile files, under the memory cap
BOMB = "".join(f"{c}: &{c} [{', '.join(['*' + p] * 9) if p else ', '.join(['1'] * 9)}]\n"
               for p, c in zip(["", *"abcdefg"], "abcdefgh")) + "name: *h\n"


def test_alias_bomb_is_one_line(tmp_path):
    f = tmp_path / "bomb.yaml"
    f.write_text(BOMB)
    assert len(BOMB) < 600
    r = capped(["validate", str(f)])
    assert r.returncode == 2, r.stderr.decode()[-2000:]
    assert "aliases expanded" in one_line(r.stderr.decode())


def test_recursive_alias_is_one_line(tmp_path):
    f = tmp_path / "rec.yaml"
    f.write_text("a: &a [*a]\nname: x\n")
    r = capped(["validate", str(f)])
    assert r.returncode == 2 and "recursive" in one_line(r.stderr.decode())


def test_error_messages_bound_the_reprs_they_build():
    """A value of 9^10 leaves in a few hundred objects (what an alias bomb constructs): the messages stay short.
    In a capped subprocess: a full repr would need terabytes."""
    code = ("from vfplan_pin.errors import ConfigError, InputError\n"
            "v = [1] * 9\n"
            "for _ in range(9):\n    v = [v] * 9\n"
            "print(len(str(InputError('f.yaml', 'k', 'a number', v)) + str(ConfigError('X.k', 'a number', v))))\n")
    r = capped_python(code)
    assert r.returncode == 0, r.stderr.decode()[-2000:]
    assert int(r.stdout) < 300


def test_dev_zero_is_read_no_further_than_the_cap():
    r = capped(["validate", "/dev/zero"])
    assert r.returncode == 2 and "at most 16777216 bytes" in one_line(r.stderr.decode())


def test_endless_stdin_is_read_no_further_than_the_cap():
    r = capped(["validate", "/dev/stdin"], stdin=b"y\n" * (9 * 1024 * 1024))
    assert r.returncode == 2 and "at most 16777216 bytes" in one_line(r.stderr.decode())


def test_a_billion_point_sweep_is_counted_not_built(tmp_path):
    vals = ", ".join(str(i) for i in range(1, 1001))
    f = tmp_path / "huge.yaml"
    f.write_text(f"name: huge\nmethods: [vf]\nscenarios: [{TASK1}]\nparameters:\n  field.kf: [{vals}]\n"
                 f"  attraction.k_att: [{vals}]\n  attraction.k_s: [{vals}]\n")
    r = capped(["sweep", str(f), "--out", str(tmp_path / "o")])
    assert r.returncode == 2, r.stderr.decode()[-2000:]
    assert "1,000,000,000 points" in one_line(r.stderr.decode())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["huge.yaml"]


@pytest.mark.parametrize(("body", "scenario", "key"), [
    ("parameters: {hybrid.global_planner: [RRTConnect, NoSuch]}", TASK1, "parameters.hybrid.global_planner"),
    ("parameters: {field.k_f: [100]}", WALKER, "obstacles[2].motion"),
], ids=["unknown-global-planner", "moving-scenario"])
def test_sweep_points_checked_as_plan_checks_them(tmp_path, capsys, body, scenario, key):
    f = tmp_path / "s.yaml"
    f.write_text(f"name: s\nmethods: [hybrid]\nscenarios: [{scenario}]\n{body}\n")
    assert main(["sweep", str(f), "--out", str(tmp_path / "o")]) == 2
    assert f": {key}: " in one_line(capsys.readouterr().err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml"]


# ----------------------------------------------------------------------
# motions: speeds and periods
def _moving(motion: dict) -> dict:
    d = yaml.safe_load(PANDA_BOX.read_text())
    d["obstacles"][1]["motion"] = motion
    return d


@pytest.mark.parametrize(("motion", "key", "expected"), [
    ({"type": "sinusoid", "amplitude": [0.06, 0, 0], "period": 0.002}, "motion.period", "a period in [0.008"),
    ({"type": "sinusoid", "amplitude": [0, 0, 0], "period": 1.0e-320}, "motion.period", "a period in [0.008"),
    ({"type": "sinusoid", "amplitude": [2.0, 0, 0], "period": 0.1}, "motion.period", "peak speed"),
    ({"type": "waypoints", "times": [0, 1e-300], "positions": [[0, 0, 0], [0, 0, 0]]}, "motion.times",
     "at least 1e-06 s apart"),
    ({"type": "waypoints", "times": [0, 0.01], "positions": [[0, 0, 0], [2, 0, 0]]}, "motion.positions",
     "peak speed"),
    ({"type": "linear", "velocity": [80, 80, 0]}, "motion.velocity", "peak speed"),
    ({"type": "waypoints", "times": [0, 0.01], "positions": [[0, 0, 0], [0, 0, 0]],
      "orientations": [[0, 0, 0, 1], [0, 0, 1, 0]]}, "motion.orientations", "angular speed"),
], ids=["issue-188-m-s", "denormal-period", "sinusoid-fast", "waypoints-1e-300", "waypoints-fast", "linear-fast",
        "waypoints-spin"])
def test_motion_speeds_and_periods_refused_on_validate(tmp_path, capsys, motion, key, expected):
    f = tmp_path / "m.yaml"
    f.write_text(yaml.safe_dump(_moving(motion)))
    assert main(["validate", str(f)]) == 2
    line = one_line(capsys.readouterr().err)
    assert f"obstacles[1].{key}" in line and expected in line, line


def test_check_rate_below_eight_samples_per_period_is_refused(tmp_path, capsys, no_work):
    f = tmp_path / "m.yaml"
    f.write_text(yaml.safe_dump(_moving({"type": "sinusoid", "amplitude": [0.01, 0, 0], "period": 0.02})))
    assert main(["run", str(f), "--check-rate", "250", "--out", str(tmp_path / "o")]) == 2
    line = one_line(capsys.readouterr().err)
    assert line.startswith("vfplan: error: <command line>: --check-rate: at least 8 samples per period")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.yaml"]


@pytest.mark.parametrize("argv", [["--duration", "1e-9"], ["--rate", "0.05", "--check-rate", "0.05"]],
                         ids=["duration-1e-9", "rate-below-one-cycle"])
def test_run_shorter_than_one_cycle_is_one_line(tmp_path, capsys, no_work, argv):
    assert main(["run", str(WALKER), *argv, "--out", str(tmp_path / "o")]) == 2
    assert "--duration: at least one control period" in one_line(capsys.readouterr().err)
    assert list(tmp_path.iterdir()) == []


def test_a_run_too_long_for_its_check_rate_is_refused(tmp_path, capsys, no_work):
    """600 s at 100 kHz is 60 million check samples (gigabytes of trajectory): one line, before any work."""
    assert main(["run", str(WALKER), "--duration", "600", "--check-rate", "100000", "--out", str(tmp_path / "o")]) == 2
    assert "--check-rate: at most 2,000,000 check samples" in one_line(capsys.readouterr().err)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("quat", "ok"), [([0, 0, 2, 0], False), ([0, 0, 0.6, 0.6], False),
                                          ([0, -0.38, 0, 0.92], True)])
def test_non_unit_quaternion_refused_near_unit_normalised(tmp_path, capsys, quat, ok):
    d = yaml.safe_load(PANDA_BOX.read_text())
    d["obstacles"][1]["orientation"] = quat
    f = tmp_path / "q.yaml"
    f.write_text(yaml.safe_dump(d))
    rc = main(["validate", str(f)])
    err = capsys.readouterr().err
    if ok:
        assert rc == 0, err
        q = load_scenario(f).obstacles[1].pose.quaternion
        assert math.isclose(float(np.linalg.norm(q)), 1.0, abs_tol=1e-12)
    else:
        assert rc == 2 and "obstacles[1].orientation: a unit quaternion" in one_line(err)


# ----------------------------------------------------------------------
# the judge: sound between its samples
def _fast_pillar_problem(x: float = 0.52) -> dict:
    """panda_box with its pillar oscillating along x: 6 cm, 8 ms (47 m/s at peak, within the bounds), phase
    T / 16, so that the 1 kHz samples see it at 22.5 + 45 k degrees: never at its peaks."""
    d = _moving({"type": "sinusoid", "amplitude": [0.06, 0, 0], "period": 0.008, "phase": 0.0005})
    d["obstacles"][1]["position"] = [x, -0.10, 0.20]
    return d


def test_geometry_reach_bounds_every_vertex():
    """Each convex hull vertex, at random configurations, is no farther from each carrying joint than the
    bound (the bound was short by the placed box centre: 0.081 m for the UR5's wrist 3, 0.088 m true)."""
    import pinocchio as pin

    from vfplan_pin import load_robot
    from vfplan_pin.model.collision import geometry_reach

    checked = 0
    for name in ("ur5", "panda", "denso_vs6556"):
        robot = load_robot(name)
        model, data = robot.model, robot.model.createData()
        gm = robot.collision_model
        gd = pin.GeometryData(gm)
        reach = geometry_reach(robot)
        rng = np.random.default_rng(0)
        for _ in range(10):
            q = rng.uniform(robot.lower, robot.upper)
            pin.forwardKinematics(model, data, q)
            pin.updateGeometryPlacements(model, data, gm, gd)
            for k, g in enumerate(gm.geometryObjects):
                pts = getattr(g.geometry, "points", None)
                P = np.asarray(pts() if callable(pts) else pts) if pts is not None else np.zeros((0, 3))
                if not P.size:
                    continue
                W = P @ gd.oMg[k].rotation.T + gd.oMg[k].translation
                j = int(g.parentJoint)
                while j > 0:
                    far = float(np.linalg.norm(W - data.oMi[j].translation, axis=1).max())
                    assert far <= reach[k, model.joints[j].idx_v] + 1e-9, (name, g.name, j)
                    checked += 1
                    j = int(model.parents[j])
    assert checked > 100


def _clear(pb, scene, t: float, q) -> float:
    scene.update(float(t))
    return pb.checker.clearance(q).distance


def test_judge_finds_a_contact_that_sampling_misses():
    """The arm at rest over a plate that oscillates up at it (6 cm, 8 ms: 47 m/s at peak): the 1 kHz samples
    see the plate 1.5 mm short of the fingers, its peak goes 3 mm into them."""
    from vfplan_pin.model.scene_motion import MovingScene
    from vfplan_pin.model.space_time import space_time, space_time_check

    d = yaml.safe_load(PANDA_BOX.read_text())
    d["obstacles"].append({"name": "shaker", "type": "box", "size": [0.3, 0.3, 0.02], "position": [0.307, 0.0, 0.4104],
                           "motion": {"type": "sinusoid", "amplitude": [0, 0, 0.06], "period": 0.008,
                                      "phase": 0.0005}})
    pb = build_problem(parse_scenario(d, source="shaker.yaml", base_dir=SCENARIOS))
    scene = MovingScene(pb.obstacles)
    scene.attach(pb.checker)
    q = np.asarray(pb.start, float)
    times = np.arange(0, 41) * 1e-3  # 40 ms at 1 kHz
    sampled = space_time(times, ((_clear(pb, scene, t, q), ("", "")) for t in times))
    assert sampled.collision_time_s is None and sampled.min_clearance_m > 0.001  # what a sampled judge said
    st = space_time_check(pb.checker, scene, times, np.tile(q, (len(times), 1)))
    assert st.sound and st.collision_time_s is not None, st
    assert st.collision_pair is not None and st.collision_pair[1] == "shaker" and "finger" in st.collision_pair[0]
    assert st.collision_time_s < 0.008  # the first peak
    assert _clear(pb, scene, st.collision_time_s, q) <= 0.0  # a real contact, at the time reported
    scene.update(0.0)


def test_vfplan_run_reports_the_fast_pillar_as_a_collision(tmp_path, capsys):
    """The issue's panda_box with a fast pillar (here 47 m/s at peak, within the bounds): the samples see
    the link 0.5 mm clear, the old judge said `reached ... never touching anything`; now a collision, with
    its time and pair.  The paper profile (no safety layer): the online profile's layer keeps the arm off
    the pillar (5.7 mm, proven), and this test is about the judge."""
    f = tmp_path / "fast.yaml"
    f.write_text(yaml.safe_dump(_fast_pillar_problem()))
    out = tmp_path / "o"
    assert main(["run", str(f), "--duration", "2.5", "--profile", "paper", "--out", str(out)]) == 1
    text = capsys.readouterr().out
    assert "status     collision: collision at t = " in text and "touches pillar" in text, text
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "collision" and m["success"] is False and m["collision"]["pair"][1] == "pillar"
    assert m["check_refined_samples"] > 0


def test_reported_clearance_is_a_lower_bound_between_samples():
    """No contact: min_clearance_m is no more than any distance at 16x the check rate around the closest
    approach (the command between samples from the run's own Ruckig trajectory), and within 0.5 mm of the
    least sample."""
    from vfplan_pin.methods.online import OnlineOptions, run_online
    from vfplan_pin.model.scene_motion import MovingScene

    pb = build_problem(load_scenario(WALKER))
    r = run_online(pb, OnlineOptions(duration_s=2.6))
    c = r.check
    assert c.collision_time_s is None and c.sound
    assert c.min_clearance_m <= c.min_sampled_m <= c.min_clearance_m + 5e-4 + 1e-12
    scene = MovingScene(pb.obstacles)
    scene.attach(pb.checker)
    ts = np.arange(-800, 801) / 16000 + c.min_time_s
    dense = [_clear(pb, scene, t, r.track.state(float(t))[0]) for t in ts if 0 <= t <= r.times[-1]]
    scene.update(0.0)
    assert min(dense) >= c.min_clearance_m - 1e-12
    assert min(dense) <= c.min_sampled_m + 1e-12  # the window holds the least sample


# ----------------------------------------------------------------------
# online success: reached and held
def test_pushed_off_the_goal_is_not_a_success(tmp_path, capsys):
    """A sphere comes to rest 3 cm from the goal 5 s in, after the arm reached it at 1.9 s: the field pushes
    the arm off.  Before: `reached`, success, exit 0, with the arm 66 mm from the goal."""
    d = yaml.safe_load(PANDA_BOX.read_text())
    d["name"] = "panda_pushed"
    d["obstacles"].append({"name": "intruder", "type": "sphere", "radius": 0.04, "position": [0.45, 0.10, 0.30],
                           "motion": {"type": "waypoints", "times": [0, 4, 5],
                                      "positions": [[0, 0, 0], [0, 0, 0], [0, -0.42, 0]]}})
    f = tmp_path / "pushed.yaml"
    f.write_text(yaml.safe_dump(d))
    out = tmp_path / "o"
    assert main(["run", str(f), "--duration", "7", "--out", str(out)]) == 1
    text = capsys.readouterr().out
    assert "status     not_held: reached the goal at t = " in text and "[not a success]" in text, text
    assert "NOT HELD" in text
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "not_held" and m["success"] is False
    assert m["reached_once"] is True and m["at_goal_at_end"] is False and m["final_error_m"] > 0.03


def test_warm_up_changes_nothing_of_the_run(monkeypatch):
    """The run with the warm-up before t = 0 is the run without it, to the bit; the warm-up builds the
    guard's Coal queries before cycle 0."""
    import vfplan_pin.methods.online as online
    import vfplan_pin.methods.online_loop as loop

    pb = build_problem(load_scenario(WALKER))
    seen = {}
    real = loop.warm_up

    def spy(stepper, filt, guard, *a, **k):
        real(stepper, filt, guard, *a, **k)
        seen["tools"] = len(guard.checker._margin_tools)
        seen["counts"] = (guard.halts, guard.slowdowns)

    opt = online.OnlineOptions(duration_s=0.5, profile="paper")  # the paper profile: HaltGuard, no layer
    monkeypatch.setattr(loop, "warm_up", spy)
    a = online.run_online(pb, opt)
    assert seen["tools"] >= 1 and seen["counts"] == (0, 0)
    monkeypatch.setattr(loop, "warm_up", lambda *a, **k: None)
    b = online.run_online(pb, opt)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.qd, b.qd)
    assert a.extra["guard_halts"] == b.extra["guard_halts"]


# ----------------------------------------------------------------------
# argparse: one line
@pytest.mark.parametrize(("argv", "flag"), [
    (["plan", str(TASK1), "--method", "nope"], "--method"),
    (["plan", str(TASK1), "--rate", "abc"], "--rate"),
    (["run", str(WALKER), "--rate", "abc"], "--rate"),
    (["view", str(TASK1), "--geometry", "wire"], "--geometry"),
    (["bench", "mbm", "--robot", "kuka"], "--robot"),
    (["bench", "mbm", "--executor", "dask"], "--executor"),
    (["sweep", "x.yaml", "--executor", "dask"], "--executor"),
    ([], "COMMAND"),
    (["bench"], "BENCH_COMMAND"),
    (["import-moveit", "a.yaml", "b.yaml"], "--out"),
    (["plan"], "SCENARIO"),
    (["plan", str(TASK1), "--colour", "red"], "--colour"),
    (["plan", str(TASK1), "--out"], "--out"),
], ids=lambda x: x if isinstance(x, str) else None)
def test_argparse_refusals_are_one_line(tmp_path, monkeypatch, capsys, argv, flag):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    line = one_line(capsys.readouterr().err)
    assert line.startswith(f"vfplan: error: <command line>: {flag}: ") and "(got " in line, line
    assert list(tmp_path.iterdir()) == []


def test_help_still_prints_the_usage(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["plan", "--help"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.startswith("usage: vfplan plan")


def test_empty_families_refused(tmp_path, capsys, no_work):
    assert main(["bench", "mbm", "--families", "", "--out", str(tmp_path / "o")]) == 2
    assert "--families: " in one_line(capsys.readouterr().err)


# ----------------------------------------------------------------------
# the docs
def test_start_collision_names_the_key_the_file_uses(tmp_path, capsys):
    d = yaml.safe_load(PANDA_BOX.read_text())  # uses `start:` [rad]
    d["obstacles"].append({"name": "block", "type": "box", "size": [0.3, 0.3, 0.3], "position": [0.3, 0, 0.5]})
    f = tmp_path / "c.yaml"
    f.write_text(yaml.safe_dump(d))
    assert main(["validate", str(f)]) == 2
    line = one_line(capsys.readouterr().err)
    assert f"{f}: start: a start configuration free of collision" in line, line


def test_hybrid_plan_prints_no_zero_time_per_iteration(tmp_path, capsys):
    assert main(["plan", str(TASK1), "--method", "hybrid", "--out", str(tmp_path / "o")]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("time/iter"))
    assert not re.search(r"\b0 us", line) and "n/a" in line, line


def test_readme_status_list_is_the_enum():
    text = (REPO / "README.md").read_text()
    m = re.search(r"Outcomes you expect \(([^)]*)\) are a\s+`Status`", text)
    assert m, "the README's Status sentence"
    listed = re.findall(r"`(\w+)`", m.group(1).split(";")[0])
    assert listed == [s.value for s in Status]


def test_marker_name_is_the_modules():
    from vfplan_pin.io.output import MARKER as marker

    assert marker == MARKER


def test_time_scale_notes_state_the_default():
    from vfplan_pin.methods.online import OnlineOptions

    default = OnlineOptions().time_scale
    texts = [p.read_text() for p in SCENARIOS.glob("*.yaml")] + [(REPO / "README.md").read_text()]
    said = [float(x) for t in texts for x in re.findall(r"default --time-scale (\d+(?:\.\d+)?)", t)]
    said += [float(x) for t in texts for x in re.findall(r"--time-scale[^.\n]*\(default (\d+(?:\.\d+)?)\)", t)]
    assert said and all(x == default for x in said), said
