"""Uniform time scaling, limits against the scale factor, shortest and least-energy durations
(cfpath.trajectory.timing).

Checked against independent math: the chain rule on a re-evaluated trajectory, finite differences of the
acceleration for the jerk, RNEA torques on a dense grid of the scaled trajectory, and an energy integral computed
from scratch for every candidate duration.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from cfpath.trajectory import Trajectory, Window, timing


@pytest.fixture(scope="module")
def paths(arm6):
    start = arm6.home
    goal = np.array([1.2, 0.4, 1.9, 0.0, 0.5, 0.0])
    via = 0.5 * (start + goal) + np.array([0.2, -0.1, 0.0, 0.3, 0.0, 0.1])
    base = Trajectory.through([start, via, goal], 6.0)
    smooth = base.with_windows([Window(1.0, 2.0, np.array([0.05, -0.04, 0.03, 0.1, 0.0, 0.02]), "smooth")])
    cosine = base.with_windows([Window(3.2, 1.8, np.array([0.0, 0.05, -0.03, 0.0, 0.04, 0.0]), "cosine")])
    return {"smooth": smooth, "cosine": cosine}


def _dense(robot, traj, n=20001):
    """Independent dense samples of the trajectory: q, qd, qdd from its own evaluation, jerk by central
    differences of qdd, torques by RNEA."""
    t = np.linspace(0.0, traj.duration, n)
    q, qd, qdd = traj(t)
    jerk = np.gradient(qdd, t, axis=0)
    data = robot.model.createData()
    tau = np.array([pin.rnea(robot.model, data, a, b, c) for a, b, c in zip(q, qd, qdd)])
    return t, q, qd, qdd, jerk, tau


def test_scaling_keeps_the_path_and_scales_the_derivatives(paths):
    traj = paths["cosine"]
    fast = timing.scaled(traj, 4.0)
    k = traj.duration / 4.0
    t_new = np.linspace(0.0, 4.0, 777)
    q1, qd1, qdd1 = fast(t_new)
    q0, qd0, qdd0 = traj(k * t_new)
    np.testing.assert_allclose(q1, q0, atol=1e-12)
    np.testing.assert_allclose(qd1, k * qd0, atol=1e-10)
    np.testing.assert_allclose(qdd1, k * k * qdd0, atol=1e-8)


@pytest.mark.parametrize("kind", ["smooth", "cosine"])
def test_analytic_jerk_matches_finite_differences(paths, kind):
    traj = paths[kind]
    t = np.linspace(0.0, traj.duration, 6001)
    edges = [*traj.times, *(e for w in traj.windows for e in (w.t_start, w.t_end))]  # (jerk jumps at 0 and T too)
    away = np.all(np.abs(t[:, None] - np.array(edges)[None, :]) > 5e-3, axis=1)
    _, _, _, jerk = timing.derivatives(traj, t)
    h = 1e-5
    fd = (traj(t + h)[2] - traj(t - h)[2]) / (2 * h)
    np.testing.assert_allclose(jerk[away], fd[away], atol=1e-4 * max(1.0, np.abs(fd).max()))


@pytest.mark.parametrize("kind", ["smooth", "cosine"])
def test_min_time_holds_every_limit_and_is_tight(arm6, paths, kind):
    traj = paths[kind]
    limits = timing.JointLimits.of(arm6, acceleration=4.0, jerk=40.0)
    T, (name, joint) = timing.min_time(arm6, traj, limits)
    at = timing.scaled(traj, T)
    _, _, qd, qdd, jerk, tau = _dense(arm6, at)
    tol = 1e-9
    assert np.all(np.abs(qd) <= limits.velocity + tol)
    assert np.all(np.abs(qdd) <= limits.acceleration + tol)
    assert np.all(np.abs(tau) <= limits.effort * (1 + 1e-6))
    if kind == "smooth":
        assert np.all(np.abs(jerk) <= limits.jerk * (1 + 1e-3))
    # 3 % faster: the reported limit of the reported joint is exceeded (tightness)
    _, _, qd, qdd, jerk, tau = _dense(arm6, timing.scaled(traj, 0.97 * T))
    value = {"velocity": qd, "acceleration": qdd, "jerk": jerk, "effort": tau}[name][:, joint]
    limit = getattr(limits, name)[joint]
    assert np.abs(value).max() > limit


def test_cosine_bump_is_not_jerk_limited_but_its_jumps_count_as_acceleration(arm6, paths):
    report = timing.limit_report(arm6, paths["cosine"], timing.JointLimits.of(arm6))
    assert not report.jerk_checked and "jerk" not in report.factor
    jumps = timing.acceleration_jumps(paths["cosine"])
    assert np.all(report.peak["acceleration"] >= jumps / 2.0)  # both sides sampled: a jump of J needs |q̈| >= J/2
    assert timing.limit_report(arm6, paths["smooth"], timing.JointLimits.of(arm6)).jerk_checked


def test_effort_limit_sets_the_time_when_it_is_the_tightest(arm6, paths):
    traj = paths["smooth"]
    big = np.full(arm6.nq, 1e6)
    effort = np.abs(timing.limit_report(arm6, traj, timing.JointLimits.of(arm6)).peak["effort"]) * 1.05
    limits = timing.JointLimits(big, big, big, np.maximum(effort, 1e-3))
    T, (name, _) = timing.min_time(arm6, traj, limits)
    assert name == "effort"
    _, _, _, _, _, tau = _dense(arm6, timing.scaled(traj, T))
    assert np.all(np.abs(tau) <= limits.effort * (1 + 1e-4))


def _energy_from_scratch(robot, traj, T, n=6001):
    t, _, qd, _, _, tau = _dense(robot, timing.scaled(traj, T), n)
    return float(np.trapezoid(np.abs(tau * qd).sum(axis=1), t))


def test_energy_of_any_duration_matches_a_fresh_rollout_of_the_reference(arm6, paths):
    traj = paths["smooth"]
    for T in (3.0, 6.0, 11.0):
        expected = _energy_from_scratch(arm6, traj, T)
        assert timing.energy(arm6, traj, [T])[0] == pytest.approx(expected, rel=2e-3)


def test_min_energy_is_the_argmin_of_a_fine_independent_grid(arm6, paths):
    traj = paths["smooth"]
    limits = timing.JointLimits.of(arm6, acceleration=4.0, jerk=40.0)
    t_min, _ = timing.min_time(arm6, traj, limits)
    T_best, E_best = timing.min_energy(arm6, traj, limits, max_duration=4.0 * t_min)
    grid = np.linspace(t_min, 4.0 * t_min, 61)
    energies = np.array([_energy_from_scratch(arm6, traj, T, 3001) for T in grid])
    assert t_min <= T_best <= 4.0 * t_min
    assert E_best <= energies.min() * (1 + 3e-3)
    assert abs(T_best - grid[int(np.argmin(energies))]) <= 2 * (grid[1] - grid[0]) + 1e-9


def test_a_deadline_shorter_than_the_minimum_time_is_refused(arm6, paths):
    limits = timing.JointLimits.of(arm6)
    t_min, _ = timing.min_time(arm6, paths["smooth"], limits)
    with pytest.raises(ValueError, match="shorter than the shortest admissible"):
        timing.min_energy(arm6, paths["smooth"], limits, max_duration=0.5 * t_min)
