"""Time-optimal retiming of a planned path with TOPP-RA (issue 16, item 5).

The path is kept exactly: the retimed trajectory is ``q(t) = p(θ(t))`` where ``p`` is the planned trajectory and
``θ`` a monotone time warp: TOPP-RA parametrises the path's joint-space arc length ℓ (constant ℓ̈ between its grid
points) and θ(ℓ) inverts the arc length of ``p``. It visits the same configurations in the same order, so the planned
clearance and its certificate hold unchanged among still obstacles (the certificate bounds the distance over the
configurations of the path; among moving obstacles it does not, and :meth:`cfpath.Plan.retimed` refuses them). TOPP-RA enforces the velocity, acceleration and torque limits at its grid points; between them, and in jerk,
nothing is promised (its acceleration jumps between grid intervals): :func:`cfpath.trajectory.timing.limit_report` on
dense samples says by how much. Compare with :func:`cfpath.trajectory.timing.min_time` (uniform scaling, C² when the
plan is).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import InvalidArgument
from ..model import Robot
from .timing import JointLimits
from .trajectory import Trajectory, sample_times

__all__ = ["Retimed", "retime"]


_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(5)


class _ArcLength:
    """Joint-space arc length ``ℓ(θ) = ∫₀^θ |q̇(t)| dt`` of a trajectory and its inverse θ(ℓ) [rad, s].

    The arc length is the path parameter TOPP-RA needs: the trajectory's own time is singular where the arm rests
    (q̇ = 0 at start, goal and stopping vias), the arc length is not (its tangent has unit norm). Cumulative
    5-point Gauss–Legendre quadrature on a fine grid, inverted by a safeguarded Newton iteration inside the bracketing
    grid interval (the configurations are always the trajectory's own: only the timing is numerical).
    """

    def __init__(self, trajectory: Trajectory, intervals: int = 4000) -> None:
        self.trajectory = trajectory
        T = trajectory.duration
        edges = [*trajectory.times, *(e for w in trajectory.windows for e in (w.t_start, w.t_end))]
        theta = np.unique(np.clip(np.concatenate([np.linspace(0.0, T, intervals + 1), edges]), 0.0, T))
        self.theta = theta
        self.L = np.concatenate([[0.0], np.cumsum(self._integral(theta[:-1], theta[1:]))])
        self.length = float(self.L[-1])

    def _integral(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """∫_a^b |q̇| dt for each pair (a, b) (each inside one grid interval: 5-point Gauss–Legendre)."""
        mid, half = 0.5 * (a + b), 0.5 * (b - a)
        nodes = (mid[:, None] + half[:, None] * _GL_NODES[None, :]).ravel()
        speed = np.linalg.norm(self.trajectory.positions_velocities(nodes)[1], axis=1).reshape(len(a), -1)
        return half * (speed @ _GL_WEIGHTS)

    def inverse(self, ell: np.ndarray) -> np.ndarray:
        """θ(ℓ) for each arc length of ``ell`` [rad] (clipped to [0, length])."""
        ell = np.clip(np.asarray(ell, dtype=float), 0.0, self.length)
        k = np.clip(np.searchsorted(self.L, ell, side="right") - 1, 0, len(self.L) - 2)
        lo, hi = self.theta[k].copy(), self.theta[k + 1].copy()
        base = self.L[k]
        span = self.L[k + 1] - base
        x = np.where(span > 0.0, lo + (hi - lo) * (ell - base) / np.where(span > 0.0, span, 1.0), lo)
        for _ in range(30):
            f = base + self._integral(self.theta[k], x) - ell
            lo, hi = np.where(f < 0.0, x, lo), np.where(f > 0.0, x, hi)
            speed = np.linalg.norm(self.trajectory.positions_velocities(x)[1], axis=1)
            with np.errstate(divide="ignore", invalid="ignore"):
                newton = x - f / speed
            bad = ~np.isfinite(newton) | (newton <= lo) | (newton >= hi)
            x_new = np.where(bad, 0.5 * (lo + hi), newton)
            if np.all(np.abs(x_new - x) <= 1e-13 * max(1.0, self.trajectory.duration)):
                x = x_new
                break
            x = x_new
        return x

    def derivatives(self, theta: np.ndarray, order: int) -> np.ndarray:
        """dⁿq/dℓⁿ (n = 0, 1, 2) at the trajectory times ``theta``, each ``(len(theta), nq)``.

        ``dq/dℓ = q̇ / |q̇|`` (the unit tangent) and ``d²q/dℓ² = (q̈ − (u·q̈) u) / |q̇|²``; at an exact rest
        point the limit is taken from a time 1e-6 T inside the path.
        """
        q, qd, qdd = self.trajectory(theta)
        if order == 0:
            return q
        speed = np.linalg.norm(qd, axis=1)
        rest = speed < 1e-9 * max(1.0, float(np.abs(self.trajectory.waypoints).max()))
        if rest.any():
            T = self.trajectory.duration
            nudged = np.clip(theta[rest], 1e-6 * T, T * (1.0 - 1e-6))
            inward = np.where(theta[rest] < 0.5 * T, nudged, T - 1e-6 * T)
            _, qd[rest], qdd[rest] = self.trajectory(inward)
            speed = np.linalg.norm(qd, axis=1)
        u = qd / speed[:, None]
        if order == 1:
            return u
        return (qdd - (u * qdd).sum(axis=1)[:, None] * u) / (speed * speed)[:, None]


@dataclass(frozen=True)
class Retimed:
    """A path re-parametrised in time: ``q(t) = path(θ(ℓ(t)))``, with ℓ the joint-space arc length.

    Attributes:
        path: The planned trajectory.
        s: Arc length at the TOPP-RA grid points ``(N + 1,)`` [rad].
        sd: Path speed dℓ/dt at the grid points ``(N + 1,)`` [rad/s].
        t: Time at the grid points ``(N + 1,)`` [s].
    """

    path: Trajectory
    s: np.ndarray
    sd: np.ndarray
    t: np.ndarray

    def __post_init__(self) -> None:
        for name in ("s", "sd", "t"):
            arr = np.array(getattr(self, name), dtype=float)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if np.any(np.diff(self.t) <= 0.0) or np.any(np.diff(self.s) <= 0.0) or np.any(self.sd < 0.0):
            raise InvalidArgument("a time warp needs increasing s and t and a non-negative path speed")
        object.__setattr__(self, "_arc", _ArcLength(self.path))

    @property
    def nq(self) -> int:
        """Number of joints."""
        return self.path.nq

    @property
    def duration(self) -> float:
        """Total duration [s]."""
        return float(self.t[-1])

    @property
    def start(self) -> np.ndarray:
        """Initial configuration [rad]."""
        return self.path.start

    @property
    def goal(self) -> np.ndarray:
        """Final configuration [rad]."""
        return self.path.goal

    def warp(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(ℓ, ℓ̇, ℓ̈)`` at the times ``t`` ``(n,)`` [s] (clamped: at rest outside the trajectory)."""
        t = np.asarray(t, dtype=float)
        i = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.t) - 2)
        u = (self.sd[1:] ** 2 - self.sd[:-1] ** 2) / (2.0 * np.diff(self.s))  # ℓ̈ on each grid interval
        tau = np.clip(t, 0.0, self.duration) - self.t[i]
        s = np.minimum(self.s[i] + self.sd[i] * tau + 0.5 * u[i] * tau * tau, self.s[-1])
        inside = (t >= 0.0) & (t <= self.duration)
        return s, np.where(inside, self.sd[i] + u[i] * tau, 0.0), np.where(inside, u[i], 0.0)

    def times_on_path(self, t) -> np.ndarray:
        """The planned trajectory's time θ at which the retimed motion is at each time of ``t`` [s]."""
        return self._arc.inverse(self.warp(np.atleast_1d(np.asarray(t, dtype=float)))[0])  # type: ignore[attr-defined]

    def __call__(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, velocities and accelerations ``(len(t), nq)`` at times ``t`` [s] (``(nq,)`` for a scalar)."""
        t_arr = np.asarray(t, dtype=float)
        tt = np.atleast_1d(t_arr)
        arc: _ArcLength = self._arc  # type: ignore[attr-defined]
        ell, ld, ldd = self.warp(tt)
        theta = arc.inverse(ell)
        q = arc.derivatives(theta, 0)
        tangent, curvature = arc.derivatives(theta, 1), arc.derivatives(theta, 2)
        qd = tangent * ld[:, None]
        qdd = curvature * (ld * ld)[:, None] + tangent * ldd[:, None]
        if t_arr.ndim == 0:
            return q[0], qd[0], qdd[0]
        return q, qd, qdd

    def positions_velocities(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(q, qd)`` at the times ``t`` [s]."""
        q, qd, _ = self(np.asarray(t, dtype=float))
        return q, qd

    def sample(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(t, q, qd, qdd)`` on the grid ``0, dt, 2dt, …`` up to and including the duration."""
        t = sample_times(self.duration, dt)
        return (t, *self(t))


def retime(robot: Robot, trajectory: Trajectory, limits: JointLimits, *, gridpoints: int = 401,
           effort: bool = True) -> Retimed:
    """The time-optimal parametrisation of ``trajectory``'s path under velocity, acceleration and (optionally)
    torque limits, by TOPP-RA on the path's joint-space arc length, starting and ending at rest.

    Args:
        robot: The robot (its model gives the torques through RNEA).
        trajectory: The planned path (any timing: only its configurations matter).
        limits: Velocity, acceleration and effort limits (jerk is not a TOPP-RA constraint).
        gridpoints: TOPP-RA grid points along the path.
        effort: Include the torque limits.

    Raises:
        ValueError: TOPP-RA finds no parametrisation (e.g. gravity alone exceeds an effort limit on the path), or
            the path does not move.
    """
    import toppra
    import toppra.algorithm
    import toppra.constraint

    arc = _ArcLength(trajectory)
    if not arc.length > 0.0:
        raise InvalidArgument("the path does not move: there is nothing to retime")
    grid = np.linspace(0.0, arc.length, gridpoints)
    path = _Path(arc)
    constraints = [
        toppra.constraint.JointVelocityConstraint(np.stack([-limits.velocity, limits.velocity], axis=1)),
        toppra.constraint.JointAccelerationConstraint(np.stack([-limits.acceleration, limits.acceleration], axis=1)),
    ]
    if effort:
        model, data = robot.model, robot.model.createData()

        def inverse_dynamics(q, v, a):
            return pin.rnea(model, data, np.asarray(q, float), np.asarray(v, float), np.asarray(a, float))

        tau = np.stack([-limits.effort, limits.effort], axis=1)
        constraints.append(toppra.constraint.JointTorqueConstraint(inverse_dynamics, tau, np.zeros(robot.nq)))
    algorithm = toppra.algorithm.TOPPRA(constraints, path, gridpoints=grid, parametrizer="ParametrizeConstAccel")
    _, sd, _ = algorithm.compute_parameterization(0.0, 0.0)
    if sd is None or not np.all(np.isfinite(sd)):
        raise InvalidArgument("TOPP-RA found no time parametrisation of this path within the limits")
    sd = np.maximum(np.asarray(sd, dtype=float), 0.0)
    mean = sd[:-1] + sd[1:]
    if np.any(mean <= 0.0):
        raise InvalidArgument("TOPP-RA's parametrisation stops inside the path (zero speed on a grid interval)")
    t = np.concatenate([[0.0], np.cumsum(2.0 * np.diff(grid) / mean)])
    return Retimed(trajectory, grid, sd, t)


class _Path:
    """The planned trajectory as TOPP-RA's geometric path, parametrised by its joint-space arc length."""

    def __init__(self, arc: _ArcLength) -> None:
        self.arc = arc

    def __call__(self, path_positions, order: int = 0) -> np.ndarray:
        ell = np.atleast_1d(np.asarray(path_positions, dtype=float))
        value = self.arc.derivatives(self.arc.inverse(ell), order)
        return value[0] if np.ndim(path_positions) == 0 else value

    @property
    def dof(self) -> int:
        return self.arc.trajectory.nq

    @property
    def path_interval(self) -> np.ndarray:
        return np.array([0.0, self.arc.length])

    @property
    def waypoints(self):
        return None

    def eval(self, s):
        return self(s, 0)

    def evald(self, s):
        return self(s, 1)

    def evaldd(self, s):
        return self(s, 2)
