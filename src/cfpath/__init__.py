"""cfpath: collision-free joint trajectories with exact distances, computed-torque tracking and energy reports.

Implements Seddaoui & Saaj's polynomial + companion-curve method: see the README for a tour.
"""

from .control.law import ComputedTorque, Controller, PDGravity
from .control.simulate import Rollout, RolloutMetrics, simulate
from .errors import (
    ArgumentTypeError,
    CfpathError,
    FrameNotFound,
    InvalidArgument,
    PlanningError,
    RobotError,
    RobotNotFound,
    ScenarioError,
    SimulationDiverged,
)
from .geometry import Box, Capsule, Cylinder, DistanceModel, Mesh, Obstacle, ObstacleDistance, Sphere
from .geometry.moving import Linear, Waypoints
from .geometry.scene import Scene
from .io.compare import Comparison, compare
from .io.save import save
from .io.scenario import Scenario, load_scenario
from .model import ROBOT_NAMES, Robot, load_robot
from .model.ik import ToolGoal, solve_ik
from .planning import Plan, plan
from .planning.certify import Certificate, certify
from .planning.target import Rendezvous, TargetMotion, rendezvous
from .replan import Replanner, ReplanReport, Sensing
from .replan.splice import Spliced, splice
from .study import Study, load_study, sweep
from .trajectory import Trajectory, Window, paper_amplitude

__version__ = "0.1.0"

__all__ = [
    "ROBOT_NAMES",
    "ArgumentTypeError",
    "Box",
    "Capsule",
    "Certificate",
    "CfpathError",
    "Comparison",
    "ComputedTorque",
    "Controller",
    "Cylinder",
    "DistanceModel",
    "FrameNotFound",
    "InvalidArgument",
    "Linear",
    "Mesh",
    "Obstacle",
    "ObstacleDistance",
    "PDGravity",
    "Plan",
    "PlanningError",
    "Rendezvous",
    "ReplanReport",
    "Replanner",
    "Robot",
    "RobotError",
    "RobotNotFound",
    "Rollout",
    "RolloutMetrics",
    "Scenario",
    "ScenarioError",
    "Scene",
    "Sensing",
    "SimulationDiverged",
    "Sphere",
    "Spliced",
    "Study",
    "TargetMotion",
    "ToolGoal",
    "Trajectory",
    "Waypoints",
    "Window",
    "certify",
    "compare",
    "load_robot",
    "load_scenario",
    "load_study",
    "paper_amplitude",
    "plan",
    "rendezvous",
    "save",
    "simulate",
    "solve_ik",
    "splice",
    "sweep",
]
