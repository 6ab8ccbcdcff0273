"""Geometry: obstacle kinds (:mod:`.obstacles`) and their motions (:mod:`.moving`), constraint columns (:mod:`.columns`), the robot's motion bounds
(:mod:`.motion`) and the distance model built on them (:mod:`.distance`)."""

from .columns import Column, PairColumn
from .distance import DistanceModel, ObstacleDistance
from .motion import MotionBounds
from .moving import Linear, Motion, Waypoints
from .moving_column import MovingColumn
from .obstacles import Box, Capsule, Cylinder, Mesh, Obstacle, Sphere

__all__ = [
    "Box",
    "Capsule",
    "Column",
    "Cylinder",
    "DistanceModel",
    "Linear",
    "Mesh",
    "Motion",
    "MotionBounds",
    "MovingColumn",
    "Obstacle",
    "ObstacleDistance",
    "PairColumn",
    "Sphere",
    "Waypoints",
]
