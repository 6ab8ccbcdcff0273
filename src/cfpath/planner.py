"""Collision-free planning (paper Eq. 2–14): nominal quintic, avoidance windows, optimised amplitudes, certificate."""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ._validate import positive
from .certify import Certificate, certificate_from, certified_samples, certify, local_minima, sample_distances
from .errors import PlanningError
from .ik import solve_ik
from .robot import Robot
from .scene import Scene
from .trajectory import BUMP_MAX_ACC, Bump, Trajectory, Window, _bump_value, bump, paper_amplitude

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
    t_enter: float  # where the distance crosses the clearance (interpolated between samples)
    t_exit: float
    t_closest: float
    bracket: tuple[float, float] | None = None  # the samples around the too-close run (default: the crossings)

    @property
    def outer(self) -> tuple[float, float]:
        """The too-close stretch as the samples bound it (at least as long as the crossings say)."""
        return self.bracket if self.bracket is not None else (self.t_enter, self.t_exit)


def _encounters(samples, clearance: float) -> list[_Encounter]:
    """Time intervals where the sampled distance to some obstacle is below the clearance.

    The scan does not refine where the distance crosses the clearance, so each end is where the straight line
    between the two samples around it crosses (the windows built on the encounters then barely depend on the
    sampling).
    """
    t, d = samples.t, samples.distances
    n = len(t)

    def crossing(i: int, j: int, o: int) -> float:  # d[i, o] >= clearance > d[j, o]
        da, db = d[i, o], d[j, o]
        return float(t[i] + (t[j] - t[i]) * (da - clearance) / (da - db)) if da > db else float(t[i])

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
            t_in = crossing(first - 1, first, o) if first > 0 else float(t[0])
            t_out = crossing(last + 1, last, o) if last + 1 < n else float(t[-1])
            bracket = (float(t[max(first - 1, 0)]), float(t[min(last + 1, n - 1)]))
            out.append(_Encounter(frozenset([o]), t_in, t_out, float(t[k]), bracket))
    return out


def _lower_bounds_at(samples, t: np.ndarray) -> np.ndarray:
    """Guaranteed lower bound of each obstacle's distance along the scanned trajectory at times ``t`` ``(n,)`` →
    ``(n, n_obstacles)`` [m]: from both ends of the scan interval holding each time, with its speed bound."""
    ts, d, speed = samples.t, samples.distances, samples.speed_bound
    k = np.minimum(np.maximum(np.searchsorted(ts, t, side="right"), 1), len(ts) - 1)  # t in [ts[k − 1], ts[k]]
    lipschitz = speed[k - 1]
    from_a = d[k - 1] - (lipschitz * np.maximum(t - ts[k - 1], 0.0))[:, None]
    from_b = d[k] - (lipschitz * np.maximum(ts[k] - t, 0.0))[:, None]
    bound = np.maximum(from_a, from_b)
    bound[(t < ts[0]) | (t > ts[-1])] = -np.inf  # the scan says nothing outside its span
    return bound


