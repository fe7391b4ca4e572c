"""Hostile sizes get a clear error, not an out-of-memory crash."""

from __future__ import annotations

import numpy as np
import pytest

from vfplan_pin.errors import ScenarioError
from vfplan_pin.model.obstacles import MAX_POINTS, load_points


def test_a_billion_point_cloud_is_refused_from_its_header(tmp_path):
    """Only the .npy header is read (memory-mapped): 10^9 x 3 points are refused before any allocation."""
    f = tmp_path / "huge.npy"
    with open(f, "wb") as fh:
        np.lib.format.write_array_header_1_0(fh, {"descr": "<f8", "fortran_order": False, "shape": (10**9, 3)})
    with pytest.raises(ScenarioError, match=f"1 to {MAX_POINTS} points"):
        load_points(str(f), "s.yaml", "obstacles[0].file")


def test_pickled_points_are_refused(tmp_path):
    f = tmp_path / "p.npy"
    np.save(f, np.array([object(), object()], dtype=object), allow_pickle=True)
    with pytest.raises(ScenarioError, match="obstacles\\[0\\].file"):
        load_points(str(f), "s.yaml", "obstacles[0].file")
