"""The dynamic benchmark (issue 15, part 4): its seeded problems, the path follower, the summary."""

from __future__ import annotations

import numpy as np
import pytest

from vfplan_pin.bench import dynamic
from vfplan_pin.model.collision import CollisionChecker


@pytest.fixture(scope="module")
def ur5_problems():
    return dynamic.make_problems("ur5", 5, seed=0)


def test_problems_are_seeded_and_well_posed(ur5_problems):
    again = dynamic.make_problems("ur5", 5, seed=0)
    assert [p.scenario for p in again] == [p.scenario for p in ur5_problems]
    other = dynamic.make_problems("ur5", 5, seed=1)
    assert [p.scenario for p in other] != [p.scenario for p in ur5_problems]
    assert [p.kind for p in ur5_problems][4] == "returning"
    for dp in ur5_problems:
        assert 0.1 <= dp.speed <= 1.0
        pb = dp.problem()
        mover = next(ob for ob in pb.obstacles if ob.spec.motion is not None)
        ch = CollisionChecker(pb.robot, pb.obstacles, pb.scenario.allowed_contacts, self_collision=False)
        d = min(dd for _, o, dd in ch.pair_distances(pb.start) if o == mover.name)
        assert d > 0.15  # the obstacle starts clear of the arm
        a, b = pb.robot.ee_position(pb.start), np.asarray(pb.targets[0].position)
        assert np.linalg.norm(a - b) >= 0.3
        np.testing.assert_allclose(pb.robot.ee_position(np.asarray(dp.q_goal)), b, atol=1e-9)


def test_crossing_obstacle_crosses_the_line(ur5_problems):
    dp = next(p for p in ur5_problems if p.kind == "crossing")
    pb = dp.problem()
    mover = next(ob for ob in pb.obstacles if ob.spec.motion is not None)
    a, b = pb.robot.ee_position(pb.start)[:2], np.asarray(pb.targets[0].position)[:2]
    u = (b - a) / np.linalg.norm(b - a)

    def off_line(t: float) -> float:  # horizontal distance of the centre from the start-target line
        w = np.asarray(mover.spec.pose_at(t).position)[:2] - a
        return float(abs(w[0] * u[1] - w[1] * u[0]))

    assert off_line(0.0) > 0.05
    assert min(off_line(t) for t in np.linspace(0.5, 2.5, 2001)) < 0.01  # it crosses within 0.5-2.5 s


def test_carrot_follows_the_path_within_the_limits():
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    vlim = np.array([1.0, 0.5])
    v = dynamic._carrot_velocity(path, np.array([0.5, 0.0]), vlim)
    assert v[0] > 0 and abs(v[1]) < 1e-12 and np.all(np.abs(v) <= vlim + 1e-12)
    v = dynamic._carrot_velocity(path, np.array([0.95, 0.0]), vlim)  # the carrot turned the corner
    assert v[1] > 0
    v = dynamic._carrot_velocity(path, np.array([1.0, 1.0]), vlim)  # at the end: nothing more to do
    np.testing.assert_allclose(v, 0.0, atol=1e-12)


def test_run_method_records(ur5_problems):
    rec = dynamic.run_method(ur5_problems[0], "vf", duration_s=1.0)
    for key in ("success", "reached", "collision", "time_to_goal_s", "min_clearance_m", "min_clearance_moving_m",
                "cycle_p99_us",
                "missed_cycles", "band", "kind"):
        assert key in rec
    assert rec["method"] == "vf" and rec["cycle_p99_us"] > 0
    assert rec["min_clearance_moving_m"] >= rec["min_clearance_m"] - 1e-4  # a subset of the judge's pairs
    with pytest.raises(ValueError, match="method"):
        dynamic.run_method(ur5_problems[0], "nope", duration_s=0.1)


def _rec(m, i, ttg, p99, ok=True, col=False, family="random", contact=None, clr=0.02):
    return {"family": family, "robot": "ur5", "index": i, "kind": "crossing", "speed": 0.5, "band": "0.4-0.7",
            "method": m, "success": ok, "reached": ok or col, "held": ok, "collision": col, "time_to_goal_s": ttg,
            "min_clearance_m": clr, "min_clearance_moving_m": 2 * clr, "cycle_p99_us": p99, "missed_cycles": 0,
            "contact": contact,
            "collision_pair": ["forearm_link", "mover"] if col else None}


def _row(text: str, method: str, family: str = "random") -> list[str]:
    part = text.split(f"### {family}:", 1)[1]
    line = next(ln for ln in part.splitlines() if ln.startswith(f"| {method} |"))
    return [c.strip() for c in line.strip("|").split("|")]


