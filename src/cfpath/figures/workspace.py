"""The region of space a picture of a plan needs: the robot's workspace, and which obstacles lie in it.

Figures and the 3-D viewer frame what the robot can reach, not the farthest obstacle: an obstacle 1e9 m away is
listed (figures) or still drawn (viewer) but does not set the scale, the grid or the camera. The workspace is the
cube centred on the robot's base of half-side ``WORKSPACE_FACTOR × reach + WORKSPACE_PAD`` [m], where ``reach``
bounds the distance from the base of any point of the robot (:func:`robot_reach`). Obstacles that reach into the
cube are framed by the part of their bounding box inside it.

Also the joint-origin loop the figures and the viewer share.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..geometry import Obstacle

if TYPE_CHECKING:
    from ..model import Robot
    from ..planning import Plan

__all__ = [
    "WORKSPACE_FACTOR",
    "WORKSPACE_PAD",
    "Workspace",
    "joint_origins",
    "obstacle_points",
    "robot_reach",
    "workspace",
]

#: The workspace cube's half-side is this many times the robot's reach, plus :data:`WORKSPACE_PAD` [m].
WORKSPACE_FACTOR = 1.25
WORKSPACE_PAD = 0.1


def joint_origins(robot: Robot, q: np.ndarray) -> np.ndarray:
    """The base origin, every joint origin and the tool position at ``q`` ``(nq,)`` [rad]: ``(njoints + 1, 3)`` [m]."""
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, np.asarray(q, dtype=float))
    frame = model.getFrameId(robot.tool_frame)
    tool = pin.updateFramePlacement(model, data, frame).translation
    return np.array([data.oMi[j].translation for j in range(model.njoints)] + [tool])


def _geometry_radius(geometry_object: pin.GeometryObject) -> float:
    """Distance from a geometry object's frame origin to the farthest corner of its bounding box [m] (0 if none)."""
    try:
        geometry_object.geometry.computeLocalAABB()
        lo = np.asarray(geometry_object.geometry.aabb_local.min_, dtype=float)
        hi = np.asarray(geometry_object.geometry.aabb_local.max_, dtype=float)
    except Exception:  # noqa: BLE001 - a geometry without a bounding box counts as a point
        return 0.0
    if lo.shape != (3,) or not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        return 0.0
    return float(np.linalg.norm(np.maximum(np.abs(lo), np.abs(hi))))


def robot_reach(robot: Robot) -> float:
    """An upper bound of the distance from the base origin of any point of the robot, in any configuration [m].

    Sums, along the kinematic chain, the distances between successive joint origins (plus the stroke of prismatic
    joints), then adds each geometry's (visual and collision) and the tool frame's offset from its joint.
    """
    model = robot.model
    chain = np.zeros(model.njoints)
    for j in range(1, model.njoints):
        stroke = 0.0
        if model.joints[j].shortname().startswith("JointModelP"):
            i = model.joints[j].idx_q
            limits = np.abs([model.lowerPositionLimit[i], model.upperPositionLimit[i]])
            stroke = float(np.max(limits)) if np.isfinite(limits).all() else 0.0
        chain[j] = chain[model.parents[j]] + float(np.linalg.norm(model.jointPlacements[j].translation)) + stroke
    reach = 0.0
    for frame in model.frames:
        reach = max(reach, chain[frame.parentJoint] + float(np.linalg.norm(frame.placement.translation)))
    for gmodel in (robot.visual_model, robot.collision_model):
        for go in gmodel.geometryObjects:
            offset = float(np.linalg.norm(go.placement.translation))
            reach = max(reach, chain[go.parentJoint] + offset + _geometry_radius(go))
    return reach


def obstacle_points(obstacle: Obstacle) -> np.ndarray:
    """The two corners of the obstacle's axis-aligned bounding box (its kind's :meth:`~cfpath.Obstacle.bounds`),
    base frame ``(2, 3)`` [m]."""
    lower, upper = obstacle.bounds()
    return np.array([lower, upper], dtype=float)


@dataclass(frozen=True)
class Workspace:
    """An axis-aligned cube around the robot's base that every picture of the plan frames.

    Attributes:
        reach: The robot's reach bound [m] (:func:`robot_reach`).
        half: Half-side of the cube [m].
    """

    reach: float
    half: float

    def reaches(self, points: np.ndarray) -> bool:
        """Whether the bounding box of ``points`` ``(k, 3)`` [m] overlaps the cube."""
        lo, hi = points.min(axis=0), points.max(axis=0)
        return bool(np.all(hi >= -self.half) and np.all(lo <= self.half))

    def clip(self, points: np.ndarray) -> np.ndarray:
        """``points`` moved into the cube (each coordinate clipped) [m]."""
        return np.clip(points, -self.half, self.half)

    def distance(self, points: np.ndarray) -> float:
        """Distance from the base origin to the nearest point of the bounding box of ``points`` [m]."""
        lo, hi = points.min(axis=0), points.max(axis=0)
        return float(np.linalg.norm(np.maximum(0.0, np.maximum(lo, -hi))))


def workspace(robot: Robot) -> Workspace:
    """The framing cube of ``robot`` (see the module docstring)."""
    reach = robot_reach(robot)
    return Workspace(reach, WORKSPACE_FACTOR * reach + WORKSPACE_PAD)


def split_obstacles(plan: Plan, space: Workspace) -> tuple[list[tuple[str, Obstacle]], list[tuple[str, float]]]:
    """The plan's obstacles that reach into the workspace, and the (name, distance from the base [m]) of the others.

    A moving obstacle counts as reaching in if it does at any of :data:`MOTION_SAMPLES` times over the plan (its
    distance: the smallest over them).
    """
    near: list[tuple[str, Obstacle]] = []
    far: list[tuple[str, float]] = []
    for name, obstacle in zip(plan.scene.names, plan.scene.obstacles):
        poses = _poses_over(obstacle, plan.duration)
        if any(space.reaches(points) for points in poses):
            near.append((name, obstacle))
        else:
            far.append((name, min(space.distance(points) for points in poses)))
    return near, far


#: Times over the plan at which a moving obstacle is tested against the workspace.
MOTION_SAMPLES = 50


def _poses_over(obstacle: Obstacle, duration: float) -> list[np.ndarray]:
    """The obstacle's bounding-box corners (:func:`obstacle_points`) at its fixed pose, or at
    :data:`MOTION_SAMPLES` times over ``[0, duration]`` [s] if it moves."""
    if getattr(obstacle, "motion", None) is None:
        return [obstacle_points(obstacle)]
    from ..geometry.moving import placement_at

    base = obstacle_points(obstacle)
    centre = np.asarray(obstacle.placement().translation, dtype=float)
    half = 0.5 * (base[1] - base[0])
    radius = float(np.linalg.norm(half))  # a rotating obstacle stays within its box's circumscribed sphere
    turns = bool(np.any(getattr(obstacle.motion, "angular_velocity", np.zeros(3))))
    offset = np.full(3, radius) if turns else half
    points = []
    for t in np.linspace(0.0, max(duration, 0.0), MOTION_SAMPLES):
        c = np.asarray(placement_at(obstacle, float(t)).translation, dtype=float) + (0.5 * (base[0] + base[1]) - centre)
        points.append(np.array([c - offset, c + offset]))
    return points
