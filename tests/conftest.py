"""Shared fixtures: the shipped robots and scenarios, loaded once per session."""

from __future__ import annotations

from pathlib import Path

import pytest

from vfplan_pin import build_problem, load_robot, load_scenario

REPO = Path(__file__).resolve().parent.parent
SCENARIOS = REPO / "scenarios"


@pytest.fixture(scope="session")
def denso():
    return load_robot("denso_vs6556")


@pytest.fixture(scope="session")
def task1_problem():
    return build_problem(load_scenario(SCENARIOS / "paper_task1.yaml"))
