"""Where the camera looks from and the ground grid under the scene."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ._meshcat import mg

#: Default view: MeshCat's perspective camera (75° vertical field of view by default) narrowed to 35° for little
#: perspective distortion, raised 30° above the ground, turned ±45° from the direction of the scene centre.
_CAMERA_FOV = math.radians(35.0)
_CAMERA_ELEVATION = math.radians(30.0)
_CAMERA_AZIMUTH_OFFSET = math.radians(45.0)
#: Framing: fraction of the half-width, of the upper and of the lower half-height the scene may fill (the caption sits
#: at the top left), for windows at least this wide for their height; padding around each framed point [m].
_FRAME_WIDTH = 0.85
_FRAME_TOP = 0.6
_FRAME_BOTTOM = 0.8
_ASSUMED_ASPECT = 1.35
_FRAME_PAD = 0.02
#: The ground grid has at most this many cells on each side of the base (so at most 2 × 81 lines of 80 segments).
GRID_MAX_CELLS = 40
_GRID_AXIS_RGB = (0.35, 0.35, 0.38)
_GRID_MAJOR_RGB = (0.55, 0.56, 0.60)
_GRID_MINOR_RGB = (0.74, 0.76, 0.80)


def _local_boxes(geometry_model: pin.GeometryModel) -> list[tuple[int, np.ndarray]]:
    """(index, the 8 corners (8, 3) of its bounding box in its own frame) of each geometry object that has one [m]."""
    out = []
    for k, go in enumerate(geometry_model.geometryObjects):
        try:
            go.geometry.computeLocalAABB()
            lo, hi = np.asarray(go.geometry.aabb_local.min_), np.asarray(go.geometry.aabb_local.max_)
        except Exception:  # noqa: BLE001 - a geometry without a bounding box: framed by its joint origin only
            continue
        if lo.shape == (3,) and np.isfinite(lo).all() and np.isfinite(hi).all() and (hi >= lo).all():
            corners = [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
            out.append((k, np.array(corners, dtype=float)))
    return out


def _view_axes(azimuth: float, elevation: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Right, up and forward unit vectors (base frame, z up) of a camera looking from ``azimuth``/``elevation``."""
    back = np.array(
        [math.cos(elevation) * math.cos(azimuth), math.cos(elevation) * math.sin(azimuth), math.sin(elevation)]
    )
    forward = -back
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    return right, up, forward


