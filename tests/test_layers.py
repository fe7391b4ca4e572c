"""The layering of ``vfplan_pin`` (docs/architecture.md), checked on the source with :mod:`ast`.

Layers, inner to outer::

    0 errors, params, config, registry, _jit   1 model   2 forces   3 engine   4 io   5 adapters
    6 methods, api   7 cli, bench

A module may import ``vfplan_pin`` modules of its own layer or of inner layers only; every
``import`` counts, function-local ones included, except those under ``if TYPE_CHECKING:``.
The core (layers 0-3) does not import the optional heavy dependencies at all.
"""

from __future__ import annotations

import ast
import subprocess
import sys
import textwrap
from dataclasses import dataclass
from pathlib import Path

PACKAGE = "vfplan_pin"
ROOT = Path(__file__).resolve().parent.parent / PACKAGE

#: first component under vfplan_pin -> layer
LAYERS = {
    "errors": 0,
    "params": 0,  # the declared parameter rules the config objects use
    "config": 0,
    "registry": 0,  # the method table, by import path (resolved only when a planner is made)
    "_jit": 0,  # numba's njit with the VFPLAN_JIT=0 fallback (used by model and forces)
    "model": 1,
    "forces": 2,
    "engine": 3,
    "io": 4,
    "adapters": 5,
    "methods": 6,
    "api": 6,
    "cli": 7,
    "bench": 7,
}
#: the package itself (``vfplan_pin/__init__.py``, ``vfplan_pin/__main__.py``): the public facade, which
#: re-exports layers 0-6, counts as layer 7: only cli and bench may import it (``from vfplan_pin import
#: __version__``)
FACADE = 7
CORE_MAX = 3
#: optional or heavy third-party packages the core (layers 0-3) never imports
CORE_FORBIDDEN = frozenset({"ompl", "ruckig", "meshcat", "yaml", "matplotlib", "ray"})


def layer_of(module: str) -> int:
    """Layer of a ``vfplan_pin`` module (dotted name)."""
    parts = module.split(".")
    assert parts[0] == PACKAGE, module
    if len(parts) == 1 or parts[1] == "__main__":
        return FACADE
    if parts[1] not in LAYERS:
        raise AssertionError(f"{module}: not in any layer; add its subpackage to LAYERS and docs/architecture.md")
    return LAYERS[parts[1]]


def layer_name(module: str) -> str:
    parts = module.split(".")
    return "the facade" if len(parts) == 1 or parts[1] == "__main__" else parts[1]


