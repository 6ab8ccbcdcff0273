"""Timing a planned path: uniform time scaling, joint limits against the scale, shortest and least-energy durations.

A uniform time scaling ``q_k(t) = q(k t)`` with ``k = T / T_new`` keeps the geometric path (the same configurations in
the same order), so the clearance of a path carries over to every duration; only the derivatives change:
``q̇ → k q̇``, ``q̈ → k² q̈``, ``q⃛ → k³ q⃛`` and the inverse-dynamics torque
``τ = D q̈ + C(q, q̇) q̇ + G → k² (D q̈ + C q̇) + G`` (both D q̈ and C q̇ are quadratic in the time derivatives).
Each limit therefore bounds ``k`` from above, and the shortest admissible duration is ``T / min(k_max)``
(:func:`min_time`). The energy of the computed-torque reference, ``∫ Σ |τ_j q̇_j| dt``, becomes
``∫ Σ |k² h_j + g_j| |q'_j| dt`` over the original time (h = D q̈ + C q̇ and q' on the original path, g = G):
:func:`energy` evaluates it for any k without new dynamics calls, and :func:`min_energy` minimises it over
the durations between the shortest one and a deadline.

Jerk of the paper's cosine bump: its acceleration jumps by ``4π² |a| / T'²`` at the window edges (unbounded jerk), so
a jerk limit applies only to C² trajectories (quintic segments, the smooth bump); with the cosine bump the jumps are
reported against the acceleration limit instead (:class:`LimitReport`).

Units: s, rad, rad/s, rad/s², rad/s³, N·m, J (prismatic joints: m, m/s, m/s², m/s³, N).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import pinocchio as pin

from ..errors import InvalidArgument
from ..model import Robot
from .trajectory import Trajectory, Window

__all__ = [
    "JointLimits",
    "Limit",
    "LimitReport",
    "derivatives",
    "energy",
    "is_c2",
    "limit_report",
    "min_energy",
    "min_time",
    "scaled",
]

Limit = Literal["velocity", "acceleration", "jerk", "effort"]

#: Largest |P'''(τ)| and |P''''(τ)| of the quintic P (at τ = 0 and 1).
_QUINTIC_MAX_JERK, _QUINTIC_MAX_SNAP = 60.0, 360.0
#: Largest |b'''(s)| and |b''''(s)| of each bump (cosine: 8π³ and 16π⁴; smooth: 768 and 9216, at the edges).
_BUMP_MAX_JERK = {"cosine": 8.0 * math.pi**3, "smooth": 768.0}
_BUMP_MAX_SNAP = {"cosine": 16.0 * math.pi**4, "smooth": 9216.0}


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits ``(nq,)``; ``inf`` where a limit is not given.

    Attributes:
        velocity: |q̇| bound [rad/s].
        acceleration: |q̈| bound [rad/s²].
        jerk: |q⃛| bound [rad/s³] (checked on C² trajectories only, see the module docstring).
        effort: |τ| bound [N·m].
    """

    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    effort: np.ndarray

    def __post_init__(self) -> None:
        shapes = set()
        for name in ("velocity", "acceleration", "jerk", "effort"):
            arr = np.array(getattr(self, name), dtype=float)
            if arr.ndim != 1 or np.isnan(arr).any() or (arr <= 0.0).any():
                raise InvalidArgument(f"JointLimits.{name} must be a 1-D vector of numbers > 0 (inf: no limit), got {arr!r}")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
            shapes.add(arr.shape)
        if len(shapes) != 1:
            raise InvalidArgument(f"JointLimits vectors must all have one length, got shapes {sorted(shapes)}")

    @classmethod
    def of(cls, robot: Robot, acceleration=5.0, jerk=50.0) -> JointLimits:
        """The robot's velocity and effort limits with the given acceleration [rad/s²] and jerk [rad/s³] limits
        (scalars are broadcast; the defaults are the generic 5 rad/s² and 50 rad/s³)."""
        nq = robot.nq
        return cls(robot.velocity_limit, np.broadcast_to(np.asarray(acceleration, float), (nq,)),
                   np.broadcast_to(np.asarray(jerk, float), (nq,)), robot.effort_limit)


def scaled(trajectory: Trajectory, duration: float) -> Trajectory:
    """The same path in ``duration`` [s]: every via time, window start and window period scaled alike."""
    if not (math.isfinite(duration) and duration > 0.0):
        raise InvalidArgument(f"duration must be a finite number > 0 s, got {duration!r}")
    c = float(duration) / trajectory.duration
    windows = [Window(w.t_start * c, w.period * c, w.amplitude, w.bump, w.obstacles) for w in trajectory.windows]
    v = None if trajectory.velocities is None else trajectory.velocities / c
    a = None if trajectory.accelerations is None else trajectory.accelerations / (c * c)
    return Trajectory(trajectory.waypoints, trajectory.times * c, tuple(windows), v, a)


