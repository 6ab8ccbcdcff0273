"""Acceleration and jerk limits inside the planner (issue 16): the window's amplitude box keeps them, every plan is
checked against them (the generic defaults included), and the peaks are exact or rigorous.

Checked against independent math: finite differences of positions sampled densely from the returned trajectory
(not the planner's own checker), and the closed-form derivatives of the polynomial segments sampled densely.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import cfpath
import cfpath.trajectory.limit_check as limit_check
from cfpath.planning.window import WindowProblem
from cfpath.trajectory import Trajectory, Window
from cfpath.trajectory._motion import nominal_peaks, sampled_motion_peaks

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks._tasks import random_scene

H = 1e-3  # [s] finite-difference step


def fd_acceleration(traj: Trajectory, h: float = H) -> np.ndarray:
    """Second central differences of the positions on a grid of step ``h`` over the whole trajectory ``(n, nq)``
    (their error is at most h²/12 max|q⁗|; across a cosine window's edge they lie between the two sides' values)."""
    t = np.arange(0.0, traj.duration + 0.5 * h, h)
    q = traj(t)[0]
    return (q[2:] - 2.0 * q[1:-1] + q[:-2]) / (h * h)


def fd_jerk(traj: Trajectory, h: float = 2e-3) -> np.ndarray:
    """Third central differences of the positions ``(n, nq)`` (error ~ h²/4 max|q⁽⁵⁾|)."""
    t = np.arange(0.0, traj.duration + 0.5 * h, h)
    q = traj(t)[0]
    return (q[4:] - 2.0 * q[3:-1] + 2.0 * q[1:-3] - q[:-4]) / (2.0 * h**3)


def analytic_peaks(traj: Trajectory, n: int = 200001) -> tuple[np.ndarray, np.ndarray]:
    """max |q̈| and |q⃛| per joint from cfpath.trajectory.timing.derivatives (its own closed forms) on a dense grid plus
    both sides of every via and window edge (where finite differences smooth a jump out): the peaks a bound must
    reach."""
    from cfpath.trajectory.timing import derivatives

    edges = [*traj.times[1:-1], *(e for w in traj.windows for e in (w.t_start, w.t_end))]
    t = np.concatenate([np.linspace(0.0, traj.duration, n), *[[e - 1e-12, e + 1e-12] for e in edges]])
    _, _, qdd, q3 = derivatives(traj, np.clip(t, 0.0, traj.duration))
    return np.abs(qdd).max(axis=0), np.abs(q3).max(axis=0)


def _plan(robot, task, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", limit_check.MotionLimitWarning)
        return cfpath.plan(robot, task.scene(), task.start, task.goal, task.duration, task.clearance, **kwargs)


# -- exact and rigorous peaks ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("stop", [True, False])
def test_nominal_peaks_are_the_exact_maxima_of_the_segments(ur5, stop):
    """nominal_peaks: the maximum |q̈| and |q⃛| of rest-to-rest and non-stop via segments, against dense samples of the
    trajectory's accelerations and finite differences of them (no sample above, the peak reached within 1e-6)."""
    rng = np.random.default_rng(7)
    points = ur5.home + rng.uniform(-1.0, 1.0, size=(4, ur5.nq))
    traj = Trajectory.through(points, 5.0, stop=stop)
    acc, jerk = nominal_peaks(traj)
    t = np.linspace(0.0, traj.duration, 400001)
    qdd = traj(t)[2]
    dense_acc = np.abs(qdd).max(axis=0)
    dense_jerk = np.abs(np.diff(qdd, axis=0) / np.diff(t)[:, None]).max(axis=0)
    assert np.all(dense_acc <= acc * (1 + 1e-12)) and np.all(acc <= dense_acc * (1 + 1e-6))
    assert np.all(dense_jerk <= jerk * (1 + 1e-6)) and np.all(jerk <= dense_jerk * (1 + 1e-3))
    assert np.all(np.abs(fd_acceleration(traj)).max(axis=0) <= acc + 1e-3)


