"""Sphinx configuration of the vfplan-pin API reference (``make docs``).

Built from the docstrings (Google style, through napoleon) of the installed package; nothing is
fetched from the network (no intersphinx).
"""

from __future__ import annotations

import re
import sys
import types
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import vfplan_pin  # noqa: E402  (after the path set-up)

# ``python -m`` entry points run their command on import: autosummary imports every module it lists,
# so put a stub in their place (a ``__sphinx_mock__`` module is skipped).
for _main in sorted((ROOT / "vfplan_pin").rglob("__main__.py")):
    _name = ".".join(_main.relative_to(ROOT).with_suffix("").parts)
    _stub = types.ModuleType(_name)
    _stub.__sphinx_mock__ = True  # type: ignore[attr-defined]
    sys.modules[_name] = _stub

project = "vfplan-pin"
author = "vfplan-pin authors"
copyright = "vfplan-pin authors"
release = version = vfplan_pin.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
]
exclude_patterns = ["_build"]

autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {
    "members": True,
    "show-inheritance": True,
}
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True

# Every cross-reference must resolve (``make docs`` runs with -n): a docstring that names a module,
# class or function that moved fails the build.  Nothing is fetched (no intersphinx), so the types of
# other libraries cannot resolve; they are the only ones let through, by their packages.
nitpick_ignore_regex = [
    (r"py:.*", r"(numpy|np|collections\.abc|pathlib|argparse|typing|types|enum|dataclasses|concurrent"
               r"|multiprocessing|ompl|pinocchio|pin|coal|hppfcl|ruckig|meshcat|matplotlib|scipy|numba|yaml"
               r"|roboticstoolbox|spatialmath|qpsolvers|ray|toppra|daqp|proxsuite|og|ob)(\..*)?"),
    (r"py:class", r"(Path|Sequence|Mapping|Iterable|Iterator|Callable|Any|NamedTuple|ndarray)"),
]

try:
    import furo  # noqa: F401

    html_theme = "furo"
except ImportError:  # the docs extra not installed: Sphinx's built-in theme
    html_theme = "alabaster"
html_title = f"vfplan-pin {release}"

# The docstrings write norms and distances the paper's way, |F_rep|, |P1 P2|, which reST would take
# for substitution references: show them as written.
_NORM = re.compile(r"(?<![\\|`\w])\|(?=[^\s|`])([^|`\n]*?[^\s|`\\])\|(?![|`\w])")


def _literal_norms(app, what, name, obj, options, lines: list[str]) -> None:
    for i, line in enumerate(lines):
        parts = line.split("``")
        # even parts are outside ``inline literals``
        lines[i] = "``".join(_NORM.sub(r"\\|\1\\|", p) if k % 2 == 0 else p for k, p in enumerate(parts))


def setup(app):
    app.connect("autodoc-process-docstring", _literal_norms)
