"""The distance models a replanner builds once and re-poses every period (:mod:`cfpath.replan.models`): a plan on a
re-posed model is bitwise the plan on a new scene of the same obstacles, whatever the models served before."""

from __future__ import annotations

import dataclasses

import numpy as np

import cfpath
from cfpath.geometry.distance import DistanceModel
from cfpath.replan.models import ReplanModels

GOAL = np.array([1.2, 0.4, 1.9, 0.0, 0.5, 0.0])
T = 5.0
D0 = 0.05


def _same(a: cfpath.Plan, b: cfpath.Plan) -> bool:
    t = np.linspace(0.0, a.duration, 1001)
    return all(np.array_equal(x, y) for x, y in zip(a.trajectory(t), b.trajectory(t))) \
        and np.array_equal(a.certificate.obstacle_lower_bound, b.certificate.obstacle_lower_bound) \
        and a.min_self_clearance == b.min_self_clearance


def test_a_reposed_column_answers_bitwise_like_a_new_one(ur5):
    """A box column used for another box's motion, then re-posed: the same distances, bit for bit, as a column
    built for the new motion (UR5 hulls: GJK pairs, whose warm start would show), and the new speed bound."""
    rng = np.random.default_rng(3)
    qs = ur5.home + rng.uniform(-1.0, 1.0, (200, ur5.nq))
    ts = np.linspace(0.0, 3.0, 200)
    old = cfpath.Box([0.4, 0.1, 0.4], [0.08, 0.08, 0.08], name="box", motion=cfpath.Linear(velocity=[0.1, 0.0, 0.0]))
    new = dataclasses.replace(old, center=np.array([0.3, -0.2, 0.5]), rpy=np.array([0.0, 0.2, 0.1]),
                              motion=cfpath.Linear(velocity=[0.0, 0.3, 0.05], angular_velocity=[0.0, 0.0, 0.4]))
    fresh = DistanceModel(ur5, [new], ["box"])
    reused = DistanceModel(ur5, [old], ["box"])
    column = reused.columns[0]
    column.distances_at(reused.model, reused.data, qs, ts)  # a history of queries with the old motion
    assert column.same_body(new) and not column.same_body(dataclasses.replace(new, size=np.array([0.1, 0.08, 0.08])))
    column.repose(new, reused.model, reused.data)
    assert column.speed == fresh.columns[0].speed > 0.3
    out = []
    for model in (fresh, reused):
        model.reset()
        out.append(model.columns[0].distances_at(model.model, model.data, qs, ts))
    assert np.array_equal(out[0], out[1])


def test_plans_on_the_shared_models_are_the_plans_on_new_scenes(arm6):
    """Two predictions of a crossing sphere (other centres and speeds), planned from a moving state on the shared
    models in the order 1, 2, 1 and each on a new scene: bitwise the same plans (trajectory, certified bounds), and
    the two predictions' plans differ (a model stuck on the first prediction, or on its speed bound, would fail)."""
    nominal = cfpath.Trajectory.quintic(arm6.home, GOAL, T)
    mid = arm6.tool_position(nominal(0.5 * T)[0])
    v = np.array([0.0, 0.2, 0.0])
    truth = cfpath.Scene([cfpath.Sphere(mid - v * 0.5 * T, 0.05, name="ball", motion=cfpath.Linear(velocity=v))])
    models = ReplanModels(arm6, truth)
    assert models.setup_time > 0.0
    state = nominal(0.5)
    ball = truth.obstacles[0]
    first = cfpath.Scene([dataclasses.replace(ball, center=np.asarray(ball.center) + v * 0.5)])
    second = cfpath.Scene([dataclasses.replace(ball, center=np.asarray(ball.center) + [0.0, 0.12, 0.01],
                                               motion=cfpath.Linear(velocity=[0.0, 0.16, 0.02]))])

    def replan(scene: cfpath.Scene) -> cfpath.Plan:
        return cfpath.plan(arm6, scene, None, GOAL, T - 0.5, D0, start_state=state, bump_kind="smooth")

    shared = [replan(models.scene(s.obstacles)) for s in (first, second, first)]
    alone = [replan(cfpath.Scene(s.obstacles)) for s in (first, second)]
    assert _same(shared[0], alone[0]) and _same(shared[1], alone[1]) and _same(shared[2], alone[0])
    assert not _same(alone[0], alone[1])
    assert shared[0].trajectory.windows  # (both plans avoid the ball: their certificates see its speed)


def test_a_scene_of_other_bodies_gets_models_of_its_own(arm6):
    """A prediction with another radius cannot re-pose the shared sphere column: it is served by models of its own,
    and its distances are those of a new scene."""
    ball = cfpath.Sphere([0.5, 0.0, 0.5], 0.05, name="ball", motion=cfpath.Linear(velocity=[0.0, 0.2, 0.0]))
    models = ReplanModels(arm6, cfpath.Scene([ball]))
    bigger = models.scene([dataclasses.replace(ball, radius=0.08)])
    q = arm6.home + 0.3
    assert models.model(bigger, arm6, False) is None
    assert np.array_equal(bigger.distances(arm6, q, 1.0), cfpath.Scene(bigger.obstacles).distances(arm6, q, 1.0))
    same = models.scene([ball.moved([0.01, 0.0, 0.0])])
    assert models.model(same, arm6, False) is same.distance_model(arm6)
