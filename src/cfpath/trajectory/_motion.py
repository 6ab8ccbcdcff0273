"""Acceleration and jerk of a trajectory, exactly on its polynomial segments and rigorously inside its windows.

The nominal trajectory is a chain of quintic polynomials per joint (rest-to-rest, or with boundary velocities and
accelerations), so its acceleration (a cubic per segment) and jerk (a quadratic) have exact maxima: at a segment's
ends or at the real roots of the next derivative (:func:`nominal_peaks`). Inside an avoidance window the deviation
``a b(s)`` adds ``a b''(s) / T'²`` to the acceleration and ``a b'''(s) / T'³`` to the jerk: linear in the amplitude
``a``, so on a grid the limits become a box of amplitudes per joint (:func:`motion_box`, used by
:func:`cfpath.planning.window.amplitude_box`). Between grid samples spaced ``h`` apart a function ``f`` whose second
derivative is bounded by ``M`` exceeds the larger of its two end samples by at most ``M h² / 8`` (the error of the
linear interpolation), so the samples plus that allowance bound the peaks rigorously, provided the function is smooth
between the samples: the grids hold every via time (from both sides, where the nominal's jerk jumps), and a window
grid's ends are its edges, evaluated from inside (where the cosine bump's acceleration jumps, by ``4π²|a| / T'²``).
For the acceleration ``M`` is the snap bound (the nominal's, exact per segment, plus ``|a| max|b''''| / T'⁴``); for
the jerk the fifth derivative's. The same formulas give the amplitude box and the final check of the returned
amplitude (:func:`window_motion_excess`), so an amplitude inside the box always passes it.

Units: s, rad, rad/s², rad/s³ (m/s², m/s³ for prismatic joints).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._curves import BUMP_MAX_ACC
from .timing import _BUMP_MAX_JERK, _BUMP_MAX_SNAP, _bounds, _grid, derivatives
from .trajectory import Bump, Trajectory

__all__ = ["BUMP_DERIVATIVE_MAX", "WindowMotion", "fifth_bound", "nominal_peaks", "sampled_motion_peaks",
           "segment_coefficients"]

#: max over s ∈ [0, 1] of |b⁽ⁿ⁾(s)|, n = 2 … 5, per bump (cosine: (2π)ⁿ; smooth b = 128 s³(1 − s)³: 48 at s = 1/2,
#: then 768, 9216 and 46080 at the edges): n = 2 … 4 are the tables the trajectory's and timing's bounds use.
BUMP_DERIVATIVE_MAX = {
    kind: {2: BUMP_MAX_ACC[kind], 3: _BUMP_MAX_JERK[kind], 4: _BUMP_MAX_SNAP[kind], 5: fifth}
    for kind, fifth in (("cosine", (2.0 * math.pi) ** 5), ("smooth", 46080.0))
}
#: coefficients (τ⁰ … τ⁵) of P(τ) and of the Hermite terms H_v0, H_a0, H_v1, H_a1 (see cfpath.trajectory.hermite)
_BASIS = np.array([
    [0.0, 0.0, 0.0, 10.0, -15.0, 6.0],
    [0.0, 1.0, 0.0, -6.0, 8.0, -3.0],
    [0.0, 0.0, 0.5, -1.5, 1.5, -0.5],
    [0.0, 0.0, 0.0, -4.0, 7.0, -3.0],
    [0.0, 0.0, 0.0, 0.5, -1.0, 0.5],
])
#: d^n τ^i / dτ^n = _FALLING[n, i] τ^(i − n)
_FALLING = np.array([[math.perm(i, n) if i >= n else 0.0 for i in range(6)] for n in range(6)])


def segment_coefficients(traj: Trajectory) -> np.ndarray:
    """Per segment the coefficients of ``q(τ) − q_k`` in ``τ⁰ … τ⁵`` ``(m, 6, nq)`` (``τ = (t − t_k) / T_k``)."""
    deltas = traj.waypoints[1:] - traj.waypoints[:-1]
    out = _BASIS[0][None, :, None] * deltas[:, None, :]
    if not traj.stops:
        out = out + np.einsum("hi,mhj->mij", _BASIS[1:], traj.boundary_terms)
    return out


def _derivative(coef: np.ndarray, durations: np.ndarray, seg: np.ndarray, tau: np.ndarray, order: int) -> np.ndarray:
    """The ``order``-th time derivative (``order`` <= 5) of the segments ``seg`` ``(n,)`` at ``tau`` ``(n,)`` →
    ``(n, nq)`` (Horner's scheme; one segment without a copy per sample)."""
    one = bool(np.all(seg == seg[0]))
    c = coef[seg[:1]] if one else coef[seg]  # (1 or n, 6, nq)
    T = durations[seg[:1]] if one else durations[seg]
    x = tau[:, None]
    out = c[:, 5] * _FALLING[order, 5] + 0.0 * x
    for i in range(4, order - 1, -1):
        out = out * x + c[:, i] * _FALLING[order, i]
    return out / T[:, None] ** order


def fifth_bound(traj: Trajectory) -> np.ndarray:
    """A rigorous bound of |q⁽⁵⁾| over the trajectory per joint ``(nq,)``: each segment's constant fifth derivative,
    plus every window's ``|a| max|b⁽⁵⁾| / T'⁵``."""
    durations = np.diff(traj.times)
    bound = (np.abs(segment_coefficients(traj)[:, 5, :]) * 120.0 / durations[:, None] ** 5).max(axis=0)
    for w in traj.windows:
        bound = bound + np.abs(w.amplitude) * BUMP_DERIVATIVE_MAX[w.bump][5] / w.period**5
    return bound


def nominal_peaks(traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """The exact peak |q̈| and |q⃛| per joint ``(nq,)`` of a trajectory's segments (its windows left out): per
    segment at its ends and at the real roots in (0, 1) of the next derivative (a quadratic for the acceleration, a
    line for the jerk)."""
    coef = segment_coefficients(traj)  # (m, 6, nq)
    durations = np.diff(traj.times)
    m = len(durations)
    c3, c4, c5 = coef[:, 3], coef[:, 4], coef[:, 5]
    # jerk in τ: 6 c3 + 24 c4 τ + 60 c5 τ²; its roots are the acceleration's extrema; the snap's root −c4 / (5 c5)
    qa, qb, qc = 60.0 * c5, 24.0 * c4, 6.0 * c3
    disc = qb * qb - 4.0 * qa * qc
    with np.errstate(divide="ignore", invalid="ignore"):
        root = np.sqrt(np.maximum(disc, 0.0))
        r1 = np.where(qa != 0.0, (-qb + root) / (2.0 * qa), np.where(qb != 0.0, -qc / qb, 0.0))
        r2 = np.where(qa != 0.0, (-qb - root) / (2.0 * qa), 0.0)
        vertex = np.where(c5 != 0.0, -c4 / (5.0 * c5), 0.0)
    r1 = np.where(disc >= 0.0, r1, 0.0)
    r2 = np.where(disc >= 0.0, r2, 0.0)
    acc = np.zeros(traj.nq)
    jerk = np.zeros(traj.nq)
    seg = np.arange(m)
    for taus, out, order in (((np.zeros((m, traj.nq)), np.ones((m, traj.nq)), r1, r2), acc, 2),
                             ((np.zeros((m, traj.nq)), np.ones((m, traj.nq)), vertex), jerk, 3)):
        for tau in taus:
            tau = np.clip(np.nan_to_num(tau), 0.0, 1.0)  # (m, nq): a root outside [0, 1] clips to an end
            # per joint its own τ: evaluate each joint's polynomial at its τ
            powers = tau[:, None, :] ** np.maximum(np.arange(6) - order, 0)[None, :, None]  # (m, 6, nq)
            value = (powers * _FALLING[order][None, :, None] * coef).sum(axis=1) / durations[seg][:, None] ** order
            np.maximum(out, np.abs(value).max(axis=0), out=out)
    return acc, jerk


def sampled_motion_peaks(traj: Trajectory, samples: int) -> tuple[np.ndarray, np.ndarray]:
    """Rigorous upper bounds of the peak |q̈| and |q⃛| per joint ``(nq,)`` of any trajectory (windows included; the
    jerk only means something where it is bounded, i.e. without cosine windows).

    ``samples`` uniform samples plus both sides of every via time and window edge
    (:func:`cfpath.trajectory.timing._grid`, offsets ε = 1e-9 max(T, 1)); between samples on a smooth piece the
    next-but-one derivative's bound times ``h² / 8``; on the pieces of length ≤ 2ε that touch a via or window edge
    (where a derivative may jump) the next derivative's bound times 2ε.
    """
    t = _grid(traj, samples)
    h = float(np.diff(t).max())
    eps = 2e-9 * max(traj.duration, 1.0)
    _, _, qdd, q3 = derivatives(traj, t)
    jerk, snap = _bounds(traj)
    acc = np.abs(qdd).max(axis=0) + snap * h * h / 8.0 + jerk * eps
    jrk = np.abs(q3).max(axis=0) + fifth_bound(traj) * h * h / 8.0 + snap * eps
    return acc, jrk


@dataclass(frozen=True)
class WindowMotion:
    """The acceleration (and, for the smooth bump, jerk) terms of one window ``[t_s, t_s + T']`` on a grid.

    ``q̈(t_i) = acc[i] + a c2[i]`` and ``q⃛(t_i) = jerk[i] + a c3[i]`` at each grid time inside the window, and between
    samples the peaks exceed the samples by at most ``(acc_allow + |a| acc_gain)`` and ``(jerk_allow + |a|
    jerk_gain)`` (see the module docstring). ``jerk`` is ``None`` for the cosine bump (unbounded jerk: its
    acceleration jumps at the edges are the ``acc`` samples at the grid's ends).
    """

    acc: np.ndarray
    c2: np.ndarray
    acc_allow: np.ndarray
    acc_gain: float
    jerk: np.ndarray | None
    c3: np.ndarray | None
    jerk_allow: np.ndarray | None
    jerk_gain: float

    @classmethod
    def of(cls, nominal: Trajectory, t_s: float, period: float, bump_kind: Bump, n: int) -> WindowMotion:
        """The terms on ``n`` uniform samples over the window plus every via time inside it (from both sides)."""
        times = nominal.times
        durations = np.diff(times)
        t = t_s + period * (np.arange(n) / (n - 1))
        seg = nominal.segment_index(t)
        inner = np.flatnonzero((times[1:-1] > t_s) & (times[1:-1] < t_s + period)) + 1  # via k: segments k-1, k
        if inner.size:
            t = np.concatenate([t, times[inner], times[inner]])
            seg = np.concatenate([seg, inner - 1, inner])
            order = np.lexsort((seg, t))
            t, seg = t[order], seg[order]
        tau = np.clip((t - times[seg]) / durations[seg], 0.0, 1.0)
        h = float(np.diff(t).max())
        coef = segment_coefficients(nominal)
        first, last = int(seg[0]), int(seg[-1])
        # the nominal's snap (24 c4 + 120 c5 τ over T⁴: its extremes at the segments' ends) and fifth derivative
        # (120 c5 / T⁵), exact per segment
        used = slice(first, last + 1)
        c4, c5, T = coef[used, 4, :], coef[used, 5, :], durations[used, None]
        snap = (np.maximum(np.abs(24.0 * c4), np.abs(24.0 * c4 + 120.0 * c5)) / T**4).max(axis=0)
        fifth = (np.abs(c5) * 120.0 / T**5).max(axis=0)
        s = np.clip((t - t_s) / period, 0.0, 1.0)
        derivative_max = BUMP_DERIVATIVE_MAX[bump_kind]
        if bump_kind == "cosine":
            w = 2.0 * math.pi
            c2, c3 = (w * w) * np.cos(w * s), None
        else:
            u, v = s, 1.0 - s
            c2 = 768.0 * u * v * (u * u - 3.0 * u * v + v * v)
            c3 = 768.0 * (1.0 - 12.0 * s + 30.0 * s * s - 20.0 * s**3) / period**3
        c2 = c2 / period**2
        q2 = h * h / 8.0
        acc = _derivative(coef, durations, seg, tau, 2)
        if c3 is None:
            return cls(acc, c2, snap * q2, derivative_max[4] / period**4 * q2, None, None, None, 0.0)
        jerk = _derivative(coef, durations, seg, tau, 3)
        return cls(acc, c2, snap * q2, derivative_max[4] / period**4 * q2, jerk, c3, fifth * q2,
                   derivative_max[5] / period**5 * q2)

    def excess(self, a: np.ndarray, acceleration_limit: np.ndarray,
               jerk_limit: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """Rigorous bounds of the acceleration- and jerk-limit excess per joint inside the window at amplitude
        ``a`` (jerk ``None`` for the cosine bump)."""
        acc = (np.abs(self.acc + self.c2[:, None] * a).max(axis=0) + self.acc_allow + np.abs(a) * self.acc_gain
               - acceleration_limit)
        if self.jerk is None or self.c3 is None or self.jerk_allow is None:
            return acc, None
        jerk = (np.abs(self.jerk + self.c3[:, None] * a).max(axis=0) + self.jerk_allow
                + np.abs(a) * self.jerk_gain - jerk_limit)
        return acc, jerk
