"""Holding the running reference while its certificate still holds against a new prediction (issue 17): the drift
bound between two predictions against independent geometry, the hold rule against dense Coal checks, and the
replanner's held periods against their own predictions."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import cfpath
from cfpath.geometry.moving import drift, shifted
from cfpath.replan import observe
from cfpath.replan.hold import _Certified

from .test_moving import dense_moving

GOAL = np.array([1.2, 0.4, 1.9, 0.0, 0.5, 0.0])
T = 5.0
D0 = 0.05


def _centre(ob, t: np.ndarray) -> np.ndarray:
    """The centre of a translating obstacle at times ``t`` by hand: c + v t, or linear interpolation."""
    motion = ob.motion
    if isinstance(motion, cfpath.Waypoints):
        return np.stack([np.interp(t, motion.times, motion.positions[:, i]) for i in range(3)], axis=1)
    return np.asarray(ob.center)[None, :] + np.multiply.outer(t, np.asarray(motion.velocity))


def test_drift_is_the_largest_centre_gap_of_two_translating_predictions():
    t = np.linspace(0.0, 3.0, 30001)
    a = cfpath.Sphere([0.4, 0.0, 0.5], 0.05, name="ball", motion=cfpath.Linear(velocity=[0.0, 0.2, 0.0]))
    b = cfpath.Sphere([0.401, -0.002, 0.5], 0.05, name="ball", motion=cfpath.Linear(velocity=[0.001, 0.2012, 0.0]))
    dense = np.linalg.norm(_centre(b, t) - _centre(a, t), axis=1).max()
    assert dense <= drift(a, b, 0.0, 3.0) <= dense + 1e-9
    # waypoints with a kink inside the interval: the largest gap is at the kink, not at an end
    kinked = dataclasses.replace(a, motion=cfpath.Waypoints([0.0, 1.3, 4.0], [[0.4, 0.0, 0.5], [0.4, 0.26, 0.53],
                                                                              [0.4, 0.8, 0.5]]))
    dense = np.linalg.norm(_centre(kinked, t) - _centre(a, t), axis=1).max()
    assert dense > 0.02 and dense <= drift(a, kinked, 0.0, 3.0) <= dense + 1e-9
    ends = max(np.linalg.norm(_centre(kinked, t[[0, -1]]) - _centre(a, t[[0, -1]]), axis=1))
    assert ends < dense - 0.01  # (an end-point-only bound would be unsound here)
    # a fixed obstacle against itself moved
    box = cfpath.Box([0.5, 0.0, 0.2], [0.1, 0.1, 0.1], name="box")
    assert drift(box, box, 0.0, 3.0) == 0.0
    assert drift(box, box.moved([0.0, 0.003, 0.004]), 0.0, 3.0) == pytest.approx(0.005, abs=1e-9)
    # other bodies, or a turning one: no bound
    assert drift(a, dataclasses.replace(a, radius=0.06), 0.0, 3.0) == np.inf
    assert drift(a, dataclasses.replace(a, name="other"), 0.0, 3.0) == np.inf
    assert drift(box, dataclasses.replace(box, rpy=[0.0, 0.0, 0.1]), 0.0, 3.0) == np.inf
    spinning = dataclasses.replace(box, motion=cfpath.Linear(angular_velocity=[0.0, 0.0, 0.1]))
    assert drift(spinning, spinning.moved([0.0, 0.0, 1e-6]), 0.0, 3.0) == np.inf


@pytest.fixture(scope="module")
def certified_plan(arm6):
    """A plan around a sphere crossing the nominal tool path at 0.2 m/s, planned against its true motion."""
    nominal = cfpath.Trajectory.quintic(arm6.home, GOAL, T)
    mid = arm6.tool_position(nominal(0.5 * T)[0])
    v = np.array([0.0, 0.2, 0.0])
    truth = cfpath.Scene([cfpath.Sphere(mid - v * 0.5 * T, 0.05, name="ball", motion=cfpath.Linear(velocity=v))])
    return cfpath.plan(arm6, truth, arm6.home, GOAL, T, D0, bump_kind="smooth")


def test_a_reference_is_held_only_while_it_is_certified_against_the_new_prediction(arm6, certified_plan):
    """Predictions at t_k = 1 s perturbed in position, velocity and with a kinked waypoint path (seeded): whenever
    the hold rule says the plan still clears one, an independent dense Coal check of the rest of the plan against
    it agrees; the large perturbations toward the arm are refused."""
    plan = certified_plan
    record = _Certified(plan.scene, 0.0, plan.certificate.obstacle_lower_bound)
    margin = float(plan.certificate.obstacle_lower_bound[0]) - D0
    assert margin >= 0.0
    t_k = 1.0
    ball = shifted(plan.scene.obstacles[0], t_k)  # on the clock of a replan at t_k
    t = np.linspace(0.0, T - t_k, 601)
    q_mid = plan.trajectory(plan.min_clearance_time)[0]
    toward = -plan.scene.checker(arm6).closest(q_mid, t=plan.min_clearance_time)[0].normal  # obstacle → robot
    rng = np.random.default_rng(17)
    held = refused = 0
    for k in range(16):
        size = [0.2, 1.0, 3.0, 10.0][k % 4] * max(margin, 1e-4)
        kind = k % 3
        if kind == 0:  # the centre moved
            seen = ball.moved(size * rng.normal(size=3) / np.sqrt(3.0))
        elif kind == 1:  # the velocity changed
            seen = dataclasses.replace(ball, motion=cfpath.Linear(
                velocity=np.asarray(ball.motion.velocity) + size / (T - t_k) * rng.normal(size=3)))
        else:  # a waypoint path that bends toward the arm at the closest approach
            times = np.array([0.0, plan.min_clearance_time - t_k, T])
            where = _centre(ball, times)
            where[1] += size * toward
            seen = dataclasses.replace(ball, motion=cfpath.Waypoints(times, where))
        predicted = cfpath.Scene([seen])
        if record.holds(predicted, t_k, T, D0):
            held += 1
            dense = dense_moving(arm6, predicted, lambda s: plan.trajectory(s + t_k), t).min()
            assert dense >= D0 - 1e-6, (k, size, dense)
        else:
            refused += 1
    assert held >= 4 and refused >= 4  # both sides of the rule were exercised
    # a bend of the margin plus 2 mm toward the arm at the closest approach is refused (the dense check says why)
    times = np.array([0.0, plan.min_clearance_time - t_k, T])
    where = _centre(ball, times)
    where[1] += (margin + 2e-3) * toward
    bent = cfpath.Scene([dataclasses.replace(ball, motion=cfpath.Waypoints(times, where))])
    assert not record.holds(bent, t_k, T, D0)
    assert dense_moving(arm6, bent, lambda s: plan.trajectory(s + t_k), t).min() < D0


def test_held_periods_keep_their_reference_certified_against_their_own_prediction(arm6):
    """The replanner on a crossing scene whose initial plan collides: it replans, then holds; at every held period
    the running reference clears that period's prediction (dense independent check of the rest of it), and the
    reference is the same function before and after (no splice)."""
    nominal = cfpath.Trajectory.quintic(arm6.home, GOAL, T)
    mid = arm6.tool_position(nominal(0.5 * T)[0])
    v = np.array([0.0, 0.2, 0.0])
    truth = cfpath.Scene([cfpath.Sphere(mid - v * 0.5 * T, 0.05, name="ball", motion=cfpath.Linear(velocity=v))])
    frozen = cfpath.Scene([cfpath.Sphere(mid - v * 0.5 * T, 0.05, name="ball")])
    static = dataclasses.replace(cfpath.plan(arm6, frozen, arm6.home, GOAL, T, D0, bump_kind="smooth"), scene=truth)
    report = cfpath.Replanner(period=0.1).run(static, T)
    outcomes = [e.outcome for e in report.events]
    assert outcomes[0] == "replanned" and report.held >= 30 and report.failures == 0
    ref = report.trajectory
    for e in [e for e in report.events if e.outcome == "held"][::8]:
        predicted = observe(truth, e.t, cfpath.Sensing(), None)  # the period's prediction, on a clock from e.t
        s = np.linspace(0.0, T - e.t, 401)
        assert dense_moving(arm6, predicted, lambda x, t_k=e.t: ref(x + t_k), s).min() >= D0 - 1e-6
    # held periods splice nothing: the reference is the initial plan and one piece per replan
    splices, node = 0, ref
    while isinstance(node, cfpath.Spliced):
        splices, node = splices + 1, node.old
    assert splices == report.replans


def test_without_hold_every_period_replans(certified_plan):
    """``hold=False``: a plan certified against the true motion is replanned every period all the same."""
    held = cfpath.Replanner(period=0.5).run(certified_plan, 3.0)
    assert [e.outcome for e in held.events][1:] == ["held"] * 5  # (the initial plan itself is never held)
    every = cfpath.Replanner(period=0.5, hold=False).run(certified_plan, 3.0)
    assert [e.outcome for e in every.events] == ["replanned"] * 6


def test_the_per_interval_hold_rule_is_sound_and_holds_more(arm6, certified_plan):
    """The certificate's samples kept on the plan give a bound per interval: each is below a dense independent
    distance inside its interval; with them the hold rule (each interval's bound less the centre gap there) holds
    seeded velocity perturbations that the whole-piece rule refuses, and a dense Coal check agrees with every hold."""
    from cfpath.replan.hold import _intervals

    plan = certified_plan
    times, lower = _intervals(plan, 0.0)
    assert times[0] == 0.0 and times[-1] == pytest.approx(T) and lower.shape == (len(times) - 1, 1)
    t = np.linspace(0.0, T, 4001)
    dense = dense_moving(arm6, plan.scene, plan.trajectory, t)[:, 0]
    inside = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(lower) - 1)
    assert np.all(lower[inside, 0] <= dense + 1e-9)
    assert lower.min() == pytest.approx(plan.certificate.obstacle_lower_bound[0], abs=1e-9)
    scalar = _Certified(plan.scene, 0.0, plan.certificate.obstacle_lower_bound)
    timed = _Certified(plan.scene, 0.0, plan.certificate.obstacle_lower_bound, (times, lower))
    margin = float(plan.certificate.obstacle_lower_bound[0]) - D0
    t_k = 0.5
    ball = shifted(plan.scene.obstacles[0], t_k)
    rest = np.linspace(0.0, T - t_k, 601)
    rng = np.random.default_rng(71)
    more = 0
    for k in range(12):
        size = [0.5, 2.0, 8.0][k % 3] * max(margin, 1e-4)  # the velocity error times the rest of the motion
        seen = dataclasses.replace(ball, motion=cfpath.Linear(
            velocity=np.asarray(ball.motion.velocity) + size / (T - t_k) * rng.normal(size=3)))
        predicted = cfpath.Scene([seen])
        if timed.holds(predicted, t_k, T, D0):
            more += not scalar.holds(predicted, t_k, T, D0)
            d = dense_moving(arm6, predicted, lambda s: plan.trajectory(s + t_k), rest).min()
            assert d >= D0 - 1e-6, (k, size, d)
        else:
            assert not scalar.holds(predicted, t_k, T, D0)  # (the per-interval rule is never stricter)
    assert more >= 2


def test_a_rescaled_plan_does_not_keep_the_samples_of_its_reference(arm6):
    """duration="min-time" scales a reference plan in time: its samples are of the reference's clock, so the plan
    keeps none (a hold rule on them would read other times); a plan at a given duration keeps its own."""
    mid = arm6.tool_position(cfpath.Trajectory.quintic(arm6.home, GOAL, T)(0.5 * T)[0])
    scene = cfpath.Scene([cfpath.Sphere(mid + [0.0, 0.08, 0.0], 0.05, name="ball")])
    fixed = cfpath.plan(arm6, scene, arm6.home, GOAL, T, D0)
    assert fixed.certificate_samples is not None and fixed.certificate_samples.t[-1] == fixed.duration
    timed = cfpath.plan(arm6, scene, arm6.home, GOAL, "min-time", D0)
    assert timed.duration != fixed.duration and timed.certificate_samples is None
