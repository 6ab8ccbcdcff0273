"""3-D views of a plan with MeshCat: a self-contained HTML replay, or a live viewer served on 127.0.0.1.

What is drawn (all in the robot's base frame, metres):

* the robot's visual model, through :class:`pinocchio.visualize.MeshcatVisualizer` (mesh files ``.dae``/``.stl``/
  ``.obj`` of example-robot-data robots, coloured primitives of the bundled ``arm6``), optionally its collision model
  (the convex hulls the planner measures distances to);
* the obstacles, semi-transparent red (meshes as the convex hull the planner uses);
* the tool path of the nominal trajectory (grey), of the collision-free trajectory (blue) and, when a replayed path is
  given (e.g. a simulated rollout), of that path (orange), drawn as thin tubes;
* the closest approach of the plan (green): small spheres on both witness points and a segment between them;
* the motion as a MeshCat ``Animation`` (one keyframe per frame at ``fps``), with a tool marker;
* a ground grid of 0.1 m cells in the base's z = 0 plane (instead of MeshCat's 20 m grid of 0.5 m cells), under a
  camera looking down on the whole scene from a raised three-quarter view.

:func:`scene_html` builds the page without any server: the MeshCat commands are recorded in the scene tree a MeshCat
server would keep and written, with the viewer's JavaScript, into one HTML file that opens in any browser from
``file://`` (press *Open Controls* → *Animations* → *play*). :func:`live_view` starts a MeshCat server bound to
127.0.0.1 only (stock ``meshcat-server`` serves HTTP on every interface) and returns its URL; close it when done.

This module is a leaf: nothing in cfpath's core imports it, and importing it starts no process.
"""

from __future__ import annotations

import base64
import html
import math
import os
import queue
import subprocess
import sys
import threading
import time
import warnings
import webbrowser
import weakref
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
import umsgpack
import zmq
from numpy.typing import ArrayLike

with warnings.catch_warnings():
    # meshcat 0.3.2 imports zmq.eventloop.ioloop, deprecated since pyzmq 17; nothing cfpath can act on.
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat
    import meshcat.geometry as mg
    from meshcat.animation import Animation
    from meshcat.servers.tree import SceneTree, find_node, walk
    from meshcat.servers.zmqserver import VIEWER_ROOT
    from meshcat.visualizer import ViewerWindow
    from pinocchio.visualize import MeshcatVisualizer

from .scene import Box, Capsule, Cylinder, Mesh, Obstacle, ObstacleDistance, Sphere

if TYPE_CHECKING:
    from .planner import Plan

__all__ = [
    "LiveView",
    "OBSTACLE_COLOR",
    "draw_plan",
    "live_view",
    "scene_html",
    "write_scene_html",
]

#: Node (under ``/meshcat``) holding the robot; visuals are ``robot/visuals/<geometry name>``.
ROBOT_NODE = "robot"
#: Colours (0xRRGGBB) of what :func:`draw_plan` adds.
OBSTACLE_COLOR = 0xD62728
OBSTACLE_OPACITY = 0.5
NOMINAL_COLOR = 0x7F7F7F
PLANNED_COLOR = 0x1F77B4
REPLAY_COLOR = 0xFF7F0E
CLOSEST_COLOR = 0x2CA02C
TOOL_COLOR = 0x9467BD
COLLISION_RGBA = (0.1, 0.75, 0.3, 0.35)
BACKGROUND_TOP = (1.0, 1.0, 1.0)
BACKGROUND_BOTTOM = (0.80, 0.84, 0.90)

_PATH_SAMPLES = 400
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
_GRID_AXIS_RGB = (0.35, 0.35, 0.38)
_GRID_MAJOR_RGB = (0.55, 0.56, 0.60)
_GRID_MINOR_RGB = (0.74, 0.76, 0.80)


# -- geometry helpers ------------------------------------------------------------------------------------------------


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


def _obstacle_points(obstacle: Obstacle) -> np.ndarray:
    """Points whose bounding box contains the obstacle, base frame ``(k, 3)`` [m]."""
    center = np.asarray(obstacle.center, dtype=float)
    if isinstance(obstacle, Sphere):
        extent = obstacle.radius
    elif isinstance(obstacle, Box):
        extent = 0.5 * float(np.linalg.norm(obstacle.size))
    elif isinstance(obstacle, Cylinder):
        extent = math.hypot(obstacle.radius, obstacle.length / 2.0)
    elif isinstance(obstacle, Capsule):
        extent = obstacle.radius + obstacle.length / 2.0
    else:
        hull = obstacle.shape()
        local = np.array(hull.points(), dtype=float)
        pose = obstacle.placement()
        return local @ pose.rotation.T + pose.translation
    return center + extent * np.vstack([np.eye(3), -np.eye(3)])


# -- COLLADA meshes --------------------------------------------------------------------------------------------------
#
# MeshCat 0.3.2's viewer merges the meshes of a .dae file with ``mergeBufferGeometries(…, useGroups=true)``, which
# drops every sub-mesh that carries more than one material (the dark joint rings of the UR5, parts of the Panda), a
# known bug (meshcat PR #170, example-robot-data issue #177). cfpath reads the .dae itself and sends one triangle mesh
# per geometry object with its material colours as vertex colours, which the viewer renders whole.

