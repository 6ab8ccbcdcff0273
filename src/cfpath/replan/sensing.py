"""Observing the obstacles for a replan: the true state late and with noise (:class:`Sensing`), extrapolated at
constant velocity (:func:`observe`)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .._validate import positive
from ..geometry.moving import Linear, Waypoints
from ..geometry.scene import Scene

__all__ = ["Sensing", "observe"]

#: [s] step of the central differences that give an observed obstacle's velocity
_DIFFERENCE_STEP = 1e-4


@dataclass(frozen=True)
class Sensing:
    """How the obstacles are observed: the true state plus noise, late.

    Attributes:
        position_noise: Standard deviation of the observed centre, per axis [m].
        velocity_noise: Standard deviation of the observed velocity, per axis [m/s].
        latency: Age of an observation when it is used [s].
        seed: Seed of the noise (required when any noise is non-zero).
    """

    position_noise: float = 0.0
    velocity_noise: float = 0.0
    latency: float = 0.0
    seed: int | None = None

    def __post_init__(self) -> None:
        for name, unit in (("position_noise", "m"), ("velocity_noise", "m/s"), ("latency", "s")):
            object.__setattr__(self, name, positive(getattr(self, name), f"Sensing.{name}", unit, allow_zero=True))
        if (self.position_noise or self.velocity_noise) and self.seed is None:
            raise ValueError("Sensing with noise needs an explicit seed (pass seed=<int>) so replans are reproducible")


def observe(scene: Scene, t: float, sensing: Sensing, rng: np.random.Generator | None,
            horizon: float | None = None) -> Scene:
    """The predicted scene from observing ``scene`` at time ``t`` [s], on a clock that starts at ``t`` (its time
    0 is ``t``).

    Each moving obstacle's pose and velocities at ``t − latency`` (central differences of its true motion), with
    noise, extrapolated at constant velocity (for ``horizon`` [s] after the observation, then held, if given).
    """
    return Scene(_observed(scene, t, sensing, rng, horizon), allowed=scene.allowed)


def _observed(scene: Scene, t: float, sensing: Sensing, rng: np.random.Generator | None,
              horizon: float | None) -> list:
    """The obstacles of :func:`observe`'s scene."""
    seen = t - sensing.latency
    obstacles = []
    for ob in scene.obstacles:
        true_motion = getattr(ob, "motion", None)
        if true_motion is None:
            obstacles.append(ob)
            continue
        h = _DIFFERENCE_STEP
        base = ob.placement()  # (as placement_at, the obstacle's pose built once)
        before, now, after = (true_motion.placement(base, float(seen + s)) for s in (-h, 0.0, h))
        v = (after.translation - before.translation) / (2.0 * h)
        w = pin.log3(after.rotation @ before.rotation.T) / (2.0 * h)
        centre = np.array(now.translation)
        if rng is not None:
            centre = centre + rng.normal(0.0, sensing.position_noise, 3) if sensing.position_noise else centre
            v = v + rng.normal(0.0, sensing.velocity_noise, 3) if sensing.velocity_noise else v
        rotation = now.rotation
        if horizon is None or np.linalg.norm(w) > 0.0:
            # the pose at time 0 (= t) that moves through the observation (at −latency) at constant velocity
            motion: Linear | Waypoints = Linear(velocity=v, angular_velocity=w)
            pose = motion.placement(pin.SE3(rotation, centre), sensing.latency)
        else:
            lag = -sensing.latency
            motion = Waypoints(np.array([lag, lag + horizon]), np.array([centre, centre + v * horizon]))
            pose = pin.SE3(rotation, centre)
        changes: dict = {"center": np.array(pose.translation), "motion": motion}
        if "rpy" in ob.__dict__:
            changes["rpy"] = np.array(pin.rpy.matrixToRpy(pose.rotation))
        obstacles.append(dataclasses.replace(ob, **changes))
    return obstacles

