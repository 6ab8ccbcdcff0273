"""cfpath: collision-free joint trajectories with exact distances, computed-torque tracking and energy reports.

Implements Seddaoui & Saaj's polynomial + companion-curve method: see the README for a tour.
"""

from .compare import Comparison, compare
from .control import ComputedTorque, Controller, PDGravity
from .errors import ArgumentTypeError, CfpathError, FrameNotFound, InvalidArgument, PlanningError, RobotNotFound, ScenarioError, SimulationDiverged
from .certify import Certificate, certify
from .planner import Plan, plan
from .robot import ROBOT_NAMES, Robot, load_robot
from .scenario import Scenario, load_scenario
from .save import save
from .scene import Box, Capsule, Cylinder, DistanceModel, Mesh, Obstacle, ObstacleDistance, Scene, Sphere
from .simulate import Rollout, RolloutMetrics, simulate
from .study import Study, load_study, sweep
from .trajectory import Trajectory, Window, paper_amplitude
from .geometry.moving import Linear, Waypoints
from .splice import Spliced, splice
from .replan import ReplanReport, Replanner, Sensing

__version__ = "0.1.0"

__all__ = [
    "ArgumentTypeError",
    "Box",
    "Capsule",
    "Certificate",
    "certify",
    "CfpathError",
    "compare",
    "Comparison",
    "ComputedTorque",
    "Controller",
    "Cylinder",
    "DistanceModel",
    "FrameNotFound",
    "InvalidArgument",
    "Linear",
    "load_robot",
    "load_scenario",
    "load_study",
    "Mesh",
    "Obstacle",
    "ObstacleDistance",
    "paper_amplitude",
    "PDGravity",
    "Plan",
    "plan",
    "PlanningError",
    "Robot",
    "ROBOT_NAMES",
    "RobotNotFound",
    "Replanner",
    "ReplanReport",
    "Rollout",
    "RolloutMetrics",
    "Scenario",
    "ScenarioError",
    "save",
    "Scene",
    "Sensing",
    "simulate",
    "SimulationDiverged",
    "Sphere",
    "Study",
    "splice",
    "Spliced",
    "sweep",
    "Trajectory",
    "Waypoints",
    "Window",
]