def test_summary_ratios_are_against_neo_in_the_same_records():
    towards = {"kind": "towards", "with": "moving"}
    rs = [_rec("neo", 0, 6.0, 500.0), _rec("neo", 1, 4.0, 700.0), _rec("vf", 0, 2.5, 150.0),
          _rec("vf", 1, 2.5, 150.0, clr=0.04),
          _rec("ompl-replan", 0, None, 9000.0, ok=False, col=True, contact=towards),
          _rec("ompl-replan", 1, 3.0, 9000.0)]
    text = dynamic.summarise(rs)
    cells = _row(text, "vf")
    assert cells[1] == "2/2" and cells[2] == "1.00" and cells[3:6] == ["2", "0", "0"]  # reached once, not held
    assert cells[12] == "2.50" and cells[13] == "0.50"  # 2.5 / median(6, 4)
    assert cells[14] == "30.0" and cells[15] == "1.50"  # median(20, 40) mm / NEO's 20 mm
    assert cells[16] == "60.0"  # to the moving obstacle: median(40, 80) mm
    assert cells[17] == "150" and cells[18] == "0.25"  # 150 / median(500, 700)
    om = _row(text, "ompl-replan")
    assert om[3:11] == ["1", "0", "1", "1", "0", "1", "0", "0"]  # one collision: towards, with the moving obstacle


def test_collision_kinds_and_targets_are_counted():
    rest = {"kind": "rest-or-receding", "with": "moving"}
    rs = [_rec("neo", i, 5.0, 600.0, family="ready-crossing") for i in range(4)]
    rs += [_rec("vf", 0, 3.0, 200.0, family="ready-crossing"), _rec("vf", 1, 3.0, 200.0, family="ready-crossing"),
           _rec("vf", 2, None, 200.0, ok=False, col=True, family="ready-crossing", contact=rest),
           _rec("vf", 3, None, 200.0, ok=False, col=True, family="ready-crossing")]  # no contact: by its pair
    rs[-1]["collision_pair"] = ["wrist_1_link", "forearm_link"]
    text = dynamic.summarise(rs)
    cells = _row(text, "vf", "ready-crossing")
    assert cells[1] == "2/4" and cells[2] == "0.50" and cells[3:5] == ["2", "0"] and cells[5] == "2"
    assert cells[6] == "0 (+1 unknown)" and cells[7] == "1" and cells[8:11] == ["1", "0", "1"]
    targets = [ln for ln in text.splitlines() if ln.startswith("| ready-crossing | ur5 |")]
    by = {ln.split("|")[3].strip(): [c.strip() for c in ln.strip("|").split("|")] for ln in targets}
    assert by["success >= NEO's"][3] == "4/4" and by["success >= NEO's"][4] == "2/4 missed"
    assert by["0 collisions"][4] == "2 missed"
    assert by["cycle p99 <= half of NEO's"][4].endswith("met")  # 200 <= 300
    assert by["0 missed cycles"][4] == "0 met"


def test_method_table_drives_the_vf_methods(monkeypatch, ur5_problems):
    seen = {}

    def fake_run_online(pb, options, config=None):
        seen["options"], seen["config"] = options, config
        raise RuntimeError("stop here")

    import vfplan_pin.methods.online as online

    monkeypatch.setattr(online, "run_online", fake_run_online)
    monkeypatch.setitem(dynamic.VF_METHODS, "vf-test", dynamic.VfMethod({"time_scale": 2.5, "extrapolate_s": 0.25}))
    with pytest.raises(RuntimeError, match="stop here"):
        dynamic.run_method(ur5_problems[0], "vf-test", duration_s=0.1)
    assert seen["options"].time_scale == 2.5 and seen["options"].extrapolate_s == 0.25 and seen["config"] is None
    with pytest.raises(RuntimeError):
        dynamic.run_method(ur5_problems[0], "vf-paper", duration_s=0.1)
    assert seen["options"].time_scale == 3.0 and seen["config"] is not None  # vfplan run's defaults, paper constants


def test_bench_refuses_an_unknown_method(capsys):
    assert dynamic.main(["--methods", "vf,nope", "--problems", "1"]) == 2
    assert "--methods" in capsys.readouterr().out


def test_bench_refuses_an_unknown_family(capsys):
    assert dynamic.main(["--families", "random,nope", "--problems", "1"]) == 2
    assert "--families" in capsys.readouterr().out


def test_ready_crossings_start_ready_and_meet_the_servoed_end_effector():
    from vfplan_pin.bench.dynamic_problems import READY, _base_path_clear, servo_time

    ps = dynamic.make_ready_crossings("panda", 4, seed=0)
    assert ps[1].info["fraction"] != pytest.approx(0.48648, abs=1e-5)  # its first draw ran through the column
    assert [p.scenario for p in dynamic.make_ready_crossings("panda", 4, seed=0)] == [p.scenario for p in ps]
    for dp in ps:
        pb = dp.problem()
        assert dp.family == "ready-crossing" and 0.1 <= dp.speed <= 1.0
        np.testing.assert_allclose(pb.start, READY["panda"])
        mover = next(ob for ob in pb.obstacles if ob.spec.motion is not None)
        assert mover.spec.type == "box" and all(0.05 <= s <= 0.15 for s in mover.spec.size)
        a, b = pb.robot.ee_position(pb.start), np.asarray(pb.targets[0].position)
        u, t_c = dp.info["fraction"], dp.info["crossing_time_s"]
        assert 0.3 <= u <= 0.7 and t_c == pytest.approx(servo_time(float(np.linalg.norm(b - a)), u))
        # the box's centre is at the crossing point, on the straight path, at the crossing time
        centre = np.asarray(mover.spec.pose_at(t_c).position)
        on_line = a + u * (b - a)
        np.testing.assert_allclose(centre[:2], on_line[:2], atol=1e-9)
        ch = CollisionChecker(pb.robot, pb.obstacles, pb.scenario.allowed_contacts, self_collision=False)
        assert min(d for _, o, d in ch.pair_distances(pb.start) if o == mover.name) > 0.1
        assert _base_path_clear(dp.scenario, pb.start)


