"""The pieces of :mod:`cfpath.trajectory`: the quintic P (Eq. 9–10), the quintic Hermite terms that carry boundary
velocities and accelerations, the companion bumps (Eq. 12) with their analytic maxima, and the avoidance
:class:`Window` (Eq. 11). See :mod:`cfpath.trajectory` for the formulas and the choice between the bumps; everything
here is re-exported there."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..errors import InvalidArgument

__all__ = ["BUMP_MAX_ACC", "BUMP_MAX_VEL", "HERMITE_ACCELERATION_MAX", "HERMITE_VELOCITY_MAX", "POWER_BASIS",
           "QUINTIC_MAX_ACC", "QUINTIC_MAX_VEL", "Bump", "Window", "bump", "hermite", "hermite_values",
           "paper_amplitude", "power_coefficients", "power_evaluate", "quintic", "sample_times"]

Bump = Literal["cosine", "smooth"]

#: max over τ ∈ [0, 1] of |P'(τ)| and |P''(τ)| for the quintic (at τ = 1/2 and τ = 1/2 ± √3/6).
QUINTIC_MAX_VEL = 1.875
QUINTIC_MAX_ACC = 10.0 / math.sqrt(3.0)
#: max over s ∈ [0, 1] of |b'(s)| and |b''(s)| for each bump.
#: (smooth: b' = 384 s²(1−s)²(1−2s) peaks at 1 − 2s = 1/√5; b'' = 768 s(1−s)(1 − 5s + 5s²) peaks at s = 1/2.)
BUMP_MAX_VEL = {"cosine": 2.0 * math.pi, "smooth": 384.0 / (25.0 * math.sqrt(5.0))}
BUMP_MAX_ACC = {"cosine": 4.0 * math.pi**2, "smooth": 48.0}
#: max over τ ∈ [0, 1] of the n-th derivative (n = 0 … 4) of the quintic Hermite basis functions that carry the
#: boundary velocities (H_v: τ − 6τ³ + 8τ⁴ − 3τ⁵ and its mirror −4τ³ + 7τ⁴ − 3τ⁵) and accelerations (H_a:
#: (τ² − 3τ³ + 3τ⁴ − τ⁵)/2 and its mirror (τ³ − 2τ⁴ + τ⁵)/2), from their critical points, rounded up.
HERMITE_VELOCITY_MAX = (0.19754, 1.0, 3.9403, 36.0, 192.0)
HERMITE_ACCELERATION_MAX = (0.017281, 0.067788, 1.0, 9.0, 36.0)

#: the constants of H_v0 and H_v1 (rows) in :func:`hermite`'s shared evaluation, and of their derivatives
_HV_C0, _HV_C1 = np.array([[-6.0], [-4.0]]), np.array([[8.0], [7.0]])
_DHV_C0, _DHV_C1 = np.array([[-18.0], [-12.0]]), np.array([[32.0], [28.0]])
#: the quintic P (row 0) and the four Hermite basis functions of :func:`hermite` (rows 1–4) in the power basis
#: τ⁰ … τ⁵ (columns)
POWER_BASIS = np.array([
    [0.0, 0.0, 0.0, 10.0, -15.0, 6.0],
    [0.0, 1.0, 0.0, -6.0, 8.0, -3.0],
    [0.0, 0.0, 0.5, -1.5, 1.5, -0.5],
    [0.0, 0.0, 0.0, -4.0, 7.0, -3.0],
    [0.0, 0.0, 0.0, 0.5, -1.0, 0.5],
])
POWER_BASIS.setflags(write=False)

def hermite(tau: np.ndarray, second: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """The four quintic Hermite basis functions that carry boundary velocities and accelerations, and their first
    two derivatives with respect to τ (τ clipped to [0, 1]); each returned array is ``(4, len(τ))``, rows
    ``H_v0, H_a0, H_v1, H_a1`` (the second derivatives None unless ``second``).

    A segment of duration T from state ``(q0, v0, a0)`` to ``(q1, v1, a1)`` is
    ``q0 + (q1 − q0) P(τ) + T v0 H_v0 + T² a0 H_a0 + T v1 H_v1 + T² a1 H_a1``; with zero velocities and
    accelerations it is the paper's rest-to-rest quintic (Eq. 9–10).
    """
    s = np.minimum(np.maximum(tau, 0.0), 1.0)
    s2 = s * s
    s3 = s2 * s
    # H_v0 and H_v1 (and their derivatives) share their operations but for the constants: both at once, the same
    # operations in the same order per row (s3 (−6 + s (8 − 3 s)) and s3 (−4 + s (7 − 3 s)), ...)
    v = s3 * (_HV_C0 + s * (_HV_C1 - 3.0 * s))
    dv = s2 * (_DHV_C0 + s * (_DHV_C1 - 15.0 * s))
    five_s = 5.0 * s
    h = np.array([
        s + v[0],
        0.5 * s2 * (1.0 + s * (-3.0 + s * (3.0 - s))),
        v[1],
        0.5 * s3 * (1.0 + s * (-2.0 + s)),
    ])
    dh = np.array([
        1.0 + dv[0],
        0.5 * s * (2.0 + s * (-9.0 + s * (12.0 - five_s))),
        dv[1],
        0.5 * s2 * (3.0 + s * (-8.0 + five_s)),
    ])
    if not second:
        return h, dh, None
    ddh = np.array([
        s * (-36.0 + s * (96.0 - 60.0 * s)),
        0.5 * (2.0 + s * (-18.0 + s * (36.0 - 20.0 * s))),
        s * (-24.0 + s * (84.0 - 60.0 * s)),
        0.5 * s * (6.0 + s * (-24.0 + 20.0 * s)),
    ])
    return h, dh, ddh


def hermite_values(tau: float) -> np.ndarray:
    """The four basis functions of :func:`hermite` at one τ (clipped to [0, 1]) ``(4,)``: the same numbers (the
    same operations in the same order, on Python floats), without numpy's per-call overhead."""
    s = min(max(float(tau), 0.0), 1.0)
    s2 = s * s
    s3 = s2 * s
    return np.array([
        s + s3 * (-6.0 + s * (8.0 - 3.0 * s)),
        0.5 * s2 * (1.0 + s * (-3.0 + s * (3.0 - s))),
        s3 * (-4.0 + s * (7.0 - 3.0 * s)),
        0.5 * s3 * (1.0 + s * (-2.0 + s)),
    ])


