"""Triangulated surfaces of the obstacle kinds, in their own frames (internal to :mod:`cfpath.geometry`).

Every surface is closed (each edge is shared by exactly two triangles) and its triangles run counter-clockwise seen
from outside, so that their normals ``(v1 − v0) × (v2 − v0)`` point outwards.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["box", "convex", "resolution_of", "revolved"]


def resolution_of(value, what: str = "resolution") -> int:
    """``value`` as an int >= 3 (segments around a circle); ``ValueError`` otherwise."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or int(value) < 3:
        raise ValueError(f"{what} must be an integer >= 3 (segments around a circle), got {value!r}")
    return int(value)


def revolved(radius: np.ndarray, z: np.ndarray, sides: int) -> tuple[np.ndarray, np.ndarray]:
    """The closed surface swept by a profile about the local z axis.

    Args:
        radius: Distances from the axis ``(k,)`` [m]; the first and last must be 0 (the poles), the others > 0.
        z: Heights ``(k,)`` [m], from the bottom pole to the top pole.
        sides: Segments around the axis.

    Returns:
        Vertices ``(2 + (k − 2) · sides, 3)`` [m] and triangles ``(2 · (k − 2) · sides, 3)`` (vertex indices).
    """
    rings = len(radius) - 2
    theta = 2.0 * math.pi * np.arange(sides) / sides
    c, s = np.cos(theta), np.sin(theta)
    ring_vertices = np.stack(
        [np.outer(radius[1:-1], c), np.outer(radius[1:-1], s), np.repeat(z[1:-1, None], sides, axis=1)], axis=-1
    ).reshape(-1, 3)
    vertices = np.vstack([[0.0, 0.0, z[0]], ring_vertices, [0.0, 0.0, z[-1]]])
    top = len(vertices) - 1
    i = np.arange(sides)
    j = (i + 1) % sides
    faces = [np.column_stack([np.zeros(sides, dtype=int), 1 + j, 1 + i])]  # bottom fan: normals along −z
    for k in range(rings - 1):
        a, b = 1 + k * sides + i, 1 + k * sides + j
        faces.append(np.column_stack([a, b, b + sides]))  # (θ, then up): outward
        faces.append(np.column_stack([a, b + sides, a + sides]))
    last = 1 + (rings - 1) * sides
    faces.append(np.column_stack([np.full(sides, top), last + i, last + j]))  # top fan: normals along +z
    return vertices, np.concatenate(faces).astype(np.int64)


def _outward(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """The triangles of a convex surface, each turned so that its normal points away from the centroid."""
    v0, v1, v2 = vertices[faces[:, 0]], vertices[faces[:, 1]], vertices[faces[:, 2]]
    normal = np.cross(v1 - v0, v2 - v0)
    away = (v0 + v1 + v2) / 3.0 - vertices.mean(axis=0)  # the centroid of a convex body's vertices is inside it
    flip = (normal * away).sum(axis=1) < 0.0
    out = faces.copy()
    out[flip, 1], out[flip, 2] = faces[flip, 2], faces[flip, 1]
    return out


def box(size: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The 8 corners ``(8, 3)`` [m] and 12 triangles of a box of full edge lengths ``size``, centred at the origin."""
    half = 0.5 * np.asarray(size, dtype=float)
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    vertices = signs * half  # corner index 4·x + 2·y + z with x, y, z in {0, 1}
    quads = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]
    faces = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))], dtype=np.int64)
    return vertices, _outward(vertices, faces)


def convex(points: np.ndarray, triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A convex hull's triangles, outward, on the vertices they use only (renumbered)."""
    used, faces = np.unique(triangles, return_inverse=True)
    vertices = np.asarray(points, dtype=float)[used]
    return vertices, _outward(vertices, faces.reshape(-1, 3).astype(np.int64))
