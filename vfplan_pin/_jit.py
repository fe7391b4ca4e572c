"""The compiled kernels: numba's ``njit``, cached on disk, compiled once before any clock starts.

* :func:`njit` marks a kernel.  Nothing is imported or compiled then: numba is
  loaded when a kernel is first needed (``import vfplan_pin`` and ``vfplan
  --help`` never load it), and the kernel is replaced, in its module, by
  numba's dispatcher (``numba.njit(cache=True)``).  ``VFPLAN_JIT=0`` runs the
  same functions uncompiled (debugging).  Every kernel keeps its plain Python
  source as ``fn.py_func``, so that a benchmark can time both in one run.
* :func:`warm_up` compiles every kernel for the argument types it declares
  (``@njit(warm=...)``), or loads it from numba's cache: the engine calls it when
  it is built (:func:`vfplan_pin.engine.build.build_engine`), so compilation is
  never counted in a plan's ``compute_time_s``, its time per iteration or a
  control cycle.  ``tests/test_startup_imports.py`` checks that a plan after it
  compiles nothing more.
* The first run on a machine compiles (about :data:`COMPILE_ESTIMATE_S`); later
  runs load the machine code from numba's cache.  The ``vfplan`` command
  announces a compile on stderr with one line (:data:`COMPILE_NOTICE`); a run
  that finds every kernel in the cache says nothing.  Which it is comes from
  numba's own cache index (an entry for each declared signature, for this numba,
  this source file and this CPU), so an edited kernel or a new numba is noticed.

numba recompiles a kernel when its own source file changes, but not when a kernel
it calls, in another module, does: its cached machine code would keep the old
callee.  So each cache folder holds a fingerprint of the sources of every module
of the package that declares kernels (:data:`FINGERPRINT_FILE`); when it differs
(an edit, an upgrade over an old cache), the cached kernels of this package in
that folder are dropped and compiled afresh (``tests/test_jit_cache.py``).

Where the cache lives is numba's choice, left to it: ``$NUMBA_CACHE_DIR`` when
set, else ``__pycache__`` beside the source, else (a read-only install, e.g. a
system site-packages) the user's cache folder (``~/.cache/numba``).  We do not
set ``NUMBA_CACHE_DIR`` ourselves: it would move the cache of every other numba
user in the process, and numba already falls back when the package folder is
not writable (``tests/test_packaging.py`` installs the wheel read-only and
checks that the second run is silent).

The phases of a ``vfplan`` run (for tests that interrupt one, see
:mod:`vfplan_pin.cli`) are marked with :func:`phase`: a line appended to the
file named by ``$VFPLAN_PHASE_FILE``; nothing when it is unset.
"""

from __future__ import annotations

import functools
import hashlib
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["JIT", "COMPILE_ESTIMATE_S", "COMPILE_NOTICE", "FINGERPRINT_FILE", "Kernel", "njit", "warm_up",
           "kernels_cached", "sources_fingerprint",
           "set_notice", "phase", "PHASE_FILE_ENV"]

JIT = os.environ.get("VFPLAN_JIT", "1") != "0"
#: Seconds a cold compile of every kernel takes, about (``benchmarks/startup.py --compile`` on the README's
#: 2-core machine: 8.3 s of CPU cold; 0.5 s to load them from the cache).
COMPILE_ESTIMATE_S = 8
#: Seconds a cold compile of a named group's kernels takes, about (the sphere filter's: 35 s of CPU on the
#: README's 2-core machine, loaded; 0.6 s from the cache).
GROUP_ESTIMATE_S = 35
#: The line a cold ``vfplan`` run prints on stderr before it compiles.
COMPILE_NOTICE = f"compiling the kernels once (about {COMPILE_ESTIMATE_S} s)"
#: The file, in each of numba's cache folders of our kernels, holding the fingerprint of their sources.
FINGERPRINT_FILE = "vfplan-kernels.sha256"
#: The environment variable naming the phase file (see :func:`phase`).
PHASE_FILE_ENV = "VFPLAN_PHASE_FILE"


