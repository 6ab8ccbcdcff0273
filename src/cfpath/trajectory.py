"""Joint-space trajectories of the paper: quintic segments (Eq. 2–10) plus companion-curve windows (Eq. 11–12).

A :class:`Trajectory` is a chain of rest-to-rest quintic segments through via configurations,

    q(t) = q_k + (q_{k+1} − q_k) P(τ),   P(τ) = 6τ⁵ − 15τ⁴ + 10τ³,   τ = (t − t_k) / T_k,

plus, during each avoidance :class:`Window` ``[t_s, t_s + T']``, a joint-space deviation ``a · b(s)`` with
``s = (t − t_s) / T'`` (zero outside the window). Two bump shapes ``b`` are offered:

* ``"cosine"``: ``b(s) = 1 − cos 2πs`` — the paper's companion curve (Eq. 12). Zero value and velocity at both window
  edges, but the acceleration jumps by ``4π² |a| / T'²`` there (``b''(0) = 4π²``).
* ``"smooth"``: ``b(s) = 128 s³ (1 − s)³`` — same peak value 2 at ``s = 1/2`` (so an amplitude means the same peak
  deviation ``2|a|``), zero value, velocity *and* acceleration at the edges (C² path, finite jerk), at the price of a
  larger peak acceleration (``max |b''| = 48`` at mid-window vs ``4π² ≈ 39.5`` for the cosine, whose maximum is the
  jump at its edges) and a narrower deviation profile (``max |b'| = 384/(25√5) ≈ 6.87`` vs ``2π``).

With the cosine, a window that starts at ``t = 0`` or ends at ``t = T`` (an obstacle close to the start or goal) gives
``q̈(0)`` or ``q̈(T)`` = ``4π² a / T'²`` instead of the rest-to-rest 0 of Eq. 2: the same jump as at any other window
edge, reported by :attr:`Window.acceleration_jump`. Use the smooth bump where that matters.

The paper's literal amplitude is ``a = A (θ_f − θ_i)`` (see :func:`paper_amplitude`): with one scalar A every joint is
scaled alike, so the arm only slides along its straight joint-space line and joints with ``θ_f = θ_i`` never deviate.
The planner therefore uses a general amplitude vector ``a ∈ R^nq``.

Evaluation is analytic and vectorised: ``traj(t)`` with a 1-D array ``t`` returns ``(q, qd, qdd)``, each shaped
``(len(t), nq)`` [rad, rad/s, rad/s²]; a scalar ``t`` gives ``(nq,)`` arrays. Times outside ``[0, duration]`` hold the
end configuration at rest.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

__all__ = ["Bump", "Trajectory", "Window", "paper_amplitude", "quintic", "bump"]

Bump = Literal["cosine", "smooth"]

#: max over τ ∈ [0, 1] of |P'(τ)| and |P''(τ)| for the quintic (at τ = 1/2 and τ = 1/2 ± √3/6).
QUINTIC_MAX_VEL = 1.875
QUINTIC_MAX_ACC = 10.0 / math.sqrt(3.0)
#: max over s ∈ [0, 1] of |b'(s)| and |b''(s)| for each bump.
#: (smooth: b' = 384 s²(1−s)²(1−2s) peaks at 1 − 2s = 1/√5; b'' = 768 s(1−s)(1 − 5s + 5s²) peaks at s = 1/2.)
BUMP_MAX_VEL = {"cosine": 2.0 * math.pi, "smooth": 384.0 / (25.0 * math.sqrt(5.0))}
BUMP_MAX_ACC = {"cosine": 4.0 * math.pi**2, "smooth": 48.0}


def quintic(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """P(τ) = 6τ⁵ − 15τ⁴ + 10τ³ and its first two derivatives with respect to τ (τ clipped to [0, 1])."""
    s = np.minimum(np.maximum(tau, 0.0), 1.0)
    one_minus = 1.0 - s
    s2 = s * s
    p = s2 * s * (10.0 + s * (-15.0 + 6.0 * s))
    dp = 30.0 * s2 * one_minus * one_minus
    ddp = 60.0 * s * one_minus * (1.0 - 2.0 * s)
    return p, dp, ddp


def bump(s: np.ndarray, kind: Bump = "cosine") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Companion bump b(s) and its first two derivatives with respect to s; zero outside ``0 <= s <= 1``.

    Args:
        s: Normalised window time.
        kind: ``"cosine"`` (1 − cos 2πs, Eq. 12) or ``"smooth"`` (128 s³(1 − s)³).
    """
    if kind not in ("cosine", "smooth"):
        raise ValueError(f"bump kind must be 'cosine' or 'smooth', got {kind!r}")
    s = np.asarray(s, dtype=float)
    inside = (s >= 0.0) & (s <= 1.0)
    b, db, ddb = _bump_inside(s, kind)
    return np.where(inside, b, 0.0), np.where(inside, db, 0.0), np.where(inside, ddb, 0.0)


