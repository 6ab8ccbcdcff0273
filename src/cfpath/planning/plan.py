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
from ..robot import Robot
from ..scene import Scene
from ..trajectory import Bump, Trajectory, Window
from .certificate import Certifier
from .encounters import find_encounters
from .layouts import build_windows, shortfall
from .limits import check_limits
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
        min_clearance: Certified lower bound of the robot–obstacle distance over the whole continuous trajectory [m].
        min_clearance_time: Time at which the sampled minimum distance occurs [s].
        obstacle_clearance: Per obstacle name, the minimum sampled distance over the trajectory [m].
        planning_time: Wall time spent in :func:`plan`, certificate included [s].
        certificate: The distance certificate of the trajectory (samples used, per-obstacle bounds).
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
        start_state: Plan from a moving state ``(q, qd, qdd)``, each ``(nq,)`` [rad, rad/s, rad/s²]: the nominal is
            the quintic from that state to rest at the goal (``start`` may then be None; if given it must equal
            ``q``; no ``via``). Windows are laid as from rest; with ``bump_kind="smooth"`` the plan continues the
            state without a jump in acceleration (see :func:`cfpath.splice`).
        t0: The time of the start on the moving obstacles' clock [s]: the plan's time t is ``t0 + t`` there
            (``plan.scene`` is the scene on the plan's clock). Static scenes ignore it.

    Returns:
        The plan.

    Raises:
        PlanningError: Start, via or goal closer than ``clearance`` to an obstacle; obstacle unavoidable within the
            joint limits; velocity limits exceeded; IK failure; fixed-mode trajectory closer than ``clearance``.
        ValueError: Malformed arguments (shapes, non-finite numbers, non-positive duration...).
    """
    t_begin = time.perf_counter()
    duration, clearance, tolerance, certificate_tolerance, window_scale, period = _checked_arguments(
        duration, clearance, tolerance, certificate_tolerance, window_scale, period, amplitude, bump_kind)
    if start_state is not None:
        start, velocity, acceleration = _start_state(robot, start, start_state, via)
    q_start, vias, q_goal = _end_points(robot, start, goal, via, ik_seed)
    points = np.array([q_start, *vias, q_goal])
    if start_state is not None:
        rest = np.zeros_like(q_start)
        nominal = Trajectory(points, np.array([0.0, duration]), (), np.array([velocity, rest]),
                             np.array([acceleration, rest]))
    else:
        nominal = Trajectory.quintic(q_start, q_goal, duration) if not vias else Trajectory.through(points, duration)
    check_limits(robot, nominal, "the nominal trajectory")
    t0 = float(t0)
    if not np.isfinite(t0):
        raise ValueError(f"t0 must be a finite time [s], got {t0!r}")
    if t0 != 0.0:
        scene = scene.shifted(t0)
    checker = scene.checker(robot)
    checker.reset()  # no warm start from earlier queries: a plan is a function of its inputs
    labels = ["start", *[f"via[{k}]" for k in range(len(vias))], "goal"]
    _check_clear(checker, scene.names, zip(labels, points), clearance, nominal.times)
    mode: Literal["optimised", "fixed"] = "fixed" if amplitude is not None else "optimised"
    if len(scene) == 0:
        cert = certify(checker, nominal)
        return Plan(robot, scene, nominal, nominal, clearance, mode, cert.lower_bound, cert.t_min, {},
                    time.perf_counter() - t_begin, cert)

    # where the nominal comes too close: the encounters, and the band the optimised window minima must land in
    scan = sample_distances(checker, nominal, tolerance=certificate_tolerance, level=clearance,
                            min_step=duration / 4000.0, initial_samples=SCAN_SAMPLES)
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
            per_obstacle = {name: float(cert.obstacle_sampled_min[o]) for o, name in enumerate(scene.names)}
            return Plan(robot, scene, traj, nominal, clearance, mode, cert.lower_bound, cert.t_min, per_obstacle,
                        time.perf_counter() - t_begin, cert)
    assert failure is not None
    raise failure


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


def _start_state(robot: Robot, start, start_state, via) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The start configuration, velocity and acceleration of ``start_state``, checked."""
    try:
        q, qd, qdd = start_state
    except (TypeError, ValueError):
        raise ValueError("start_state must be a tuple (q, qd, qdd) of three (nq,) arrays") from None
    if via is not None:
        raise ValueError("via is not supported with start_state (the nominal is one segment from the state)")
    q = robot.check_configuration(q, "start_state[0]")
    arrays = []
    for k, (value, unit) in enumerate(((qd, "rad/s"), (qdd, "rad/s²")), start=1):
        arr = np.asarray(value, dtype=float)
        if arr.shape != q.shape or not np.isfinite(arr).all():
            raise ValueError(f"start_state[{k}] must be {q.size} finite numbers [{unit}], got {value!r}")
        arrays.append(arr)
    if start is not None and not np.array_equal(np.asarray(start, dtype=float), q):
        raise ValueError("start differs from start_state[0]: give one of them (start=None with start_state)")
    return q, arrays[0], arrays[1]


def _check_clear(checker, names: tuple[str, ...], labelled, clearance: float, times=None) -> None:
    """Raise PlanningError if a labelled configuration is closer than the clearance to an obstacle (moving
    obstacles at ``times``, one per configuration)."""
    for k, (label, q) in enumerate(labelled):
        d = checker.distances(q, None if times is None else float(times[k]))
        if d.size and d.min() < clearance:
            o = int(np.argmin(d))
            raise PlanningError(
                f"{label} is {d[o]:.4g} m from obstacle {names[o]!r}, closer than the clearance {clearance:.4g} m "
                f"by {clearance - d[o]:.3g} m",
                constraint="clearance",
                obstacle=names[o],
                amount=float(clearance - d[o]),
            )
