"""A plan is a function of its inputs: the same request gives a bitwise identical Plan twice in one process, after
other plans and distance queries on the same Scene, and in a fresh process."""

from __future__ import annotations

import hashlib
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

import cfpath

from .conftest import random_configurations

GOAL = [1.2, 0.4, 1.9, 0.0, 0.5, 0.0]
#: The paper's query past a sphere, a box and a cylinder (benchmarks' arm6-three): GJK pairs, ~10 ms a plan.
OBSTACLES = (
    cfpath.Sphere([0.35, 0.25, 0.40], 0.05),
    cfpath.Box([0.20, 0.40, 0.66], [0.08, 0.08, 0.08], rpy=[0.0, 0.0, 0.4]),
    cfpath.Cylinder([0.60, 0.12, 0.42], 0.03, 0.12, rpy=[math.pi / 2, 0.0, 0.0]),
)


def plan_arrays(p: cfpath.Plan) -> list[np.ndarray]:
    """Every number of a Plan that its inputs determine (not its planning time)."""
    arrays = [np.array([p.min_clearance, p.min_clearance_time]), np.array(sorted(p.obstacle_clearance.items()), dtype=object)]
    for w in p.trajectory.windows:
        arrays += [np.array([w.t_start, w.period]), np.asarray(w.amplitude, dtype=float)]
    c = p.certificate
    arrays += [np.array([c.lower_bound, c.sampled_min, c.t_min, c.samples]), c.obstacle_lower_bound, c.obstacle_sampled_min]
    t = np.linspace(0.0, p.duration, 101)
    arrays += list(p.trajectory(t))
    return arrays


def plan_hash(p: cfpath.Plan) -> str:
    h = hashlib.sha256()
    for a in plan_arrays(p):
        h.update(repr(a.tolist()).encode() if a.dtype == object else np.ascontiguousarray(a, dtype=float).tobytes())
    return h.hexdigest()


def the_plan(robot: cfpath.Robot, scene: cfpath.Scene) -> cfpath.Plan:
    return cfpath.plan(robot, scene, robot.home, GOAL, 10.0, 0.02)


def disturb(robot: cfpath.Robot, scene: cfpath.Scene) -> None:
    """Other plans and queries on the same scene: they leave other GJK warm starts behind."""
    cfpath.plan(robot, scene, robot.home, [1.0, 0.5, 1.7, 0.2, 0.4, 0.0], 8.0, 0.03)
    model = scene.distance_model(robot)
    qs = random_configurations(robot, 40, seed=3)
    model.fill(qs, np.empty((len(qs), model.n_obstacles)))


def test_the_same_plan_twice_after_other_plans_and_queries(arm6):
    scene = cfpath.Scene(OBSTACLES)
    first = the_plan(arm6, scene)
    again = the_plan(arm6, scene)
    disturb(arm6, scene)
    third = the_plan(arm6, scene)
    for other in (again, third):
        for a, b in zip(plan_arrays(first), plan_arrays(other), strict=True):
            np.testing.assert_array_equal(a, b)


def test_the_same_plan_after_queries_on_another_scene_of_the_robot(arm6):
    """The self-collision columns are built once per robot and shared by every scene's model of it (a replan builds
    a scene every period): queries on another scene leave their warm starts in them, and the plan is the same."""
    scene, other = cfpath.Scene(OBSTACLES), cfpath.Scene([cfpath.Sphere([0.3, -0.3, 0.5], 0.05)])
    first = the_plan(arm6, scene)
    mine, theirs = (s.distance_model(arm6, self_collision=True) for s in (scene, other))
    assert theirs.columns[-1] is mine.columns[-1] and theirs.columns[-1].kind == "self"
    cfpath.plan(arm6, other, arm6.home, [1.0, 0.5, 1.7, 0.2, 0.4, 0.0], 8.0, 0.03)
    qs = random_configurations(arm6, 40, seed=4)
    theirs.fill(qs, np.empty((len(qs), theirs.n_obstacles)))
    again = the_plan(arm6, scene)
    for a, b in zip(plan_arrays(first), plan_arrays(again), strict=True):
        np.testing.assert_array_equal(a, b)


def test_without_reset_the_history_changes_the_plan(arm6, monkeypatch):
    """The scene above is sensitive to the warm start: with reset() disabled, the same request after the same
    disturbances gives a different plan (so the test above can fail). Which disturbance shows it depends on the
    low bits of the GJK pairs' first queries: a few in turn, the plan after each."""
    scene = cfpath.Scene(OBSTACLES)
    first = plan_hash(the_plan(arm6, scene))
    monkeypatch.setattr(cfpath.DistanceModel, "reset", lambda self: None)
    hashes = []
    for goal, duration, clearance in (([1.0, 0.5, 1.7, 0.2, 0.4, 0.0], 8.0, 0.03),
                                      ([0.8, 0.6, 1.5, 0.0, 0.3, 0.1], 9.0, 0.025)):
        cfpath.plan(arm6, scene, arm6.home, goal, duration, clearance)
        for seed in (3, 5):
            model = scene.distance_model(arm6)
            qs = random_configurations(arm6, 40, seed=seed)
            model.fill(qs, np.empty((len(qs), model.n_obstacles)))
            hashes.append(plan_hash(the_plan(arm6, scene)))
    assert any(h != first for h in hashes)


def test_the_same_plan_in_a_fresh_process(arm6):
    """Here after the other tests and a disturbance; there first thing after import, after an unrelated Coal query
    that would otherwise fix Coal's box support constant the other way (see cfpath.geometry.columns)."""
    scene = cfpath.Scene(OBSTACLES)
    disturb(arm6, scene)
    here = plan_hash(the_plan(arm6, scene))
    src = Path(cfpath.__file__).resolve().parents[1]
    root = Path(__file__).resolve().parents[1]
    code = (  # first a rotated cylinder–box distance: Coal's box support keeps a process-wide value from its first call
        "import coal, numpy as np, cfpath\n"
        "R = cfpath.Box([0, 0, 0], [1, 1, 1], rpy=[0.3, -0.2, 0.4]).placement().rotation\n"
        "coal.distance(coal.Cylinder(0.05, 0.2), coal.Transform3s(), coal.Box(0.1, 0.1, 0.1),\n"
        "              coal.Transform3s(R, np.array([5.0, 1.0, 2.0])), coal.DistanceRequest(), coal.DistanceResult())\n"
        "from tests.test_determinism import OBSTACLES, plan_hash, the_plan\n"
        "robot = cfpath.load_robot('arm6')\n"
        "print(plan_hash(the_plan(robot, cfpath.Scene(OBSTACLES))))\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(src), str(root)])}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=root, timeout=120,
                         check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == here
