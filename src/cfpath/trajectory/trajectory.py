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
from dataclasses import dataclass, field

import numpy as np

from ..errors import InvalidArgument
from ._curves import BUMP_MAX_ACC as BUMP_MAX_ACC  # re-exported (cfpath.planning.window bounds accelerations with it)
from ._curves import (
    Bump,
    Window,
    _bump_inside,
    _bump_value,
    bump,
    hermite,
    hermite_values,
    paper_amplitude,
    power_coefficients,
    power_evaluate,
    quintic,
    sample_times,
)
from ._trajectory_bounds import _Bounds

__all__ = ["Bump", "Trajectory", "Window", "bump", "hermite", "paper_amplitude", "quintic"]


def _check_windows(windows: tuple[Window, ...], nq: int, duration: float) -> None:
    """Raise InvalidArgument unless every window has an ``(nq,)`` amplitude and lies inside ``[0, duration]`` [s]."""
    for k, w in enumerate(windows):
        if w.amplitude.shape != (nq,):
            raise InvalidArgument(f"windows[{k}].amplitude must have shape ({nq},), got {w.amplitude.shape}")
        if w.t_start < -1e-12 or w.t_end > duration + 1e-9:
            raise InvalidArgument(
                f"windows[{k}] spans [{w.t_start:.6g}, {w.t_end:.6g}] s, outside the trajectory [0, {duration:.6g}] s"
            )


