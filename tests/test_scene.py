"""Distances against analytic formulas, gradients against finite differences, obstacle validation."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

import cfpath

from .conftest import random_configurations
from .independent import dense_distances

PENDULUM = """<?xml version="1.0"?>
<robot name="pendulum">
  <link name="base"/>
  <link name="arm">
    <inertial><origin xyz="0.3 0 0"/><mass value="1.0"/><inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0.3 0 0"/><geometry><sphere radius="0.05"/></geometry></collision>
  </link>
  <joint name="hinge" type="revolute">
    <parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="2"/>
  </joint>
</robot>
"""


def load_urdf_text(tmp_path_factory, name: str, text: str) -> cfpath.Robot:
    path = tmp_path_factory.mktemp("urdf") / f"{name}.urdf"
    path.write_text(text)
    return cfpath.load_robot(path)


@pytest.fixture(scope="module")
def pendulum(tmp_path_factory):
    return load_urdf_text(tmp_path_factory, "pendulum", PENDULUM)


def sphere_centre(theta: float) -> np.ndarray:
    return np.array([0.3 * math.cos(theta), 0.3 * math.sin(theta), 0.0])


def segment_distance(p, a, b) -> float:
    ab = b - a
    s = np.clip((p - a) @ ab / (ab @ ab), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + s * ab)))


def test_sphere_sphere_distance_is_analytic_and_signed(pendulum):
    scene = cfpath.Scene([cfpath.Sphere([0.3, 0.2, 0.0], 0.1)])
    for theta in np.linspace(-1.0, 1.5, 26):
        expected = np.linalg.norm(sphere_centre(theta) - [0.3, 0.2, 0.0]) - 0.05 - 0.1
        assert scene.distance(pendulum, [theta]) == pytest.approx(expected, abs=1e-9)
    assert scene.distance(pendulum, [math.atan2(0.2, 0.3)]) < 0  # penetrating: negative


def test_sphere_capsule_distance_is_analytic(pendulum):
    # capsule along world y (rpy rotates its local z onto y), centred at (0.45, 0, 0), length 0.2, radius 0.03
    scene = cfpath.Scene([cfpath.Capsule([0.45, 0.0, 0.0], 0.03, 0.2, rpy=[math.pi / 2, 0, 0])])
    a, b = np.array([0.45, -0.1, 0.0]), np.array([0.45, 0.1, 0.0])
    for theta in np.linspace(-1.2, 1.2, 25):
        expected = segment_distance(sphere_centre(theta), a, b) - 0.05 - 0.03
        assert scene.distance(pendulum, [theta]) == pytest.approx(expected, abs=1e-7)


def test_box_cylinder_and_mesh_distances(pendulum, tmp_path):
    box = cfpath.Box([0.3, 0.3, 0.0], [0.1, 0.1, 0.1])
    cyl = cfpath.Cylinder([-0.3, 0.0, 0.0], 0.05, 0.5)
    mesh_path = tmp_path / "cube.stl"
    write_cube_stl(mesh_path, 0.1)
    mesh = cfpath.Mesh(mesh_path, center=[0.3, 0.3, 0.0], name="cube")
    scene = cfpath.Scene([box, cyl, mesh])
    for theta in (0.0, 0.5, 1.0, 2.5):
        c = sphere_centre(theta)
        d_box = np.linalg.norm(np.maximum(np.abs(c - [0.3, 0.3, 0.0]) - 0.05, 0.0)) - 0.05
        d_cyl = max(np.linalg.norm(c[:2] - [-0.3, 0.0]) - 0.05, 0.0) - 0.05  # sphere stays within the length
        d = scene.distances(pendulum, [theta])
        assert d[0] == pytest.approx(d_box, abs=1e-7)
        assert d[1] == pytest.approx(d_cyl, abs=1e-6)
        assert d[2] == pytest.approx(d_box, abs=1e-6)  # the cube mesh, through its hull, equals the box


def write_cube_stl(path, edge: float) -> None:
    h = edge / 2
    v = np.array([[x, y, z] for x in (-h, h) for y in (-h, h) for z in (-h, h)])
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1), (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
    with open(path, "wb") as f:
        f.write(b"\0" * 80 + struct.pack("<I", len(faces)))
        for tri in faces:
            f.write(struct.pack("<3f", 0, 0, 0))
            for i in tri:
                f.write(struct.pack("<3f", *v[i]))
            f.write(b"\0\0")


@pytest.mark.parametrize("name", ["arm6", "ur5"])
def test_gradient_matches_finite_differences(name, request):
    robot = request.getfixturevalue(name)
    for q in random_configurations(robot, 8, seed=11):
        tool = robot.tool_position(q)
        # distance to a sphere is C¹ for convex robot shapes (box–cylinder contacts can have kinks: no FD there)
        scene = cfpath.Scene([cfpath.Sphere(tool + [0.12, 0.05, 0.02], 0.04), cfpath.Sphere(tool + [-0.1, 0.15, 0.0], 0.03)])
        h = 1e-4  # GJK pairs (cylinder, box, hull) are accurate to ~1e-6 m: a smaller step would measure that noise
        for o, od in enumerate(scene.closest(robot, q)):
            fd_grad = np.array([(scene.distances(robot, q + h * e)[o] - scene.distances(robot, q - h * e)[o]) / (2 * h) for e in np.eye(robot.nq)])
            np.testing.assert_allclose(od.gradient, fd_grad, atol=1e-4)
            assert abs(od.distance) == pytest.approx(float(np.linalg.norm(od.obstacle_point - od.robot_point)), abs=1e-7)


@pytest.mark.parametrize("name", ["arm6", "ur5", "panda"])
def test_fixed_base_geometry_counts_though_it_is_computed_once(name, request):
    """The base link's distance to a fixed obstacle is computed once (then its pair is off the hot path): a sphere
    beside the base, closer to it than to any moving link, still gives the independent Coal distance, and
    closest() names the base."""
    robot = request.getfixturevalue(name)
    base = [go for go in robot.collision_model.geometryObjects if go.parentJoint == 0]
    assert base, "these robots have a fixed base geometry"
    # a sphere 2 cm outside the base geometry's bounding sphere, along +x from its centre
    go = base[0]
    go.geometry.computeLocalAABB()
    middle = go.placement.act(np.array(go.geometry.aabb_center))
    centre = middle + np.array([go.geometry.aabb_radius + 0.03, 0.0, 0.0])
    scene = cfpath.Scene([cfpath.Sphere(centre, 0.01, name="by_the_base"), cfpath.Sphere([2.0, 0.0, 0.5], 0.1)])
    qs = random_configurations(robot, 12, seed=4)
    expected = dense_distances(robot, scene, qs)
    got = np.array([scene.distances(robot, q) for q in qs])
    np.testing.assert_allclose(got, expected, atol=2e-6)
    checker = scene.checker(robot)
    column = checker.distance_column(qs, 0)
    np.testing.assert_allclose(column, expected[:, 0], atol=2e-6)
    base_names = {go.name for go in base}
    hits = 0
    for q, d in zip(qs, expected):
        od = scene.closest(robot, q)[0]
        assert od.distance == pytest.approx(d[0], abs=2e-6)
        hits += od.geometry in base_names
    assert hits > 0, "the base was the closest geometry somewhere"


def test_closest_reports_witness_points_and_link(pendulum):
    scene = cfpath.Scene([cfpath.Sphere([0.6, 0.0, 0.0], 0.1, name="ball")])
    (od,) = scene.closest(pendulum, [0.0])
    assert od.obstacle == "ball" and od.distance == pytest.approx(0.15)
    assert od.link == "arm" and od.geometry.startswith("arm")
    np.testing.assert_allclose(od.robot_point, [0.35, 0, 0], atol=1e-9)
    np.testing.assert_allclose(od.obstacle_point, [0.5, 0, 0], atol=1e-9)
    np.testing.assert_allclose(od.normal, [1, 0, 0], atol=1e-9)
    np.testing.assert_allclose(od.gradient, [0.0], atol=1e-9)  # moving tangentially does not change d at θ = 0


def test_hull_distance_never_exceeds_mesh_distance(ur5):
    robot_mesh = cfpath.load_robot("ur5", convex_hulls=False)
    for q in random_configurations(ur5, 5, seed=12):
        tool = ur5.tool_position(q)
        scene = cfpath.Scene([cfpath.Sphere(tool + [0.2, 0.0, 0.0], 0.05)])
        assert scene.distance(ur5, q) <= scene.distance(robot_mesh, q) + 1e-9


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: cfpath.Sphere([0, 0, 0], -0.1), "sphere.radius"),
        (lambda: cfpath.Sphere([0, np.nan, 0], 0.1), "sphere.center"),
        (lambda: cfpath.Sphere([0, 0], 0.1), "3 numbers"),
        (lambda: cfpath.Box([0, 0, 0], [0.1, 0, 0.1]), "box.size"),
        (lambda: cfpath.Cylinder([0, 0, 0], 0.1, math.inf), "cylinder.length"),
        (lambda: cfpath.Capsule([0, 0, 0], 0.1, 0.2, rpy=[0, "x", 0]), "capsule.rpy"),
        (lambda: cfpath.Mesh("/no/such/file.stl"), "mesh.path"),
    ],
)
def test_obstacles_are_validated(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_scene_names_are_unique_and_defaulted():
    scene = cfpath.Scene([cfpath.Sphere([0, 0, 1], 0.1), cfpath.Box([1, 0, 0], [0.1, 0.1, 0.1], name="crate")])
    assert scene.names == ("sphere0", "crate")
    with pytest.raises(ValueError, match="unique"):
        cfpath.Scene([cfpath.Sphere([0, 0, 1], 0.1, name="a"), cfpath.Sphere([0, 0, 2], 0.1, name="a")])
    with pytest.raises(TypeError, match="obstacles"):
        cfpath.Scene(["not an obstacle"])


SLIDER = """<?xml version="1.0"?>
<robot name="slider">
  <link name="base"/>
  <link name="l1">
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.04" length="0.1"/></geometry></collision>
  </link>
  <link name="l2">
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.06 0.06 0.06"/></geometry></collision>
  </link>
  <link name="l3">
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0.1 0 0"/><geometry><sphere radius="0.03"/></geometry></collision>
  </link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" velocity="3" effort="100"/></joint>
  <joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.1"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.8" velocity="1" effort="100"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="0 0 0" rpy="0.3 0.2 0.1"/><axis xyz="0.6 0 0.8"/>
    <limit lower="-3" upper="3" velocity="3" effort="100"/></joint>
