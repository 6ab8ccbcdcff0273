"""Stage 5: :func:`plan`, the algorithm end to end (nominal, scan, encounters, layouts, certificate); its result
:class:`~cfpath.planning.result.Plan`, its argument checks (:mod:`~cfpath.planning.arguments`) and its global and
timed branches (:mod:`~cfpath.planning.branches`) have modules of their own."""

from __future__ import annotations

import time
from typing import Literal

import numpy as np

from .._validate import finite_time, positive
from ..errors import InvalidArgument, PlanningError
from ..geometry.scene import Scene
from ..model import Robot
from ..model.collision import DEFAULT_SELF_CLEARANCE
from ..trajectory import Bump, Trajectory
from .arguments import check_clear, check_types, checked_arguments, end_points
from .arguments import start_state as moving_start
from .branches import global_plan, searched_duration
from .certificate import Certifier
from .certify import DistanceSamples, certify, sample_distances
from .encounters import find_encounters
from .layouts import build_windows, shortfall
from .limits import check_limits
from .nonstop import nonstop_through
from .result import Plan
from .self_collision import check_self_clear, end_distances, named_link, planning_scene, scan_seed
from .solver import SolverBudget
from .strategy import DEFAULT_STRATEGY, Strategy

__all__ = ["Plan", "plan"]

#: samples of the nominal's first scan
SCAN_SAMPLES = 65
#: with a fallback: the window solver's budget over the local pass [grid queries] (see :class:`SolverBudget`).
#: Measured (issue 18): the local solves of the random scenes (seeds 0-199 and 1000-1199, 3 robots, 1190 with a
#: fallback) spent at most 22,921 (p99 ~9,000); the bench_global clutter/shelf scenes whose local pass fails
#: (arm6 and UR5, seeds 0-7: 25 of 64) spent 6,000-37,600, so the budget cuts 10 % of their time, and sends 2 local
#: solves there (28,800 and 27,500) to the global route
LOCAL_BUDGET = 25_000