class Kernel:
    """A function to be compiled by numba when first needed (see :func:`njit`).

    Calling it compiles (or loads) it and every other kernel declared so far,
    and replaces each in its module by its numba dispatcher, so that callers that
    look the kernel up on its module (``kernels.field_forces(...)``) call numba
    directly from then on, and kernels that call each other see dispatchers.

    Attributes:
        py_func: The plain Python function.
        warm: The argument types :func:`warm_up` compiles it for (numba signature strings).
    """

    def __init__(self, fn: Callable[..., Any], warm: tuple[str, ...], options: dict[str, Any] | None = None,
                 group: str = ""):
        functools.update_wrapper(self, fn)
        self.py_func = fn
        self.warm = warm
        #: which :func:`warm_up` compiles it: ``""`` (the engine's, every planner's), or a named group that
        #: its users warm themselves (``"spheres"``: the sphere filter, warmed by the OMPL-based planners)
        self.group = group
        #: further ``numba.njit`` options (e.g. ``inline="always"`` for a small helper of other kernels)
        self.options = dict(options or {})
        self.dispatcher: Any = None
        self.warmed = False

    def __call__(self, *args: Any) -> Any:
        if self.dispatcher is None:
            _materialize()
        return self.dispatcher(*args)

    def __get__(self, obj: Any, objtype: Any = None) -> Any:
        """A descriptor like a function's (and numba's dispatchers): tools such as Sphinx treat it as one."""
        return self if obj is None else functools.partial(self, obj)

    def __repr__(self) -> str:
        return f"<kernel {self.py_func.__module__}.{self.py_func.__qualname__}>"


#: Every kernel declared, in the order of declaration.
_KERNELS: list[Kernel] = []
_notice: Callable[[str], None] | None = None
_phases_marked = False


def njit(fn: Callable[..., Any] | None = None, *, warm: tuple[str, ...] | str = (), group: str = "",
         **options: Any) -> Any:
    """Mark ``fn`` as a kernel: ``numba.njit(cache=True)`` when first needed (``VFPLAN_JIT=0``: ``fn`` itself).

    Args:
        fn: The function (``@njit``), or ``None`` for ``@njit(warm=...)``.
        warm: Numba signatures (strings of argument types, e.g. ``"(f8[::1], i8)"``) compiled by
            :func:`warm_up`: the types the planners call it with.
        group: The :func:`warm_up` group (``""``: the engine's).
        options: Further ``numba.njit`` options, e.g. ``inline="always"`` (a small helper compiled into
            the kernels that call it).
    """
    sigs = (warm,) if isinstance(warm, str) else tuple(warm)
    if fn is None:
        return lambda f: njit(f, warm=sigs, group=group, **options)
    if not JIT:
        fn.py_func = fn  # type: ignore[attr-defined]
        return fn
    kernel = Kernel(fn, sigs, options, group)
    _KERNELS.append(kernel)
    return kernel


def _materialize() -> None:
    """Give every kernel its numba dispatcher, and put the dispatcher in the kernel's module in its place."""
    pending = [k for k in _KERNELS if k.dispatcher is None]
    if not pending:
        return
    from numba import njit as numba_njit

    for k in pending:
        k.dispatcher = numba_njit(cache=True, **k.options)(k.py_func)
        module = sys.modules.get(k.py_func.__module__)
        if module is not None and getattr(module, k.py_func.__name__, None) is k:
            setattr(module, k.py_func.__name__, k.dispatcher)
    _drop_stale_caches(pending)


#: Per cache folder, whether its cached kernels were found stale in this process (then dropped as materialized).
_folder_stale: dict[str, bool] = {}


