"""Replans planned against the obstacles alone with their self-collision clearance certified apart
(:mod:`cfpath.replan.self_check`), checked against plain Coal queries on dense samples (tests/independent.py)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import cfpath
from cfpath.model.collision import DEFAULT_SELF_CLEARANCE
from cfpath.replan.self_check import SelfCheck

from .independent import dense_moving_distances, dense_self_distances

T = 5.0
D0 = 0.05
GOALS = {"arm6": np.array([1.2, 0.4, 1.9, 0.0, 0.5, 0.0]), "ur5": np.array([1.0, -1.0, 1.2, -0.8, 0.6, 0.3])}


def _crossing(robot: cfpath.Robot) -> cfpath.Plan:
    """A sphere crossing the nominal tool path at mid-motion at 0.2 m/s, and the plan made against it frozen
    where it is at t = 0 (it does not see the crossing), on the true scene."""
    goal = GOALS[robot.name]
    nominal = cfpath.Trajectory.quintic(robot.home, goal, T)
    v = np.array([0.0, 0.2, 0.0])
    c0 = robot.tool_position(nominal(0.5 * T)[0]) - v * 0.5 * T
    truth = cfpath.Scene([cfpath.Sphere(c0, 0.05, name="ball", motion=cfpath.Linear(velocity=v))])
    frozen = cfpath.Scene([cfpath.Sphere(c0, 0.05, name="ball")])
    static = cfpath.plan(robot, frozen, robot.home, goal, T, D0, bump_kind="smooth")
    return dataclasses.replace(static, scene=truth)


@pytest.mark.parametrize("name", ["arm6", "ur5"])
def test_split_replans_clear_the_obstacle_and_the_robot_itself(name, request):
    """The replanned reference (obstacles-only plans, self clearance certified apart) stays >= d0 from the true
    moving sphere and >= the self clearance between every self pair, on 2001 samples by plain Coal queries; the
    static plan's reference comes closer than d0 (the replans did the work), and the reference is the one of
    replans with the self pairs in the plan (split_self=False) to within 1e-6 rad."""
    robot = request.getfixturevalue(name)
    static = _crossing(robot)
    report = cfpath.Replanner(period=0.05).run(static, T)
    assert report.replans >= 1 and report.failures == 0
    t = np.linspace(0.0, T, 2001)
    q = report.trajectory(t)[0]
    assert dense_moving_distances(robot, static.scene, t, q).min() >= D0 - 1e-5
    assert dense_self_distances(robot, q).min() >= DEFAULT_SELF_CLEARANCE - 1e-5
    assert dense_moving_distances(robot, static.scene, t, static.trajectory(t)[0]).min() < D0
    joint = cfpath.Replanner(period=0.05, split_self=False).run(static, T)
    assert np.abs(joint.trajectory(t)[0] - q).max() < 1e-6
    assert [e.outcome for e in joint.events] == [e.outcome for e in report.events]


def _through_self_collision(robot: cfpath.Robot) -> cfpath.Plan:
    """A rest-to-rest plan (no obstacles, self_clearance=None) whose path passes through self-collision while its
    ends are clear by 2 cm: the first of seeded random start/goal pairs whose midpoint the independent check finds
    in contact."""
    rng = np.random.default_rng(11)
    lower, upper = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    for _ in range(400):
        a, b = rng.uniform(lower, upper), rng.uniform(lower, upper)
        mid = cfpath.Trajectory.quintic(a, b, T)(0.5 * T)[0]
        if dense_self_distances(robot, np.array([a, b])).min() > 0.02 and dense_self_distances(robot, mid[None])[0] < 0.0:
            return cfpath.plan(robot, cfpath.Scene([]), a, b, T, D0, self_clearance=None)
    raise AssertionError("no such pair found")


def test_the_self_check_refuses_a_path_through_self_collision_and_bounds_a_clear_one(ur5):
    """A path through self-collision (found by the independent check) is refused; a clear one (a short move from
    home) is certified, its bound at least the self clearance and at most the dense minimum."""
    check = SelfCheck(ur5)
    bad = _through_self_collision(ur5)
    t = np.linspace(0.0, T, 1001)
    assert dense_self_distances(ur5, bad.trajectory(t)[0]).min() < 0.0
    assert check.certified(bad) is None
    good = cfpath.plan(ur5, cfpath.Scene([]), ur5.home, ur5.home + 0.3, T, D0, self_clearance=None)
    certified = check.certified(good)
    assert certified is not None and certified.self_clearance == DEFAULT_SELF_CLEARANCE
    dense = dense_self_distances(ur5, good.trajectory(t)[0]).min()
    assert DEFAULT_SELF_CLEARANCE <= certified.min_self_clearance <= dense + 1e-6
    assert np.array_equal(certified.trajectory.waypoints, good.trajectory.waypoints)


def test_a_refused_self_certificate_replans_with_the_self_pairs(arm6, monkeypatch):
    """Where the self certificate falls short, the replan is the plan with the self pairs: with every
    certificate refused, the reference is bitwise that of split_self=False."""
    static = _crossing(arm6)
    monkeypatch.setattr(SelfCheck, "certified", lambda self, plan: None)
    refused = cfpath.Replanner(period=0.05).run(static, T)
    joint = cfpath.Replanner(period=0.05, split_self=False).run(static, T)
    t = np.linspace(0.0, T, 1001)
    assert all(np.array_equal(x, y) for x, y in zip(refused.trajectory(t), joint.trajectory(t)))


def test_every_split_replan_passed_the_self_certificate(arm6, monkeypatch):
    """Each trajectory the replanner splices on is one the self certificate accepted (the wiring: a replanner that
    returned the obstacles-only plan unchecked would splice trajectories it never saw)."""
    static = _crossing(arm6)
    accepted = []
    certified = SelfCheck.certified

    def spy(self, plan):
        out = certified(self, plan)
        if out is not None:
            accepted.append(out.trajectory)
        return out

    monkeypatch.setattr(SelfCheck, "certified", spy)
    report = cfpath.Replanner(period=0.05).run(static, T)
    pieces, reference = [], report.trajectory
    while isinstance(reference, cfpath.Spliced):
        pieces.append(reference.new)
        reference = reference.old
    assert len(pieces) == report.replans >= 1
    assert all(any(p is a for a in accepted) for p in pieces)


def test_an_obstacles_only_replan_into_self_collision_falls_back_to_the_self_pairs(ur5):
    """bench_moving's UR5 seed 35 (its goal and crossing sphere, written out): the first replan against the sphere
    alone swings the arm into self-collision (the independent check finds the links overlapping by ~5 cm), so the
    self certificate refuses it and the replan is made with the self pairs: the reference keeps the self clearance
    and d0 from the true sphere on dense samples."""
    goal = np.array([-0.32410088223255085, -1.6538088877932942, 2.4408137016996254, -0.6771486085062157,
                     -2.377229372624031, -0.9982159568371891])
    c0 = np.array([0.8227765251414509, -0.34811670305741205, -0.06732543858863327])
    v = np.array([-0.18778050286181525, 0.15445578085439882, 0.13287606119654774])
    truth = cfpath.Scene([cfpath.Sphere(c0, 0.05, name="ob", motion=cfpath.Linear(velocity=v))])
    static = cfpath.plan(ur5, cfpath.Scene([cfpath.Sphere(c0, 0.05, name="ob")]), ur5.home, goal, T, D0,
                         bump_kind="smooth")
    static = dataclasses.replace(static, scene=truth)
    refused = []
    certified = SelfCheck.certified

    def spy(self, plan):
        out = certified(self, plan)
        if out is None:
            refused.append(plan.trajectory)
        return out

    with pytest.MonkeyPatch.context() as m:
        m.setattr(SelfCheck, "certified", spy)
        report = cfpath.Replanner(period=0.05).run(static, T)
    assert refused, "the obstacles-only replan was not refused"
    t = np.linspace(0.0, T, 2001)
    assert dense_self_distances(ur5, refused[0](t)[0]).min() < 0.0  # (it does collide with itself)
    q = report.trajectory(t)[0]
    assert dense_self_distances(ur5, q).min() >= DEFAULT_SELF_CLEARANCE - 1e-5
    assert dense_moving_distances(ur5, truth, t, q).min() >= D0 - 1e-5
