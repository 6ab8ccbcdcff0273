"""Collision-free planning (paper Eq. 2–14): nominal quintic, avoidance windows, optimised amplitudes, certificate."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from .certify import Certificate, certify, sample_distances
from .errors import PlanningError
from .ik import solve_ik
from .robot import Robot
from .scene import Scene
from .trajectory import Bump, Trajectory, Window, bump, paper_amplitude

__all__ = ["Plan", "plan"]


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


# ---------------------------------------------------------------------------------------------------------------
# Planning.


@dataclass(frozen=True)
class _Encounter:
    obstacles: frozenset[int]
    t_enter: float
    t_exit: float
    t_closest: float


def _check_positive(value, what: str, *, allow_zero: bool = False) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a number, got {value!r}") from None
    if not math.isfinite(x) or x < 0.0 or (x == 0.0 and not allow_zero):
        raise ValueError(f"{what} must be a finite number {'>=' if allow_zero else '>'} 0, got {value!r}")
    return x


def _encounters(samples, clearance: float) -> list[_Encounter]:
    """Time intervals where the sampled distance to some obstacle is below the clearance."""
    t, d = samples.t, samples.distances
    out = []
    for o in range(d.shape[1]):
        below = d[:, o] < clearance
        if not below.any():
            continue
        idx = np.flatnonzero(below)
        runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
        for run in runs:
            first, last = int(run[0]), int(run[-1])
            k = int(run[np.argmin(d[run, o])])
            out.append(_Encounter(frozenset([o]), float(t[max(first - 1, 0)]), float(t[min(last + 1, len(t) - 1)]), float(t[k])))
    return out


def _windows_for(encounters: list[_Encounter], duration: float, period: float | None, scale: float):
    """Window spans ``(t_start, period, obstacles, t_closest)`` for the encounters.

    Encounters whose too-close intervals overlap are grouped and share one window. A window is centred on its
    group's too-close interval and ``scale`` times as long (or ``period`` long, centred on the closest approach);
    where neighbouring windows would overlap they are cut half-way between the groups (never inside a group's
    too-close interval), and merged only if they still overlap.
    """
    groups: list[list] = []
    for enc in sorted(encounters, key=lambda e: e.t_enter):
        if groups and enc.t_enter <= groups[-1][1]:
            g = groups[-1]
            g[1] = max(g[1], enc.t_exit)
            g[2] = g[2] | enc.obstacles
            g[3].append(enc)
        else:
            groups.append([enc.t_enter, enc.t_exit, enc.obstacles, [enc]])

    spans = []
    for i, (t_in, t_out, obstacles, encs) in enumerate(groups):
        tc = min(encs, key=lambda e: e.t_closest).t_closest if len(encs) == 1 else 0.5 * (t_in + t_out)
        if period is not None:
            t0, t1 = encs[0].t_closest - 0.5 * period, encs[0].t_closest + 0.5 * period
        else:
            mid, half = 0.5 * (t_in + t_out), 0.5 * max(t_out - t_in, 1e-3 * duration) * scale
            t0, t1 = mid - half, mid + half
            if i > 0:
                t0 = max(t0, min(t_in, 0.5 * (groups[i - 1][1] + t_in)))
            if i + 1 < len(groups):
                t1 = min(t1, max(t_out, 0.5 * (t_out + groups[i + 1][0])))
        spans.append([t0, t1, obstacles, tc])
    merged: list[list] = []
    for span in spans:
        if merged and span[0] < merged[-1][1] - 1e-12:
            prev = merged[-1]
            t0, t1 = min(prev[0], span[0]), max(prev[1], span[1])
            merged[-1] = [t0, t1, prev[2] | span[2], 0.5 * (t0 + t1)]
        else:
            merged.append(span)
    out = []
    for t0, t1, obstacles, tc in merged:
        t0, t1 = max(t0, 0.0), min(t1, duration)
        if period is not None and t1 - t0 < period:  # keep the user's period, shifted inside the trajectory
            length = min(period, duration)
            t0 = min(max(tc - 0.5 * length, 0.0), duration - length)
            t1 = t0 + length
        out.append((t0, t1 - t0, obstacles, tc))
    return out


_LIMIT_MARGIN = 1e-3  # [rad] kept from the joint limits by the optimised deviation
_MAX_STEP = 0.5  # [rad] largest Gauss–Newton step on an amplitude vector
_GRID = 33  # samples per window in the amplitude optimisation


class _WindowProblem:
    """The distances along one window as a function of its amplitude vector.

    Distances are sampled on a uniform grid over the window; each obstacle's minimum is then refined by one extra
    evaluation at the vertex of the parabola through the three samples around the discrete minimum.
    """

    def __init__(self, robot: Robot, scene: Scene, nominal: Trajectory, t_s: float, period: float, bump_kind: str,
                 n_grid: int) -> None:
        self.robot, self.scene, self.checker = robot, scene, scene.checker(robot)
        self.nominal, self.bump_kind = nominal, bump_kind
        self.t_s, self.period = t_s, period
        self._set_times(np.linspace(t_s, t_s + period, n_grid))
        self.evaluations = 0
        # joint limits are cheap to check: a fine grid of their own
        fine = np.linspace(t_s, t_s + period, 1001)
        self.q_fine, _, _ = nominal(fine)
        self.b_fine, _, _ = bump((fine - t_s) / period, bump_kind)

    def _set_times(self, t: np.ndarray) -> None:
        self.t = t
        self.q_nom, self.qd_nom, _ = self.nominal(t)
        self.b, self.db, _ = bump((t - self.t_s) / self.period, self.bump_kind)

    def add_times(self, times) -> None:
        times = np.asarray(times, dtype=float)
        extra = times[(times > self.t_s) & (times < self.t_s + self.period)]
        if extra.size:
            self._set_times(np.unique(np.concatenate([self.t, extra])))

    def _q(self, t: float, a: np.ndarray) -> tuple[np.ndarray, float]:
        q_nom, _, _ = self.nominal(t)
        b, _, _ = bump((t - self.t_s) / self.period, self.bump_kind)
        return q_nom + float(b) * a, float(b)

    def minima(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per obstacle: minimum distance over the window [m], its time [s], configuration and bump value."""
        q = self.q_nom + np.outer(self.b, a)
        n_obs = self.checker.n_obstacles
        D = np.empty((len(q), n_obs))
        into = self.checker.distances_into
        for k in range(len(q)):
            into(q[k], D[k])
        self.evaluations += len(q)
        ks = D.argmin(axis=0)
        mins = D[ks, np.arange(n_obs)]
        times = self.t[ks].copy()
        configs = q[ks].copy()
        bumps = self.b[ks].copy()
        row = np.empty(n_obs)
        for o, k in enumerate(ks):
            if 0 < k < len(self.t) - 1:
                t0, t1, t2 = self.t[k - 1 : k + 2]
                d0, d1, d2 = D[k - 1 : k + 2, o]
                denom = (t1 - t0) * (d1 - d2) - (t1 - t2) * (d1 - d0)
                if denom != 0.0:
                    tv = t1 - 0.5 * ((t1 - t0) ** 2 * (d1 - d2) - (t1 - t2) ** 2 * (d1 - d0)) / denom
                    if t0 < tv < t2:
                        qv, bv = self._q(tv, a)
                        into(qv, row)
                        self.evaluations += 1
                        if row[o] < mins[o]:
                            mins[o], times[o], configs[o], bumps[o] = row[o], tv, qv, bv
        return mins, times, configs, bumps

    def gradient(self, q: np.ndarray, o: int) -> np.ndarray:
        return self.checker.closest(q, self.scene.names, True)[o].gradient

    def limit_violation(self, a: np.ndarray) -> np.ndarray:
        """Per joint: the worst position-limit excess over the grid [rad] (margin included)."""
        q = self.q_fine + np.outer(self.b_fine, a)
        # a small margin covers the peaks between grid samples
        lower, upper = self.robot.lower + _LIMIT_MARGIN, self.robot.upper - _LIMIT_MARGIN
        return np.maximum(q - upper, lower - q).max(axis=0)


