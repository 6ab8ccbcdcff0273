"""Stage 5: :func:`plan`, the algorithm end to end (nominal, scan, encounters, layouts, certificate), and
:class:`Plan`, its result."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from .._validate import positive
from ..certify import Certificate, certify, sample_distances
from ..errors import PlanningError
from ..ik import solve_ik
from ..model.collision import DEFAULT_SELF_CLEARANCE
from ..robot import Robot
from ..scene import Scene
from ..trajectory import Bump, Trajectory, Window
from .certificate import Certifier
from .encounters import find_encounters
from .layouts import build_windows, shortfall
from .limits import check_limits
from .self_collision import check_self_clear, named_link, planning_scene, scan_seed
from .strategy import DEFAULT_STRATEGY, Strategy

__all__ = ["Plan", "plan"]

#: samples of the nominal's first scan
SCAN_SAMPLES = 65


@dataclass(frozen=True)
class Plan:
    """A planned, certified trajectory.

    Attributes:
        robot: The robot planned for.
        scene: The obstacles planned around.
        trajectory: The collision-free trajectory (callable: ``q, qd, qdd = plan.trajectory(t)``).
        nominal: The same segments without avoidance windows (the paper's "desired" path, for comparison).
        clearance: The requested minimum distance d0 [m].
        mode: ``"optimised"`` (amplitudes tuned so the minimum distance is d0) or ``"fixed"`` (user amplitude/period).
        min_clearance: Certified lower bound of the robot–obstacle distance over the whole continuous trajectory [m]
            (obstacles only).
        min_clearance_time: Time at which the sampled minimum robot–obstacle distance occurs [s].
        obstacle_clearance: Per obstacle name, the minimum sampled distance over the trajectory [m].
        planning_time: Wall time spent in :func:`plan`, certificate included [s].
        certificate: The distance certificate of the trajectory (samples used, per-obstacle bounds; obstacles only).
        self_clearance: The requested minimum distance between self-collision pairs [m] (None: not planned).
        min_self_clearance: Certified lower bound over the whole continuous trajectory of the distance between every
            pair of ``robot.self_collision_pairs`` [m] (``inf`` when not planned or without pairs).
        self_pair_clearance: Per self-collision pair ``"link_a/link_b"``, the minimum sampled distance [m].
    """

    robot: Robot
    scene: Scene
    trajectory: Trajectory
    nominal: Trajectory
    clearance: float
    mode: Literal["optimised", "fixed"]
    min_clearance: float
    min_clearance_time: float
    obstacle_clearance: dict[str, float] = field(default_factory=dict)
    planning_time: float = 0.0
    certificate: Certificate | None = None
    self_clearance: float | None = None
    min_self_clearance: float = float("inf")
    self_pair_clearance: dict[str, float] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        """Trajectory duration [s]."""
        return self.trajectory.duration

    @property
    def windows(self) -> tuple[Window, ...]:
        """The avoidance windows (obstacles served, t_s, T', amplitude vector)."""
        return self.trajectory.windows

    @property
    def start(self) -> np.ndarray:
        """Initial configuration [rad]."""
        return self.trajectory.start

    @property
    def goal(self) -> np.ndarray:
        """Final configuration [rad]."""
        return self.trajectory.goal


def plan(
    robot: Robot,
    scene: Scene,
    start,
    goal,
    duration: float,
    clearance: float,
    *,
    via=None,
    amplitude=None,
    period: float | None = None,
    bump_kind: Bump = "cosine",
    tolerance: float = 1e-3,
    certificate_tolerance: float = 2.5e-4,
    window_scale: float = 2.0,
    ik_seed: int = 0,
    strategy: Strategy = DEFAULT_STRATEGY,
    self_clearance: float | None = DEFAULT_SELF_CLEARANCE,
) -> Plan:
    """Plan a certified collision-free trajectory (paper Eq. 2–14).

    The nominal rest-to-rest quintic (through ``via`` configurations, if any) is scanned against the scene; only
    where it comes closer than ``clearance`` to an obstacle (the paper's "obstacle detected along the path") an
    avoidance window ``a · b((t − t_s)/T')`` is added, centred on the nominal's closest approach and twice as long
    (``window_scale``) as the time the nominal spends too close; overlapping encounters share one window.

    * Optimised mode (default): the amplitude vector a is chosen along the distance gradients (so any joint can
      deviate, including joints whose start and goal are equal) with minimum norm (a local optimum: sequential
      quadratic programming) such that the minimum distance to each served obstacle over the window is
      ``clearance``, within ``tolerance`` (if the iterations find no such amplitude, the closest obstacle's, the
      others staying farther): no closer (safe), no farther (least deviation, least power). If that is impossible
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
    continuous trajectory (see :mod:`cfpath.certify`), and it is at least ``clearance``. The certificate is refined
    until its bound is within ``certificate_tolerance`` of the sampled minimum, or is at least ``clearance`` and
    within ``tolerance`` of it (whichever needs fewer samples: where an optimised path runs just above the clearance,
    proving ``>= clearance`` is what matters); ``plan.obstacle_clearance`` holds the sampled minima. Where the bound
    is below the clearance (a dip between a window grid's samples), the windows are re-optimised on grids refined
    near the dips, up to three times, before the layout counts as failed.

    Args:
        robot: The robot.
        scene: The obstacles.
        start: Initial configuration ``(nq,)`` [rad].
        goal: Final configuration ``(nq,)`` [rad], or a 4×4 tool pose in the base frame solved by inverse kinematics.
        duration: Total duration T [s].
        clearance: Minimum robot–obstacle distance d0 [m].
        via: Optional via configurations ``(m, nq)`` [rad]; each segment is rest-to-rest.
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
        self_clearance: Minimum distance kept between every pair of ``robot.self_collision_pairs`` [m], certified
            like the obstacle clearance (``plan.min_self_clearance``); default 5 mm (the pairs closer than that at
            the robot's home are not in the list, see ``robot.self_collision.skipped_at_home``). ``None``: no
            self-collision check or planning (the plan is then that of the obstacles alone).

    Returns:
        The plan.

    Raises:
        PlanningError: Start, via or goal closer than ``clearance`` to an obstacle, or in self-collision
            (``constraint="self_collision"``, naming both links); obstacle unavoidable within the
            joint limits; velocity limits exceeded; IK failure; fixed-mode trajectory closer than ``clearance``.
        ValueError: Malformed arguments (shapes, non-finite numbers, non-positive duration...).
    """
    t_begin = time.perf_counter()
    duration, clearance, tolerance, certificate_tolerance, window_scale, period = _checked_arguments(
        duration, clearance, tolerance, certificate_tolerance, window_scale, period, amplitude, bump_kind)
    q_start, vias, q_goal = _end_points(robot, start, goal, via, ik_seed)
    points = np.array([q_start, *vias, q_goal])
    nominal = Trajectory.quintic(q_start, q_goal, duration) if not vias else Trajectory.through(points, duration)
    check_limits(robot, nominal, "the nominal trajectory")
    user_scene = scene
    labels = ["start", *[f"via[{k}]" for k in range(len(vias))], "goal"]
    if self_clearance is not None:
        self_clearance = positive(self_clearance, "self_clearance", "m", allow_zero=True)
        check_self_clear(robot, zip(labels, points), self_clearance)
    stages = planning_scene(robot, scene, clearance, self_clearance)
    if stages is not None:
        scene = stages  # type: ignore[assignment]  # the stages see the self columns as more columns
    checker = scene.checker(robot)
    checker.reset()  # no warm start from earlier queries: a plan is a function of its inputs
    _check_clear(checker, scene.names, zip(labels, points), clearance)
    mode: Literal["optimised", "fixed"] = "fixed" if amplitude is not None else "optimised"
    if checker.n_obstacles == 0:
        cert = certify(checker, nominal)
        return Plan(robot, user_scene, nominal, nominal, clearance, mode, cert.lower_bound, cert.t_min, {},
                    time.perf_counter() - t_begin, cert, self_clearance)

    # where the nominal comes too close: the encounters, and the band the optimised window minima must land in
    scan = sample_distances(checker, nominal, tolerance=certificate_tolerance, level=clearance,
                            min_step=duration / 4000.0, initial_samples=SCAN_SAMPLES,
                            seed=None if stages is None else scan_seed(checker, nominal, SCAN_SAMPLES, clearance))
    encounters = find_encounters(scan, clearance)
    low = clearance + certificate_tolerance + 0.1 * tolerance
    high = clearance + 0.9 * tolerance
    certifier = Certifier(robot, checker, nominal, scan, scene.names, mode, bump_kind, clearance, low, high,
                          tolerance, certificate_tolerance, strategy)

    # the layouts in turn (a layout fails if a window cannot be optimised or its certificate cannot be brought to
    # the clearance); if every one fails, once more with each window whose solver fails rescued
    layouts = list(strategy.layouts(encounters, duration, period, window_scale, mode))
    passes = (False,) if mode == "fixed" or strategy.rescue is None else (False, True)
    failure: PlanningError | None = None
    tried: dict = {}
    for rescue in passes:
        if rescue:
            strategy.note("rescue pass")
        for k, (spans, spacing) in enumerate(layouts):
            strategy.note(f"layout {k}")
            try:
                windows, problems = build_windows(robot, scene, nominal, spans, mode, amplitude, bump_kind,
                                                  clearance, low, high, scan, spacing, tried, strategy, rescue)
                traj, cert = certifier.certified(windows, problems, rescue)
            except PlanningError as exc:
                if exc.constraint != "clearance":
                    raise
                if failure is None or shortfall(exc) < shortfall(failure):
                    failure = exc  # the layout that came closest says best what is missing
                continue
            strategy.note("solved")
            check_limits(robot, traj, f"the {mode} trajectory", problems)
            min_self, per_pair = float("inf"), dict[str, float]()
            if stages is not None:
                cert, min_self, per_pair = stages.results(cert, certifier.last.get("samples"))
            per_obstacle = {name: float(cert.obstacle_sampled_min[o]) for o, name in enumerate(user_scene.names)}
            return Plan(robot, user_scene, traj, nominal, clearance, mode, cert.lower_bound, cert.t_min, per_obstacle,
                        time.perf_counter() - t_begin, cert, self_clearance, min_self, per_pair)
    assert failure is not None
    failure = named_link(failure, checker, scene.names)
    raise failure if stages is None or self_clearance is None else stages.translated(failure, self_clearance)


def _checked_arguments(duration, clearance, tolerance, certificate_tolerance, window_scale, period, amplitude,
                       bump_kind) -> tuple[float, float, float, float, float, float | None]:
    """The numbers of :func:`plan`, checked (ValueError naming the argument otherwise)."""
    duration = positive(duration, "duration", "s")
    clearance = positive(clearance, "clearance", "m", allow_zero=True)
    tolerance = positive(tolerance, "tolerance", "m")
    certificate_tolerance = positive(certificate_tolerance, "certificate_tolerance", "m")
    if certificate_tolerance >= 0.5 * tolerance:
        raise ValueError(
            f"tolerance must exceed twice certificate_tolerance: got tolerance = {tolerance} m and "
            f"certificate_tolerance = {certificate_tolerance} m (lower the latter, default 2.5e-4 m)"
        )
    window_scale = positive(window_scale, "window_scale")
    if period is not None:
        period = positive(period, "period", "s")
        if period > duration:
            raise ValueError(f"period T' = {period} s is longer than the duration {duration} s")
    if amplitude is not None:
        amp = np.asarray(amplitude, dtype=float)
        if amp.ndim > 1 or not np.isfinite(amp).all():
            raise ValueError(f"amplitude must be a finite scalar A or a vector of finite numbers [rad], got {amplitude!r}")
    if bump_kind not in ("cosine", "smooth"):
        raise ValueError(f"bump_kind must be 'cosine' or 'smooth', got {bump_kind!r}")
    return duration, clearance, tolerance, certificate_tolerance, window_scale, period


def _end_points(robot: Robot, start, goal, via, ik_seed: int) -> tuple[np.ndarray, list[np.ndarray], np.ndarray]:
    """Start, vias and goal configurations [rad], checked (a 4×4 pose goal solved by inverse kinematics)."""
    q_start = robot.check_configuration(start, "start")
    goal_arr = np.asarray(goal, dtype=float)
    if goal_arr.shape == (4, 4):
        q_goal = solve_ik(robot, goal_arr, q_start, seed=ik_seed)
    else:
        q_goal = robot.check_configuration(goal, "goal")
    vias = [] if via is None else [robot.check_configuration(v, f"via[{k}]") for k, v in enumerate(np.atleast_2d(via))]
    return q_start, vias, q_goal


def _check_clear(checker, names: tuple[str, ...], labelled, clearance: float) -> None:
    """Raise PlanningError if a labelled configuration is closer than the clearance to an obstacle."""
    for label, q in labelled:
        d = checker.distances(q)
        if d.size and d.min() < clearance:
            o = int(np.argmin(d))
            link = checker.column_closest(q, o, gradient=False).link
            raise PlanningError(
                f"{label} is {d[o]:.4g} m from obstacle {names[o]!r} (link {link!r}), closer than the clearance "
                f"{clearance:.4g} m by {clearance - d[o]:.3g} m",
                constraint="clearance",
                obstacle=names[o],
                amount=float(clearance - d[o]),
                link=link,
            )
