"""Convex hulls of meshes, validated before Coal sees them.

Coal's ``buildConvexHull`` (Qhull) crashes the whole process (segfault) on degenerate input: fewer than four points,
collinear or coplanar points, NaN or Inf coordinates, a zero scale. :func:`convex_hull` checks the vertices first
and raises a ``ValueError`` that names the mesh and the reason instead.
"""

from __future__ import annotations

import coal
import numpy as np

from .._validate import MAX_COORDINATE
from ..errors import InvalidArgument

__all__ = ["check_vertices", "convex_hull"]

_FLATNESS = 1e-6  # a point set thinner than this fraction of its extent, in some direction, is flat


def check_vertices(vertices: np.ndarray, what: str) -> None:
    """Raise ``ValueError`` unless ``vertices`` ``(n, 3)`` [m] span a solid: at least 4 finite points within
    ±:data:`MAX_COORDINATE` that are neither coincident, collinear nor coplanar.

    Args:
        vertices: The points.
        what: How to name the mesh in the message (e.g. ``"mesh.path 'part.stl'"``).
    """
    v = np.asarray(vertices, dtype=float)
    if v.ndim != 2 or v.shape[1] != 3:
        raise InvalidArgument(f"{what}: vertices must be an (n, 3) array, got shape {v.shape}")
    if len(v) < 4:
        raise InvalidArgument(f"{what}: has {len(v)} vertices, a convex hull needs at least 4")
    finite = np.isfinite(v).all(axis=1)
    if not finite.all():
        raise InvalidArgument(f"{what}: {int((~finite).sum())} of {len(v)} vertices are NaN or infinite")
    largest = float(np.abs(v).max())
    if largest > MAX_COORDINATE:
        raise InvalidArgument(f"{what}: a vertex lies {largest:.3g} m from the origin, beyond the {MAX_COORDINATE:g} m bound")
    centred = v - v.mean(axis=0)
    s = np.linalg.svd(centred, compute_uv=False)
    if s[0] == 0.0:
        raise InvalidArgument(f"{what}: all {len(v)} vertices coincide (zero scale?)")
    if s[1] <= _FLATNESS * s[0]:
        raise InvalidArgument(f"{what}: its vertices are collinear: it has no volume")
    if s[2] <= _FLATNESS * s[0]:
        raise InvalidArgument(f"{what}: its vertices are coplanar: it has no volume")


def convex_hull(bvh: coal.BVHModelBase, what: str) -> coal.ConvexBase:
    """The convex hull of a Coal mesh, after :func:`check_vertices` on its vertices.

    Raises:
        ValueError: Degenerate vertices, or Qhull's own refusal (message without the C++ preamble).
    """
    check_vertices(np.asarray(bvh.vertices(), dtype=float), what)
    try:
        bvh.buildConvexHull(True, "Qt")
    except Exception as exc:
        lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
        raise InvalidArgument(f"{what}: no convex hull ({lines[-1] if lines else exc})") from exc
    return bvh.convex
