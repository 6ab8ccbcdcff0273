"""Self-collision pairs and distances against an independent Pinocchio + Coal check built here from the files."""

from __future__ import annotations

import itertools

import coal
import numpy as np
import pinocchio as pin
import pytest

import cfpath
from cfpath.model import example_robot_data_share
from cfpath.model.collision import DEFAULT_SELF_CLEARANCE

from .conftest import random_configurations

SHARE = example_robot_data_share()
ROBOTS = SHARE / "example-robot-data" / "robots"
CASES = {  # name: (urdf, srdf, locked joints)
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "ur_description/srdf/ur5.srdf", ()),
    "panda": ("panda_description/urdf/panda.urdf", "panda_description/srdf/panda.srdf",
              ("panda_finger_joint1", "panda_finger_joint2")),
}


def independent(name: str):
    """Plain Pinocchio: model, hulls built directly by Coal, all pairs minus the SRDF's, grouped by link."""
    urdf, srdf, locked = CASES[name]
    model, gmodel, _ = pin.buildModelsFromUrdf(str(ROBOTS / urdf), package_dirs=[str(SHARE)])
    if locked:
        ids = [model.getJointId(j) for j in locked]
        model, gmodel = pin.buildReducedModel(model, gmodel, ids, pin.neutral(model))
    for go in gmodel.geometryObjects:
        if isinstance(go.geometry, coal.BVHModelBase):
            go.geometry.buildConvexHull(True, "Qt")
            go.geometry = go.geometry.convex
    gmodel.addAllCollisionPairs()
    pin.removeCollisionPairs(model, gmodel, str(ROBOTS / srdf))
    return model, gmodel


def link_distances(model, gmodel, q) -> dict[tuple[str, str], float]:
    data, gdata = model.createData(), gmodel.createData()
    pin.computeDistances(model, data, gmodel, gdata, q)
    out: dict[tuple[str, str], float] = {}
    for pair, result in zip(gmodel.collisionPairs, gdata.distanceResults):
        a = model.frames[gmodel.geometryObjects[pair.first].parentFrame].name
        b = model.frames[gmodel.geometryObjects[pair.second].parentFrame].name
        key = tuple(sorted((a, b)))
        out[key] = min(out.get(key, np.inf), result.min_distance)
    return out


@pytest.mark.parametrize("name", list(CASES))
def test_pairs_and_distances_match_the_srdf_check(name, request):
    robot = request.getfixturevalue(name)
    model, gmodel = independent(name)
    joint_of = {model.frames[go.parentFrame].name: go.parentJoint for go in gmodel.geometryObjects}
    reference = set(link_distances(model, gmodel, robot.home))
    pairs = set(robot.self_collision_pairs)
    assert pairs <= reference
    home = link_distances(model, gmodel, robot.home)
    for a, b in reference - pairs:  # what cfpath leaves out, and why
        ja, jb = joint_of[a], joint_of[b]
        fixed_together = ja == jb
        adjacent = model.parents[ja] == jb or model.parents[jb] == ja
        touching_at_home = home[(a, b)] < DEFAULT_SELF_CLEARANCE
        assert fixed_together or adjacent or touching_at_home, (a, b)
    assert ("upper_arm_link", "wrist_1_link") in pairs or name != "ur5"
    for q in random_configurations(robot, 30, seed=21):
        expected = link_distances(model, gmodel, q)
        got = robot.self_distances(q)
        np.testing.assert_allclose(got, [expected[p] for p in robot.self_collision_pairs], atol=1e-6)


def test_ur5_self_colliding_goal_is_refused_with_both_links():
    ur5 = cfpath.load_robot("ur5")
    goal = np.array([0, -1.5708, 3.1, -1.5708, -1.5708, 0])
    with pytest.raises(cfpath.PlanningError, match=r"goal is in self-collision: links 'upper_arm_link' and "
                                                   r"'wrist_1_link' overlap by 7\d\.\d mm") as info:
        ur5.check_self_collision(goal, "goal")
    assert info.value.constraint == "self_collision"
    model, gmodel = independent("ur5")
    depth = -link_distances(model, gmodel, goal)[("upper_arm_link", "wrist_1_link")]
    assert info.value.amount == pytest.approx(depth + DEFAULT_SELF_CLEARANCE, abs=1e-6)
    assert 0.07 < depth < 0.09
    ur5.check_self_collision(ur5.home, "start")
    with pytest.raises(cfpath.PlanningError, match="are .* mm apart"):  # a gap smaller than the clearance asked
        ur5.check_self_collision(ur5.home, "start", clearance=float(ur5.self_distances(ur5.home).min()) + 1e-3)


def test_sampled_pairs_follow_the_automatic_rule(arm6):
    """arm6 has no SRDF: non-adjacent pairs, minus those in collision at every sample (recomputed here)."""
    model, gmodel = arm6.model, arm6.collision_model
    links = [model.frames[go.parentFrame].name for go in gmodel.geometryObjects]
    joints = [go.parentJoint for go in gmodel.geometryObjects]
    expected = set()
    rng = np.random.default_rng(0)
    samples = rng.uniform(np.maximum(arm6.lower, -np.pi), np.minimum(arm6.upper, np.pi), size=(300, arm6.nq))
    g = gmodel.copy()
    g.removeAllCollisionPairs()
    candidates = [(a, b) for a, b in itertools.combinations(range(gmodel.ngeoms), 2)
                  if joints[a] != joints[b] and model.parents[joints[a]] != joints[b] and model.parents[joints[b]] != joints[a]]
    for a, b in candidates:
        g.addCollisionPair(pin.CollisionPair(a, b))
    always = np.ones(len(candidates), dtype=bool)
    for q in samples:
        data, gdata = model.createData(), g.createData()
        pin.computeDistances(model, data, g, gdata, q)
        always &= np.array([r.min_distance < 0 for r in gdata.distanceResults])
    expected = {tuple(sorted((links[a], links[b]))) for (a, b), al in zip(candidates, always) if not al}
    assert set(arm6.self_collision_pairs) == expected - set(arm6.self_collision.skipped_at_home)
    assert ("link_2", "link_4") in expected


def test_the_cache_does_not_change_results(ur5):
    q = random_configurations(ur5, 1, seed=3)[0]
    fresh = cfpath.load_robot("ur5")
    first = fresh.self_distances(q)
    fresh.self_distances(ur5.home)
    np.testing.assert_array_equal(fresh.self_distances(q), first)
    np.testing.assert_array_equal(ur5.self_distances(q), first)
    assert ur5.with_payload(1.0).self_collision_pairs == ur5.self_collision_pairs
