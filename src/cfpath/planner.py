"""Collision-free planning (paper Eq. 2–14): nominal quintic, avoidance windows, optimised amplitudes, certificate."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from .robot import Robot
from .scene import Scene
from .trajectory import Trajectory, Window

__all__ = ["Plan"]


@dataclass(frozen=True)
class Plan:
    """A planned, certified trajectory.

    Attributes:
        robot: The robot planned for.
        scene: The obstacles planned around.
        trajectory: The collision-free trajectory (callable: ``q, qd, qdd = plan.trajectory(t)``).
        nominal: The same segments without avoidance windows (the paper's "desired" path, for comparison).
        clearance: The requested minimum distance d0 [m].
        mode: ``"optimised"`` (amplitudes tuned so the minimum distance is d0) or ``"fixed"`` (user amplitude/period).
        min_clearance: Certified lower bound of the robot–obstacle distance over the whole continuous trajectory [m].
        min_clearance_time: Time at which the sampled minimum distance occurs [s].
        obstacle_clearance: Per obstacle name, the minimum sampled distance over the trajectory [m].
        planning_time: Wall time spent in :func:`plan`, certificate included [s].
    """

    robot: Robot
    scene: Scene
    trajectory: Trajectory
    nominal: Trajectory
    clearance: float
    mode: Literal["optimised", "fixed"]
    min_clearance: float
    min_clearance_time: float
    obstacle_clearance: dict[str, float] = field(default_factory=dict)
    planning_time: float = 0.0

    @property
    def duration(self) -> float:
        """Trajectory duration [s]."""
        return self.trajectory.duration

    @property
    def windows(self) -> tuple[Window, ...]:
        """The avoidance windows (obstacles served, t_s, T', amplitude vector)."""
        return self.trajectory.windows

    @property
    def start(self) -> np.ndarray:
        """Initial configuration [rad]."""
        return self.trajectory.start

    @property
    def goal(self) -> np.ndarray:
        """Final configuration [rad]."""
        return self.trajectory.goal
