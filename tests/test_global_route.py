"""The global route (issue 18): OMPL RRT-Connect on cfpath's distance model, deterministic shortcutting, and cfpath's
certified trajectory through the route — on a wall the local deformation cannot clear.

Every clearance claim is re-checked by the independent checker of ``tests/independent.py`` (plain Coal distances on
link poses computed there), densely along the route's segments and along the timed trajectory.
"""

from __future__ import annotations

import itertools
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import cfpath
from cfpath.planning import global_route as gr
from cfpath.planning import route_checks
from cfpath.planning.nonstop import nonstop_through

from .independent import dense_distances

CLEARANCE = 0.02
GOAL = np.array([1.2, 0.4, 1.9, 0.0, 0.5, 0.0])


def wall(phi: float = 0.6, r0: float = 0.19, r1: float = 0.9, z0: float = 0.1, z1: float = 0.8,
         window=(0.25, 0.8, 0.35, 0.75), thickness: float = 0.03) -> list:
    """Four boxes: a vertical wall in the plane at azimuth ``phi`` through the base axis (radial extent [r0, r1],
    height [z0, z1]) around a window (radial [ra, rb], height [za, zb]); it separates the arm6 query's start from its
    goal tool position."""
    ra, rb, za, zb = window
    u = np.array([math.cos(phi), math.sin(phi), 0.0])

    def box(a: float, b: float, c: float, d: float) -> cfpath.Box:
        centre = u * (0.5 * (a + b))
        centre[2] = 0.5 * (c + d)
        return cfpath.Box(centre, [b - a, thickness, d - c], rpy=[0.0, 0.0, phi])

    return [box(r0, r1, z0, za), box(r0, r1, zb, z1), box(r0, ra, za, zb), box(rb, r1, za, zb)]


@pytest.fixture(scope="module")
def scene() -> cfpath.Scene:
    return cfpath.Scene(wall())


@pytest.fixture(scope="module")
def route(arm6, scene) -> gr.Route:
    return gr.find_route(arm6, scene, arm6.home, GOAL, CLEARANCE, seed=0, self_clearance=None)


def _segment_samples(waypoints: np.ndarray, step: float) -> np.ndarray:
    """Points along the polyline, at most ``step`` [rad] apart (Euclidean), waypoints included."""
    out = []
    for a, b in itertools.pairwise(waypoints):
        n = max(2, int(np.ceil(np.linalg.norm(b - a) / step)) + 1)
        out.append(a + np.linspace(0.0, 1.0, n)[:-1, None] * (b - a))
    return np.vstack([*out, waypoints[-1:]])


def test_the_local_method_cannot_clear_the_wall(arm6, scene):
    with pytest.raises(cfpath.PlanningError) as info:
        cfpath.plan(arm6, scene, arm6.home, GOAL, 10.0, CLEARANCE)
    assert info.value.constraint == "clearance"


def test_route_keeps_the_padding_at_its_waypoints_and_the_clearance_along_its_segments(arm6, scene, route):
    wp = np.asarray(route.waypoints)
    assert route.padding == gr.DEFAULT_PADDING
    np.testing.assert_array_equal(wp[0], arm6.home)
    np.testing.assert_array_equal(wp[-1], GOAL)
    assert np.all(wp >= arm6.lower) and np.all(wp <= arm6.upper)
    assert len(wp) <= 8  # shortcut to a few vias
    assert route.length <= route.raw_length + 1e-9
    assert dense_distances(arm6, scene, wp).min() >= CLEARANCE + route.padding - 1e-9
    # every robot point moves < 2 mm between these samples (reach norm ~1.2 m × 1.5e-3 rad)
    samples = _segment_samples(wp, 1.5e-3)
    d = dense_distances(arm6, scene, samples).min(axis=1)
    assert d.min() >= CLEARANCE - 1e-9
    # the wall does block: some configuration on the straight start-goal line collides
    line = arm6.home + np.linspace(0.0, 1.0, 201)[:, None] * (GOAL - arm6.home)
    assert dense_distances(arm6, scene, line).min() < 0.0


