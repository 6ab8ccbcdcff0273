"""Closed-loop replanning around a moving obstacle (issue 17, item 3), seeded; the executed clearance is measured
against the true obstacle at the true times, and checked here by independent Coal queries."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import cfpath
from cfpath.replan import SafeStop, observe
from cfpath.replan.replanner import _clear_certificate, _running

from .test_moving import dense_moving

GOAL = np.array([1.2, 0.4, 1.9, 0.0, 0.5, 0.0])
T = 5.0
D0 = 0.05


@pytest.fixture(scope="module")
def crossing(arm6):
    """A sphere crossing the nominal tool path at 0.2 m/s, and a plan made against it frozen where it is at t = 0
    (the static plan, which collides)."""
    nominal = cfpath.Trajectory.quintic(arm6.home, GOAL, T)
    mid = arm6.tool_position(nominal(0.5 * T)[0])
    v = np.array([0.0, 0.2, 0.0])
    truth = cfpath.Scene([cfpath.Sphere(mid - v * 0.5 * T, 0.05, name="ball", motion=cfpath.Linear(velocity=v))])
    frozen = cfpath.Scene([cfpath.Sphere(mid - v * 0.5 * T, 0.05, name="ball")])
    static = cfpath.plan(arm6, frozen, arm6.home, GOAL, T, D0, bump_kind="smooth")
    return dataclasses.replace(static, scene=truth)


def test_replanning_clears_a_crossing_sphere_the_static_plan_hits(arm6, crossing):
    controller = cfpath.ComputedTorque(arm6)
    static = cfpath.simulate(crossing, controller)
    assert static.metrics.min_clearance < 0.0  # the static plan collides with the moving sphere
    rollout = cfpath.simulate(crossing, controller, replan=cfpath.Replanner(period=0.05))
    report = rollout.replan
    assert report.replans >= 1 and report.replans + report.held >= 80 and report.failures == 0
    assert 0.0 < report.replan_time(50) <= report.replan_time(99)
    assert 0.0 < report.replan_time(50, cpu=True) <= report.replan_time(99, cpu=True)  # CPU time recorded too
    planned = [e.wall_time for e in report.events if e.outcome not in ("idle", "held")]
    assert len(planned) == report.replans + report.failures
    assert report.replan_time(100, planned=True) == max(planned)  # a held majority does not hide the plans
    # executed clearance >= d0 − what the tracking error can move the robot's surface by
    slack = float(crossing.scene.checker(arm6).reach @ rollout.metrics.joint_error_max)
    assert rollout.metrics.min_clearance >= D0 - slack - 1e-6
    # independently: the executed path against the true sphere at the true times
    t = rollout.t[::20]
    exec_traj = _Samples(rollout.t, rollout.q)
    dense = dense_moving(arm6, crossing.scene, exec_traj, t).min()
    assert dense >= D0 - slack - 1e-6
    np.testing.assert_allclose(dense, rollout.clearance[::2].min(), atol=5e-3)
    # the reference the rollout tracked is continuous in q, q̇, q̈ (spliced from moving states)
    ref = report.trajectory
    for e in report.events[:5]:
        left, right = ref(e.t - 1e-7), ref(e.t + 1e-7)
        for k, (a, b) in enumerate(zip(left, right)):
            np.testing.assert_allclose(a, b, atol=[1e-6, 1e-4, 1e-2][k])


class _Samples:
    """An executed path as a callable trajectory (positions at the rollout's samples)."""

    def __init__(self, t, q):
        self.t, self.q = t, q

    def __call__(self, t):
        idx = np.searchsorted(self.t, t).clip(0, len(self.t) - 1)
        return self.q[idx], None, None


def test_noisy_late_sensing_is_seeded_and_reproducible(arm6, crossing):
    sensing = cfpath.Sensing(position_noise=0.002, velocity_noise=0.01, latency=0.02, seed=5)
    replanner = cfpath.Replanner(period=0.1, sensing=sensing)
    a = replanner.run(crossing, 3.0)
    b = replanner.run(crossing, 3.0)
    assert [e.outcome for e in a.events] == [e.outcome for e in b.events]
    t = np.linspace(0.0, 3.0, 301)
    np.testing.assert_array_equal(a.trajectory(t)[0], b.trajectory(t)[0])
    with pytest.raises(ValueError, match="seed"):
        cfpath.Sensing(position_noise=0.01)


def test_observation_predicts_constant_velocity_from_the_late_state(crossing):
    truth = crossing.scene
    sensing = cfpath.Sensing(latency=0.1)
    predicted = observe(truth, 2.0, sensing, None)
    ball, seen = truth.obstacles[0], predicted.obstacles[0]
    # on the prediction's clock (0 at t = 2 s), the ball is where it truly is (constant velocity: exact)
    np.testing.assert_allclose(seen.center, np.array(ball.center) + np.array(ball.motion.velocity) * 2.0, atol=1e-9)
    np.testing.assert_allclose(seen.motion.velocity, ball.motion.velocity, atol=1e-6)
    held = observe(truth, 2.0, sensing, None, horizon=0.5)
    # a horizon holds the prediction 0.5 s after the observation (at 1.9 s): at t = 1 s on its clock it stops
    assert isinstance(held.obstacles[0].motion, cfpath.Waypoints)
    np.testing.assert_allclose(held.obstacles[0].motion.centre(1.0), held.obstacles[0].motion.centre(0.4), atol=1e-12)


def test_a_failing_replan_stops_the_arm_safely_along_its_path(arm6, crossing):
    report = cfpath.Replanner(period=0.25, clearance=0.3).run(crossing, 2.0)  # d0 = 0.3 m: every replan fails
    outcomes = [e.outcome for e in report.events]
    assert report.replans == 0 and report.stops == 1 and "stopped" in outcomes
    stop_event = report.events[outcomes.index("stopped")]
    assert "clearance" in stop_event.detail
    ref, t_s = report.trajectory, stop_event.t
    for a, b in zip(ref(t_s - 1e-7), ref(t_s + 1e-7)):  # no jump where the stop begins
        np.testing.assert_allclose(a, b, atol=1e-4)
    t = np.linspace(t_s, t_s + 0.6, 601)
    q, qd, _ = ref(t)
    # on the path parameter s(τ), every joint's velocity is the path's scaled by ṡ ∈ [0, 1]: never faster
    tau = np.clip(t - t_s, 0.0, 0.5)
    s = tau - tau**3 / 0.25 + tau**4 / (2 * 0.125)
    q_path, qd_path, _ = crossing.trajectory(t_s + s)
    np.testing.assert_allclose(q, q_path, atol=1e-12)
    assert np.all(np.abs(qd) <= np.abs(qd_path) + 1e-12)
    assert np.all(qd[t >= t_s + 0.5] == 0.0)  # at rest after the stop time
    path = crossing.trajectory(np.linspace(t_s, t_s + 0.25, 2001))[0]  # the stop stays on the current path
    gaps = np.min(np.linalg.norm(q[:, None, :] - path[None, :, :], axis=2), axis=1)
    assert gaps.max() < 1e-3
    assert np.all(np.abs(qd) <= arm6.velocity_limit)


def test_safe_stop_matches_finite_differences(crossing):
    stop = SafeStop(crossing.trajectory, 1.0, 0.5)
    t = np.linspace(0.01, 0.49, 97)
    h = 1e-6
    _, qd, qdd = stop(t)
    np.testing.assert_allclose(qd, (stop(t + h)[0] - stop(t - h)[0]) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(qdd, (stop(t + h)[1] - stop(t - h)[1]) / (2 * h), atol=1e-4)


def test_the_running_reference_is_kept_only_while_it_clears_the_prediction(arm6, crossing):
    piece = _running(crossing.trajectory, 1.0)
    far = cfpath.Scene([cfpath.Sphere([2.0, 2.0, 2.0], 0.05, motion=cfpath.Linear(velocity=[0.0, 0.0, 0.01]))])
    assert _clear_certificate(arm6, far, piece, 1.0, T, D0) is not None
    assert _clear_certificate(arm6, observe(crossing.scene, 1.0, cfpath.Sensing(), None), piece, 1.0, T, D0) is None


def test_widened_layouts_last_at_least_the_minimum_window():
    """Replans widen short windows about their middle, inside the trajectory, and merge the ones that then overlap;
    a layout that becomes equal to an earlier one is not tried twice."""
    from cfpath.replan.strategy import WidenedLayouts, _widened

    a, b = frozenset({0}), frozenset({1})
    spans = [(0.01, 0.02, a, 0.02), (2.0, 1.0, b, 2.5), (2.9, 0.05, a, 2.92)]
    out = _widened(spans, 0.5, 3.0)
    # the first: 0.5 s from 0 (its middle 0.02 s is too close to the start to centre it); the third overlaps the
    # second once widened (2.5 .. 3.0 s, kept inside the 3 s trajectory): they become one window serving both
    assert out == [(0.0, 0.5, a, 0.02), (2.0, 1.0, a | b, 2.5)]
    assert all(0.0 <= s[0] and s[0] + s[1] <= 3.0 + 1e-12 and s[1] >= 0.5 for s in out)
    assert _widened([(1.0, 0.8, a, 1.4)], 0.5, 3.0) == [(1.0, 0.8, a, 1.4)]  # long enough: as it is

    def inner(encounters, duration, period, scale, mode):
        yield [(1.0, 0.25, a, 1.0)], None
        yield [(1.0625, 0.125, a, 1.0)], 0.01  # widened: the same window as the first layout's
        yield [(0.0, duration, a, 1.5)], 0.01

    layouts = list(WidenedLayouts(inner, 0.5)([], 3.0, None, 2.0, "optimised"))
    assert [spans for spans, _ in layouts] == [[(0.875, 0.5, a, 1.0)], [(0.0, 3.0, a, 1.5)]]
    # a user period or fixed mode: the windows are the user's
    assert next(iter(WidenedLayouts(inner, 0.5)([], 3.0, 0.01, 2.0, "optimised")))[0] == [(1.0, 0.25, a, 1.0)]
