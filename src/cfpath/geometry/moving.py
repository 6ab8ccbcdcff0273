"""Obstacles that move along a known motion: the motions (the constraint column that follows one in time is
:class:`~cfpath.geometry.moving_column.MovingColumn`).

An obstacle's ``motion`` (any kind: ``cfpath.Sphere(..., motion=cfpath.Linear(velocity=[0.2, 0, 0]))``) gives its
pose at every time t [s] of the obstacles' clock (the plan's clock unless the plan starts at ``t0``):

* :class:`Linear`: constant linear velocity of the centre and constant angular velocity about the centre (both in
  the base frame): centre ``c + v t``, orientation ``exp([ω]ₓ t) R`` (``c``, ``R``: the obstacle's ``center`` and
  orientation, its pose at t = 0);
* :class:`Waypoints`: the centre interpolated linearly between time-stamped positions, held before the first and
  after the last; the orientation is the obstacle's.

A moving obstacle becomes a :class:`~cfpath.geometry.moving_column.MovingColumn` of the distance model, whose
distances need the sample times (``DistanceModel.fill(qs, out, need, t)``). The certificate adds
:meth:`Motion.speed_bound` (``|v| + |ω| r_max``, ``r_max`` the largest distance of a point of the shape from its centre;
the largest segment speed for waypoints) to the robot's speed bound: the signed distance is 1-Lipschitz in the motion of
both sides, so the bound stays a guarantee over continuous time for the predicted motion.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
import pinocchio as pin

__all__ = ["Linear", "Motion", "Waypoints", "centre_gaps", "drift", "motion_from_table", "placement_at", "shifted"]


def _zeros3() -> np.ndarray:
    """The default of a 3-vector field (the dataclass stores a fresh array; ``__post_init__`` validates it)."""
    return np.zeros(3)


@runtime_checkable
class Motion(Protocol):
    """What an obstacle's motion provides."""

    def placement(self, base: pin.SE3, t: float) -> pin.SE3:
        """The obstacle's pose at time ``t`` [s], given its pose ``base`` at rest (its ``center``, ``rpy``)."""
        ...

    def speed_bound(self, r_max: float) -> float:
        """A bound on the speed of every point of the obstacle [m/s], ``r_max`` [m] the largest distance of a point
        of its shape from its centre."""
        ...

    def shifted(self, base: pin.SE3, t0: float) -> tuple[pin.SE3, Motion]:
        """The pose at rest and the motion that give, at time ``t``, this motion's pose at ``t0 + t``."""
        ...


