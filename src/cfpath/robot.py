"""Robots by name or URDF path (re-exported from :mod:`cfpath.model`, where the implementation lives)."""

from .model import (
    DEFAULT_SELF_CLEARANCE,
    ROBOT_NAMES,
    Robot,
    SelfCollision,
    default_tool_frame,
    example_robot_data_share,
    frame_id,
    load_robot,
    robot_names,
    robot_summaries,
)

__all__ = [
    "DEFAULT_SELF_CLEARANCE",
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
