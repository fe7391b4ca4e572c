"""One state's forces and torques: attraction + repulsive field + eq (24) -> tau (eq (21)).

The one place the family is put together, used by every planner through the
engine (:mod:`vfplan_pin.engine.loop`) and by :meth:`ForceAssembly.inspect`,
which shows one state's forces without running a plan.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vfplan_pin.errors import ConfigError
from vfplan_pin.forces import kernels
from vfplan_pin.forces.arguments import point
from vfplan_pin.forces.base import EllipsoidActivity, Field, FieldActivity, ForceArrays, Kinematics, RobotState
from vfplan_pin.forces.eq01_04_attraction import AttractiveForce, _attractive_force
from vfplan_pin.forces.eq17_21_torques import PointForce, torques
from vfplan_pin.forces.eq24_dmin_cancellation import cancellations

__all__ = ["ForceAssembly", "StepForces", "Step"]


@dataclass
class Step:
    """The forces of one engine step, as the trace records them.

    Attributes:
        tau: Joint torques [N m], eq (21).
        attraction: F_att [N] (zero when the pull is off).
        activity: The field's activity per carrier.
    """

    tau: np.ndarray
    attraction: np.ndarray
    activity: FieldActivity


@dataclass
class StepForces:
    """All forces of one state, and the torque they make (for inspection).

    Attributes:
        attraction: F_att [N] on the end-effector.
        forces: Every point force (``source``: ``attraction``, ``field:<carrier>:<obstacle>``,
            ``exact:<carrier>:<obstacle>``, ``cancel:<carrier>`` or ``cancel``).
        tau: Joint torques [N m], eq (21).
        er: Speed ratio Er.
        ee: End-effector position [m].
        activity: Field activity per carrier.
    """

    attraction: np.ndarray
    forces: list[PointForce]
    tau: np.ndarray
    er: float
    ee: np.ndarray
    activity: list[EllipsoidActivity]

    @property
    def repulsion(self) -> np.ndarray:
        """Sum of the repulsive forces (without eq (24) cancellations) [N]."""
        fs = [f.force for f in self.forces if f.source.startswith(("field:", "exact:"))]
        return np.sum(fs, axis=0) if fs else np.zeros(3)


class ForceAssembly:
    """Eqs (1)-(24) at one state.

    Args:
        kinematics: The robot's :class:`~vfplan_pin.forces.base.Kinematics`.
        attraction: The pull on the end-effector.
        field: The repulsive field.
        cancel_attraction: The reading of eq (24) (:attr:`~vfplan_pin.config.FieldParams.cancel_attraction`).

    Raises:
        ConfigError: an unknown ``cancel_attraction``, or parts made for different robots.
    """

    def __init__(self, kinematics: Kinematics, attraction: AttractiveForce, field: Field,
                 cancel_attraction: bool | str = True):
        if cancel_attraction not in (True, False, "support"):
            raise ConfigError("ForceAssembly.cancel_attraction", "true, false or 'support'", cancel_attraction)
        robots = (kinematics.robot, attraction.robot, getattr(field, "robot", kinematics.robot))
        if any(r.model.nv != kinematics.robot.model.nv for r in robots):
            raise ConfigError("ForceAssembly", "a kinematics, attraction and field of one robot",
                              ", ".join(r.name for r in robots))
        self.kinematics = kinematics
        self.robot = kinematics.robot
        self.attraction = attraction
        self.field = field
        self.cancel_attraction = cancel_attraction
        self._carriers = np.array(field.carrier_joints, dtype=np.int64)
        self._n_carriers = len(self._carriers)
        self._zero3 = np.zeros(3)
        self._no_rep = ForceArrays.empty("field")
        self._cancel_code = {True: 1, "support": 2}.get(cancel_attraction, 0) if cancel_attraction else 0
        self._mask = np.zeros(self.robot.nq, dtype=np.int8)
        self._shapes = ((len(kinematics.foci_slot), 2, 3), (6, self.robot.model.nv))

    def _check(self, state: RobotState, target: np.ndarray | None, func: str) -> np.ndarray | None:
        if not isinstance(state, RobotState) or (state.foci.shape, state.J.shape) != self._shapes:
            raise ConfigError(f"{func}.state", f"a RobotState of {self.robot.name} (from its "
                              "Kinematics.state)", type(state).__name__)
        return None if target is None else point(target, func + ".target")

    def _parts(self, state: RobotState, target: np.ndarray | None, field_on: bool):
        att = self.attraction.compute(state, target) if target is not None else ForceArrays.empty("attraction")
        f_att = att.force[0] if len(att) else self._zero3
        if field_on:
            rep, act = self.field.repulsion(state)
            cancel, mask = cancellations(self.cancel_attraction, f_att, act, self._carriers,
                                         self.kinematics.support, self.robot.ee_joint, state.ee)
        else:
            rep, act = ForceArrays.empty("field"), FieldActivity.idle(self._n_carriers)
            cancel, mask = ForceArrays.empty("cancel"), None
        return att, f_att, rep, act, cancel, mask

    def step(self, state: RobotState, target: np.ndarray | None, field_on: bool = True) -> Step:
        """Torques of one state: F_att towards ``target`` (``None``: no pull), the field if ``field_on``.

        One compiled pass (:func:`~vfplan_pin.forces.kernels.step_torques`) over the same forces and
        the same eq (24) rule that :meth:`inspect` lists one by one (tested equal).

        Raises:
            ConfigError: ``target`` not ``None`` or 3 finite coordinates [m], or ``state`` not a
                state of this robot.
        """
        return self._step(state, self._check(state, target, "ForceAssembly.step"), field_on)

    def _step(self, state: RobotState, target: np.ndarray | None, field_on: bool = True) -> Step:
        """:meth:`step` without the argument checks (the loops' per-iteration call)."""
        f_att = (_attractive_force(target, state.ee, self.attraction.params, state.ee_velocity) if target is not None
                 else self._zero3)
        if field_on:
            rep, act = self.field.repulsion(state)
            mode = self._cancel_code
        else:
            rep, act, mode = self._no_rep, FieldActivity.idle(self._n_carriers), 0
        tau = np.empty(self.robot.nq)
        kernels.step_torques(state.J, self.kinematics.support, self.robot.ee_joint, state.ee, f_att, rep.joint,
                             rep.point, rep.force, act.in_dmin, self._carriers, act.deepest_point, mode, self._mask,
                             tau)
        return Step(tau=tau, attraction=f_att, activity=act)

    def inspect(self, state: RobotState, target: np.ndarray) -> StepForces:
        """Every force of one state as :class:`PointForce` s, with the torque (for inspection and tests).

        Raises:
            ConfigError: as :meth:`step`.
        """
        target_ = self._check(state, target, "ForceAssembly.inspect")
        att, f_att, rep, act, cancel, mask = self._parts(state, target_, True)
        tau = torques(state.J, self.kinematics.support, ((att, None), (rep, None), (cancel, mask)), self.robot.nq)
        out = [PointForce(self.robot.ee_joint, state.ee.copy(), f_att.copy(), "attraction")]
        tag = getattr(self.field, "source_tag", "field")
        for j in range(len(rep)):
            if not np.any(rep.force[j]):
                continue  # a part that lost to another part of its obstacle, or outside D_max
            out.append(PointForce(int(rep.joint[j]), rep.point[j].copy(), rep.force[j].copy(),
                                  f"{tag}:{int(rep.carrier[j])}:{int(rep.obstacle[j])}"))
        only = None if mask is None else tuple(int(i) for i in np.flatnonzero(mask))
        for j in range(len(cancel)):
            label = "cancel" if mask is not None else f"cancel:{int(cancel.carrier[j])}"
            out.append(PointForce(int(cancel.joint[j]), cancel.point[j].copy(), cancel.force[j].copy(), label,
                                  only=only))
        activity = [EllipsoidActivity(min_cx=float(act.min_cx[k]), force=float(act.force[k]),
                                      in_dmax=bool(act.in_dmax[k]), in_dmin=bool(act.in_dmin[k]))
                    for k in range(self._n_carriers)]
        return StepForces(attraction=f_att.copy(), forces=out, tau=tau, er=state.er, ee=state.ee.copy(),
                          activity=activity)
