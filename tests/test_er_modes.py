"""Er of eq (10) among moving obstacles (issue 23, item 2): the approach speed beside |v_rel| and the paper's."""

from __future__ import annotations

import numpy as np
import pytest

from vfplan_pin.errors import ConfigError
from vfplan_pin.forces import kernels


def _case(rng):
    nv = 6
    J = rng.normal(size=(6, nv))
    v = rng.normal(size=nv)
    support = np.zeros((8, nv), dtype=np.int8)
    support[4, :5] = 1
    f = rng.normal(size=3)
    p = f + rng.normal(size=3) * 0.3
    tw = np.concatenate([rng.normal(size=3), rng.normal(size=3), p + rng.normal(size=3) * 0.1])
    return J, v, support, f, p, tw


def _direct(J, v, support, f, p, tw, vmax):
    vlink = sum((J[:3, i] + np.cross(J[3:, i], f)) * v[i] for i in range(J.shape[1]) if support[4, i])
    vob = tw[:3] + np.cross(tw[3:6], p - tw[6:])
    u = (p - f) / np.linalg.norm(p - f)
    return float(np.clip((vlink - vob) @ u / vmax, 0.0, 1.0))


@pytest.mark.parametrize("compiled", [True, False])
def test_approach_er_is_the_closing_speed(compiled):
    fn = kernels.approach_er if compiled else kernels.approach_er.py_func
    rng = np.random.default_rng(4)
    vmax = 8.0
    seen_zero = seen_positive = 0
    for _ in range(200):
        J, v, support, f, p, tw = _case(rng)
        got = fn(J, v, support, 4, f[0], f[1], f[2], tw, p[0], p[1], p[2], vmax)
        expect = _direct(J, v, support, f, p, tw, vmax)
        assert got == pytest.approx(expect, abs=1e-12)
        seen_zero += got == 0.0
        seen_positive += 0.0 < got < 1.0
    assert seen_zero > 20 and seen_positive > 20  # receding pairs give 0, closing ones their speed


def test_approach_er_ignores_receding_and_spinning_obstacles():
    J = np.zeros((6, 6))
    v = np.zeros(6)
    support = np.zeros((8, 6), dtype=np.int8)
    f = np.zeros(3)
    p = np.array([0.3, 0.0, 0.0])  # the obstacle point, 0.3 m along +x from the link point
    vmax = 1.0
    receding = np.array([0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.4, 0.0, 0.0])
    closing = np.array([-0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.4, 0.0, 0.0])
    # a sphere spinning about its centre (0.4, 0, 0): P_ob's velocity is across the direction to the link
    spinning = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 3.0, 0.4, 0.0, 0.0])
    args = (J, v, support, 4, f[0], f[1], f[2])
    for tw, approach, magnitude in ((receding, 0.0, 0.5), (closing, 0.5, 0.5), (spinning, 0.0, 0.3)):
        assert kernels.approach_er(*args, tw, p[0], p[1], p[2], vmax) == pytest.approx(approach, abs=1e-12)
        assert kernels.relative_er(*args, tw, p[0], p[1], p[2], vmax) == pytest.approx(magnitude, abs=1e-12)
    # P_ob on the link point: no direction, the magnitude is used
    assert kernels.approach_er(*args, closing, 0.0, 0.0, 0.0, vmax) == pytest.approx(0.5)


def test_field_er_modes():
    from vfplan_pin.engine.build import build_engine
    from vfplan_pin.forces.base import Kinematics
    from vfplan_pin.io.scenario import build_problem, parse_scenario

    spec = {"name": "er", "robot": "ur5", "start": [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0],
            "obstacles": [{"name": "box", "type": "box", "size": [0.1, 0.1, 0.1], "position": [0.49, 0.2, 0.43]}],
            "targets": [{"position": [0.4, 0.0, 0.3]}]}
    pb = build_problem(parse_scenario(spec, source="<test>"))
    eng = build_engine(pb.robot, pb.obstacles, pb.scenario.planner, pb.scenario.allowed_contacts, pb.checker)
    field = eng.assembly.field
    kin = Kinematics(pb.robot)
    data = pb.robot.model.createData()
    state = kin.state(data, np.asarray(pb.start, float), np.zeros(6))
    twists = np.zeros((1, 9))
    twists[0, 6:] = [0.49, 0.2, 0.43]
    ers = {}
    for mode, vy in (("magnitude", 0.3), ("approach", 0.3), ("approach", -0.3)):
        twists[0, 1] = vy  # +y: away from the arm's end-effector (at y = 0.11); -y: towards it
        field.enable_relative_velocity(twists, vmax=1.0, mode=mode)
        forces, _ = field.repulsion(state)
        rows = np.flatnonzero(np.linalg.norm(forces.force, axis=1) > 0) if len(forces.force) else []
        ers[(mode, vy)] = field._row_er[: len(forces.force)].copy()
        assert len(rows) > 0
    assert np.all(ers[("approach", 0.3)] == 0.0)  # receding: no velocity term
    assert np.max(ers[("magnitude", 0.3)]) > 0.2  # |v_rel| does not know
    assert np.max(ers[("approach", -0.3)]) > 0.2
    with pytest.raises(ConfigError, match="er_mode"):
        field.enable_relative_velocity(twists, mode="sideways")
