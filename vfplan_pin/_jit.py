"""numba's ``njit``, cached on disk; ``VFPLAN_JIT=0`` runs the same functions uncompiled (for debugging).

Every compiled function keeps its plain Python source as ``fn.py_func`` (numba
does this; the fallback here too), so a benchmark can time both in one run.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

__all__ = ["JIT", "njit"]

JIT = os.environ.get("VFPLAN_JIT", "1") != "0"


def njit(fn: Callable[..., Any]) -> Any:
    """Compile ``fn`` with ``numba.njit(cache=True)`` (or return it as it is when ``VFPLAN_JIT=0``)."""
    if JIT:
        from numba import njit as _njit

        return _njit(cache=True)(fn)
    fn.py_func = fn  # type: ignore[attr-defined]
    return fn
