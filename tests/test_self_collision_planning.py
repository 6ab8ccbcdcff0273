"""Self-collision as a planning constraint, and the cell (fixed-base contacts, allowed contacts), checked against an
independent Pinocchio + Coal re-check built from the files (the SRDF's pairs), not against cfpath's own model."""

from __future__ import annotations

import warnings

import coal
import numpy as np
import pinocchio as pin
import pytest

import cfpath

from .conftest import random_configurations
from .test_self_collision import independent, link_distances

#: UR5 start and goal, both > 2 cm from self-contact, whose nominal quintic folds wrist 1 into the base (found by a
#: seeded search over random pairs: the independent check gives −16 mm on the nominal)
FOLD_START = [1.82, -1.941, 2.031, 0.365, -2.491, 2.941]
FOLD_GOAL = [-0.554, -0.155, 1.787, 2.919, -1.599, -2.286]
TABLE = cfpath.Box(center=[0.0, 0.0, -0.05], size=[2.0, 2.0, 0.1], name="table")


def dense_self(model, gmodel, traj, pairs, n: int = 2001) -> float:
    """Smallest independent distance of the link ``pairs`` over ``n`` samples of ``traj`` [m] (the SRDF's pairs
    minus the adjacent ones, which cfpath never pairs: see cfpath.model.collision)."""
    qs = traj(np.linspace(0.0, traj.duration, n))[0]
    return min(min(v for k, v in link_distances(model, gmodel, q).items() if k in pairs) for q in qs)


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_self_columns_match_the_independent_check(name, request):
    """The planner's self columns (one per SRDF link pair) give the independent distances at random configurations,
    and their gradients match finite differences of those distances."""
    robot = request.getfixturevalue(name)
    model, gmodel = independent(name)
    dm = cfpath.Scene().distance_model(robot, self_collision=True)
    assert [c.kind for c in dm.columns] == ["self"] * len(robot.self_collision_pairs)
    assert dm.names == tuple(f"{a}/{b}" for a, b in robot.self_collision_pairs)
    for q in random_configurations(robot, 10, seed=5):
        expected = link_distances(model, gmodel, q)
        got = dm.distances(q)
        np.testing.assert_allclose(got, [expected[p] for p in robot.self_collision_pairs], atol=2e-6)
    # the gradient n·(J₁ − J₂) of a pair against central differences of the independent distance (away from kinks:
    # a configuration where the pair is clear of contact)
    q = random_configurations(robot, 1, seed=8)[0]
    for o in range(0, dm.n_obstacles, 3):
        key = robot.self_collision_pairs[o]
        grad = dm.column_closest(q, o).gradient
        h = 1e-4
        fd = np.array([(link_distances(model, gmodel, q + h * e)[key] - link_distances(model, gmodel, q - h * e)[key])
                       / (2 * h) for e in np.eye(robot.nq)])
        np.testing.assert_allclose(grad, fd, atol=2e-3)


def test_plan_keeps_the_arm_from_folding_into_itself(ur5):
    """Without the self columns the UR5's plan (its nominal) self-collides; with them the certificate holds: the
    independent dense check stays above the certified bound, and the bound above the self clearance."""
    model, gmodel = independent("ur5")
    pairs = set(ur5.self_collision_pairs)
    # the SRDF's pairs, minus one across the wrist 3 joint (ee_link rides on wrist 3: adjacent bodies, never paired)
    assert set(link_distances(model, gmodel, ur5.home)) - pairs == {("ee_link", "wrist_2_link")}
    scene = cfpath.Scene()
    bare = cfpath.plan(ur5, scene, FOLD_START, FOLD_GOAL, 4.0, 0.02, self_clearance=None)
    assert bare.min_self_clearance == np.inf and not bare.windows
    assert dense_self(model, gmodel, bare.trajectory, pairs, 401) < -0.01  # folds into itself by more than a centimetre
    p = cfpath.plan(ur5, scene, FOLD_START, FOLD_GOAL, 4.0, 0.02)
    assert p.self_clearance == pytest.approx(0.005)
    assert p.windows, "the self columns deform the path"
    assert p.min_self_clearance >= 0.005
    dense = dense_self(model, gmodel, p.trajectory, pairs)
    assert dense >= p.min_self_clearance - 2e-6  # the certificate is a lower bound of the true minimum
    assert min(p.self_pair_clearance.values()) >= p.min_self_clearance - 2e-6
    assert p.obstacle_clearance == {} and p.min_clearance == np.inf  # obstacles only (there are none)
    # a larger self clearance is kept too (certified, re-checked)
    p2 = cfpath.plan(ur5, scene, FOLD_START, FOLD_GOAL, 4.0, 0.02, self_clearance=0.02)
    assert p2.min_self_clearance >= 0.02
    assert dense_self(model, gmodel, p2.trajectory, pairs, 801) >= 0.02 - 2e-6