def module_name(path: Path, root: Path = ROOT) -> str:
    rel = path.relative_to(root.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


@dataclass(frozen=True)
class Import:
    line: int
    target: str  # the imported module, dotted (for ``from m import name``: ``m.name`` if that is a module)
    top: str  # its top-level package


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _resolve_relative(module: str, is_package: bool, level: int, name: str | None) -> str:
    base = module.split(".")
    if not is_package:
        base = base[:-1]
    if level > 1:
        base = base[: len(base) - (level - 1)]
    return ".".join(base + ([name] if name else []))


def _is_module(dotted: str, root: Path = ROOT) -> bool:
    """Is ``vfplan_pin.a.b`` a module or package of the source tree?"""
    rel = Path(*dotted.split(".")[1:])
    base = root / rel
    return base.with_suffix(".py").is_file() or (base / "__init__.py").is_file()


def imports(source: str, module: str, is_package: bool, root: Path = ROOT) -> list[Import]:
    """Every import in ``source`` (function-local ones too), except under ``if TYPE_CHECKING:``."""
    found: list[Import] = []

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            for alias in node.names:
                found.append(Import(node.lineno, alias.name, alias.name.split(".")[0]))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = _resolve_relative(module, is_package, node.level, node.module)
            else:
                base = node.module or ""
            top = base.split(".")[0]
            if top == PACKAGE:
                for alias in node.names:
                    sub = f"{base}.{alias.name}"
                    found.append(Import(node.lineno, sub if _is_module(sub, root) else base, top))
            else:
                found.append(Import(node.lineno, base, top))
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(ast.parse(source))
    return found


def violations(root: Path = ROOT) -> tuple[list[str], list[str]]:
    """(layer violations, core modules importing a forbidden dependency), one line each."""
    outward: list[str] = []
    heavy: list[str] = []
    for path in sorted(root.rglob("*.py")):
        module = module_name(path, root)
        own = layer_of(module)
        where = path.relative_to(root.parent).as_posix()
        for imp in imports(path.read_text(encoding="utf-8"), module, path.name == "__init__.py", root):
            if imp.top == PACKAGE:
                theirs = layer_of(imp.target)
                if theirs > own:
                    outward.append(
                        f"{where}:{imp.line}: {module} (layer {own}, {layer_name(module)}) imports "
                        f"{imp.target} (layer {theirs}, {layer_name(imp.target)})"
                    )
            elif own <= CORE_MAX and imp.top in CORE_FORBIDDEN:
                heavy.append(f"{where}:{imp.line}: {module} (core, layer {own}) imports {imp.target}")
    return outward, heavy


def test_every_module_has_a_layer():
    modules = [module_name(p) for p in ROOT.rglob("*.py")]
    assert len(modules) > 30  # the walk found the package
    for m in modules:
        layer_of(m)


#: Violations that exist today, each ``(module, imported module)``, to be fixed (then removed here: the
#: test fails on an entry that no longer occurs, and on any violation not listed).
#: (At 822c395 it held ("vfplan_pin.adapters.ompl.planner", "vfplan_pin.methods.vf"), now fixed.)
KNOWN_OUTWARD: set[tuple[str, str]] = set()


def _key(line: str) -> tuple[str, str]:
    module, target = line.split(": ", 1)[1].split(" imports ")
    return module.split(" ")[0], target.split(" ")[0]


def test_no_module_imports_an_outer_layer():
    outward, _ = violations()
    new = [v for v in outward if _key(v) not in KNOWN_OUTWARD]
    assert not new, "imports of an outer layer:\n" + "\n".join(new)
    gone = KNOWN_OUTWARD - {_key(v) for v in outward}
    assert not gone, f"fixed, remove from KNOWN_OUTWARD: {sorted(gone)}"


def test_core_imports_no_optional_dependency():
    _, heavy = violations()
    assert not heavy, "the core (errors, config, model, forces, engine) imports:\n" + "\n".join(heavy)


def test_checker_sees_local_imports_and_skips_type_checking(tmp_path):
    pkg = tmp_path / PACKAGE
    (pkg / "model").mkdir(parents=True)
    (pkg / "methods").mkdir()
    for f in ("__init__.py", "model/__init__.py", "methods/__init__.py", "methods/vf.py", "errors.py"):
        (pkg / f).write_text("")
    (pkg / "model" / "robot.py").write_text(
        textwrap.dedent(
            """
            from typing import TYPE_CHECKING
            from vfplan_pin import errors
            from ..errors import VfplanError
            if TYPE_CHECKING:
                from vfplan_pin.methods.vf import VirtualForcePlanner
                import ompl
            def f():
                from vfplan_pin.methods import vf
                import ruckig.core
            def g():
                from .. import methods
                from vfplan_pin import plan
            """
        )
    )
    outward, heavy = violations(pkg)
    assert [s.split(": ", 1)[1].split(" imports ")[1] for s in outward] == [
        "vfplan_pin.methods.vf (layer 6, methods)",
        "vfplan_pin.methods (layer 6, methods)",
        "vfplan_pin (layer 7, the facade)",
    ]
    assert [s.split(" imports ")[1] for s in heavy] == ["ruckig.core"]


def test_import_loads_no_optional_dependency():
    code = ("import vfplan_pin, sys; assert 'ruckig' not in sys.modules and 'ompl' not in sys.modules "
            "and 'ray' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def import_graph(root: Path = ROOT) -> dict[str, set[str]]:
    """``module -> the vfplan_pin modules it imports`` (function-local imports too, not ``TYPE_CHECKING`` ones)."""
    graph: dict[str, set[str]] = {}
    for path in sorted(root.rglob("*.py")):
        module = module_name(path, root)
        deps = graph.setdefault(module, set())
        for imp in imports(path.read_text(encoding="utf-8"), module, path.name == "__init__.py", root):
            if imp.top == PACKAGE and imp.target != module:
                deps.add(imp.target)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def strong(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            strong(v)
    return out


def test_no_import_cycle():
    """No two modules import each other, directly or around a loop, function-local imports included."""
    found = cycles(import_graph())
    assert not found, "import cycles:\n" + "\n".join(" <-> ".join(c) for c in found)


def test_cycle_finder_finds_a_loop_through_a_function_local_import(tmp_path):
    pkg = tmp_path / PACKAGE
    (pkg / "model").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "model" / "__init__.py").write_text("")
    (pkg / "model" / "a.py").write_text("from vfplan_pin.model import b\n")
    (pkg / "model" / "b.py").write_text("def f():\n    from vfplan_pin.model.c import g\n")
    (pkg / "model" / "c.py").write_text("from vfplan_pin.model.a import x\n")
    (pkg / "model" / "d.py").write_text("from vfplan_pin.model import a\n")
    assert cycles(import_graph(pkg)) == [["vfplan_pin.model.a", "vfplan_pin.model.b", "vfplan_pin.model.c"]]