def test_sampled_peaks_bound_a_trajectory_with_windows(ur5):
    """sampled_motion_peaks: rigorous bounds (no finite difference above them) that are tight (within 1 %) for a
    cosine window (acceleration jumps at its edges) and a smooth one (jerk) on non-stop vias."""
    points = ur5.home + np.array([[0, 0, 0, 0, 0, 0], [0.8, -0.3, 0.5, 0.2, 0, 0.1], [1.2, -0.6, 0.9, 0.0, 0.3, 0.2]])
    base = Trajectory.through(points, 6.0, stop=False)
    amp = np.array([0.05, -0.04, 0.03, 0.02, -0.01, 0.0])
    for bump in ("cosine", "smooth"):
        traj = base.with_windows([Window(3.6, 0.9, amp, bump)])  # across the via at 4 s
        acc, jerk = sampled_motion_peaks(traj, 2001)
        reached_acc, reached_jerk = analytic_peaks(traj)
        assert np.all(np.abs(fd_acceleration(traj, 2e-4)).max(axis=0) <= acc + 1e-4)
        assert np.all(reached_acc <= acc) and np.all(acc <= 1.01 * reached_acc + 1e-6)
        if bump == "smooth":
            assert np.all(np.abs(fd_jerk(traj, 1e-3)).max(axis=0) <= jerk * (1 + 1e-3))
            assert np.all(reached_jerk <= jerk) and np.all(jerk <= 1.01 * reached_jerk + 1e-6)


# -- the window's amplitude box ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("bump", ["cosine", "smooth"])
def test_the_amplitude_box_keeps_the_acceleration_and_jerk_limits(ur5, bump, monkeypatch):
    """Every amplitude in the box of a short window (0.6 s, across a via) keeps the acceleration limit and, for
    the smooth bump, the jerk limit at dense finite differences of the deviated trajectory; the box is tight: an
    amplitude 3 % beyond its bound on a joint exceeds them (closed-form derivatives on both sides of the via and the
    edges, where the jerk jumps)."""
    points = ur5.home + np.array([[0, 0, 0, 0, 0, 0], [0.9, -0.4, 0.6, 0.3, -0.2, 0.4], [1.5, -0.8, 1.0, 0.1, 0.2, 0.6]])
    nominal = Trajectory.through(points, 6.0)  # rest-to-rest: the nominal's jerk jumps at the via
    via = float(nominal.times[1])
    t_s, period = via - 0.25, 0.6
    scene = cfpath.Scene([cfpath.Sphere([3.0, 3.0, 3.0], 0.1)])
    lb, ub = WindowProblem(ur5, scene, nominal, t_s, period, bump, 33).amplitude_box()
    monkeypatch.setattr(limit_check, "ENFORCE_DEFAULTS", False)
    lb0, ub0 = WindowProblem(ur5, scene, nominal, t_s, period, bump, 33).amplitude_box()
    monkeypatch.undo()
    assert np.all(lb >= lb0) and np.all(ub <= ub0) and np.all(ub < 0.5 * ub0)  # the limits bind, both sides
    rng = np.random.default_rng(3)
    for a in [lb, ub, *rng.uniform(lb, ub, size=(6, ur5.nq))]:
        traj = nominal.with_windows([Window(t_s, period, a, bump)])
        assert np.abs(fd_acceleration(traj, 2e-4)).max() <= 5.0 + 1e-3
        if bump == "smooth":
            assert np.abs(fd_jerk(traj, 1e-3)).max() <= 50.0 * (1 + 1e-3)
    for j in range(ur5.nq):
        for side in (lb, ub):
            a = np.zeros(ur5.nq)
            a[j] = 1.03 * side[j]
            traj = nominal.with_windows([Window(t_s, period, a, bump)])
            reached_acc, reached_jerk = analytic_peaks(traj, 20001)
            assert reached_acc.max() > 5.0 or (bump == "smooth" and reached_jerk.max() > 50.0), (j, side[j])


# -- plans ------------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [2, 10])
def test_a_random_scene_that_broke_the_default_now_keeps_it(ur5, seed, monkeypatch):
    """UR5 random scenes (the benchmark's generator, 8 s) whose plan, with the defaults only reported (the code
    before), ran above 5 rad/s² (dense finite differences: seed 2 by 30 %, seed 10 by 2.9×, short cosine windows;
    seed 4, 17 % above before the window solver's optimality check, now stays within them unenforced):
    with the defaults enforced, the plan keeps them (the box sends the window's amplitude elsewhere, or a longer
    layout takes over) and is still certified."""
    task = random_scene(ur5, seed)
    monkeypatch.setattr(limit_check, "ENFORCE_DEFAULTS", False)
    old = _plan(ur5, task)
    monkeypatch.undo()
    assert np.abs(fd_acceleration(old.trajectory)).max() > 1.1 * 5.0
    new = _plan(ur5, task)
    assert np.abs(fd_acceleration(new.trajectory)).max() <= 5.0 * (1 + 1e-3)
    assert new.min_clearance >= task.clearance and not new.limit_check.exceeded()