def test_self_colliding_goal_is_refused_by_plan_with_both_links(ur5):
    goal = [0, -1.5708, 3.1, -1.5708, -1.5708, 0]
    with pytest.raises(cfpath.PlanningError, match=r"goal is in self-collision: links 'upper_arm_link' and "
                                                   r"'wrist_1_link' overlap by 7\d\.\d mm") as info:
        cfpath.plan(ur5, cfpath.Scene(), ur5.home, goal, 3.0, 0.02)
    assert info.value.constraint == "self_collision"
    # with self-collision planning off, the same request plans (the old behaviour)
    cfpath.plan(ur5, cfpath.Scene(), ur5.home, goal, 3.0, 0.02, self_clearance=None)


def test_ur5_on_a_table_plans_and_reports_the_base_contact_once(ur5):
    goal = [0.5, -1.2, 1.0, -1.0, -1.5, 0.3]
    scene = cfpath.Scene([TABLE])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        p = cfpath.plan(ur5, scene, ur5.home, goal, 3.0, 0.02)
        cfpath.plan(ur5, scene, ur5.home, goal, 3.0, 0.02)
    contact = [w for w in caught if "base_link" in str(w.message) and "'table'" in str(w.message)]
    assert len(contact) == 1, [str(w.message) for w in caught]
    assert p.min_clearance >= 0.02
    # independent: every robot geometry that moves stays >= the clearance from the table, densely
    data, gdata = ur5.model.createData(), ur5.collision_model.createData()
    M = TABLE.placement()
    table = (TABLE.shape(), coal.Transform3s(M.rotation, M.translation))
    worst = np.inf
    for q in p.trajectory(np.linspace(0.0, 3.0, 301))[0]:
        pin.updateGeometryPlacements(ur5.model, data, ur5.collision_model, gdata, q)
        for g, go in enumerate(ur5.collision_model.geometryObjects):
            if go.parentJoint == 0:
                continue
            Mg = gdata.oMg[g]
            d = coal.distance(go.geometry, coal.Transform3s(Mg.rotation, Mg.translation), *table,
                              coal.DistanceRequest(), coal.DistanceResult())
            worst = min(worst, d)
    assert worst >= p.min_clearance - 2e-6


def test_clearance_errors_name_the_link_and_allowed_contacts(ur5):
    goal = np.array([0.5, -1.2, 1.0, -1.0, -1.5, 0.3])
    tool = ur5.tool_position(goal)
    fixture = cfpath.Sphere(tool, 0.03, name="fixture")
    with pytest.raises(cfpath.PlanningError, match=r"goal is -?[\d.e-]+ m from obstacle 'fixture' \(link '\w+'\)") as info:
        cfpath.plan(ur5, cfpath.Scene([fixture]), ur5.home, goal, 3.0, 0.02)
    assert info.value.obstacle == "fixture" and info.value.link in {link for pair in ur5.self_collision_pairs for link in pair}
    # every link that touches the fixture at the goal, allowed: the plan goes through (the others keep clearing it)
    touching = set()
    dm = cfpath.Scene([fixture]).distance_model(ur5)
    column = dm.columns[0]
    column.compute(ur5.model, dm.data, goal)
    for p, result in enumerate(column.results):
        if result.min_distance < 0.05:
            touching.add(dm.columns[0].geometry(p).name)
    links = {ur5.model.frames[go.parentFrame].name for go in ur5.collision_model.geometryObjects if go.name in touching}
    allowed = cfpath.Scene([fixture], allowed=[(link, "fixture") for link in sorted(links)])
    p = cfpath.plan(ur5, allowed, ur5.home, goal, 3.0, 0.02)
    assert p.min_clearance >= 0.02
    # validation: names that do not exist are errors listing what exists
    with pytest.raises(ValueError, match=r"no obstacle named 'nothing'; obstacles: fixture"):
        cfpath.Scene([fixture], allowed=[("wrist_3_link", "nothing")])
    with pytest.raises(ValueError, match=r"link 'gripper' has no collision geometry.*links: .*wrist_3_link"):
        cfpath.plan(ur5, cfpath.Scene([fixture], allowed=[("gripper", "fixture")]), ur5.home, goal, 3.0, 0.02)
    with pytest.raises(ValueError, match=r"allowed\[0\] must be a \(link, obstacle\) pair"):
        cfpath.Scene([fixture], allowed=["wrist_3_link"])


