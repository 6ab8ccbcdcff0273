"""The two branches of :func:`cfpath.plan` besides the local method: the global route where the local method fails
(``fallback="ompl"``, issue 18), and a searched duration (``duration="min-time"``/``"min-energy"``)."""

from __future__ import annotations

import dataclasses
import itertools
import time
from collections.abc import Callable

import numpy as np

from .._validate import positive
from ..errors import InvalidArgument, PlanningError
from ..geometry.scene import Scene
from ..model import Robot
from ..trajectory import Trajectory
from .arguments import end_points
from .duration import timed_plan
from .nonstop import nonstop_through
from .result import Plan

__all__ = ["global_plan", "searched_duration"]


def global_plan(robot: Robot, scene: Scene, points: np.ndarray, duration: float, clearance: float, seed: int,
                failure: PlanningError, t_begin: float, fallback: str, **plan_kwargs) -> Plan:
    """The fallback of :func:`cfpath.plan`: a global route through ``points`` (start, vias, goal) that keeps the obstacles
    and the self-collision pairs the plan keeps, then the certified trajectory through it. Raises the local
    ``failure`` (with the route's reason) if no route is found; where no route is found or it needs a longer duration
    (never lengthened: the duration is the caller's), the local method's rescue pass is tried first
    (:func:`_local_rescue`)."""
    if fallback != "ompl":
        raise InvalidArgument(f"fallback must be 'ompl' or None, got {fallback!r}")
    # OMPL is imported on first use
    from .global_route import find_route, plan_through, route_duration

    def rescued_or(error: PlanningError, cause: PlanningError | None = None) -> Plan:
        """The local rescue pass's plan (:func:`_local_rescue`), else ``error`` raised (from ``cause``)."""
        rescued = _local_rescue(robot, scene, points, duration, clearance, t_begin, plan_kwargs)
        if rescued is None:
            raise error from cause
        return rescued

    pieces: list[np.ndarray] = []
    try:
        for a, b in itertools.pairwise(points):
            # the iteration budget decides (deterministic); the time limit is only a safety net on a loaded host
            waypoints = find_route(robot, scene, a, b, clearance, seed=seed, time_limit=120.0,
                                   self_clearance=plan_kwargs.get("self_clearance")).waypoints
            pieces.append(waypoints if not pieces else waypoints[1:])
    except PlanningError as exc:
        return rescued_or(PlanningError(f"{failure} (the global route failed too: {exc})",
                                        constraint=failure.constraint, obstacle=failure.obstacle,
                                        amount=failure.amount), exc)
    route = np.concatenate(pieces)
    # resting at the vias if that fits the velocity limits (less energy), else moving through them (plan_through)
    needs = {stop: route_duration(robot, route, stop=stop) for stop in (False, True)}
    fits = {stop: need <= duration for stop, need in needs.items()}
    if not any(fits.values()):
        needed = min(needs.values())
        return rescued_or(PlanningError(
            f"{failure}; a global route exists but its vias need a duration of at least {needed:.4g} s "
            f"for the velocity, acceleration and jerk limits (duration {duration:.4g} s)",
            constraint="velocity_limit", obstacle=failure.obstacle, amount=float(needed - duration),
        ))
    try:
        result = plan_through(robot, scene, route, duration, clearance, stop=fits[True], **plan_kwargs)
    except PlanningError as exc:
        if fits[True]:
            raise
        # only the non-stop trajectory fits the duration, and it failed (it stays within the position limits,
        # planning/nonstop.py; e.g. its corners or a window's deviation come too close, or another limit): say so,
        # and what resting at the vias would need
        return rescued_or(PlanningError(
            f"{failure}; a global route exists but the trajectory moving through its vias failed ({exc}) and resting "
            f"at them needs a duration of at least {needs[True]:.4g} s (duration {duration:.4g} s)",
            constraint=exc.constraint, obstacle=exc.obstacle, amount=exc.amount, link=exc.link,
        ), exc)
    route.setflags(write=False)
    return dataclasses.replace(result, route="global", route_waypoints=route,
                               planning_time=time.perf_counter() - t_begin)


def _local_rescue(robot: Robot, scene: Scene, points: np.ndarray, duration: float, clearance: float,
                  t_begin: float, plan_kwargs: dict) -> Plan | None:
    """Where the global route is not found or cannot be timed within ``duration``: the local method's full passes
    (the rescue pass included, no budget: what ``fallback=None`` runs) for a query without vias, or None if it fails
    too (or the query has vias: their ``stop`` is not known here). ``fallback="ompl"`` then refuses no query without
    vias that ``fallback=None`` solves (``bench_global`` Panda clutter-10 seed 1: one pass fails, the route needs
    12 s of the 5 s asked, the rescue pass solves it); a refusal costs the rescue pass more (UR5 refusals: ~1 s on
    12–22 s)."""
    if len(points) != 2:
        return None
    from .plan import plan  # (plan imports this module)

    try:
        found = plan(robot, scene, points[0], points[-1], duration, clearance, **plan_kwargs)
    except PlanningError:
        return None
    return dataclasses.replace(found, planning_time=time.perf_counter() - t_begin)


def searched_duration(plan: Callable[..., Plan], robot, scene, start, goal, mode, clearance, max_duration,
                      effort_margin, t_begin, kwargs) -> Plan:
    """``plan`` (:func:`cfpath.plan`) with ``duration="min-time"`` or ``"min-energy"`` (see
    :mod:`cfpath.planning.duration`): ``kwargs`` are its other keyword arguments."""
    if mode not in ("min-time", "min-energy"):
        raise InvalidArgument(f'duration must be a number of seconds, "min-time" or "min-energy", got {mode!r}')
    if max_duration is not None:
        max_duration = positive(max_duration, "max_duration", "s")
    elif mode == "min-energy":
        raise InvalidArgument('duration="min-energy" needs max_duration= (the deadline [s])')
    if not 0.0 <= float(effort_margin) < 1.0:
        raise InvalidArgument(f"effort_margin must be in [0, 1), got {effort_margin!r}")
    if kwargs["period"] is not None:
        raise InvalidArgument(f"period is in seconds of a given duration: with duration={mode!r} leave it to the planner")
    q_start, vias, q_goal = end_points(robot, start, goal, kwargs["via"], kwargs["ik_seed"])
    points = np.array([q_start, *vias, q_goal])
    nominal = nonstop_through(robot, points, 1.0) if vias and not kwargs["stop"] else Trajectory.through(points, 1.0)
    if kwargs["via"] is not None:
        kwargs = {**kwargs, "via": np.array(vias)}
    found = timed_plan(lambda T: plan(robot, scene, q_start, q_goal, T, clearance, **kwargs), robot, mode,
                       max_duration, float(effort_margin), nominal, kwargs["certificate_tolerance"],
                       kwargs["tolerance"])
    return dataclasses.replace(found, planning_time=time.perf_counter() - t_begin)

