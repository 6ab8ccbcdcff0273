"""The public distance model on its own: analytic distances on arm6's primitive links, finite-difference gradients
on GJK pairs, witness points on both surfaces, robot–robot columns, and reset() against a fresh model."""

from __future__ import annotations

import warnings

import coal
import numpy as np
import pinocchio as pin
import pytest

import cfpath
from cfpath.geometry import PairColumn

from .conftest import random_configurations

BOX = cfpath.Box([0.25, 0.35, 0.6], [0.08, 0.06, 0.1], rpy=[0.3, -0.2, 0.4], name="box")
CYLINDER = cfpath.Cylinder([0.55, 0.1, 0.45], 0.03, 0.12, rpy=[1.2, 0.3, 0.0], name="cylinder")
SPHERE = cfpath.Sphere([0.35, 0.25, 0.40], 0.05, name="sphere")


# -- independent signed distance functions, local frames ----------------------------------------------------------

def sdf_sphere(p: np.ndarray, radius: float) -> float:
    return float(np.linalg.norm(p)) - radius


def sdf_cylinder(p: np.ndarray, radius: float, half: float) -> float:
    dr, dz = float(np.hypot(p[0], p[1])) - radius, abs(float(p[2])) - half
    if dr <= 0.0 and dz <= 0.0:
        return max(dr, dz)
    return float(np.hypot(max(dr, 0.0), max(dz, 0.0)))


def sdf_box(p: np.ndarray, half: np.ndarray) -> float:
    excess = np.abs(p) - half
    outside = float(np.linalg.norm(np.maximum(excess, 0.0)))
    return outside if outside > 0.0 else float(excess.max())


def robot_primitives(robot: cfpath.Robot, q: np.ndarray):
    """(name, pose in the base frame, sdf in the local frame) of each robot collision geometry, from Pinocchio's
    joint placements (not from the distance model)."""
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    out = []
    for go in robot.collision_model.geometryObjects:
        M = data.oMi[go.parentJoint] * go.placement
        g = go.geometry
        if isinstance(g, coal.Sphere):
            out.append((go.name, M, lambda p, r=g.radius: sdf_sphere(p, r)))
        elif isinstance(g, coal.Cylinder):
            out.append((go.name, M, lambda p, r=g.radius, h=g.halfLength: sdf_cylinder(p, r, h)))
        else:  # pragma: no cover - arm6 has only spheres and cylinders
            raise TypeError(f"unexpected geometry {type(g).__name__}")
    return out


def test_arm6_against_a_sphere_is_the_analytic_minimum_over_its_links(arm6):
    """Signed distance from a sphere to a convex solid = the solid's signed distance at the centre − radius.

    Apart, exact. Penetrating, negative and never shallower than the true depth: Coal's sphere–cylinder depth is
    the radial one even where the cap is nearer (measured: −0.0255 m where the true depth is 0.0031 m), which errs
    on the safe side.
    """
    apart = deep = 0
    for q in random_configurations(arm6, 30, seed=5):
        tool = arm6.tool_position(q)
        for centre, radius in ((tool + [0.06, -0.03, 0.02], 0.04), (tool + [0.01, 0.0, 0.0], 0.03)):  # far, penetrating
            model = cfpath.DistanceModel(arm6, [cfpath.Sphere(centre, radius)])
            expected = min(sdf(M.actInv(centre)) for _, M, sdf in robot_primitives(arm6, q)) - radius
            got = model.distances(q)[0]
            if expected >= 0.0:
                assert got == pytest.approx(expected, abs=2e-6)
                apart += 1
            else:
                assert got < 0.0 and got <= expected + 2e-6
                deep += 1
    assert apart >= 10 and deep >= 10


def test_witness_points_lie_on_both_surfaces(arm6):
    model = cfpath.DistanceModel(arm6, [BOX, CYLINDER, SPHERE], ["box", "cylinder", "sphere"])
    box_pose, cyl_pose = BOX.placement(), CYLINDER.placement()
    obstacle_sdf = [
        lambda p: sdf_box(box_pose.actInv(p), 0.5 * BOX.size),
        lambda p: sdf_cylinder(cyl_pose.actInv(p), CYLINDER.radius, 0.5 * CYLINDER.length),
        lambda p: sdf_sphere(p - SPHERE.center, SPHERE.radius),
    ]
    for q in random_configurations(arm6, 20, seed=8):
        primitives = {name: (M, sdf) for name, M, sdf in robot_primitives(arm6, q)}
        for o, od in enumerate(model.closest(q, gradient=False)):
            M, sdf = primitives[od.geometry]
            assert sdf(M.actInv(od.robot_point)) == pytest.approx(0.0, abs=2e-6)
            assert obstacle_sdf[o](od.obstacle_point) == pytest.approx(0.0, abs=2e-6)
            gap = od.obstacle_point - od.robot_point
            assert float(np.linalg.norm(gap)) == pytest.approx(abs(od.distance), abs=1e-7)
            if abs(od.distance) > 1e-4:
                np.testing.assert_allclose(od.normal, np.sign(od.distance) * gap / np.linalg.norm(gap), atol=1e-9)


