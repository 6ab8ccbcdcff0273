"""Per-column Lipschitz bounds of the certificate (:mod:`cfpath.planning.certify_bounds`) and the self block (one Coal
query per configuration for every self pair), checked against dense independent distances: plain Coal queries on poses
computed here (obstacles, moving ones at each time; self pairs between every geometry of one link and of the other)."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

import cfpath
from cfpath.planning.certify import certificate_from, certified_samples
from cfpath.planning.self_collision import end_distances, planning_scene, scan_seed

from .conftest import random_configurations
from .test_moving import dense_moving

GOAL = np.array([1.2, 0.4, 1.9, 0.0, 0.5, 0.0])
T = 6.0


def windowed(arm6: cfpath.Robot) -> cfpath.Trajectory:
    """arm6 home → GOAL with two windows, one of them bending the elbow and wrist (self pairs move)."""
    nominal = cfpath.Trajectory.quintic(arm6.home, GOAL, T)
    return nominal.with_windows([
        cfpath.Window(1.0, 2.0, np.array([0.1, 0.2, -0.3, 0.0, 0.4, 0.0]), "cosine"),
        cfpath.Window(3.5, 1.5, np.array([-0.2, 0.1, 0.3, 0.5, -0.6, 0.0]), "cosine"),
    ])


def mixed_scene(arm6: cfpath.Robot, traj: cfpath.Trajectory) -> cfpath.Scene:
    """A fast sphere crossing the path near mid-time and a still box near the tool's path."""
    mid = arm6.tool_position(traj.position(0.5 * T))
    v = np.array([0.0, 0.5, 0.0])
    late = arm6.tool_position(traj.position(0.8 * T))
    return cfpath.Scene([
        cfpath.Sphere(mid - v * 0.5 * T + [0.0, 0.0, 0.08], 0.04, name="ball", motion=cfpath.Linear(velocity=v)),
        cfpath.Box(late + [0.0, 0.0, 0.1], [0.06, 0.06, 0.06], name="still"),
    ])


def dense_self(robot: cfpath.Robot, qs: np.ndarray) -> np.ndarray:
    """Each self-collision link pair's distance at each configuration ``(n, n_pairs)`` [m]: plain Coal queries
    between every geometry of one link and every geometry of the other (the robot's collision model, posed by
    Pinocchio here)."""
    model, data = robot.model, robot.model.createData()
    gmodel = robot.collision_model
    gdata = gmodel.createData()
    link = [model.frames[go.parentFrame].name for go in gmodel.geometryObjects]
    request = coal.DistanceRequest()
    out = np.full((len(qs), len(robot.self_collision_pairs)), np.inf)
    for k, q in enumerate(qs):
        pin.updateGeometryPlacements(model, data, gmodel, gdata, q)
        tf = [coal.Transform3s(M.rotation, M.translation) for M in gdata.oMg]
        for p, (a, b) in enumerate(robot.self_collision_pairs):
            for i in (i for i, n in enumerate(link) if n == a):
                for j in (j for j, n in enumerate(link) if n == b):
                    d = coal.distance(gmodel.geometryObjects[i].geometry, tf[i], gmodel.geometryObjects[j].geometry,
                                      tf[j], request, coal.DistanceResult())
                    out[k, p] = min(out[k, p], d)
    return out