_DEFAULT_MESH_RGB = (0.75, 0.75, 0.75)


def _strip_namespaces(root: Any) -> Any:
    for element in root.iter():
        if isinstance(element.tag, str) and "}" in element.tag:
            element.tag = element.tag.split("}", 1)[1]
    return root


def _floats(text: str | None) -> np.ndarray:
    return np.array((text or "").split(), dtype=float)


def _ints(text: str | None) -> np.ndarray:
    return np.array((text or "").split(), dtype=np.int64)


def _node_matrix(node: Any) -> np.ndarray:
    """The local transform of a COLLADA <node>: its transform elements composed in document order."""
    T = np.eye(4)
    for child in node:
        if child.tag == "matrix":
            T = T @ _floats(child.text).reshape(4, 4)
        elif child.tag == "translate":
            T = T @ _translation(_floats(child.text))
        elif child.tag == "rotate":
            x, y, z, angle = _floats(child.text)
            R = np.eye(4)
            R[:3, :3] = pin.AngleAxis(math.radians(angle), np.array([x, y, z]) / np.linalg.norm([x, y, z])).matrix()
            T = T @ R
        elif child.tag == "scale":
            T = T @ np.diag([*_floats(child.text), 1.0])
    return T


def _effect_colors(root: Any) -> dict[str, tuple[float, float, float]]:
    """Material id → diffuse RGB in [0, 1]."""
    effects: dict[str, tuple[float, float, float]] = {}
    for effect in root.iter("effect"):
        rgb = _DEFAULT_MESH_RGB
        for diffuse in effect.iter("diffuse"):
            color = diffuse.find("color")
            if color is not None:
                values = _floats(color.text)
                if values.size >= 3:
                    rgb = tuple(float(v) for v in np.clip(values[:3], 0.0, 1.0))  # type: ignore[assignment]
            break
        effects[effect.get("id", "")] = rgb
    materials: dict[str, tuple[float, float, float]] = {}
    for material in root.iter("material"):
        instance = material.find("instance_effect")
        url = instance.get("url", "").lstrip("#") if instance is not None else ""
        materials[material.get("id", "")] = effects.get(url, _DEFAULT_MESH_RGB)
    return materials


