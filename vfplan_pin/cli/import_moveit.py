"""``vfplan import-moveit SCENE REQUEST -o scenario.yaml``: a MoveIt planning scene and request as a scenario file."""

from __future__ import annotations

import argparse

from vfplan_pin.io.mbm_robots import DATA_ENV, MBM_ROBOTS

__all__ = ["add_parser", "cmd_import_moveit"]


def add_parser(sub) -> None:
    """Add ``import-moveit`` to the ``vfplan`` sub-command parsers."""
    p = sub.add_parser("import-moveit", help="turn a MoveIt planning scene + request (MotionBenchMaker) into a "
                       "scenario file")
    p.add_argument("scene", help="MoveIt planning scene YAML (or a member of the data's problems.tar.bz2)")
    p.add_argument("request", help="MoveIt motion plan request YAML (or an archive member)")
    p.add_argument("--robot", choices=sorted(MBM_ROBOTS), default=None,
                   help="MotionBenchMaker robot (default: from the scene's robot_model_name)")
    p.add_argument("--data", default=None,
                   help=f"MotionBenchMaker data folder (default ${DATA_ENV} or ../shared/data/motionbenchmaker)")
    p.add_argument("-o", "--out", required=True, help="scenario file to write (.yaml)")
    p.set_defaults(func=cmd_import_moveit)


def cmd_import_moveit(args: argparse.Namespace) -> int:
    """Run ``vfplan import-moveit``; raises :class:`~vfplan_pin.errors.InputError` on bad input (exit 2)."""
    from vfplan_pin.io.moveit import write_import

    scen, rob = write_import(args.scene, args.request, args.out, args.robot, args.data)
    print(f"written    {scen}\n           {rob} (robot file; URDF read in place)")
    return 0
