"""Quintic segments and companion windows against their closed forms and finite differences."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cfpath import Trajectory, Window, paper_amplitude
from cfpath.trajectory import bump, quintic


def fd(f, t, h=1e-6):
    return (f(t + h) - f(t - h)) / (2 * h)


def test_quintic_is_the_papers_polynomial_and_its_coefficients():
    tau = np.linspace(0, 1, 101)
    p, _dp, _ddp = quintic(tau)
    np.testing.assert_allclose(p, 6 * tau**5 - 15 * tau**4 + 10 * tau**3, atol=1e-14)
    # Eq. 4–8: b3 = 10/tf³ Δ, b4 = −15/tf⁴ Δ, b5 = 6/tf⁵ Δ
    tf, q0, qf = 3.0, 0.2, 1.1
    traj = Trajectory.quintic([q0], [qf], tf)
    t = np.linspace(0, tf, 50)
    d = qf - q0
    expected = q0 + 10 / tf**3 * d * t**3 - 15 / tf**4 * d * t**4 + 6 / tf**5 * d * t**5
    np.testing.assert_allclose(traj(t)[0][:, 0], expected, atol=1e-12)


def test_boundary_conditions_of_every_segment():
    wp = np.array([[0.0, 1.0, -0.5], [0.5, 0.2, 0.0], [1.5, -0.3, 0.4]])
    traj = Trajectory(wp, np.array([0.0, 2.0, 5.0]))
    for k, tk in enumerate(traj.times):
        q, qd, qdd = traj(float(tk))
        np.testing.assert_allclose(q, wp[k], atol=1e-12)
        np.testing.assert_allclose(qd, 0, atol=1e-12)
        np.testing.assert_allclose(qdd, 0, atol=1e-12)


@pytest.mark.parametrize("kind", ["cosine", "smooth"])
def test_derivatives_match_finite_differences_with_windows(kind):
    traj = Trajectory.quintic([0.0, 0.5, -1.0], [1.0, 0.5, 0.3], 4.0).with_windows(
        [Window(1.0, 2.0, np.array([0.1, -0.2, 0.05]), kind), Window(2.5, 1.0, np.array([0.0, 0.1, 0.0]), kind)]
    )
    t = np.concatenate([np.linspace(0.01, 3.99, 97)])
    t = t[np.min(np.abs(t[:, None] - np.array([1.0, 3.0, 2.5, 3.5])), axis=1) > 1e-3]  # not on window edges
    q, qd, qdd = traj(t)
    np.testing.assert_allclose(qd, fd(lambda x: traj(x)[0], t), atol=1e-6)
    np.testing.assert_allclose(qdd, fd(lambda x: traj(x)[1], t), atol=1e-5)
    assert q.shape == qd.shape == qdd.shape == (len(t), 3)


def test_window_is_the_papers_companion_curve_and_its_acceleration_jump_is_measured():
    a, ts, T = np.array([0.3, -0.1]), 1.0, 2.0
    base = Trajectory.quintic([0.0, 0.0], [1.0, 2.0], 4.0)
    traj = base.with_windows([Window(ts, T, a)])
    t = np.linspace(0, 4, 81)
    inside = (t >= ts) & (t <= ts + T)
    expected = base(t)[0] + np.where(inside, 1 - np.cos(2 * np.pi * (t - ts) / T), 0)[:, None] * a
    np.testing.assert_allclose(traj(t)[0], expected, atol=1e-12)
    # zero velocity offset at the edges, but an acceleration jump of 4π²|a|/T'²
    eps = 1e-9
    jump = traj(ts + eps)[2] - traj(ts - eps)[2]
    np.testing.assert_allclose(np.abs(jump), 4 * math.pi**2 * np.abs(a) / T**2, rtol=1e-6)
    np.testing.assert_allclose(traj.windows[0].acceleration_jump, 4 * math.pi**2 * np.abs(a) / T**2)
    np.testing.assert_allclose(traj(ts + eps)[1] - traj(ts - eps)[1], 0, atol=1e-6)


def test_smooth_bump_has_no_acceleration_jump_and_the_same_peak():
    b, _db, ddb = bump(np.array([0.0, 0.5, 1.0]), "smooth")
    np.testing.assert_allclose(b, [0, 2, 0], atol=1e-12)
    np.testing.assert_allclose(ddb[[0, 2]], 0, atol=1e-12)
    w = Window(1.0, 2.0, np.array([0.3]), "smooth")
    traj = Trajectory.quintic([0.0], [1.0], 4.0).with_windows([w])
    jump = traj(1.0 + 1e-9)[2] - traj(1.0 - 1e-9)[2]
    assert abs(jump[0]) < 1e-6 and w.acceleration_jump[0] == 0


def test_literal_scalar_amplitude_only_slides_along_the_joint_space_line():
    start, goal = np.array([0.0, 1.0, 0.5]), np.array([1.0, 0.0, 0.5])
    a = paper_amplitude(0.2, start, goal)
    np.testing.assert_allclose(a, 0.2 * (goal - start))
    traj = Trajectory.quintic(start, goal, 2.0).with_windows([Window(0.5, 1.0, a)])
    q = traj(np.linspace(0, 2, 41))[0]
    # every configuration stays on the line start + λ (goal − start); the joint with no displacement never moves
    lam = (q[:, 0] - start[0]) / (goal[0] - start[0])
    np.testing.assert_allclose(q, start + lam[:, None] * (goal - start), atol=1e-12)
    np.testing.assert_allclose(q[:, 2], 0.5)


@pytest.mark.parametrize("kind", ["cosine", "smooth"])
def test_bounds_dominate_dense_samples_and_are_tight_for_a_lone_bump(kind):
    traj = Trajectory.quintic([0.0, 0.5], [1.0, -0.5], 3.0).with_windows([Window(0.5, 1.5, np.array([0.2, 0.3]), kind)])
    _, qd, qdd = traj(np.linspace(0, 3, 30001))
    assert np.all(np.abs(qd).max(axis=0) <= traj.velocity_bound() + 1e-12)
    assert np.all(np.abs(qdd).max(axis=0) <= traj.acceleration_bound() + 1e-12)
    # a bump on a joint that does not move: the bounds are its exact maxima
    lone = Trajectory.quintic([0.0], [0.0], 3.0).with_windows([Window(0.5, 1.5, np.array([0.2]), kind)])
    _, qd, qdd = lone(np.linspace(0.5, 2.0, 300001))
    np.testing.assert_allclose(np.abs(qd).max(), lone.velocity_bound()[0], rtol=1e-6)
    np.testing.assert_allclose(np.abs(qdd).max(), lone.acceleration_bound()[0], rtol=1e-6)


def test_through_via_points_and_sampling():
    traj = Trajectory.through([[0.0], [1.0], [0.5]], 3.0)
    assert traj.times[0] == 0 and traj.times[-1] == 3.0
    np.testing.assert_allclose(traj(traj.times[1])[0], [1.0])
    t, q, _qd, _qdd = traj.sample(0.01)
    assert t[-1] == pytest.approx(3.0) and q.shape == (len(t), 1)


def test_invalid_inputs_are_rejected_with_context():
    with pytest.raises(ValueError, match="strictly increase"):
        Trajectory(np.zeros((2, 2)), np.array([0.0, 0.0]))
    with pytest.raises(ValueError, match="period"):
        Window(0.0, -1.0, np.zeros(2))
    with pytest.raises(ValueError, match="outside the trajectory"):
        Trajectory.quintic([0.0], [1.0], 1.0).with_windows([Window(0.5, 1.0, np.zeros(1))])
    with pytest.raises(ValueError, match=r"amplitude must have shape \(2,\)"):
        Trajectory.quintic([0.0, 0.0], [1.0, 1.0], 1.0).with_windows([Window(0.1, 0.5, np.zeros(3))])
    with pytest.raises(ValueError, match="bump"):
        Window(0.0, 1.0, np.zeros(1), "square")


def random_trajectory(rng: np.random.Generator, nq: int) -> Trajectory:
    """1–3 random segments through normal waypoints, with 0–2 random windows of either bump."""
    m = int(rng.integers(1, 4))
    waypoints = rng.normal(size=(m + 1, nq))
    times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 3.0, size=m))])
    windows = []
    for _ in range(int(rng.integers(0, 3))):
        t0 = rng.uniform(0.0, 0.7 * times[-1])
        windows.append(Window(t0, rng.uniform(0.1, times[-1] - t0), rng.normal(size=nq),
                              str(rng.choice(["cosine", "smooth"]))))
    return Trajectory(waypoints, times, tuple(windows))


def test_scalar_position_and_positions_velocities_are_the_same_as_the_vectorised_evaluation():
    rng = np.random.default_rng(8)
    for _ in range(50):
        traj = random_trajectory(rng, 6)
        times, windows = traj.times, traj.windows
        probes = [*rng.uniform(-1.0, times[-1] + 1.0, size=20), *times, *(w.t_start for w in windows),
                  *(w.t_end for w in windows)]
        for t in probes:
            np.testing.assert_allclose(traj.position(t), traj(t)[0], rtol=1e-12, atol=1e-12)
        q, qd, _ = traj(np.array(probes))
        q2, qd2 = traj.positions_velocities(np.array(probes))
        np.testing.assert_array_equal(q, q2)
        np.testing.assert_array_equal(qd, qd2)


def test_position_range_contains_dense_samples_and_is_tight_without_windows():
    rng = np.random.default_rng(9)
    for _ in range(40):
        traj = random_trajectory(rng, 4)
        times, windows = traj.times, traj.windows
        for t_start, t_end in [(0.0, times[-1]), tuple(np.sort(rng.uniform(-0.5, times[-1] + 0.5, 2)))]:
            lower, upper = traj.position_range(t_start, t_end)
            q = traj(np.linspace(t_start, t_end, 20001))[0]
            assert np.all(q >= lower - 1e-12) and np.all(q <= upper + 1e-12)
            if not windows:  # monotone segments: the range is attained
                np.testing.assert_allclose(lower, q.min(axis=0), atol=1e-12)
                np.testing.assert_allclose(upper, q.max(axis=0), atol=1e-12)


def test_one_moving_segment_is_the_quintic_through_its_boundary_states():
    """A segment from a moving state (velocity and acceleration) to rest, with a window: its positions,
    velocities and accelerations (evaluated in the power basis) are those of the degree-5 polynomial solved here
    from the six boundary conditions per joint (np.polynomial), plus the window's bump, at times inside and
    outside [0, T] (at rest there), and position() agrees."""
    rng = np.random.default_rng(5)
    for _ in range(20):
        nq, T = 6, float(rng.uniform(0.5, 6.0))
        q0, q1 = rng.uniform(-3.0, 3.0, nq), rng.uniform(-3.0, 3.0, nq)
        v0, a0 = rng.normal(size=nq), 3.0 * rng.normal(size=nq)
        w = Window(0.2 * T, 0.5 * T, 0.1 * rng.normal(size=nq), "smooth")
        traj = Trajectory(np.array([q0, q1]), np.array([0.0, T]), (w,), np.array([v0, np.zeros(nq)]),
                          np.array([a0, np.zeros(nq)]))
        t = np.concatenate([[-0.3, 0.0, T, T + 0.4], rng.uniform(0.0, T, 40)])
        q, qd, qdd = traj(t)
        b, db, ddb = bump((t - w.t_start) / w.period, "smooth")
        x = np.clip(t, 0.0, T)
        inside = (t >= 0.0) & (t <= T)
        for j in range(nq):
            # q(0) = q0, q'(0) = v0, q''(0) = a0, q(T) = q1, q'(T) = q''(T) = 0 in the monomials t^0 … t^5
            rows = [[T**k if d == 0 else (k * T ** (k - 1) if d == 1 else k * (k - 1) * T ** max(k - 2, 0))
                     for k in range(6)] for d in range(3)]
            A = np.array([[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], [0, 0, 2, 0, 0, 0], *rows], dtype=float)
            p = np.polynomial.Polynomial(np.linalg.solve(A, [q0[j], v0[j], a0[j], q1[j], 0.0, 0.0]))
            scale = 1.0 + np.abs(p.coef).max() * max(T, 1.0) ** 5
            np.testing.assert_allclose(q[:, j], p(x) + b * w.amplitude[j], atol=1e-12 * scale)
            np.testing.assert_allclose(qd[:, j], np.where(inside, p.deriv()(x), 0.0) + db / w.period * w.amplitude[j],
                                       atol=1e-12 * scale)
            np.testing.assert_allclose(qdd[:, j], np.where(inside, p.deriv(2)(x), 0.0)
                                       + ddb / w.period**2 * w.amplitude[j], atol=1e-11 * scale)
        for s in t[:8]:
            np.testing.assert_allclose(traj.position(s), traj(s)[0], rtol=1e-12, atol=1e-12)