@pytest.mark.parametrize("name", ["arm6", "ur5", "panda"])
def test_self_distances_change_no_faster_than_the_reach_allows(name, request):
    """The rate-1 bound of the self columns: between nearby configurations every self distance (independent of
    cfpath's columns: robot.self_distances) changes by at most Σ_j reach_j |Δq_j| (the bound the certificate uses)."""
    robot = request.getfixturevalue(name)
    reach = cfpath.Scene().distance_model(robot, self_collision=True).reach
    rng = np.random.default_rng(3)
    worst = 0.0
    for q in random_configurations(robot, 40, seed=9):
        dq = rng.normal(size=robot.nq) * 0.02
        q2 = np.clip(q + dq, robot.lower, robot.upper)
        change = np.abs(robot.self_distances(q2) - robot.self_distances(q))
        worst = max(worst, float(change.max() / (reach @ np.abs(q2 - q))))
    assert 0.05 < worst <= 1.0 + 1e-6  # a bound that binds somewhere, never exceeded


def test_self_distances_change_only_through_the_joints_between_the_links(ur5):
    """Moving only the joints off a pair's kinematic path (its ``joint_mask`` zero) leaves its distance unchanged
    (independent: robot.self_distances); the window bounds rely on it."""
    dm = cfpath.Scene().distance_model(ur5, self_collision=True)
    assert dm.masked == list(range(dm.n_obstacles))
    for q in random_configurations(ur5, 5, seed=2):
        for o, column in enumerate(dm.columns):
            off_path = column.joint_mask == 0.0
            if not off_path.any():
                continue
            q2 = q.copy()
            q2[off_path] += 0.3
            assert abs(ur5.self_distances(q2)[o] - ur5.self_distances(q)[o]) < 1e-6
            q3 = q.copy()
            q3[~off_path] += 0.3
            assert abs(ur5.self_distances(q3)[o] - ur5.self_distances(q)[o]) > 1e-6


def test_a_failed_certificate_names_the_link(ur5):
    """A fixed-mode window too small to clear a sphere on the path: the error names the obstacle and the link the
    independent check finds closest to it there."""
    goal = np.array([0.5, -1.2, 1.0, -1.0, -1.5, 0.3])
    mid = 0.5 * (ur5.home + goal)
    sphere = cfpath.Sphere(ur5.tool_position(mid), 0.03, name="ball")
    with pytest.raises(cfpath.PlanningError, match=r"obstacle 'ball' \(link '\w+'\)") as info:
        cfpath.plan(ur5, cfpath.Scene([sphere]), ur5.home, goal, 3.0, 0.02, amplitude=np.zeros(6), period=1.0)
    assert info.value.constraint == "clearance" and info.value.obstacle == "ball"
    # independent: the link whose geometry is closest to the sphere at mid-trajectory (where the nominal hits it)
    data, gdata = ur5.model.createData(), ur5.collision_model.createData()
    pin.updateGeometryPlacements(ur5.model, data, ur5.collision_model, gdata, mid)
    M = sphere.placement()
    best = min(
        (coal.distance(go.geometry, coal.Transform3s(gdata.oMg[g].rotation, gdata.oMg[g].translation), sphere.shape(),
                       coal.Transform3s(M.rotation, M.translation), coal.DistanceRequest(), coal.DistanceResult()),
         ur5.model.frames[go.parentFrame].name)
        for g, go in enumerate(ur5.collision_model.geometryObjects))
    assert info.value.link == best[1]


