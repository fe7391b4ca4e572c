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


# Napoleon reads an attribute's or a constant's one-line docstring ``"type: text"`` as a type before a
# colon (``#: Largest time accepted in a motion [s]: about 11.6 days.`` would give the type "Largest time
# accepted in a motion [s]", then a reference to it).  Our docstrings never write a type there (the
# annotation is the type): keep them as they were written.
_ATTRIBUTE_KINDS = {"attribute", "data", "property"}
_written: dict[str, list[str]] = {}


def _keep_attribute_text(app, what, name, obj, options, lines: list[str]) -> None:
    if what in _ATTRIBUTE_KINDS:
        _written[name] = list(lines)


def _restore_attribute_text(app, what, name, obj, options, lines: list[str]) -> None:
    written = _written.pop(name, None)
    if written is not None and any(line.lstrip().startswith(":type:") for line in lines):
        lines[:] = written


# Several names in one entry (``Q, QD, QDD: The command ...`` under Attributes or Args) become the field
# ``:ivar Q, QD, QDD:``, which Sphinx reads as a type "Q, QD," and a name "QDD": write the names without
# the spaces, so that they stay one name.
_FIELD = re.compile(r"^(\s*:(?:ivar|vartype|param|type|keyword|kwtype) )([^:`]+?)(:)")


def _one_name_per_field(app, what, name, obj, options, lines: list[str]) -> None:
    for i, line in enumerate(lines):
        m = _FIELD.match(line)
        if m and ", " in m.group(2):
            lines[i] = m.group(1) + m.group(2).replace(", ", ",") + line[m.end(2):]


def setup(app):
    # napoleon's own handler runs at the default priority, 500
    app.connect("autodoc-process-docstring", _keep_attribute_text, priority=400)
    app.connect("autodoc-process-docstring", _restore_attribute_text, priority=600)
    app.connect("autodoc-process-docstring", _one_name_per_field, priority=600)
    app.connect("autodoc-process-docstring", _literal_norms)
