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
# Every object is documented once, in the module that defines it (a package's ``__all__`` re-exports
# are not documented again), and the module pages' tables list the same members as autodoc documents.
autodoc_default_options = {
    "members": True,
    "ignore-module-all": True,
    "show-inheritance": True,
}
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
napoleon_google_docstring = True
napoleon_numpy_docstring = False
# An ``Attributes:`` entry becomes an attribute of its own (``.. attribute::``), so that ``:attr:`` can
# point at it (``:ivar:`` fields are not targets).
napoleon_use_ivar = False

# Every cross-reference must resolve (``make docs`` runs with -n): a docstring that names a module,
# class or function that moved fails the build.  Nothing is fetched (no intersphinx), so the types of
# other libraries cannot resolve; they are the only ones let through, by their packages.
nitpick_ignore_regex = [
    (r"py:.*", r"(numpy|np|collections\.abc|pathlib|argparse|typing|types|enum|dataclasses|concurrent"
               r"|multiprocessing|ompl|pinocchio|pin|coal|hppfcl|ruckig|meshcat|matplotlib|scipy|numba|yaml"
               r"|roboticstoolbox|spatialmath|qpsolvers|ray|toppra|daqp|proxsuite|og|ob"
               # the standard library's own
               r"|abc|subprocess|importlib|json|sqlite3|threading|queue|reprlib)(\..*)?"),
    (r"py:class", r"(Path|Sequence|Mapping|Iterable|Iterator|Callable|Any|NamedTuple|ndarray)"),
    # pieces of a generic annotation that napoleon split at its commas (``dict[str, float]``)
    (r"py:class", r"(dict|tuple|list|set|frozenset)\[.*"),
    # private names (a leading underscore) are not in the reference by design: a private base class
    # (show-inheritance), a type variable, a docstring that names a helper
    (r"py:.*", r"(vfplan_pin(\.\w+)*\.)?_\w+(\.\w+)*"),
    (r"py:class", r"vfplan_pin\.io\.config_yaml\.C"),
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


# Attributes that share one entry (``Q, QD, QDD: ...``): one ``.. attribute::`` with a signature per
# name, so that each is a target.
_SHARED_ATTRIBUTE = re.compile(r"^(\s*)\.\. attribute:: (.+, .+)$")


def _one_attribute_per_name(app, what, name, obj, options, lines: list[str]) -> None:
    out: list[str] = []
    for line in lines:
        m = _SHARED_ATTRIBUTE.match(line)
        if m is None:
            out.append(line)
            continue
        indent, names = m.group(1), [n.strip() for n in m.group(2).split(",")]
        head = f"{indent}.. attribute:: "
        out.append(head + names[0])
        out.extend(" " * len(head) + n for n in names[1:])
    lines[:] = out


# A short name (``:class:`InputError```, ``Raises: ConfigError:``, ``:func:`judge```) names an object of
# another of our modules: resolve it when exactly one object of the package has that name (as Sphinx's own
# ``.name`` search does).  A name that moved keeps resolving; one that was renamed or removed does not.
def _resolve_short_name(app, env, node, contnode):
    if node.get("refdomain") != "py":
        return None
    target = node.get("reftarget", "")
    if not target or target.startswith(("vfplan_pin", "~", ".")):
        return None
    domain = env.get_domain("py")
    suffix = "." + target
    found = [full for full in domain.objects if full.endswith(suffix) and full.startswith("vfplan_pin.")]
    if len(set(found)) != 1:
        return None
    return domain.resolve_xref(env, node["refdoc"], app.builder, node["reftype"], found[0], node, contnode)


# A NamedTuple's fields come with the docstring "Alias for field number k"; the class's Attributes
# section documents them (a second description of the same name would be a duplicate).
def _skip_namedtuple_alias(app, what, name, obj, skip, options):
    if (getattr(obj, "__doc__", None) or "").startswith("Alias for field number"):
        return True
    return None


def setup(app):
    # napoleon's own handler runs at the default priority, 500
    app.connect("autodoc-process-docstring", _keep_attribute_text, priority=400)
    app.connect("autodoc-process-docstring", _restore_attribute_text, priority=600)
    app.connect("autodoc-process-docstring", _one_name_per_field, priority=600)
    app.connect("autodoc-process-docstring", _one_attribute_per_name, priority=600)
    app.connect("missing-reference", _resolve_short_name)
    app.connect("autodoc-skip-member", _skip_namedtuple_alias)
    app.connect("autodoc-process-docstring", _literal_norms, priority=700)
