"""Study files (TOML): a base scenario and what varies — random draws and/or a grid of scalar parameters.

Schema (SI units; ``#`` marks optional fields)::

    scenario = "paper_optimised.toml"   # the base scenario, relative to the study file
    # name = "payload robustness"       # default: the study file's stem
    count = 500                         # draws per grid point (default 1)
    seed = 2026                         # integer >= 0; required when anything is random

    [vary.payload]                      # a scalar parameter drawn per variant (see PARAMETERS)
    uniform = [0.0, 1.0]                # kg: low, high
    [vary.mass_scale]
    normal = { mean = 1.0, std = 0.1 }  # a normal draw ...
    clip = [0.8, 1.2]                   # ... optionally clipped to [low, high]
    [vary.start]                        # joint offsets added to the start [rad], per joint or one for all:
    std = 0.01                          #   normal with this std, or  uniform = 0.02  (half-width)
    [vary.goal]                         # the same for a joint-space goal
    [vary.obstacles]                    # every obstacle's centre offset [m], per axis: std = ... or uniform = ...
    # [vary.obstacles.sphere]           # one obstacle, by name (unnamed ones: sphere0, box1, ...), overrides
    # std = [0.01, 0.01, 0.0]

    [grid]                              # every combination of these values, each with all `count` draws
    clearance = [0.03, 0.05]            # m

Scalar parameters (:data:`PARAMETERS`): ``payload`` [kg] and ``mass_scale`` of the simulated plant (the controller
does not know them), ``clearance`` [m] (d0) and ``duration`` [s] of the plan, ``omega`` [rad/s] of the controller's
default gains, ``q_noise`` [rad] and ``qd_noise`` [rad/s] the std of the measurement noise. A parameter is drawn or
on the grid, not both.

Draw ``k`` uses ``numpy.random.default_rng([seed, k])`` (parameters in a fixed order: scalars by name, then start,
goal, obstacles), so a variant does not depend on how many variants run, on which worker, or in which order; every
grid point sees the same draws (common random numbers), so grid points differ only by the grid values. The
measurement noise of draw ``k`` (``q_noise``, ``qd_noise``) is seeded from ``SeedSequence([seed, k, 1])``.

Every field is validated; a bad value raises :class:`~cfpath.errors.ScenarioError` naming the file, the field,
the value and why. Unknown fields are errors.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import CfpathError, ScenarioError
from ..io.scenario import Scenario, load_scenario
from .draws import (
    PARAMETERS,
    Distribution,
    Perturbation,
    _check_keys,
    _number,
    check_value,
    distribution,
    perturbation,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["PARAMETERS", "Distribution", "Perturbation", "Study", "load_study", "parse_study"]

_NOISE = ("q_noise", "qd_noise")
_TOP = {"scenario", "name", "count", "seed", "vary", "grid"}
_VECTORS = ("start", "goal", "obstacles")
_MAX_VARIANTS = 10_000_000


@dataclass(frozen=True)
class Study:
    """A validated study: the base scenario, the draws and the grid.

    Attributes:
        source: The study file (``None`` for a parsed table).
        name: A label.
        scenario: The base scenario (its start made explicit when the start varies).
        scenario_source: The base scenario's file.
        joint_names: The robot's joints.
        obstacle_names: The scene's obstacle names (unnamed ones as ``<kind><index>``).
        count: Draws per grid point.
        seed: The seed of every draw (``None`` if nothing is random).
        vary: Drawn scalar parameters, by name (sorted).
        start: Start offsets [rad], or ``None``.
        goal: Goal offsets [rad], or ``None``.
        obstacles: Centre offsets [m] per obstacle (``None`` where an obstacle does not move).
        grid: Grid values per scalar parameter.
    """

    source: Path | None
    name: str
    scenario: Scenario
    scenario_source: Path | None
    joint_names: tuple[str, ...]
    obstacle_names: tuple[str, ...]
    count: int
    seed: int | None
    vary: dict[str, Distribution]
    start: Perturbation | None
    goal: Perturbation | None
    obstacles: tuple[Perturbation | None, ...]
    grid: dict[str, tuple[float, ...]]

    @property
    def grid_points(self) -> list[dict[str, float]]:
        """Every combination of the grid values (one empty point without a grid), in file order."""
        keys = list(self.grid)
        return [dict(zip(keys, values)) for values in itertools.product(*(self.grid[k] for k in keys))]

    @property
    def n_variants(self) -> int:
        """Grid points × draws."""
        return math.prod(len(v) for v in self.grid.values()) * self.count

    @property
    def parameters(self) -> list[str]:
        """The varied parameter columns of the result table, scalars then offset norms."""
        names = list(self.grid) + sorted(self.vary)
        names += [f"{k}_offset_rad" for k in ("start", "goal") if getattr(self, k) is not None]
        names += [f"obstacle_{n}_offset_m" for n, p in zip(self.obstacle_names, self.obstacles) if p is not None]
        return names

    def describe(self) -> dict[str, Any]:
        """A JSON-ready description of what varies."""
        vary: dict[str, Any] = {k: d.describe() for k, d in self.vary.items()}
        for key in ("start", "goal"):
            if getattr(self, key) is not None:
                vary[key] = getattr(self, key).describe()
        moved = {n: p.describe() for n, p in zip(self.obstacle_names, self.obstacles) if p is not None}
        if moved:
            vary["obstacles"] = moved
        return {"name": self.name, "study": None if self.source is None else str(self.source),
                "scenario": None if self.scenario_source is None else str(self.scenario_source),
                "count": self.count, "seed": self.seed, "variants": self.n_variants,
                "grid": {k: list(v) for k, v in self.grid.items()}, "vary": vary}


def _prefixed(exc: ScenarioError, prefix: str) -> ScenarioError:
    """The same error with ``prefix`` (a file) before its field."""
    return ScenarioError(f"{prefix}{exc.field}", str(exc)[len(exc.field) + 2:])


def _integer(value: Any, name: str, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ScenarioError(name, f"must be an integer in [{low}, {high}], got {value!r}")
    return value


def parse_study(data: dict[str, Any], base: Path = Path("."), source: Path | None = None) -> Study:
    """Validate a study given as a parsed TOML table; its scenario path resolves against ``base``.

    Raises:
        ScenarioError: The first invalid field (of the study or of its base scenario), with its value and why.
    """
    _check_keys(data, _TOP, "")
    if "scenario" not in data:
        raise ScenarioError("scenario", "missing (the base scenario file, relative to the study file)")
    if not isinstance(data["scenario"], str) or not data["scenario"]:
        raise ScenarioError("scenario", f"must be a scenario file path, got {data['scenario']!r}")
    path = Path(data["scenario"]).expanduser()
    path = path if path.is_absolute() else base / path
    try:
        scenario = load_scenario(path)
        robot = scenario.load_robot()
    except ScenarioError as exc:
        raise _prefixed(exc, "" if exc.field == str(path) else f"{path}: ") from exc
    except CfpathError as exc:
        raise ScenarioError(str(path), str(exc)) from exc
    name = data.get("name", source.stem if source is not None else "study")
    if not isinstance(name, str) or not name:
        raise ScenarioError("name", f"must be a non-empty string, got {name!r}")
    count = _integer(data.get("count", 1), "count", 1, _MAX_VARIANTS)
    seed = data.get("seed")
    if seed is not None:
        seed = _integer(seed, "seed", 0, 2**63 - 1)

    vary_table = data.get("vary", {})
    if not isinstance(vary_table, dict):
        raise ScenarioError("vary", "must be a table of [vary.<parameter>] tables")
    _check_keys(vary_table, set(PARAMETERS) | set(_VECTORS), "vary")
    grid_table = data.get("grid", {})
    if not isinstance(grid_table, dict):
        raise ScenarioError("grid", "must be a table: [grid] <parameter> = [values]")
    _check_keys(grid_table, set(PARAMETERS), "grid")
    if "omega" in set(vary_table) | set(grid_table) and {"kp", "kv"} & set(scenario.controller):
        raise ScenarioError("vary.omega" if "omega" in vary_table else "grid.omega",
                            "the base scenario's controller sets kp/kv; omega sets the default gains only without them")

    vary = {}
    for key in sorted(set(vary_table) & set(PARAMETERS)):
        if key in grid_table:
            raise ScenarioError(f"vary.{key}", "is also on the grid; a parameter is drawn or on the grid, not both")
        vary[key] = distribution(key, vary_table[key], scenario)
    start = goal = None
    if "start" in vary_table:
        start = perturbation(vary_table["start"], robot.nq, "vary.start", "rad")
        if scenario.start is None:
            scenario = dataclasses.replace(scenario, start=robot.home.copy())
    if "goal" in vary_table:
        if not isinstance(scenario.goal, np.ndarray) or scenario.goal.ndim != 1:
            raise ScenarioError("vary.goal", "needs a joint-space goal; the base scenario's goal is a tool pose")
        goal = perturbation(vary_table["goal"], robot.nq, "vary.goal", "rad")
    obstacle_names = tuple(scenario.scene().names)
    moves: list[Perturbation | None] = [None] * len(obstacle_names)
    table = vary_table.get("obstacles", {})
    if not isinstance(table, dict):
        raise ScenarioError("vary.obstacles", "must be a table: std = ... or uniform = ..., or [vary.obstacles.<name>]")
    if table and not obstacle_names:
        raise ScenarioError("vary.obstacles", "the base scenario has no obstacles")
    common = {k: v for k, v in table.items() if not isinstance(v, dict)}
    if common:
        moves = [perturbation(common, 3, "vary.obstacles", "m")] * len(obstacle_names)
    for key, sub in table.items():
        if isinstance(sub, dict):
            if key not in obstacle_names:
                raise ScenarioError(f"vary.obstacles.{key}", f"no such obstacle (obstacles: {', '.join(obstacle_names)})")
            moves[obstacle_names.index(key)] = perturbation(sub, 3, f"vary.obstacles.{key}", "m")

    grid = {}
    for key, values in grid_table.items():
        if not isinstance(values, list) or not values:
            raise ScenarioError(f"grid.{key}", f"must be a non-empty list of values, got {values!r}")
        numbers = tuple(check_value(key, _number(v, f"grid.{key}[{i}]"), f"grid.{key}[{i}]", scenario)
                        for i, v in enumerate(values))
        if len(set(numbers)) != len(numbers):
            raise ScenarioError(f"grid.{key}", f"values must be distinct, got {values!r}")
        grid[key] = numbers

    random = bool(vary) or start is not None or goal is not None or any(m is not None for m in moves) \
        or any(k in _NOISE and any(v > 0 for v in grid[k]) for k in grid)
    if random and seed is None:
        raise ScenarioError("seed", "missing: the study draws random values, give seed = <integer >= 0>")
    if count > 1 and not random:
        raise ScenarioError("count", f"is {count} but nothing is random ([vary] is empty): every draw would be the same")
    study = Study(source=source, name=name, scenario=scenario, scenario_source=path, joint_names=robot.joint_names,
                  obstacle_names=obstacle_names, count=count, seed=seed, vary=vary, start=start, goal=goal,
                  obstacles=tuple(moves), grid=grid)
    if study.n_variants > _MAX_VARIANTS:
        raise ScenarioError("count", f"{study.n_variants} variants (grid × count) is more than {_MAX_VARIANTS}")
    return study


def load_study(path: str | Path) -> Study:
    """Read and validate a study file.

    Raises:
        ScenarioError: Unreadable file, TOML syntax error, or an invalid field; the message starts with the file.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise ScenarioError(str(path), f"cannot read the study file: {exc.strerror or exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(str(path), f"not valid TOML: {exc}") from exc
    try:
        return parse_study(data, base=path.resolve().parent, source=path)
    except ScenarioError as exc:
        raise _prefixed(exc, f"{path}: ") from exc
