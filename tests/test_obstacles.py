"""Obstacle kinds carry their own behaviour: bounds against analytic extents, surfaces closed, outward and on the
shape the distances use, and new kinds plug into a Scene."""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

import coal
import numpy as np
import pytest

import cfpath

from .test_scene import write_cube_stl

RPY = [0.4, -0.7, 1.1]


def make_obstacles(tmp_path) -> list[cfpath.Obstacle]:
    mesh_path = tmp_path / "cube.stl"
    write_cube_stl(mesh_path, 0.1)
    return [
        cfpath.Sphere([0.1, -0.2, 0.3], 0.05),
        cfpath.Box([0.2, 0.1, 0.4], [0.1, 0.06, 0.2], rpy=RPY),
        cfpath.Cylinder([-0.3, 0.2, 0.1], 0.04, 0.15, rpy=RPY),
        cfpath.Capsule([0.0, 0.3, -0.1], 0.03, 0.12, rpy=RPY),
        cfpath.Mesh(mesh_path, center=[0.3, 0.3, 0.0], rpy=RPY, scale=2.0),
    ]


def local_sdf(ob: cfpath.Obstacle, p: np.ndarray) -> float:
    """Signed distance from ``p`` (obstacle frame) to the obstacle, analytically."""
    if isinstance(ob, cfpath.Sphere):
        return float(np.linalg.norm(p)) - ob.radius
    if isinstance(ob, (cfpath.Box, cfpath.Mesh)):
        half = 0.5 * np.asarray(ob.size) if isinstance(ob, cfpath.Box) else np.full(3, 0.1)  # the 0.1 cube × 2
        excess = np.abs(p) - half
        outside = float(np.linalg.norm(np.maximum(excess, 0.0)))
        return outside if outside > 0.0 else float(excess.max())
    if isinstance(ob, cfpath.Cylinder):
        dr, dz = float(np.hypot(p[0], p[1])) - ob.radius, abs(float(p[2])) - ob.length / 2
        return max(dr, dz) if dr <= 0 and dz <= 0 else float(np.hypot(max(dr, 0.0), max(dz, 0.0)))
    z = float(np.clip(p[2], -ob.length / 2, ob.length / 2))  # capsule: distance to the axis segment − radius
    return float(np.linalg.norm(p - [0.0, 0.0, z])) - ob.radius


def analytic_extent(ob: cfpath.Obstacle) -> np.ndarray:
    """Half-widths of the axis-aligned bounding box, from the support function h(±e_i) of each kind."""
    R = ob.placement().rotation
    if isinstance(ob, cfpath.Sphere):
        return np.full(3, ob.radius)
    if isinstance(ob, cfpath.Box):
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * (0.5 * ob.size)
        return np.abs(corners @ R.T).max(axis=0)
    if isinstance(ob, cfpath.Mesh):
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * 0.1
        return np.abs(corners @ R.T).max(axis=0)
    axis = R[:, 2]
    if isinstance(ob, cfpath.Cylinder):  # a disc of normal u has half-width r·sqrt(1 − u_i²) along e_i
        return ob.length / 2 * np.abs(axis) + ob.radius * np.sqrt(1.0 - axis**2)
    return ob.length / 2 * np.abs(axis) + ob.radius


def test_bounds_are_the_analytic_axis_aligned_boxes(tmp_path):
    for ob in make_obstacles(tmp_path):
        lower, upper = ob.bounds()
        np.testing.assert_allclose(upper - ob.center, analytic_extent(ob), atol=1e-12, err_msg=ob.kind)
        np.testing.assert_allclose(ob.center - lower, analytic_extent(ob), atol=1e-12, err_msg=ob.kind)
        vertices, _ = ob.surface(resolution=96)
        assert np.all(vertices >= lower - 1e-12) and np.all(vertices <= upper + 1e-12)
        # and tight: the fine surface reaches within 1e-3 of every face of the box
        np.testing.assert_allclose(vertices.min(axis=0), lower, atol=1e-3)
        np.testing.assert_allclose(vertices.max(axis=0), upper, atol=1e-3)


def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    v0, v1, v2 = vertices[faces[:, 0]], vertices[faces[:, 1]], vertices[faces[:, 2]]
    return float(np.einsum("ij,ij->i", v0, np.cross(v1, v2)).sum() / 6.0)