def _optimise_window(problem: _WindowProblem, served: set[int], clearance: float, low: float, high: float,
                     names: tuple[str, ...], max_iterations: int = 25) -> tuple[np.ndarray, set[int]]:
    """Smallest-deviation amplitude vector for which every served obstacle's window minimum lies in [low, high].

    Gauss–Newton on the constraints ``min_t d_o(t; a) = target`` with minimum-norm steps; the gradient of each
    window minimum with respect to a is ``b(s*) ∂d/∂q`` at the minimising time (envelope theorem). Obstacles that
    the deviation brings closer than ``low`` join the served set. Joints that reach a position limit are clamped
    there and frozen.
    """
    nq = problem.robot.nq
    a = np.zeros(nq)
    target = 0.5 * (low + high)
    frozen = np.zeros(nq, dtype=bool)
    best: tuple[float, np.ndarray] | None = None
    mins = np.zeros(0)
    for _ in range(max_iterations):
        mins, _, configs, bumps = problem.minima(a)
        pos_excess = problem.limit_violation(a)
        served |= {int(o) for o in np.flatnonzero(mins < low)}
        feasible = pos_excess.max() <= 1e-9
        if feasible and all(mins[o] >= low for o in served):
            excess = max((mins[o] - high for o in served), default=0.0)
            if best is None or excess < best[0]:
                best = (excess, a.copy())
            if excess <= 0.0:
                return a, served
        if not feasible:
            over = pos_excess > 1e-9
            frozen |= over
            inside = problem.b_fine > 1e-9
            b_in, q_in = problem.b_fine[inside], problem.q_fine[inside]
            for j in np.flatnonzero(over):
                room_hi = np.min((problem.robot.upper[j] - _LIMIT_MARGIN - q_in[:, j]) / b_in)
                room_lo = np.min((q_in[:, j] - problem.robot.lower[j] - _LIMIT_MARGIN) / b_in)
                a[j] = min(max(a[j], -room_lo), room_hi) * (1.0 - 1e-9)
            continue
        active = sorted(served)
        G = np.array([problem.gradient(configs[o], o) * bumps[o] for o in active])
        G[:, frozen] = 0.0
        r = mins[active] - target
        gram = G @ G.T
        lam = 1e-9 * max(np.trace(gram), 1e-12)
        step = -G.T @ np.linalg.solve(gram + lam * np.eye(len(active)), r)
        if not np.isfinite(step).all() or np.linalg.norm(step) < 1e-12:
            break
        # limit the step so that a poor linearisation cannot throw the arm across the workspace
        norm = np.linalg.norm(step)
        if norm > _MAX_STEP:
            step *= _MAX_STEP / norm
        a = a + step
    if best is not None:
        return best[1], served
    worst = min(served, key=lambda o: mins[o]) if served else int(np.argmin(mins))
    raise PlanningError(
        f"obstacle {names[worst]!r} cannot be avoided with clearance {clearance:.4g} m by a deviation in the window "
        f"[{problem.t_s:.3f}, {problem.t_s + problem.period:.3f}] s within the joint limits: best distance "
        f"{mins[worst]:.4g} m, short by {clearance - mins[worst]:.3g} m",
        constraint="clearance",
        obstacle=names[worst],
        amount=float(clearance - mins[worst]),
    )


