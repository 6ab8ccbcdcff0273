"""The batched exact position/velocity extrema of quintic segments with boundary states (issues 13 and 17):
bitwise the numbers of the former per-segment, per-joint ``np.polynomial`` loop (kept here as the reference), and
against dense samples with the rigorous allowance between samples, on random multi-segment trajectories with
degenerate segments (no move, a joint at rest, quintics that reduce to lower degree)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

import cfpath
from cfpath.planning.limits import _unit_roots, polynomial_excess
from cfpath.trajectory._motion import _BASIS


def reference_excess(robot, traj):
    """The former algorithm, verbatim: np.polynomial roots of each segment's and joint's derivatives."""
    pos = np.full(robot.nq, -np.inf)
    vel = np.full(robot.nq, -np.inf)
    deltas = traj.waypoints[1:] - traj.waypoints[:-1]
    durations = traj.times[1:] - traj.times[:-1]
    boundary = traj.boundary_terms
    for k, T in enumerate(durations.tolist()):
        for j in range(robot.nq):
            c = deltas[k, j] * _BASIS[0] + boundary[k, :, j] @ _BASIS[1:]
            p = np.polynomial.Polynomial(c)
            dp, ddp = p.deriv(), p.deriv(2)
            for poly, roots_of, out, scale, upper_limit, lower_limit in (
                    (p, dp, pos, 1.0, robot.upper[j] - traj.waypoints[k, j], robot.lower[j] - traj.waypoints[k, j]),
                    (dp, ddp, vel, 1.0 / T, robot.velocity_limit[j] * T, -robot.velocity_limit[j] * T)):
                roots = roots_of.roots()
                tau = np.concatenate([[0.0, 1.0], roots.real[(np.abs(roots.imag) < 1e-9) & (roots.real > 0.0)
                                                               & (roots.real < 1.0)]])
                values = poly(tau)
                out[j] = max(out[j], float(values.max() - upper_limit) * scale,
                             float(lower_limit - values.min()) * scale)
    return pos, vel


def random_case(rng, nq=6):
    """A random trajectory of 1-6 segments with boundary states and degenerate pieces, and random limits near its
    range (so that the excess is sometimes positive, sometimes negative)."""
    m = int(rng.integers(1, 7))
    wp = rng.uniform(-1.0, 1.0, size=(m + 1, nq))
    v = rng.uniform(-1.5, 1.5, size=(m + 1, nq))
    a = rng.uniform(-4.0, 4.0, size=(m + 1, nq))
    times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.2, 2.0, size=m))])
    if rng.random() < 0.5:
        v[[0, -1]] = 0.0
        a[[0, -1]] = 0.0
    for _ in range(int(rng.integers(0, 4))):
        k, j = int(rng.integers(0, m)), int(rng.integers(0, nq))
        kind = rng.integers(0, 4)
        if kind == 0:  # a joint that does not move in segment k: no displacement, at rest at both ends
            wp[k + 1, j] = wp[k, j]
            v[k:k + 2, j] = 0.0
            a[k:k + 2, j] = 0.0
        elif kind == 1:  # no displacement but boundary velocities (out and back)
            wp[k + 1, j] = wp[k, j]
        elif kind == 2:  # the whole segment stands still
            wp[k + 1] = wp[k]
            v[k:k + 2] = 0.0
            a[k:k + 2] = 0.0
        else:  # every joint at rest at the via k (zero velocity and acceleration)
            v[k] = 0.0
            a[k] = 0.0
    span = np.ptp(wp, axis=0)
    robot = SimpleNamespace(nq=nq, upper=wp.max(axis=0) + rng.uniform(-0.2, 0.3, nq) * span,
                            lower=wp.min(axis=0) - rng.uniform(-0.2, 0.3, nq) * span,
                            velocity_limit=rng.uniform(0.3, 3.0, nq))
    return robot, cfpath.Trajectory(wp, times, (), v, a)


def degenerate_case():
    """Unit-duration segments whose quintics reduce exactly (integer coefficients): q = τ (degree 1, constant
    velocity: a derivative of degree 0, a second derivative all zero), q = 2τ − 2τ² (degree 2: one root of degree 1
    at τ = 0.5), a joint at rest (all zero), and an ordinary quintic."""
    wp = np.array([[0.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.3], [2.0, 0.0, 0.0, -0.4]])
    v = np.array([[1.0, 2.0, 0.0, 0.0], [1.0, -2.0, 0.0, 0.5], [1.0, 2.0, 0.0, 0.0]])
    a = np.array([[0.0, -4.0, 0.0, 0.0], [0.0, -4.0, 0.0, 1.0], [0.0, -4.0, 0.0, 0.0]])
    robot = SimpleNamespace(nq=4, upper=np.array([1.5, 0.4, 0.1, 0.5]), lower=np.array([-0.1, -0.4, -0.1, -0.5]),
                            velocity_limit=np.array([0.9, 1.0, 1.0, 1.0]))
    return robot, cfpath.Trajectory(wp, np.array([0.0, 1.0, 2.0]), (), v, a)


def test_polynomial_excess_is_bitwise_the_former_loop():
    rng = np.random.default_rng(1317)
    cases = [random_case(rng, nq=int(rng.integers(1, 8))) for _ in range(300)] + [degenerate_case()]
    positive = 0
    for robot, traj in cases:
        pos, vel = polynomial_excess(robot, traj)
        ref_pos, ref_vel = reference_excess(robot, traj)
        np.testing.assert_array_equal(pos, ref_pos)
        np.testing.assert_array_equal(vel, ref_vel)
        positive += int(pos.max() > 0.0) + int(vel.max() > 0.0)
    assert 50 < positive < 550  # the limits cut through both ways


def test_polynomial_excess_against_dense_samples():
    """An independent check: samples every h plus the rigorous allowance between them (A h²/8, A h/2 with A the
    acceleration bound) bracket the exact extrema from above, the samples alone from below."""
    rng = np.random.default_rng(17)
    for robot, traj in [random_case(rng) for _ in range(20)] + [degenerate_case()]:
        pos, vel = polynomial_excess(robot, traj)
        t = np.linspace(0.0, traj.duration, 100001)
        q, qd, _ = traj(t)
        h = t[1] - t[0]
        acc = traj.acceleration_bound()
        sampled_pos = np.maximum(q.max(axis=0) - robot.upper, robot.lower - q.min(axis=0))
        sampled_vel = np.abs(qd).max(axis=0) - robot.velocity_limit
        assert np.all(pos >= sampled_pos - 1e-12) and np.all(pos <= sampled_pos + acc * h * h / 8.0 + 1e-12)
        assert np.all(vel >= sampled_vel - 1e-12) and np.all(vel <= sampled_vel + acc * h / 2.0 + 1e-12)


def test_unit_roots_of_reduced_degrees():
    """Roots in (0, 1) of polynomials whose leading coefficients are exactly zero, including all zero."""
    coef = np.array([[[0.5, -1.0, 0.0, 0.0], [-0.25, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 0.0], [3.0, 0.0, 0.0, 0.0],
                      [0.0, 0.0, 0.0, 0.0]]])  # roots 0.5; ±0.5; none; none; (below) 0.2, 0.3, 2
    coef[0, 4] = np.polynomial.polynomial.polyfromroots([0.2, 0.3, 2.0])
    roots = _unit_roots(coef)
    assert roots.shape == (1, 5, 3)
    np.testing.assert_allclose(np.sort(roots[0, 0]), [0.0, 0.0, 0.5])
    np.testing.assert_allclose(np.sort(roots[0, 1]), [0.0, 0.0, 0.5])
    np.testing.assert_array_equal(roots[0, 2:4], 0.0)
    np.testing.assert_allclose(np.sort(roots[0, 4]), [0.0, 0.2, 0.3])
