"""A plan's peak acceleration and jerk against the robot's limits (issue 16).

Which acceleration and jerk limits hold on a plan of a given duration:

* **Every plan keeps them, like velocity limits.** arm6's documented ones (:data:`cfpath.model.dh.ARM6_ACCELERATION`,
  :data:`cfpath.model.dh.ARM6_JERK`), :meth:`cfpath.Robot.with_limits` (``acceleration=``, ``jerk=``), a scenario's
  ``[limits]``, and the generic defaults of a robot without given ones (5 rad/s² and 50 rad/s³,
  :data:`cfpath.model.limits.DEFAULT_ACCELERATION`, :data:`~cfpath.model.limits.DEFAULT_JERK`). The window solver
  only returns amplitudes within them (:func:`cfpath.planning.window.amplitude_box`), and a plan that may exceed one
  raises :class:`cfpath.PlanningError` (``constraint="acceleration_limit"`` / ``"jerk_limit"``, the joint, its peak
  and the limit; see :mod:`cfpath.planning.limits`).
* **Why the defaults too.** Measured on the benchmark's random scenes (8 s, seeds 0–59 and 1000–1059 of arm6, UR5
  and Panda, cosine windows): the code before this check returned 25 of 119 UR5 plans and 13 of 120 Panda plans above
  the defaults (up to 6× on short windows); with the limits in the amplitude box none of the 360 scenes is refused
  and every plan keeps them (the box sends the amplitude to other joints, or the longer layouts take over); with
  the smooth bump (jerk limit too, seeds 0–59) 20 of 60 UR5 and 12 of 60 Panda plans were above them, none is
  refused now. The price is paid by the scenes that were above: distance queries +19–32 % (UR5), +3–9 % (Panda),
  ±0 (arm6) over all their random scenes (cosine; +25 % with the smooth bump on UR5 and Panda).
  :data:`ENFORCE_DEFAULTS` ``= False`` restores reporting only: a plan above a default then warns
  (:class:`MotionLimitWarning`, once per robot and limit kind). ``duration="min-time"`` and ``"min-energy"`` and
  :meth:`cfpath.Plan.retimed` time the path within the same limits.

:func:`motion_limit_check` gives the peaks against the limits of any trajectory (``plan.limit_check``, report.json
``motion_limits``): exact for polynomial segments without windows (:func:`cfpath.trajectory._motion.nominal_peaks`),
else rigorous upper bounds (sampled maxima on both sides of every via and window edge, plus the next-but-one
derivative's bound times ``h² / 8``, :func:`cfpath.trajectory._motion.sampled_motion_peaks`). The jerk is reported for
C² trajectories only: the paper's cosine bump jumps in acceleration at its window edges (unbounded jerk), and those
jumps are part of the acceleration peak instead.
"""

from __future__ import annotations

import math
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path
from types import FrameType

import numpy as np

from ..model import Robot
from ._motion import nominal_peaks, sampled_motion_peaks
from .timing import _bounds, is_c2
from .trajectory import Trajectory

__all__ = ["ENFORCE_DEFAULTS", "MotionLimitCheck", "MotionLimitWarning", "enforced", "motion_limit_check",
           "warn_default_limits"]

#: Whether the generic default acceleration and jerk limits are enforced on plans of a given duration like given
#: limits (see the module docstring).
ENFORCE_DEFAULTS = True

#: relative slack before a peak counts as above its limit (round-off)
_SLACK = 1e-9
#: cfpath's own source folder: warnings point at the first caller outside it
_PACKAGE = str(Path(__file__).resolve().parents[1])


def _caller_level() -> int:
    """The ``stacklevel`` of the first frame outside cfpath (the user's ``cfpath.plan`` call), for
    :func:`warnings.warn` called from :func:`warn_default_limits` (plans nest: min-time, the global route)."""
    level = 2
    frame: FrameType | None = sys._getframe(2)
    while frame is not None and str(Path(frame.f_code.co_filename).resolve()).startswith(_PACKAGE):
        frame = frame.f_back
        level += 1
    return level


