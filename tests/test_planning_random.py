"""The planner on the random scenes of the headline benchmark (issue 13), each plan re-checked densely by plain
Pinocchio + Coal (tests/independent.py), and the optimised-mode case the issue found wrongly "cannot be avoided"."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import cfpath
from cfpath.model import example_robot_data_share

from .independent import dense_distances

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks._tasks import random_scene

#: 7 seeds per robot, never used to tune the planner (the benchmark's are 0-199)
FUZZ_SEEDS = tuple(range(5000, 5007))


def dense_recheck(plan: cfpath.Plan, n: int = 801) -> None:
    """The certificate is a lower bound of the dense independent minimum, and the path keeps the joint limits."""
    t = np.linspace(0.0, plan.duration, n)
    q, qd, _ = plan.trajectory(t)
    d = dense_distances(plan.robot, plan.scene, q)
    assert plan.min_clearance >= plan.clearance
    assert plan.min_clearance <= d.min() + 1e-9, f"certificate {plan.min_clearance:.6f} m above the dense {d.min():.6f} m"
    assert np.all(q <= plan.robot.upper + 1e-9) and np.all(q >= plan.robot.lower - 1e-9)
    assert np.all(np.abs(qd) <= plan.robot.velocity_limit + 1e-9)
    if plan.self_clearance is not None and plan.robot.self_collision_pairs:  # the self pairs likewise
        dense_self = min(float(plan.robot.self_distances(x).min()) for x in q)
        assert plan.min_self_clearance >= plan.self_clearance
        assert plan.min_self_clearance <= dense_self + 1e-9, \
            f"self certificate {plan.min_self_clearance:.6f} m above the dense {dense_self:.6f} m"


@pytest.mark.parametrize("name", ["arm6", "ur5", "panda"])
def test_random_scenes_are_planned_and_certified(name, request):
    """Every plan of a few random scenes is certified (dense re-check), and at most one scene per robot fails."""
    robot = request.getfixturevalue(name)
    failed = []
    for seed in FUZZ_SEEDS:
        task = random_scene(robot, seed)
        try:
            plan = cfpath.plan(robot, task.scene(), task.start, task.goal, task.duration, task.clearance)
        except cfpath.PlanningError as exc:
            assert exc.constraint == "clearance"
            failed.append((seed, str(exc)))
            continue
        dense_recheck(plan)
    assert len(failed) <= 1, failed


def test_the_generator_follows_the_issue():
    """Start and goal in the middle 80 % of the (±π-clipped) ranges, a move of >= 0.6 rad at <= 0.8 x the velocity
    limit, 1-3 obstacles near the tool path, start and goal clear by d0 + 1 cm; the same seed, the same scene."""
    robot = cfpath.load_robot("ur5")
    lo, hi = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    for seed in range(10):
        task = random_scene(robot, seed)
        assert np.all(task.start >= lo + 0.1 * (hi - lo)) and np.all(task.goal <= hi - 0.1 * (hi - lo))
        move = np.abs(task.goal - task.start)
        assert move.max() >= 0.6
        assert np.all(1.875 * move / task.duration <= 0.8 * robot.velocity_limit)
        assert 1 <= len(task.obstacles) <= 3
        scene = task.scene()
        assert min(scene.distance(robot, task.start), scene.distance(robot, task.goal)) >= task.clearance + 0.01
        again = random_scene(robot, seed)
        np.testing.assert_array_equal(again.start, task.start)
        assert [ob.center.tolist() for ob in again.obstacles] == [ob.center.tolist() for ob in task.obstacles]


def test_a_path_through_the_obstacles_centre_is_avoided():
    """example-robot-data's borinot flying arm (2 joints moving alike): the straight joint path runs the tool through
    the centre of a 5 cm sphere, where the distance gradient is ~0 and points along the path (a cone point of the
    distance). Stepping along it only re-times the path, so the SQP oscillated along the path in every layout and
    optimised mode said "cannot be avoided", although fixed mode clears 6 mm above d0 in the window [1.328, 3.672]
    s. The window minimum's gradient is orthogonal to the path's velocity (time-shift invariance): projected, the
    SQP leaves the path sideways and the plan is found and certified (the first layout's 1.56 s window is too
    short: no amplitude in its limit box clears d0 there; the whole-trajectory window does).

    Obstacles only (``self_clearance=None``): every deviation that clears the sphere here swings link 2 into the
    base (the plan below self-collides by ~3 cm, the fixed one by ~6 mm), so with self-collision planning on the
    request is refused, naming both links."""
    path = example_robot_data_share() / "example-robot-data/robots/borinot_description/urdf/borinot_flying_arm_2.urdf"
    robot = cfpath.load_robot(str(path))
    start = robot.lower + 0.3 * (robot.upper - robot.lower)
    goal = robot.lower + 0.7 * (robot.upper - robot.lower)
    scene = cfpath.Scene([cfpath.Sphere(robot.tool_position(0.5 * (start + goal)), 0.05)])
    # (that window peaks at 5.7 rad/s², above the generic 5 rad/s² every plan keeps: a looser limit shows the geometry)
    fixed = cfpath.plan(robot.with_limits(acceleration=10.0), scene, start, goal, 5.0, 0.02, amplitude=[-0.4, 0.8],
                        period=2.344, self_clearance=None)
    assert fixed.min_clearance >= 0.02  # the window can be cleared
    plan = cfpath.plan(robot, scene, start, goal, 5.0, 0.02, self_clearance=None)
    dense_recheck(plan, 4001)
    d = dense_distances(robot, scene, plan.trajectory(np.linspace(0.0, 5.0, 4001))[0])
    assert d.min() <= 0.02 + 1e-3, "at d0 within the tolerance, not farther"
    # the same plan self-collides: with self-collision planning (the default) it is refused, naming both links
    assert min(robot.self_distances(q).min() for q in plan.trajectory(np.linspace(0.0, 5.0, 501))[0]) < -0.02
    with pytest.raises(cfpath.PlanningError, match="links 'borinot__base_link' and 'flying_arm_2__link2'"):
        cfpath.plan(robot, scene, start, goal, 5.0, 0.02)