def test_servo_time_is_the_capped_exponential():
    from vfplan_pin.bench.dynamic_problems import servo_time

    assert servo_time(0.5, 0.5) == pytest.approx(np.log(2.0))  # within the cap: e(t) = L exp(-t)
    assert servo_time(1.4, 0.25) == pytest.approx(0.35 / 0.7)  # still at the cap: 0.35 m at 0.7 m/s
    assert servo_time(1.4, 0.75) == pytest.approx(0.7 / 0.7 + np.log(0.7 / 0.35))


def test_contact_kind_towards_and_at_rest():
    """A box driven into a resting arm is 'rest-or-receding'; an arm driven into a resting box is 'towards'."""
    from vfplan_pin.bench.dynamic_contact import contact_kind
    from vfplan_pin.bench.dynamic_problems import BENCH, READY
    from vfplan_pin.io.scenario import build_problem, parse_scenario

    q0 = np.array(READY["ur5"])
    pb0 = build_problem(parse_scenario({"name": "k", "robot": "ur5", "start": list(q0), "obstacles": [BENCH],
                                        "targets": [{"position": [0.4, 0.1, 0.4]}]}, source="<t>"))
    ee = pb0.robot.ee_position(q0)

    def problem(position, velocity):
        box = {"name": "mover", "type": "box", "size": [0.05, 0.05, 0.05], "position": list(position)}
        if velocity is not None:
            box["motion"] = {"type": "linear", "velocity": list(velocity)}
        return build_problem(parse_scenario({"name": "k", "robot": "ur5", "start": list(q0), "obstacles": [BENCH, box],
                                             "targets": [{"position": [0.4, 0.1, 0.4]}]}, source="<t>"))

    from vfplan_pin.bench.dynamic import _judge

    # the arm at rest, a box coming at its tool along -y at 0.5 m/s
    pb = problem(ee + np.array([0.0, 0.3, 0.0]), (0.0, -0.5, 0.0))
    t = np.arange(0, 1001) * 1e-3
    qs = np.tile(q0, (len(t), 1))
    chk = _judge(pb, t, qs)
    assert chk.collision_time_s is not None
    c = contact_kind(pb, t, qs, chk.collision_time_s, chk.collision_pair)
    assert c["kind"] == "rest-or-receding" and c["with"] == "moving"
    assert abs(c["arm_approach_mps"]) < 1e-9 and c["obstacle_approach_mps"] > 0.3
    # the arm swinging its shoulder into a resting box
    c3, s3 = np.cos(0.3), np.sin(0.3)  # where the tool is after 0.3 rad of the shoulder pan
    pb = problem(np.array([[c3, -s3, 0.0], [s3, c3, 0.0], [0.0, 0.0, 1.0]]) @ ee, None)
    qs = q0 + np.outer(t, [1.0, 0, 0, 0, 0, 0])
    chk = _judge(pb, t, qs)
    assert chk.collision_time_s is not None
    c = contact_kind(pb, t, qs, chk.collision_time_s, chk.collision_pair)
    assert c["kind"] == "towards" and c["with"] == "static" and c["arm_approach_mps"] > 0.05
    assert np.linalg.norm(c["normal"]) == pytest.approx(1.0)


def test_online_trajectory_reconstruction_matches_the_judge():
    from vfplan_pin.config import OnlineOptions
    from vfplan_pin.methods.online import run_online

    dp = dynamic.make_ready_crossings("panda", 2, seed=0)[1]
    pb = dp.problem()
    r = run_online(pb, OnlineOptions(rate_hz=250, duration_s=1.0, time_scale=4.0))
    fq = dynamic._fine_of_online(r, 4)
    assert fq.shape == (len(r.check.clearance_m), pb.robot.nq)
    chk = dynamic._judge(pb, np.arange(len(fq)) * 1e-3, fq)
    assert np.abs(chk.clearance_m - r.check.clearance_m).max() < 1e-4
    assert np.ptp(r.q[:, 0]) > 0.01  # the arm moved: the comparison means something


def test_reached_but_not_held_is_not_a_success():
    rs = [_rec("neo", 0, 5.0, 600.0), _rec("vf", 0, 3.0, 200.0), _rec("vf", 1, 3.0, 200.0, ok=False)]
    rs[-1].update(reached=True, held=False)  # reached once, pushed off by the end: vfplan run's not_held
    cells = _row(dynamic.summarise(rs), "vf")
    assert cells[1] == "1/2" and cells[3:6] == ["2", "1", "0"]  # success, reached once, not held, collisions