def central_difference(f, q: np.ndarray, h: float) -> np.ndarray:
    return np.array([(f(q + h * e) - f(q - h * e)) / (2.0 * h) for e in np.eye(len(q))])


def tighten(model: cfpath.DistanceModel) -> cfpath.DistanceModel:
    """GJK to 1e-12 from a cold start, for finite differences: with Coal's defaults (and Pinocchio's warm start) a
    GJK distance is noisy at ~4e-7 m (measured), which a central difference with h = 1e-4 turns into ~5e-3 m/rad."""
    for column in model.columns:
        for request in column.gdata.distanceRequests:
            request.gjk_tolerance = 1e-12
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", DeprecationWarning)  # the only switch of the warm start Pinocchio sets
                request.enable_cached_gjk_guess = False
    return model


@pytest.mark.parametrize("name", ["arm6", "ur5"])
def test_gradients_on_gjk_pairs_match_finite_differences(name, request):
    """Box and cylinder obstacles (GJK/EPA pairs, made precise by :func:`tighten`; h = 1e-4); configurations where
    two pairs are within 5 mm of the minimum (a kink of the minimum may lie within the step) are skipped."""
    robot = request.getfixturevalue(name)
    h = 1e-4
    checked = 0
    for q in random_configurations(robot, 12, seed=21):
        tool = robot.tool_position(q)
        obstacles = [cfpath.Box(tool + [0.1, 0.05, 0.0], [0.06, 0.05, 0.08], rpy=[0.2, 0.4, -0.3]),
                     cfpath.Cylinder(tool + [-0.05, 0.12, 0.03], 0.03, 0.1, rpy=[0.7, 0.0, 0.5])]
        model = tighten(cfpath.DistanceModel(robot, obstacles))
        for o in range(2):
            pairs = model.near_pairs(q, o, 5e-3)
            if len(pairs) != 1:
                continue  # two geometries within 5 mm of the minimum: the FD step may cross a kink
            (p, d, grad), = pairs
            column = model.columns[o]

            def pair_distance(qq, p=p, column=column, model=model):
                column.compute(model.model, model.data, qq)
                return column.results[p].min_distance

            fd = central_difference(pair_distance, q, h)
            np.testing.assert_allclose(grad, fd, atol=2e-4, rtol=1e-3)
            od = model.column_closest(q, o)
            np.testing.assert_allclose(od.gradient, grad, atol=1e-5)  # the same pair (recomputed: warm start)
            assert od.distance == pytest.approx(d, abs=1e-9)
            checked += 1
    assert checked >= 10


def test_a_robot_robot_column_plugs_in(arm6):
    """A self-collision column (link 1 against links 4–6) built from PairColumn: distances equal direct Coal calls
    on the placed geometries, its gradient (both sides moving) matches finite differences, and the model's reach
    doubles (both witness points move)."""
    robot_geometry = arm6.collision_model.copy()
    robot_geometry.removeAllCollisionPairs()
    objects = list(robot_geometry.geometryObjects)
    first = [k for k, go in enumerate(objects) if go.parentJoint == 1]
    second = [k for k, go in enumerate(objects) if go.parentJoint >= 4]
    pairs = [(a, b) for a in first for b in second]
    model_data = arm6.model.createData()
    column = PairColumn("self", "self", robot_geometry, pairs, arm6.model, model_data)
    model = tighten(cfpath.DistanceModel(arm6, [SPHERE], ["sphere"], columns=[column]))
    alone = cfpath.DistanceModel(arm6, [SPHERE], ["sphere"])
    assert model.n_obstacles == 2 and model.names == ("sphere", "self") and column.rate == 2.0
    np.testing.assert_array_equal(model.reach, 2.0 * alone.reach)
    lower, upper = arm6.lower, arm6.upper
    np.testing.assert_array_equal(model.reach_within(lower, upper), 2.0 * alone.reach_within(lower, upper))
    data = arm6.model.createData()
    gdata = arm6.collision_model.createData()
    request = coal.DistanceRequest()
    for q in random_configurations(arm6, 15, seed=3):
        pin.updateGeometryPlacements(arm6.model, data, arm6.collision_model, gdata, q)
        tf = [coal.Transform3s(gdata.oMg[k].rotation, gdata.oMg[k].translation) for k in range(len(objects))]
        expected = min(coal.distance(objects[a].geometry, tf[a], objects[b].geometry, tf[b], request,
                                     coal.DistanceResult()) for a, b in pairs)
        assert model.distances(q)[1] == pytest.approx(expected, abs=2e-6)
        od = model.column_closest(q, 1)
        fd = central_difference(lambda qq: model.distance_column(qq[None, :], 1)[0], q, 1e-4)
        np.testing.assert_allclose(od.gradient, fd, atol=2e-4, rtol=1e-3)