def _limit_excess(robot: Robot, traj: Trajectory, samples: int) -> tuple[np.ndarray, np.ndarray]:
    """Rigorous upper bounds of the position- and velocity-limit excess of each joint [rad, rad/s].

    Sampled maxima plus what can happen between samples: ``A h² / 8`` for positions and ``A h / 2`` for velocities,
    with A the trajectory's analytic acceleration bound and h the sample spacing.
    """
    t = np.linspace(0.0, traj.duration, samples)
    q, qd, _ = traj(t)
    h = t[1] - t[0]
    acc = traj.acceleration_bound()
    pos = np.maximum(q.max(axis=0) - robot.upper, robot.lower - q.min(axis=0)) + acc * h * h / 8.0
    vel = np.abs(qd).max(axis=0) - robot.velocity_limit + acc * h / 2.0
    return pos, vel


def _limits_check(robot: Robot, traj: Trajectory, what: str) -> None:
    """Raise PlanningError if the trajectory may leave the joint or velocity limits (bounds between samples)."""
    if not traj.windows:
        pos = np.zeros(robot.nq) - 1.0  # quintic segments stay between their end points, checked on input
        vel = traj.velocity_bound() - robot.velocity_limit  # exact maximum of each quintic segment
    else:
        pos, vel = _limit_excess(robot, traj, 257)
        if pos.max() > 0.0 or vel.max() > 0.0:
            pos, vel = _limit_excess(robot, traj, 8193)
    j = int(np.argmax(vel))
    if vel[j] > 1e-9:
        raise PlanningError(
            f"{what} exceeds the velocity limit of joint {j} ({robot.joint_names[j]}) by up to {vel[j]:.4g} rad/s "
            f"(limit {robot.velocity_limit[j]:.4g} rad/s): lengthen the duration or the window period",
            constraint="velocity_limit",
            amount=float(vel[j]),
        )
    j = int(np.argmax(pos))
    if pos[j] > 1e-9:
        raise PlanningError(
            f"{what} may leave the limits of joint {j} ({robot.joint_names[j]}) by up to {pos[j]:.4g} rad",
            constraint="joint_limit",
            amount=float(pos[j]),
        )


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
) -> Plan:
    """Plan a certified collision-free trajectory (paper Eq. 2–14).

    The nominal rest-to-rest quintic (through ``via`` configurations, if any) is scanned against the scene; only
    where it comes closer than ``clearance`` to an obstacle (the paper's "obstacle detected along the path") an
    avoidance window ``a · b((t − t_s)/T')`` is added, centred on the nominal's closest approach and twice as long
    (``window_scale``) as the time the nominal spends too close; overlapping encounters share one window.

    * Optimised mode (default): the amplitude vector a is chosen along the distance gradients (so any joint can
      deviate, including joints whose start and goal are equal) with minimum norm such that the minimum distance
      to each served obstacle over the window is ``clearance``, within ``tolerance``: no closer (safe), no
      farther (least deviation, least power).
    * Fixed mode (``amplitude`` given; the paper's first round): a scalar ``A`` gives the paper's literal
      ``a = A (θ_f − θ_i)`` of the segment the window lies in, a vector is used as is; ``period`` sets T'.

    The result is certified: ``plan.min_clearance`` is a guaranteed lower bound of the distance over the whole
    continuous trajectory (see :mod:`cfpath.certify`), and it is at least ``clearance``.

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
        certificate_tolerance: Certificate tightness [m].
        window_scale: Window length over the encounter's length.
        ik_seed: Seed of the inverse kinematics restarts (pose goals).

    Returns:
        The plan.

    Raises:
        PlanningError: Start, via or goal closer than ``clearance`` to an obstacle; obstacle unavoidable within the
            joint limits; velocity limits exceeded; IK failure; fixed-mode trajectory closer than ``clearance``.
        ValueError: Malformed arguments (shapes, non-finite numbers, non-positive duration...).
    """
    t_begin = time.perf_counter()
    duration = _check_positive(duration, "duration [s]")
    clearance = _check_positive(clearance, "clearance [m]", allow_zero=True)
    tolerance = _check_positive(tolerance, "tolerance [m]")
    certificate_tolerance = _check_positive(certificate_tolerance, "certificate_tolerance [m]")
    if certificate_tolerance >= 0.5 * tolerance:
        raise ValueError(f"certificate_tolerance must be < tolerance / 2, got {certificate_tolerance} vs {tolerance}")
    window_scale = _check_positive(window_scale, "window_scale")
    if period is not None:
        period = _check_positive(period, "period [s]")
    if bump_kind not in ("cosine", "smooth"):
        raise ValueError(f"bump_kind must be 'cosine' or 'smooth', got {bump_kind!r}")
    q_start = robot.check_configuration(start, "start")
    goal_arr = np.asarray(goal, dtype=float)
    if goal_arr.shape == (4, 4):
        q_goal = solve_ik(robot, goal_arr, q_start, seed=ik_seed)
    else:
        q_goal = robot.check_configuration(goal, "goal")
    vias = [] if via is None else [robot.check_configuration(v, f"via[{k}]") for k, v in enumerate(np.atleast_2d(via))]
    points = np.array([q_start, *vias, q_goal])
    nominal = Trajectory.quintic(q_start, q_goal, duration) if not vias else Trajectory.through(points, duration)
    _limits_check(robot, nominal, "the nominal trajectory")

    checker = scene.checker(robot)
    names = scene.names
    for label, q in [("start", q_start), *[(f"via[{k}]", v) for k, v in enumerate(vias)], ("goal", q_goal)]:
        d = checker.distances(q)
        if d.size and d.min() < clearance:
            o = int(np.argmin(d))
            raise PlanningError(
                f"{label} is {d[o]:.4g} m from obstacle {names[o]!r}, closer than the clearance {clearance:.4g} m "
                f"by {clearance - d[o]:.3g} m",
                constraint="clearance",
                obstacle=names[o],
                amount=float(clearance - d[o]),
            )

    mode = "fixed" if amplitude is not None else "optimised"
    if len(scene) == 0:
        cert = certify(checker, nominal)
        return Plan(robot, scene, nominal, nominal, clearance, mode, cert.lower_bound, cert.t_min, {}, time.perf_counter() - t_begin, cert)

    scan = sample_distances(checker, nominal, tolerance=certificate_tolerance, level=clearance,
                            min_step=duration / 4000.0, initial_samples=65)
    spans = _windows_for(_encounters(scan, clearance), duration, period, window_scale)

    low = clearance + certificate_tolerance + 0.1 * tolerance
    high = clearance + 0.9 * tolerance
    windows: list[Window] = []
    problems: list[tuple[_WindowProblem, set[int]]] = []
    for t0, T, obstacles, t_closest in spans:
        served = set(obstacles)
        if mode == "fixed":
            if np.ndim(amplitude) == 0:
                k = int(np.clip(np.searchsorted(nominal.times, t_closest) - 1, 0, len(nominal.times) - 2))
                a = paper_amplitude(float(amplitude), nominal.waypoints[k], nominal.waypoints[k + 1])
            else:
                a = np.asarray(amplitude, dtype=float)
                if a.shape != (robot.nq,) or not np.isfinite(a).all():
                    raise ValueError(f"amplitude must be a scalar or {robot.nq} finite numbers [rad], got {amplitude!r}")
        else:
            problem = _WindowProblem(robot, scene, nominal, t0, T, bump_kind, _GRID)
            a, served = _optimise_window(problem, served, clearance, low, high, names)
            problems.append((problem, served))
        windows.append(Window(t0, T, a, bump_kind, tuple(names[o] for o in sorted(served))))

    traj = nominal.with_windows(windows)
    cert = certify(checker, traj, tolerance=certificate_tolerance)
    for _ in range(3):
        if mode == "fixed" or cert.lower_bound >= clearance:
            break
        # a dip between the window's grid samples: add the time of the certified minimum and re-optimise
        new_windows = []
        for (problem, served), window in zip(problems, windows):
            problem.add_times([cert.t_min])
            a, served = _optimise_window(problem, served, clearance, low, high, names)
            new_windows.append(Window(window.t_start, window.period, a, bump_kind, tuple(names[o] for o in sorted(served))))
        windows = new_windows
        traj = nominal.with_windows(windows)
        cert = certify(checker, traj, tolerance=certificate_tolerance)

    if cert.lower_bound < clearance:
        o = int(np.argmin(cert.obstacle_lower_bound))
        hint = " (increase the amplitude or period)" if mode == "fixed" else ""
        raise PlanningError(
            f"{mode} trajectory comes within {cert.lower_bound:.4g} m of obstacle {names[o]!r} at t = {cert.t_min:.3f} s, "
            f"closer than the clearance {clearance:.4g} m by {clearance - cert.lower_bound:.3g} m{hint}",
            constraint="clearance",
            obstacle=names[o],
            amount=float(clearance - cert.lower_bound),
        )
    _limits_check(robot, traj, f"the {mode} trajectory")
    per_obstacle = {names[o]: float(cert.obstacle_sampled_min[o]) for o in range(len(names))}
    return Plan(robot, scene, traj, nominal, clearance, mode, cert.lower_bound, cert.t_min, per_obstacle,
                time.perf_counter() - t_begin, cert)
