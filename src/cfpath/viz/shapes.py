"""MeshCat geometry of obstacles and tool paths (all in the robot's base frame, metres)."""

from __future__ import annotations

import math

import numpy as np

from ..geometry import Obstacle
from ._meshcat import mg

#: Segments around each circle of a round obstacle in the viewer.
VIEWER_RESOLUTION = 32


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
    """MeshCat geometry of an obstacle (its kind's own triangulated surface, in its frame: any kind, user-defined
    ones included) and the pose to give its node (4×4, base frame)."""
    vertices, faces = obstacle.local_surface(VIEWER_RESOLUTION)
    return mg.TriangularMeshGeometry(np.asarray(vertices, dtype=float), np.asarray(faces)), obstacle.placement().homogeneous


def _translation(p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def _node_name(name: str) -> str:
    return name.replace("/", "_") or "_"