def test_each_column_changes_no_faster_than_its_own_bound(arm6):
    """On every certificate interval, every column's dense distance changes no faster than that column's own
    Lipschitz bound (a self pair: the reach on the joints between its links; the still box: no obstacle speed),
    and those bounds are tighter than the one bound every column used to share."""
    traj = windowed(arm6)
    scene = mixed_scene(arm6, traj)
    stages = planning_scene(arm6, scene, 0.02, 0.005)
    model = stages.model
    model.reset()
    samples = certified_samples(model, traj, tolerance=1e-4)
    L = samples.column_speed
    assert L is not None and L.shape == (len(samples.t) - 1, model.n_obstacles)
    np.testing.assert_allclose(samples.speed_bound, L.max(axis=1))
    # the shared bound: the whole reach and the fastest obstacle, for every column
    shared = L[:, 0]  # the moving ball's column has the whole reach and its own speed
    assert model.column_speed[0] >= 0.5 and model.column_speed[1] == 0.0
    assert np.all(L[:, 1] < shared)  # the still box: the same reach, no speed
    self_cols = list(range(2, model.n_obstacles))
    assert np.all(L[:, self_cols] <= L[:, [1]] + 1e-15) and np.any(L[:, self_cols] < 0.5 * L[:, [1]])
    # dense distances: obstacles independently (the ball where it is at each time), self pairs by the SRDF check
    t = np.linspace(0.0, T, 6001)
    dense_obstacles = dense_moving(arm6, scene, traj, t)
    dense = np.hstack([dense_obstacles, dense_self(arm6, traj(t)[0])])
    assert np.isfinite(dense).all()
    k = np.minimum(np.searchsorted(samples.t, t[:-1], side="right") - 1, len(samples.t) - 2)
    rate = np.abs(np.diff(dense, axis=0)) / np.diff(t)[:, None]
    assert np.all(rate <= L[k] * (1.0 + 1e-9) + 1e-9)
    # and so the certificate is below every column's dense minimum (true distances: self columns mapped back)
    cert = certificate_from(samples)
    true_lower = (cert.obstacle_lower_bound - stages.offset) / stages.scale
    assert np.all(true_lower <= dense.min(axis=0) + 1e-9)
    # and tight where it matters: the certified minimum is within 2 mm of the dense one (as the planner sees it)
    mapped = dense * stages.scale + stages.offset
    assert mapped.min() - 2e-3 <= cert.lower_bound <= mapped.min() + 1e-9


@pytest.mark.parametrize("name", ["arm6", "ur5", "panda"])
def test_the_self_block_gives_every_self_column(name, request):
    """One query per configuration for every self pair gives each self column's distance (mapped as the planner
    maps it), and the end distances are those of the columns."""
    robot = request.getfixturevalue(name)
    stages = planning_scene(robot, cfpath.Scene([cfpath.Sphere([0.3, 0.3, 0.3], 0.05)]), 0.03, 0.005)
    model = stages.model
    assert model.block_columns == list(range(1, model.n_obstacles))
    qs = random_configurations(robot, 12, seed=3)
    block = np.full((len(qs), model.n_obstacles), np.nan)
    model.fill_block(qs, block)
    assert np.isnan(block[:, 0]).all()  # the obstacle column is left as it was
    columns = np.array([model.distance_column(qs, o) for o in range(model.n_obstacles)]).T  # a query per column
    np.testing.assert_allclose(block[:, 1:], columns[:, 1:], atol=2e-6)
    # fill() on some entries: the same distances, only where asked
    some = np.zeros(block.shape, dtype=bool)
    some[::2, 1:] = True
    some[1, 0] = True
    filled = np.full(block.shape, np.nan)
    model.fill(qs, filled, some)
    np.testing.assert_allclose(filled[some], columns[some], atol=2e-6)
    assert np.isnan(filled[~some]).all()
    np.testing.assert_allclose(end_distances(model, qs[:3], np.zeros(3)), columns[:3], atol=2e-6)


def test_the_scan_seed_bounds_every_self_column_from_below(ur5):
    """The scan's first grid: every self entry is the distance where it is marked exact and a lower bound of it
    elsewhere (the bisection computes every self column at the same samples)."""
    start = np.array([-0.8, -1.4, 1.8, -1.97, -1.57, 0.0])
    goal = np.array([0.8, -0.6, 1.2, -1.0, -0.6, 1.0])
    nominal = cfpath.Trajectory.quintic(start, goal, 5.0)
    stages = planning_scene(ur5, cfpath.Scene([cfpath.Sphere([0.3, -0.3, 0.3], 0.05)]), 0.02, 0.005)
    model = stages.model
    model.reset()
    ends = end_distances(model, np.array([start, goal]), np.array([0.0, 5.0]))
    t, d, exact = scan_seed(model, nominal, 65, 0.02, (ends[0], ends[-1]))
    truth = np.array([model.distance_column(nominal(t)[0], o) for o in range(model.n_obstacles)]).T
    cols = model.block_columns
    assert exact[:, cols].all(axis=1).sum() >= 3 and not exact[:, cols].all()  # some samples computed, not all
    assert np.all(exact[:, cols] == exact[:, cols[:1]])  # the same samples for every self column
    np.testing.assert_allclose(d[exact], truth[exact], atol=2e-6)
    assert np.all(d[~exact] <= truth[~exact] + 2e-6)
