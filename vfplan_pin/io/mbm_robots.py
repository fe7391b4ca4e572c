"""The MotionBenchMaker robots the importer and the bench know, and where their data is looked for (no heavy import)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

__all__ = ["DATA_ENV", "MbmRobotSpec", "MBM_ROBOTS"]

#: Environment variable naming the MotionBenchMaker data folder.
DATA_ENV = "VFPLAN_MBM_DATA"


@dataclass(frozen=True)
class MbmRobotSpec:
    """One MotionBenchMaker robot.

    Attributes:
        name: Short name (``panda``, ``ur5``): the data sub-folder and the family suffix.
        urdf: URDF file inside the robot's data folder.
        ee_frame: End-effector frame (the arm's flange; see the module docstring).
        joints: The planned joints (the MoveIt planning group), in order.
        group: The MoveIt planning group's name in the requests.
        model_names: ``robot_model_name`` values of its scenes.
        vmax: Vmax of eq (10) [m/s].
    """

    name: str
    urdf: str
    ee_frame: str
    joints: tuple[str, ...]
    group: str
    model_names: tuple[str, ...]
    vmax: float = 0.2
    locked: Mapping[str, float] = field(default_factory=dict)


MBM_ROBOTS: dict[str, MbmRobotSpec] = {
    "panda": MbmRobotSpec(
        name="panda", urdf="panda.urdf", ee_frame="panda_link8",
        joints=tuple(f"panda_joint{i}" for i in range(1, 8)), group="panda_arm", model_names=("panda",)),
    "ur5": MbmRobotSpec(
        name="ur5", urdf="ur5.urdf", ee_frame="tool0",
        joints=("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint",
                "wrist_3_joint"), group="manipulator", model_names=("ur5_robotiq85", "ur5")),
}
