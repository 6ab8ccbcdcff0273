"""A plan's peak acceleration and jerk against the robot's limits, enforced or not (issue 16).

Which acceleration and jerk limits hold on a plan of a given duration:

* **Given limits are enforced.** arm6's documented ones (:data:`cfpath.dh.ARM6_ACCELERATION`,
  :data:`cfpath.dh.ARM6_JERK`), :meth:`cfpath.Robot.with_limits` (``acceleration=``, ``jerk=``) and a scenario's
  ``[limits]`` are checked by every plan like velocity limits: a plan that may exceed one raises
  :class:`cfpath.PlanningError` (``constraint="acceleration_limit"`` / ``"jerk_limit"``, see
  :mod:`cfpath.planning.limits`).
* **The generic defaults are reported, not enforced.** A robot without given limits carries 5 rad/s² and 50 rad/s³
  (:data:`cfpath.model.limits.DEFAULT_ACCELERATION`, :data:`~cfpath.model.limits.DEFAULT_JERK`): numbers that
  describe no real arm, so refusing plans with them would refuse what the paper's method and the benchmark accept
  (random scenes at 8 s reach 7–19 rad/s² with short cosine windows). A plan that exceeds one says so with a
  :class:`MotionLimitWarning` (joint, peak, default, how to enforce a limit), and :func:`motion_limit_check` gives
  the peaks against the limits of any trajectory (``report.json`` material). ``duration="min-time"`` and
  ``"min-energy"`` and :meth:`cfpath.Plan.retimed` time the path within the defaults too (they need some limit).

The peaks are rigorous upper bounds (sampled maxima on both sides of every via and window edge, plus the next
derivative's bound times half the sample spacing, as in :func:`cfpath.timing.limit_report`). The jerk is reported for
C² trajectories only: the paper's cosine bump jumps in acceleration at its window edges (unbounded jerk), and those
jumps are part of the acceleration peak instead.
"""

from __future__ import annotations

import sys
import warnings
from dataclasses import dataclass
from pathlib import Path
from types import FrameType

import numpy as np

from .robot import Robot
from .timing import _bounds, _grid, acceleration_jumps, derivatives
from .trajectory import Trajectory

__all__ = ["MotionLimitCheck", "MotionLimitWarning", "motion_limit_check", "warn_default_limits"]

#: relative slack before a peak counts as above its limit (round-off)
_SLACK = 1e-9
#: cfpath's own source folder: warnings point at the first caller outside it
_PACKAGE = str(Path(__file__).resolve().parent)


def _caller_level() -> int:
    """The ``stacklevel`` of the first frame outside cfpath (the user's ``cfpath.plan`` call), for
    :func:`warnings.warn` called from :func:`warn_default_limits` (plans nest: min-time, the global route)."""
    level = 2
    frame: FrameType | None = sys._getframe(2)
    while frame is not None and str(Path(frame.f_code.co_filename).resolve()).startswith(_PACKAGE):
        frame = frame.f_back
        level += 1
    return level


class MotionLimitWarning(UserWarning):
    """A plan exceeds a generic default acceleration or jerk limit, which is reported, not enforced."""


@dataclass(frozen=True)
class MotionLimitCheck:
    """Peak acceleration and jerk of a trajectory against the robot's limits.

    Attributes:
        acceleration_peak: Rigorous bound of the peak |q̈| per joint ``(nq,)`` [rad/s² or m/s²] (the acceleration
            jumps of cosine windows included).
        jerk_peak: Rigorous bound of the peak |q⃛| per joint ``(nq,)`` [rad/s³ or m/s³]; ``None`` when a cosine
            window makes the jerk unbounded.
        acceleration_limit: The robot's acceleration limits ``(nq,)``.
        jerk_limit: The robot's jerk limits ``(nq,)``.
        enforced: Whether the acceleration and the jerk limits are enforced on plans of a given duration (given
            limits) or only reported (the generic defaults): :attr:`cfpath.Robot.motion_limits_given`.
    """

    acceleration_peak: np.ndarray
    jerk_peak: np.ndarray | None
    acceleration_limit: np.ndarray
    jerk_limit: np.ndarray
    enforced: tuple[bool, bool]

    def exceeded(self) -> list[tuple[str, int, float, float]]:
        """``(limit, joint index, peak, limit value)`` for each joint whose peak exceeds its limit, acceleration
        first, then jerk."""
        out = []
        for kind, peak, limit in (("acceleration", self.acceleration_peak, self.acceleration_limit),
                                  ("jerk", self.jerk_peak, self.jerk_limit)):
            if peak is None:
                continue
            for j in np.flatnonzero(peak > limit * (1.0 + _SLACK)):
                out.append((kind, int(j), float(peak[j]), float(limit[j])))
        return out

    def as_dict(self, joint_names) -> dict:
        """JSON-ready: per limit, the peaks and limits by joint name, whether the limit is enforced, and the joints
        that exceed it (``jerk`` is ``None`` when unbounded)."""
        names = list(joint_names)
        out: dict = {}
        for i, (kind, peak, limit) in enumerate((("acceleration", self.acceleration_peak, self.acceleration_limit),
                                                 ("jerk", self.jerk_peak, self.jerk_limit))):
            if peak is None:
                out[kind] = None
                continue
            out[kind] = {"peak": dict(zip(names, peak.tolist())), "limit": dict(zip(names, limit.tolist())),
                         "enforced": bool(self.enforced[i]),
                         "exceeded": [names[j] for j in np.flatnonzero(peak > limit * (1.0 + _SLACK))]}
        return out


