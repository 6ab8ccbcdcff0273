"""``fallback="ompl"`` refuses no query without vias that ``fallback=None`` solves: where the fallback's single local
pass fails and the global route exists but needs a longer duration than the one asked (the fallback never lengthens
it), the local method's rescue pass runs before the refusal (``planning/branches._local_rescue``).

The scene is ``bench_global``'s Panda clutter-10 seed 1 (10 spheres along the straight query): the local method
solves it in its rescue pass; the route needs ~12 s of the 5 s asked.
"""

from __future__ import annotations

import warnings

import numpy as np

import cfpath
from benchmarks import bench_global as bg
from cfpath.planning import global_route as gr


def test_the_fallback_keeps_what_the_local_rescue_pass_solves_when_the_route_is_too_long(panda):
    start, goal, duration = bg.QUERIES["panda"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = cfpath.Scene(bg.make_scene("panda", panda, "clutter-10", 1))
    route = gr.find_route(panda, scene, start, goal, bg.CLEARANCE, seed=1)
    assert min(gr.route_duration(panda, route.waypoints, stop=s) for s in (True, False)) > duration  # too long
    alone = cfpath.plan(panda, scene, start, goal, duration, bg.CLEARANCE)
    fallback = cfpath.plan(panda, scene, start, goal, duration, bg.CLEARANCE, fallback="ompl", seed=1)
    assert fallback.route == "local" and fallback.duration == duration
    assert fallback.min_clearance >= bg.CLEARANCE
    t = np.linspace(0.0, duration, 501)
    np.testing.assert_array_equal(fallback.trajectory(t)[0], alone.trajectory(t)[0])


def test_a_moving_start_state_never_gets_a_route_that_starts_at_rest(arm6):
    # the global route's trajectory starts at rest: from a moving start the fallback is not taken (the local failure
    # is raised), never a plan whose start velocity differs from the state's
    from .test_global_route import GOAL, wall

    qd = np.array([0.2, 0.0, 0.0, 0.0, 0.0, 0.0])
    try:
        found = cfpath.plan(arm6, cfpath.Scene(wall()), arm6.home, GOAL, 10.0, bg.CLEARANCE, fallback="ompl",
                            start_state=(arm6.home, qd, np.zeros(6)), self_clearance=None)
    except cfpath.PlanningError as exc:
        assert exc.constraint == "clearance"
        return
    np.testing.assert_allclose(found.trajectory(np.array([0.0]))[1][0], qd, atol=1e-12)