def test_fallback_trajectory_is_certified_and_clear_on_a_dense_independent_check(arm6, scene, route):
    duration = max(10.0, 1.05 * gr.route_duration(arm6, route.waypoints))
    plan = gr.plan_through(arm6, scene, route.waypoints, duration, CLEARANCE, self_clearance=None)
    assert plan.min_clearance >= CLEARANCE
    t = np.linspace(0.0, plan.duration, 4001)
    q, qd, _ = plan.trajectory(t)
    np.testing.assert_allclose(q[0], arm6.home, atol=1e-12)
    np.testing.assert_allclose(q[-1], GOAL, atol=1e-12)
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-12)
    assert dense_distances(arm6, scene, q).min() >= CLEARANCE - 1e-6
    assert np.all(np.abs(qd) <= arm6.velocity_limit * (1.0 + 1e-9))
    # it passes through the route's vias, resting at them
    np.testing.assert_allclose(plan.trajectory(plan.trajectory.times)[0], route.waypoints, atol=1e-12)
    assert plan.trajectory.stops


def test_moving_through_the_vias_stays_within_the_joint_limits(arm6, scene, route):
    # the C² spline through the route's vias leaves joint_2's limit near the via the route puts there; the non-stop
    # plan blends that joint's via states towards shape-preserving ones (planning/nonstop.py) and stays within it,
    # clear of the wall (dense independent re-checks)
    duration = max(10.0, 1.05 * gr.route_duration(arm6, route.waypoints, stop=False))
    t = np.linspace(0.0, duration, 4001)
    spline = cfpath.Trajectory.through(route.waypoints, duration, stop=False)(t)[0]
    assert (spline - arm6.upper).max() > 0.05 or (arm6.lower - spline).max() > 0.05
    for stop in (False, None):
        plan = gr.plan_through(arm6, scene, route.waypoints, duration, CLEARANCE, stop=stop, self_clearance=None)
        assert not plan.trajectory.stops
        assert plan.min_clearance >= CLEARANCE
        q, qd, _ = plan.trajectory(t)
        assert np.all(q >= arm6.lower - 1e-9) and np.all(q <= arm6.upper + 1e-9)
        assert np.all(np.abs(qd) <= arm6.velocity_limit * (1.0 + 1e-9))
        assert dense_distances(arm6, scene, q).min() >= CLEARANCE - 1e-6
        np.testing.assert_allclose(plan.trajectory(plan.trajectory.times)[0], route.waypoints, atol=1e-12)


def test_plan_through_keeps_moving_through_the_vias_where_that_plan_succeeds(arm6):
    wp = np.array([arm6.home, 0.5 * (arm6.home + GOAL) + [0.0, 0.2, 0.0, 0.3, 0.0, 0.0], GOAL])
    scene = cfpath.Scene([cfpath.Sphere([-0.6, -0.6, 0.2], 0.05)])
    plan = gr.plan_through(arm6, scene, wp, 10.0, CLEARANCE, stop=None)
    assert not plan.trajectory.stops and plan.min_clearance >= CLEARANCE
    t = plan.trajectory.times
    q, qd, _ = plan.trajectory(t)
    np.testing.assert_allclose(q, wp, atol=1e-12)
    assert np.abs(qd[1]).max() > 0.05 and np.abs(qd[[0, -1]]).max() < 1e-12  # it moves at the via, rests at the ends
    rest = gr.plan_through(arm6, scene, wp, 10.0, CLEARANCE)  # the default: resting at the vias
    assert rest.trajectory.stops
    np.testing.assert_allclose(rest.trajectory(t)[1], 0.0, atol=1e-12)


def test_route_duration_is_the_velocity_limit_of_rest_to_rest_vias(arm6, route):
    wp = np.asarray(route.waypoints)
    T = gr.route_duration(arm6, wp)
    traj = cfpath.Trajectory.through(wp, T)
    t = np.linspace(0.0, T, 20001)
    ratio = (np.abs(traj(t)[1]) / arm6.velocity_limit).max()
    assert 0.999 <= ratio <= 1.0 + 1e-9  # the limit is reached, not exceeded
    with pytest.raises(cfpath.PlanningError) as info:
        gr.plan_through(arm6, cfpath.Scene([]), wp, 0.9 * T, CLEARANCE, stop=True)
    assert info.value.constraint == "velocity_limit"
    # moving through the vias: the C² trajectory at T_free (the one the plan builds, blended within the joint limits)
    # is the one at 1 s slowed uniformly; its peak is the limit
    T_free = gr.route_duration(arm6, wp, stop=False)
    free = nonstop_through(arm6, wp, T_free)
    ratio = (np.abs(free(np.linspace(0.0, T_free, 20001))[1]) / arm6.velocity_limit).max()
    assert 0.999 <= ratio <= 1.0 + 1e-9


