"""Splicing a new plan onto a running trajectory: the old one up to the splice time, the new one after it.

A plan made with ``start_state = old(t_splice)`` (:func:`cfpath.plan`) starts where the old trajectory is at
``t_splice``, with its velocity and acceleration, so the spliced trajectory has no jump in position, velocity or
acceleration there (with the smooth bump, a window starting at the splice adds no acceleration jump either).
:class:`SafeStop` is the piece a replanner splices on when it must stop the arm along its current path.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["STOP_LADDER", "SafeStop", "Spliced", "safe_stop", "splice"]

Evaluator = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class Spliced:
    """``old(t)`` for ``t < t_splice``, ``new(t − t_splice)`` from ``t_splice`` on.

    Attributes:
        old: The running trajectory (a callable ``t -> (q, qd, qdd)``, with ``duration``).
        new: The trajectory that takes over, on its own clock (0 at the splice).
        t_splice: The splice time on ``old``'s clock [s].
    """

    old: object
    new: object
    t_splice: float

    @property
    def duration(self) -> float:
        """End of the new trajectory on the spliced clock [s]."""
        return float(self.t_splice + self.new.duration)  # type: ignore[attr-defined]

    @property
    def nq(self) -> int:
        """Number of joints."""
        return int(self.new.nq)  # type: ignore[attr-defined]

    @property
    def start(self) -> np.ndarray:
        """Initial configuration [rad]."""
        return self.old.start  # type: ignore[attr-defined]

    @property
    def goal(self) -> np.ndarray:
        """Final configuration [rad]."""
        return self.new.goal  # type: ignore[attr-defined]

    def __call__(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, velocities and accelerations at times ``t`` [s] (as :meth:`cfpath.Trajectory.__call__`)."""
        t_arr = np.asarray(t, dtype=float)
        scalar = t_arr.ndim == 0
        tt = t_arr.reshape(1) if scalar else t_arr
        before = tt < self.t_splice
        out = [np.empty((len(tt), self.nq)) for _ in range(3)]
        if before.any():
            for o, part in zip(out, self.old(tt[before])):  # type: ignore[operator]
                o[before] = part
        if (~before).any():
            for o, part in zip(out, self.new(tt[~before] - self.t_splice)):  # type: ignore[operator]
                o[~before] = part
        if scalar:
            return out[0][0], out[1][0], out[2][0]
        return out[0], out[1], out[2]

    def positions_velocities(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``self(t)[:2]``."""
        q, qd, _ = self(t)
        return q, qd

    def position(self, t: float) -> np.ndarray:
        """Joint positions at one time ``t`` [s] → ``(nq,)`` [rad]."""
        return self(float(t))[0]


def splice(old, new, t_splice: float, *, tolerance: float = 1e-9, old_state=None) -> Spliced:
    """The trajectory that follows ``old`` up to ``t_splice`` [s] and ``new`` (on its own clock) after it.

    Args:
        old: The running trajectory (``cfpath.Trajectory``, a :class:`Spliced`, anything callable the same way).
        new: The new trajectory, starting at ``old``'s state at ``t_splice`` (a plan from
            ``start_state=old(t_splice)``).
        t_splice: The splice time on ``old``'s clock [s].
        tolerance: Largest jump allowed in q [rad], q̇ [rad/s] and q̈ [rad/s²] at the splice (relative to
            ``max(1, |value|)``).
        old_state: ``old(t_splice)`` if the caller has it already (the ``start_state`` the new plan was made
            from): not evaluated again.

    Raises:
        ValueError: ``new`` does not start at ``old``'s state at ``t_splice`` (which quantity, which joint, by how
            much).
    """
    t_splice = float(t_splice)
    if not np.isfinite(t_splice) or t_splice < 0.0:
        raise ValueError(f"t_splice must be a finite time >= 0 s, got {t_splice!r}")
    before, after = (old(t_splice) if old_state is None else old_state), new(0.0)
    for name, a, b in zip(("position [rad]", "velocity [rad/s]", "acceleration [rad/s²]"), before, after):
        jump = np.abs(np.asarray(a) - np.asarray(b))
        j = int(np.argmax(jump - tolerance * np.maximum(1.0, np.abs(a))))
        if jump[j] > tolerance * max(1.0, abs(float(a[j]))):
            raise ValueError(f"splice at t = {t_splice:.6g} s: the new trajectory's {name} of joint {j} differs from "
                             f"the old one's by {jump[j]:.3g} (plan it with start_state=old(t_splice))")
    return Spliced(old, new, t_splice)


@dataclass(frozen=True)
class SafeStop:
    """The path of ``trajectory`` from ``t_stop`` on, re-timed so that it stops in ``stop_time`` [s].

    Path parameter ``s(τ) = τ − τ³/T² + τ⁴/(2T³)`` (T = ``stop_time``): ``ṡ`` falls from 1 to 0 with zero slope at
    both ends, so q, q̇, q̈ are continuous with the trajectory's at ``t_stop``, every velocity only shrinks
    (``q̇ = q'(s) ṡ``, ``0 <= ṡ <= 1``) and the arm rests at ``q(t_stop + T/2)``, on the path.

    Attributes:
        trajectory: The running trajectory (callable ``t -> (q, qd, qdd)``).
        t_stop: When the stop begins, on ``trajectory``'s clock [s].
        stop_time: How long the stop takes [s].
    """

    trajectory: object
    t_stop: float
    stop_time: float

    @property
    def duration(self) -> float:
        """The stop's duration [s] (it holds still after it)."""
        return self.stop_time

    @property
    def nq(self) -> int:
        """Number of joints."""
        return int(self.trajectory.nq)  # type: ignore[attr-defined]

    @property
    def goal(self) -> np.ndarray:
        """Where the arm stops [rad]."""
        return self(self.stop_time)[0]

    def __call__(self, t):
        """Positions, velocities and accelerations at times ``t`` [s] from the start of the stop."""
        t_arr = np.asarray(t, dtype=float)
        scalar = t_arr.ndim == 0
        T = self.stop_time
        tau = np.clip(t_arr.reshape(-1), 0.0, T)
        x = tau / T
        s = tau - tau**3 / T**2 + tau**4 / (2.0 * T**3)
        ds = 1.0 - 3.0 * x**2 + 2.0 * x**3
        dds = (-6.0 * x + 6.0 * x**2) / T
        q, qd, qdd = self.trajectory(self.t_stop + s)  # type: ignore[operator]
        out_qd = qd * ds[:, None]
        out_qdd = qdd * (ds * ds)[:, None] + qd * dds[:, None]
        if scalar:
            return q[0], out_qd[0], out_qdd[0]
        return q, out_qd, out_qdd


#: Stop durations tried by :func:`safe_stop`, as multiples of the shortest one.
STOP_LADDER = (1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0, 16.0)


def safe_stop(trajectory, t_stop: float, minimum: float, acceleration_limit: np.ndarray,
              jerk_limit: np.ndarray | None = None, *, samples: int = 2001) -> tuple[SafeStop, float]:
    """The shortest :class:`SafeStop` of ``trajectory`` from ``t_stop`` that keeps the acceleration (and jerk)
    limits, among ``minimum`` × :data:`STOP_LADDER` [s].

    Re-timing the path to a stop adds ``q̇ · s̈`` to the acceleration (up to 1.5 |q̇| / T for a stop of duration T)
    and ``q̇ · s⃛`` to the jerk (6 |q̇| / T² where the stop begins), so a short stop from a fast motion can leave
    the limits its trajectory keeps; a longer stop travels further along the path (half its duration of the
    trajectory's time: ``s(T) = T/2``), which is not certified clear (the stop is what is left when no certified
    reference is). The check is sampled, not a bound: each candidate is sampled at ``samples`` points, the
    acceleration's samples plus the sampled jerk's allowance between samples (``max |Δq̈| / 2``) against
    ``acceleration_limit`` and, if ``jerk_limit`` is given (a C² running trajectory), the jerk's finite differences
    of the acceleration samples against it.

    Args:
        trajectory: The running trajectory (callable ``t -> (q, qd, qdd)``).
        t_stop: When the stop begins, on ``trajectory``'s clock [s].
        minimum: The shortest stop [s], > 0.
        acceleration_limit: ``(nq,)`` [rad/s²] (``inf`` where unlimited: that joint is not checked).
        jerk_limit: ``(nq,)`` [rad/s³] (``inf`` likewise), or None not to check jerks.
        samples: Samples per candidate stop.

    Returns:
        The stop, and its largest excess over the limits as a fraction of the limit (<= 0: within them; > 0 only
        if every candidate exceeds them, e.g. where the path itself brakes harder than the limit on the way to its
        end: the candidate of least excess is returned, and the caller says so).
    """
    acc_lim = np.asarray(acceleration_limit, dtype=float)
    jrk_lim = None if jerk_limit is None else np.asarray(jerk_limit, dtype=float)
    best: tuple[SafeStop, float] | None = None
    for factor in STOP_LADDER:
        stop = SafeStop(trajectory, float(t_stop), float(minimum) * factor)
        tau = np.linspace(0.0, stop.stop_time, samples)
        _, _, qdd = stop(tau)
        step = np.abs(np.diff(qdd, axis=0)).max(axis=0)  # the largest change of q̈ between samples, per joint
        acc_peak = np.abs(qdd).max(axis=0) + 0.5 * step
        excess = _relative_excess(acc_peak, acc_lim)
        if jrk_lim is not None:
            jrk_peak = step / (tau[1] - tau[0])
            excess = max(excess, _relative_excess(jrk_peak, jrk_lim))
        if excess <= 0.0:
            return stop, excess
        if best is None or excess < best[1]:
            best = (stop, excess)
    assert best is not None
    return best


def _relative_excess(peak: np.ndarray, limit: np.ndarray) -> float:
    """The largest ``(peak − limit) / limit`` over the joints with a finite limit (``-inf`` if none has one)."""
    finite = np.isfinite(limit)
    if not finite.any():
        return -np.inf
    return float(np.max((peak[finite] - limit[finite]) / limit[finite]))
