"""Colours and node names of what the viewer draws."""

from __future__ import annotations

__all__ = [
    "BACKGROUND_BOTTOM",
    "BACKGROUND_TOP",
    "CLOSEST_COLOR",
    "COLLISION_RGBA",
    "NOMINAL_COLOR",
    "OBSTACLE_COLOR",
    "OBSTACLE_OPACITY",
    "PLANNED_COLOR",
    "REPLAY_COLOR",
    "ROBOT_NODE",
    "ROUTE_COLOR",
    "ROUTE_NODE",
    "TOOL_COLOR",
]

#: Node (under ``/meshcat``) holding the robot; visuals are ``robot/visuals/<geometry name>``.
ROBOT_NODE = "robot"
#: Colours (0xRRGGBB) of what :func:`draw_plan` adds.
OBSTACLE_COLOR = 0xD62728
OBSTACLE_OPACITY = 0.5
NOMINAL_COLOR = 0x7F7F7F
PLANNED_COLOR = 0x1F77B4
REPLAY_COLOR = 0xFF7F0E
CLOSEST_COLOR = 0x2CA02C
TOOL_COLOR = 0x9467BD
#: The global route's waypoints (``plan.route == "global"``): ``route/waypoint_<k>`` spheres, ``route/polyline``
#: (the tool path of its joint-space segments).
ROUTE_NODE = "route"
ROUTE_COLOR = 0x8C564B
COLLISION_RGBA = (0.1, 0.75, 0.3, 0.35)
BACKGROUND_TOP = (1.0, 1.0, 1.0)
BACKGROUND_BOTTOM = (0.80, 0.84, 0.90)
