"""A safe stop keeps the robot's acceleration and jerk limits (issue 17 item 4: "brings the arm to a stop within
its limits"): checked by finite differences of the stop's own positions (independent of its analytic derivatives),
on a fast motion whose fixed 0.5 s stop exceeds them."""

from __future__ import annotations

import numpy as np
import pytest

import cfpath
from cfpath.replan.splice import STOP_LADDER, SafeStop, safe_stop


def fd_peaks(stop: SafeStop, n: int = 40001) -> tuple[np.ndarray, np.ndarray]:
    """Peak |q̈| and |q⃛| per joint of ``stop`` from second and third finite differences of its positions."""
    t = np.linspace(0.0, stop.stop_time, n)
    h = t[1] - t[0]
    q = stop(t)[0]
    acc = np.diff(q, 2, axis=0) / h**2
    jerk = np.diff(q, 3, axis=0) / h**3
    return np.abs(acc).max(axis=0), np.abs(jerk).max(axis=0)


@pytest.fixture(scope="module")
def fast():
    """A 1.2 s rest-to-rest quintic of 1 rad on every joint (peak speed 1.56 rad/s)."""
    return cfpath.Trajectory.quintic(np.zeros(3), np.ones(3), 1.2)


def test_short_stop_from_fast_motion_exceeds_and_safe_stop_keeps_limits(fast):
    acc_lim, jerk_lim = np.full(3, 4.2), np.full(3, 30.0)  # 0.5 s: 5.0 rad/s², 55 rad/s³
    t_stop = 0.6  # peak speed, zero acceleration
    naive_acc, naive_jerk = fd_peaks(SafeStop(fast, t_stop, 0.5))
    assert naive_acc.max() > acc_lim[0] and naive_jerk.max() > jerk_lim[0]  # the fixed 0.5 s stop leaves both
    stop, excess = safe_stop(fast, t_stop, 0.5, acc_lim, jerk_lim)
    assert excess <= 0.0 and stop.stop_time > 0.5
    acc, jerk = fd_peaks(stop)
    assert np.all(acc <= acc_lim * (1 + 1e-3)) and np.all(jerk <= jerk_lim * (1 + 1e-3))
    # the shortest candidate of the ladder: the one before it exceeds a limit
    k = [0.5 * f for f in STOP_LADDER].index(stop.stop_time)
    shorter_acc, shorter_jerk = fd_peaks(SafeStop(fast, t_stop, 0.5 * STOP_LADDER[k - 1]))
    assert shorter_acc.max() > acc_lim[0] or shorter_jerk.max() > jerk_lim[0]
    # still a stop along the path: at rest at the end, on the trajectory's path
    q_end, qd_end, _ = stop(stop.stop_time)
    np.testing.assert_allclose(qd_end, 0.0, atol=1e-12)
    path = fast(np.linspace(t_stop, 1.2, 20001))[0]
    assert np.min(np.abs(path - q_end).max(axis=1)) < 1e-3


def test_acceleration_only_when_no_jerk_limit(fast):
    """Without a jerk limit (a cosine reference) only the acceleration limit sets the duration: never longer."""
    acc_lim = np.full(3, 4.2)
    with_jerk, _ = safe_stop(fast, 0.6, 0.5, acc_lim, np.full(3, 30.0))
    acc_only, excess = safe_stop(fast, 0.6, 0.5, acc_lim)
    assert excess <= 0.0 and acc_only.stop_time <= with_jerk.stop_time
    assert fd_peaks(acc_only)[0].max() <= acc_lim[0] * (1 + 1e-3)


def test_unreachable_limits_return_the_least_excess_and_say_by_how_much(fast):
    """The path itself decelerates at ~3.7 rad/s² on the way to its end: no stop keeps 1 rad/s²."""
    stop, excess = safe_stop(fast, 0.6, 0.5, np.full(3, 1.0))
    peaks = [fd_peaks(SafeStop(fast, 0.6, 0.5 * f), 4001)[0].max() for f in STOP_LADDER]
    assert excess > 2.0 and stop.stop_time == 0.5 * STOP_LADDER[int(np.argmin(peaks))]


def test_an_unlimited_joint_does_not_hide_the_others(fast):
    """``inf`` means unlimited: that joint is not checked, the others still set the duration (a NaN excess once
    returned the shortest stop whatever the finite joints needed, or dropped every jerk limit)."""
    finite, _ = safe_stop(fast, 0.6, 0.5, np.full(3, 4.2), np.full(3, 30.0))
    acc_inf, excess = safe_stop(fast, 0.6, 0.5, np.array([4.2, 4.2, np.inf]), np.full(3, 30.0))
    assert excess <= 0.0 and acc_inf.stop_time == finite.stop_time > 0.5
    jerk_inf, excess = safe_stop(fast, 0.6, 0.5, np.full(3, 4.2), np.array([30.0, 30.0, np.inf]))
    assert excess <= 0.0 and jerk_inf.stop_time == finite.stop_time
    free, excess = safe_stop(fast, 0.6, 0.5, np.full(3, np.inf), np.full(3, np.inf))
    assert free.stop_time == 0.5 and excess == -np.inf
