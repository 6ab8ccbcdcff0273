"""The pair bookkeeping of a robot–obstacle column (cfpath.geometry.columns.PairColumn): the pairs of two
base-fixed geometries are computed once and deactivated, and their minimum stands in as a constant floor.

That relies on Pinocchio's ``computeDistances`` skipping a deactivated pair (its result is left as it is, and its
index is never the one returned): checked here on the library itself, and the column's distances against an
independent Coal query of every pair (the fixed ones included) at random configurations.
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

import cfpath

from .conftest import random_configurations


def independent_distance(robot: cfpath.Robot, obstacle: cfpath.Obstacle, q: np.ndarray, fixed_only: bool = False
                         ) -> float:
    """The minimum over every robot collision geometry (fixed ones too; only those if ``fixed_only``) of its
    distance to ``obstacle``: one fresh ``coal.distance`` per geometry, no Pinocchio geometry data, no warm start."""
    model, gmodel = robot.model, robot.collision_model
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    shape, placement = obstacle.shape(), obstacle.placement()
    best = np.inf
    for go in gmodel.geometryObjects:
        if fixed_only and go.parentJoint != 0:
            continue
        pose = data.oMi[go.parentJoint] * go.placement
        result = coal.DistanceResult()
        coal.distance(go.geometry, coal.Transform3s(pose.rotation, pose.translation), shape,
                      coal.Transform3s(placement.rotation, placement.translation), coal.DistanceRequest(), result)
        best = min(best, float(result.min_distance))
    return best


def test_compute_distances_skips_deactivated_pairs(arm6):
    """The library property the column's floor relies on: a deactivated pair is not computed (a value written into
    its result survives the query) and is never the returned closest pair, even where it is the closest."""
    model = arm6.model
    # beside the base plate: at home the base's (fixed) pair is the closest
    distances = cfpath.Scene([cfpath.Sphere([0.15, 0.1, 0.0], 0.02)]).distance_model(arm6)
    column = distances.columns[0]
    assert column.fixed_pair is not None, "arm6's base geometry makes a fixed pair"
    p = column.fixed_pair
    assert not column.gdata.activeCollisionPairs[p]
    assert distances.distance_column(arm6.home[None, :], 0)[0] == column.fixed_distance
    assert column.compute(model, distances.data, arm6.home) == p
    saved = column.results[p].min_distance
    column.results[p].min_distance = 123.0
    data = model.createData()
    for q in [arm6.home, *random_configurations(arm6, 5, seed=3)]:
        index = pin.computeDistances(model, data, column.gmodel, column.gdata, q)
        assert index != p and index < column.n_pairs
        assert column.results[p].min_distance == 123.0
    column.results[p].min_distance = saved


@pytest.mark.parametrize("name", ["arm6", "ur5", "panda"])
def test_a_column_is_the_minimum_over_every_pair_fixed_ones_included(name, request):
    """``distance_column`` (active pairs, then the fixed floor) against an independent query of every pair, for an
    obstacle near the base (where a fixed pair can be the closest) and one in the workspace."""
    robot = request.getfixturevalue(name)
    # a sphere 2-6 cm beside the base's fixed geometries (clear of them: a contact would leave them out of the
    # column), where at home they are the closest
    def beside_base(sphere: cfpath.Sphere) -> bool:
        fixed = independent_distance(robot, sphere, robot.home, fixed_only=True)
        return 0.02 <= fixed <= 0.06 and fixed < independent_distance(robot, sphere, robot.home) + 1e-9

    near_base = next(sphere for z in (0.0, -0.03, 0.03, 0.06) for x in np.arange(0.05, 0.6, 0.01)
                     if beside_base(sphere := cfpath.Sphere([x, 0.02, z], 0.02)))
    obstacles = [near_base, cfpath.Box([0.35, 0.2, 0.4], [0.06, 0.05, 0.08])]
    model = cfpath.Scene(obstacles).distance_model(robot)
    model.reset()
    qs = np.vstack([robot.home, random_configurations(robot, 12, seed=11)])
    floor_closest = 0
    for o, obstacle in enumerate(obstacles):
        column = model.columns[o]
        got = model.distance_column(qs, o)
        truth = np.array([independent_distance(robot, obstacle, q) for q in qs])
        np.testing.assert_allclose(got, truth, atol=2e-6)  # (2e-6: Coal's GJK accuracy, as the certificate)
        floor_closest += int((got == column.fixed_distance).sum())
    assert floor_closest > 0  # some configurations where the fixed floor is the answer