def plan(
    robot: Robot,
    scene: Scene,
    start,
    goal,
    duration: float | Literal["min-time", "min-energy"],
    clearance: float,
    *,
    via=None,
    stop: bool = True,
    max_duration: float | None = None,
    effort_margin: float = 0.0,
    amplitude=None,
    period: float | None = None,
    bump_kind: Bump = "cosine",
    tolerance: float = 1e-3,
    certificate_tolerance: float = 2.5e-4,
    window_scale: float = 2.0,
    ik_seed: int = 0,
    strategy: Strategy = DEFAULT_STRATEGY,
    fallback: Literal["ompl"] | None = None,
    seed: int = 0,
    self_clearance: float | None = DEFAULT_SELF_CLEARANCE,
    start_state=None,
    t0: float = 0.0,
) -> Plan:
    """Plan a certified collision-free trajectory (paper Eq. 2–14).

    The nominal rest-to-rest quintic (through ``via`` configurations, if any) is scanned against the scene; only
    where it comes closer than ``clearance`` to an obstacle (the paper's "obstacle detected along the path") an
    avoidance window ``a · b((t − t_s)/T')`` is added, centred on the nominal's closest approach and twice as long
    (``window_scale``) as the time the nominal spends too close; overlapping encounters share one window.

    * Optimised mode (default): the amplitude vector a is chosen along the distance gradients (so any joint can
      deviate, including joints whose start and goal are equal) with minimum norm (a local optimum: sequential
      quadratic programming) such that the minimum distance to the served obstacles over the window is
      ``clearance``, within ``tolerance`` (each served obstacle at least that far; those that do not hold the
      amplitude farther): no closer (safe), no farther (least deviation, least power). If that is impossible
      within the joint limits, the windows are retried as one window over all the encounters, then over the whole
      trajectory (without a user ``period`` only). A
      layout fails when a window's optimisation fails or when its certificate stays below the clearance (see
      below). If every layout fails, they are tried once more with each window whose SQP fails rescued by sampling
      (also in the re-optimisations after a failed certificate): the smallest of 128 pseudo-random amplitude
      vectors in the limit box (fixed seed) that clears every obstacle and can be scaled into the band, then
      shrunk by minimum-norm steps while they keep it there (not necessarily a local minimum-norm amplitude; the
      sampling makes a failed plan take several times longer). The error reports the layout that came closest.
    * Fixed mode (``amplitude`` given; the paper's first round): a scalar ``A`` gives the paper's literal
      ``a = A (θ_f − θ_i)`` of the segment the window lies in, a vector is used as is; ``period`` sets T'.

    The result is certified: ``plan.min_clearance`` is a guaranteed lower bound of the distance over the whole
    continuous trajectory (see :mod:`cfpath.planning.certify`), and it is at least ``clearance``. The certificate is
    refined until its bound is within ``certificate_tolerance`` of the sampled minimum, or is at least ``clearance`` and
    within ``tolerance`` of it (whichever needs fewer samples: where an optimised path runs just above the clearance,
    proving ``>= clearance`` is what matters); ``plan.obstacle_clearance`` holds the sampled minima. Where the bound is
    below the clearance (a dip between a window grid's samples), the windows are re-optimised on grids refined near the
    dips, up to three times (stopping as soon as one leaves every amplitude as it was), before the layout counts as
    failed.

    Args:
        robot: The robot.
        scene: The obstacles.
        start: Initial configuration ``(nq,)`` [rad].
        goal: Final configuration ``(nq,)`` [rad], a 4×4 tool pose in the base frame, or a :class:`cfpath.ToolGoal`
            (a position with or without an orientation), solved by inverse kinematics.
        duration: Total duration T [s]; or ``"min-time"``, the shortest duration within the velocity,
            acceleration, jerk and effort limits, or ``"min-energy"``, the least-energy duration up to
            ``max_duration`` (both: planned once at a reference duration, then scaled uniformly; the certificate
            carries over for still obstacles and is computed anew with moving ones; not from a moving
            ``start_state``; see :mod:`cfpath.planning.duration`; ``plan.limiting`` says what set it).
        clearance: Minimum robot–obstacle distance d0 [m].
        via: Optional via configurations ``(m, nq)`` [rad].
        stop: With ``via``: rest at every via (rest-to-rest segments, the paper's form; the default, so plans
            through vias are unchanged), or ``False``: one C² trajectory that keeps moving through the vias
            (:meth:`Trajectory.through` with ``stop=False``; a joint whose spline would leave its position limits
            gets via states blended towards shape-preserving ones, :mod:`cfpath.planning.nonstop`); windows may lie
            on any segment.
        max_duration: The deadline of ``duration="min-energy"`` [s] (required there); with ``"min-time"`` a
            PlanningError if the shortest duration is longer.
        effort_margin: Fraction of the effort limits kept free by ``"min-time"``/``"min-energy"``, in [0, 1).
        amplitude: Fixed mode: scalar A (paper's literal form) or amplitude vector ``(nq,)`` [rad].
        period: Window period T' [s]; default from the encounter's length.
        bump_kind: ``"cosine"`` (Eq. 12) or ``"smooth"`` (C², see :mod:`cfpath.trajectory`).
        tolerance: Optimised mode: the window minimum lands in ``[clearance, clearance + tolerance]`` [m].
        certificate_tolerance: Certificate tightness [m] (see above); optimised windows keep their sampled minimum
            this far above ``clearance`` so that the certificate can prove it between samples.
        window_scale: Window length over the encounter's length.
        ik_seed: Seed of the inverse kinematics restarts (pose goals).
        strategy: The window solver, rescue and layouts (:class:`~cfpath.planning.strategy.Strategy`; cfpath's
            own by default).
        fallback: ``"ompl"``: where the local method cannot clear an obstacle (optimised mode), search a global route
            with OMPL's RRT-Connect on the same distance model (:mod:`cfpath.planning.global_route`: seeded,
            deterministic, padded by 1 cm) through every via, then plan and certify the trajectory through the
            route's via points at the same ``duration`` (resting at each, or moving through them where only that
            fits the velocity limits; a route too long for both raises ``velocity_limit`` saying the duration it
            needs, after the local rescue pass for a query without vias). The local method then gets one pass over its layouts, without the
            sampling rescue pass, and its window solver a budget of ``LOCAL_BUDGET`` grid queries (counted, not
            timed: see :class:`~cfpath.planning.solver.SolverBudget`). ``None`` (default): the rescue pass, then raise. Not with moving obstacles (the
            route is searched in a still scene) nor from a moving ``start_state`` (the route's trajectory starts at
            rest): the local failure is raised.
        seed: Seed of the global route's search (same inputs and seed, same plan).
        self_clearance: Minimum distance kept between every pair of ``robot.self_collision_pairs`` [m], certified
            like the obstacle clearance (``plan.min_self_clearance``); default 5 mm (the pairs closer than that at
            the robot's home are not in the list, see ``robot.self_collision.skipped_at_home``). ``None``: no
            self-collision check or planning (the plan is then that of the obstacles alone).
        start_state: Plan from a moving state ``(q, qd, qdd)``, each ``(nq,)`` [rad, rad/s, rad/s²]: the nominal is
            the quintic from that state to rest at the goal (``start`` may then be None; if given it must equal
            ``q``; no ``via``). Windows are laid as from rest; with ``bump_kind="smooth"`` the plan continues the
            state without a jump in acceleration (see :func:`cfpath.splice`).
        t0: The time of the start on the moving obstacles' clock [s]: the plan's time t is ``t0 + t`` there
            (``plan.scene`` is the scene on the plan's clock). Static scenes ignore it.

    Returns:
        The plan.

    Raises:
        PlanningError: Start, via or goal closer than ``clearance`` to an obstacle, or in self-collision
            (``constraint="self_collision"``, naming both links); obstacle unavoidable within the joint limits;
            velocity, acceleration or jerk limits exceeded (``constraint="velocity_limit"``, ``"acceleration_limit"``,
            ``"jerk_limit"``); IK failure; fixed-mode trajectory closer than ``clearance``; ``"min-time"`` longer than
            ``max_duration``.
        ValueError: Malformed arguments (shapes, non-finite numbers, non-positive duration...).
    """
    t_begin = time.perf_counter()
    check_types(robot, scene)
    if isinstance(duration, str):
        if start_state is not None:
            raise InvalidArgument(f"duration={duration!r} scales a trajectory that starts and ends at rest; from a "
                                  "moving start_state give the duration in seconds", argument="start_state")
        t0 = finite_time(t0, "t0")
        if t0 != 0.0:
            scene = scene.shifted(t0)  # the candidate plans and the re-certification see the obstacles from t0 on
        return searched_duration(
            plan, robot, scene, start, goal, duration, clearance, max_duration, effort_margin, t_begin,
            {"via": via, "stop": stop, "amplitude": amplitude, "period": period, "bump_kind": bump_kind,
             "tolerance": tolerance, "certificate_tolerance": certificate_tolerance, "window_scale": window_scale,
             "ik_seed": ik_seed, "strategy": strategy, "fallback": fallback, "seed": seed,
             "self_clearance": self_clearance})
    if max_duration is not None or effort_margin:
        raise InvalidArgument("max_duration and effort_margin apply to duration=\"min-time\" or \"min-energy\" only, "
                         f"not to a given duration of {duration!r} s")
    duration, clearance, tolerance, certificate_tolerance, window_scale, period = checked_arguments(
        duration, clearance, tolerance, certificate_tolerance, window_scale, period, amplitude, bump_kind)
    points, nominal = _nominal(robot, start, goal, duration, via, stop, start_state, ik_seed)
    check_limits(robot, nominal, "the nominal trajectory", jerk=len(scene) == 0)  # windows may make it unbounded
    t0 = finite_time(t0, "t0")
    if t0 != 0.0:
        scene = scene.shifted(t0)
    user_scene = scene
    labels = ["start", *[f"via[{k}]" for k in range(len(points) - 2)], "goal"]
    if self_clearance is not None:
        self_clearance = positive(self_clearance, "self_clearance", "m", allow_zero=True)
    stages = planning_scene(robot, scene, clearance, self_clearance)
    if stages is not None:
        scene = stages  # type: ignore[assignment]  # the stages see the self columns as more columns
    checker = scene.checker(robot)
    checker.reset()  # no warm start from earlier queries: a plan is a function of its inputs
    ends = end_distances(checker, points, nominal.times)
    if self_clearance is not None:
        check_self_clear(robot, zip(labels, points), self_clearance, stages, ends)
    check_clear(checker, scene.names, zip(labels, points), clearance, ends)
    mode: Literal["optimised", "fixed"] = "fixed" if amplitude is not None else "optimised"
    if checker.n_obstacles == 0:
        cert = certify(checker, nominal)
        return Plan(robot, user_scene, nominal, nominal, clearance, mode, cert.lower_bound, cert.t_min, {},
                    time.perf_counter() - t_begin, cert, self_clearance=self_clearance)

    # where the nominal comes too close: the encounters, and the band the optimised window minima must land in
    scan = sample_distances(checker, nominal, tolerance=certificate_tolerance, level=clearance,
                            min_step=duration / 4000.0, initial_samples=SCAN_SAMPLES,
                            seed=None if stages is None and not strategy.lazy_scan else scan_seed(
                                checker, nominal, SCAN_SAMPLES, clearance, (ends[0], ends[-1]),
                                lazy_obstacles=strategy.lazy_scan))
    encounters = find_encounters(scan, clearance)
    low = clearance + certificate_tolerance + 0.1 * tolerance
    high = clearance + 0.9 * tolerance
    certifier = Certifier(robot, checker, nominal, scan, scene.names, mode, bump_kind, clearance, low, high,
                          tolerance, certificate_tolerance, strategy)

    # the layouts in turn (a layout fails if a window cannot be optimised or its certificate cannot be brought to
    # the clearance); if every one fails, once more with each window whose solver fails rescued
    layouts = list(strategy.layouts(encounters, duration, period, window_scale, mode))
    # (with a fallback the local method gets one pass, and its window solver a budget of LOCAL_BUDGET grid queries:
    # where no layout clears within them, the global route is the cheaper way on; a budget of work, not of time,
    # so the plan stays a function of its inputs)
    # (not from a moving start_state: the route's trajectory starts at rest)
    early_exit = (fallback is not None and not getattr(checker, "timed", False) and mode == "optimised"
                  and start_state is None)
    passes = (False,) if mode == "fixed" or strategy.rescue is None or early_exit else (False, True)
    budget = SolverBudget(LOCAL_BUDGET) if early_exit else None
    failure: PlanningError | None = None
    tried: dict = {}
    for rescue in passes:
        if rescue:
            strategy.note("rescue pass")
        for k, (spans, spacing) in enumerate(layouts):
            strategy.note(f"layout {k}")
            try:
                windows, problems = build_windows(robot, scene, nominal, spans, mode, amplitude, bump_kind, clearance,
                                                  low, high, scan, spacing, tried, strategy, rescue, budget)
                traj, cert = certifier.certified(windows, problems, rescue)
            except PlanningError as exc:
                if exc.constraint != "clearance":
                    raise
                if failure is None or shortfall(exc) < shortfall(failure):
                    failure = exc  # the layout that came closest says best what is missing
                continue
            strategy.note("solved")
            check_limits(robot, traj, f"the {mode} trajectory", problems)
            return _result(robot, user_scene, traj, nominal, clearance, mode, cert, stages,
                           certifier.last.get("samples"), self_clearance, t_begin)
    assert failure is not None
    failure = named_link(failure, checker, scene.names)
    if stages is not None and self_clearance is not None:
        failure = stages.translated(failure, self_clearance)
    if not early_exit:  # no fallback, fixed mode, or moving obstacles (the route is searched in a still scene)
        raise failure
    assert fallback is not None  # (early_exit)
    return global_plan(robot, user_scene, points, duration, clearance, seed, failure, t_begin, fallback,
                   bump_kind=bump_kind, tolerance=tolerance, certificate_tolerance=certificate_tolerance,
                   window_scale=window_scale, strategy=strategy, self_clearance=self_clearance)