def _vector3(value, what: str) -> np.ndarray:
    arr = np.array(value, dtype=float)
    if arr.shape != (3,) or not np.isfinite(arr).all():
        raise ValueError(f"{what} must be 3 finite numbers, got {value!r}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class Linear:
    """Constant linear velocity of the centre and constant angular velocity about it (base frame).

    Attributes:
        velocity: ``(3,)`` [m/s].
        angular_velocity: ``(3,)`` [rad/s], about the obstacle's centre.
    """

    velocity: np.ndarray = field(default_factory=_zeros3)
    angular_velocity: np.ndarray = field(default_factory=_zeros3)

    def __post_init__(self) -> None:
        object.__setattr__(self, "velocity", _vector3(self.velocity, "Linear.velocity [m/s]"))
        object.__setattr__(self, "angular_velocity",
                           _vector3(self.angular_velocity, "Linear.angular_velocity [rad/s]"))

    def placement(self, base: pin.SE3, t: float) -> pin.SE3:
        """See :meth:`Motion.placement`."""
        rotation = base.rotation
        if self.angular_velocity.any():
            rotation = pin.exp3(self.angular_velocity * t) @ rotation
        return pin.SE3(rotation, base.translation + self.velocity * t)

    def translations(self, base: pin.SE3, ts: np.ndarray) -> np.ndarray | None:
        """The centre at each time of ``ts`` ``(n,)`` [s] → ``(n, 3)`` [m] if the orientation stays ``base``'s
        (no angular velocity), else None."""
        if self.angular_velocity.any():
            return None
        return base.translation[None, :] + np.multiply.outer(ts, self.velocity)

    def placements(self, base: pin.SE3, ts: np.ndarray) -> list[pin.SE3]:
        """:meth:`placement` at each time of ``ts`` ``(n,)`` [s] (vectorised)."""
        centres = base.translation[None, :] + np.multiply.outer(ts, self.velocity)
        if not self.angular_velocity.any():
            rotation = base.rotation
            return [pin.SE3(rotation, c) for c in centres]
        exp3, rotation, w = pin.exp3, base.rotation, self.angular_velocity
        return [pin.SE3(exp3(w * t) @ rotation, c) for t, c in zip(ts.tolist(), centres)]

    def speed_bound(self, r_max: float) -> float:
        """See :meth:`Motion.speed_bound`: ``|v| + |ω| r_max``."""
        return float(np.linalg.norm(self.velocity) + np.linalg.norm(self.angular_velocity) * r_max)

    def shifted(self, base: pin.SE3, t0: float) -> tuple[pin.SE3, Motion]:
        """See :meth:`Motion.shifted`: the pose at ``t0``, the same velocities."""
        return self.placement(base, t0), self


@dataclass(frozen=True)
class Waypoints:
    """The centre at time-stamped positions, linearly interpolated, held before the first and after the last.

    Attributes:
        times: Strictly increasing times ``(n,)`` [s], n >= 1.
        positions: Centre positions ``(n, 3)`` [m] (base frame); the obstacle's own ``center`` is not used.
    """

    times: np.ndarray
    positions: np.ndarray

    def __post_init__(self) -> None:
        times = np.array(self.times, dtype=float).reshape(-1)
        positions = np.array(self.positions, dtype=float)
        if times.size < 1 or not np.isfinite(times).all() or np.any(np.diff(times) <= 0.0):
            raise ValueError(f"Waypoints.times [s] must be finite and strictly increasing, got {self.times!r}")
        if positions.shape != (times.size, 3) or not np.isfinite(positions).all():
            raise ValueError(f"Waypoints.positions [m] must be finite and shaped ({times.size}, 3) like the times, "
                             f"got shape {positions.shape}")
        for arr in (times, positions):
            arr.setflags(write=False)
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "positions", positions)

    def centre(self, t: float) -> np.ndarray:
        """The centre at time ``t`` [s] → ``(3,)`` [m]."""
        return np.array([np.interp(t, self.times, self.positions[:, i]) for i in range(3)])

    def placement(self, base: pin.SE3, t: float) -> pin.SE3:
        """See :meth:`Motion.placement`."""
        return pin.SE3(base.rotation, self.centre(t))

    def translations(self, base: pin.SE3, ts: np.ndarray) -> np.ndarray:
        """The centre at each time of ``ts`` ``(n,)`` [s] → ``(n, 3)`` [m] (the orientation stays ``base``'s)."""
        return np.stack([np.interp(ts, self.times, self.positions[:, i]) for i in range(3)], axis=1)

    def placements(self, base: pin.SE3, ts: np.ndarray) -> list[pin.SE3]:
        """:meth:`placement` at each time of ``ts`` ``(n,)`` [s] (vectorised)."""
        centres = self.translations(base, ts)
        rotation = base.rotation
        return [pin.SE3(rotation, c) for c in centres]

    def speed_bound(self, r_max: float) -> float:
        """See :meth:`Motion.speed_bound`: the largest segment speed (0 for one waypoint)."""
        if self.times.size < 2:
            return 0.0
        steps = np.linalg.norm(np.diff(self.positions, axis=0), axis=1) / np.diff(self.times)
        return float(steps.max())

    def shifted(self, base: pin.SE3, t0: float) -> tuple[pin.SE3, Motion]:
        """See :meth:`Motion.shifted`: the times moved by ``−t0``."""
        return base, Waypoints(self.times - t0, self.positions)


def motion_from_table(table) -> Motion:
    """A motion from a scenario file's ``[obstacles.motion]`` table: ``velocity`` (and optional
    ``angular_velocity``) for :class:`Linear`, or ``times`` and ``positions`` for :class:`Waypoints`.

    Raises:
        ValueError: Not a table, unknown or missing keys, or values :class:`Linear` / :class:`Waypoints` refuse.
    """
    if not isinstance(table, dict):
        raise ValueError(f"must be a table with velocity [m/s] (and angular_velocity [rad/s]) or times [s] and "
                         f"positions [m], got {table!r}")
    keys = set(table)
    if keys & {"times", "positions"}:
        if keys != {"times", "positions"}:
            raise ValueError(f"waypoints need exactly the keys times and positions, got {', '.join(sorted(keys))}")
        return Waypoints(table["times"], table["positions"])
    unknown = keys - {"velocity", "angular_velocity"}
    if unknown or not keys:
        raise ValueError(f"unknown keys {', '.join(sorted(unknown))}; a linear motion has velocity and "
                         f"angular_velocity" if unknown else "empty: give velocity (and angular_velocity)")
    return Linear(table.get("velocity", (0.0, 0.0, 0.0)), table.get("angular_velocity", (0.0, 0.0, 0.0)))


