"""What a study draws: the scalar parameters it may vary and their admissible values (:data:`PARAMETERS`,
:func:`check_value`), the law of a drawn scalar (:class:`Distribution`, from a ``[vary.<parameter>]`` table) and the
random offsets of a vector (:class:`Perturbation`, from ``[vary.start]``, ``[vary.goal]``, ``[vary.obstacles]``).
See :mod:`cfpath.study.spec` for the schema; everything public here is re-exported there."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ..errors import ScenarioError
from ..io.scenario import Scenario

__all__ = ["PARAMETERS", "Distribution", "Perturbation", "check_value", "distribution", "perturbation"]

#: Scalar parameters: name -> (unit, lowest allowed value, whether that value itself is allowed).
PARAMETERS: dict[str, tuple[str, float, bool]] = {
    "payload": ("kg", 0.0, True),
    "mass_scale": ("", 0.0, False),
    "clearance": ("m", 0.0, True),
    "duration": ("s", 0.0, False),
    "omega": ("rad/s", 0.0, False),
    "q_noise": ("rad", 0.0, True),
    "qd_noise": ("rad/s", 0.0, True),
}


def _number(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(name, f"must be a finite number, got {value!r}")
    return float(value)


def _pair(value: Any, name: str, what: str) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise ScenarioError(name, f"must be [{what}], got {value!r}")
    lo, hi = (_number(v, f"{name}[{i}]") for i, v in enumerate(value))
    if lo > hi:
        raise ScenarioError(name, f"must be [{what}] with {what.split(', ')[0]} <= {what.split(', ')[1]}, got {value!r}")
    return lo, hi


def _check_keys(table: dict, allowed: set[str], where: str) -> None:
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ScenarioError(f"{where}.{unknown[0]}" if where else unknown[0],
                            f"unknown field (allowed: {', '.join(sorted(allowed))})")


def check_value(name: str, value: float, field: str, scenario: Scenario) -> float:
    """``value`` if it is an admissible value of parameter ``name`` for ``scenario``, else a ScenarioError."""
    unit, low, closed = PARAMETERS[name]
    suffix = f" {unit}" if unit else ""
    if value < low or (value == low and not closed):
        raise ScenarioError(field, f"{value:g}{suffix} is out of range: {name} must be {'>=' if closed else '>'} {low:g}")
    if name == "duration":
        if scenario.dt > 0.1 * value:
            raise ScenarioError(field, f"{value:g} s is too short for the scenario's dt = {scenario.dt:g} s "
                                       "(duration must be at least 10 dt)")
        if scenario.period is not None and scenario.period > value:
            raise ScenarioError(field, f"{value:g} s is shorter than the scenario's window period {scenario.period:g} s")
    return value


@dataclass(frozen=True)
class Distribution:
    """The law of one drawn scalar parameter.

    Attributes:
        kind: ``"uniform"`` (on ``[a, b]``) or ``"normal"`` (mean ``a``, std ``b``).
        a: Low bound or mean, in the parameter's unit.
        b: High bound or standard deviation, in the parameter's unit.
        clip: ``(low, high)`` a normal draw is clipped to, or ``None``.
    """

    kind: Literal["uniform", "normal"]
    a: float
    b: float
    clip: tuple[float, float] | None = None

    def draw(self, rng: np.random.Generator) -> float:
        """One value."""
        if self.kind == "uniform":
            return float(rng.uniform(self.a, self.b))
        x = float(rng.normal(self.a, self.b))
        return x if self.clip is None else min(max(x, self.clip[0]), self.clip[1])

    def describe(self) -> dict[str, Any]:
        """A JSON-ready description."""
        if self.kind == "uniform":
            return {"uniform": [self.a, self.b]}
        out: dict[str, Any] = {"normal": {"mean": self.a, "std": self.b}}
        if self.clip is not None:
            out["clip"] = list(self.clip)
        return out


@dataclass(frozen=True)
class Perturbation:
    """Random offsets of a vector (start or goal joints [rad], an obstacle's centre [m]).

    Attributes:
        kind: ``"normal"`` (``scale`` is the std per component) or ``"uniform"`` (on ``[-scale, scale]``).
        scale: Per component, ``(n,)``, >= 0.
    """

    kind: Literal["normal", "uniform"]
    scale: np.ndarray

    def draw(self, rng: np.random.Generator) -> np.ndarray:
        """One offset ``(n,)``."""
        if self.kind == "normal":
            return rng.normal(0.0, 1.0, self.scale.size) * self.scale
        return rng.uniform(-1.0, 1.0, self.scale.size) * self.scale

    def describe(self) -> dict[str, Any]:
        """A JSON-ready description."""
        return {"std" if self.kind == "normal" else "uniform": self.scale.tolist()}


def perturbation(table: Any, n: int, where: str, unit: str) -> Perturbation:
    """The :class:`Perturbation` of a ``std = ...`` or ``uniform = ...`` table for a vector of ``n`` components in
    ``unit``, validated (ScenarioError naming the field ``where`` otherwise)."""
    if not isinstance(table, dict):
        raise ScenarioError(where, f"must be a table with std = ... or uniform = ... [{unit}], got {table!r}")
    _check_keys(table, {"std", "uniform"}, where)
    if len(table) != 1:
        raise ScenarioError(where, f"give exactly one of std (normal) or uniform (half-width) [{unit}]")
    (kind, value), = table.items()
    field = f"{where}.{kind}"
    values = value if isinstance(value, list) else [value]
    scale = np.array([_number(v, field) for v in values])
    if scale.size == 1:
        scale = np.full(n, scale[0])
    if scale.shape != (n,):
        raise ScenarioError(field, f"must be one number or {n} numbers [{unit}], got {len(values)}")
    if np.any(scale < 0.0):
        raise ScenarioError(field, f"must be >= 0 [{unit}], got {value!r}")
    scale.setflags(write=False)
    return Perturbation("normal" if kind == "std" else "uniform", scale)


def distribution(name: str, table: Any, scenario: Scenario) -> Distribution:
    """The :class:`Distribution` of the ``[vary.<name>]`` table, its values checked for ``scenario``
    (:func:`check_value`; ScenarioError naming the field otherwise)."""
    where = f"vary.{name}"
    if not isinstance(table, dict):
        raise ScenarioError(where, f"must be a table with uniform = [low, high] or normal = {{ mean, std }}, got {table!r}")
    _check_keys(table, {"uniform", "normal", "clip"}, where)
    kinds = [k for k in ("uniform", "normal") if k in table]
    if len(kinds) != 1:
        raise ScenarioError(where, "give exactly one of uniform = [low, high] or normal = { mean = ..., std = ... }")
    if kinds[0] == "uniform":
        if "clip" in table:
            raise ScenarioError(f"{where}.clip", "only a normal draw can be clipped")
        lo, hi = _pair(table["uniform"], f"{where}.uniform", "low, high")
        for i, v in enumerate((lo, hi)):
            check_value(name, v, f"{where}.uniform[{i}]", scenario)
        return Distribution("uniform", lo, hi)
    normal = table["normal"]
    if not isinstance(normal, dict):
        raise ScenarioError(f"{where}.normal", f"must be a table {{ mean = ..., std = ... }}, got {normal!r}")
    _check_keys(normal, {"mean", "std"}, f"{where}.normal")
    for key in ("mean", "std"):
        if key not in normal:
            raise ScenarioError(f"{where}.normal.{key}", "missing (a normal draw needs mean and std)")
    mean = check_value(name, _number(normal["mean"], f"{where}.normal.mean"), f"{where}.normal.mean", scenario)
    std = _number(normal["std"], f"{where}.normal.std")
    if std < 0.0:
        raise ScenarioError(f"{where}.normal.std", f"must be >= 0, got {normal['std']!r}")
    clip = None
    if "clip" in table:
        clip = _pair(table["clip"], f"{where}.clip", "low, high")
        for i, v in enumerate(clip):
            check_value(name, v, f"{where}.clip[{i}]", scenario)
    return Distribution("normal", mean, std, clip)