def test_same_inputs_and_seed_give_bitwise_the_same_route_in_one_process(arm6, scene, route):
    other = gr.find_route(arm6, scene, arm6.home, GOAL, CLEARANCE, seed=1, self_clearance=None)  # another search
    again = gr.find_route(arm6, scene, arm6.home, GOAL, CLEARANCE, seed=0, self_clearance=None)
    assert again.raw_waypoints.tobytes() == route.raw_waypoints.tobytes()
    assert again.waypoints.tobytes() == route.waypoints.tobytes()
    assert other.raw_waypoints.tobytes() != route.raw_waypoints.tobytes()  # the seed matters


_FRESH = """
import sys
import numpy as np
import cfpath
from cfpath.planning import global_route as gr
from cfpath.planning import route_checks
from cfpath.planning.nonstop import nonstop_through
sys.path.insert(0, {root!r})
from tests.test_global_route import wall, GOAL, CLEARANCE
robot = cfpath.load_robot("arm6")
route = gr.find_route(robot, cfpath.Scene(wall()), robot.home, GOAL, CLEARANCE, seed=0, self_clearance=None)
print(route.waypoints.tobytes().hex())
"""


def test_same_inputs_and_seed_give_bitwise_the_same_route_in_a_fresh_process(route):
    root = str(Path(__file__).resolve().parents[1])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(Path(root) / "src"), os.environ.get("PYTHONPATH", "")]))
    out = subprocess.run([sys.executable, "-c", _FRESH.format(root=root)], capture_output=True, text=True, env=env,
                         timeout=120, check=True)
    assert out.stdout.split()[0] == route.waypoints.tobytes().hex()


def test_a_free_straight_line_needs_no_search(arm6):
    scene = cfpath.Scene([cfpath.Sphere([-0.6, -0.6, 0.2], 0.05)])
    route = gr.find_route(arm6, scene, arm6.home, GOAL, CLEARANCE, self_clearance=None)
    assert route.iterations == 0
    np.testing.assert_array_equal(route.waypoints, np.array([arm6.home, GOAL]))


def test_start_closer_than_the_clearance_is_refused_with_context(arm6):
    tool = arm6.tool_position(arm6.home)
    scene = cfpath.Scene([cfpath.Sphere(tool + [0.0, 0.0, 0.03], 0.02, name="ball")])
    with pytest.raises(cfpath.PlanningError, match="start") as info:
        gr.find_route(arm6, scene, arm6.home, GOAL, CLEARANCE, self_clearance=None)
    assert info.value.obstacle == "ball" and info.value.amount > 0.0


def test_shortcut_straightens_a_free_zigzag_and_never_lengthens():
    zigzag = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, -1.0], [3.0, 1.0], [4.0, 0.0]])
    assert route_checks.shortcut(zigzag, lambda a, b: True).tolist() == [[0.0, 0.0], [4.0, 0.0]]

    def outside_square(a, b):  # segment misses the square |x - 2| < 0.5, |y| < 0.5 (sampled finely)
        s = np.linspace(0.0, 1.0, 2001)[:, None]
        p = a + s * (b - a)
        return not np.any((np.abs(p[:, 0] - 2.0) < 0.5) & (np.abs(p[:, 1]) < 0.5))

    detour = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0], [3.0, 2.0], [3.0, 0.0], [4.0, 0.0]])
    short = route_checks.shortcut(detour, outside_square)
    assert all(outside_square(a, b) for a, b in itertools.pairwise(short))
    assert route_checks.path_length(short) < route_checks.path_length(detour) - 1.0
    np.testing.assert_array_equal(short[[0, -1]], detour[[0, -1]])


