"""The timed trajectory through a global route's waypoints (issue 18; :mod:`cfpath.planning.global_route` finds
the route): the shortest duration the limits allow (:func:`route_duration`) and cfpath's certified plan through the
vias (:func:`plan_through`)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..errors import InvalidArgument, PlanningError
from ..geometry.scene import Scene
from ..model import Robot
from ..trajectory import Trajectory
from ..trajectory._motion import nominal_peaks
from ..trajectory.limit_check import enforced
from .limits import polynomial_excess
from .nonstop import nonstop_through
from .plan import Plan, plan
from .strategy import DEFAULT_STRATEGY

__all__ = ["plan_through", "route_duration"]

#: Peak |q̇| of the rest-to-rest quintic over Δq / T (15/8).
_QUINTIC_PEAK_VELOCITY = 1.875


def route_duration(robot: Robot, waypoints, *, stop: bool = True) -> float:
    """Shortest duration [s] for which the segments through ``waypoints`` (``Trajectory.through``, which times each
    segment in proportion to its largest joint displacement) stay within the velocity limits, and the enforced
    acceleration and jerk limits (:func:`_motion_duration`; plans keep them too, see
    :mod:`cfpath.trajectory.limit_check`).

    Rest-to-rest (``stop=True``): a quintic segment over Δq in time T_i peaks at ``1.875 |Δq| / T_i``; with
    ``T_i = T span_i / Σ span`` every segment then peaks at ``1.875 |Δq_ij| Σ span / (span_i T)`` on joint j.
    Non-stop (``stop=False``, the trajectory the plan builds: :func:`cfpath.planning.nonstop.nonstop_through`): the
    C² trajectory at duration T is the one at duration 1 slowed uniformly (its via velocities are those of a spline
    on times proportional to T, blended where a joint would leave its limits), so its peak speed is that of
    duration 1 over T; the peak at duration 1 is found exactly (the real roots of each quintic segment's
    acceleration).
    """
    wp = np.asarray(waypoints, dtype=float)
    if wp.ndim != 2 or wp.shape[0] < 2 or wp.shape[1] != robot.nq:
        raise InvalidArgument(f"waypoints must be shaped (k >= 2, {robot.nq}), got {wp.shape}")
    vmax = np.asarray(robot.velocity_limit, dtype=float)
    at_one_second = Trajectory.through(wp, 1.0) if stop else nonstop_through(robot, wp, 1.0)
    motion = _motion_duration(robot, at_one_second)
    if not stop and len(wp) > 2:
        _, excess = polynomial_excess(robot, at_one_second)
        return max(float(((excess + vmax) / vmax).max()), motion)
    dq = np.abs(np.diff(wp, axis=0))
    span = dq.max(axis=1)
    span = np.maximum(span, 1e-3 * max(float(span.max()), 1e-9))  # as Trajectory.through
    ratio = dq / span[:, None] / vmax[None, :]
    return max(float(_QUINTIC_PEAK_VELOCITY * span.sum() * ratio.max()), motion)


def _motion_duration(robot: Robot, at_one_second: Trajectory) -> float:
    """Shortest duration [s] for the enforced acceleration and jerk limits
    (:func:`cfpath.trajectory.limit_check.enforced`) of a trajectory timed at 1 s: at duration T it runs 1/T as fast
    (accelerations / T², jerks / T³); its exact peaks come from its polynomial segments
    (:func:`cfpath.trajectory._motion.nominal_peaks`)."""
    check_acc, check_jerk = enforced(robot)
    if not (check_acc or check_jerk):
        return 0.0
    acc, jerk = nominal_peaks(at_one_second)
    T = 0.0
    if check_acc:
        T = max(T, math.sqrt(float((acc / robot.acceleration_limit).max())))
    if check_jerk:
        T = max(T, float((jerk / robot.jerk_limit).max()) ** (1.0 / 3.0))
    return T


def plan_through(robot: Robot, scene: Scene, waypoints, duration: float, clearance: float, *,
                 stop: bool | None = True, **plan_kwargs) -> Plan:
    """cfpath's certified trajectory through a route's waypoints: :func:`cfpath.plan` with the interior waypoints as
    ``via``, certified like any plan; where the trajectory still comes too close, the planner adds companion-curve
    windows.

    ``stop=True`` (default): the arm rests at every via (rest-to-rest segments follow the route's straight segments
    exactly, so a route from :func:`find_route` with the same clearance needs no window). ``stop=False``: one C²
    trajectory that keeps moving through the vias (it cuts the route's corners, by less than the padding on the
    benchmark scenes). ``stop=None``: the non-stop plan if it succeeds within the limits and the clearance (one
    pass over the layouts), else rest-to-rest (deterministic). Rest-to-rest is the default because it spends less
    energy: at the benchmark's durations the energy is mostly gravity work, and the spline overshoots between the
    vias (on 13 routes of arm6 and UR5 scenes, resting used less energy on 9; the non-stop peak jerk is lower, but
    both are far below TOPP-RA's).

    The plan's scan is lazy (:attr:`cfpath.planning.strategy.Strategy.lazy_scan`): the route keeps most obstacles
    far from most of its configurations, and they are bounded rather than computed at each of the scan's first
    samples (CPU time of the trajectory through the route 0.77–0.98× on fresh clutter, wall and shelf scenes).

    Args:
        robot: The robot.
        scene: The obstacles.
        waypoints: Start, vias and goal ``(k, nq)`` [rad].
        duration: Total duration [s]; at least :func:`route_duration` for the velocity, acceleration and jerk limits.
        clearance: d0 [m].
        stop: Rest at every via (True), keep moving (False), or keep moving where that succeeds (None).
        **plan_kwargs: Passed to :func:`cfpath.plan` (``bump_kind``, ``tolerance``...).

    Raises:
        PlanningError: As :func:`cfpath.plan` (e.g. ``velocity_limit`` when ``duration`` is too short); with
            ``stop=None``, the rest-to-rest plan's error.
    """
    wp = np.asarray(waypoints, dtype=float)
    if wp.ndim != 2 or wp.shape[0] < 2:
        raise InvalidArgument(f"waypoints must be shaped (k >= 2, nq), got {wp.shape}")
    via = wp[1:-1] if len(wp) > 2 else None
    # the scan bounds the far obstacles instead of computing each at every sample (the route keeps most of them far)
    strategy = dataclasses.replace(plan_kwargs.pop("strategy", DEFAULT_STRATEGY), lazy_scan=True)
    if via is not None and stop is None:
        # one pass over the layouts (no rescue pass): where that does not clear, resting at the vias will
        try:
            return plan(robot, scene, wp[0], wp[-1], duration, clearance, via=via, stop=False,
                        strategy=dataclasses.replace(strategy, rescue=None), **plan_kwargs)
        except PlanningError:
            pass  # the corners cut too close or the C² trajectory leaves a limit: rest at the vias
    return plan(robot, scene, wp[0], wp[-1], duration, clearance, via=via, stop=True if stop is None else stop,
                strategy=strategy, **plan_kwargs)
