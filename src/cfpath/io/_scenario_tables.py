"""The tables of a scenario file: ``[[obstacles]]`` (with ``[obstacles.motion]``), ``[controller]``, ``[plant]``,
and the self-collision fields ``self_clearance`` and ``allowed`` (see :mod:`cfpath.io.scenario` for the schema; the
one-line field checks are in :mod:`cfpath.io._scenario_fields`)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from .._stderr import captured_stderr
from .._validate import MAX_COORDINATE
from ..errors import ScenarioError
from ..geometry import Box, Capsule, Cylinder, Mesh, Obstacle, Sphere
from ..geometry.moving import motion_from_table
from ..model.collision import DEFAULT_SELF_CLEARANCE
from ._scenario_fields import _LENGTH, _check_keys, _number, _resolve, _show, _table, _vector

__all__ = ["controller_table", "obstacles_table", "plant_table", "self_collision_fields"]

_OBSTACLE_FIELDS = {
    "sphere": ({"center", "radius"}, set()),
    "box": ({"center", "size"}, {"rpy"}),
    "cylinder": ({"center", "radius", "length"}, {"rpy"}),
    "capsule": ({"center", "radius", "length"}, {"rpy"}),
    "mesh": ({"path"}, {"center", "rpy", "scale"}),
}
_CONTROLLER = {"type", "omega", "kp", "kv"}
_PLANT = {"payload", "payload_com", "mass_scale"}


def obstacles_table(data: dict[str, Any], base: Path) -> tuple[Obstacle, ...]:
    """The ``[[obstacles]]`` of a parsed scenario table, validated (mesh paths relative to ``base``; unique names).

    Raises:
        ScenarioError: The first invalid field, with its value and why.
    """
    obstacles_value = data.get("obstacles", [])
    if not isinstance(obstacles_value, list):
        raise ScenarioError("obstacles", "must be an array of tables ([[obstacles]])")
    obstacles = tuple(_obstacle(t, k, base) for k, t in enumerate(obstacles_value))
    names = [ob.given_name for ob in obstacles if ob.given_name]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ScenarioError("obstacles", f"names must be unique, repeated: {', '.join(repeated)}")
    return obstacles


def controller_table(data: dict[str, Any]) -> dict[str, Any]:
    """The ``[controller]`` table, validated: ``{"type": "ctc"|"pd", "omega"?, "kp"?, "kv"?}``.

    Raises:
        ScenarioError: The first invalid field, with its value and why.
    """
    controller_value = _table(data, "controller", _CONTROLLER)
    ctype = controller_value.get("type", "ctc")
    if ctype not in ("ctc", "pd"):
        raise ScenarioError("controller.type", f'must be "ctc" or "pd", got {_show(ctype)}')
    given = set(controller_value) - {"type"}
    if "omega" in given and given & {"kp", "kv"}:
        raise ScenarioError("controller.omega", "give either omega or kp/kv, not both")
    if ctype == "pd" and len(given & {"kp", "kv"}) == 1:
        missing = ({"kp", "kv"} - given).pop()
        raise ScenarioError(f"controller.{missing}", "missing: a pd controller needs both kp and kv (or omega alone)")
    controller: dict[str, Any] = {"type": ctype}
    if "omega" in controller_value:
        controller["omega"] = _number(controller_value["omega"], "controller.omega", positive=True)
    for key in ("kp", "kv"):
        if key in controller_value:
            value = controller_value[key]
            gain = _vector(value, f"controller.{key}") if isinstance(value, list) else _number(value, f"controller.{key}")
            if np.any(np.asarray(gain) < 0.0):
                raise ScenarioError(f"controller.{key}", f"gains must be >= 0, got {_show(value)}")
            controller[key] = gain
    return controller


def plant_table(data: dict[str, Any]) -> dict[str, Any]:
    """The ``[plant]`` table, validated: ``{"payload"?: kg, "payload_com"?: (3,) m, "mass_scale"?: factor}``.

    Raises:
        ScenarioError: The first invalid field, with its value and why.
    """
    plant_value = _table(data, "plant", _PLANT)
    plant: dict[str, Any] = {}
    if "payload" in plant_value:
        plant["payload"] = _number(plant_value["payload"], "plant.payload", nonnegative=True)
    if "payload_com" in plant_value:
        plant["payload_com"] = _vector(plant_value["payload_com"], "plant.payload_com", 3, bound=MAX_COORDINATE)
    if "payload_com" in plant and "payload" not in plant:
        raise ScenarioError("plant.payload_com", "given without plant.payload (the payload mass [kg])")
    if "mass_scale" in plant_value:
        plant["mass_scale"] = _number(plant_value["mass_scale"], "plant.mass_scale", positive=True)
    return plant


def self_collision_fields(data: dict[str, Any]) -> tuple[float | None, tuple[tuple[str, str], ...]]:
    """``(self_clearance, allowed)``, validated: the distance kept between self-collision pairs [m] (``None``:
    ``self_clearance = false``, not planned) and the ``[link, obstacle]`` contacts not planned against.

    Raises:
        ScenarioError: The first invalid field, with its value and why.
    """
    self_clearance: float | None = DEFAULT_SELF_CLEARANCE
    if "self_clearance" in data:
        value = data["self_clearance"]
        self_clearance = None if value is False else _number(value, "self_clearance", nonnegative=True)
    allowed_value = data.get("allowed", [])
    if not isinstance(allowed_value, list) or not all(
            isinstance(p, list) and len(p) == 2 and all(isinstance(x, str) for x in p) for p in allowed_value):
        raise ScenarioError("allowed", f"must be a list of [link, obstacle] name pairs, got {_show(allowed_value)}")
    allowed = tuple((str(p[0]), str(p[1])) for p in allowed_value)
    return self_clearance, allowed


def _obstacle(table: Any, k: int, base: Path) -> Obstacle:
    """An obstacle, with its ``[obstacles.motion]`` table if it has one (:func:`motion_from_table`)."""
    if not (isinstance(table, dict) and "motion" in table):
        return _fixed_obstacle(table, k, base)
    obstacle = _fixed_obstacle({key: v for key, v in table.items() if key != "motion"}, k, base)
    try:
        return dataclasses.replace(obstacle, motion=motion_from_table(table["motion"]))
    except ValueError as exc:
        raise ScenarioError(f"obstacles[{k}].motion", str(exc)) from exc


def _fixed_obstacle(table: Any, k: int, base: Path) -> Obstacle:
    where = f"obstacles[{k}]"
    if not isinstance(table, dict):
        raise ScenarioError(where, f"must be a table ([[obstacles]]), got {_show(table)}")
    kind = table.get("type")
    if not isinstance(kind, str) or kind not in _OBSTACLE_FIELDS:
        raise ScenarioError(f"{where}.type", f"must be one of {', '.join(_OBSTACLE_FIELDS)}, got {_show(kind)}")
    required, optional = _OBSTACLE_FIELDS[kind]
    _check_keys(table, required | optional | {"type", "name"}, where)
    missing = sorted(required - set(table))
    if missing:
        raise ScenarioError(f"{where}.{missing[0]}", f"missing (a {kind} needs {', '.join(sorted(required))})")
    name = table.get("name")
    if name is not None and (not isinstance(name, str) or not name):
        raise ScenarioError(f"{where}.name", f"must be a non-empty string, got {_show(name)}")
    f: dict[str, Any] = {}
    for key in ("center", "size", "rpy"):
        if key in table:
            f[key] = _vector(table[key], f"{where}.{key}", 3, bound=None if key == "rpy" else MAX_COORDINATE)
    for key in ("radius", "length", "scale"):
        if key in table:
            f[key] = _number(table[key], f"{where}.{key}", positive=True, bound=None if key == "scale" else _LENGTH)
    try:
        if kind == "sphere":
            return Sphere(f["center"], f["radius"], name=name)
        if kind == "box":
            return Box(f["center"], f["size"], f.get("rpy", (0.0, 0.0, 0.0)), name=name)
        if kind == "cylinder":
            return Cylinder(f["center"], f["radius"], f["length"], f.get("rpy", (0.0, 0.0, 0.0)), name=name)
        if kind == "capsule":
            return Capsule(f["center"], f["radius"], f["length"], f.get("rpy", (0.0, 0.0, 0.0)), name=name)
        path = _resolve(table["path"], f"{where}.path", base)
        with captured_stderr():  # Coal prints to fd 2 on some degenerate meshes; our ValueError says it better
            return Mesh(path, f.get("center", (0.0, 0.0, 0.0)), f.get("rpy", (0.0, 0.0, 0.0)), f.get("scale", 1.0),
                        name=name)
    except ValueError as exc:
        raise ScenarioError(where, str(exc)) from exc