</robot>
"""


@pytest.fixture(scope="module")
def slider(tmp_path_factory):
    """Revolute – prismatic – revolute (unaligned axis): the slide's travel extends the first joint's reach."""
    return load_urdf_text(tmp_path_factory, "slider", SLIDER)


@pytest.mark.parametrize("name", ["arm6", "ur5", "panda", "slider"])
def test_reach_bounds_the_speed_of_every_robot_point(name, request):
    """|ṗ| <= Σ_j R_j |q̇_j| for points of every collision geometry (corners of its local box), by finite differences."""
    import itertools

    import pinocchio as pin

    robot = request.getfixturevalue(name)
    reach = cfpath.Scene([cfpath.Sphere([2.0, 2.0, 2.0], 0.1)]).checker(robot).reach
    model, data = robot.model, robot.model.createData()
    gmodel = robot.collision_model
    gdata = gmodel.createData()
    rng = np.random.default_rng(15)
    h = 1e-6
    for q in random_configurations(robot, 10, seed=15):
        v = rng.normal(size=robot.nq)
        bound = float(reach @ np.abs(v))
        corners = []
        for sign in (1.0, -1.0):
            pin.updateGeometryPlacements(model, data, gmodel, gdata, q + sign * h * v)
            pts = []
            for g, go in enumerate(gmodel.geometryObjects):
                go.geometry.computeLocalAABB()
                lo, hi = np.array(go.geometry.aabb_local.min_), np.array(go.geometry.aabb_local.max_)
                for c in itertools.product(*zip(lo, hi)):
                    pts.append(gdata.oMg[g].act(np.array(c)))
            corners.append(np.array(pts))
        speed = np.linalg.norm(corners[0] - corners[1], axis=1) / (2 * h)
        assert speed.max() <= bound * (1 + 1e-6) + 1e-9, (speed.max(), bound)


def geometry_points(geometry, rng) -> np.ndarray:
    """Points of a collision geometry in its own frame: a convex hull's vertices, a box's corners, and samples of the
    surfaces of spheres, cylinders (rims) and capsules (caps)."""
    import coal

    u = rng.normal(size=(64, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    if isinstance(geometry, coal.ConvexBase):
        return np.array(geometry.points())
    if isinstance(geometry, coal.Box):
        half = np.array(geometry.halfSide)
        return np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    if isinstance(geometry, coal.Sphere):
        return geometry.radius * u
    if isinstance(geometry, coal.Capsule):
        ends = np.array([[0.0, 0.0, -geometry.halfLength], [0.0, 0.0, geometry.halfLength]])
        return np.concatenate([end + geometry.radius * u for end in ends])
    if isinstance(geometry, coal.Cylinder):
        angle = np.linspace(0.0, 2.0 * np.pi, 33)
        rim = np.stack([geometry.radius * np.cos(angle), geometry.radius * np.sin(angle), np.zeros_like(angle)], 1)
        return np.concatenate([rim + [0.0, 0.0, z] for z in (-geometry.halfLength, geometry.halfLength)])
    raise AssertionError(f"no point sampler for {type(geometry).__name__}")


@pytest.mark.parametrize("name", ["arm6", "ur5", "panda", "slider"])
def test_reach_within_a_box_bounds_the_speed_of_every_robot_point(name, request):
    """|ṗ| <= Σ_j ρ_j |q̇_j| with ρ = reach_within(box) anywhere in the box, for points of every collision geometry
    (by finite differences), one joint at a time and all together; ρ is never above the configuration-independent
    reach, and tighter than it somewhere on the real arms."""
    import pinocchio as pin

    robot = request.getfixturevalue(name)
    checker = cfpath.Scene([cfpath.Sphere([2.0, 2.0, 2.0], 0.1)]).checker(robot)
    model, data = robot.model, robot.model.createData()
    gmodel = robot.collision_model
    gdata = gmodel.createData()
    rng = np.random.default_rng(16)
    local = [geometry_points(go.geometry, rng) for go in gmodel.geometryObjects]
    h = 1e-6
    tightened = 0
    for k, centre in enumerate(random_configurations(robot, 12, seed=16)):
        half = rng.uniform(0.0, [0.02, 0.2, 1.0][k % 3], robot.nq)
        lower = np.maximum(centre - half, robot.lower)
        upper = np.minimum(centre + half, robot.upper)
        rho = checker.reach_within(lower, upper)
        assert np.all(rho <= checker.reach + 1e-12)
        tightened += int(np.any(rho < 0.9 * checker.reach))
        for q in [0.5 * (lower + upper), lower, upper, *rng.uniform(lower, upper, (3, robot.nq))]:
            for v in [*np.eye(robot.nq), rng.normal(size=robot.nq)]:
                moved = []
                for sign in (1.0, -1.0):
                    pin.updateGeometryPlacements(model, data, gmodel, gdata, q + sign * h * v)
                    placed = [gdata.oMg[g] for g in range(len(local))]
                    moved.append(np.concatenate([pts @ M.rotation.T + M.translation for M, pts in zip(placed, local)]))
                speed = np.linalg.norm(moved[0] - moved[1], axis=1) / (2 * h)
                bound = float(rho @ np.abs(v))
                assert speed.max() <= bound * (1 + 1e-6) + 1e-9, (speed.max(), bound, rho)
    if name != "slider":
        assert tightened > 0, "real arms: the box reach is tighter somewhere"