def enforced(robot: Robot) -> tuple[bool, bool]:
    """Whether ``robot``'s acceleration and jerk limits are enforced on plans of a given duration: given limits
    always, the generic defaults where :data:`ENFORCE_DEFAULTS` says so."""
    given_acc, given_jerk = robot.motion_limits_given
    return given_acc or ENFORCE_DEFAULTS, given_jerk or ENFORCE_DEFAULTS


class MotionLimitWarning(UserWarning):
    """A plan exceeds a generic default acceleration or jerk limit that is reported, not enforced
    (:data:`ENFORCE_DEFAULTS` off).

    The message is the same for every plan of one robot and limit kind, so that Python's warning filter shows it
    once per call site (not once per plan of a loop); the numbers of the plan that raised it are attributes.

    Attributes:
        robot: The robot's name.
        kind: ``"acceleration"`` or ``"jerk"``.
        joint: The joint name with the largest ratio of peak to default.
        peak: Its peak [rad/s² or rad/s³; m/s², m/s³ for prismatic joints].
        limit: Its generic default.
        joints: Every joint above its default.
    """

    def __init__(self, message: str, robot: str = "", kind: str = "", joint: str = "", peak: float = math.nan,
                 limit: float = math.nan, joints: tuple[str, ...] = ()) -> None:
        super().__init__(message)
        self.robot, self.kind, self.joint, self.peak, self.limit, self.joints = robot, kind, joint, peak, limit, joints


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
        enforced: Whether the acceleration and the jerk limits are enforced on plans of a given duration
            (:func:`enforced`: given limits always, the generic defaults where :data:`ENFORCE_DEFAULTS` says so).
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
    smooth = is_c2(trajectory)
    jerk_bound, _ = _bounds(trajectory)
    if not trajectory.windows:
        acc, jerk = nominal_peaks(trajectory)  # exact
    else:
        acc, jerk = sampled_motion_peaks(trajectory, samples)
        acc = np.minimum(acc, trajectory.acceleration_bound())
        jerk = np.minimum(jerk, jerk_bound)
    return MotionLimitCheck(acc, jerk if smooth else None, robot.acceleration_limit, robot.jerk_limit, enforced(robot))


def warn_default_limits(robot: Robot, trajectory: Trajectory) -> MotionLimitCheck | None:
    """Warn (:class:`MotionLimitWarning`) if ``trajectory`` exceeds a generic default limit of ``robot``.

    One warning per limit kind exceeded, whose message names the robot and the kind only (the numbers are the
    warning's attributes), so that Python's default warning filter shows it once per call site, not once per plan of
    a loop; the filter is the only state, and it never changes a plan.

    Cheap when nothing is near a default: the analytic bounds of the whole trajectory first, the sampled peaks
    (:func:`motion_limit_check`) only when a bound exceeds a default. Returns the check when it was computed.
    """
    given_acc, given_jerk = robot.motion_limits_given
    if given_acc and given_jerk:
        return None
    smooth = is_c2(trajectory)
    near = (not given_acc and np.any(trajectory.acceleration_bound() > robot.acceleration_limit)) or (
        not given_jerk and smooth and np.any(_bounds(trajectory)[0] > robot.jerk_limit))
    if not near:
        return None
    check = motion_limit_check(robot, trajectory)
    over = [(kind, j, peak, limit) for kind, j, peak, limit in check.exceeded()
            if not (given_acc if kind == "acceleration" else given_jerk)]
    for kind in ("acceleration", "jerk"):
        mine = [(j, peak, limit) for k, j, peak, limit in over if k == kind]
        if not mine:
            continue
        j, peak, limit = max(mine, key=lambda row: row[1] / row[2])
        unit = robot.unit(j, 2 if kind == "acceleration" else 3)
        warnings.warn(MotionLimitWarning(
            f"plans of {robot.name!r} exceed its generic default {kind} limit ({limit:.4g} {unit}), which is reported, "
            "not enforced, on a plan of a given duration (the warning's peak, joint and limit attributes and "
            "plan.limit_check give the numbers); give the arm's limits (robot.with_limits(acceleration=..., "
            "jerk=...) or a scenario's [limits]) to enforce them, or plan with duration=\"min-time\"",
            robot.name, kind, robot.joint_names[j], peak, limit, tuple(robot.joint_names[i] for i, _, _ in mine)),
            stacklevel=_caller_level())
    return check
