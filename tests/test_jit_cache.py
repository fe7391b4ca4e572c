"""numba's cache is dropped when the kernels' sources change (numba alone misses a changed callee in another module)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from vfplan_pin import _jit

_PROBE = """
import vfplan_pin.engine.build  # noqa: F401 (the engine's kernels declared)
from vfplan_pin import _jit
print("cached", _jit.kernels_cached())
_jit.warm_up()
print("after", _jit.kernels_cached())
"""


def _probe(cache: Path) -> tuple[bool | None, bool | None]:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    out = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=600,
                         check=True).stdout.split()
    read = {"True": True, "False": False, "None": None}
    return read[out[out.index("cached") + 1]], read[out[out.index("after") + 1]]


def test_a_stale_fingerprint_drops_the_cached_kernels(tmp_path):
    """A cold cache compiles and leaves the sources' fingerprint; the next process loads from it; a folder whose
    fingerprint is not the sources' (an edit, an upgrade over an old cache) has its kernels compiled afresh."""
    assert _probe(tmp_path) == (False, True)
    markers = list(tmp_path.rglob(_jit.FINGERPRINT_FILE))
    assert markers and all(m.read_text() == _jit.sources_fingerprint() for m in markers)
    n_cached = len(list(tmp_path.rglob("*.nbi")))
    assert n_cached > 10
    assert _probe(tmp_path) == (True, True)  # the same sources: loaded, not compiled
    for m in markers:
        m.write_text("the fingerprint of older sources")
    assert _probe(tmp_path) == (False, True)  # dropped, compiled again
    assert all(m.read_text() == _jit.sources_fingerprint() for m in markers)
    assert len(list(tmp_path.rglob("*.nbi"))) == n_cached
