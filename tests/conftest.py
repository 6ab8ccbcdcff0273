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
