"""Primitives of the scenario reader (one-line field checks that raise :class:`~cfpath.errors.ScenarioError`) and its
``[goal]`` table."""

from __future__ import annotations

import math
import reprlib
from pathlib import Path
from typing import Any

import numpy as np

from .._validate import MAX_COORDINATE
from ..errors import ScenarioError
from ..model.ik import ToolGoal

_SHOW = reprlib.Repr()
_SHOW.maxlevel, _SHOW.maxlist, _SHOW.maxstring, _SHOW.maxother, _SHOW.maxdict = 3, 8, 60, 60, 6


def _show(value: Any) -> str:
    """A short one-line repr of a field's value for messages (deep or long values are elided)."""
    return _SHOW.repr(value).replace("\n", " ")


def _number(value: Any, name: str, *, positive: bool = False, nonnegative: bool = False,
            bound: tuple[float, float, str] | None = None) -> float:
    """A finite number; ``bound = (low, high, unit)`` refuses values outside ``[low, high]`` with that range."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(name, f"must be a number, got {_show(value)} ({type(value).__name__})")
    try:
        x = float(value)
    except OverflowError:  # a TOML integer beyond float range
        x = math.inf
    if not math.isfinite(x):
        raise ScenarioError(name, f"must be a finite number, got {_show(value)}")
    if positive and x <= 0.0:
        raise ScenarioError(name, f"must be > 0, got {_show(value)}")
    if nonnegative and x < 0.0:
        raise ScenarioError(name, f"must be >= 0, got {_show(value)}")
    if bound is not None and not bound[0] <= abs(x) <= bound[1]:
        low, high, unit = bound
        accepted = f">= {low:g} {unit}" if high == math.inf else f"<= {high:g} {unit}" if low == 0.0 else \
            f"within [{low:g}, {high:g}] {unit}"
        raise ScenarioError(name, f"must be {accepted}, got {x:g} {unit}")
    return x


def _vector(value: Any, name: str, n: int | None = None, *, bound: float | None = None) -> np.ndarray:
    """A non-empty list of finite numbers (``n`` of them if given; each within ±``bound`` [m] if given)."""
    if not isinstance(value, list) or not value:
        raise ScenarioError(name, f"must be a non-empty list of numbers, got {_show(value)}")
    if n is not None and len(value) != n:
        raise ScenarioError(name, f"must have {n} numbers, got {len(value)}")
    arr = np.array([_number(v, f"{name}[{i}]") for i, v in enumerate(value)])
    if bound is not None and np.abs(arr).max() > bound:
        raise ScenarioError(name, f"must be within ±{bound:g} m on every axis (the bound on scene coordinates), "
                                  f"got {_show(arr.tolist())} m")
    return arr


_LENGTH = (0.0, MAX_COORDINATE, "m")


def _check_keys(table: dict, allowed: set[str], where: str) -> None:
    unknown = sorted(set(table) - allowed)
    if unknown:
        prefix = f"{where}." if where else ""
        raise ScenarioError(f"{prefix}{unknown[0]}", f"unknown field (allowed: {', '.join(sorted(allowed))})")


def _table(data: dict, name: str, allowed: set[str]) -> dict:
    """The optional ``[name]`` table of ``data`` (``{}`` when absent), checked to be a table with known keys only."""
    table = data.get(name, {})
    if not isinstance(table, dict):
        raise ScenarioError(name, f"must be a table ([{name}])")
    _check_keys(table, allowed, name)
    return table


def _resolve(path_value: Any, name: str, base: Path) -> Path:
    if not isinstance(path_value, str) or not path_value:
        raise ScenarioError(name, f"must be a file path string, got {_show(path_value)}")
    path = Path(path_value).expanduser()
    return path if path.is_absolute() else (base / path)


def _unprefixed(exc: Exception, name: str) -> str:
    """The message of a robot check without its leading ``"name: "`` (the ScenarioError puts the field first)."""
    text = str(exc)
    return text[len(name) + 2:] if text.startswith(f"{name}: ") else text


def _goal(value: Any) -> np.ndarray | ToolGoal:
    if isinstance(value, dict):
        _check_keys(value, {"position", "rpy", "orientation"}, "goal")
        if "position" not in value:
            raise ScenarioError("goal.position", "missing (a tool goal needs position = [x, y, z] [m], and rpy = "
                                                 '[roll, pitch, yaw] [rad] or orientation = "free")')
        position = _vector(value["position"], "goal.position", 3, bound=MAX_COORDINATE)
        if "orientation" in value:
            if value["orientation"] != "free":
                raise ScenarioError("goal.orientation", f'must be "free" (position-only IK), got '
                                                        f'{_show(value["orientation"])}; give a fixed orientation as '
                                                        "rpy = [roll, pitch, yaw] [rad]")
            if "rpy" in value:
                raise ScenarioError("goal.rpy", 'given with orientation = "free": give one or the other')
            return ToolGoal(position)
        if "rpy" not in value:
            raise ScenarioError("goal.rpy", "missing (a tool-pose goal needs rpy = [roll, pitch, yaw] [rad], or "
                                            'orientation = "free" for position-only IK: the orientation is never '
                                            "assumed)")
        import pinocchio as pin

        rpy = _vector(value["rpy"], "goal.rpy", 3)
        T = np.eye(4)
        T[:3, :3] = pin.rpy.rpyToMatrix(*rpy)
        T[:3, 3] = position
        return T
    return _vector(value, "goal")
