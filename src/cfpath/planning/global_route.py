"""A global joint-space route for what one local deformation cannot clear (issue 18): OMPL's RRT-Connect on cfpath's own
distance model, a deterministic shortcutter, then cfpath's certified trajectory through the route's via points.

* **Validity.** A configuration is valid when its distance to every obstacle (cfpath's distance model, the one the
  planner and the certificate use) is at least ``clearance + padding``; the search stays inside the joint limits (the
  state space's bounds; straight segments between configurations inside the box stay inside it).
* **Motions** and the **shortcutter**: see :mod:`cfpath.planning.route_checks`; by default every check is one Coal
  collision query per configuration over all pairs (:mod:`cfpath.planning.route_validity`).
* **Self-collision pairs** (the planner's, with ``self_clearance``) are columns like the obstacles, each advancing
  at the rate of the joints between its two links. They cost the search little per tree extension (0.77 against
  0.69 ms on the test wall) but forbid the postures the obstacle-only routes lean on (arm6 routes through
  q2 ≈ −1.03 rad, where base_link and link_2 interpenetrate by 14 mm): the remaining passages are narrow, and
  RRT-Connect needs many more extensions there (13× on the test wall, 17× on a 30-sphere clutter scene with the
  obstacles' 10 mm padding on the self pairs too). The self pairs therefore keep a padding of their own, 1 mm
  (``self_padding``): on four seeds of the test wall and four arm6 30-sphere scenes, with a budget of 8000
  extensions, 3 of the 8 searches succeed with 10 mm, 5 with 2.5 mm, 7 with 1 mm (the 30-sphere scene of seed 1:
  6071, then 1333 extensions). A shorter range or (L)BKPIECE does not help.
* **Through the route** (:func:`plan_through`, in :mod:`cfpath.planning.route_trajectory`): rest-to-rest at every via by default (the segments follow the
  route's proved straight segments: no window is needed; and less energy than moving through the vias, see
  :func:`plan_through`), or one C² trajectory through them (``stop=False``/``None``), which cuts the corners by less
  than the padding on the benchmark scenes; where the spline through the vias would leave a joint's position limit,
  that joint's via states are blended towards shape-preserving ones (:mod:`cfpath.planning.nonstop`).
* **Reproducibility.** The ompl 2.0.1 Python bindings let a Python class derive from ``StateSampler`` but offer no way
  to install one for RRT-Connect (``StateSpace.setStateSamplerAllocator`` is not bound and
  ``RealVectorStateSpace.allocDefaultStateSampler`` cannot be overridden from Python), so the samples come from
  OMPL's own generators. Each OMPL generator takes its seed from a process-wide seed sequence when it is created;
  ``ompl.util.RNG.setSeed(s)`` restarts that sequence from ``s`` even after generators exist (OMPL then logs an error
  saying sampling will not be deterministic: true of the generators that already exist, not of new ones). Every
  call therefore restarts the sequence from its seed and builds every OMPL object afresh, under a lock: the sampler
  and the nearest-neighbour structure (GNAT, whose random pivots change the tree's layout, not its exact query
  results) are then seeded from ``seed`` alone, and the same inputs and seed give bitwise the same route, in one
  process or in a fresh one (tests/test_global_route.py checks both). The search is cut after ``max_iterations``
  tree extensions (deterministic) or ``time_limit`` seconds (a safety net; a search cut by it raises). Another thread
  creating OMPL generators *during* a call would break this; OMPL users that rely on seeding OMPL once per process
  see their seed sequence restarted by each call.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass

import numpy as np

from .._validate import positive
from ..errors import InvalidArgument, PlanningError
from ..geometry.scene import Scene
from ..model import Robot
from ..model.collision import DEFAULT_SELF_CLEARANCE
from .route_checks import Validity, gravity_work, path_length, shortcut
from .route_trajectory import plan_through, route_duration
from .route_validity import MergedValidity, merged_validity
from .self_collision import planning_scene

__all__ = ["Route", "find_route", "global_route", "plan_through", "route_duration"]

#: OMPL's seed sequence is process-wide: one OMPL search at a time.
_OMPL_LOCK = threading.Lock()
#: Default extra margin of the search over the clearance [m].
DEFAULT_PADDING = 0.01
#: Default extra margin of the search over the self clearance, for the self-collision pairs [m].
DEFAULT_SELF_PADDING = 0.001
#: Default longest RRT-Connect extension [rad].
DEFAULT_STEP = 2.0


@dataclass(frozen=True)
class Route:
    """A collision-free joint-space polyline from start to goal.

    Attributes:
        waypoints: The shortcut route, start and goal included ``(k, nq)`` [rad]; every straight segment between
            consecutive waypoints keeps every obstacle at least ``clearance`` away (proved, see the module
            docstring), every waypoint at least ``clearance + padding``.
        raw_waypoints: RRT-Connect's path before shortcutting ``(m, nq)`` [rad].
        clearance: The clearance the segments keep [m].
        padding: The extra margin every waypoint keeps [m] (the requested one, or less if start or goal is closer).
        seed: The seed of the search.
        search_time: Wall time of RRT-Connect [s].
        shortcut_time: Wall time of the shortcutter [s].
        evaluations: The checker's queries in all: robot–obstacle distance evaluations (one column at one
            configuration) for ``checker == "columns"``, collision queries (one configuration at one margin level,
            every pair) for ``"merged"``.
        iterations: RRT-Connect tree extensions.
        self_padding: The extra margin every waypoint keeps between the self-collision pairs [m].
        gravity_work: Quasi-static work of the route [J] (:func:`cfpath.planning.route_checks.gravity_work`).
        chosen_seed: The seed of the search whose route this is (``seed + k`` for the k-th of ``candidates``).
        checker: The checker that proved the route (``"merged"`` or ``"columns"``, see :func:`find_route`).
    """

    waypoints: np.ndarray
    raw_waypoints: np.ndarray
    clearance: float
    padding: float
    seed: int
    search_time: float
    shortcut_time: float
    evaluations: int
    iterations: int
    self_padding: float = 0.0
    gravity_work: float = math.nan
    chosen_seed: int = 0
    checker: str = "columns"

    @property
    def length(self) -> float:
        """Euclidean joint-space length of the shortcut route [rad]."""
        return path_length(self.waypoints)

    @property
    def raw_length(self) -> float:
        """Euclidean joint-space length of RRT-Connect's path [rad]."""
        return path_length(self.raw_waypoints)