def analytic_volume(ob: cfpath.Obstacle) -> float:
    if isinstance(ob, cfpath.Sphere):
        return 4.0 / 3.0 * math.pi * ob.radius**3
    if isinstance(ob, cfpath.Box):
        return float(np.prod(ob.size))
    if isinstance(ob, cfpath.Mesh):
        return 0.2**3
    if isinstance(ob, cfpath.Cylinder):
        return math.pi * ob.radius**2 * ob.length
    return math.pi * ob.radius**2 * ob.length + 4.0 / 3.0 * math.pi * ob.radius**3


@pytest.mark.parametrize("resolution", [3, 8, 64])
def test_surfaces_are_closed_outward_and_on_the_shape(tmp_path, resolution):
    for ob in make_obstacles(tmp_path):
        vertices, faces = ob.surface(resolution=resolution)
        assert vertices.ndim == 2 and vertices.shape[1] == 3 and faces.shape[1] == 3 and faces.dtype.kind == "i"
        assert set(np.unique(faces)) == set(range(len(vertices))), f"{ob.kind}: every vertex is used"
        directed = Counter((int(a), int(b)) for f in faces for a, b in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0])))
        assert max(directed.values()) == 1, f"{ob.kind}: consistently oriented"
        assert all((b, a) in directed for a, b in directed), f"{ob.kind}: closed (every edge has a twin)"
        pose = ob.placement()
        local = (vertices - pose.translation) @ pose.rotation
        on = 1e-8 if isinstance(ob, cfpath.Mesh) else 1e-12  # an STL file stores float32 coordinates
        assert max(abs(local_sdf(ob, p)) for p in local) < on, f"{ob.kind}: vertices on the surface"
        volume = signed_volume(vertices, faces)  # > 0 only if the triangles face outwards
        assert 0.0 < volume <= analytic_volume(ob) * (1 + 1e-6), ob.kind
        if resolution == 64:  # inscribed polyhedra converge to the solid
            assert volume > 0.99 * analytic_volume(ob), ob.kind


def test_mesh_surface_is_the_hull_the_distances_use(tmp_path):
    mesh = make_obstacles(tmp_path)[-1]
    vertices, _ = mesh.surface()
    hull = np.array(mesh.shape().points()) @ mesh.placement().rotation.T + mesh.placement().translation
    assert len(vertices) == 8
    assert all(np.min(np.linalg.norm(hull - v, axis=1)) < 1e-12 for v in vertices)


@pytest.mark.parametrize("resolution", [2, 0, 2.5, True, "24"])
def test_surface_resolution_is_validated(resolution):
    with pytest.raises(ValueError, match="resolution"):
        cfpath.Sphere([0, 0, 0], 0.1).surface(resolution=resolution)


@dataclass(frozen=True)
class Ellipsoid(cfpath.Obstacle):
    """A kind defined outside cfpath: only shape, bounds and surface to write."""

    center: np.ndarray
    radii: tuple[float, float, float]
    name: str | None = None
    kind = "ellipsoid"

    def shape(self) -> coal.CollisionGeometry:
        return coal.Ellipsoid(*self.radii)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.center - np.asarray(self.radii), self.center + np.asarray(self.radii)

    def local_surface(self, resolution: int = 24) -> tuple[np.ndarray, np.ndarray]:
        vertices, faces = cfpath.Sphere([0, 0, 0], 1.0).local_surface(resolution)
        return vertices * np.asarray(self.radii), faces


def test_a_new_kind_plugs_into_a_scene(arm6):
    ellipsoid = Ellipsoid([0.35, 0.25, 0.40], (0.05, 0.05, 0.05))
    scene = cfpath.Scene([ellipsoid])
    assert scene.names == ("ellipsoid0",)
    sphere = cfpath.Scene([cfpath.Sphere([0.35, 0.25, 0.40], 0.05)])
    for q in (arm6.home, np.array([0.6, 0.2, 1.0, 0.0, 0.3, 0.0])):
        assert scene.distance(arm6, q) == pytest.approx(sphere.distance(arm6, q), abs=2e-6)  # a round ellipsoid
    vertices, faces = ellipsoid.surface(8)
    assert len(faces) > 0 and np.allclose(np.linalg.norm(vertices - ellipsoid.center, axis=1), 0.05)


def test_scene_rejects_what_is_not_an_obstacle():
    with pytest.raises(TypeError, match=r"obstacles\[1\] must be an Obstacle"):
        cfpath.Scene([cfpath.Sphere([0, 0, 0], 0.1), (0.0, 0.0, 0.0)])
