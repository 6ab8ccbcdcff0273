"""The ``cfpath`` command line. Nothing in the library imports this module."""

from __future__ import annotations

import argparse
import sys

import numpy as np


def _info(args: argparse.Namespace) -> int:
    from .robot import load_robot

    robot = load_robot(args.robot)
    pose = robot.tool_pose(robot.home)
    print(f"robot {robot.name}: {robot.nq} joints, tool frame {robot.tool_frame!r}, URDF {robot.urdf_path}")
    print(f"{'joint':<22}{'lower[rad]':>11}{'upper[rad]':>11}{'vel[rad/s]':>11}{'effort[Nm]':>11}{'mass[kg]':>10}{'home[rad]':>10}")
    for j, name in enumerate(robot.joint_names):
        print(
            f"{name:<22}{robot.lower[j]:>11.4f}{robot.upper[j]:>11.4f}{robot.velocity_limit[j]:>11.3f}"
            f"{robot.effort_limit[j]:>11.2f}{robot.link_masses[j]:>10.3f}{robot.home[j]:>10.4f}"
        )
    print(f"total moving mass {robot.total_mass:.3f} kg")
    with np.printoptions(precision=4, suppress=True):
        print(f"tool pose at home (base frame, m):\n{pose}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cfpath", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("info", help="joints, limits, masses and tool pose of a robot")
    p.add_argument("robot", nargs="?", default="arm6", help="arm6, ur5, panda, ... or a URDF path")
    p.set_defaults(func=_info)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``cfpath`` console script."""
    from .errors import CfpathError

    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except CfpathError as exc:
        print(f"cfpath: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