def derivatives(trajectory: Trajectory, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(q, q̇, q̈, q⃛)`` at the times ``t`` ``(n,)`` [s], each ``(n, nq)``; the jerk analytically (inside each
    window; at a cosine window's edges the acceleration jumps, see :func:`acceleration_jumps`)."""
    t = np.asarray(t, dtype=float)
    q, qd, qdd = trajectory(t)
    times = trajectory.times
    k = trajectory.segment_index(t)
    T = (times[1:] - times[:-1])[k]
    tau = np.clip((t - times[k]) / T, 0.0, 1.0)
    jerk_p = 60.0 * (1.0 - 6.0 * tau + 6.0 * tau * tau)
    jerk_p[(t < 0.0) | (t > trajectory.duration)] = 0.0
    jerk = (jerk_p / T**3)[:, None] * (trajectory.waypoints[1:] - trajectory.waypoints[:-1])[k]
    if not trajectory.stops:  # the boundary-state Hermite terms (see cfpath.trajectory.hermite)
        h3 = np.array([-36.0 + tau * (192.0 - 180.0 * tau), 0.5 * (-18.0 + tau * (72.0 - 60.0 * tau)),
                       -24.0 + tau * (168.0 - 180.0 * tau), 0.5 * (6.0 + tau * (-48.0 + 60.0 * tau))])
        h3[:, (t < 0.0) | (t > trajectory.duration)] = 0.0
        c = trajectory.boundary_terms[k]
        jerk += np.einsum("in,nij->nj", h3, c) / (T**3)[:, None]
    for w in trajectory.windows:
        s = (t - w.t_start) / w.period
        inside = (s >= 0.0) & (s <= 1.0)
        if w.bump == "cosine":
            b3 = -8.0 * math.pi**3 * np.sin(2.0 * math.pi * s)
        else:
            b3 = 768.0 * (1.0 - 12.0 * s + 30.0 * s * s - 20.0 * s**3)
        jerk += (np.where(inside, b3, 0.0) / w.period**3)[:, None] * w.amplitude
    return q, qd, qdd, jerk


def _bounds(trajectory: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """Rigorous per-joint bounds of |q⃛| and |q⃛'| (jerk and snap) inside the C² pieces [rad/s³, rad/s⁴]."""
    deltas = np.abs(trajectory.waypoints[1:] - trajectory.waypoints[:-1])
    T = (trajectory.times[1:] - trajectory.times[:-1])[:, None]
    jerk = (deltas * _QUINTIC_MAX_JERK / T**3 + trajectory.boundary_bound(3)).max(axis=0)
    snap = (deltas * _QUINTIC_MAX_SNAP / T**4 + trajectory.boundary_bound(4)).max(axis=0)
    for w in trajectory.windows:
        jerk = jerk + np.abs(w.amplitude) * _BUMP_MAX_JERK[w.bump] / w.period**3
        snap = snap + np.abs(w.amplitude) * _BUMP_MAX_SNAP[w.bump] / w.period**4
    return jerk, snap


def acceleration_jumps(trajectory: Trajectory) -> np.ndarray:
    """Per joint, the largest jump of q̈ at a window edge ``(nq,)`` [rad/s²] (zero without cosine windows)."""
    out = np.zeros(trajectory.nq)
    for w in trajectory.windows:
        out = np.maximum(out, w.acceleration_jump)
    return out


def is_c2(trajectory: Trajectory) -> bool:
    """Whether ``trajectory``'s acceleration is continuous (no window edge jumps in q̈: no cosine window), so that
    its jerk is bounded."""
    return not np.any(acceleration_jumps(trajectory) > 0.0)


@dataclass(frozen=True)
class LimitReport:
    """How far a trajectory is from each limit, and the largest time-scale factor each one allows.

    Attributes:
        peak: Per limit, the rigorous bound of the peak magnitude per joint ``(nq,)`` (velocity, acceleration and
            jerk: sampled maxima plus the allowance between samples; effort: sampled maxima of |τ| from RNEA).
        factor: Per limit, the largest ``k`` such that the path run ``k`` times faster keeps that limit (``inf`` if
            none), per joint ``(nq,)``.
        jerk_checked: False when a cosine window makes the jerk unbounded: the acceleration jumps at its edges are
            then part of the acceleration peak (a jump from ``q̈⁻`` to ``q̈⁺`` stays within ``max(|q̈⁻|, |q̈⁺|)``,
            sampled on both sides), and no jerk limit applies.
    """

    peak: dict[str, np.ndarray]
    factor: dict[str, np.ndarray]
    jerk_checked: bool

    def limiting(self) -> tuple[Limit, int, float]:
        """``(limit, joint index, k)`` of the smallest factor: what sets the shortest duration."""
        best: tuple[Limit, int, float] = ("velocity", 0, math.inf)
        for name, f in self.factor.items():
            j = int(np.argmin(f))
            if f[j] < best[2]:
                best = (name, j, float(f[j]))  # type: ignore[assignment]
        return best


def _grid(trajectory: Trajectory, samples: int) -> np.ndarray:
    """``samples`` uniform times over the duration plus both sides of every via time and window edge [s]."""
    T = trajectory.duration
    edges = [*trajectory.times[1:-1], *(e for w in trajectory.windows for e in (w.t_start, w.t_end))]
    eps = 1e-9 * max(T, 1.0)
    extra = [x for e in edges for x in (e - eps, e + eps)]
    return np.unique(np.clip(np.concatenate([np.linspace(0.0, T, samples), extra]), 0.0, T))


def _torque_parts(robot: Robot, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(h, g)`` per sample ``(n, nq)``: ``h = D q̈ + C q̇`` (scales with k²) and ``g = G(q)`` [N·m]."""
    model, data = robot.model, robot.model.createData()
    g = np.array([pin.computeGeneralizedGravity(model, data, qi) for qi in q])
    tau = np.array([pin.rnea(model, data, qi, vi, ai) for qi, vi, ai in zip(q, qd, qdd)])
    return tau - g, g


def limit_report(robot: Robot, trajectory: Trajectory, limits: JointLimits, *, samples: int = 2001,
                 effort_margin: float = 0.0) -> LimitReport:
    """Peaks and allowed time-scale factors of ``trajectory`` against ``limits``.

    Args:
        robot: The robot (its model gives the torques).
        trajectory: The path at its current timing.
        limits: The limits.
        samples: Uniform samples over the duration (the allowances between samples make the kinematic peaks rigorous).
        effort_margin: Fraction of the effort limit kept free (e.g. 0.1 uses 90 % of it).

    Returns:
        The report.
    """
    if limits.velocity.shape != (robot.nq,):
        raise InvalidArgument(f"limits are for {limits.velocity.shape[0]} joints, the robot has {robot.nq}")
    if not 0.0 <= effort_margin < 1.0:
        raise InvalidArgument(f"effort_margin must be in [0, 1), got {effort_margin!r}")
    t = _grid(trajectory, samples)
    h = float(np.diff(t).max())
    q, qd, qdd, jerk = derivatives(trajectory, t)
    jerk_bound, snap_bound = _bounds(trajectory)
    smooth = is_c2(trajectory)
    # every piece on which a derivative is continuous has sampled ends (both sides of each via and window edge), so
    # sampled maxima plus the next derivative's bound times h / 2 bound each peak
    peak = {
        "velocity": np.abs(qd).max(axis=0) + trajectory.acceleration_bound() * h / 2.0,
        "acceleration": np.abs(qdd).max(axis=0) + jerk_bound * h / 2.0,
    }
    factor = {
        "velocity": _ratio(limits.velocity, peak["velocity"], 1.0),
        "acceleration": _ratio(limits.acceleration, peak["acceleration"], 2.0),
    }
    if smooth:
        peak["jerk"] = np.abs(jerk).max(axis=0) + snap_bound * h / 2.0
        factor["jerk"] = _ratio(limits.jerk, peak["jerk"], 3.0)
    hq, g = _torque_parts(robot, q, qd, qdd)
    peak["effort"] = np.abs(hq + g).max(axis=0)
    factor["effort"] = _effort_factor(hq, g, limits.effort * (1.0 - effort_margin))
    return LimitReport(peak, factor, smooth)


def _ratio(limit: np.ndarray, peak: np.ndarray, power: float) -> np.ndarray:
    """Largest k with ``k^power · peak <= limit`` per joint (inf where the peak is zero)."""
    with np.errstate(divide="ignore"):
        return np.where(peak > 0.0, (limit / np.where(peak > 0.0, peak, 1.0)) ** (1.0 / power), math.inf)


def _effort_factor(h: np.ndarray, g: np.ndarray, effort: np.ndarray) -> np.ndarray:
    """Largest k with ``|k² h + g| <= effort`` at every sample, per joint; 0 where gravity alone exceeds it."""
    if np.any(np.abs(g) > effort):
        out = np.full(g.shape[1], math.inf)
        out[(np.abs(g) > effort).any(axis=0)] = 0.0
        rest = ~(np.abs(g) > effort).any(axis=0)
        if rest.any():
            out[rest] = _effort_factor(h[:, rest], g[:, rest], effort[rest])
        return out
    # k² h + g <= E  and  k² h + g >= −E:  k² <= (E − g)/h where h > 0, k² <= (E + g)/(−h) where h < 0
    with np.errstate(divide="ignore", invalid="ignore"):
        room = np.where(h > 0.0, (effort - g) / h, np.where(h < 0.0, (effort + g) / -h, math.inf))
    return np.sqrt(room.min(axis=0))


def min_time(robot: Robot, trajectory: Trajectory, limits: JointLimits, *, samples: int = 2001,
             effort_margin: float = 0.0) -> tuple[float, tuple[Limit, int]]:
    """The shortest duration of the path within the limits, and ``(limit, joint)`` that sets it.

    The factors of :func:`limit_report` are exact for the velocity, acceleration and jerk bounds (powers 1, 2, 3 of
    k) and for the sampled torques. The path's configurations are the same at every duration, so a clearance
    certificate of the path holds for still obstacles; obstacles that move in time need a new one at the new times
    (as :mod:`cfpath.planning.duration` does).

    Raises:
        ValueError: If gravity alone exceeds an effort limit somewhere on the path (no duration helps).
    """
    report = limit_report(robot, trajectory, limits, samples=samples, effort_margin=effort_margin)
    name, joint, k = report.limiting()
    if k == 0.0:
        raise InvalidArgument(
            f"{robot.joint_label(joint)}: gravity alone exceeds its effort limit on this path; "
            "no duration can keep it"
        )
    if not math.isfinite(k):
        raise InvalidArgument("no limit constrains this path (it does not move): its duration is arbitrary")
    return trajectory.duration / k, (name, joint)


def energy(robot: Robot, trajectory: Trajectory, durations, *, samples: int = 2001) -> np.ndarray:
    """Energy ``∫ Σ_j |τ_j q̇_j| dt`` [J] of the inverse-dynamics reference of the path, for each duration [s].

    One pass of dynamics on the path's own timing; every duration then costs a vector sum (see the module
    docstring). Trapezoidal rule on ``samples`` uniform samples.
    """
    t = np.linspace(0.0, trajectory.duration, samples)
    q, qd, qdd = trajectory(t)
    h, g = _torque_parts(robot, q, qd, qdd)
    speed = np.abs(qd)
    out = []
    for T in np.atleast_1d(np.asarray(durations, dtype=float)):
        k = trajectory.duration / T
        p = (np.abs(k * k * h + g) * speed).sum(axis=1)  # power at original time / k, times dt_new = dt / k ...
        out.append(float(np.trapezoid(p, t)))  # ... so k cancels: ∫ Σ|k²h + g| |q'| dt over the original time
    return np.array(out)


def min_energy(robot: Robot, trajectory: Trajectory, limits: JointLimits, max_duration: float, *,
               samples: int = 2001, grid: int = 64, effort_margin: float = 0.0) -> tuple[float, float]:
    """The duration in ``[min_time, max_duration]`` that minimises :func:`energy`, and that energy [s, J].

    A grid of ``grid`` durations, then a golden-section refinement around the best grid point (the energy is
    continuous in the duration; a grid first keeps the search from a poor local minimum).

    Raises:
        ValueError: If ``max_duration`` is shorter than the shortest admissible duration.
    """
    t_min, _ = min_time(robot, trajectory, limits, samples=samples, effort_margin=effort_margin)
    if not (math.isfinite(max_duration) and max_duration >= t_min * (1.0 - 1e-12)):
        raise InvalidArgument(f"max_duration = {max_duration!r} s is shorter than the shortest admissible {t_min:.6g} s")
    Ts = np.linspace(t_min, max(max_duration, t_min), grid)
    E = energy(robot, trajectory, Ts, samples=samples)
    i = int(np.argmin(E))
    lo, hi = Ts[max(i - 1, 0)], Ts[min(i + 1, grid - 1)]
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
    fa, fb = energy(robot, trajectory, [a, b], samples=samples)
    for _ in range(40):
        if hi - lo <= 1e-6 * hi:
            break
        if fa < fb:
            hi, b, fb = b, a, fa
            a = hi - ratio * (hi - lo)
            fa = energy(robot, trajectory, [a], samples=samples)[0]
        else:
            lo, a, fa = a, b, fb
            b = lo + ratio * (hi - lo)
            fb = energy(robot, trajectory, [b], samples=samples)[0]
    best_T, best_E = (a, fa) if fa < fb else (b, fb)
    if E[i] < best_E:
        best_T, best_E = float(Ts[i]), float(E[i])
    return float(best_T), float(best_E)