def power_coefficients(delta: np.ndarray, boundary: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One segment's ``q(τ) − q_0`` in the power basis ``τ¹ … τ⁵`` ``(5, nq)`` (the quintic of displacement
    ``delta`` ``(nq,)`` plus the Hermite terms of ``boundary`` ``(4, nq)``: ``T v0, T² a0, T v1, T² a1``), its
    τ-derivative's ``τ⁰ … τ⁴`` and its second's ``τ⁰ … τ³`` (read-only)."""
    c = POWER_BASIS[0, 1:, None] * delta[None, :] + POWER_BASIS[1:, 1:].T @ boundary
    d = c * np.arange(1.0, 6.0)[:, None]
    dd = d[1:] * np.arange(1.0, 5.0)[:, None]
    for arr in (c, d, dd):
        arr.setflags(write=False)
    return c, d, dd


def power_evaluate(coefficients: tuple[np.ndarray, np.ndarray, np.ndarray], start: np.ndarray, tt: np.ndarray,
                   inv_T: float, duration: float, acceleration: bool):
    """``(q, qd, qdd)`` ``(n, nq)`` at the times ``tt`` [s] of the segment of :func:`power_coefficients` starting at
    ``start``, of duration ``1 / inv_T`` = ``duration`` [s], by Horner's scheme (τ clipped to [0, 1]: at rest
    before and after; ``qdd`` None unless ``acceleration``)."""
    c, d, dd = coefficients
    x = np.minimum(np.maximum(tt * inv_T, 0.0), 1.0)[:, None]
    q = c[4] * x
    for k in (3, 2, 1, 0):
        q += c[k]
        q *= x
    q += start
    qd = d[4] * x
    for k in (3, 2, 1):
        qd += d[k]
        qd *= x
    qd += d[0]
    qdd = None
    if acceleration:
        qdd = dd[3] * x
        for k in (2, 1):
            qdd += dd[k]
            qdd *= x
        qdd += dd[0]
    if tt.size and (tt.min() < 0.0 or tt.max() > duration):  # before and after: at rest
        moving = ((tt >= 0.0) & (tt <= duration))[:, None]
        qd *= moving
        if qdd is not None:
            qdd *= moving
    qd *= inv_T
    if qdd is not None:
        qdd *= inv_T * inv_T
    return q, qd, qdd

def sample_times(duration: float, dt: float) -> np.ndarray:
    """The uniform grid ``0, dt, 2dt, …`` [s] up to and including ``duration`` (appended if ``dt`` does not divide
    it), for every trajectory's ``sample``."""
    if not (math.isfinite(dt) and dt > 0.0):
        raise InvalidArgument(f"dt must be a finite number > 0 s, got {dt}")
    t = np.arange(math.floor(duration / dt + 1e-9) + 1) * dt
    if duration - t[-1] > 1e-9 * max(1.0, duration):
        t = np.append(t, duration)
    return t


