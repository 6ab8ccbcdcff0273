"""The lazy scan of a global route's trajectory (``Strategy.lazy_scan``, set by ``plan_through``): the scan's first
grid bounds the still obstacles in configuration space instead of computing each at every sample
(``planning/self_collision._lazy_columns``). Every bound must lie below the distance, checked against the
independent Coal checker of ``tests/independent.py``; and the plan through the route stays certified (a dense
independent re-check)."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

import cfpath
from benchmarks import bench_global as bg
from cfpath.planning import global_route as gr
from cfpath.planning.self_collision import end_distances, planning_scene, scan_seed
from cfpath.planning.strategy import DEFAULT_STRATEGY

from .independent import dense_distances


@pytest.fixture(scope="module", params=[("arm6", "clutter-30", 4000), ("panda", "clutter-60", 4001)])
def case(request):
    name, kind, seed = request.param
    robot = cfpath.load_robot(name)
    start, goal, duration = bg.QUERIES[name]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = cfpath.Scene(bg.make_scene(name, robot, kind, seed))
    route = gr.find_route(robot, scene, start, goal, bg.CLEARANCE, seed=seed)
    duration = max(duration, 1.05 * gr.route_duration(robot, route.waypoints))
    return robot, scene, route.waypoints, duration


def test_the_lazy_grid_bounds_every_obstacle_from_below(case):
    robot, scene, wp, duration = case
    nominal = cfpath.Trajectory.through(wp, duration)
    model = planning_scene(robot, scene, bg.CLEARANCE, 0.005).model
    model.reset()
    ends = end_distances(model, wp, nominal.times)
    t, d, exact = scan_seed(model, nominal, 65, bg.CLEARANCE, (ends[0], ends[-1]), lazy_obstacles=True)
    n = len(scene)
    truth = dense_distances(robot, scene, nominal(t)[0])  # (samples, obstacles), independent
    lazy, got = exact[:, :n], d[:, :n]
    assert np.all(got <= truth + 2e-6), float((got - truth).max())  # (2e-6: Coal's GJK accuracy)
    np.testing.assert_allclose(got[lazy], truth[lazy], atol=2e-6)
    assert (~lazy).sum() > 0.2 * lazy.size  # most far obstacles are bounded, not computed
    # where an obstacle is bounded, the bound keeps it above the scan's level by the margin
    assert np.all(got[~lazy] >= bg.CLEARANCE)


def test_the_plan_through_the_route_is_certified_with_the_lazy_scan(case):
    robot, scene, wp, duration = case
    lazy = gr.plan_through(robot, scene, wp, duration, bg.CLEARANCE)
    full = cfpath.plan(robot, scene, wp[0], wp[-1], duration, bg.CLEARANCE, via=wp[1:-1],
                       strategy=dataclasses.replace(DEFAULT_STRATEGY, lazy_scan=False))
    assert lazy.min_clearance >= bg.CLEARANCE and not lazy.windows
    assert abs(lazy.min_clearance - full.min_clearance) < 1e-3  # the certificate as tight
    q = lazy.trajectory(np.linspace(0.0, duration, 1501))[0]
    assert dense_distances(robot, scene, q).min() >= lazy.min_clearance - 2e-6
