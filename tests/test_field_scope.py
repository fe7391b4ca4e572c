"""What the online field pushes from: ``static_in_field`` leaves the static scene to the safety layer."""

from __future__ import annotations

import numpy as np
import pytest

from vfplan_pin.config import PROFILES, STATIC_IN_FIELD, FieldParams, OnlineOptions
from vfplan_pin.errors import ConfigError
from vfplan_pin.forces.base import Kinematics
from vfplan_pin.forces.ellipsoid_force import EllipsoidFieldForce
from vfplan_pin.io.scenario import build_problem, parse_scenario
from vfplan_pin.methods import online_loop
from vfplan_pin.methods.online import run_online

UR5_START = [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]


def _problem():
    spec = {"name": "scope", "robot": "ur5", "start": UR5_START,
            "obstacles": [{"name": "bench", "type": "box", "size": [1.2, 1.2, 0.05], "position": [0, 0, -0.025]},
                          {"name": "post", "type": "box", "size": [0.1, 0.1, 0.6], "position": [0.2, -0.12, 0.3]},
                          {"name": "mover", "type": "box", "size": [0.1, 0.1, 0.1], "position": [0.2, 0.14, 0.62],
                           "motion": {"type": "linear", "velocity": [0.0, -0.1, 0.0]}}],
            "targets": [{"position": [0.4, 0.0, 0.3]}], "allowed_contacts": [["base_link", "bench"]]}
    return build_problem(parse_scenario(spec, source="<scope>"))


def test_a_skipped_obstacle_pushes_nothing_and_the_others_the_same():
    pb = _problem()
    r = pb.robot
    kin = Kinematics(r)
    state = kin.state(r.model.createData(), np.array(UR5_START), np.zeros(r.nq))
    full = EllipsoidFieldForce(r, pb.obstacles, FieldParams(k_f=300.0))
    rep, _ = full.repulsion(state)
    by_obstacle = {}
    for j in range(len(rep)):
        if np.any(rep.force[j]):
            by_obstacle.setdefault(int(rep.obstacle[j]), []).append(rep.force[j].copy())
    assert {1, 2} <= set(by_obstacle)  # the post and the mover both push at the start
    part = EllipsoidFieldForce(r, pb.obstacles, FieldParams(k_f=300.0), skip_obstacles=[0, 1])
    rep2, _ = part.repulsion(state)
    seen = {int(rep2.obstacle[j]) for j in range(len(rep2)) if np.any(rep2.force[j])}
    assert seen == {2}  # the static ones (bench, post) skipped, the mover kept
    forces2 = [rep2.force[j] for j in range(len(rep2)) if np.any(rep2.force[j])]
    np.testing.assert_allclose(np.sort(np.ravel(forces2)), np.sort(np.ravel(by_obstacle[2])))
    assert part.proximity.skipped == frozenset({0, 1})


def test_the_option_follows_the_profile_and_needs_the_layer():
    assert OnlineOptions().static_in_field is STATIC_IN_FIELD
    assert PROFILES["online"]["online"]["static_in_field"] is STATIC_IN_FIELD
    assert OnlineOptions(profile="paper").static_in_field is True
    assert OnlineOptions(safety=False).static_in_field is True  # the field is then all that keeps the arm off
    with pytest.raises(ConfigError, match="static_in_field"):
        OnlineOptions(safety=False, static_in_field=False)


@pytest.mark.parametrize("inside", [True, False])
def test_the_online_field_skips_exactly_the_static_scene(monkeypatch, inside):
    pb = _problem()
    seen = {}
    real = online_loop.ArmLoop.build_field

    def spy(self, field_obs, others, n_shared):
        real(self, field_obs, others, n_shared)
        seen["names"] = [ob.name for ob in field_obs]
        seen["skipped"] = self.prox.skipped

    monkeypatch.setattr(online_loop.ArmLoop, "build_field", spy)
    r = run_online(pb, OnlineOptions(duration_s=0.2, check_rate_hz=250.0, static_in_field=inside))
    assert seen["names"][:3] == ["bench", "post", "mover"] and len(seen["names"]) == 4  # and the mover's ghost
    assert seen["skipped"] == (frozenset() if inside else frozenset({0, 1}))
    assert r.metrics()["options"]["static_in_field"] is inside


def test_kf_scale_scales_each_obstacles_pushes_and_the_carriers_sums():
    pb = _problem()
    r = pb.robot
    state = Kinematics(r).state(r.model.createData(), np.array(UR5_START), np.zeros(r.nq))
    plain = EllipsoidFieldForce(r, pb.obstacles, FieldParams(k_f=300.0))
    rep, act = plain.repulsion(state)
    f0, ob0, k0, a0 = rep.force.copy(), rep.obstacle.copy(), rep.carrier.copy(), act.force.copy()
    scaled = EllipsoidFieldForce(r, pb.obstacles, FieldParams(k_f=300.0), kf_scale=[1.0, 1.0 / 3.0, 1.0])
    rep2, act2 = scaled.repulsion(state)
    assert np.array_equal(rep2.obstacle, ob0) and np.array_equal(rep2.carrier, k0)
    factor = np.where(ob0 == 1, 1.0 / 3.0, 1.0)
    np.testing.assert_allclose(rep2.force, f0 * factor[:, None], rtol=1e-12, atol=1e-12)
    assert np.any(ob0 == 1) and np.any(ob0 == 2)  # the post (scaled) and the mover (not) both push here
    summed = np.zeros((len(act2.force), 3))
    np.add.at(summed, rep2.carrier, rep2.force)
    np.testing.assert_allclose(act2.force, np.linalg.norm(summed, axis=1), atol=1e-9)
    assert not np.allclose(act2.force, a0)
    with pytest.raises(ConfigError, match="kf_scale"):
        EllipsoidFieldForce(r, pb.obstacles, FieldParams(k_f=300.0), kf_scale=[1.0, -1.0, 1.0])


def test_the_online_field_gets_the_static_kf(monkeypatch):
    assert OnlineOptions().static_k_f_n == PROFILES["online"]["online"]["static_k_f_n"] == 100.0
    assert OnlineOptions(profile="paper").static_k_f_n == 0.0
    pb = _problem()
    seen = {}
    real = online_loop.ArmLoop.build_field

    def spy(self, field_obs, others, n_shared):
        real(self, field_obs, others, n_shared)
        seen["scale"] = self.stepper.engine.assembly.field.kf_scale
        seen["kf"] = self.cfg.field.k_f

    monkeypatch.setattr(online_loop.ArmLoop, "build_field", spy)
    run_online(pb, OnlineOptions(duration_s=0.1, check_rate_hz=250.0))
    np.testing.assert_allclose(seen["scale"], [100.0 / seen["kf"]] * 2 + [1.0, 1.0])  # bench, post; mover, ghost
    run_online(pb, OnlineOptions(duration_s=0.1, check_rate_hz=250.0, static_k_f_n=0.0))
    assert seen["scale"] is None