def test_scenario_fields_self_clearance_and_allowed(ur5):
    from cfpath.errors import ScenarioError
    from cfpath.io.scenario import parse_scenario

    base = {"robot": "ur5", "start": "home", "goal": [0.5, -1.2, 1.0, -1.0, -1.5, 0.3], "duration": 3.0, "clearance": 0.02,
            "obstacles": [{"type": "box", "center": [0, 0, -0.05], "size": [2, 2, 0.1], "name": "table"}]}
    default = parse_scenario(base)
    assert default.self_clearance == pytest.approx(0.005) and default.allowed == ()
    s = parse_scenario({**base, "self_clearance": False, "allowed": [["base_link", "table"]]})
    assert s.self_clearance is None and s.plan_arguments(ur5)["self_clearance"] is None
    assert s.scene().allowed == (("base_link", "table"),)
    assert parse_scenario({**base, "self_clearance": 0.01}).plan_arguments(ur5)["self_clearance"] == 0.01
    with pytest.raises(ScenarioError, match="allowed"):
        parse_scenario({**base, "allowed": [["base_link"]]})
    with pytest.raises(ScenarioError, match="allowed.*no obstacle named 'floor'"):
        parse_scenario({**base, "allowed": [["base_link", "floor"]]}).scene()
    with pytest.raises(ScenarioError, match="self_clearance"):
        parse_scenario({**base, "self_clearance": -0.001})


def test_self_collision_plans_do_not_depend_on_earlier_plans(ur5):
    """A plan with self columns is a function of its inputs: the same after another plan on the same scene."""
    scene = cfpath.Scene()
    first = cfpath.plan(ur5, scene, FOLD_START, FOLD_GOAL, 4.0, 0.02)
    cfpath.plan(ur5, scene, FOLD_GOAL, FOLD_START, 5.0, 0.02, self_clearance=0.01)
    again = cfpath.plan(ur5, scene, FOLD_START, FOLD_GOAL, 4.0, 0.02)
    assert [w.amplitude.tobytes() for w in again.windows] == [w.amplitude.tobytes() for w in first.windows]
    assert again.min_self_clearance == first.min_self_clearance


@pytest.mark.parametrize("name", ["arm6", "ur5", "panda"])
def test_the_scans_self_bounds_are_below_the_true_distances(name, request):
    """The scan's self columns are computed at a few samples and bounded in configuration space elsewhere
    (planning.self_collision.scan_seed): every bound is below the independent distance (robot.self_distances, a
    fresh Coal query) at its sample, and most samples of a far pair are bounded, not computed."""
    import sys
    from pathlib import Path

    from cfpath.planning.self_collision import end_distances, planning_scene, scan_seed

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from benchmarks._tasks import random_scene

    robot = request.getfixturevalue(name)
    bounded = 0
    for seed in (7000, 7001, 7002):
        task = random_scene(robot, seed)
        stages = planning_scene(robot, task.scene(), task.clearance, 0.005)
        model = stages.model
        nominal = cfpath.Trajectory.quintic(task.start, task.goal, task.duration)
        ends = end_distances(model, np.array([task.start, task.goal]), np.array([0.0, task.duration]))
        t, d, exact = scan_seed(model, nominal, 65, task.clearance, (ends[0], ends[-1]))
        n = stages.n_scene
        true = np.array([robot.self_distances(q) for q in nominal(t)[0]])  # (samples, pairs), independent
        mapped = d[:, n:] - stages.offset[n:]
        assert np.all(mapped <= true + 2e-6), float((mapped - true).max())  # (2e-6: Coal's GJK accuracy)
        assert np.all(np.abs(mapped - true)[exact[:, n:]] < 2e-6)
        bounded += int((~exact[:, n:]).sum())
    assert bounded > 0.5 * 3 * len(t) * len(robot.self_collision_pairs)