def _geometry_primitives(geometry: Any) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(material symbol, positions (k, 3), triangles (m, 3)) for each primitive block of a COLLADA <geometry>."""
    mesh = geometry.find("mesh")
    if mesh is None:
        return []
    sources: dict[str, np.ndarray] = {}
    for source in mesh.findall("source"):
        array = source.find("float_array")
        accessor = source.find("technique_common/accessor")
        if array is None:
            continue
        stride = int(accessor.get("stride", "3")) if accessor is not None else 3
        data = _floats(array.text)
        sources[source.get("id", "")] = data[: (data.size // stride) * stride].reshape(-1, stride)[:, :3]
    vertex_sources: dict[str, str] = {}
    for vertices in mesh.findall("vertices"):
        for inp in vertices.findall("input"):
            if inp.get("semantic") == "POSITION":
                vertex_sources[vertices.get("id", "")] = inp.get("source", "").lstrip("#")
    out = []
    for block in mesh:
        if block.tag not in ("triangles", "polylist", "polygons"):
            continue
        inputs = block.findall("input")
        if not inputs:
            continue
        stride = max(int(inp.get("offset", "0")) for inp in inputs) + 1
        vertex_input = next((inp for inp in inputs if inp.get("semantic") == "VERTEX"), None)
        if vertex_input is None:
            continue
        positions = sources.get(vertex_sources.get(vertex_input.get("source", "").lstrip("#"), ""))
        if positions is None:
            continue
        offset = int(vertex_input.get("offset", "0"))
        if block.tag == "polygons":
            polygons = [_ints(p.text).reshape(-1, stride)[:, offset] for p in block.findall("p")]
        else:
            index = _ints(block.findtext("p")).reshape(-1, stride)[:, offset]
            if block.tag == "triangles":
                polygons = [index]
                counts = None
            else:
                counts = _ints(block.findtext("vcount"))
                polygons = np.split(index, np.cumsum(counts)[:-1]) if counts.size else []
        triangles = []
        for polygon in polygons:
            if block.tag == "triangles":
                triangles.append(polygon.reshape(-1, 3))
            elif len(polygon) >= 3:  # fan triangulation of a convex polygon
                triangles.append(np.column_stack([np.full(len(polygon) - 2, polygon[0]), polygon[1:-1], polygon[2:]]))
        if triangles:
            out.append((block.get("material", ""), positions, np.concatenate(triangles, axis=0)))
    return out


def _collada_mesh(path: str, override_rgb: tuple[float, float, float] | None) -> mg.Mesh | None:
    """One vertex-coloured triangle mesh for a whole .dae file (node transforms and unit applied), or None."""
    import xml.etree.ElementTree as ET

    root = _strip_namespaces(ET.parse(path).getroot())
    unit = root.find("asset/unit")
    scale = float(unit.get("meter", "1")) if unit is not None else 1.0
    colors = _effect_colors(root)
    geometries = {g.get("id", ""): g for g in root.iter("geometry")}
    scene_ref = root.find("scene/instance_visual_scene")
    scenes = {s.get("id", ""): s for s in root.iter("visual_scene")}
    scene = scenes.get(scene_ref.get("url", "").lstrip("#")) if scene_ref is not None else None
    if scene is None and scenes:
        scene = next(iter(scenes.values()))
    if scene is None:
        return None
    all_vertices: list[np.ndarray] = []
    all_faces: list[np.ndarray] = []
    all_colors: list[np.ndarray] = []
    count = 0

    def visit(node: Any, parent: np.ndarray) -> None:
        nonlocal count
        T = parent @ _node_matrix(node)
        for instance in node.findall("instance_geometry"):
            geometry = geometries.get(instance.get("url", "").lstrip("#"))
            if geometry is None:
                continue
            bindings = {
                im.get("symbol", ""): im.get("target", "").lstrip("#") for im in instance.iter("instance_material")
            }
            for symbol, positions, triangles in _geometry_primitives(geometry):
                used, local = np.unique(triangles, return_inverse=True)
                if used.size == 0 or used.max() >= len(positions):
                    continue
                rgb = override_rgb or colors.get(bindings.get(symbol, symbol), _DEFAULT_MESH_RGB)
                points = positions[used] @ T[:3, :3].T + T[:3, 3]
                all_vertices.append(scale * points)
                all_faces.append(count + local.reshape(-1, 3))
                all_colors.append(np.tile(rgb, (len(used), 1)))
                count += len(used)
        for child in node.findall("node"):
            visit(child, T)

    for top in scene.findall("node"):
        visit(top, np.eye(4))
    if not all_faces:
        return None
    geometry = mg.TriangularMeshGeometry(
        np.concatenate(all_vertices), np.concatenate(all_faces), color=np.concatenate(all_colors)
    )
    return mg.Mesh(geometry, mg.MeshPhongMaterial(color=0xFFFFFF, vertexColors=True, shininess=30.0))


def _bvh_mesh(geometry_object: pin.GeometryObject) -> mg.Mesh | None:
    """The triangles Pinocchio already loaded for a geometry object, in its URDF colour (fallback)."""
    import coal

    geometry = geometry_object.geometry
    if not isinstance(geometry, coal.BVHModelBase) or geometry.num_tris == 0:
        return None
    vertices = np.array(geometry.vertices(), dtype=float)
    faces = np.array([[geometry.tri_indices(k)[i] for i in range(3)] for k in range(geometry.num_tris)])
    rgb = np.clip(np.asarray(geometry_object.meshColor, dtype=float)[:3], 0.0, 1.0)
    color = int(rgb[0] * 255) << 16 | int(rgb[1] * 255) << 8 | int(rgb[2] * 255)
    return mg.Mesh(mg.TriangularMeshGeometry(vertices, faces), mg.MeshPhongMaterial(color=color))


class _Visualizer(MeshcatVisualizer):
    """Pinocchio's MeshcatVisualizer, reading .dae files itself so that multi-material meshes render whole."""

    def loadMeshFromFile(self, geometry_object: pin.GeometryObject) -> Any:
        if Path(geometry_object.meshPath).suffix.lower() == ".dae":
            override = None
            if geometry_object.overrideMaterial:
                override = tuple(float(c) for c in np.clip(geometry_object.meshColor[:3], 0.0, 1.0))
            try:
                mesh = _collada_mesh(geometry_object.meshPath, override)  # type: ignore[arg-type]
            except Exception:  # malformed or exotic COLLADA: fall back to the triangles Pinocchio loaded
                mesh = None
            if mesh is None:
                mesh = _bvh_mesh(geometry_object)
            if mesh is not None:
                return mesh
        return super().loadMeshFromFile(geometry_object)