def _nominal(robot: Robot, start, goal, duration: float, via, stop: bool, start_state,
             ik_seed: int) -> tuple[np.ndarray, Trajectory]:
    """The points (start, vias, goal) ``(k, nq)`` [rad] and the nominal trajectory through them (paper Eq. 2–10):
    one quintic, or segments through the vias; from a moving ``start_state`` its velocity and acceleration."""
    if start_state is not None:
        start, velocity, acceleration = moving_start(robot, start, start_state, via)
    q_start, vias, q_goal = end_points(robot, start, goal, via, ik_seed)
    points = np.array([q_start, *vias, q_goal])
    if start_state is not None:
        rest = np.zeros_like(q_start)
        return points, Trajectory(points, np.array([0.0, duration]), (), np.array([velocity, rest]),
                                  np.array([acceleration, rest]))
    if vias:
        if not stop:  # the spline's via states, blended where a joint would leave its limits
            return points, nonstop_through(robot, points, duration)
        return points, Trajectory.through(points, duration)
    return points, Trajectory.quintic(q_start, q_goal, duration)


def _result(robot: Robot, scene: Scene, traj: Trajectory, nominal: Trajectory, clearance: float, mode, cert,
            stages, samples, self_clearance: float | None, t_begin: float) -> Plan:
    """The :class:`Plan` of a certified trajectory: obstacle numbers per name of the user's ``scene``, the self
    pairs' (with the stages' self columns) split off the certificate."""
    min_self, per_pair = float("inf"), dict[str, float]()
    if stages is not None:
        cert, min_self, per_pair = stages.results(cert, samples)
    per_obstacle = {name: float(cert.obstacle_sampled_min[o]) for o, name in enumerate(scene.names)}
    n = len(scene)  # (the obstacle columns come first)
    kept = None if samples is None else DistanceSamples(
        samples.t, samples.distances[:, :n], samples.speed_bound, samples.exact[:, :n],
        None if samples.column_speed is None else samples.column_speed[:, :n])
    return Plan(robot, scene, traj, nominal, clearance, mode, cert.lower_bound, cert.t_min, per_obstacle,
                time.perf_counter() - t_begin, cert, self_clearance=self_clearance, min_self_clearance=min_self,
                self_pair_clearance=per_pair, certificate_samples=kept)
