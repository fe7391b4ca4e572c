"""The OMPL planner names vfplan accepts, checked where input is read (a scenario key, a flag).

Input validation, so it lives in :mod:`vfplan_pin.io`, below the OMPL adapter
(:mod:`vfplan_pin.adapters.ompl`), which plans with these names: a bad
``planner.hybrid.global_planner`` or ``--global-planner`` is refused before
anything is planned.  ``ompl`` is imported when a name is checked, not before
(importing a scenario module does not load OMPL).

The rule is :func:`vfplan_pin.adapters.ompl.space.ompl_planner`'s: a geometric
OMPL planner (a subclass of ``ompl.base.Planner`` in ``ompl.geometric``), by
case-insensitive name, except :data:`REFUSED_PLANNERS`.  A test checks that
:func:`planner_names` and :data:`REFUSED_PLANNERS` are the adapter's.
"""

from __future__ import annotations

__all__ = ["REFUSED_PLANNERS", "planner_names", "global_planner_problem"]

#: Planners the adapter refuses, and why.
REFUSED_PLANNERS: dict[str, str] = {
    "LBKPIECE1": "LBKPIECE1 needs the motion validator's last valid state, which Python motion "
                 "validators never fill in the ompl 2.0 bindings; use KPIECE1, BKPIECE1 or RRTConnect",
    "PDST": "PDST needs the motion validator's last valid state, which Python motion validators "
            "never fill in the ompl 2.0 bindings; use KPIECE1 or RRTConnect",
}


def planner_names() -> list[str]:
    """Geometric OMPL planners accepted by name, sorted.

    Raises:
        ImportError: OMPL is not installed.
    """
    from ompl import base as ob
    from ompl import geometric as og

    return sorted(name for name, cls in vars(og).items()
                  if isinstance(cls, type) and issubclass(cls, ob.Planner) and name not in REFUSED_PLANNERS)


def global_planner_problem(name: object) -> str | None:
    """``None`` when ``name`` is an accepted planner name, else what was expected (one line).

    Raises:
        ImportError: OMPL is not installed.
    """
    names = planner_names()
    key = str(name).lower()
    refused = {n.lower(): n for n in REFUSED_PLANNERS}
    if key in refused:
        return f"a supported OMPL planner, not {refused[key]}: {REFUSED_PLANNERS[refused[key]]}"
    if not isinstance(name, str) or key not in {n.lower() for n in names}:
        return f"an OMPL geometric planner, one of: {', '.join(names)}"
    return None
