"""The robot model: URDF loading and validation, joint locking, limits, collision geometry and self-collision."""

from .collision import DEFAULT_SELF_CLEARANCE, SelfCollision
from .load import default_tool_frame, load_robot
from .presets import PRESETS, example_robot_data_share, robot_names, robot_summaries
from .robot import Robot, frame_id

#: Names ``load_robot`` accepts besides URDF paths (same as :func:`robot_names`).
ROBOT_NAMES: tuple[str, ...] = robot_names()

__all__ = [
    "DEFAULT_SELF_CLEARANCE",
    "PRESETS",
    "ROBOT_NAMES",
    "Robot",
    "SelfCollision",
    "default_tool_frame",
    "example_robot_data_share",
    "frame_id",
    "load_robot",
    "robot_names",
    "robot_summaries",
]