@pytest.mark.parametrize("fraction", [0.97, 0.5])
def test_a_limit_below_the_returned_peak_is_kept_or_refused(ur5, fraction):
    """The same scene with an acceleration limit 3 % (or 50 %) below the peak of the plan it returned: the planner
    keeps the lower limit (dense finite differences; with the 0.75 s window of this scene the amplitude moves to
    other joints, or a longer window takes over) or refuses with the limit named."""
    task = random_scene(ur5, 4)
    first = _plan(ur5, task)
    peak = float(np.abs(fd_acceleration(first.trajectory)).max())
    tight = ur5.with_limits(acceleration=fraction * peak)
    try:
        p = _plan(tight, task)
    except cfpath.PlanningError as exc:
        assert exc.constraint in ("acceleration_limit", "clearance")
        assert "acceleration" in str(exc)
    else:
        assert np.abs(fd_acceleration(p.trajectory)).max() <= fraction * peak * (1 + 1e-3)
        assert p.min_clearance >= task.clearance


def test_smooth_bump_plans_keep_the_jerk_limit(ur5):
    """With the smooth bump (C²) the jerk limit applies to the whole plan, windows included: a random scene's plan
    keeps 50 rad/s³ and 5 rad/s² at dense finite differences."""
    task = random_scene(ur5, 1)
    p = _plan(ur5, task, bump_kind="smooth")
    assert p.windows and all(w.bump == "smooth" for w in p.windows)
    assert np.abs(fd_jerk(p.trajectory)).max() <= 50.0 * (1 + 1e-3)
    assert np.abs(fd_acceleration(p.trajectory)).max() <= 5.0 * (1 + 1e-3)
    assert p.limit_check.jerk_peak is not None and np.all(p.limit_check.jerk_peak <= 50.0 * (1 + 1e-9))


@pytest.mark.parametrize("stop", [True, False])
def test_a_global_route_is_timed_within_the_acceleration_and_jerk_limits(ur5, stop):
    """route_duration (the fallback's duration through a route's vias) keeps the enforced acceleration and jerk
    limits too, not only the velocity limits: at that duration a short-segment route's trajectory exceeds none
    (dense finite differences), reaches one (closed forms), and plans through it (before, such routes were timed
    for the velocity limits only, up to 1.3× the default acceleration on the benchmark's UR5 walls)."""
    from cfpath.planning import global_route as gr

    wp = ur5.home + np.array([[0, 0, 0, 0, 0, 0], [0.5, -0.2, 0.3, 0, 0, 0], [0.6, -0.25, 0.35, 0.05, 0, 0],
                              [1.2, -0.5, 0.7, 0.1, 0, 0]])
    T = gr.route_duration(ur5, wp, stop=stop)
    traj = Trajectory.through(wp, T, stop=stop)
    acc = np.abs(fd_acceleration(traj, 2e-4)).max()
    jerk = np.abs(fd_jerk(traj, 1e-3)).max()
    speed = (np.abs(traj(np.linspace(0.0, T, 20001))[1]) / ur5.velocity_limit).max()
    assert acc <= 5.0 * (1 + 1e-3) and jerk <= 50.0 * (1 + 1e-3) and speed <= 1.0 + 1e-9
    reached_acc, reached_jerk = analytic_peaks(traj)  # (both sides of the vias, where the jerk jumps)
    assert max(reached_acc.max() / 5.0, reached_jerk.max() / 50.0, speed) >= 0.999  # one of them binds
    assert speed < 0.99  # (this short-segment route is limited by acceleration or jerk, not speed)
    p = gr.plan_through(ur5, cfpath.Scene([]), wp, T * (1 + 1e-6), 0.02, stop=stop)
    assert not p.limit_check.exceeded()


def test_a_nominal_inside_the_margin_keeps_its_own_motion(ur5):
    """A nominal that peaks at 4.999 rad/s² (within the 5 rad/s² default, inside the box's 0.1 % margin) where a
    cosine window's term vanishes (s = 1/4): no amplitude of that joint keeps the margin there, and the box gives
    the joint the nominal's own motion (a = 0) instead of an empty interval (lb > ub: the solver's clipping then
    sent the amplitude to the far side); the other joints keep their intervals."""
    import math

    delta = 4.999 / (10.0 / math.sqrt(3.0))
    nominal = Trajectory.quintic(ur5.home, ur5.home + np.array([delta, 0, 0, 0, 0, 0]), 1.0)
    peak_time = 0.5 - math.sqrt(3.0) / 6.0
    scene = cfpath.Scene([cfpath.Sphere([3.0, 3.0, 3.0], 0.1)])
    lb, ub = WindowProblem(ur5, scene, nominal, peak_time - 0.1, 0.4, "cosine", 33).amplitude_box()
    assert lb[0] == ub[0] == 0.0 and np.all(lb[1:] < 0.0) and np.all(ub[1:] > 0.0)
    assert np.abs(fd_acceleration(nominal, 1e-4)).max() <= 5.0
