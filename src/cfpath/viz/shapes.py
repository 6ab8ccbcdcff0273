"""MeshCat geometry of obstacles and tool paths (all in the robot's base frame, metres)."""

from __future__ import annotations

import math

import numpy as np

from ..scene import Box, Capsule, Cylinder, Mesh, Obstacle, Sphere
from ._meshcat import mg


def _revolution(radius: np.ndarray, z: np.ndarray, sides: int = 32) -> tuple[np.ndarray, np.ndarray]:
    """Triangles of the surface swept by the profile ``(radius[k], z[k])`` around the z axis."""
    theta = np.linspace(0.0, 2.0 * math.pi, sides, endpoint=False)
    ring = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    vertices = np.concatenate(
        [np.column_stack([r * ring, np.full(sides, zk)]) for r, zk in zip(radius, z)], axis=0
    )
    faces = []
    for k in range(len(radius) - 1):
        a = k * sides + np.arange(sides)
        b = k * sides + (np.arange(sides) + 1) % sides
        c, d = a + sides, b + sides
        faces.append(np.column_stack([a, b, d]))
        faces.append(np.column_stack([a, d, c]))
    return vertices, np.concatenate(faces, axis=0)


def _capsule_mesh(radius: float, length: float, sides: int = 32, rings: int = 10) -> mg.TriangularMeshGeometry:
    """A capsule along z: a cylinder of ``length`` capped by hemispheres of ``radius`` [m]."""
    phi = np.linspace(-math.pi / 2.0, 0.0, rings)
    r = np.concatenate([radius * np.cos(phi), radius * np.cos(phi[::-1])])
    z = np.concatenate([-length / 2.0 + radius * np.sin(phi), length / 2.0 - radius * np.sin(phi[::-1])])
    vertices, faces = _revolution(r, z, sides)
    return mg.TriangularMeshGeometry(vertices, faces)


def _hull_mesh(obstacle: Mesh) -> mg.TriangularMeshGeometry:
    """The convex hull the planner uses for a mesh obstacle, in the obstacle's own frame."""
    hull = obstacle.shape()
    vertices = np.array(hull.points(), dtype=float)
    faces = np.array([[hull.polygons(k)[i] for i in range(3)] for k in range(hull.num_polygons)], dtype=np.uint32)
    return mg.TriangularMeshGeometry(vertices, faces)


def _tube(points: np.ndarray, radius: float, sides: int = 10) -> mg.TriangularMeshGeometry | None:
    """A thin tube along a polyline (WebGL draws ``Line`` objects 1 px wide whatever their linewidth)."""
    pts = np.asarray(points, dtype=float)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9])
    pts = pts[keep]
    if len(pts) < 2:
        return None
    tangent = np.gradient(pts, axis=0)
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
    # Parallel transport of a normal along the curve (no twisting, works on straight segments).
    seed = np.eye(3)[int(np.argmin(np.abs(tangent[0])))]
    normal = np.cross(tangent[0], seed)
    normal /= np.linalg.norm(normal)
    theta = np.linspace(0.0, 2.0 * math.pi, sides, endpoint=False)
    vertices = np.empty((len(pts) * sides, 3))
    for k, (p, t) in enumerate(zip(pts, tangent)):
        normal = normal - (normal @ t) * t
        norm = np.linalg.norm(normal)
        if norm < 1e-9:  # tangent turned onto the previous normal: restart the frame
            seed = np.eye(3)[int(np.argmin(np.abs(t)))]
            normal = np.cross(t, seed)
            norm = np.linalg.norm(normal)
        normal /= norm
        binormal = np.cross(t, normal)
        vertices[k * sides : (k + 1) * sides] = p + radius * (
            np.outer(np.cos(theta), normal) + np.outer(np.sin(theta), binormal)
        )
    faces = []
    for k in range(len(pts) - 1):
        a = k * sides + np.arange(sides)
        b = k * sides + (np.arange(sides) + 1) % sides
        faces.append(np.column_stack([a, b, b + sides]))
        faces.append(np.column_stack([a, b + sides, a + sides]))
    return mg.TriangularMeshGeometry(vertices, np.concatenate(faces, axis=0))


def _obstacle_geometry(obstacle: Obstacle) -> tuple[mg.Geometry, np.ndarray]:
    """MeshCat geometry of an obstacle and the pose to give its node (4×4, base frame)."""
    pose = obstacle.placement().homogeneous
    if isinstance(obstacle, Sphere):
        return mg.Sphere(obstacle.radius), pose
    if isinstance(obstacle, Box):
        return mg.Box([float(s) for s in obstacle.size]), pose
    if isinstance(obstacle, Cylinder):
        # three.js cylinders run along their local y axis; cfpath's along z.
        y_to_z = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
        return mg.Cylinder(obstacle.length, obstacle.radius), pose @ y_to_z
    if isinstance(obstacle, Capsule):
        return _capsule_mesh(obstacle.radius, obstacle.length), pose
    if isinstance(obstacle, Mesh):
        return _hull_mesh(obstacle), pose
    raise TypeError(f"unsupported obstacle type {type(obstacle).__name__}")


def _translation(p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def _node_name(name: str) -> str:
    return name.replace("/", "_") or "_"

