"""The distance model a :class:`~cfpath.replan.Replanner` keeps over its periods.

Every period predicts the same obstacles (the same bodies: kind, name, shape) with new poses and motions, so the
robot's collision model, the obstacle and self-collision columns and their Coal objects need not be built again:
:class:`ReplanModels` builds them once, when the replanner starts, and each period's prediction
(:meth:`ReplanModels.scene`) is a :class:`~cfpath.geometry.scene.Scene` whose distance models are those, re-posed onto
its obstacles (:meth:`~cfpath.geometry.moving_column.MovingColumn.repose`) when it is the first to use them since
another scene did.

A plan stays a function of its inputs: a re-posed column is in the state a column built for the new obstacle
would be in (the same fresh warm-start state, restored by every plan's ``reset``), so a plan on a predicted scene
is bitwise the plan on a new :class:`~cfpath.geometry.scene.Scene` of the same obstacles (tested). A scene whose
obstacles are not the same bodies (another kind, shape or name, a still obstacle moved, a moving one still) gets models
of its own, built as any scene's are.
"""

from __future__ import annotations

import time

from ..geometry.distance import DistanceModel
from ..geometry.moving_column import MovingColumn
from ..geometry.scene import Scene
from ..model import Robot
from .self_check import SelfCheck

__all__ = ["ReplanModels"]


class ReplanModels:
    """The distance models (obstacle columns; with self columns) of ``robot`` among ``obstacles``, built once and
    re-posed onto each predicted scene's obstacles.

    Args:
        robot: The robot.
        scene: The obstacles (a moving one becomes a :class:`~cfpath.geometry.moving_column.MovingColumn` that later
            predictions of it re-pose) and the allowed contacts.

    Attributes:
        self_check: The self-collision certificate of the replans (:class:`~cfpath.replan.self_check.SelfCheck`: the
            robot's self pairs alone), built with the models.
        setup_time: Wall time of building the models [s].
        setup_cpu: CPU time of building them [s].
    """

    def __init__(self, robot: Robot, scene: Scene) -> None:
        begin, begin_cpu = time.perf_counter(), time.process_time()
        self.robot = robot
        template = Scene(scene.obstacles, allowed=scene.allowed)
        self._names = template.names
        self._allowed = template.allowed
        self._obstacles = template.obstacles
        self._models = {False: template.distance_model(robot), True: template.distance_model(robot, self_collision=True)}
        self.self_check = SelfCheck(robot)  # the replans' self-collision certificate (:mod:`cfpath.replan.self_check`)
        self._posed: Scene | None = None
        self.setup_time = time.perf_counter() - begin
        self.setup_cpu = time.process_time() - begin_cpu

    def scene(self, obstacles, allowed=()) -> Scene:
        """The scene of ``obstacles`` and ``allowed`` contacts (as :class:`~cfpath.geometry.scene.Scene` takes them)
        whose distance models are these (see the module docstring)."""
        return _Predicted(obstacles, allowed, self)

    def model(self, scene: Scene, robot: Robot, self_collision: bool) -> DistanceModel | None:
        """The model for ``scene`` (posed onto its obstacles), or None if these models cannot serve it."""
        if robot is not self.robot or not self._fits(scene):
            return None
        if self._posed is not scene:
            for model in self._models.values():
                for column, obstacle in zip(model.columns, scene.obstacles):
                    if isinstance(column, MovingColumn):
                        column.repose(obstacle, model.model, model.data)
                _refresh(model)
            self._posed = scene
        return self._models[self_collision]

    def _fits(self, scene: Scene) -> bool:
        """Whether every obstacle of ``scene`` is the same body as the model's: a moving one that its column can
        take (:meth:`~cfpath.geometry.moving_column.MovingColumn.same_body`), a still one the very same obstacle
        object."""
        if scene.names != self._names or scene.allowed != self._allowed:
            return False
        for model in self._models.values():
            for column, old, new in zip(model.columns, self._obstacles, scene.obstacles):
                if isinstance(column, MovingColumn):
                    if not column.same_body(new):
                        return False
                elif new is not old:  # (a still obstacle is predicted as itself)
                    return False
        return True


def _refresh(model: DistanceModel) -> None:
    """Recompute what ``model`` and its affine views derive from their columns (the moving columns' speed bounds).

    (``DistanceModel._prepare`` is what its constructor and :meth:`~DistanceModel.affine` run; the views share the
    columns, so they are refreshed too.)"""
    model._prepare()
    for view in model._views.values():
        view._prepare()


class _Predicted(Scene):
    """A predicted scene whose distance models are a :class:`ReplanModels`' (when it can serve them)."""

    def __init__(self, obstacles, allowed, models: ReplanModels) -> None:
        super().__init__(obstacles, allowed=allowed)
        self._shared = models

    def distance_model(self, robot: Robot, *, self_collision: bool = False) -> DistanceModel:
        """See :meth:`cfpath.Scene.distance_model`: the shared models, posed onto this scene's obstacles."""
        model = self._shared.model(self, robot, self_collision)
        return model if model is not None else super().distance_model(robot, self_collision=self_collision)
