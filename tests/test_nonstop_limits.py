"""Moving through via points within the joint position limits (planning/nonstop.py, issue 18).

The C² spline's via states overshoot where a joint turns; near a limit the trajectory left it (``bench_global`` Panda
clutter-30 seed 12, refused by the fallback). Checked against dense samples of the trajectories (not against the
exact extrema the module uses) and, for the plan, against the independent Coal checker of ``tests/independent.py``.
"""

from __future__ import annotations

import warnings

import numpy as np

import cfpath
from benchmarks import bench_global as bg
from cfpath.planning.nonstop import nonstop_through, shape_preserving_states

from .independent import dense_distances


def _dense(traj: cfpath.Trajectory, n: int = 20001) -> np.ndarray:
    return traj(np.linspace(0.0, traj.duration, n))[0]


def test_shape_preserving_via_states_keep_every_joint_between_its_segment_ends():
    rng = np.random.default_rng(11)
    for _ in range(20):
        wp = rng.uniform(-2.0, 2.0, size=(rng.integers(3, 7), 6))
        wp[2, 1] = wp[1, 1]  # a joint that stands still on one segment
        base = cfpath.Trajectory.through(wp, 5.0)
        v, a = shape_preserving_states(wp, base.times)
        traj = cfpath.Trajectory(wp, base.times, (), v, a)
        for k in range(len(wp) - 1):
            t = np.linspace(base.times[k], base.times[k + 1], 2001)
            q = traj(t)[0]
            lo, hi = np.minimum(wp[k], wp[k + 1]), np.maximum(wp[k], wp[k + 1])
            assert np.all(q >= lo - 1e-12) and np.all(q <= hi + 1e-12)
    # the spline's via states overshoot the same waypoints somewhere (what the blend is for)
    spline = _dense(cfpath.Trajectory.through(wp, 5.0, stop=False))
    assert (spline.max(axis=0) > wp.max(axis=0) + 1e-3).any()


def test_the_spline_is_kept_bitwise_where_it_stays_within_the_limits(arm6):
    wp = np.array([arm6.home, arm6.home + 0.3, arm6.home + np.array([0.5, -0.2, 0.1, 0.3, -0.4, 0.2]),
                   arm6.home + 0.1])
    spline = cfpath.Trajectory.through(wp, 4.0, stop=False)
    assert np.all(_dense(spline) < arm6.upper) and np.all(_dense(spline) > arm6.lower)
    kept = nonstop_through(arm6, wp, 4.0)
    assert kept.velocities.tobytes() == spline.velocities.tobytes()
    assert kept.accelerations.tobytes() == spline.accelerations.tobytes()


def test_a_joint_that_would_leave_its_limit_is_blended_just_enough(arm6):
    # joint 1 rises to just below its upper limit, stays near it over the next via and comes back: the spline
    # overshoots the limit between those vias
    top = arm6.upper[1]
    wp = np.tile(arm6.home, (4, 1))
    wp[:, 1] = [top - 2.0, top - 0.05, top - 0.25, top - 1.8]
    wp[:, 0] = [0.0, 0.4, 1.6, 2.0]
    spline = cfpath.Trajectory.through(wp, 6.0, stop=False)
    assert _dense(spline)[:, 1].max() > top + 0.01
    traj = nonstop_through(arm6, wp, 6.0)
    q = _dense(traj)
    assert q[:, 1].max() <= top + 1e-9  # within the limit
    assert q[:, 1].max() >= top - 1e-4  # and not needlessly far from it (the largest blend that fits)
    np.testing.assert_allclose(traj(traj.times)[0], wp, atol=1e-12)  # through the vias
    others = [j for j in range(arm6.nq) if j != 1]
    assert traj.velocities[:, others].tobytes() == spline.velocities[:, others].tobytes()
    assert np.abs(traj.velocities[1:-1, 1]).max() > 0.0  # it still moves through the vias
    # C²: velocity and acceleration continuous across the vias
    for tv in traj.times[1:-1]:
        before, after = traj(np.array([tv - 1e-7]))[1:], traj(np.array([tv + 1e-7]))[1:]
        np.testing.assert_allclose(before[0], after[0], atol=1e-5)
        np.testing.assert_allclose(before[1], after[1], atol=1e-3)


def test_the_panda_route_that_overshot_its_limit_is_solved_moving_through_its_vias(panda):
    # bench_global Panda clutter-30 seed 12: resting at the vias needs 5.6 s of the 5 s asked; the spline through
    # them fit 5 s but left panda_joint2's limit by 0.25 rad, so the fallback refused the query
    start, goal, duration = bg.QUERIES["panda"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = cfpath.Scene(bg.make_scene("panda", panda, "clutter-30", 12))
    found = cfpath.plan(panda, scene, start, goal, duration, bg.CLEARANCE, fallback="ompl", seed=12)
    assert found.route == "global" and not found.trajectory.stops and found.duration == duration
    assert found.min_clearance >= bg.CLEARANCE
    t = np.linspace(0.0, duration, 2001)
    q, qd, _ = found.trajectory(t)
    assert np.all(q >= panda.lower - 1e-9) and np.all(q <= panda.upper + 1e-9)
    assert np.all(np.abs(qd) <= panda.velocity_limit * (1.0 + 1e-9))
    assert dense_distances(panda, scene, q).min() >= bg.CLEARANCE - 1e-6
    again = cfpath.plan(panda, scene, start, goal, duration, bg.CLEARANCE, fallback="ompl", seed=12)
    for a, b in ((again.trajectory.velocities, found.trajectory.velocities),
                 (again.trajectory.accelerations, found.trajectory.accelerations),
                 (again.trajectory(t)[0], q)):
        assert a.tobytes() == b.tobytes()  # bitwise the same plan, blend included
    assert again.min_clearance == found.min_clearance
