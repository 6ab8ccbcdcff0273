"""The planning tasks shared by the benchmarks (issue 6): one query each, the same for every planner."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

import cfpath
from cfpath.model.collision import DEFAULT_SELF_CLEARANCE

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


# -- random scenes (issue 13: the headline benchmark, and the planner's fuzz test) ---------------------------------

#: Robots of the random scenes, with the index that keys their seeds' streams.
RANDOM_ROBOTS = ("arm6", "ur5", "panda")
#: Required distance d0 of the random scenes [m].
RANDOM_CLEARANCE = 0.03
#: Duration of every random scene's plan [s].
RANDOM_DURATION = 8.0
#: The seeds of the headline benchmark.
RANDOM_SEEDS = tuple(range(200))
#: Self clearance of the random scenes' plans [m] (``cfpath.plan``'s default).
RANDOM_SELF_CLEARANCE = DEFAULT_SELF_CLEARANCE
#: How much farther than required the start and goal must be from every obstacle and self-collision pair [m].
RANDOM_MARGIN = 0.01


@dataclass(frozen=True)
class RandomScene:
    """One random planning query of :func:`random_scene`.

    Attributes:
        robot: Robot name (:func:`cfpath.load_robot`).
        seed: Its seed.
        start: Start configuration ``(nq,)`` [rad].
        goal: Goal configuration ``(nq,)`` [rad].
        obstacles: 1–3 obstacles on the straight joint path.
        duration: T [s].
        clearance: d0 [m].
        draws: How many draws were made until the start and goal cleared the scene by d0 + 1 cm and the
            self-collision pairs by 5 mm + 1 cm (1 = first).
    """

    robot: str
    seed: int
    start: np.ndarray
    goal: np.ndarray
    obstacles: tuple
    duration: float = RANDOM_DURATION
    clearance: float = RANDOM_CLEARANCE
    draws: int = 1

    def scene(self) -> cfpath.Scene:
        """A fresh Scene of the obstacles."""
        return cfpath.Scene(self.obstacles)


def _random_fractions(rng: np.random.Generator, n: int) -> list[float]:
    """``n`` path fractions uniform in [0.25, 0.75], pairwise at least 0.12 apart (rejection)."""
    while True:
        f = sorted(rng.uniform(0.25, 0.75, size=n).tolist())
        if all(b - a >= 0.12 for a, b in itertools.pairwise(f)):
            return f


def _random_obstacle(rng: np.random.Generator, centre: np.ndarray):
    """A sphere (r 2–5 cm), box (sides 3–8 cm) or cylinder (r 1.5–4 cm, length 5–12 cm), equally likely, centred
    at ``centre`` [m]; boxes and cylinders get a uniform random roll-pitch-yaw."""
    kind = int(rng.integers(3))
    if kind == 0:
        return cfpath.Sphere(centre, float(rng.uniform(0.02, 0.05)))
    rpy = rng.uniform(-math.pi, math.pi, size=3)
    if kind == 1:
        return cfpath.Box(centre, rng.uniform(0.03, 0.08, size=3), rpy=rpy)
    return cfpath.Cylinder(centre, float(rng.uniform(0.015, 0.04)), float(rng.uniform(0.05, 0.12)), rpy=rpy)


def random_scene(robot: cfpath.Robot | str, seed: int) -> RandomScene:
    """The random scene ``seed`` of ``robot`` (the generator of issue 13).

    * Start and goal uniform in the middle 80 % of each joint's range (clipped to ±π), redrawn until the largest
      joint move is >= 0.6 rad and the nominal quintic's peak speed (15/8 · |Δq| / T) is <= 0.8 × the velocity
      limit at T = 8 s.
    * 1–3 obstacles (uniform count), each a sphere (r 2–5 cm), box (sides 3–8 cm) or cylinder (r 1.5–4 cm,
      length 5–12 cm), centred on the tool position at fractions 0.25–0.75 (>= 0.12 apart) of the straight
      joint-space path, plus a N(0, 1.5 cm) offset per axis.
    * d0 = 0.03 m; the whole draw (start, goal, obstacles) is repeated while the start or goal is closer than
      d0 + 1 cm to an obstacle (any robot geometry, the world-fixed base included: see :func:`_clear`) or than the
      self clearance (5 mm) + 1 cm between a pair of ``robot.self_collision_pairs`` (a plan would refuse it).

    The stream is ``numpy.random.default_rng([robot index in RANDOM_ROBOTS, seed])``: deterministic per robot
    and seed, independent across robots.
    """
    robot = cfpath.load_robot(robot) if isinstance(robot, str) else robot
    name = str(robot.name)
    index = RANDOM_ROBOTS.index(name) if name in RANDOM_ROBOTS else len(RANDOM_ROBOTS)
    rng = np.random.default_rng([index, seed])
    lo, hi = np.maximum(robot.lower, -math.pi), np.minimum(robot.upper, math.pi)
    lo, hi = lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo)
    speed_cap = 0.8 * robot.velocity_limit * RANDOM_DURATION / 1.875  # largest |Δq_j| at T = 8 s
    draws = 0
    while True:
        draws += 1
        start, goal = rng.uniform(lo, hi), rng.uniform(lo, hi)
        move = np.abs(goal - start)
        if move.max() < 0.6 or np.any(move > speed_cap):
            continue
        n = int(rng.integers(1, 4))
        obstacles = []
        for _k, f in enumerate(_random_fractions(rng, n)):
            centre = robot.tool_position(start + f * (goal - start)) + rng.normal(0.0, 0.015, size=3)
            obstacles.append(_random_obstacle(rng, centre))
        if not _clear(robot, obstacles, (start, goal)):
            continue
        return RandomScene(name, seed, start, goal, tuple(obstacles), draws=draws)


def _clear(robot: cfpath.Robot, obstacles: list, configurations) -> bool:
    """Whether every configuration clears every obstacle by d0 + :data:`RANDOM_MARGIN` and every self-collision
    pair by the self clearance + :data:`RANDOM_MARGIN`.

    The obstacle distances are over *every* robot geometry, the world-fixed base included: cfpath's cell rule
    (:mod:`cfpath.geometry.cell`) would silently drop an obstacle resting on the base from the plan, so such a draw
    is redrawn here instead, and every pair a plan of these scenes is checked against is a pair measured here.
    """
    model = cfpath.DistanceModel(robot, obstacles)  # no cell rule: all pairs
    for q in configurations:
        if model.distances(q).min() < RANDOM_CLEARANCE + RANDOM_MARGIN:
            return False
        if robot.self_collision_pairs and robot.self_distances(q).min() < RANDOM_SELF_CLEARANCE + RANDOM_MARGIN:
            return False
    return True