def _windows_for(encounters: list[_Encounter], duration: float, period: float | None, scale: float,
                 merge_shifted: bool = True):
    """Window spans ``(t_start, period, obstacles, t_closest)`` for the encounters.

    Encounters whose too-close intervals overlap are grouped and share one window. A window is centred on its
    group's too-close interval and ``scale`` times as long as the samples bracketing it (the crossings are only
    interpolated; a too short window cannot deviate within the velocity limits) — or ``period`` long, centred on
    the closest approach; where neighbouring windows would overlap they are cut half-way between the groups (never
    inside a group's too-close interval), and merged only if they still overlap.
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
        extent = max(e.outer[1] for e in encs) - min(e.outer[0] for e in encs)
        tc = min(encs, key=lambda e: e.t_closest).t_closest if len(encs) == 1 else 0.5 * (t_in + t_out)
        if period is not None:
            t0, t1 = tc - 0.5 * period, tc + 0.5 * period  # on the closest approach, or the group's middle
        else:
            mid, half = 0.5 * (t_in + t_out), 0.5 * max(extent, 1e-3 * duration) * scale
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
    if merge_shifted:
        # shifting a window inside [0, T] to keep the user's period can make it overlap its neighbour: windows are
        # optimised one at a time, so overlapping ones are merged (that window is then longer than the period)
        joined: list[tuple[float, float, frozenset[int], float]] = []
        for t0, length, obstacles, tc in out:
            if joined and t0 < joined[-1][0] + joined[-1][1] - 1e-12:
                p0, plen, pobs, _ = joined[-1]
                end = max(p0 + plen, t0 + length)
                joined[-1] = (p0, end - p0, pobs | obstacles, 0.5 * (p0 + end))
            else:
                joined.append((t0, length, obstacles, tc))
        out = joined
    return out


_LIMIT_MARGIN = 1e-3  # [rad] kept from the joint limits by the optimised deviation
_VELOCITY_MARGIN = 1e-3  # relative margin kept from the velocity limits by the optimised deviation
_CONSTRAINT_BAND = 5e-3  # [m] local distance minima this far above the band are constraints of the SQP too
_PAIR_BAND = 5e-3  # [m] robot geometries this close to an obstacle's closest one are constraints too
_CORRECTION_BAND = 2e-3  # [m] within this of the target the SQP switches to Gauss–Newton corrections
_MAX_STEP = 0.5  # [rad] largest change of an amplitude vector in one SQP iteration
_GRID = 33  # samples per window in the amplitude optimisation
_MAX_GRID = 257  # at most this many in the merged windows of the fallback layouts (see _layouts)
_ACTIVE_SET_ENUMERATION = 3  # SQP steps with at most this many constraints try their active sets before the NNLS
_FINE_STRIDE = 4  # the joint-limit grid is this many times finer (129 samples per window)
_PROGRESS = 1e-4  # [m] an SQP step that raises the worst served minimum by less than this has stalled
_EDGE_BUMP = 0.25  # a window minimum where the bump is below this fraction of its peak sits at the window's edge
_RESCUE_SAMPLES = 128  # pseudo-random amplitude vectors tried for a window whose SQP failed (last resort)


class _WindowProblem:
    """The distances along one window as a function of its amplitude vector.

    Distances are sampled on a uniform grid over the window; each obstacle's minimum is then refined by one extra
    evaluation at the vertex of the parabola through the three samples around the discrete minimum.
    """

    def __init__(self, robot: Robot, scene: Scene, nominal: Trajectory, t_s: float, period: float, bump_kind: str,
                 n_grid: int, scan=None) -> None:
        self.robot, self.scene, self.checker = robot, scene, scene.checker(robot)
        # the scan of the nominal bounds its distances at any time; the deviation b(t) a moves any robot point by
        # at most b(t) Σ_j R_j |a_j|, so grid entries far from every threshold need no query
        self.scan = scan
        self.nominal, self.bump_kind = nominal, bump_kind
        self.t_s, self.period = t_s, period
        # joint limits are cheap to check: a fine grid of their own, which contains the distance grid
        stride = _FINE_STRIDE
        n_fine = stride * (n_grid - 1) + 1
        fine = t_s + period * (np.arange(n_fine) / (n_fine - 1))  # np.linspace costs ~10 µs
        self.q_fine, self.qd_fine = nominal.positions_velocities(fine)
        self.b_fine, self.db_fine, _ = bump((fine - t_s) / period, bump_kind)
        self._set_times(fine[::stride], self.q_fine[::stride], self.b_fine[::stride])

    def _set_times(self, t: np.ndarray, q_nom: np.ndarray | None = None, b: np.ndarray | None = None) -> None:
        self.t = t
        self.q_nom = self.nominal(t)[0] if q_nom is None else q_nom
        self.b = bump((t - self.t_s) / self.period, self.bump_kind)[0] if b is None else b
        n_obs = self.checker.n_obstacles
        self.nominal_lower = np.full((len(t), n_obs), -np.inf) if self.scan is None else _lower_bounds_at(self.scan, t)
        self._previous: tuple[np.ndarray, np.ndarray] | None = None  # (a, distances) of the last call on this grid

    def add_times(self, times) -> None:
        times = np.asarray(times, dtype=float)
        extra = times[(times > self.t_s) & (times < self.t_s + self.period)]
        if extra.size:
            self._set_times(np.unique(np.concatenate([self.t, extra])))

    def refine_near(self, times) -> None:
        """Add each time of ``times`` [s] inside the window and the midpoints between it and its neighbouring grid
        samples (dips the grid missed)."""
        times = np.atleast_1d(np.asarray(times, dtype=float))
        times = times[(times > self.t_s) & (times < self.t_s + self.period)]
        if not times.size:
            return
        k = np.searchsorted(self.t, times)
        left, right = self.t[np.maximum(k - 1, 0)], self.t[np.minimum(k, len(self.t) - 1)]
        self.add_times(np.concatenate([times, 0.5 * (left + times), 0.5 * (times + right)]))

    def _q(self, t: float, a: np.ndarray) -> tuple[np.ndarray, float]:
        b = _bump_value((t - self.t_s) / self.period, self.bump_kind)
        return self.nominal.position(t) + b * a, b

    def minima(self, a: np.ndarray, threshold: float) -> tuple[np.ndarray, list[tuple[int, float, np.ndarray, float, bool]]]:
        """Window minimum per obstacle [m], and every local minimum in time below ``threshold``.

        Returns:
            ``(mins, candidates)``: ``mins`` ``(n_obstacles,)`` and, for each local minimum below the threshold,
            ``(obstacle, distance [m], configuration, bump value, is the window minimum)``. Several local minima of one obstacle become
            several constraints, so that the optimiser does not oscillate between them.
        """
        q = self.q_nom + self.b[:, None] * a
        reach = self.checker.reach
        # guaranteed lower bounds everywhere; the entries that may matter are computed below
        D = self.nominal_lower - (self.b * float(reach @ np.abs(a)))[:, None]
        if self._previous is not None:
            # the configurations moved by b(t) (a − a_prev) since the last call: the distances by at most
            # b(t) Σ_j R_j |a_j − a_prev_j|, so entries that stay well above the threshold need no query
            a_prev, D_prev = self._previous
            bound = D_prev - (self.b * float(reach @ np.abs(a - a_prev)))[:, None]
            np.maximum(D, bound, out=D)
        need = D < threshold + _CONSTRAINT_BAND
        near = need.any(axis=0)
        self.checker.fill(q, D, need)
        a = a.copy()
        self._previous = (a, D)
        # these samples are exact (or guaranteed lower bounds where not ``need``) on the trajectory with this a:
        # the certificate can start from them (never written to again)
        self.last = (a, self.t, D, need)
        mins = D.min(axis=0)
        candidates = []
        row = np.empty(len(near))
        last = len(self.t) - 1
        for o in near.nonzero()[0].tolist():
            d = D[:, o]
            exact = need[:, o]
            is_min = exact.copy()
            is_min[1:] &= d[1:] <= d[:-1]
            is_min[:-1] &= d[:-1] < d[1:]
            keep = is_min & (d < threshold)
            k_min = int(np.argmin(np.where(exact, d, np.inf)))
            keep[k_min] = True  # the window minimum (of the computed entries) is always a candidate
            for k in keep.nonzero()[0].tolist():
                best = (o, float(d[k]), q[k], float(self.b[k]), k == k_min)
                if 0 < k < last and exact[k - 1 : k + 2].all():
                    t0, t1, t2 = self.t[k - 1 : k + 2]
                    d0, d1, d2 = d[k - 1 : k + 2]
                    denom = (t1 - t0) * (d1 - d2) - (t1 - t2) * (d1 - d0)
                    if denom != 0.0:
                        tv = t1 - 0.5 * ((t1 - t0) ** 2 * (d1 - d2) - (t1 - t2) ** 2 * (d1 - d0)) / denom
                        if t0 < tv < t2:
                            qv, bv = self._q(tv, a)
                            row[o] = self.checker.distance_column(qv[None, :], o)[0]
                            if row[o] < best[1]:
                                best = (o, float(row[o]), qv, bv, best[4])
                mins[o] = min(mins[o], best[1])
                candidates.append(best)
        return mins, candidates


def _box_side(value: np.ndarray, slack_up: np.ndarray, slack_down: np.ndarray, slope: np.ndarray,
              gain: float) -> tuple[np.ndarray, np.ndarray]:
    """Per joint, the a with ``value + slope a + |a| gain`` <= ``value + slack_up`` and ``value + slope a − |a| gain``
    >= ``value − slack_down`` at every sample (rows): the interval ``[lb, ub]`` (slopes ``(n, 1)``, the rest
    ``(n, nq)``). For a >= 0 the binding side is the one the slope pushes towards, ``(|s| + gain) a <= slack``, and
    where ``gain > |s|`` also the other, ``(gain − |s|) a <= slack``; mirrored for a <= 0."""
    toward = np.where(slope >= 0.0, slack_up, slack_down)  # the limit a > 0 pushes the value towards
    away = np.where(slope >= 0.0, slack_down, slack_up)
    steep = np.abs(slope) + gain
    ub = (toward / steep).min(axis=0)
    lb = -(away / steep).min(axis=0)
    weak = (gain > np.abs(slope))[:, 0]
    if weak.any():
        flat = gain - np.abs(slope[weak])
        ub = np.minimum(ub, (away[weak] / flat).min(axis=0))
        lb = np.maximum(lb, -(toward[weak] / flat).min(axis=0))
    return lb, ub


def _amplitude_box(problem: _WindowProblem) -> tuple[np.ndarray, np.ndarray]:
    """Bounds ``lb <= a <= ub`` that keep the deviation inside the joint position and velocity limits.

    Both limits are linear in a: ``q_nom(t) + b(t) a`` and ``q̇_nom(t) + b'(t)/T' a``, so on the fine grid they become
    a box per joint. Between grid samples (spacing h) a position can exceed its sampled value by ``A h² / 8`` and a
    velocity by ``A h / 2``, with ``A = A_nom + |a| β`` the acceleration bound (β = max|b''| / T'²); keeping that
    allowance too makes every amplitude in the box pass the final limit check (:func:`_window_limit_excess`).
    """
    robot = problem.robot
    b, q = problem.b_fine, problem.q_fine
    c, v = problem.db_fine / problem.period, problem.qd_fine
    h = problem.period / (len(b) - 1)
    acc = problem.nominal.acceleration_bound()
    beta = BUMP_MAX_ACC[problem.bump_kind] / problem.period**2
    p_margin = _LIMIT_MARGIN + acc * h * h / 8.0
    lb_p, ub_p = _box_side(q, robot.upper - p_margin - q, q - robot.lower - p_margin, b[:, None], beta * h * h / 8.0)
    v_slack = robot.velocity_limit * (1.0 - _VELOCITY_MARGIN) - acc * h / 2.0
    lb_v, ub_v = _box_side(v, v_slack - v, v_slack + v, c[:, None], beta * h / 2.0)
    return np.maximum(lb_p, lb_v), np.minimum(ub_p, ub_v)


def _solve_gram(H: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``H⁻¹ r`` for a Gram matrix ``H = G Gᵀ``; least squares (rank-revealing) if it is singular or ill-conditioned."""
    try:
        x = np.linalg.solve(H, r)
        if np.all(np.abs(H @ x - r) <= 1e-9 * (1.0 + np.abs(r))):
            return x
    except np.linalg.LinAlgError:
        pass
    return np.linalg.lstsq(H, r, rcond=1e-12)[0]


def _min_norm(G: np.ndarray, r: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> np.ndarray:
    """argmin ‖a‖² subject to ``G a >= r`` and ``lb <= a <= ub``: by active sets for a few constraints, else
    through its dual (a non-negative least squares).

    With all constraints as ``A a >= c`` the solution is ``a = Aᵀλ`` with λ >= 0 minimising ``½ λᵀ A Aᵀ λ − cᵀλ``;
    writing ``A Aᵀ = L Lᵀ`` that is ``min ‖Lᵀλ − L⁻¹c‖`` over λ >= 0. An infeasible problem returns the dual's best
    effort; callers check feasibility.
    """
    # with a few constraints and the box inactive (the usual case), try the active sets in turn: the first whose
    # equality solution a = Gₛᵀ (Gₛ Gₛᵀ)⁻¹ rₛ meets the KKT conditions (λ >= 0, every constraint and bound met) is
    # the optimum of this strictly convex problem, found without the dual NNLS
    m = len(r)
    if m <= _ACTIVE_SET_ENUMERATION:
        tol = 1e-12 * (1.0 + np.abs(r))
        for size in range(1, m + 1):
            for subset in itertools.combinations(range(m), size):
                Gs = G[list(subset)]
                try:
                    lam = np.linalg.solve(Gs @ Gs.T, r[list(subset)])
                except np.linalg.LinAlgError:
                    continue
                if np.any(lam < 0.0):
                    continue
                a = Gs.T @ lam
                if np.all(G @ a >= r - tol) and np.all(a >= lb) and np.all(a <= ub):
                    return a
    from scipy.optimize import nnls  # imported on first use: `import cfpath` need not pay scipy.optimize's ~0.3 s

    nq = G.shape[1]
    eye = np.eye(nq)
    finite_lb, finite_ub = np.isfinite(lb), np.isfinite(ub)
    A = np.vstack([G, eye[finite_lb], -eye[finite_ub]])
    c = np.concatenate([r, lb[finite_lb], -ub[finite_ub]])
    H = A @ A.T
    H += 1e-12 * max(np.trace(H), 1e-12) * np.eye(len(c))
    L = np.linalg.cholesky(H)
    lam, _ = nnls(L.T, np.linalg.solve(L, c), maxiter=50 * len(c))
    return A.T @ lam


def _optimise_window(problem: _WindowProblem, served: set[int], clearance: float, low: float, high: float,
                     names: tuple[str, ...], max_iterations: int = 30,
                     start: np.ndarray | None = None) -> tuple[np.ndarray, set[int]]:
    """Smallest amplitude vector for which every served obstacle's window minimum is >= ``low`` and the binding ones
    lie in ``[low, high]``, within the joint position and velocity limits.

    Sequential quadratic programming: each iteration linearises every served obstacle's window minimum
    ``m_o(a) ≈ m_o(a_k) + g_o · (a − a_k)``, with ``g_o = b(s*) ∂d/∂q`` at the minimising time (envelope theorem), and
    solves ``min ‖a‖²`` subject to ``m_o >= target`` and the limit box exactly (:func:`_min_norm`). Obstacles that
    the deviation brings closer than ``low`` join the served set. An iterate that overshoots the band with its worst
    minimum at a window edge (where the bump, hence the gradient, is nearly zero) is followed by a regula falsi step
    back towards the last iterate short of the band. If the iterations run out with none in the band but one that
    clears every obstacle above it, the amplitude is searched on the segment from no deviation to that iterate
    (:func:`_band_search`): a feasible answer is never one farther than the band. ``start``: the first iterate
    (default zero).
    """
    nq = problem.robot.nq
    lb, ub = _amplitude_box(problem)
    a = np.zeros(nq) if start is None else np.minimum(np.maximum(start, lb), ub)
    target = 0.5 * (low + high)
    best: tuple[float, np.ndarray] | None = None
    closest: tuple[float, np.ndarray, int] | None = None  # the iterate whose worst served minimum is the largest
    short: tuple[float, np.ndarray] | None = None  # the last iterate with a served minimum below ``low``
    # per obstacle, the robot geometries that have been near at some iterate: they stay constraints, so that the
    # step cannot undo what an earlier step did for a geometry that is no longer the closest (a 2-cycle)
    remembered: dict[int, frozenset[int]] = {}
    cuts: tuple[np.ndarray, np.ndarray] | None = None  # the previous minimum-norm step's constraints G a >= r
    previous_worst: float | None = None
    edge = _EDGE_BUMP * float(problem.b.max())
    for _ in range(max_iterations):
        mins, candidates = problem.minima(a, high + _CONSTRAINT_BAND)
        served |= set((mins < low).nonzero()[0].tolist())
        active = sorted(served)
        worst = min(active, key=lambda o: mins[o]) if active else int(np.argmin(mins))
        if closest is None or mins[worst] > closest[0]:
            closest = (float(mins[worst]), a.copy(), worst)
        feasible = all(mins[o] >= low for o in active)
        if feasible:
            # feasible: the constraints that hold the amplitude (those near the band) must be inside it
            excess = max((mins[o] - high for o in active), default=0.0)
            norm_a = math.sqrt(float(a @ a))
            if best is None or norm_a < best[0] - 1e-12 or (excess <= 0.0):
                best = (norm_a, a.copy())
            if excess <= 0.0:
                return a, served
            if short is not None and mins[worst] > high and all(
                b_c < edge for o, _, _, b_c, is_window_min in candidates if is_window_min and o == worst
            ):
                # every served minimum is above the band, the worst one at a window edge, where the deviation
                # barely moves it: its gradient would send a far off (the minimum would jump to the window's
                # interior). Between the last iterate short of the band and this one the interior minimum crosses
                # the target: interpolate linearly for the crossing (regula falsi)
                m_short, a_short = short
                _, _, D, need = problem.last
                inner = need[:, worst] & (problem.b >= edge)
                m_now = float(D[inner, worst].min()) if inner.any() else float(mins[worst])
                aim = 0.5 * (target + high)  # the crossing is usually nearer the short end: aim above the middle
                a = a_short + ((aim - m_short) / (m_now - m_short)) * (a - a_short)
                continue
        else:
            short = (float(mins[worst]), a.copy())
        # short of the band again without progress on the worst served minimum: the linearisations are
        # alternating, so this step also keeps what earlier iterates saw (below)
        stalled = not feasible and previous_worst is not None and float(mins[worst]) <= previous_worst + _PROGRESS
        previous_worst = None if feasible else float(mins[worst])
        grads, dists, closest_rows = [], [], []
        for o, _, q_c, b_c, is_window_min in candidates:
            if o in served:
                also = remembered.get(o, frozenset()) if stalled else frozenset()
                pairs = problem.checker.near_pairs(q_c, o, _PAIR_BAND, also)
                remembered[o] = remembered.get(o, frozenset()) | {p for p, _, _ in pairs}
                closest_rows.append((len(grads) + int(np.argmin([d_pair for _, d_pair, _ in pairs])), is_window_min))
                for _, d_pair, g_pair in pairs:
                    grads.append(g_pair * b_c)
                    dists.append(d_pair)
        if not grads:
            break  # every served minimum is far above the band (no sample near it to linearise): see below
        G, d = np.array(grads), np.array(dists)
        if d.min() > target - _CORRECTION_BAND:
            # close to the band: a Gauss–Newton correction of each near-binding local minimum from the current
            # amplitude (re-solving the minimum-norm problem would oscillate as the witness points move)
            rows = [k for k, is_window_min in closest_rows if is_window_min or d[k] < high + _CONSTRAINT_BAND]
            Gn = G[rows]
            a_new = a + Gn.T @ _solve_gram(Gn @ Gn.T, target - d[rows])
        else:
            # far from it: the minimum-norm amplitude meeting every near pair's linearised constraint and the box.
            # When stalled, also those of the previous step: the window minimum is a minimum over times and
            # geometries and each linearisation an outer bound of where it reaches the target, so keeping the last
            # step's cuts stops the iterates alternating between two linearisations that each undo the other
            r = target - d + G @ a
            if stalled and cuts is not None:
                a_new = _min_norm(np.vstack([G, cuts[0]]), np.concatenate([r, cuts[1]]), lb, ub)
            else:
                a_new = _min_norm(G, r, lb, ub)
            cuts = (G, r)
        step = a_new - a
        norm = math.sqrt(float(step @ step))
        if not np.isfinite(step).all() or norm < 1e-10:
            break
        if norm > _MAX_STEP:  # a poor linearisation must not throw the arm across the workspace
            step *= _MAX_STEP / norm
        a = np.minimum(np.maximum(a + step, lb), ub)
    if best is not None:
        # no iterate in the band, but one clears every obstacle (above the band): the window minimum is continuous
        # in a and below the band at a = 0, so somewhere between the two it lies in the band
        a_band = _band_search(problem, served, best[1], lb, ub, short, low, high)
        return (best[1] if a_band is None else a_band), served
    assert closest is not None
    distance, a_closest, worst = closest
    if distance >= clearance:
        # clear of the clearance at the samples, short of the margin the certificate wants: let it decide
        return a_closest, served
    raise PlanningError(
        f"obstacle {names[worst]!r} cannot be avoided with clearance {clearance:.4g} m by a deviation in the window "
        f"[{problem.t_s:.3f}, {problem.t_s + problem.period:.3f}] s within the joint position and velocity limits: "
        f"best distance {distance:.4g} m, short by {clearance - distance:.3g} m",
        constraint="clearance",
        obstacle=names[worst],
        amount=float(clearance - distance),
    )


def _rescue_window(problem: _WindowProblem, served: set[int], low: float, high: float,
                   samples: int = _RESCUE_SAMPLES) -> np.ndarray | None:
    """A last resort for a window whose SQP found no amplitude: the window minimum is not convex in a, and the SQP
    can wander between local linearisations (or stick at the limit box) where amplitudes that clear every obstacle
    exist. Pseudo-random amplitude vectors in the limit box (fixed seed: deterministic), smallest first, until one
    clears every obstacle (>= ``low`` over the window grid) and, if it is above the band, can be scaled into it on
    the segment from no deviation (:func:`_band_search`); the result, in the band, is made smaller where
    :func:`_shrink` can. None if no sample does (or the limit box is empty)."""
    lb, ub = _amplitude_box(problem)
    if np.any(lb > ub):  # the nominal itself leaves no room within the limits somewhere in the window
        return None
    rng = np.random.default_rng(0)
    candidates = rng.uniform(lb, ub, size=(samples, len(lb))) * rng.uniform(0.0, 1.0, size=(samples, 1))
    candidates = np.minimum(np.maximum(candidates, lb), ub)  # scaled towards 0: outside the box only if 0 is
    threshold = high + _CONSTRAINT_BAND
    for a in candidates[np.argsort((candidates * candidates).sum(axis=1), kind="stable")]:
        mins, _ = problem.minima(a, threshold)
        worst = float(mins.min())
        if worst > high:
            a = _band_search(problem, served, a, lb, ub, None, low, high)
        if a is not None and worst >= low:
            return _shrink(problem, served, a, lb, ub, low, high)
    return None


def _shrink(problem: _WindowProblem, served: set[int], a: np.ndarray, lb: np.ndarray, ub: np.ndarray, low: float,
            high: float, steps: int = 10) -> np.ndarray:
    """A smaller amplitude than ``a`` (in the band), if minimum-norm steps on the linearised window minima find one.
    A step that would not make it smaller ends the search; one that lands short of ``low`` is halved (at most three
    times); one that clears every obstacle is kept, scaled back into the band if it is above it
    (:func:`_band_search`; dropped, ending the search, if that fails). The result stays in the band."""
    target, threshold = 0.5 * (low + high), high + _CONSTRAINT_BAND
    norm = math.sqrt(float(a @ a))
    for _ in range(steps):
        _, candidates = problem.minima(a, threshold)
        pairs = [(g * b_c, d) for o, _, q_c, b_c, _ in candidates if o in served
                 for _, d, g in problem.checker.near_pairs(q_c, o, _PAIR_BAND)]
        if not pairs:
            break
        G, d = np.array([g for g, _ in pairs]), np.array([d for _, d in pairs])
        try:
            step = _min_norm(G, target - d + G @ a, lb, ub) - a
        except (np.linalg.LinAlgError, RuntimeError):  # (NNLS out of iterations): keep what clears
            return a
        for _ in range(4):
            a_new = np.minimum(np.maximum(a + step, lb), ub)
            norm_new = math.sqrt(float(a_new @ a_new))
            if norm_new >= norm * (1.0 - 1e-3):
                return a
            mins, _ = problem.minima(a_new, threshold)
            served |= set((mins < low).nonzero()[0].tolist())
            if mins.min() >= low:
                break
            step = 0.5 * step
        else:
            return a
        if mins.min() > high:
            a_band = _band_search(problem, served, a_new, lb, ub, None, low, high)
            if a_band is None:
                return a
            a_new = a_band
        a, norm = a_new, math.sqrt(float(a_new @ a_new))
    return a


def _band_search(problem: _WindowProblem, served: set[int], a_over: np.ndarray, lb: np.ndarray, ub: np.ndarray,
                 short: tuple[float, np.ndarray] | None, low: float, high: float,
                 max_steps: int = 30) -> np.ndarray | None:
    """An amplitude on the segment from no deviation (or the last iterate ``short`` of it, if a = 0 is outside the
    limit box) to ``a_over``, whose window minimum over all obstacles lies in ``[low, high]``: the minimum is
    continuous along the segment, below ``low`` at its start and above ``high`` at its end (Illinois regula falsi,
    which keeps a bracket). Obstacles found below ``low`` on the way join ``served``. None if the steps run out.

    The segment lies in the (convex) limit box when both its ends do, so the result keeps the limits.
    """
    threshold = high + _CONSTRAINT_BAND
    target = 0.5 * (low + high)
    zero = np.zeros_like(a_over)
    a_lo = zero if np.all(lb <= 0.0) and np.all(ub >= 0.0) else (short[1] if short is not None else None)
    if a_lo is None:
        return None

    def worst(a: np.ndarray) -> float:
        mins, _ = problem.minima(a, threshold)
        served.update((mins < low).nonzero()[0].tolist())
        return float(mins.min())

    f_lo, f_hi = worst(a_lo) - target, worst(a_over) - target
    if not (f_lo + target < low and f_hi + target > high):
        return None
    lo, hi, side = 0.0, 1.0, 0
    for _ in range(max_steps):
        lam = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
        a = a_lo + lam * (a_over - a_lo)
        m = worst(a)
        if low <= m <= high:
            return a
        if m < low:
            lo, f_lo = lam, m - target
            if side < 0:
                f_hi *= 0.5  # Illinois: the same end moved twice, halve the other's weight
            side = -1
        else:
            hi, f_hi = lam, m - target
            if side > 0:
                f_lo *= 0.5
            side = 1
    return None


def _limit_excess(robot: Robot, traj: Trajectory, samples: int) -> tuple[np.ndarray, np.ndarray]:
    """Rigorous upper bounds of the position- and velocity-limit excess of each joint [rad, rad/s].

    Sampled maxima plus what can happen between samples: ``A h² / 8`` for positions and ``A h / 2`` for velocities,
    with A the trajectory's analytic acceleration bound and h the sample spacing.
    """
    t = np.linspace(0.0, traj.duration, samples)
    q, qd = traj.positions_velocities(t)
    return _sampled_excess(robot, q, qd, t[1] - t[0], traj.acceleration_bound())


def _sampled_excess(robot: Robot, q: np.ndarray, qd: np.ndarray, h: float, acc: np.ndarray):
    """The limit excess bounds of :func:`_limit_excess` from samples ``q``, ``qd`` ``(n, nq)`` spaced ``h`` [s] apart
    on a path whose accelerations are bounded by ``acc`` ``(nq,)``."""
    pos = np.maximum(q.max(axis=0) - robot.upper, robot.lower - q.min(axis=0)) + acc * h * h / 8.0
    vel = np.abs(qd).max(axis=0) - robot.velocity_limit + acc * h / 2.0
    return pos, vel


def _window_limit_excess(robot: Robot, traj: Trajectory, problems) -> tuple[np.ndarray, np.ndarray] | None:
    """:func:`_limit_excess` inside the windows only, from their problems' fine grids (no trajectory evaluation).

    Valid when the windows are disjoint and each has its problem (optimised mode): outside the windows the path
    is the nominal, checked exactly before. ``None`` otherwise.
    """
    windows = traj.windows
    if len(problems) != len(windows) or any(w1.t_end > w2.t_start + 1e-12 for w1, w2 in zip(windows, windows[1:])):
        return None
    pos = np.full(robot.nq, -np.inf)
    vel = np.full(robot.nq, -np.inf)
    for (problem, _), w in zip(problems, windows):
        if problem.t_s != w.t_start or problem.period != w.period:
            return None
        a = w.amplitude
        q = problem.q_fine + problem.b_fine[:, None] * a
        qd = problem.qd_fine + (problem.db_fine / w.period)[:, None] * a
        # inside this window only its own bump adds to the nominal's acceleration (the windows are disjoint)
        acc = problem.nominal.acceleration_bound() + w.acceleration_bound
        pos_w, vel_w = _sampled_excess(robot, q, qd, w.period / (len(problem.b_fine) - 1), acc)
        pos, vel = np.maximum(pos, pos_w), np.maximum(vel, vel_w)
    return pos, vel


def _limits_check(robot: Robot, traj: Trajectory, what: str, problems=()) -> None:
    """Raise PlanningError if the trajectory may leave the joint or velocity limits (bounds between samples).

    ``problems``: the optimised windows' problems, if any, whose grids give the check inside the windows.
    """
    if not traj.windows:
        pos = np.zeros(robot.nq) - 1.0  # quintic segments stay between their end points, checked on input
        vel = traj.velocity_bound() - robot.velocity_limit  # exact maximum of each quintic segment
    else:
        fast = _window_limit_excess(robot, traj, problems) if problems else None
        pos, vel = fast if fast is not None else _limit_excess(robot, traj, 257)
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


def _certificate_seed(scan, windows: Sequence[Window], problems) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distances already known on the final trajectory: the scan outside every window (the path is the nominal
    there) and each optimised window's last grid evaluation (if it was made with the window's final amplitude)."""
    outside = np.ones(len(scan.t), dtype=bool)
    for w in windows:
        outside &= (scan.t <= w.t_start) | (scan.t >= w.t_end)
    parts_t, parts_d, parts_e = [scan.t[outside]], [scan.distances[outside]], [scan.exact[outside]]
    for problem, _ in problems:
        last = getattr(problem, "last", None)
        if last is None:
            continue
        a, t, D, exact = last
        mine = [w for w in windows if w.t_start == problem.t_s and np.array_equal(a, w.amplitude)]
        if not mine:
            continue
        # the grid saw this window's deviation only: keep its samples where no other window is active
        alone = np.ones(len(t), dtype=bool)
        for w in windows:
            if w is not mine[0]:
                alone &= (t <= w.t_start) | (t >= w.t_end)
        parts_t.append(t[alone])
        parts_d.append(D[alone])
        parts_e.append(exact[alone])
    return np.concatenate(parts_t), np.concatenate(parts_d), np.concatenate(parts_e)


def _layouts(encounters: list[_Encounter], duration: float, period: float | None, scale: float, mode: str):
    """The window layouts to try in turn: the encounters' windows, then (optimised mode, user period unset) the
    same 1.5 and 2.25 times longer (a longer bump deviates more gently), one window over all of them (windows cut
    half-way between neighbouring groups barely move the path near the cut), and one over the whole trajectory.
    Each distinct layout once: longer windows can clip to the same ones (e.g. all to [0, T])."""
    seen: set = set()

    def distinct(spans, spacing):
        key = tuple((t0, T, tuple(sorted(obstacles)), _grid_size(T, spacing)) for t0, T, obstacles, _ in spans)
        if key in seen:
            return []
        seen.add(key)
        return [(spans, spacing)]

    first = _windows_for(encounters, duration, period, scale, merge_shifted=(mode == "optimised"))
    yield from distinct(first, None)
    if period is not None or mode == "fixed" or not first:
        return
    for k in (1, 2):
        yield from distinct(_windows_for(encounters, duration, period, scale * 1.5**k), None)
    # the merged windows keep the first layout's grid spacing, so that each encounter is sampled as finely
    spacing = min(span[1] for span in first) / (_GRID - 1)
    obstacles = frozenset().union(*(span[2] for span in first))
    t0, t1 = min(span[0] for span in first), max(span[0] + span[1] for span in first)
    if len(first) > 1:
        yield from distinct([(t0, t1 - t0, obstacles, 0.5 * (t0 + t1))], spacing)
    if t0 > 0.0 or t1 < duration:
        yield from distinct([(0.0, duration, obstacles, 0.5 * duration)], spacing)


def _shortfall(error: PlanningError) -> float:
    """How far a failed layout was from the clearance [m] (infinite if unknown)."""
    return error.amount if error.amount is not None else math.inf


def _grid_size(period: float, spacing: float | None) -> int:
    """Samples of a window's grid: ``_GRID``, or as many as ``spacing`` [s] asks (up to ``_MAX_GRID``)."""
    return _GRID if spacing is None else min(_MAX_GRID, max(_GRID, math.ceil(period / spacing) + 1))


def _build_windows(robot: Robot, scene: Scene, nominal: Trajectory, spans, mode: str, amplitude, bump_kind: str,
                   clearance: float, low: float, high: float, scan, spacing: float | None, tried: dict,
                   rescue: bool = False) -> tuple[list[Window], list[tuple[_WindowProblem, set[int]]]]:
    """One window per span: the user's amplitude (fixed mode) or the optimised one (on a grid of ``_GRID`` samples,
    or as many as ``spacing`` [s] asks, up to ``_MAX_GRID``).

    ``tried`` records each optimised window, keyed by span and grid size: its problem, served obstacles, amplitude
    (None if its SQP failed), error (with its traceback) and whether it was rescued. With ``rescue`` (the last pass over the layouts, see
    :func:`plan`) a recorded window is not optimised again (its amplitude is reused, or :func:`_rescue_window` is
    tried once for it), and a new one whose SQP fails is rescued at once. Without it every window is optimised
    afresh: Coal's distance queries keep warm-start guesses, so a recorded result need not be what a new run gives,
    and the plans the SQP finds must not depend on the layouts tried before.
    """
    names = scene.names
    windows: list[Window] = []
    problems: list[tuple[_WindowProblem, set[int]]] = []
    for t0, T, obstacles, t_closest in spans:
        key = (t0, T, frozenset(obstacles), _grid_size(T, spacing))
        served = set(obstacles)
        if mode == "fixed":
            if np.ndim(amplitude) == 0:
                k = int(np.clip(np.searchsorted(nominal.times, t_closest) - 1, 0, len(nominal.times) - 2))
                a = paper_amplitude(float(amplitude), nominal.waypoints[k], nominal.waypoints[k + 1])
            else:
                a = np.asarray(amplitude, dtype=float)
                if a.shape != (robot.nq,):
                    raise ValueError(f"amplitude must be a scalar or {robot.nq} finite numbers [rad], got {amplitude!r}")
        else:
            if rescue and key in tried:
                problem, served, a, error, rescued = tried[key]
            else:
                problem = _WindowProblem(robot, scene, nominal, t0, T, bump_kind, key[3], scan)
                rescued, error = False, None
                try:
                    a, served = _optimise_window(problem, served, clearance, low, high, names)
                except PlanningError as exc:
                    a, error = None, (exc, exc.__traceback__)
            if a is None and rescue and not rescued:
                a, rescued = _rescue_window(problem, served, low, high), True
            tried[key] = (problem, served, a, error, rescued)
            if a is None:
                assert error is not None
                raise error[0].with_traceback(error[1])  # (a recorded error keeps the traceback it was raised with)
            problems.append((problem, served))
        windows.append(Window(t0, T, a, bump_kind, tuple(names[o] for o in sorted(served))))
    return windows, problems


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
      deviate, including joints whose start and goal are equal) with minimum norm (a local optimum: sequential
      quadratic programming) such that the minimum distance to each served obstacle over the window is
      ``clearance``, within ``tolerance`` (if the iterations find no such amplitude, the closest obstacle's, the
      others staying farther): no closer (safe), no farther (least deviation, least power). If that is impossible
      within the joint limits, the windows are retried 1.5 and 2.25 times longer, then as one window over all the
      encounters, then over the whole trajectory (without a user ``period`` only; each distinct layout once). A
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

    Returns:
        The plan.

    Raises:
        PlanningError: Start, via or goal closer than ``clearance`` to an obstacle; obstacle unavoidable within the
            joint limits; velocity limits exceeded; IK failure; fixed-mode trajectory closer than ``clearance``.
        ValueError: Malformed arguments (shapes, non-finite numbers, non-positive duration...).
    """
    t_begin = time.perf_counter()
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
    checker.reset()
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
    encounters = _encounters(scan, clearance)
    low = clearance + certificate_tolerance + 0.1 * tolerance
    high = clearance + 0.9 * tolerance
    def certificate(traj: Trajectory, problems) -> tuple[Certificate, np.ndarray]:  # traj: nominal + windows
        """The certificate, and the times of the sampled distance's lowest local minima below the band."""
        samples = certified_samples(checker, traj, tolerance=certificate_tolerance, sufficient=clearance,
                                    max_gap=tolerance, seed=_certificate_seed(scan, traj.windows, problems))
        cert = certificate_from(samples)
        return cert, (local_minima(samples, low) if cert.lower_bound < clearance else np.zeros(0))

    def certified(windows: list[Window], problems, rescue: bool) -> tuple[Trajectory, Certificate]:
        """The layout's trajectory and its certificate, the windows re-optimised where it falls short; raises
        PlanningError if it cannot be brought to the clearance."""
        traj = nominal.with_windows(windows)
        if mode == "fixed":
            _limits_check(robot, traj, "the fixed trajectory")
        cert, dips = certificate(traj, problems)
        for _ in range(3):
            if mode == "fixed" or cert.lower_bound >= clearance:
                break
            # dips between the window's grid samples: sample the grid finer around the certified minimum and the
            # sampled distance's other low local minima (all at once: one at a time, the next round finds the next)
            new_windows = []
            for (problem, served), window in zip(problems, windows):
                problem.refine_near(np.append(dips, cert.t_min))
                try:
                    a, served = _optimise_window(problem, served, clearance, low, high, names, start=window.amplitude)
                except PlanningError:
                    a = _rescue_window(problem, served, low, high) if rescue else None
                    if a is None:
                        raise
                new_windows.append(Window(window.t_start, window.period, a, bump_kind,
                                          tuple(names[o] for o in sorted(served))))
            windows = new_windows
            traj = nominal.with_windows(windows)
            cert, dips = certificate(traj, problems)
        if cert.lower_bound < clearance:
            o = int(np.argmin(cert.obstacle_lower_bound))
            hint = " (increase the amplitude or period)" if mode == "fixed" else ""
            raise PlanningError(
                f"{mode} trajectory comes within {cert.lower_bound:.4g} m of obstacle {names[o]!r} at "
                f"t = {cert.t_min:.3f} s, closer than the clearance {clearance:.4g} m by "
                f"{clearance - cert.lower_bound:.3g} m{hint}",
                constraint="clearance",
                obstacle=names[o],
                amount=float(clearance - cert.lower_bound),
            )
        return traj, cert

    failure: PlanningError | None = None
    layouts = list(_layouts(encounters, duration, period, window_scale, mode))
    tried: dict = {}
    result = None
    # the layouts in turn (a layout fails if a window cannot be optimised or its certificate cannot be brought to
    # the clearance); if every one fails, once more with each window whose SQP fails rescued by sampling
    for rescue in (False,) if mode == "fixed" else (False, True):
        for spans, spacing in layouts:
            try:
                windows, problems = _build_windows(robot, scene, nominal, spans, mode, amplitude, bump_kind, clearance,
                                                   low, high, scan, spacing, tried, rescue)
                result = (*certified(windows, problems, rescue), problems)
                break
            except PlanningError as exc:
                if exc.constraint != "clearance":
                    raise
                if failure is None or _shortfall(exc) < _shortfall(failure):
                    failure = exc  # the layout that came closest says best what is missing
        if result is not None:
            break
    if result is None:
        assert failure is not None
        raise failure
    traj, cert, problems = result
    _limits_check(robot, traj, f"the {mode} trajectory", problems)
    per_obstacle = {names[o]: float(cert.obstacle_sampled_min[o]) for o in range(len(names))}
    return Plan(robot, scene, traj, nominal, clearance, mode, cert.lower_bound, cert.t_min, per_obstacle,
                time.perf_counter() - t_begin, cert)
