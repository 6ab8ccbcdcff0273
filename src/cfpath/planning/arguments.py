"""The argument checks of :func:`cfpath.plan`: types, numbers, the end points (inverse kinematics for a pose goal),
a moving start state, and the end points' clearance."""

from __future__ import annotations

import numpy as np

from .._validate import MIN_STEP, positive
from ..errors import ArgumentTypeError, InvalidArgument, PlanningError
from ..geometry.scene import Scene
from ..model import Robot
from ..model.ik import goal_configuration

__all__ = ["check_clear", "check_types", "checked_arguments", "end_points", "start_state"]


def check_types(robot, scene) -> None:
    """Raise ArgumentTypeError unless ``robot`` is a :class:`cfpath.Robot` and ``scene`` a :class:`cfpath.Scene`."""
    if not isinstance(robot, Robot):
        raise ArgumentTypeError(f"robot must be a cfpath.Robot (cfpath.load_robot), got {type(robot).__name__}")
    if not isinstance(scene, Scene):
        raise ArgumentTypeError(f"scene must be a cfpath.Scene (cfpath.Scene([obstacles...])), got "
                                f"{type(scene).__name__}")


def checked_arguments(duration, clearance, tolerance, certificate_tolerance, window_scale, period, amplitude,
                       bump_kind) -> tuple[float, float, float, float, float, float | None]:
    """The numbers of :func:`cfpath.plan`, checked (ValueError naming the argument otherwise)."""
    duration = positive(duration, "duration", "s")
    clearance = positive(clearance, "clearance", "m", allow_zero=True)
    tolerance = positive(tolerance, "tolerance", "m")
    certificate_tolerance = positive(certificate_tolerance, "certificate_tolerance", "m")
    if certificate_tolerance >= 0.5 * tolerance:
        raise InvalidArgument(
            f"tolerance must exceed twice certificate_tolerance: got tolerance = {tolerance} m and "
            f"certificate_tolerance = {certificate_tolerance} m (lower the latter, default 2.5e-4 m)"
        )
    window_scale = positive(window_scale, "window_scale")
    if period is not None:
        period = positive(period, "period", "s", minimum=MIN_STEP)
        if period > duration:
            raise InvalidArgument(f"period T' = {period} s is longer than the duration {duration} s")
    if amplitude is not None:
        amp = np.asarray(amplitude, dtype=float)
        if amp.ndim > 1 or not np.isfinite(amp).all():
            raise InvalidArgument(f"amplitude must be a finite scalar A or a vector of finite numbers [rad], got {amplitude!r}")
    if bump_kind not in ("cosine", "smooth"):
        raise InvalidArgument(f"bump_kind must be 'cosine' or 'smooth', got {bump_kind!r}")
    return duration, clearance, tolerance, certificate_tolerance, window_scale, period


def end_points(robot: Robot, start, goal, via, ik_seed: int) -> tuple[np.ndarray, list[np.ndarray], np.ndarray]:
    """Start, vias and goal configurations [rad], checked (a 4×4 pose goal solved by inverse kinematics)."""
    q_start = robot.check_configuration(start, "start")
    q_goal = goal_configuration(robot, goal, q_start, seed=ik_seed)  # a configuration, 4×4 pose or ToolGoal
    vias = [] if via is None else [robot.check_configuration(v, f"via[{k}]") for k, v in enumerate(np.atleast_2d(via))]
    return q_start, vias, q_goal


def start_state(robot: Robot, start, start_state, via) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The start configuration, velocity and acceleration of ``start_state``, checked."""
    try:
        q, qd, qdd = start_state
    except (TypeError, ValueError):
        raise ValueError("start_state must be a tuple (q, qd, qdd) of three (nq,) arrays") from None
    if via is not None:
        raise ValueError("via is not supported with start_state (the nominal is one segment from the state)")
    q = robot.check_configuration(q, "start_state[0]")
    arrays = []
    for k, (value, unit) in enumerate(((qd, "rad/s"), (qdd, "rad/s²")), start=1):
        arr = np.asarray(value, dtype=float)
        if arr.shape != q.shape or not np.isfinite(arr).all():
            raise ValueError(f"start_state[{k}] must be {q.size} finite numbers [{unit}], got {value!r}")
        arrays.append(arr)
    if start is not None and not np.array_equal(np.asarray(start, dtype=float), q):
        raise ValueError("start differs from start_state[0]: give one of them (start=None with start_state)")
    return q, arrays[0], arrays[1]


def check_clear(checker, names: tuple[str, ...], labelled, clearance: float, distances: np.ndarray) -> None:
    """Raise PlanningError if a labelled configuration is closer than the clearance to an obstacle (``distances``:
    each configuration's row of :func:`end_distances`)."""
    for (label, q), d in zip(labelled, distances):
        if d.size and d.min() < clearance:
            o = int(np.argmin(d))
            link = checker.column_closest(q, o, gradient=False).link
            raise PlanningError(
                f"{label} is {d[o]:.4g} m from obstacle {names[o]!r} (link {link!r}), closer than the clearance "
                f"{clearance:.4g} m by {clearance - d[o]:.3g} m",
                constraint="clearance",
                obstacle=names[o],
                amount=float(clearance - d[o]),
                link=link,
            )