@dataclass(frozen=True)
class Trajectory(_Bounds):
    """Quintic segments through ``waypoints`` at ``times``, plus avoidance windows.

    Each segment is the quintic that meets the boundary state (position, velocity, acceleration) at both of its
    ends: rest-to-rest (the paper's Eq. 2–10) unless ``velocities`` or ``accelerations`` are given, so a via point
    need not stop the arm (:meth:`through` with ``stop=False``), and a plan can start from a moving state.

    Attributes:
        waypoints: Configurations ``(m + 1, nq)`` [rad]; segment k goes from ``waypoints[k]`` to ``waypoints[k+1]``.
        times: Strictly increasing times ``(m + 1,)`` [s], ``times[0] == 0``.
        windows: Avoidance windows, each inside ``[0, duration]``.
        velocities: Velocity at each waypoint ``(m + 1, nq)`` [rad/s], or ``None`` for rest at every waypoint.
        accelerations: Acceleration at each waypoint ``(m + 1, nq)`` [rad/s²], or ``None`` for zero.
    """

    waypoints: np.ndarray
    times: np.ndarray
    windows: tuple[Window, ...] = field(default=())
    velocities: np.ndarray | None = None
    accelerations: np.ndarray | None = None
    # evaluation caches, set in __post_init__ (not arguments, not compared)
    _deltas: np.ndarray = field(init=False, repr=False, compare=False)
    _inv_durations: np.ndarray = field(init=False, repr=False, compare=False)
    _boundary: np.ndarray | None = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        wp = np.array(self.waypoints, dtype=float)
        ts = np.array(self.times, dtype=float)
        if wp.ndim != 2 or wp.shape[0] < 2:
            raise InvalidArgument(f"waypoints must be shaped (m + 1, nq) with m >= 1, got {wp.shape}")
        if ts.shape != (wp.shape[0],):
            raise InvalidArgument(f"times must have shape ({wp.shape[0]},) to match the waypoints, got {ts.shape}")
        if not (np.isfinite(wp).all() and np.isfinite(ts).all()):
            raise InvalidArgument("waypoints and times must be finite numbers")
        durations = ts[1:] - ts[:-1]
        if ts[0] != 0.0 or (durations <= 0.0).any():
            raise InvalidArgument(f"times must start at 0 s and strictly increase, got {ts.tolist()}")
        windows = tuple(self.windows)
        _check_windows(windows, wp.shape[1], float(ts[-1]))
        for arr in (wp, ts):
            arr.setflags(write=False)
        object.__setattr__(self, "waypoints", wp)
        object.__setattr__(self, "times", ts)
        object.__setattr__(self, "windows", windows)
        states = []
        for name in ("velocities", "accelerations"):
            value = getattr(self, name)
            if value is not None:
                arr = np.array(value, dtype=float)
                if arr.shape != wp.shape or not np.isfinite(arr).all():
                    raise InvalidArgument(f"{name} must be finite and shaped {wp.shape} like the waypoints, got {arr.shape}")
                value = arr if np.any(arr != 0.0) else None  # all zero: rest-to-rest, the paper's exact form
                if value is not None:
                    value.setflags(write=False)
            object.__setattr__(self, name, value)
            states.append(np.zeros_like(wp) if value is None else value)
        # evaluation caches (not fields): per-segment displacement and 1 / duration
        deltas = wp[1:] - wp[:-1]
        inv_durations = 1.0 / durations
        for arr in (deltas, inv_durations):
            arr.setflags(write=False)
        object.__setattr__(self, "_deltas", deltas)
        object.__setattr__(self, "_inv_durations", inv_durations)
        boundary = None  # per segment (m, 4, nq): T v0, T² a0, T v1, T² a1 (the Hermite terms' coefficients)
        if self.velocities is not None or self.accelerations is not None:
            v, a = states
            T = durations[:, None]
            boundary = np.stack([T * v[:-1], T * T * a[:-1], T * v[1:], T * T * a[1:]], axis=1)
            boundary.setflags(write=False)
        object.__setattr__(self, "_boundary", boundary)

    @classmethod
    def quintic(cls, start, goal, duration: float) -> Trajectory:
        """The single rest-to-rest segment of Eq. 9–10 from ``start`` to ``goal`` in ``duration`` [s]."""
        return cls(np.array([start, goal], dtype=float), np.array([0.0, float(duration)]))

    @classmethod
    def through(cls, waypoints, duration: float, *, stop: bool = True) -> Trajectory:
        """Segments through ``waypoints``, each timed in proportion to its largest joint displacement.

        Args:
            waypoints: Configurations ``(m + 1, nq)`` [rad], start and goal included.
            duration: Total duration [s].
            stop: Rest at every via (the paper's rest-to-rest segments, default). ``False``: the arm keeps moving
                through the vias, with the velocity and acceleration at each via of the C² cubic spline through the
                waypoints at the same times with zero end velocities; position, velocity and acceleration are
                then continuous everywhere (the segments are quintics) and the arm rests at start and goal.
        """
        wp = np.array(waypoints, dtype=float)
        if wp.ndim != 2 or wp.shape[0] < 2:
            raise InvalidArgument(f"waypoints must be shaped (m + 1, nq) with m >= 1, got {wp.shape}")
        span = np.abs(np.diff(wp, axis=0)).max(axis=1)
        span = np.maximum(span, 1e-3 * max(span.max(), 1e-9))
        times = np.concatenate([[0.0], np.cumsum(span) / span.sum() * float(duration)])
        if stop or len(wp) == 2:
            return cls(wp, times)
        # scipy.interpolate is imported on first use only: its import is not free
        from scipy.interpolate import CubicSpline

        spline = CubicSpline(times, wp, axis=0, bc_type="clamped")
        velocities, accelerations = spline(times, 1), spline(times, 2)
        velocities[[0, -1]] = 0.0
        accelerations[[0, -1]] = 0.0
        return cls(wp, times, (), velocities, accelerations)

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

    @property
    def stops(self) -> bool:
        """True when the arm rests at every waypoint (rest-to-rest segments, the paper's form)."""
        return self._boundary is None

    @property
    def boundary_terms(self) -> np.ndarray:
        """Per segment ``(m, 4, nq)``, the coefficients ``T v0, T² a0, T v1, T² a1`` of its Hermite terms (see
        :func:`hermite`); zeros for rest-to-rest segments."""
        if self._boundary is None:
            return np.zeros((len(self.times) - 1, 4, self.nq))
        return self._boundary

    def nominal(self) -> Trajectory:
        """The same segments without avoidance windows."""
        return Trajectory(self.waypoints, self.times, (), self.velocities, self.accelerations)

    def with_windows(self, windows) -> Trajectory:
        """The same segments with these avoidance windows instead (the segments' checked arrays and evaluation
        caches are shared, not checked and derived again: the same trajectory as a new one, bitwise)."""
        windows = tuple(windows)
        _check_windows(windows, self.nq, self.duration)
        new = object.__new__(Trajectory)
        for name in ("waypoints", "times", "velocities", "accelerations", "_deltas", "_inv_durations", "_boundary"):
            object.__setattr__(new, name, getattr(self, name))
        object.__setattr__(new, "windows", windows)
        for cache in ("_boundary_bounds", "_power_coefficients"):  # (of the segments only)
            if cache in self.__dict__:
                object.__setattr__(new, cache, self.__dict__[cache])
        return new

    def segment_index(self, t: np.ndarray) -> np.ndarray:
        """Index of the segment holding each time of ``t`` ``(n,)`` (clipped to the first and last segment)."""
        k = np.searchsorted(self.times, np.asarray(t, dtype=float), side="right") - 1
        return np.minimum(np.maximum(k, 0), len(self.times) - 2)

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
            raise InvalidArgument(f"t must be a scalar or a 1-D array of times [s], got shape {t_arr.shape}")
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
        if self._boundary is not None and len(self.times) == 2:
            q, qd, qdd = self._one_moving_segment(tt, acceleration)
        else:
            q, qd, qdd = self._segments_at(tt, acceleration)
        for w in self.windows:
            inside = (tt >= w.t_start) & (tt <= w.t_end)
            b, db, ddb = _bump_inside((tt - w.t_start) * (1.0 / w.period), w.bump, acceleration)
            mask = inside.astype(float)  # outside the window b = b' = 0 already; b'' of the cosine is not
            amp = w.amplitude
            q += b[:, None] * amp
            qd += (db * mask * (1.0 / w.period))[:, None] * amp
            if ddb is not None:
                qdd += (ddb * mask * (1.0 / w.period**2))[:, None] * amp
        return q, qd, qdd

    def _segments_at(self, tt: np.ndarray, acceleration: bool):
        """The segments' ``(q, qd, qdd)`` at the times ``tt`` without the windows (``qdd`` None unless
        ``acceleration``): the quintic plus, with boundary states, the Hermite terms."""
        start, delta, inv_T, tau = self._segments(tt)
        p, dp, ddp = quintic(tau, acceleration)
        q = start + p[:, None] * delta
        qd = (dp[:, None] * inv_T) * delta
        qdd = (ddp[:, None] * (inv_T * inv_T)) * delta if ddp is not None else None
        if self._boundary is not None:
            c = self._boundary[self.segment_index(tt)]  # (n, 4, nq)
            h, dh, ddh = hermite(tau, acceleration)
            q += np.einsum("in,nij->nj", h, c)
            moving = ((tt >= 0.0) & (tt <= self.times[-1]))[:, None]  # before and after: at rest
            qd += np.einsum("in,nij->nj", dh, c) * inv_T * moving
            if ddh is not None:
                qdd += np.einsum("in,nij->nj", ddh, c) * (inv_T * inv_T) * moving
        return q, qd, qdd

    def _power(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One segment with boundary states in the power basis (:func:`~cfpath.trajectory._curves.power_coefficients`),
        computed once per trajectory."""
        cached = self.__dict__.get("_power_coefficients")
        if cached is None:
            assert self._boundary is not None  # (one segment with boundary states)
            cached = power_coefficients(self._deltas[0], self._boundary[0])
            object.__setattr__(self, "_power_coefficients", cached)
        return cached

    def _one_moving_segment(self, tt: np.ndarray, acceleration: bool):
        """:meth:`_segments_at` of one segment with boundary states (a plan from a moving ``start_state``): the same
        polynomial by Horner's scheme in the power basis (:func:`~cfpath.trajectory._curves.power_evaluate`; equal to
        rounding, ~1e-15 relative, in about a third of the numpy operations: 7 % of a bench_moving first replan)."""
        return power_evaluate(self._power(), self.waypoints[0], tt, float(self._inv_durations[0]),
                              float(self.times[-1]), acceleration)

    def position(self, t: float) -> np.ndarray:
        """Joint positions at one time ``t`` [s] → ``(nq,)`` [rad]; the same as ``self(t)[0]``, several times faster."""
        times = self.times
        t = float(t)
        k = 0 if len(times) == 2 else min(max(bisect.bisect_right(times, t) - 1, 0), len(times) - 2)
        tau = min(max((t - times[k]) * self._inv_durations[k], 0.0), 1.0)
        if self._boundary is not None and len(times) == 2:  # (as _one_moving_segment)
            c = self._power()[0]
            q = c[4] * tau
            for j in (3, 2, 1, 0):
                q = (q + c[j]) * tau
            q = q + self.waypoints[0]
        else:
            q = self.waypoints[k] + (tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau))) * self._deltas[k]
            if self._boundary is not None:
                q = q + hermite_values(tau) @ self._boundary[k]
        for w in self.windows:
            if w.t_start <= t <= w.t_end:
                q = q + _bump_value((t - w.t_start) / w.period, w.bump) * w.amplitude
        return q

    def sample(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Sample on a uniform grid ``0, dt, 2dt, …`` up to and including the duration.

        Returns:
            ``(t, q, qd, qdd)`` with ``t`` shaped ``(n,)`` and the others ``(n, nq)``.
        """
        t = sample_times(self.duration, dt)
        return (t, *self(t))
