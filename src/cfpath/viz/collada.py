"""A COLLADA (.dae) reader for robot meshes, and the Pinocchio MeshCat visualizer that uses it."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ._meshcat import MeshcatVisualizer, mg
from .shapes import _translation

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
            except Exception:  # noqa: BLE001 - malformed or exotic COLLADA: fall back to the triangles Pinocchio loaded
                mesh = None
            if mesh is None:
                mesh = _bvh_mesh(geometry_object)
            if mesh is not None:
                return mesh
        return super().loadMeshFromFile(geometry_object)

