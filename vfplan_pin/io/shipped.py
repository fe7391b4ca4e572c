"""Where the data shipped with vfplan-pin is: the robots and the example scenarios.

In the repository they are the top-level folders ``robots/`` and ``scenarios/``,
where users and the README look for them.  The wheel carries the same folders
inside the package, as ``vfplan_pin/_data/robots`` and
``vfplan_pin/_data/scenarios`` (``pyproject.toml`` maps them at build time:
there is no second copy in git), found here with :mod:`importlib.resources`.
An editable install in a checkout has no ``_data``: the top-level folders are
used.  ``$VFPLAN_ROBOTS`` names another robots folder
(:func:`vfplan_pin.io.robot_file.robots_dir`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

__all__ = ["shipped_dir", "KINDS"]

#: The shipped folders.
KINDS = ("robots", "scenarios")


def shipped_dir(kind: Literal["robots", "scenarios"]) -> Path:
    """The shipped ``robots`` or ``scenarios`` folder: the installed package's copy, else the checkout's."""
    if kind not in KINDS:
        raise ValueError(f"kind: one of {', '.join(KINDS)} (got {kind!r})")
    from importlib import resources  # here: it imports tempfile and zipfile, which `vfplan --help` needs not

    packaged = resources.files("vfplan_pin") / "_data" / kind
    if isinstance(packaged, Path) and packaged.is_dir():  # an installed wheel (always unpacked on disk)
        return packaged
    return Path(__file__).resolve().parents[2] / kind  # a checkout: <repo>/<kind>