def placement_at(obstacle, t: float) -> pin.SE3:
    """The pose of ``obstacle`` at time ``t`` [s] (its fixed pose if it has no motion)."""
    motion = getattr(obstacle, "motion", None)
    base = obstacle.placement()
    return base if motion is None else motion.placement(base, float(t))


def shifted(obstacle, t0: float):
    """The same obstacle on a clock started at ``t0`` [s]: its pose at time t is ``obstacle``'s at ``t0 + t``
    (the obstacle itself if it does not move or ``t0 == 0``)."""
    motion = getattr(obstacle, "motion", None)
    if motion is None or t0 == 0.0:
        return obstacle
    pose, moved = motion.shifted(obstacle.placement(), float(t0))
    changes: dict = {"center": np.array(pose.translation), "motion": moved}
    if "rpy" in obstacle.__dict__:
        changes["rpy"] = np.array(pin.rpy.matrixToRpy(pose.rotation))
    # (a kind without rpy, a sphere, looks the same turned)
    return dataclasses.replace(obstacle, **changes)


def _translating(motion) -> bool:
    """Whether ``motion`` only translates its obstacle (no motion, waypoints, or linear without rotation)."""
    return motion is None or isinstance(motion, Waypoints) or (isinstance(motion, Linear)
                                                                and not motion.angular_velocity.any())


def _same_body(a, b) -> bool:
    """Whether obstacles ``a`` and ``b`` are the same body (kind, name, every field but the centre and the motion,
    the orientation included, bitwise)."""
    if type(a) is not type(b):
        return False
    for f in dataclasses.fields(a):
        if f.name in ("center", "motion") or not f.compare:
            continue
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            if not np.array_equal(x, y):
                return False
        elif x != y:
            return False
    return True


def drift(a, b, t_start: float, t_end: float) -> float:
    """A bound on how far any point of obstacle ``b`` is from the same point of obstacle ``a`` at any time of
    ``[t_start, t_end]`` [s] (both on the same clock) [m]; ``inf`` when the bound is not known: different bodies
    (kind, name, shape, orientation) or a motion that turns.

    Both bodies then keep one orientation and their centres move piecewise linearly in time (:class:`Linear`
    without rotation, :class:`Waypoints`, or no motion), so their difference is piecewise linear: its largest norm
    is at ``t_start``, ``t_end`` or a waypoint time between them. The signed distance to a body is 1-Lipschitz in
    its translation, so a distance certified against ``a`` over the interval holds for ``b`` less this bound.
    """
    if a is b:
        return 0.0
    if not (_translating(a.motion) and _translating(b.motion) and _same_body(a, b)):
        return math.inf
    times = [float(t_start), float(t_end)]
    for ob in (a, b):
        if isinstance(ob.motion, Waypoints):
            inside = ob.motion.times[(ob.motion.times > t_start) & (ob.motion.times < t_end)]
            times.extend(inside.tolist())
    ts = np.array(times)
    centres = []
    for ob in (a, b):
        base = ob.placement()
        centres.append(np.broadcast_to(base.translation, (len(ts), 3)) if ob.motion is None
                       else ob.motion.translations(base, ts))
    gap = float(np.linalg.norm(centres[1] - centres[0], axis=1).max())
    # the centres' rounding (a few ulps of coordinates within 1 km) is far below this
    return gap + 1e-12 * (1.0 + gap)


def centre_gaps(a, b, ts: np.ndarray) -> np.ndarray | None:
    """How far the centre of obstacle ``b`` is from that of ``a`` at each time of ``ts`` ``(n,)`` [s] (both on the
    same clock) → ``(n,)`` [m], plus a rounding allowance, when both are the same body (as :func:`drift`) and each
    stands still or moves at constant velocity without turning: then the gap is the norm of an affine function of
    time, convex, so on any interval between two of the times it is at most the larger of its two ends. None
    otherwise (another body, a turning motion, or waypoints, whose kinks between the times the gaps would miss)."""
    if not all(ob.motion is None or (isinstance(ob.motion, Linear) and not ob.motion.angular_velocity.any())
               for ob in (a, b)) or not _same_body(a, b):
        return None
    ts = np.asarray(ts, dtype=float)
    centres = []
    for ob in (a, b):
        base = ob.placement()
        centres.append(np.broadcast_to(base.translation, (len(ts), 3)) if ob.motion is None
                       else ob.motion.translations(base, ts))
    gap = np.linalg.norm(centres[1] - centres[0], axis=1)
    return gap + 1e-12 * (1.0 + gap)  # (as in drift)
