"""Eq (24), second case: inside D_min the repulsion "reduces the action of the attractive force".

    F'_rep = F_rep          if Cx < Kp + Er  (inside D_max)
           = F_rep - F_att  if Cx <= Kp      (inside D_min)          (24)

The two cases overlap; inside D_min the second wins.  It is applied once per
carrier whose D_min is hit, from the :class:`~vfplan_pin.forces.base.FieldActivity`
its field reports, whatever the field (ellipsoids or exact distances).  Two
readings, chosen by :attr:`~vfplan_pin.config.FieldParams.cancel_attraction`:

* ``True`` (default, literal): ``-F_att`` acts on the hit link, at the point of
  its deepest repulsion, through that point's exact Jacobian.  The
  attraction's pull through the link is reduced by the lever-arm difference
  only; ``(p_ee - p_link) x F_att`` remains.
* ``"support"``: in the paper's own recursion, eqs (17)-(19), each joint's
  torque is its link vector times the force transmitted from outboard, so
  subtracting F_att at a link removes the attraction from every joint inboard
  of it.  This mode removes the attraction's torque on the joints that carry a
  hit link (their union, once): ``-F_att`` at the end-effector, masked to them.

Measured (UR5, fitted covers): the literal mode solves every shipped
scenario, and lets the wrist hit a small wall across its way (status
``collision``); ``support`` avoids that collision but stalls the UR5 box
scenario, because its upper-arm cover always holds the bench it is mounted
on, which then switches off the shoulder joints' attraction.
"""

from __future__ import annotations

import numpy as np

from vfplan_pin.errors import ConfigError
from vfplan_pin.forces.arguments import int_array, point, real_array
from vfplan_pin.forces.base import FieldActivity, ForceArrays

__all__ = ["cancellations"]

_NONE = ForceArrays.empty("cancel")


def cancellations(mode: bool | str, f_att: np.ndarray, activity: FieldActivity, carrier_joints: np.ndarray,
                  support: np.ndarray, ee_joint: int, ee: np.ndarray) -> tuple[ForceArrays, np.ndarray | None]:
    """The forces of eq (24)'s second case, and the joint mask they are limited to.

    Args:
        mode: ``FieldParams.cancel_attraction`` (``True``, ``"support"`` or ``False``).
        f_att: The attraction [N].
        activity: The field's activity (its ``in_dmin`` and ``deepest_point``).
        carrier_joints: (n_carriers,) the body each carrier is on.
        support: (njoints, nv) 0/1 support matrix of the model.
        ee_joint, ee: The end-effector's body and position [m] (``support`` mode).

    Returns:
        ``(forces, mask)``: ``mask`` is ``None`` (literal mode) or the (nv,)
        0/1 joints the cancellation may move (``support`` mode).

    Raises:
        ConfigError: an unknown ``mode``, ``f_att`` or ``ee`` not 3 finite numbers, or arrays whose
            shapes disagree (one carrier per row of ``activity``, bodies within ``support``).
    """
    if mode not in (True, False, "support"):
        raise ConfigError("cancellations.mode", "true, false or 'support' (FieldParams.cancel_attraction)", mode)
    f_att, ee = point(f_att, "cancellations.f_att"), point(ee, "cancellations.ee")
    n = len(activity.in_dmin)
    carrier_joints = int_array(carrier_joints, "cancellations.carrier_joints", (n,),
                               f"{n} body ids (one per carrier of the activity)", np.int64)
    support = int_array(support, "cancellations.support", (None, None), "a 0/1 support matrix of shape (njoints, nv)",
                        np.int8)
    if n and (carrier_joints.min() < 0 or carrier_joints.max() >= support.shape[0] or
              not 0 <= ee_joint < support.shape[0]):
        raise ConfigError("cancellations.carrier_joints", f"body ids in [0, {support.shape[0]})",
                          carrier_joints.tolist() + [ee_joint])
    real_array(activity.deepest_point, "cancellations.activity.deepest_point", (n, 3),
               f"finite points [m], shape ({n}, 3)")
    if not mode or not activity.in_dmin.any() or not (f_att[0] or f_att[1] or f_att[2]):
        return _NONE, None
    hit = np.flatnonzero(activity.in_dmin)
    if mode == "support":
        mask = np.max(support[carrier_joints[hit]], axis=0).astype(np.int8)
        none = np.array([-1], dtype=np.int64)
        return ForceArrays(np.array([ee_joint], dtype=np.int64), ee.reshape(1, 3), -f_att.reshape(1, 3), none, none,
                           "cancel"), mask
    n = len(hit)
    return ForceArrays(carrier_joints[hit].astype(np.int64), activity.deepest_point[hit].copy(),
                       np.tile(-f_att, (n, 1)), hit.astype(np.int64), np.full(n, -1, dtype=np.int64),
                       "cancel"), None
