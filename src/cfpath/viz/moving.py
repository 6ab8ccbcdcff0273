"""Moving obstacles in the replay: their poses at the frame times, and the closest approach along the replay.

An obstacle with a ``motion`` (:mod:`cfpath.geometry.moving`) gets an animation track like the robot's bodies: its
pose at each frame's time on the plan's clock (``start + k / fps``, :func:`cfpath.viz.draw.replay_start`). In a scene
where something moves, the plan's own closest approach (``plan.min_clearance_time``) may have been measured against
another prediction (a static plan against the obstacles frozen, a replan against an observation), so the page shows
the closest approach *along the replayed path*, with every obstacle where it is at each frame's time.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..geometry import ObstacleDistance
from ..geometry.moving import placement_at

if TYPE_CHECKING:
    from ..planning import Plan

__all__ = ["closest_along_replay", "frame_times", "has_motion", "obstacle_poses"]


def has_motion(plan: Plan) -> bool:
    """Whether any obstacle of the plan's scene moves."""
    return any(getattr(ob, "motion", None) is not None for ob in plan.scene.obstacles)


def frame_times(n_frames: int, fps: float, start: float) -> np.ndarray:
    """The plan-clock time of each replay frame ``(n_frames,)`` [s]."""
    return start + np.arange(n_frames) / fps


def obstacle_poses(obstacle, times: np.ndarray | Sequence[float]) -> np.ndarray:
    """The obstacle's pose at each time ``(len(times), 4, 4)`` (base frame, m); a fixed obstacle's repeats."""
    return np.array([placement_at(obstacle, float(t)).homogeneous for t in times])


def closest_along_replay(plan: Plan, frames: np.ndarray, times: np.ndarray) -> tuple[ObstacleDistance, float] | None:
    """The closest approach over the replay's frames ``(n, nq)`` [rad] at their times ``(n,)`` [s], each obstacle at
    its pose then: the witness points and the frame's time, or None without obstacles."""
    if len(plan.scene) == 0 or len(frames) == 0:
        return None
    checker = plan.scene.distance_model(plan.robot)
    checker.reset()  # no warm start: the page is a function of the plan and the path
    nearest = np.array([checker.distances(q, float(t)).min() for q, t in zip(frames, times)])
    k = int(np.argmin(nearest))
    per_obstacle = checker.closest(frames[k], plan.scene.names, False, t=float(times[k]))
    return min(per_obstacle, key=lambda c: c.distance), float(times[k])
