"""The planning tasks shared by the benchmarks (issue 6): one query each, the same for every planner."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import cfpath

#: Required robot–obstacle distance d0 for every task [m].
CLEARANCE = 0.02

#: Acceleration limit given to the peers' time parameterisation [rad/s²] (the URDFs have none; see README).
PEER_ACCELERATION = 5.0


@dataclass(frozen=True)
class Task:
    """One planning query.

    Attributes:
        name: Short label.
        robot: Name for :func:`cfpath.load_robot`.
        start: Start configuration ``(nq,)`` [rad].
        goal: Goal configuration ``(nq,)`` [rad].
        obstacles: The obstacles.
        duration: Duration cfpath plans for [s] (the peers choose their own, time-optimally).
        clearance: d0 [m].
        acceleration: Acceleration limit of the peers' time parameterisation [rad/s²].
        description: One line for the README.
    """

    name: str
    robot: str
    start: np.ndarray
    goal: np.ndarray
    obstacles: tuple
    duration: float
    clearance: float = CLEARANCE
    acceleration: float = PEER_ACCELERATION
    description: str = ""

    def scene(self) -> cfpath.Scene:
        """A fresh Scene of the obstacles."""
        return cfpath.Scene(self.obstacles)


UR5_START = np.array([-0.8, -1.4, 1.8, -1.97, -1.57, 0.0])
UR5_GOAL = np.array([0.8, -1.4, 1.8, -1.97, -1.57, 0.0])
ARM6_GOAL = np.array([1.2, 0.4, 1.9, 0.0, 0.5, 0.0])
ARM6_SPHERE = cfpath.Sphere([0.35, 0.25, 0.40], 0.05)
ARM6_BOX = cfpath.Box([0.20, 0.40, 0.66], [0.08, 0.08, 0.08], rpy=[0.0, 0.0, 0.4])
ARM6_CYLINDER = cfpath.Cylinder([0.60, 0.12, 0.42], 0.03, 0.12, rpy=[math.pi / 2, 0.0, 0.0])


def ur5_sphere_task(duration: float = 5.0) -> Task:
    """UR5 past one 0.10 m sphere at the midpoint of the start and goal tool positions (the straight joint line hits it)."""
    robot = cfpath.load_robot("ur5")
    centre = 0.5 * (robot.tool_position(UR5_START) + robot.tool_position(UR5_GOAL))
    return Task("ur5-sphere", "ur5", UR5_START, UR5_GOAL, (cfpath.Sphere(centre, 0.10),), duration,
                description="UR5 (example-robot-data), one r = 0.10 m sphere between the start and goal tool positions")


def arm6_paper_task() -> Task:
    """The paper's arm and scene: home → goal in 10 s past one r = 0.05 m sphere."""
    home = cfpath.load_robot("arm6").home
    return Task("arm6-paper", "arm6", home, ARM6_GOAL, (ARM6_SPHERE,), 10.0,
                description="arm6 (paper Table 1), home → [1.2, 0.4, 1.9, 0, 0.5, 0] in 10 s, one r = 0.05 m sphere")


def arm6_three_task() -> Task:
    """The paper's query with a sphere, a box and a cylinder."""
    home = cfpath.load_robot("arm6").home
    return Task("arm6-three", "arm6", home, ARM6_GOAL, (ARM6_SPHERE, ARM6_BOX, ARM6_CYLINDER), 10.0,
                description="arm6, same query, sphere + 8 cm box + r = 3 cm cylinder")


#: Random spheres of the scaling scenes: centres in this box [m] (around the arm), radii 2–4 cm.
SCALING_BOX = (np.array([-0.2, -0.3, 0.0]), np.array([0.8, 0.8, 0.9]))
#: Cluttered scenes: the same kind of spheres packed into the swept volume of the arm6 query.
CLUTTER_BOX = (np.array([-0.1, -0.1, 0.0]), np.array([0.7, 0.45, 0.75]))
#: The cluttered scene of ``bench_peers`` (10 obstacles, this seed): one on which cfpath's local deformation failed
#: when the benchmark was written (see bench_planner's robustness count for how typical that is).
CLUTTER_SEED = 3


def random_obstacles(robot: cfpath.Robot, n: int, seed: int, box=SCALING_BOX) -> list:
    """The paper's three arm6 obstacles followed by seeded random spheres, ``n`` in all (nested in ``n``).

    Spheres closer than 5 cm to the arm6 query's start (home) or goal are redrawn.
    """
    rng = np.random.default_rng(seed)
    obstacles: list = [ARM6_SPHERE, ARM6_BOX, ARM6_CYLINDER]
    while len(obstacles) < n:
        sphere = cfpath.Sphere(rng.uniform(*box), rng.uniform(0.02, 0.04))
        single = cfpath.Scene([sphere])
        if min(single.distance(robot, robot.home), single.distance(robot, ARM6_GOAL)) < 0.05:
            continue
        obstacles.append(sphere)
    return obstacles[:n]


def arm6_clutter_task() -> Task:
    """The paper's query through 10 obstacles packed around its path (a scene cfpath failed on until 2026-12-13)."""
    robot = cfpath.load_robot("arm6")
    obstacles = tuple(random_obstacles(robot, 10, CLUTTER_SEED, CLUTTER_BOX))
    return Task("arm6-clutter", "arm6", robot.home, ARM6_GOAL, obstacles, 10.0,
                description=f"arm6, same query, the 3 obstacles + 7 random spheres packed around the path "
                            f"(seed {CLUTTER_SEED}; chosen because cfpath failed on it until its fallback window layouts)")


def peer_tasks() -> list[Task]:
    """The tasks of ``bench_peers``."""
    return [ur5_sphere_task(), arm6_paper_task(), arm6_three_task(), arm6_clutter_task()]