def _translation(p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def _node_name(name: str) -> str:
    return name.replace("/", "_") or "_"


# -- what to replay --------------------------------------------------------------------------------------------------


def _frames(plan: Plan, q_path: ArrayLike | None, times: ArrayLike | None, fps: float) -> np.ndarray:
    """Configurations ``(n, nq)`` [rad] at ``0, 1/fps, 2/fps, …``."""
    if not (math.isfinite(fps) and fps > 0.0):
        raise ValueError(f"fps must be a finite number > 0 frames/s, got {fps}")
    nq = plan.robot.nq
    if q_path is None:
        n = int(math.floor(plan.duration * fps + 1e-9)) + 1
        t = np.arange(n) / fps
        if plan.duration - t[-1] > 1e-9:
            t = np.append(t, plan.duration)
        return np.atleast_2d(plan.trajectory(t)[0])
    q = np.asarray(q_path, dtype=float)
    if q.ndim != 2 or q.shape[1] != nq or len(q) == 0:
        raise ValueError(f"q_path must be shaped (n, {nq}) [rad] for robot {plan.robot.name!r}, got {q.shape}")
    if not np.isfinite(q).all():
        raise ValueError("q_path must contain finite joint values [rad]")
    if times is None:
        return q
    t = np.asarray(times, dtype=float)
    if t.shape != (len(q),) or np.any(np.diff(t) <= 0.0) or not np.isfinite(t).all():
        raise ValueError(f"times must be {len(q)} strictly increasing finite times [s] matching q_path, got {t.shape}")
    grid = t[0] + np.arange(int(math.floor((t[-1] - t[0]) * fps + 1e-9)) + 1) / fps
    return np.column_stack([np.interp(grid, t, q[:, j]) for j in range(nq)])


def _tool_path(plan: Plan, q: np.ndarray) -> np.ndarray:
    return np.array([plan.robot.tool_position(qk) for qk in q])


def _closest_approach(plan: Plan) -> ObstacleDistance | None:
    """Witness points of the plan's minimum distance (at ``plan.min_clearance_time``), or None without obstacles."""
    if len(plan.scene) == 0 or not math.isfinite(plan.min_clearance_time):
        return None
    t = min(max(plan.min_clearance_time, 0.0), plan.duration)
    q = plan.trajectory(t)[0]
    per_obstacle = plan.scene.closest(plan.robot, q, gradient=False)
    return min(per_obstacle, key=lambda c: c.distance) if per_obstacle else None


def _local_boxes(geometry_model: pin.GeometryModel) -> list[tuple[int, np.ndarray]]:
    """(index, the 8 corners (8, 3) of its bounding box in its own frame) of each geometry object that has one [m]."""
    out = []
    for k, go in enumerate(geometry_model.geometryObjects):
        try:
            go.geometry.computeLocalAABB()
            lo, hi = np.asarray(go.geometry.aabb_local.min_), np.asarray(go.geometry.aabb_local.max_)
        except Exception:  # a geometry without a bounding box: framed by its joint origin only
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


# -- drawing ---------------------------------------------------------------------------------------------------------


def _grid(points: np.ndarray) -> tuple[mg.LineSegments, float]:
    """A ground grid in the base's z = 0 plane reaching well past the scene, and its cell size [m].

    Cells are 0.1 m (0.5 m, 1 m, 5 m, … for large scenes), every fifth line darker, the base's x and y axes darkest.
    Every line is cut into cell-long segments: a renderer that drops line segments crossing the camera plane (headless
    Chromium's SwiftShader does: MeshCat's own 20 m grid then shows only its far lines) loses only the cells behind
    the camera.
    """
    reach = float(np.max(np.abs(points[:, :2]))) if len(points) else 0.5
    half = 1.5 * reach + 0.6
    cell = next((c * 10.0**e for e in range(-1, 6) for c in (1.0, 5.0) if half / (c * 10.0**e) <= 40.0), 1e6)
    n = int(math.ceil(half / cell))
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


def draw_plan(
    viewer: meshcat.Visualizer,
    plan: Plan,
    q_path: ArrayLike | None = None,
    *,
    times: ArrayLike | None = None,
    fps: float = 30.0,
    play: bool = False,
    collision: bool = False,
    camera_target: ArrayLike | None = None,
    camera_position: ArrayLike | None = None,
) -> MeshcatVisualizer:
    """Draw a plan into any MeshCat viewer (a live one or a recording one) and set its replay animation.

    Args:
        viewer: The MeshCat visualizer to draw into (its root path, normally ``/meshcat``).
        plan: The plan: robot, obstacles, nominal and collision-free trajectories, closest approach.
        q_path: Configurations to replay ``(n, nq)`` [rad] instead of ``plan.trajectory`` (e.g. a rollout's ``q``);
            its tool path is drawn in orange. Rows are frames ``1/fps`` apart unless ``times`` is given.
        times: Times of the rows of ``q_path`` ``(n,)`` [s]; the path is then resampled at ``fps`` (linear).
        fps: Animation frame rate [frames/s]; the animation plays in real time.
        play: Start playing as soon as the scene loads.
        collision: Also show the robot's collision geometry (semi-transparent green).
        camera_target: Point the camera orbits around, base frame [m]; default: near the centre of the scene.
        camera_position: Camera position, base frame [m]; default: a raised three-quarter view (30° above the ground,
            35° vertical field of view) from the distance at which the robot over the whole motion, the obstacles and
            the tool paths fit in the view with a margin, below the page's caption.

    Returns:
        The Pinocchio MeshcatVisualizer bound to ``viewer`` (use ``display(q)`` to pose the robot).
    """
    robot = plan.robot
    frames = _frames(plan, q_path, times, float(fps))
    target = None if camera_target is None else np.asarray(camera_target, dtype=float)
    position = None if camera_position is None else np.asarray(camera_position, dtype=float)
    if (target is not None and target.shape != (3,)) or (position is not None and position.shape != (3,)):
        raise ValueError(
            f"camera_target and camera_position must be 3 numbers [m], got {camera_target!r} and {camera_position!r}"
        )
    pviz = _Visualizer(robot.model, robot.collision_model if collision else None, robot.visual_model)
    pviz.initViewer(viewer=viewer)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        pviz.loadViewerModel(rootNodeName=ROBOT_NODE, collision_color=list(COLLISION_RGBA) if collision else None)
    problems = [str(w.message) for w in caught if issubclass(w.category, UserWarning)]
    if problems:
        warnings.warn(
            f"robot {robot.name!r}: some geometry could not be shown: " + "; ".join(problems), UserWarning, stacklevel=2
        )
    if collision:
        pviz.displayCollisions(True)
    pviz.display(frames[0])

    viewer["/Background"].set_property("top_color", list(BACKGROUND_TOP))
    viewer["/Background"].set_property("bottom_color", list(BACKGROUND_BOTTOM))

    # Obstacles.
    scene_points = [np.zeros((1, 3))]
    for name, obstacle in zip(plan.scene.names, plan.scene.obstacles):
        geometry, pose = _obstacle_geometry(obstacle)
        material = mg.MeshPhongMaterial(
            color=OBSTACLE_COLOR, opacity=OBSTACLE_OPACITY, transparent=True, depthWrite=False
        )
        node = viewer["obstacles"][_node_name(name)]
        node.set_object(geometry, material)
        node.set_transform(pose)
        scene_points.append(_obstacle_points(obstacle))

    # Tool paths.
    t = np.linspace(0.0, plan.duration, _PATH_SAMPLES)
    nominal = _tool_path(plan, plan.nominal(t)[0])
    planned = _tool_path(plan, plan.trajectory(t)[0])
    paths = {"nominal": (nominal, NOMINAL_COLOR), "planned": (planned, PLANNED_COLOR)}
    tool_frames = _tool_path(plan, frames)
    if q_path is not None:
        paths["replayed"] = (tool_frames, REPLAY_COLOR)
    scene_points += [nominal, planned, tool_frames]

    # Robot extent over the replay (joint origins), to size the tubes, and its bodies, to frame the camera.
    model, data = pviz.model, pviz.data
    boxes = _local_boxes(pviz.visual_model)
    body_points = []
    for q in frames[:: max(1, len(frames) // 40)]:
        pin.forwardKinematics(model, data, q)
        scene_points.append(np.array([data.oMi[j].translation for j in range(model.njoints)]))
        pin.updateGeometryPlacements(model, data, pviz.visual_model, pviz.visual_data)
        for k, corners in boxes:
            placement = pviz.visual_data.oMg[k]
            body_points.append(corners @ placement.rotation.T + placement.translation)
    points = np.concatenate(scene_points, axis=0)
    size = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
    framed = np.concatenate([points, *body_points], axis=0)
    tube_radius = max(0.002, 0.003 * size)

    # Radius factor and opacity of each tube. A replayed path usually lies on the planned one: it is drawn as an
    # opaque core inside a translucent planned sleeve, so that neither hides the other (no z-fighting either).
    looks = {
        "nominal": (0.8, 1.0),
        "planned": (1.8, 0.3) if q_path is not None else (1.0, 1.0),
        "replayed": (0.7, 1.0),
    }
    for name, (path, color) in paths.items():
        factor, opacity = looks[name]
        tube = _tube(path, factor * tube_radius)
        if tube is not None:
            material = mg.MeshLambertMaterial(color=color, opacity=opacity, transparent=opacity < 1.0)
            viewer["paths"][name].set_object(tube, material)

    # Closest approach.
    closest = _closest_approach(plan)
    if closest is not None:
        marker = mg.MeshLambertMaterial(color=CLOSEST_COLOR)
        for label, point in (("robot_point", closest.robot_point), ("obstacle_point", closest.obstacle_point)):
            viewer["closest"][label].set_object(mg.Sphere(4.0 * tube_radius), marker)
            viewer["closest"][label].set_transform(_translation(point))
        segment = _tube(np.array([closest.robot_point, closest.obstacle_point]), 1.2 * tube_radius)
        if segment is not None:
            viewer["closest"]["segment"].set_object(segment, marker)

    # Tool marker.
    viewer["markers"]["tool"].set_object(mg.Sphere(2.0 * tube_radius), mg.MeshLambertMaterial(color=TOOL_COLOR))
    viewer["markers"]["tool"].set_transform(_translation(tool_frames[0]))

    # Camera.
    default_target, default_position = _default_camera(framed)
    target = default_target if target is None else target
    position = default_position if position is None else position
    # MeshCat's orbit controls always orbit (and look at) the world origin, so the scene is shifted to put the
    # target there: everything cfpath draws lives under /meshcat, which is translated by -target, and so are the grid
    # and the axes (they stay at the robot's base).
    shift = _translation(-target)
    grid, _ = _grid(framed)
    viewer["/Grid"].set_object(grid)  # replaces MeshCat's 20 m grid of 0.5 m cells
    for node in (viewer, viewer["/Grid"], viewer["/Axes"]):
        node.set_transform(shift)
    offset = position - target
    camera = viewer["/Cameras/default/rotated/<object>"]
    camera.set_property("fov", math.degrees(_CAMERA_FOV))
    # The camera lives in a y-up frame rotated by +90° about x: world (x, y, z) is (x, z, -y) there.
    camera.set_property(
        "position", [float(offset[0]), float(offset[2]), float(-offset[1])]
    )

    # Animation: every geometry node's pose at every frame.
    anim = Animation(default_framerate=float(fps))
    groups: list[tuple[pin.GeometryModel, pin.GeometryData, pin.GeometryType]] = [
        (pviz.visual_model, pviz.visual_data, pin.GeometryType.VISUAL)
    ]
    if collision:
        groups.append((pviz.collision_model, pviz.collision_data, pin.GeometryType.COLLISION))
    for i, q in enumerate(frames):
        frame = anim.at_frame(viewer, i)
        pin.forwardKinematics(model, data, q)
        for gmodel, gdata, gtype in groups:
            pin.updateGeometryPlacements(model, data, gmodel, gdata)
            for k, go in enumerate(gmodel.geometryObjects):
                # Rotation and translation only: the static transform set above already carries any mesh scale.
                frame[pviz.getViewerNodeName(go, gtype)].set_transform(gdata.oMg[k].homogeneous)
        frame["markers"]["tool"].set_transform(_translation(tool_frames[i]))
    viewer.set_animation(anim, play=play, repetitions=1)
    return pviz


# -- static HTML -----------------------------------------------------------------------------------------------------


class _SceneRecorder:
    """Stands in for MeshCat's ZMQ window: keeps the scene tree a MeshCat server would keep, with no server."""

    def __init__(self) -> None:
        self.tree = SceneTree()
        self.zmq_url = ""
        self.web_url = ""

    def send(self, command: Any) -> None:
        data = command.lower()
        kind = data["type"]
        path = [p for p in data["path"].split("/") if p]
        packed = umsgpack.packb(data)
        if kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()
            return
        node = find_node(self.tree, path)
        if kind == "set_transform":
            node.transform = packed
        elif kind == "set_object":
            node.object = packed
            node.properties = []
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        else:  # pragma: no cover - meshcat has no other scene commands
            raise ValueError(f"unsupported MeshCat command {kind!r}")

    def commands(self) -> list[bytes]:
        """The scene as MeshCat command blobs, objects before their properties and transforms, animations last."""
        out: list[bytes] = []
        animations: list[bytes] = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
            if node.animation is not None:
                animations.append(node.animation)
        return out + animations

    def close(self) -> None:
        """Nothing to release."""


_HTML = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ margin: 0; overflow: hidden; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#cfpath-info {{ position: absolute; left: 8px; top: 8px; max-width: 46vw; padding: 6px 10px; border-radius: 4px;
  background: rgba(255, 255, 255, 0.85); color: #222; font: 13px/1.45 sans-serif; pointer-events: none; }}
#cfpath-info b {{ font-size: 14px; }}
.cfpath-swatch {{ display: inline-block; width: 11px; height: 11px; margin: 0 4px 0 8px; vertical-align: -1px;
  border-radius: 2px; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="cfpath-info">{info}</div>
<script>
{mainminjs}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var cfpathCommands = [
{commands}
];
(function () {{
  for (var k = 0; k < cfpathCommands.length; k++) {{
    var raw = atob(cfpathCommands[k]);
    var bytes = new Uint8Array(raw.length);
    for (var i = 0; i < raw.length; i++) bytes[i] = raw.charCodeAt(i);
    viewer.handle_command_bytearray(bytes);
  }}
  // Enable the replay's actions without starting them, so that the time slider works before the first "play".
  if (viewer.animator.actions.length) {{
    viewer.animator.play();
    viewer.animator.pause();
    viewer.animator.seek(0);
  }}
  window.cfpathSceneLoaded = true;
}})();
</script>
</body>
</html>
"""


def _swatch(color: int, label: str) -> str:
    return f'<span class="cfpath-swatch" style="background:#{color:06x}"></span>{html.escape(label)}'


def _info_html(plan: Plan, closest: ObstacleDistance | None, replayed: bool, title: str) -> str:
    lines = [f"<b>{html.escape(title)}</b>"]
    lines.append(
        html.escape(
            f"{plan.robot.name} · {plan.mode} · d₀ = {1e3 * plan.clearance:.1f} mm · "
            f"duration {plan.duration:.2f} s"
        )
    )
    if closest is not None:
        lines.append(
            html.escape(
                f"closest approach {1e3 * closest.distance:.1f} mm at t = {plan.min_clearance_time:.2f} s "
                f"({closest.link} ↔ {closest.obstacle}); certified ≥ {1e3 * plan.min_clearance:.1f} mm"
            )
        )
    legend = [_swatch(NOMINAL_COLOR, "nominal"), _swatch(PLANNED_COLOR, "planned")]
    if replayed:
        legend.append(_swatch(REPLAY_COLOR, "replayed"))
    legend += [_swatch(OBSTACLE_COLOR, "obstacles"), _swatch(CLOSEST_COLOR, "closest approach")]
    lines.append("".join(legend))
    lines.append(html.escape("Replay: Open Controls → Animations → default → play, or drag the time slider"))
    return "<br>".join(lines)


def scene_html(
    plan: Plan,
    q_path: ArrayLike | None = None,
    *,
    times: ArrayLike | None = None,
    fps: float = 30.0,
    collision: bool = False,
    title: str | None = None,
    camera_target: ArrayLike | None = None,
    camera_position: ArrayLike | None = None,
) -> str:
    """A self-contained HTML page showing the plan in 3-D with its replay animation (no server needed).

    The page embeds MeshCat's viewer (about 0.9 MB) and the robot's meshes (a few MB for example-robot-data arms);
    it opens in any WebGL browser from a ``file://`` URL. The robot is shown at the first frame; the animation is
    loaded paused (*Open Controls* → *Animations* → *default* → *play*, or drag the time slider); the page's
    script sets ``window.cfpathSceneLoaded = true`` once every command is applied.

    Args:
        plan: The plan to show.
        q_path: Configurations to replay ``(n, nq)`` [rad] instead of ``plan.trajectory`` (e.g. a rollout's ``q``).
        times: Times of the rows of ``q_path`` ``(n,)`` [s]; the path is then resampled at ``fps``.
        fps: Animation frame rate [frames/s].
        collision: Also show the robot's collision geometry.
        title: Page title and caption; default ``"cfpath — <robot>"``.
        camera_target: Point the camera orbits around, base frame [m].
        camera_position: Camera position, base frame [m].

    Returns:
        The HTML document.
    """
    recorder = _SceneRecorder()
    viewer = meshcat.Visualizer(window=recorder)
    draw_plan(
        viewer,
        plan,
        q_path,
        times=times,
        fps=fps,
        play=False,
        collision=collision,
        camera_target=camera_target,
        camera_position=camera_position,
    )
    title = title if title is not None else f"cfpath — {plan.robot.name}"
    mainminjs = Path(VIEWER_ROOT, "main.min.js").read_text(encoding="utf-8")
    commands = ",\n".join(f'"{base64.b64encode(blob).decode("ascii")}"' for blob in recorder.commands())
    info = _info_html(plan, _closest_approach(plan), q_path is not None, title)
    return _HTML.format(title=html.escape(title), info=info, mainminjs=mainminjs, commands=commands)


def write_scene_html(plan: Plan, path: str | os.PathLike[str], q_path: ArrayLike | None = None, **kwargs: Any) -> Path:
    """Write :func:`scene_html` to a file (parent folders created) and return its path.

    Args:
        plan: The plan to show.
        path: Output file, conventionally ``*.html``.
        q_path: Configurations to replay ``(n, nq)`` [rad], or None for ``plan.trajectory``.
        **kwargs: Passed to :func:`scene_html` (``times``, ``fps``, ``collision``, ``title``, camera).

    Returns:
        The path written.
    """
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(scene_html(plan, q_path, **kwargs), encoding="utf-8")
    return out


# -- live server -----------------------------------------------------------------------------------------------------

#: Runs MeshCat's ZMQ/websocket bridge with its HTTP server bound to one address (stock meshcat-server calls
#: ``app.listen(port)``, which listens on every interface).
_SERVER_CODE = r"""
import os, sys
from meshcat.servers.zmqserver import ZMQWebSocketBridge

HOST = sys.argv[1]


class LocalBridge(ZMQWebSocketBridge):
    def make_app(self):
        app = super().make_app()
        listen = app.listen

        def listen_local(port, **kwargs):
            kwargs["address"] = HOST
            return listen(port, **kwargs)

        app.listen = listen_local
        return app


bridge = LocalBridge(host=HOST)

# Exit with the process that started us, even if it dies without closing us (e.g. SIGKILL).
import tornado.ioloop

PARENT = os.getppid()


def watch_parent():
    if os.getppid() != PARENT:
        os._exit(0)


tornado.ioloop.PeriodicCallback(watch_parent, 1000).start()
sys.stdout.write("zmq_url=%s\nweb_url=%s\n" % (bridge.zmq_url, bridge.web_url))
sys.stdout.flush()
devnull = open(os.devnull, "w")
sys.stdout = sys.stderr = devnull
os.dup2(devnull.fileno(), 1)
os.dup2(devnull.fileno(), 2)
bridge.run()
"""

_LOCALHOST = "127.0.0.1"


def _stop_process(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:  # pragma: no cover - a server that ignores SIGTERM
            proc.kill()
            proc.wait(timeout=5.0)
    if proc.stdout is not None:
        proc.stdout.close()


def _start_server(timeout: float) -> tuple[subprocess.Popen[bytes], str, str]:
    """Start the bridge subprocess on 127.0.0.1 and read its ZMQ and web URLs."""
    proc = subprocess.Popen(
        [sys.executable, "-u", "-c", _SERVER_CODE, _LOCALHOST],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    lines: queue.Queue[str] = queue.Queue()

    def reader() -> None:
        assert proc.stdout is not None
        for raw in proc.stdout:
            lines.put(raw.decode("utf-8", "replace").strip())
            if raw.startswith(b"web_url="):
                return

    threading.Thread(target=reader, daemon=True).start()
    urls: dict[str, str] = {}
    deadline = time.monotonic() + timeout
    while len(urls) < 2:
        remaining = deadline - time.monotonic()
        if remaining <= 0.0 or proc.poll() is not None:
            _stop_process(proc)
            raise RuntimeError(
                f"the MeshCat server did not start within {timeout:g} s (exit code {proc.returncode}); "
                "is meshcat installed in this interpreter?"
            )
        try:
            line = lines.get(timeout=min(remaining, 0.2))
        except queue.Empty:
            continue
        key, _, value = line.partition("=")
        if key in ("zmq_url", "web_url"):
            urls[key] = value
    return proc, urls["zmq_url"], urls["web_url"]


class _ServerWindow(ViewerWindow):
    """MeshCat's client window, connected to a server we started, silent, and closable."""

    def __init__(self, proc: subprocess.Popen[bytes], zmq_url: str, web_url: str, timeout: float) -> None:
        self.server_proc = proc
        self.zmq_url = zmq_url
        self.web_url = web_url
        self._timeout_ms = int(1000 * timeout)
        # Stops the server when the window is closed, garbage-collected, or at interpreter exit.
        self._finalizer = weakref.finalize(self, _stop_process, proc)
        self.connect_zmq()

    def connect_zmq(self) -> None:
        self.zmq_socket = self.context.socket(zmq.REQ)
        self.zmq_socket.setsockopt(zmq.LINGER, 0)
        self.zmq_socket.setsockopt(zmq.RCVTIMEO, self._timeout_ms)
        self.zmq_socket.connect(self.zmq_url)

    def close(self) -> None:
        """Close the socket and stop the server process."""
        socket = getattr(self, "zmq_socket", None)
        if socket is not None and not socket.closed:
            socket.close(linger=0)
        self._finalizer()


class LiveView:
    """A MeshCat server on 127.0.0.1 showing a plan. Close it (or use it as a context manager) to stop the server.

    Attributes:
        url: The page to open in a browser (``http://127.0.0.1:<port>/static/``).
        viewer: The ``meshcat.Visualizer`` (draw more into it, or ``set_animation`` again).
        visualizer: The Pinocchio ``MeshcatVisualizer`` of the robot (``display(q)`` poses it).
        process: The server subprocess.
    """

    def __init__(
        self, url: str, viewer: meshcat.Visualizer, visualizer: MeshcatVisualizer, window: _ServerWindow
    ) -> None:
        self.url = url
        self.viewer = viewer
        self.visualizer = visualizer
        self._window = window
        self.process = window.server_proc

    @property
    def closed(self) -> bool:
        """Whether the server has stopped."""
        return self.process.poll() is not None

    def close(self) -> None:
        """Stop the server (idempotent)."""
        self._window.close()

    def __enter__(self) -> LiveView:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"LiveView({self.url!r}, {'closed' if self.closed else 'running'})"


def live_view(
    plan: Plan,
    q_path: ArrayLike | None = None,
    *,
    times: ArrayLike | None = None,
    fps: float = 30.0,
    play: bool = True,
    collision: bool = False,
    open_browser: bool = False,
    timeout: float = 30.0,
    camera_target: ArrayLike | None = None,
    camera_position: ArrayLike | None = None,
) -> LiveView:
    """Start a MeshCat server on 127.0.0.1, draw the plan in it and replay the trajectory.

    Nothing is printed: show ``view.url`` to the user. The server runs in a subprocess until ``view.close()`` (also
    called at interpreter exit). A browser connecting later receives the whole scene, animation included.

    Args:
        plan: The plan to show.
        q_path: Configurations to replay ``(n, nq)`` [rad] instead of ``plan.trajectory``.
        times: Times of the rows of ``q_path`` ``(n,)`` [s]; the path is then resampled at ``fps``.
        fps: Animation frame rate [frames/s].
        play: Start the replay when a browser loads the page.
        collision: Also show the robot's collision geometry.
        open_browser: Open the URL in the default web browser.
        timeout: How long to wait for the server to start and to answer each command [s].
        camera_target: Point the camera orbits around, base frame [m].
        camera_position: Camera position, base frame [m].

    Returns:
        The running :class:`LiveView`.

    Raises:
        RuntimeError: If the server does not start in time.
    """
    proc, zmq_url, web_url = _start_server(timeout)
    window = _ServerWindow(proc, zmq_url, web_url, timeout)
    try:
        viewer = meshcat.Visualizer(window=window)
        pviz = draw_plan(
            viewer,
            plan,
            q_path,
            times=times,
            fps=fps,
            play=play,
            collision=collision,
            camera_target=camera_target,
            camera_position=camera_position,
        )
    except BaseException:
        window.close()
        raise
    view = LiveView(web_url, viewer, pviz, window)
    if open_browser:
        webbrowser.open(view.url, new=2)
    return view