def _bump_inside(s: np.ndarray, kind: Bump) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`bump` with ``s`` clipped to [0, 1]: exact inside the window; outside it ``b = 0``, ``b' ≈ 0`` (to
    round-off) and, for the cosine, ``b'' ≠ 0`` — callers mask ``b'`` and ``b''``."""
    u = np.minimum(np.maximum(s, 0.0), 1.0)
    if kind == "cosine":
        w = 2.0 * math.pi
        c = np.cos(w * u)
        return 1.0 - c, w * np.sin(w * u), (w * w) * c
    v = 1.0 - u
    uv = u * v
    return 128.0 * uv**3, 384.0 * uv * uv * (v - u), 768.0 * uv * (u * u - 3.0 * uv + v * v)


def _bump_value(s: float, kind: Bump) -> float:
    """b(s) for one ``s`` (clipped to [0, 1]), with scalar math: the bump of :func:`bump` without numpy's overhead."""
    u = min(max(s, 0.0), 1.0)
    return 1.0 - math.cos(2.0 * math.pi * u) if kind == "cosine" else 128.0 * (u * (1.0 - u)) ** 3


def paper_amplitude(A: float | np.ndarray, q_start: np.ndarray, q_goal: np.ndarray) -> np.ndarray:
    """The paper's literal amplitude vector ``A ⊙ (θ_f − θ_i)`` [rad] (Eq. 11): a scalar or per-joint A."""
    return np.asarray(A, dtype=float) * (np.asarray(q_goal, dtype=float) - np.asarray(q_start, dtype=float))


@dataclass(frozen=True)
class Window:
    """One avoidance window: the deviation ``amplitude · b((t − t_start)/period)`` on ``[t_start, t_start + period]``.

    Attributes:
        t_start: Window start t_s [s].
        period: Window length T' [s].
        amplitude: Joint-space amplitude vector a ``(nq,)`` [rad]; the peak deviation is ``2a`` at mid-window.
        bump: ``"cosine"`` (Eq. 12) or ``"smooth"``.
        obstacles: Names of the obstacles this window serves.
    """

    t_start: float
    period: float
    amplitude: np.ndarray
    bump: Bump = "cosine"
    obstacles: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        amp = np.array(self.amplitude, dtype=float)
        amp.setflags(write=False)
        object.__setattr__(self, "amplitude", amp)
        if not (math.isfinite(self.t_start) and math.isfinite(self.period) and self.period > 0.0):
            raise ValueError(f"window needs a finite t_start and period > 0 s, got t_start={self.t_start}, period={self.period}")
        if amp.ndim != 1 or not np.isfinite(amp).all():
            raise ValueError(f"window amplitude must be a finite 1-D vector [rad], got {self.amplitude!r}")
        if self.bump not in ("cosine", "smooth"):
            raise ValueError(f"window bump must be 'cosine' or 'smooth', got {self.bump!r}")

    @property
    def t_end(self) -> float:
        """Window end t_s + T' [s]."""
        return self.t_start + self.period

    @property
    def acceleration_bound(self) -> np.ndarray:
        """A rigorous bound on the acceleration the window adds, |a| max|b''| / T'² per joint [rad/s²]."""
        return np.abs(self.amplitude) * BUMP_MAX_ACC[self.bump] / self.period**2

    @property
    def acceleration_jump(self) -> np.ndarray:
        """Jump of each joint's acceleration at the window edges [rad/s²]: 4π²|a|/T'² for the cosine, 0 for smooth."""
        if self.bump == "smooth":
            return np.zeros_like(self.amplitude)
        return 4.0 * math.pi**2 * np.abs(self.amplitude) / self.period**2

    def with_amplitude(self, amplitude: np.ndarray) -> Window:
        """The same window with another amplitude vector."""
        return Window(self.t_start, self.period, amplitude, self.bump, self.obstacles)