def motion_limit_check(robot: Robot, trajectory: Trajectory, *, samples: int = 2001) -> MotionLimitCheck:
    """The peak acceleration and jerk of ``trajectory`` against ``robot``'s limits (see the module docstring).

    Args:
        robot: The robot (its limits, and whether they were given).
        trajectory: Any :class:`cfpath.Trajectory` (``plan.trajectory``).
        samples: Uniform samples over the duration (a finer grid gives a tighter allowance between samples).

    Returns:
        The check.
    """
    t = _grid(trajectory, samples)
    h = float(np.diff(t).max())
    _, _, qdd, q3 = derivatives(trajectory, t)
    jerk_bound, snap_bound = _bounds(trajectory)
    smooth = not np.any(acceleration_jumps(trajectory) > 0.0)
    acc = np.minimum(np.abs(qdd).max(axis=0) + jerk_bound * h / 2.0, trajectory.acceleration_bound())
    jerk = np.minimum(np.abs(q3).max(axis=0) + snap_bound * h / 2.0, jerk_bound) if smooth else None
    return MotionLimitCheck(acc, jerk, robot.acceleration_limit, robot.jerk_limit, robot.motion_limits_given)


def warn_default_limits(robot: Robot, trajectory: Trajectory) -> MotionLimitCheck | None:
    """Warn (:class:`MotionLimitWarning`) if ``trajectory`` exceeds a generic default limit of ``robot``.

    The message names the trajectory's numbers only (not which stage of the plan checked it), so that Python's
    default warning filter shows it once when a plan checks the same trajectory twice (its nominal, then the result).

    Cheap when nothing is near a default: the analytic bounds of the whole trajectory first, the sampled peaks
    (:func:`motion_limit_check`) only when a bound exceeds a default. Returns the check when it was computed.
    """
    given_acc, given_jerk = robot.motion_limits_given
    if given_acc and given_jerk:
        return None
    smooth = not np.any(acceleration_jumps(trajectory) > 0.0)
    near = (not given_acc and np.any(trajectory.acceleration_bound() > robot.acceleration_limit)) or (
        not given_jerk and smooth and np.any(_bounds(trajectory)[0] > robot.jerk_limit))
    if not near:
        return None
    check = motion_limit_check(robot, trajectory)
    over = [(kind, j, peak, limit) for kind, j, peak, limit in check.exceeded()
            if not (given_acc if kind == "acceleration" else given_jerk)]
    if over:
        worst: dict[str, tuple[int, float, float]] = {}
        for kind, j, peak, limit in over:
            if kind not in worst or peak / limit > worst[kind][1] / worst[kind][2]:
                worst[kind] = (j, peak, limit)
        parts = []
        for kind, (j, peak, limit) in worst.items():
            unit = robot.unit(j, 2 if kind == "acceleration" else 3)
            parts.append(f"{kind} {peak:.4g} {unit} at {robot.joint_label(j)} (generic default {limit:.4g} {unit})")
        joints = sorted({j for _, j, _, _ in over})
        warnings.warn(
            f"the trajectory reaches {'; '.join(parts)} ({len(joints)} joint(s) above a default): the defaults are reported, "
            "not enforced, on a plan of a given duration; give the arm's limits (robot.with_limits(acceleration=..., "
            "jerk=...) or a scenario's [limits]) to enforce them, or plan with duration=\"min-time\"",
            MotionLimitWarning, stacklevel=_caller_level())
    return check