@functools.lru_cache(maxsize=1)
def sources_fingerprint() -> str:
    """SHA-256 of every module of the package that declares kernels (its path and its bytes), in path order."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for f in sorted(root.rglob("*.py")):
        data = f.read_bytes()
        if b"njit" in data:
            h.update(str(f.relative_to(root)).encode())
            h.update(data)
    return h.hexdigest()


def _drop_stale_caches(kernels: list[Kernel]) -> None:
    """Drop the cached machine code of ``kernels`` in every cache folder whose fingerprint is not the sources'."""
    try:
        folders: dict[str, list[Path]] = {}
        for k in kernels:
            cf = k.dispatcher._cache._cache_file  # numba's private layout: nothing done if it moved
            folders.setdefault(str(cf._cache_path), []).append(Path(cf._index_path))
    except Exception:  # pragma: no cover - a numba whose cache internals moved
        return
    fp = sources_fingerprint()
    for folder, indices in folders.items():
        if folder not in _folder_stale:  # looked at once per process: a later batch of kernels is judged alike
            marker = Path(folder) / FINGERPRINT_FILE
            try:
                _folder_stale[folder] = marker.read_text() != fp
            except OSError:
                _folder_stale[folder] = True
            if _folder_stale[folder]:
                try:
                    Path(folder).mkdir(parents=True, exist_ok=True)
                    marker.write_text(fp)
                except OSError:  # a read-only folder: numba caches elsewhere, or not at all
                    pass
        if not _folder_stale[folder]:
            continue
        for index in indices:  # the index and its data files: <name>.nbi, <name>.<n>.nbc
            for f in index.parent.glob(index.stem + ".*"):
                if f.suffix in (".nbi", ".nbc"):
                    f.unlink(missing_ok=True)


def _argument_types(sig: str) -> tuple:
    from numba.core import sigutils

    args, _ = sigutils.normalize_signature(sig)
    return tuple(args)  # the key a call's own compile uses (numba caches by the argument types)


def kernels_cached(group: str = "") -> bool | None:
    """Does numba's cache hold every declared signature of every kernel of ``group`` not yet warmed?

    ``None`` when it cannot tell (numba changed its private cache layout): then nothing is announced.
    """
    if not JIT:
        return True
    _materialize()
    try:
        for k in _KERNELS:
            if k.warmed or k.group != group:
                continue
            cache = k.dispatcher._cache
            index = cache._cache_file._load_index()  # {} when missing, or stale (source, numba version)
            codegen = k.dispatcher.targetctx.codegen()
            for sig in k.warm:
                if cache._index_key(_argument_types(sig), codegen) not in index:
                    return False
    except Exception:  # pragma: no cover - a numba whose cache internals moved
        return None
    return True


def warm_up(group: str = "") -> float:
    """Compile (or load from numba's cache) every kernel of ``group`` for its declared types, once per process.

    Called before a planner starts its clock (``group=""``: by the engine; a named group by the planners
    that use it).  A cold cache is announced first through :func:`set_notice`'s callback (the ``vfplan``
    command's one line).

    Returns:
        Seconds it took (0 when everything was already warm) [s].
    """
    global _phases_marked
    pending = [k for k in _KERNELS if not k.warmed and k.group == group] if JIT else []
    if group and not pending:
        return 0.0
    if not pending:
        if not _phases_marked:  # VFPLAN_JIT=0: nothing to compile, the phases all the same
            _phases_marked = True
            phase("compile")
            phase("plan")
        return 0.0
    if not group:
        phase("compile")
    t0 = time.perf_counter()
    if _notice is not None and kernels_cached(group) is False:
        _notice(COMPILE_NOTICE if not group else f"compiling the {group} kernels once (about {GROUP_ESTIMATE_S} s)")
    _materialize()
    for k in pending:
        for sig in k.warm:
            k.dispatcher.compile(_argument_types(sig))
        k.warmed = True
    if not group:
        _phases_marked = True
        phase("plan")
    return time.perf_counter() - t0


def set_notice(callback: Callable[[str], None] | None) -> None:
    """Who hears that the kernels are about to be compiled (``None``: nobody, the default of the library)."""
    global _notice
    _notice = callback


def phase(name: str) -> None:
    """Append ``name`` as a line to ``$VFPLAN_PHASE_FILE`` (when set): the run has entered that phase."""
    path = os.environ.get(PHASE_FILE_ENV)
    if path:
        with open(path, "a", encoding="utf-8") as f:
            f.write(name + "\n")