def test_plan_falls_back_on_the_global_route_and_certifies_it(arm6, scene, route):
    duration = max(10.0, 1.05 * gr.route_duration(arm6, route.waypoints))
    plan = cfpath.plan(arm6, scene, arm6.home, GOAL, duration, CLEARANCE, fallback="ompl", self_clearance=None)
    assert plan.route == "global"
    np.testing.assert_array_equal(plan.route_waypoints, route.waypoints)  # the same seeded route as find_route's
    assert plan.min_clearance >= CLEARANCE
    q = plan.trajectory(np.linspace(0.0, plan.duration, 4001))[0]
    assert dense_distances(arm6, scene, q).min() >= CLEARANCE - 1e-6
    again = cfpath.plan(arm6, scene, arm6.home, GOAL, duration, CLEARANCE, fallback="ompl", self_clearance=None)
    np.testing.assert_array_equal(again.trajectory.waypoints, plan.trajectory.waypoints)
    assert again.min_clearance == plan.min_clearance
    local = cfpath.plan(arm6, cfpath.Scene([cfpath.Sphere([0.35, 0.25, 0.40], 0.05)]), arm6.home, GOAL, 10.0, 0.05,
                        fallback="ompl")
    assert local.route == "local" and local.route_waypoints is None


def test_a_route_too_long_for_the_duration_says_what_it_needs(arm6, scene, route):
    needed = gr.route_duration(arm6, route.waypoints)
    with pytest.raises(cfpath.PlanningError, match="need a duration of at least") as info:
        cfpath.plan(arm6, scene, arm6.home, GOAL, 0.5 * needed, CLEARANCE, fallback="ompl", self_clearance=None)
    assert info.value.constraint == "velocity_limit"


def test_the_fallback_route_keeps_the_self_clearance_too(arm6, scene, route):
    # the obstacle-only route passes a via where base_link and link_2 overlap; the planner's route keeps both
    # constraint kinds, and the plan through it is certified against both
    assert arm6.self_distances(route.waypoints[1]).min() < 0.005
    # (seed 5: a short search, for CI time; with the self pairs the passage through the window is narrow, and
    # seed 0 needs 13 times more tree extensions than without them)
    plan = cfpath.plan(arm6, scene, arm6.home, GOAL, 12.0, CLEARANCE, fallback="ompl", seed=5)
    assert plan.route == "global" and plan.min_clearance >= CLEARANCE and plan.min_self_clearance >= 0.005
    # the route itself: its waypoints keep the self pairs' padding, its segments (densely) the self clearance
    wp = np.asarray(plan.route_waypoints)
    assert min(arm6.self_distances(qk).min() for qk in wp) >= 0.005 + gr.DEFAULT_SELF_PADDING - 1e-9
    assert min(arm6.self_distances(qk).min() for qk in _segment_samples(wp, 2e-3)) >= 0.005 - 1e-9
    q = plan.trajectory(np.linspace(0.0, plan.duration, 2001))[0]
    assert dense_distances(arm6, scene, q).min() >= CLEARANCE - 1e-6
    assert min(arm6.self_distances(qk).min() for qk in q[::4]) >= 0.005 - 1e-6


def test_with_a_fallback_the_local_method_gets_one_pass_and_no_rescue(arm6, scene, route):
    events: list[str] = []
    strategy = cfpath.planning.strategy.Strategy(observe=events.append)
    duration = max(10.0, 1.05 * gr.route_duration(arm6, route.waypoints))
    plan = cfpath.plan(arm6, scene, arm6.home, GOAL, duration, CLEARANCE, fallback="ompl", self_clearance=None,
                       strategy=strategy)
    assert plan.route == "global"
    local = events[:events.index("solved")] if "solved" in events else events
    assert "rescue pass" not in local and "layout 0" in local
    events.clear()
    with pytest.raises(cfpath.PlanningError):
        cfpath.plan(arm6, scene, arm6.home, GOAL, duration, CLEARANCE, fallback=None, self_clearance=None,
                    strategy=strategy)
    assert "rescue pass" in events
