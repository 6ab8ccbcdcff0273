"""Scenes: fixed obstacles in the robot's base frame, and the distance model of each robot in them.

The obstacle kinds live in :mod:`cfpath.geometry.obstacles` and the distance engine in
:mod:`cfpath.geometry.distance` (both exported by :mod:`cfpath.geometry` and by ``cfpath``).
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence

import numpy as np

from .._validate import finite_time
from ..model import Robot
from .cell import skipped_geometries
from .distance import DistanceModel, ObstacleDistance
from .moving import shifted as _shifted
from .obstacles import Obstacle

__all__ = ["Scene"]


class Scene:
    """A set of fixed obstacles, expressed in the robot's base frame.

    Robot geometry fixed to the world (the base) is never planned against a static obstacle (the contact cannot
    change; one warning names the link and obstacle when they touch), see :mod:`cfpath.geometry.cell`.

    Args:
        obstacles: The obstacles. Unnamed ones are called ``<kind><index>`` (e.g. ``sphere0``); names must be unique.
        allowed: ``(link, obstacle)`` pairs whose contact is allowed: that link's geometries are not paired with that
            obstacle. Unknown obstacle names raise here, unknown links when a robot's distance model is built
            (``ValueError`` listing the names that exist).
    """

    def __init__(self, obstacles: Sequence[Obstacle] = (), *, allowed: Sequence[tuple[str, str]] = ()) -> None:
        self.obstacles: tuple[Obstacle, ...] = tuple(obstacles)
        names = []
        for i, ob in enumerate(self.obstacles):
            if not isinstance(ob, Obstacle):
                raise TypeError(f"obstacles[{i}] must be an Obstacle (Sphere, Box, Cylinder, Capsule, Mesh), "
                                f"got {type(ob).__name__}")
            names.append(ob.label(i))
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ValueError(f"obstacle names must be unique, repeated: {', '.join(duplicates)}")
        self.names: tuple[str, ...] = tuple(names)
        pairs = []
        for i, pair in enumerate(allowed):
            if isinstance(pair, str) or len(pair) != 2 or not all(isinstance(x, str) for x in pair):
                raise ValueError(f"allowed[{i}] must be a (link, obstacle) pair of names, got {pair!r}")
            if pair[1] not in self.names:
                raise ValueError(f"allowed[{i}]: no obstacle named {pair[1]!r}; obstacles: "
                                 f"{', '.join(self.names) or '(none)'}")
            pairs.append((pair[0], pair[1]))
        #: The allowed ``(link, obstacle)`` contacts.
        self.allowed: tuple[tuple[str, str], ...] = tuple(pairs)
        self._models: weakref.WeakKeyDictionary[Robot, dict[bool, DistanceModel]] = weakref.WeakKeyDictionary()
        self._skips: weakref.WeakKeyDictionary[Robot, list[frozenset[int]]] = weakref.WeakKeyDictionary()

    def __len__(self) -> int:
        return len(self.obstacles)

    def __repr__(self) -> str:
        return f"Scene({', '.join(self.names)})"

    def distance_model(self, robot: Robot, *, self_collision: bool = False) -> DistanceModel:
        """The distance model of ``robot`` in this scene: one column per obstacle, in order (built once per robot,
        then cached; the cache does not keep the robot alive).

        With ``self_collision``, one robot–robot column per ``robot.self_collision_pairs`` entry follows the
        obstacles' (named ``"link_a/link_b"``, kind ``"self"``; see :mod:`cfpath.geometry.self_columns`): the model
        :func:`cfpath.plan` uses. Without it (the default) the model has the obstacle columns only, which is what
        :meth:`distances`, :meth:`closest` and rollouts report.

        The cached model carries Coal's warm-start guesses from one query to the next: call
        :meth:`DistanceModel.reset` before a sequence of queries whose results must not depend on earlier ones
        (:func:`cfpath.plan` does).
        """
        models = self._models.setdefault(robot, {})
        model = models.get(self_collision)
        if model is None:
            if self_collision:
                from .self_columns import self_columns

                plain = self.distance_model(robot)
                model = DistanceModel(robot, self.obstacles, self.names, skip=self._skip(robot),
                                      columns=self_columns(robot, plain.data))
            else:
                model = DistanceModel(robot, self.obstacles, self.names, skip=self._skip(robot))
            models[self_collision] = model
        return model

    def _skip(self, robot: Robot) -> list[frozenset[int]]:
        """Per obstacle, the robot geometries left out (computed, and fixed contacts reported, once per robot)."""
        skips = self._skips.get(robot)
        if skips is None:
            skips = skipped_geometries(robot.model, robot.collision_model, self.obstacles, self.names, self.allowed)
            self._skips[robot] = skips
        return skips

    def shifted(self, t0: float) -> Scene:
        """The same scene on a clock started at ``t0`` [s]: every moving obstacle's pose at time t is its pose at
        ``t0 + t`` here (fixed obstacles are kept as they are; ``self`` if nothing moves)."""
        if not any(getattr(ob, "motion", None) is not None for ob in self.obstacles):
            return self
        return Scene([_shifted(ob, t0) for ob in self.obstacles], allowed=self.allowed)

    def checker(self, robot: Robot) -> DistanceModel:
        """The same as :meth:`distance_model` (the name the planner uses)."""
        return self.distance_model(robot)

    def _fresh(self, robot: Robot) -> DistanceModel:
        model = self.distance_model(robot)
        model.reset()  # the Scene's queries do not depend on what was computed before them
        return model

    def distances(self, robot: Robot, q, t: float = 0.0) -> np.ndarray:
        """Minimum signed distance from the robot to each obstacle ``(len(scene),)`` [m], moving obstacles where
        they are at time ``t`` [s] on their clock (default 0).

        Like :meth:`distance` and :meth:`closest`, the answer does not depend on earlier queries (the model is
        reset first).
        """
        return self._fresh(robot).distances(robot.check_configuration(q, within_limits=False), finite_time(t, "t"))

    def distances_along(self, robot: Robot, q: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Minimum signed distance to each obstacle at configurations ``q`` ``(n, nq)`` [rad] reached at times ``t``
        ``(n,)`` [s], each moving obstacle where it is at that time → ``(n, len(scene))`` [m] (no warm start; the
        configurations are used as given, for plans and rollouts that were already checked)."""
        model = self._fresh(robot)
        q = np.atleast_2d(np.asarray(q, dtype=float))
        out = np.empty((len(q), model.n_obstacles))
        if len(q):
            model.fill(q, out, None, np.asarray(t, dtype=float).reshape(len(q)) if model.timed else None)
        return out

    def distance(self, robot: Robot, q, t: float = 0.0) -> float:
        """Minimum signed distance between any robot geometry and any obstacle [m] (``inf`` for an empty scene),
        moving obstacles at time ``t`` [s]."""
        d = self.distances(robot, q, t)
        return float(d.min()) if d.size else math.inf

    def closest(self, robot: Robot, q, *, gradient: bool = True, t: float = 0.0) -> list[ObstacleDistance]:
        """Per obstacle: distance, closest robot geometry, witness points, normal and (optionally) ∂d/∂q; moving
        obstacles at time ``t`` [s]."""
        return self._fresh(robot).closest(robot.check_configuration(q, within_limits=False), self.names, gradient,
                                          t=finite_time(t, "t"))