def quintic(tau: np.ndarray, second: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """P(τ) = 6τ⁵ − 15τ⁴ + 10τ³ and its first two derivatives with respect to τ (τ clipped to [0, 1]; the second
    None unless ``second``)."""
    s = np.minimum(np.maximum(tau, 0.0), 1.0)
    one_minus = 1.0 - s
    s2 = s * s
    p = s2 * s * (10.0 + s * (-15.0 + 6.0 * s))
    dp = 30.0 * s2 * one_minus * one_minus
    ddp = 60.0 * s * one_minus * (1.0 - 2.0 * s) if second else None
    return p, dp, ddp


def bump(s: np.ndarray, kind: Bump = "cosine") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Companion bump b(s) and its first two derivatives with respect to s; zero outside ``0 <= s <= 1``.

    Args:
        s: Normalised window time.
        kind: ``"cosine"`` (1 − cos 2πs, Eq. 12) or ``"smooth"`` (128 s³(1 − s)³).
    """
    if kind not in ("cosine", "smooth"):
        raise InvalidArgument(f"bump kind must be 'cosine' or 'smooth', got {kind!r}")
    s = np.asarray(s, dtype=float)
    inside = (s >= 0.0) & (s <= 1.0)
    b, db, ddb = _bump_inside(s, kind)
    assert ddb is not None  # (asked for)
    return np.where(inside, b, 0.0), np.where(inside, db, 0.0), np.where(inside, ddb, 0.0)


def _bump_inside(s: np.ndarray, kind: Bump, second: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """:func:`bump` with ``s`` clipped to [0, 1]: exact inside the window; outside it ``b = 0``, ``b' ≈ 0`` (to
    round-off) and, for the cosine, ``b'' ≠ 0`` — callers mask ``b'`` and ``b''`` (None unless ``second``)."""
    u = np.minimum(np.maximum(s, 0.0), 1.0)
    if kind == "cosine":
        w = 2.0 * math.pi
        c = np.cos(w * u)
        return 1.0 - c, w * np.sin(w * u), (w * w) * c if second else None
    v = 1.0 - u
    uv = u * v
    return (128.0 * uv**3, 384.0 * uv * uv * (v - u),
            768.0 * uv * (u * u - 3.0 * uv + v * v) if second else None)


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
            raise InvalidArgument(f"window needs a finite t_start and period > 0 s, got t_start={self.t_start}, period={self.period}")
        if amp.ndim != 1 or not np.isfinite(amp).all():
            raise InvalidArgument(f"window amplitude must be a finite 1-D vector [rad], got {self.amplitude!r}")
        if self.bump not in ("cosine", "smooth"):
            raise InvalidArgument(f"window bump must be 'cosine' or 'smooth', got {self.bump!r}")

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


Window.__module__ = "cfpath.trajectory"  # its public home (pickles and reprs name it there)
