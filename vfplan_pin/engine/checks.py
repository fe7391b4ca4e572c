"""How the approximate field compares with exact geometry, step by step.

For every step of a plan we have the exact Coal clearance of every moving
body (link) and the repulsive force the field put on it.  Two kinds of
disagreement are counted (``metrics.json`` key ``ellipsoid_check``):

* a **false-safe** step: some link is within :data:`NEAR_M` of an obstacle, or
  penetrates it, while the field on that link is zero: the covers missed it;
* a **conservative** step: the field pushes a link whose exact clearance is
  above :data:`FAR_M`: the covers are much larger than the link.
"""

from __future__ import annotations

import numpy as np

from vfplan_pin.engine.result import PlanResult

__all__ = ["NEAR_M", "FAR_M", "ellipsoid_check"]

NEAR_M = 0.005  #: a link this close to an obstacle [m] should feel the field
FAR_M = 0.1  #: a link this far from every obstacle [m] should not


def ellipsoid_check(result: PlanResult, near: float = NEAR_M, far: float = FAR_M) -> dict:
    """Count false-safe and conservative steps of a plan.

    A step is one iteration ``k`` (the field computed at ``path[k]``), so there
    are ``result.iterations`` steps.  ``max_false_safe_depth_m`` is the deepest
    penetration (-clearance, >= 0) of a link on a false-safe step; 0 when the
    false-safe links only came within ``near``.

    Returns:
        ``{steps, false_safe_steps, max_false_safe_depth_m, conservative_steps,
        false_safe_links}`` (the last: link names and how many steps each).
    """
    n = result.iterations
    clr = result.body_clearance_m[:n]
    bodies = list(result.body_joints)
    field = np.zeros((n, len(bodies)))
    for c, j in enumerate(result.carrier_joints):
        if j in bodies and result.ellipsoid_force_n.size:
            field[:, bodies.index(j)] += result.ellipsoid_force_n[:n, c]
    pushed = field > 0.0
    false_safe = (clr < near) & ~pushed
    conservative = pushed & (clr > far)
    depth = float(np.max(np.where(false_safe, np.maximum(-clr, 0.0), 0.0))) if n and len(bodies) else 0.0
    per_link = {result.body_names[i]: int(false_safe[:, i].sum()) for i in range(len(bodies))
                if false_safe[:, i].any()}
    return {
        "steps": int(n),
        "false_safe_steps": int(np.any(false_safe, axis=1).sum()) if n else 0,
        "max_false_safe_depth_m": depth,
        "conservative_steps": int(np.any(conservative, axis=1).sum()) if n else 0,
        "false_safe_links": per_link,
    }