def _route_scene(robot: Robot, scene: Scene, clearance: float, self_clearance: float | None):
    """The scene the route is searched in, the planner's: the obstacles' columns and, with a ``self_clearance``, the
    self-collision pairs' columns shifted so that ``clearance`` is their threshold too
    (:func:`cfpath.planning.self_collision.planning_scene`)."""
    stages = planning_scene(robot, scene, clearance, self_clearance)
    return scene if stages is None else stages


def _ompl_seed(seed: int) -> int:
    """A valid OMPL seed (1 ≤ s < 2³¹) for any integer seed."""
    return 1 + int(seed) % (2**31 - 2)


def _search(robot: Robot, validity: Validity | MergedValidity, start: np.ndarray, goal: np.ndarray, seed: int, time_limit: float,
            max_iterations: int, step: float | None) -> tuple[np.ndarray | None, int]:
    """RRT-Connect from start to goal: the raw path ``(m, nq)`` or None, and the number of tree extensions."""
    from ompl import base as ob  # type: ignore[import-untyped]
    from ompl import geometric as og  # type: ignore[import-untyped]
    from ompl import util as ou  # type: ignore[import-untyped]

    n = robot.nq

    class MotionValidator(ob.MotionValidator):
        def checkMotion(self, s1, s2) -> bool:  # OMPL names it
            return validity.motion(np.array([s1[i] for i in range(n)]), np.array([s2[i] for i in range(n)]))

    with _OMPL_LOCK:
        level = ou.getLogLevel()
        ou.setLogLevel(ou.LOG_NONE)  # the core never prints; failures are raised below
        try:
            ou.RNG.setSeed(_ompl_seed(seed))  # restarts the seed sequence of every generator created from here on
            space = ob.RealVectorStateSpace(n)
            bounds = ob.RealVectorBounds(n)
            lower, upper = robot.sampling_bounds(start, goal)  # finite: a continuous joint's span ± π
            for i in range(n):
                bounds.setLow(i, float(lower[i]))
                bounds.setHigh(i, float(upper[i]))
            space.setBounds(bounds)
            si = ob.SpaceInformation(space)
            si.setStateValidityChecker(lambda s: validity.state(np.array([s[i] for i in range(n)])))
            validator = MotionValidator(si)
            si.setMotionValidator(validator)
            si.setup()
            pdef = ob.ProblemDefinition(si)
            s, g = space.allocState(), space.allocState()
            for i in range(n):
                s[i], g[i] = float(start[i]), float(goal[i])
            pdef.setStartAndGoalStates(s, g)
            planner = og.RRTConnect(si)
            if step is not None:
                planner.setRange(float(step))
            planner.setProblemDefinition(pdef)
            planner.setup()
            deadline = time.perf_counter() + time_limit
            iterations = [0]

            def stop() -> bool:
                iterations[0] += 1
                return iterations[0] > max_iterations or time.perf_counter() > deadline

            planner.solve(ob.PlannerTerminationCondition(stop))
            path = None
            if pdef.hasExactSolution():
                states = pdef.getSolutionPath().getStates()
                path = np.array([[st[i] for i in range(n)] for st in states])
            return path, iterations[0]
        finally:
            ou.setLogLevel(level)