@dataclass(frozen=True)
class Trajectory:
    """Rest-to-rest quintic segments through ``waypoints`` at ``times``, plus avoidance windows.

    Attributes:
        waypoints: Configurations ``(m + 1, nq)`` [rad]; segment k goes from ``waypoints[k]`` to ``waypoints[k+1]``.
        times: Strictly increasing times ``(m + 1,)`` [s], ``times[0] == 0``.
        windows: Avoidance windows, each inside ``[0, duration]``.
    """

    waypoints: np.ndarray
    times: np.ndarray
    windows: tuple[Window, ...] = field(default=())

    def __post_init__(self) -> None:
        wp = np.array(self.waypoints, dtype=float)
        ts = np.array(self.times, dtype=float)
        if wp.ndim != 2 or wp.shape[0] < 2:
            raise ValueError(f"waypoints must be shaped (m + 1, nq) with m >= 1, got {wp.shape}")
        if ts.shape != (wp.shape[0],):
            raise ValueError(f"times must have shape ({wp.shape[0]},) to match the waypoints, got {ts.shape}")
        if not (np.isfinite(wp).all() and np.isfinite(ts).all()):
            raise ValueError("waypoints and times must be finite numbers")
        durations = ts[1:] - ts[:-1]
        if ts[0] != 0.0 or (durations <= 0.0).any():
            raise ValueError(f"times must start at 0 s and strictly increase, got {ts.tolist()}")
        windows = tuple(self.windows)
        for k, w in enumerate(windows):
            if w.amplitude.shape != (wp.shape[1],):
                raise ValueError(f"windows[{k}].amplitude must have shape ({wp.shape[1]},), got {w.amplitude.shape}")
            if w.t_start < -1e-12 or w.t_end > ts[-1] + 1e-9:
                raise ValueError(
                    f"windows[{k}] spans [{w.t_start:.6g}, {w.t_end:.6g}] s, outside the trajectory [0, {ts[-1]:.6g}] s"
                )
        for arr in (wp, ts):
            arr.setflags(write=False)
        object.__setattr__(self, "waypoints", wp)
        object.__setattr__(self, "times", ts)
        object.__setattr__(self, "windows", windows)
        # evaluation caches (not fields): per-segment displacement and 1 / duration
        deltas = wp[1:] - wp[:-1]
        inv_durations = 1.0 / durations
        for arr in (deltas, inv_durations):
            arr.setflags(write=False)
        object.__setattr__(self, "_deltas", deltas)
        object.__setattr__(self, "_inv_durations", inv_durations)

    @classmethod
    def quintic(cls, start, goal, duration: float) -> Trajectory:
        """The single rest-to-rest segment of Eq. 9–10 from ``start`` to ``goal`` in ``duration`` [s]."""
        return cls(np.array([start, goal], dtype=float), np.array([0.0, float(duration)]))

    @classmethod
    def through(cls, waypoints, duration: float) -> Trajectory:
        """Rest-to-rest segments through ``waypoints``, each timed in proportion to its largest joint displacement."""
        wp = np.array(waypoints, dtype=float)
        if wp.ndim != 2 or wp.shape[0] < 2:
            raise ValueError(f"waypoints must be shaped (m + 1, nq) with m >= 1, got {wp.shape}")
        span = np.abs(np.diff(wp, axis=0)).max(axis=1)
        span = np.maximum(span, 1e-3 * max(span.max(), 1e-9))
        times = np.concatenate([[0.0], np.cumsum(span) / span.sum() * float(duration)])
        return cls(wp, times)

    # -- description -------------------------------------------------------------------------------------------

    @property
    def nq(self) -> int:
        """Number of joints."""
        return self.waypoints.shape[1]

    @property
    def duration(self) -> float:
        """Total duration [s]."""
        return float(self.times[-1])

    @property
    def start(self) -> np.ndarray:
        """Initial configuration [rad]."""
        return self.waypoints[0]

    @property
    def goal(self) -> np.ndarray:
        """Final configuration [rad]."""
        return self.waypoints[-1]

    def nominal(self) -> Trajectory:
        """The same segments without avoidance windows."""
        return Trajectory(self.waypoints, self.times)

    def with_windows(self, windows) -> Trajectory:
        """The same segments with these avoidance windows instead."""
        return Trajectory(self.waypoints, self.times, tuple(windows))

    # -- evaluation --------------------------------------------------------------------------------------------

    def __call__(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, velocities and accelerations at times ``t`` [s].

        Returns:
            ``(q, qd, qdd)`` shaped ``(len(t), nq)`` for a 1-D ``t``, ``(nq,)`` for a scalar.
        """
        t_arr = np.asarray(t, dtype=float)
        scalar = t_arr.ndim == 0
        tt = t_arr.reshape(1) if scalar else t_arr
        if tt.ndim != 1:
            raise ValueError(f"t must be a scalar or a 1-D array of times [s], got shape {t_arr.shape}")
        q, qd, qdd = self._evaluate(tt, True)
        if scalar:
            return q[0], qd[0], qdd[0]
        return q, qd, qdd

    def positions_velocities(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(q, qd)`` at the times of a 1-D array ``t`` [s], each ``(len(t), nq)``: ``self(t)[:2]`` without
        computing the accelerations (the certificate's hot path)."""
        q, qd, _ = self._evaluate(np.asarray(t, dtype=float), False)
        return q, qd

    def _segments(self, tt: np.ndarray):
        """For each time: its segment's start and displacement, 1 / its duration (a column for several segments)
        and τ (unclipped; :func:`quintic` clips it, so before the start and after the end the arm rests)."""
        times = self.times
        if len(times) == 2:  # one segment: no search
            inv_T = self._inv_durations[0]
            return self.waypoints[0], self._deltas[0], inv_T, tt * inv_T
        k = np.searchsorted(times, tt, side="right") - 1
        np.minimum(np.maximum(k, 0, out=k), len(times) - 2, out=k)
        inv_T = self._inv_durations[k]
        return self.waypoints[k], self._deltas[k], inv_T[:, None], (tt - times[k]) * inv_T

    def _evaluate(self, tt: np.ndarray, acceleration: bool):
        start, delta, inv_T, tau = self._segments(tt)
        p, dp, ddp = quintic(tau)
        q = start + p[:, None] * delta
        qd = (dp[:, None] * inv_T) * delta
        qdd = (ddp[:, None] * (inv_T * inv_T)) * delta if acceleration else None
        for w in self.windows:
            inside = (tt >= w.t_start) & (tt <= w.t_end)
            b, db, ddb = _bump_inside((tt - w.t_start) * (1.0 / w.period), w.bump)
            mask = inside.astype(float)  # outside the window b = b' = 0 already; b'' of the cosine is not
            amp = w.amplitude
            q += b[:, None] * amp
            qd += (db * mask * (1.0 / w.period))[:, None] * amp
            if acceleration:
                qdd += (ddb * mask * (1.0 / w.period**2))[:, None] * amp
        return q, qd, qdd

    def position(self, t: float) -> np.ndarray:
        """Joint positions at one time ``t`` [s] → ``(nq,)`` [rad]; the same as ``self(t)[0]``, several times faster."""
        times = self.times
        t = float(t)
        k = 0 if len(times) == 2 else min(max(bisect.bisect_right(times, t) - 1, 0), len(times) - 2)
        tau = min(max((t - times[k]) * self._inv_durations[k], 0.0), 1.0)
        q = self.waypoints[k] + (tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau))) * self._deltas[k]
        for w in self.windows:
            if w.t_start <= t <= w.t_end:
                q = q + _bump_value((t - w.t_start) / w.period, w.bump) * w.amplitude
        return q

    def sample(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Sample on a uniform grid ``0, dt, 2dt, …`` up to and including the duration.

        Returns:
            ``(t, q, qd, qdd)`` with ``t`` shaped ``(n,)`` and the others ``(n, nq)``.
        """
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be a finite number > 0 s, got {dt}")
        n = int(math.floor(self.duration / dt + 1e-9)) + 1
        t = np.arange(n) * dt
        if self.duration - t[-1] > 1e-9 * max(1.0, self.duration):
            t = np.append(t, self.duration)
        return (t, *self(t))

    def position_range(self, t_start: float = 0.0, t_end: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Rigorous bounds ``lower <= q(t) <= upper`` over ``[t_start, t_end]`` (default: the whole trajectory),
        per joint ``(nq,)`` [rad].

        Every quintic segment is monotone between its end points, so the segments give the positions at the
        interval's ends and at the via times inside it; every window overlapping the interval adds its deviation
        range ``[0, 2] · a`` (both bumps lie in [0, 2]).
        """
        t_end = self.duration if t_end is None else float(t_end)
        times = self.times
        if t_start <= 0.0 and t_end >= times[-1]:
            q = self.waypoints
        else:
            inner = times[(times > t_start) & (times < t_end)]
            start, delta, _, tau = self._segments(np.concatenate(([float(t_start), t_end], inner)))
            q = start + quintic(tau)[0][:, None] * delta
        lower, upper = q.min(axis=0), q.max(axis=0)
        for w in self.windows:
            if w.t_start <= t_end and w.t_end >= t_start:
                deviation = 2.0 * w.amplitude
                lower = lower + np.minimum(deviation, 0.0)
                upper = upper + np.maximum(deviation, 0.0)
        return lower, upper

    def acceleration_bound(self) -> np.ndarray:
        """A rigorous bound on |q̈_j(t)| over the whole trajectory, per joint ``(nq,)`` [rad/s²].

        The maximum of every segment's quintic term plus every window's bump term (triangle inequality).
        Computed once per trajectory (read-only).
        """
        cached = self.__dict__.get("_acceleration_bound")
        if cached is not None:
            return cached
        seg = np.abs(self._deltas) * QUINTIC_MAX_ACC * self._inv_durations[:, None] ** 2
        bound = seg.max(axis=0)
        for w in self.windows:
            bound = bound + w.acceleration_bound
        bound.setflags(write=False)
        object.__setattr__(self, "_acceleration_bound", bound)
        return bound

    def velocity_bound(self) -> np.ndarray:
        """A rigorous bound on |q̇_j(t)| over the whole trajectory, per joint ``(nq,)`` [rad/s]."""
        seg = np.abs(self._deltas) * QUINTIC_MAX_VEL * self._inv_durations[:, None]
        bound = seg.max(axis=0)
        for w in self.windows:
            bound = bound + np.abs(w.amplitude) * BUMP_MAX_VEL[w.bump] / w.period
        return bound
