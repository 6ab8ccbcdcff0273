"""Distances along a plan with every obstacle where it is at each sample's time (moving obstacles).

``plan.scene`` is on the plan's clock (:func:`cfpath.plan` shifts it by its ``t0``), so the distance at plan time t
is the distance to each obstacle at its pose at time t. A plan's own closest approach (``plan.min_clearance_time``,
``plan.min_clearance``) may have been found against another prediction (the moving demo's static plan was made
against the obstacles frozen at t = 0, then given the true moving scene), so for a scene where something moves the
figures, the viewer and ``report.json`` measure the closest approach again here, through the scene's own
:class:`~cfpath.geometry.distance.DistanceModel` (its moving columns place each obstacle at each sample's time). For a
scene where nothing moves, the plan's certified closest approach is used, as before. No plotting here: the report
imports this without matplotlib.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.optimize import minimize_scalar

from ..geometry import ObstacleDistance

if TYPE_CHECKING:
    from .plan import Plan

__all__ = ["Approach", "certificate_note", "closest_approach_along", "contradicts", "distances_along", "has_motion",
           "plan_distances"]

#: Samples of the coarse search for the closest approach over the plan (refined between neighbours).
APPROACH_SAMPLES = 600


def has_motion(plan: Plan) -> bool:
    """Whether any obstacle of the plan's scene moves."""
    return any(getattr(ob, "motion", None) is not None for ob in plan.scene.obstacles)


def distances_along(plan: Plan, q: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Signed distance to each obstacle at configurations ``q`` ``(n, nq)`` [rad] reached at plan times ``t``
    ``(n,)`` [s], each moving obstacle at its pose at that time → ``(n, n_obstacles)`` [m] (no warm start)."""
    return plan.scene.distances_along(plan.robot, q, t)


def plan_distances(plan: Plan, t: np.ndarray, nominal: bool = False) -> np.ndarray:
    """:func:`distances_along` the plan's trajectory (or its nominal) at times ``t`` ``(n,)`` [s] → ``(n,
    n_obstacles)`` [m]."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    trajectory = plan.nominal if nominal else plan.trajectory
    return distances_along(plan, np.atleast_2d(trajectory(t)[0]), t)


@dataclass(frozen=True)
class Approach:
    """The closest approach along a plan.

    Attributes:
        distance: The closest obstacle's witness points and distance [m] (``distance.distance``).
        q: The configuration there ``(nq,)`` [rad].
        t: The plan time [s].
        along_motion: Whether it was measured here with the obstacles moving (False: the plan's certified one).
    """

    distance: ObstacleDistance
    q: np.ndarray
    t: float
    along_motion: bool


def _refine(plan: Plan, grid: np.ndarray, nearest: np.ndarray) -> tuple[float, float]:
    """The time and value of the minimum of the closest distance, refined between the best sample's neighbours."""
    k = int(np.argmin(nearest))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    if hi <= lo:
        return float(grid[k]), float(nearest[k])

    def value(s: float) -> float:
        return float(plan_distances(plan, np.array([s])).min())

    found = minimize_scalar(value, bounds=(float(lo), float(hi)), method="bounded",
                            options={"xatol": 1e-6 * max(plan.duration, 1.0)})
    if found.success and float(found.fun) < nearest[k]:
        return float(found.x), float(found.fun)
    return float(grid[k]), float(nearest[k])


def closest_approach_along(plan: Plan, samples: int = APPROACH_SAMPLES) -> Approach | None:
    """The closest approach of the plan's trajectory to its obstacles, or None without obstacles.

    A scene where nothing moves: the plan's own (certified) ``min_clearance_time``. A scene where something moves:
    searched here on ``samples`` times over the plan then refined between the best one's neighbours, every obstacle
    at its pose at each time (the plan's figures must not show the closest approach to the obstacles at t = 0).
    """
    scene = plan.scene
    if len(scene) == 0:
        return None
    model = scene.distance_model(plan.robot)
    if not has_motion(plan):
        if not math.isfinite(plan.min_clearance_time):
            return None
        t = min(max(plan.min_clearance_time, 0.0), plan.duration)
        q = np.asarray(plan.trajectory(t)[0], dtype=float)
        model.reset()
        per_obstacle = model.closest(q, scene.names, False)
        return Approach(min(per_obstacle, key=lambda c: c.distance), q, t, False)
    grid = np.linspace(0.0, plan.duration, max(int(samples), 2))
    t, _ = _refine(plan, grid, plan_distances(plan, grid).min(axis=1))
    q = np.asarray(plan.trajectory(t)[0], dtype=float)
    model.reset()
    per_obstacle = model.closest(q, scene.names, False, t=t)
    return Approach(min(per_obstacle, key=lambda c: c.distance), q, t, True)


#: A certified bound above a distance measured along the motion by more than this [m] does not hold for this scene.
BOUND_TOLERANCE = 1e-9


def contradicts(bound: float, measured: float) -> bool:
    """Whether a certified lower bound [m] is refuted by a distance measured along the motion [m]."""
    return bool(measured < bound - BOUND_TOLERANCE)


def certificate_note(plan: Plan, measured: float) -> str:
    """What a figure may say about the plan's certificate in a scene where something moves, given the smallest
    distance measured along the motion [m]: the certificate was computed against the obstacles the plan was made
    for, which may be another prediction (then a measured distance below it shows it does not hold here)."""
    bound = plan.min_clearance
    if contradicts(bound, measured):
        return f"the plan's certificate (≥ {1e3 * bound:.1f} mm) does not hold for this motion (made for another)"
    return f"the plan was certified ≥ {1e3 * bound:.1f} mm against the obstacles it was planned for"
