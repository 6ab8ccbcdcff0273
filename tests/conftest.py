"""Shared fixtures: robots are loaded once per session (loading meshes and building hulls takes ~0.5 s)."""

from __future__ import annotations

import numpy as np
import pytest

import cfpath


@pytest.fixture(scope="session")
def arm6() -> cfpath.Robot:
    return cfpath.load_robot("arm6")


@pytest.fixture(scope="session")
def ur5() -> cfpath.Robot:
    return cfpath.load_robot("ur5")


@pytest.fixture(scope="session")
def panda() -> cfpath.Robot:
    return cfpath.load_robot("panda")


@pytest.fixture(params=["arm6", "ur5", "panda"], scope="session")
def any_robot(request) -> cfpath.Robot:
    return request.getfixturevalue(request.param)


def random_configurations(robot: cfpath.Robot, n: int, seed: int = 0) -> np.ndarray:
    """Uniform samples inside the joint limits (±π for unbounded-looking ±2π joints), shape (n, nq)."""
    rng = np.random.default_rng(seed)
    lower = np.maximum(robot.lower, -np.pi)
    upper = np.minimum(robot.upper, np.pi)
    return rng.uniform(lower, upper, size=(n, robot.nq))


def window_plan(robot: cfpath.Robot, scene: cfpath.Scene, goal, amplitude=None, mode: str = "fixed") -> cfpath.Plan:
    """A Plan built by hand (no planner): a 5 s quintic from home, with one window on [1.5, 3.5] s if ``amplitude``."""
    nominal = cfpath.Trajectory.quintic(robot.home, goal, 5.0)
    window = cfpath.Window(1.5, 2.0, np.asarray(amplitude, dtype=float)) if amplitude is not None else None
    trajectory = nominal if window is None else nominal.with_windows([window])
    return cfpath.Plan(
        robot=robot, scene=scene, trajectory=trajectory, nominal=nominal, clearance=0.05,
        mode=mode,  # type: ignore[arg-type]
        min_clearance=0.05, min_clearance_time=2.5,
    )
