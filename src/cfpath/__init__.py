"""cfpath: collision-free joint trajectories with exact distances, computed-torque tracking and energy reports.

Implements Seddaoui & Saaj's polynomial + companion-curve method: see the README for a tour.
"""

from .errors import CfpathError, FrameNotFound, PlanningError, RobotNotFound, ScenarioError
from .robot import ROBOT_NAMES, Robot, load_robot

__version__ = "0.1.0"

__all__ = [
    "CfpathError",
    "FrameNotFound",
    "PlanningError",
    "ROBOT_NAMES",
    "Robot",
    "RobotNotFound",
    "ScenarioError",
    "load_robot",
]