# -- reset() ------------------------------------------------------------------------------------------------------

def query_record(model: cfpath.DistanceModel, qs: np.ndarray) -> list[np.ndarray]:
    """Everything a sequence of queries returns: columns, closest pairs with witness points and gradients."""
    out = np.empty((len(qs), model.n_obstacles))
    model.fill(qs, out)
    record = [out, *[model.distance_column(qs[::3], o) for o in range(model.n_obstacles)]]
    for q in qs[::7]:
        for od in model.closest(q, gradient=True):
            record += [np.array([od.distance]), od.robot_point, od.obstacle_point, od.normal, od.gradient]
        for o in range(model.n_obstacles):
            record += [np.concatenate([[p, d], g]) for p, d, g in model.near_pairs(q, o, 0.05)]
    return record


@pytest.mark.parametrize("name", ["arm6", "ur5"])
def test_reset_returns_to_a_fresh_models_state(name, request):
    """After a different query history, reset() gives bitwise the answers of a freshly built model (and without
    it they differ: the GJK warm start carries over)."""
    robot = request.getfixturevalue(name)
    tool = robot.tool_position(robot.home)
    obstacles = [cfpath.Box(tool + [0.1, 0.05, 0.0], [0.06, 0.05, 0.08], rpy=[0.2, 0.4, -0.3]),
                 cfpath.Cylinder(tool + [-0.05, 0.12, 0.03], 0.03, 0.1, rpy=[0.7, 0.0, 0.5]),
                 cfpath.Capsule(tool + [0.0, -0.1, 0.1], 0.02, 0.08)]
    queries = random_configurations(robot, 60, seed=1)
    history = random_configurations(robot, 90, seed=2)
    scene = cfpath.Scene(obstacles)
    used = scene.distance_model(robot)
    used.fill(history, np.empty((len(history), 3)))
    stale = query_record(used, queries)
    fresh = query_record(cfpath.Scene(obstacles).distance_model(robot), queries)
    assert any(not np.array_equal(a, b) for a, b in zip(stale, fresh)), "the history matters without reset()"
    used.fill(history[::-1], np.empty((len(history), 3)))
    used.reset()
    again = query_record(used, queries)
    assert len(again) == len(fresh)
    for a, b in zip(again, fresh):
        np.testing.assert_array_equal(a, b)


def test_scene_queries_do_not_depend_on_earlier_queries(ur5):
    tool = ur5.tool_position(ur5.home)
    scene = cfpath.Scene([cfpath.Box(tool + [0.1, 0.05, 0.0], [0.06, 0.05, 0.08], rpy=[0.2, 0.4, -0.3])])
    q = random_configurations(ur5, 1, seed=9)[0]
    first = scene.distances(ur5, q)
    model = scene.distance_model(ur5)
    model.fill(random_configurations(ur5, 50, seed=10), np.empty((50, 1)))
    np.testing.assert_array_equal(scene.distances(ur5, q), first)
    np.testing.assert_array_equal(scene.closest(ur5, q)[0].gradient, cfpath.Scene(scene.obstacles).closest(ur5, q)[0].gradient)


def test_the_scene_caches_one_model_per_robot(arm6, ur5):
    scene = cfpath.Scene([SPHERE])
    assert scene.distance_model(arm6) is scene.checker(arm6) is scene.distance_model(arm6)
    assert scene.distance_model(ur5) is not scene.distance_model(arm6)
    assert isinstance(scene.distance_model(arm6), cfpath.DistanceModel)
    with pytest.raises(ValueError, match="names"):
        cfpath.DistanceModel(arm6, [SPHERE], ["a", "b"])


def test_other_column_types_go_through_their_own_methods(arm6):
    """Only PairColumn itself is inlined in the hot path; any other Column (here a subclass) is called."""

    class Counted(PairColumn):
        calls = 0

        def distances(self, model, data, qs):
            Counted.calls += 1
            return super().distances(model, data, qs)

    def column(cls):
        geometry = arm6.collision_model.copy()
        geometry.removeAllCollisionPairs()
        n = len(geometry.geometryObjects)
        oid = geometry.addGeometryObject(pin.GeometryObject("obstacle/box", 0, 0, BOX.placement(), BOX.shape()))
        return cls("box", "obstacle", geometry, [(k, oid) for k in range(n)], arm6.model, arm6.model.createData())

    qs = random_configurations(arm6, 20, seed=12)
    counted = cfpath.DistanceModel(arm6, columns=[column(Counted)])
    plain = cfpath.DistanceModel(arm6, [BOX], ["box"])
    np.testing.assert_array_equal(counted.distance_column(qs, 0), plain.distance_column(qs, 0))
    assert Counted.calls == 1
    assert counted.closest(qs[0])[0].distance == plain.closest(qs[0])[0].distance
