"""Segments with boundary velocities and accelerations: via points that do not stop the arm (issue 16, item 4).

Checked against independent math: finite differences of the evaluated positions, one-sided limits at the vias,
dense samples against the analytic bounds, and the explicit quintic P(τ) for the rest-to-rest form.
"""

from __future__ import annotations

import numpy as np
import pytest

from cfpath.trajectory import Trajectory, Window, timing


@pytest.fixture(scope="module")
def waypoints():
    rng = np.random.default_rng(7)
    return np.cumsum(rng.uniform(-0.8, 0.8, size=(5, 4)), axis=0)


def test_nonstop_vias_are_passed_with_continuous_velocity_and_acceleration(waypoints):
    traj = Trajectory.through(waypoints, 7.0, stop=False)
    assert not traj.stops
    q, qd, qdd = traj(traj.times)
    np.testing.assert_allclose(q, waypoints, atol=1e-12)
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-12)  # rest at start and goal
    np.testing.assert_allclose(qdd[[0, -1]], 0.0, atol=1e-12)
    assert np.abs(qd[1:-1]).max() > 0.1  # the arm keeps moving through the vias
    eps = 1e-9
    for t_via in traj.times[1:-1]:
        left, right = traj(np.array([t_via - eps])), traj(np.array([t_via + eps]))
        for a, b in zip(left, right):
            np.testing.assert_allclose(a, b, atol=1e-6)


def test_derivatives_match_finite_differences(waypoints):
    traj = Trajectory.through(waypoints, 7.0, stop=False).with_windows(
        [Window(2.0, 1.5, np.array([0.1, -0.05, 0.02, 0.0]), "smooth")]
    )
    t = np.linspace(0.01, 6.99, 1501)
    h = 1e-6
    q, qd, qdd = traj(t)
    np.testing.assert_allclose(qd, (traj(t + h)[0] - traj(t - h)[0]) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(qdd, (traj(t + h)[1] - traj(t - h)[1]) / (2 * h), atol=1e-5)
    np.testing.assert_allclose(np.array([traj.position(x) for x in t[::50]]), q[::50], atol=1e-12)
    jerk = timing.derivatives(traj, t)[3]
    fd = (traj(t + 1e-5)[2] - traj(t - 1e-5)[2]) / 2e-5
    away = np.all(np.abs(t[:, None] - np.concatenate([traj.times, [2.0, 3.5]])[None, :]) > 1e-3, axis=1)
    np.testing.assert_allclose(jerk[away], fd[away], atol=1e-3 * np.abs(fd).max())


def test_bounds_hold_at_dense_samples(waypoints):
    traj = Trajectory.through(waypoints, 5.0, stop=False).with_windows(
        [Window(1.0, 2.0, np.array([0.2, 0.1, -0.1, 0.05]), "cosine")]
    )
    t = np.linspace(0.0, 5.0, 20001)
    q, qd, qdd = traj(t)
    assert np.all(np.abs(qd) <= traj.velocity_bound() + 1e-12)
    assert np.all(np.abs(qdd) <= traj.acceleration_bound() + 1e-12)
    rng = np.random.default_rng(3)
    for _ in range(20):
        a, b = np.sort(rng.uniform(0.0, 5.0, 2))
        lower, upper = traj.position_range(a, b)
        inside = (t >= a) & (t <= b)
        assert np.all(q[inside] >= lower - 1e-12) and np.all(q[inside] <= upper + 1e-12)
    jerk_bound, _ = timing._bounds(traj.nominal())
    jerk = timing.derivatives(traj.nominal(), t)[3]
    assert np.all(np.abs(jerk) <= jerk_bound + 1e-9)


def test_rest_to_rest_is_the_papers_quintic_exactly(waypoints):
    traj = Trajectory.through(waypoints, 6.0)
    zero = Trajectory(traj.waypoints, traj.times, (), np.zeros_like(waypoints), np.zeros_like(waypoints))
    assert traj.stops and zero.stops
    t = np.linspace(0.0, 6.0, 999)
    k = traj.segment_index(t)
    tau = (t - traj.times[k]) / (traj.times[k + 1] - traj.times[k])
    P = 6 * tau**5 - 15 * tau**4 + 10 * tau**3
    expected = waypoints[k] + P[:, None] * (waypoints[k + 1] - waypoints[k])
    np.testing.assert_allclose(traj(t)[0], expected, atol=1e-12)
    for a, b in zip(traj(t), zero(t)):
        np.testing.assert_array_equal(a, b)


def test_time_scaling_keeps_a_nonstop_path(waypoints):
    traj = Trajectory.through(waypoints, 7.0, stop=False)
    fast = timing.scaled(traj, 3.5)
    t = np.linspace(0.0, 3.5, 501)
    np.testing.assert_allclose(fast(t)[0], traj(2.0 * t)[0], atol=1e-12)
    np.testing.assert_allclose(fast(t)[1], 2.0 * traj(2.0 * t)[1], atol=1e-10)


def test_boundary_states_are_validated(waypoints):
    with pytest.raises(ValueError, match="velocities must be finite and shaped"):
        Trajectory(waypoints, np.arange(5.0), (), np.zeros((4, 4)))
    bad = np.zeros_like(waypoints)
    bad[1, 2] = np.nan
    with pytest.raises(ValueError, match="accelerations must be finite"):
        Trajectory(waypoints, np.arange(5.0), (), None, bad)


@pytest.mark.parametrize("slot", range(4))
def test_hermite_bounds_are_the_exact_maxima_of_each_basis_term(slot):
    # one segment that starts and ends at the same configuration: only one boundary term moves the arm, so the
    # dense maximum of each derivative must reach the bound (constants exact) and never exceed it (rigorous)
    wp = np.zeros((2, 1))
    v, a = np.zeros((2, 1)), np.zeros((2, 1))
    (v if slot in (0, 2) else a)[0 if slot < 2 else 1, 0] = 0.7
    traj = Trajectory(wp, np.array([0.0, 1.3]), (), v, a)
    t = np.linspace(0.0, 1.3, 200001)
    q, qd, qdd = traj(t)
    jerk = timing.derivatives(traj, t)[3]
    for order, value in enumerate((q, qd, qdd, jerk)):
        bound = traj.boundary_bound(order)[0, 0]
        peak = np.abs(value).max()
        assert peak <= bound * (1 + 1e-9)
        assert peak >= bound * (1 - 1e-4)
