"""The bench's names and settings: its methods, its budgets (each rule declared once), a problem's seed."""

from __future__ import annotations

import dataclasses
import zlib
from dataclasses import dataclass

from vfplan_pin.params import check_params, param
from vfplan_pin.registry import METHOD_NAMES

__all__ = ["OWN_METHODS", "PEER_METHODS", "FLOOR_METHODS", "METHODS", "RESOLUTION", "GOAL_TOLERANCE", "CRASHED",
           "BenchSettings", "problem_seed"]

#: vfplan's own methods (:data:`vfplan_pin.registry.METHODS`), then the external peer.
OWN_METHODS: tuple[str, ...] = METHOD_NAMES
PEER_METHODS: tuple[str, ...] = ("pyroboplan",)
#: The floor ``ompl`` is compared against: RRTConnect + simplifyMax with boolean broad-phase checks, no
#: certification (:func:`~vfplan_pin.bench.mbm.peers.run_plain`).  A bench baseline, not a method for users.
FLOOR_METHODS: tuple[str, ...] = ("plain",)
METHODS: tuple[str, ...] = OWN_METHODS + FLOOR_METHODS + PEER_METHODS

#: Dense re-check spacing [rad].
RESOLUTION = 0.01
#: Goal tolerance [rad, every joint]: a path must end this close to the goal configuration.
GOAL_TOLERANCE = 0.01

#: A run's status when its method raised instead of returning a result (not a :class:`Status`: not an outcome).
CRASHED = "error"


@dataclass(frozen=True)
class BenchSettings:
    """One benchmark run's settings (picklable: workers rebuild everything from it).

    Attributes:
        robot: ``panda`` or ``ur5``.
        data_dir: The MotionBenchMaker data folder.
        methods: Methods to run, in order.
        seed: Base seed; each problem's seed is :func:`problem_seed`.
        max_iterations: VF iteration cap (``vf``, ``vf-exact``, and each VF run inside ``hybrid``).
        vf_time_s: VF wall-clock safety budget [s] (rarely reached: the iteration cap comes first).
        ompl_iterations: RRTConnect iterations per OMPL solve (``ompl``, ``hybrid``); 0: no cap.
        peer_iterations: pyroboplan RRT iterations; 0: no cap.
        time_limit_s: Wall-clock cap per OMPL solve and per pyroboplan plan [s] (a safety net when
            the iteration budgets are on; the budget itself when they are 0).
        max_replans: ``hybrid``: OMPL replans allowed when the VF layer stalls.
    """

    robot: str
    data_dir: str
    methods: tuple[str, ...]
    seed: int = param(0, ge=0, le=2**63 - 1)
    max_iterations: int = param(2000, ge=1, le=10_000_000)
    vf_time_s: float = param(20.0, gt=0.0, le=1e6, unit="s")
    ompl_iterations: int = param(20_000, ge=0, le=1_000_000_000)
    peer_iterations: int = param(1000, ge=0, le=1_000_000_000)
    time_limit_s: float = param(30.0, gt=0.0, le=1e6, unit="s")
    max_replans: int = param(3, ge=0, le=100)

    def __post_init__(self) -> None:
        check_params(self)

    def as_dict(self) -> dict:
        """The settings as plain data (what a job carries)."""
        return dataclasses.asdict(self)


def problem_seed(seed: int, robot: str, family: str, index: int) -> int:
    """The seed of one problem: from the base seed and the problem's name only (not its position in the run)."""
    return int((int(seed) * 1_000_003 + zlib.crc32(f"{robot}/{family}/{index}".encode())) % (2**31 - 1))