def _frame(points: np.ndarray, azimuth: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Orbit target, camera position and distance [m] framing ``points`` (base frame) from ``azimuth``.

    The camera is raised by :data:`_CAMERA_ELEVATION` and has the :data:`_CAMERA_FOV` vertical field of view. Its
    distance and aim are the smallest that keep every point (padded by :data:`_FRAME_PAD`) inside the central part of
    the view (:data:`_FRAME_WIDTH`, :data:`_FRAME_TOP`, :data:`_FRAME_BOTTOM`), which leaves the top left to the
    page's caption: a small linear programme in the camera's offset along its right, up and forward axes, solved in
    closed form.
    """
    lo, hi = points.min(axis=0), points.max(axis=0)
    center = 0.5 * (lo + hi)
    size = max(float(np.linalg.norm(hi - lo)), 0.4)
    right, up, forward = _view_axes(azimuth, _CAMERA_ELEVATION)
    pad = _FRAME_PAD * np.vstack([np.zeros(3), np.eye(3), -np.eye(3)])
    padded = (points[:, None, :] + pad[None, :, :]).reshape(-1, 3) - center
    x, y, z = padded @ right, padded @ up, padded @ forward
    half = math.tan(_CAMERA_FOV / 2.0)
    kx = _FRAME_WIDTH * _ASSUMED_ASPECT * half  # |x| <= kx * depth
    kt, kb = _FRAME_TOP * half, _FRAME_BOTTOM * half  # -kb * depth <= y <= kt * depth
    # Camera at center + a*right + b*up - s*forward: a point's depth is z + s, its offsets x - a and y - b.
    A, B = float(np.max(x / kx - z)), float(np.max(-x / kx - z))
    C, E = float(np.max(y / kt - z)), float(np.max(-y / kb - z))
    s_h = 0.5 * (A + B)
    s_v = C - (C - E) / (1.0 + kt / kb)
    s = max(s_h, s_v, float(np.max(-z)) + 0.1 * size, 0.5 * size)
    a = 0.5 * kx * (A - B)  # middle of the admissible interval [kx (A - s), kx (s - B)]
    b = 0.5 * ((C - s) * kt + (s - E) * kb)  # middle of [kt (C - s), kb (s - E)]
    aim = center + a * right + b * up
    return aim, aim - s * forward, s


def _default_camera(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A camera target and position framing ``points`` from a raised three-quarter view, base frame [m].

    The camera looks across the workspace the scene occupies, from the direction of the scene centre (seen from the
    base) turned by ±:data:`_CAMERA_AZIMUTH_OFFSET`: of the two, the side that shows the scene larger (it is spread
    across the view rather than along it).
    """
    pts = np.asarray(points, dtype=float)
    center = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    azimuth = math.atan2(center[1], center[0]) if np.linalg.norm(center[:2]) > 1e-3 else 0.0
    views = [_frame(pts, azimuth + sign * _CAMERA_AZIMUTH_OFFSET) for sign in (1.0, -1.0)]
    target, position, _ = min(views, key=lambda view: view[2])
    return target, position


def _grid(points: np.ndarray) -> tuple[mg.LineSegments, float]:
    """A ground grid in the base's z = 0 plane reaching well past the scene, and its cell size [m].

    Cells are 0.1 m (0.5 m, 1 m, 5 m, … for large scenes), every fifth line darker, the base's x and y axes darkest;
    at most :data:`GRID_MAX_CELLS` cells each side of the base, whatever ``points`` (callers pass the robot's
    workspace, so the grid's size does not depend on far obstacles).
    Every line is cut into cell-long segments: a renderer that drops line segments crossing the camera plane (headless
    Chromium's SwiftShader does: MeshCat's own 20 m grid then shows only its far lines) loses only the cells behind
    the camera.
    """
    reach = float(np.max(np.abs(points[:, :2]))) if len(points) else 0.5
    half = 1.5 * reach + 0.6
    cell = next((c * 10.0**e for e in range(-1, 6) for c in (1.0, 5.0) if half / (c * 10.0**e) <= GRID_MAX_CELLS),
                1e6)
    n = min(math.ceil(half / cell), GRID_MAX_CELLS)
    ticks = cell * np.arange(-n, n + 1)
    index = np.arange(-n, n + 1)
    shade = np.where(
        (index == 0)[:, None], _GRID_AXIS_RGB, np.where((index % 5 == 0)[:, None], _GRID_MAJOR_RGB, _GRID_MINOR_RGB)
    )
    across, along = np.meshgrid(np.arange(2 * n + 1), np.arange(2 * n), indexing="ij")  # line k, segment j
    k, j = across.ravel(), along.ravel()
    zeros = np.zeros(k.size)
    x_lines = np.stack([ticks[j], ticks[k], zeros, ticks[j + 1], ticks[k], zeros], axis=1)  # parallel to x
    y_lines = np.stack([ticks[k], ticks[j], zeros, ticks[k], ticks[j + 1], zeros], axis=1)  # parallel to y
    vertices = np.concatenate([x_lines, y_lines]).reshape(-1, 3)
    colours = np.repeat(np.concatenate([shade[k], shade[k]]), 2, axis=0)
    geometry = mg.PointsGeometry(vertices.T.astype(np.float32), colours.T.astype(np.float32))
    return mg.LineSegments(geometry, mg.LineBasicMaterial(vertexColors=True)), cell