def find_route(
    robot: Robot,
    scene: Scene,
    start,
    goal,
    clearance: float,
    *,
    seed: int = 0,
    padding: float = DEFAULT_PADDING,
    time_limit: float = 10.0,
    max_iterations: int = 20000,
    shortcut_rounds: int = 2,
    step: float | None = DEFAULT_STEP,
    self_clearance: float | None = DEFAULT_SELF_CLEARANCE,
    self_padding: float = DEFAULT_SELF_PADDING,
    candidates: int = 1,
    checker: str = "merged",
) -> Route:
    """Search a collision-free joint-space route with OMPL's RRT-Connect, then shortcut it deterministically.

    Args:
        robot: The robot.
        scene: The obstacles.
        start: Initial configuration ``(nq,)`` [rad].
        goal: Final configuration ``(nq,)`` [rad].
        clearance: Distance every segment keeps from every obstacle [m] (the plan's d0).
        seed: Seed of the search: the same inputs and seed give the same route.
        padding: Extra distance every waypoint keeps [m]: it makes rest-free trajectories near the route (which cut
            its corners) likely to keep the clearance, and bounds the motion checks' smallest step (padding / L).
            Lowered to 90 % of the margin of start or goal if either is closer than ``clearance + padding``.
        time_limit: Wall-time safety net of the search [s]: a search cut by it raises (on a slower machine it could
            then fail where a faster one succeeds; ``max_iterations`` is the deterministic budget).
        max_iterations: Budget of RRT-Connect tree extensions.
        shortcut_rounds: Rounds of the shortcutter (pull, split, greedy). Two by default: on 10 fresh arm6 and 8 UR5
            clutter-30/shelf/wall scenes a third round shortened the routes by 3–4 % more but left their gravity work
            within 1 % and cost 30–40 % more shortcut time.
        self_clearance: Distance every route configuration and segment keeps between the robot's self-collision
            pairs [m] (the planner's default 5 mm; None: obstacles only).
        self_padding: The self pairs' padding [m] (lowered like ``padding``): the pairs move slowly against each
            other, and a smaller margin leaves the search wider passages (see the module docstring).
        step: RRT-Connect's range, the longest tree extension [rad] (Euclidean); None: OMPL's default, a fifth of
            the joint-limit box's diagonal (2.2 rad for arm6, 6 rad for the UR5's ±2π joints: its routes then wander
            and come out twice as long).
        candidates: How many searches (seeds ``seed``, ``seed + 1``, ...) to shortcut and compare: the route of
            least quasi-static work (:func:`cfpath.planning.route_checks.gravity_work`, a proxy of the energy of a
            slow motion; ties: the first) is returned. Each search has the full budget; a search cut by the time
            limit ends the comparison. Deterministic for a fixed seed.
        checker: ``"merged"`` (default): every check is one Coal collision query per configuration over every pair
            (:mod:`cfpath.planning.route_validity`; falls back to the per-column checker where a column is not a
            static pair column, e.g. a moving obstacle); ``"columns"``: one distance query per column and
            configuration (:class:`cfpath.planning.route_checks.Validity`). Both prove the same clearance.

    Returns:
        The route.

    Raises:
        PlanningError: Start or goal closer than ``clearance`` to an obstacle (``constraint="clearance"``), or no
            route within the budget (``constraint="clearance"``, ``amount=None``).
        ValueError: Malformed arguments.
    """
    clearance = positive(clearance, "clearance", "m", allow_zero=True)
    padding = positive(padding, "padding", "m")
    time_limit = positive(time_limit, "time_limit", "s")
    if int(max_iterations) < 1:
        raise InvalidArgument(f"max_iterations must be a positive integer, got {max_iterations!r}")
    q_start = robot.check_configuration(start, "start")
    q_goal = robot.check_configuration(goal, "goal")
    route_scene = _route_scene(robot, scene, clearance, self_clearance)
    model = route_scene.checker(robot)
    names = route_scene.names
    n_scene = len(scene)
    margins = np.full(len(names), math.inf)
    for label, q in (("start", q_start), ("goal", q_goal)):
        d = np.asarray(model.distances(q), dtype=float)
        if d.size == 0:
            continue
        o = int(np.argmin(d))
        if d[o] <= clearance:
            raise PlanningError(
                f"{label} is {d[o]:.4g} m from obstacle {names[o]!r}, not farther than the clearance {clearance:.4g} m "
                f"(by {clearance - d[o]:.3g} m): no route can start there",
                constraint="clearance", obstacle=names[o], amount=float(clearance - d[o]),
            )
        margins = np.minimum(margins, d - clearance)
    # the obstacles' padding, and the self pairs' (a self column's margin is over the self clearance)
    padding = min(padding, 0.9 * float(margins[:n_scene].min(initial=math.inf)))
    self_padding = min(positive(self_padding, "self_padding", "m"), 0.9 * float(margins[n_scene:].min(initial=math.inf)))
    paddings = np.where(np.arange(len(names)) < n_scene, padding, self_padding)
    validity: Validity | MergedValidity | None = None
    if checker == "merged":
        validity = merged_validity(model, clearance, paddings, getattr(route_scene, "scale", None),
                                   getattr(route_scene, "offset", None))
    elif checker != "columns":
        raise InvalidArgument(f"checker must be 'merged' or 'columns', got {checker!r}")
    if validity is None:  # per column (a moving obstacle or another column kind), or asked for
        validity = Validity(model, clearance, paddings)

    t0 = time.perf_counter()
    if int(candidates) < 1:
        raise InvalidArgument(f"candidates must be a positive integer, got {candidates!r}")
    search_time = shortcut_time = 0.0
    iterations = 0
    best: tuple[float, np.ndarray, np.ndarray, int] | None = None  # (work, waypoints, raw, seed)
    if validity.motion(q_start, q_goal):
        raw = np.array([q_start, q_goal])
        best = (gravity_work(robot, raw), raw.copy(), raw, int(seed))
        search_time = time.perf_counter() - t0
    else:
        for k in range(int(candidates)):
            t1 = time.perf_counter()
            found, n_ext = _search(robot, validity, q_start, q_goal, int(seed) + k, time_limit, int(max_iterations),
                                   None if step is None else positive(step, "step", "rad"))
            t2 = time.perf_counter()
            search_time += t2 - t1
            iterations += n_ext
            if found is None:
                if n_ext <= max_iterations:  # cut by the time limit: the next searches would be too
                    break
                continue
            found[0], found[-1] = q_start, q_goal  # exactly the caller's configurations
            waypoints = shortcut(found, validity.motion, shortcut_rounds)
            work = gravity_work(robot, waypoints)
            shortcut_time += time.perf_counter() - t2
            if best is None or work < best[0]:
                best = (work, waypoints, found, int(seed) + k)
    if best is None:
        elapsed = time.perf_counter() - t0
        cut = "the time limit" if iterations <= max_iterations * int(candidates) else "the iteration budget"
        raise PlanningError(
            f"RRT-Connect found no route from start to goal keeping {clearance + padding:.4g} m (clearance "
            f"{clearance:.4g} m + padding {padding:.4g} m) from every obstacle within {cut} ({iterations} tree "
            f"extensions, {elapsed:.3g} s; time_limit = {time_limit:g} s, max_iterations = {max_iterations}); "
            f"try another seed, a larger budget or a smaller padding",
            constraint="clearance",
        )
    work, waypoints, raw, chosen = best
    waypoints.setflags(write=False)
    raw.setflags(write=False)
    return Route(waypoints, raw, clearance, padding, int(seed), search_time, shortcut_time, validity.evaluations,
                 iterations, self_padding if n_scene < len(names) else 0.0, work, chosen,
                 "merged" if isinstance(validity, MergedValidity) else "columns")


def global_route(robot: Robot, scene: Scene, start, goal, clearance: float, *, seed: int = 0,
                 padding: float = DEFAULT_PADDING, time_limit: float = 10.0, max_iterations: int = 20000) -> np.ndarray:
    """The via waypoints of :func:`find_route`, start and goal included ``(k, nq)`` [rad] (same arguments)."""
    return find_route(robot, scene, start, goal, clearance, seed=seed, padding=padding, time_limit=time_limit,
                      max_iterations=max_iterations).waypoints
