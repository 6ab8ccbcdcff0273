"""Per-obstacle numbers of a plan against a dense independent check: ``plan.obstacle_lower_bound`` (certified) is
below each obstacle's true minimum, ``plan.obstacle_clearance`` (the smallest sampled distance) above it.

The scene is the independent audit's case (random scene 7105 of the benchmark generator on arm6, its first obstacle
drifting and spinning, a still sphere 0.4 m above it): the certificate samples the still sphere sparsely, so its
sampled minimum was 0.45 m against a true 0.23 m, and ``summary()`` printed it as the obstacle's minimum."""

from __future__ import annotations

import dataclasses

import numpy as np

import cfpath
from benchmarks import _tasks

from .test_moving import dense_moving


def _scene(robot: cfpath.Robot, seed: int) -> tuple[_tasks.Task, cfpath.Scene]:
    task = _tasks.random_scene(robot, seed)
    rng = np.random.default_rng(seed)
    obstacles = list(task.obstacles)
    first = obstacles[0]
    centre = np.asarray(first.center, float)
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    velocity = 0.1 * direction
    motion = cfpath.Linear(velocity=velocity, angular_velocity=rng.normal(size=3))
    moved = dataclasses.replace(first, center=centre - velocity * 0.5 * task.duration, motion=motion)
    extra = cfpath.Sphere(centre + [0.0, 0.0, 0.4], 0.04, name="still_extra")
    return task, cfpath.Scene([moved, *obstacles[1:], extra])


def test_per_obstacle_bounds_bracket_the_true_minimum(arm6):
    task, scene = _scene(arm6, 7105)
    plan = cfpath.plan(arm6, scene, task.start, task.goal, task.duration, task.clearance)
    lower, sampled = plan.obstacle_lower_bound, plan.obstacle_clearance
    assert set(lower) == set(sampled) == set(scene.names)
    # each obstacle's smallest distance over a 2 ms grid, posed at each time (plain Pinocchio + Coal)
    t = np.linspace(0.0, plan.duration, int(plan.duration / 0.002) + 1)
    dense = dict(zip(scene.names, dense_moving(arm6, scene, plan.trajectory, t).min(axis=0), strict=True))
    for name in scene.names:
        true = dense[name]
        assert lower[name] <= true + 1e-9, name
        assert lower[name] <= sampled[name]
        assert lower[name] >= plan.min_clearance - 1e-12
    # the sparse case: the sampled minimum of the far still sphere is well above its true minimum (7 mm with the
    # window solver's optimality check, 1 cm before), and the summary prints the certified bound beside it
    assert sampled["still_extra"] > dense["still_extra"] + 0.005 > lower["still_extra"]
    row = next(line for line in plan.summary().splitlines() if line.startswith("still_extra"))
    assert f"{lower['still_extra']:.5g}" in row and f"{sampled['still_extra']:.5g}" in row
