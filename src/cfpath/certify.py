"""Certified lower bounds on the robot–obstacle distance along a continuous trajectory.

Coal has no continuous collision detection, and a trajectory checked only at samples is not certified between them.
cfpath bounds the motion between samples instead:

* every point of a geometry moved by joints ``j`` moves at speed ``|ṗ| <= Σ_j R_j |q̇_j|`` where ``R_j`` bounds the
  distance from joint j to any point it moves (configuration-independent, from the kinematic chain and the geometry
  extents; 1 for prismatic joints). :func:`certify` tightens it to the box of configurations the trajectory stays
  in (:meth:`Trajectory.position_range`): at the box's centre each revolute joint's distance to every geometry's
  bounding sphere is computed, plus how far the joints below it can move those spheres within the box. For real
  arms, whose configuration-independent bound assumes the arm stretched out, that is often 1.5–2× tighter (it is
  used when it lowers the speed bound by 10 % or more);
* on an interval ``[t_k, t_k + h]`` with ``|q̈_j| <= A_j`` (the trajectory's analytic acceleration bound there:
  the segments' bound plus the bound of each avoidance window that overlaps the interval),
  ``|q̇_j(t)| <= (|q̇_j(t_k)| + |q̇_j(t_k + h)| + A_j h) / 2``;
* the signed distance is 1-Lipschitz in the points' motion, so ``|ḋ| <= L_k = Σ_j R_j (…)`` on the interval, and
  ``min d >= (d(t_k) + d(t_k + h) − L_k h) / 2`` there.

Moving obstacles (:mod:`cfpath.geometry.moving`) are placed at each sample's time, and their speed bound
(``checker.obstacle_speed``) adds to ``L_k``: the distance is 1-Lipschitz in the motion of both sides, so the bound
holds over continuous time for the predicted motion of the obstacles.

Intervals whose bound is not good enough are bisected (conservative advancement in time): far from obstacles the
intervals stay long, near them they shrink until the bound is within ``tolerance`` of the sampled minimum. The result
is a guaranteed lower bound on the minimum distance over the whole continuous trajectory. At the new samples, an
obstacle whose distance the neighbouring samples already guarantee to be far above the level is not queried: the
guaranteed lower bound stands in for it, which keeps every bound valid and makes far obstacles nearly free.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .geometry.distance import DistanceModel
from .trajectory import Trajectory

__all__ = [
    "Certificate",
    "DistanceSamples",
    "certificate_from",
    "certified_samples",
    "certify",
    "local_minima",
    "sample_distances",
]

#: [m] obstacles guaranteed farther than this above the refinement's reference level are bounded, not queried
_LAZY_MARGIN = 5e-3
#: [m] subtracted from certified bounds: the accuracy of Coal's iterative (GJK/EPA) distances
_DISTANCE_ACCURACY = 2e-6
#: most pieces a failing interval is split into in one refinement round
_MAX_PIECES = 32
#: more pieces than the end values say are needed, to save refinement rounds
_SPLIT_SAFETY = 1.5
#: the box reach (see the module docstring) is used when it lowers the speed bound by at least this fraction
_BOX_REACH_GAIN = 0.1
#: per-interval acceleration bounds are used when the windows' terms are at least this fraction of the bound
_WINDOW_ACC_GAIN = 0.1


class DistanceSamples(NamedTuple):
    """Distances at sample times.

    Attributes:
        t: Sample times ``(n,)`` [s], increasing.
        distances: Distance to each obstacle ``(n, n_obstacles)`` [m], exact where ``exact`` is true and a
            guaranteed lower bound elsewhere.
        speed_bound: ``L_k`` for each interval ``(n − 1,)`` [m/s].
        exact: Which entries of ``distances`` were computed ``(n, n_obstacles)``; far obstacles are only bounded.
    """

    t: np.ndarray
    distances: np.ndarray
    speed_bound: np.ndarray
    exact: np.ndarray


class Certificate(NamedTuple):
    """A certified lower bound on the distance over ``[t_start, t_end]``.

    Attributes:
        lower_bound: Guaranteed minimum distance over the continuous time interval [m].
        sampled_min: Smallest distance actually sampled [m] (``lower_bound <= true minimum <= sampled_min``).
        t_min: Time of the smallest sampled distance [s].
        obstacle_lower_bound: Guaranteed minimum distance to each obstacle ``(n_obstacles,)`` [m].
        obstacle_sampled_min: Smallest sampled distance to each obstacle ``(n_obstacles,)`` [m].
        samples: Number of distance evaluations.
    """

    lower_bound: float
    sampled_min: float
    t_min: float
    obstacle_lower_bound: np.ndarray
    obstacle_sampled_min: np.ndarray
    samples: int


def _evaluate(checker: DistanceModel, trajectory: Trajectory, t: np.ndarray, bound: np.ndarray | None = None,
              need: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Distances at times ``t``; where ``need`` is false, the lower bound ``bound`` is kept instead (no query)."""
    q, qd = trajectory.positions_velocities(t)
    if need is None:
        distances = np.empty((len(t), checker.n_obstacles))
    else:
        assert bound is not None, "entries that need no query keep their bound: give both or neither"
        distances = bound.copy()
    checker.fill(q, distances, need, t if getattr(checker, "timed", False) else None)
    return distances, np.abs(qd)


def _compute(checker: DistanceModel, trajectory: Trajectory, t: np.ndarray, d: np.ndarray, exact: np.ndarray,
             rows: np.ndarray, which: np.ndarray) -> None:
    """Replace the bounds ``d[rows][which]`` by distances (in place) and mark them exact."""
    block = d[rows]
    checker.fill(trajectory.positions_velocities(t[rows])[0], block, which, t[rows] if getattr(checker, "timed", False) else None)
    d[rows] = block
    exact[rows] |= which


def _interval_bounds(t: np.ndarray, d: np.ndarray, speed: np.ndarray, reach: np.ndarray, acc: np.ndarray,
                     obstacle_speed: float = 0.0, acc_reach: np.ndarray | None = None):
    """Interval lengths, Lipschitz bounds and lower bounds. ``acc`` ``(nq,)`` bounds every interval's
    acceleration; or ``acc_reach`` ``(n − 1,)`` gives each interval's ``Σ_j reach_j A_j`` (the same sum, per
    interval: see :class:`_Accelerations`)."""
    h = t[1:] - t[:-1]
    if acc_reach is None:
        vmax = 0.5 * (speed[:-1] + speed[1:] + acc[None, :] * h[:, None])
        lipschitz = vmax @ reach
    else:  # Σ_j R_j (|q̇_j(a)| + |q̇_j(b)| + A_j h) / 2, the A_j term summed per interval
        lipschitz = (0.5 * (speed[:-1] + speed[1:])) @ reach + 0.5 * h * acc_reach
    if obstacle_speed:  # moving obstacles: their points' speed adds (static scenes: the same numbers as ever)
        lipschitz = lipschitz + obstacle_speed
    lower = 0.5 * (d[:-1] + d[1:] - (lipschitz * h)[:, None])
    return h, lipschitz, lower


def certify(
    checker: DistanceModel,
    trajectory: Trajectory,
    *,
    tolerance: float = 2.5e-4,
    t_start: float = 0.0,
    t_end: float | None = None,
    initial_samples: int = 33,
    max_samples: int = 200_000,
    seed: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    sufficient: float = -np.inf,
    max_gap: float | None = None,
) -> Certificate:
    """Certify a lower bound on the robot–obstacle distance over a time interval of a trajectory.

    Args:
        checker: The scene's distance checker for the robot (``scene.checker(robot)``).
        trajectory: The trajectory.
        tolerance: Bisect until the bound is within this of the sampled minimum [m].
        sufficient: A bound this high is enough [m]: refinement stops once every interval's bound reaches
            ``max(sampled − max_gap, min(sampled − tolerance, sufficient))``, i.e. a bound need not be tighter than
            ``tolerance`` nor, once it is ``>= sufficient``, tighter than ``max_gap``. The planner proves
            ``>= clearance`` this way with far fewer samples where the path runs just above the clearance.
            Default: no such level, every bound within ``tolerance``.
        max_gap: The loosest gap from the sampled minimum a bound may keep [m], >= ``tolerance`` (default
            ``tolerance``).
        t_start: Interval start [s].
        t_end: Interval end [s] (default: the trajectory's duration).
        initial_samples: Uniform samples to start from.
        max_samples: Stop bisecting after this many evaluations (the bound stays valid, only looser).
        seed: Distances already known on *this* trajectory, ``(t (n,), distances (n, n_obstacles), exact (n,
            n_obstacles))``: exact values where ``exact``, guaranteed lower bounds elsewhere. They replace the
            initial uniform samples (the interval ends are added if missing).

    Returns:
        The certificate.
    """
    return certificate_from(certified_samples(
        checker, trajectory, tolerance=tolerance, t_start=t_start, t_end=t_end, initial_samples=initial_samples,
        max_samples=max_samples, seed=seed, sufficient=sufficient, max_gap=max_gap))


def certified_samples(checker: DistanceModel, trajectory: Trajectory, *, tolerance: float = 2.5e-4, t_start: float = 0.0,
                      t_end: float | None = None, initial_samples: int = 33, max_samples: int = 200_000,
                      seed: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None, sufficient: float = -np.inf,
                      max_gap: float | None = None) -> DistanceSamples:
    """The samples :func:`certify` makes its certificate from (:func:`certificate_from`); same arguments."""
    t_end = trajectory.duration if t_end is None else float(t_end)
    return sample_distances(
        checker, trajectory, tolerance=tolerance, t_start=t_start, t_end=t_end,
        initial_samples=initial_samples, max_samples=max_samples, seed=seed, sufficient=sufficient, max_gap=max_gap,
        reach=_box_reach(checker, trajectory, t_start, t_end),
    )


def local_minima(samples: DistanceSamples, level: float, most: int = 8) -> np.ndarray:
    """Times [s] of the sampled minimum distance's local minima below ``level`` [m], the ``most`` lowest first."""
    d = np.where(samples.exact, samples.distances, np.inf).min(axis=1)
    is_min = d < level
    is_min[1:] &= d[1:] <= d[:-1]
    is_min[:-1] &= d[:-1] <= d[1:]
    k = is_min.nonzero()[0]
    return samples.t[k[np.argsort(d[k], kind="stable")[:most]]]


def _box_reach(checker: DistanceModel, trajectory: Trajectory, t_start: float, t_end: float) -> np.ndarray | None:
    """The reach over the box of configurations the trajectory visits on ``[t_start, t_end]``, if it lowers the
    speed bound Σ_j R_j max|q̇_j| by at least ``_BOX_REACH_GAIN`` (a slightly tighter bound saves no samples)."""
    if checker.n_obstacles == 0:
        return None
    reach = checker.reach_within(*trajectory.position_range(t_start, t_end))
    speed = trajectory.velocity_bound()
    return reach if float(reach @ speed) < (1.0 - _BOX_REACH_GAIN) * float(checker.reach @ speed) else None


def sample_distances(
    checker: DistanceModel,
    trajectory: Trajectory,
    *,
    tolerance: float = 2.5e-4,
    level: float | None = None,
    t_start: float = 0.0,
    t_end: float | None = None,
    initial_samples: int = 33,
    max_samples: int = 200_000,
    min_step: float = 0.0,
    seed: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    sufficient: float = -np.inf,
    max_gap: float | None = None,
    reach: np.ndarray | None = None,
) -> DistanceSamples:
    """Adaptive distance samples whose interval bounds are all within ``tolerance`` of a level.

    Intervals are bisected while their lower bound is below ``level − tolerance`` (``level`` defaults to the sampled
    minimum, giving a tight certificate), except intervals shorter than ``min_step`` and, with a ``level``, intervals
    with an end below it: those lie in a stretch that is too close anyway, which the samples locate to within one
    interval (refining where the distance crosses the level would only pin the crossing down, at ~2 tolerance / L
    per step). Without a ``level``, ``sufficient`` and ``max_gap`` loosen the target as in :func:`certify`.
    ``reach`` replaces ``checker.reach`` (it must bound the reach over the configurations the trajectory visits
    between ``t_start`` and ``t_end``, as ``checker.reach_within(*trajectory.position_range(t_start, t_end))``).

    Returns:
        The samples.
    """
    t_end = trajectory.duration if t_end is None else float(t_end)
    gap = tolerance if max_gap is None else max(float(max_gap), tolerance)
    n_obstacles = checker.n_obstacles
    t = np.linspace(t_start, t_end, max(2, int(initial_samples)))
    if n_obstacles == 0:
        return DistanceSamples(t, np.full((len(t), 0), np.inf), np.zeros(len(t) - 1), np.zeros((len(t), 0), bool))
    reach = checker.reach if reach is None else reach
    accelerations = _Accelerations(trajectory, reach)
    if seed is None:
        d, speed = _evaluate(checker, trajectory, t)
        exact = np.ones(d.shape, dtype=bool)
    else:
        t_seed, d_seed, exact_seed = (np.asarray(x) for x in seed)
        keep = (t_seed >= t_start) & (t_seed <= t_end)
        t_seed, d_seed, exact_seed = t_seed[keep], d_seed[keep], exact_seed[keep]
        ends = np.array([x for x in (t_start, t_end) if not np.any(np.abs(t_seed - x) <= 1e-12)])
        d_ends, _ = _evaluate(checker, trajectory, ends) if ends.size else (np.zeros((0, n_obstacles)), None)
        t = np.concatenate([t_seed, ends])
        order = np.argsort(t, kind="stable")
        t = t[order]
        d = np.concatenate([d_seed, d_ends])[order]
        exact = np.concatenate([exact_seed, np.ones(d_ends.shape, dtype=bool)])[order]
        unique = np.concatenate([[True], (t[1:] - t[:-1]) > 1e-12])
        t, d, exact = t[unique], d[unique], exact[unique]
        speed = np.abs(trajectory.positions_velocities(t)[1])

    def goal(sampled: float) -> tuple[float, float]:
        """The reference level and the target every interval's bound must reach."""
        reference = sampled if level is None else level
        target = reference - tolerance
        if level is None:  # see certify(): bounds need reach ``sufficient`` only, within ``max_gap``
            target = max(sampled - gap, min(target, sufficient + _DISTANCE_ACCURACY))
        return reference, target

    strays = seed is not None
    while True:
        dmin = d.min(axis=1)
        h, lipschitz, lower = _interval_bounds(t, dmin[:, None], speed, reach, accelerations.global_bound,
                                               getattr(checker, "obstacle_speed", 0.0), accelerations.reach_sum(t))
        reference, target = goal(np.where(exact, d, np.inf).min())
        if strays:
            # a bound (not a distance) below the target is itself what the certificate would report: compute it.
            # Only the seed can hold such bounds: the target never rises (the sampled minimum never does), and
            # the bounds this loop adds are above the reference
            stray = ~exact & (d < target)
            if stray.any():
                rows = stray.any(axis=1).nonzero()[0]
                _compute(checker, trajectory, t, d, exact, rows, stray[rows])
                continue
            strays = False
        fail = lower[:, 0] < target
        if level is not None:
            fail &= (dmin[:-1] >= level) & (dmin[1:] >= level)
        if min_step > 0.0:
            fail &= h > min_step
        if not fail.any() or len(t) >= max_samples:
            return DistanceSamples(t, d, lipschitz, exact)
        idx = fail.nonzero()[0]
        # an interval may fail only because an end holds a lower bound instead of a distance: compute those
        # exactly first (bisecting could never fix them, the bounds would stay). Only a bound at or below the
        # end's smallest computed distance, and below what the interval needs at that end given the other end's
        # (``2 target + L h − dmin_other``: the other end only rises), can be what holds the interval down.
        loose = idx[:0]
        if not (exact[idx].all() and exact[idx + 1].all()):
            needed = 2.0 * target + lipschitz[idx] * h[idx]
            cut = np.full(len(t), -np.inf)
            np.maximum.at(cut, idx, needed - dmin[idx + 1])
            np.maximum.at(cut, idx + 1, needed - dmin[idx])
            ends = (cut > -np.inf).nonzero()[0]
            d_ends, exact_ends = d[ends], exact[ends]
            holding = ~exact_ends & (d_ends <= np.where(exact_ends, d_ends, np.inf).min(axis=1)[:, None]) \
                & (d_ends < cut[ends][:, None])
            loose = ends[holding.any(axis=1)]
        if loose.size:
            _compute(checker, trajectory, t, d, exact, loose, holding[holding.any(axis=1)])
            # the exact values only raise these intervals' bounds (and may lower the sampled minimum, hence the
            # target): re-assess the failing ones in place rather than in a whole new round
            dmin[loose] = d[loose].min(axis=1)
            reference, target = goal(np.where(exact, d, np.inf).min())
            idx = idx[0.5 * (dmin[idx] + dmin[idx + 1] - lipschitz[idx] * h[idx]) < target]
            if not idx.size:
                continue
        # split each failing interval into as many pieces as its Lipschitz bound says it needs (at least 2), so
        # that few refinement rounds are needed: L h' / 2 <= (d_a + d_b) / 2 − target, with a safety factor as
        # the distance inside is usually lower than at the ends (a round costs the bookkeeping of ~60 queries)
        slack = 0.5 * (dmin[idx] + dmin[idx + 1]) - target
        needed = np.ceil(_SPLIT_SAFETY * h[idx] * lipschitz[idx] / (2.0 * np.maximum(slack, 1e-300)))
        pieces = np.minimum(np.where(slack > 0.0, np.maximum(needed, 2.0), 2.0), _MAX_PIECES).astype(int)
        if min_step > 0.0:
            pieces = np.minimum(pieces, np.maximum(2, (h[idx] / min_step).astype(int)))
        owner = np.repeat(idx, pieces - 1)
        # fractions 1/p, 2/p, …, (p−1)/p of each owner interval, vectorised
        first = np.repeat(np.cumsum(pieces - 1) - (pieces - 1), pieces - 1)
        frac = (np.arange(len(owner)) - first + 1) / np.repeat(pieces, pieces - 1)
        t_new = t[owner] + frac * h[owner]
        # an obstacle whose distance is guaranteed to stay well above the reference there is only bounded
        reach_a = frac * h[owner]
        reach_b = (1.0 - frac) * h[owner]
        bound = np.maximum(d[owner] - (lipschitz[owner] * reach_a)[:, None], d[owner + 1] - (lipschitz[owner] * reach_b)[:, None])
        need = bound < reference + _LAZY_MARGIN
        d_new, speed_new = _evaluate(checker, trajectory, t_new, bound, need)
        t = np.concatenate([t, t_new])
        order = np.argsort(t, kind="stable")
        t = t[order]
        d = np.concatenate([d, d_new])[order]
        exact = np.concatenate([exact, need])[order]
        speed = np.concatenate([speed, speed_new])[order]


class _Accelerations:
    """Bounds on ``|q̈_j|`` per interval ``[t_k, t_k+1]`` of the sample times.

    A window's bump moves the joints only inside the window: its acceleration term (``Window.acceleration_bound``)
    counts on the intervals that overlap it, not everywhere (one short window, whose term ~1/T'² is large, would
    otherwise make every interval of the trajectory need a short step). The segments' term is the trajectory's
    without windows (:meth:`Trajectory.acceleration_bound` less the windows' terms). The one global bound serves every
    interval when the windows' terms are less than :data:`_WINDOW_ACC_GAIN` of ``Σ_j reach_j A_j`` (a slightly
    tighter bound saves no samples), without windows, and for trajectories that are not a :class:`Trajectory`
    (e.g. a spliced reference).
    """

    def __init__(self, trajectory: Trajectory, reach: np.ndarray) -> None:
        windows = trajectory.windows if isinstance(trajectory, Trajectory) else ()
        self.global_bound = trajectory.acceleration_bound()
        self.windows = False
        if not windows:
            return
        self.bumps = np.array([w.acceleration_bound for w in windows])  # (n_windows, nq)
        self._bumps_reach = self.bumps @ reach
        if float(self._bumps_reach.sum()) < _WINDOW_ACC_GAIN * float(self.global_bound @ reach):
            return
        self.windows = True
        # the segments' term: the global bound (segments + every window, summed in floating point) less the
        # windows' terms, plus the rounding of those sums (<= 2 (k + 1) eps · global for k windows, doubled here):
        # the same bound as the trajectory's without windows, without building that trajectory
        rounding = 4.0 * (len(windows) + 1) * np.finfo(float).eps * self.global_bound
        self.segments = np.maximum(self.global_bound - self.bumps.sum(axis=0), 0.0) + rounding
        self.starts = np.array([w.t_start for w in windows])
        self.ends = np.array([w.t_end for w in windows])
        self._segments_reach = float(self.segments @ reach)

    def _ranges(self, t: np.ndarray):
        """Per window, the intervals ``k`` of ``t`` it overlaps (closed: an interval touching a window's end counts
        it; the bound only grows): ``t[k] <= end`` and ``t[k + 1] >= start``, a contiguous range as ``t`` is
        sorted."""
        first = np.maximum(np.searchsorted(t, self.starts, side="left") - 1, 0).tolist()
        stop = np.minimum(np.searchsorted(t, self.ends, side="right"), len(t) - 1).tolist()
        return zip(first, stop)

    def per_interval(self, t: np.ndarray) -> np.ndarray:
        """The bound on each interval of ``t`` ``(n,)`` [s] → ``(n − 1, nq)`` [rad/s²]."""
        if not self.windows:
            return np.broadcast_to(self.global_bound, (len(t) - 1, len(self.global_bound))).copy()
        out = np.tile(self.segments, (len(t) - 1, 1))
        for (first, stop), bump in zip(self._ranges(t), self.bumps):
            out[first:stop] += bump
        return out

    def reach_sum(self, t: np.ndarray) -> np.ndarray | None:
        """``Σ_j reach_j A_j`` on each interval of ``t`` (the ``reach`` given on construction), or None when the
        global bound serves every interval."""
        if not self.windows:
            return None
        out = np.full(len(t) - 1, self._segments_reach)
        for (first, stop), bump in zip(self._ranges(t), self._bumps_reach.tolist()):
            out[first:stop] += bump
        return out


def certificate_from(samples: DistanceSamples) -> Certificate:
    """Turn adaptive samples into a certificate (valid whatever the sampling; tight if the sampling was)."""
    t, d = samples.t, samples.distances
    if d.shape[1] == 0:
        return Certificate(np.inf, np.inf, 0.0, np.zeros(0), np.zeros(0), 0)
    h = t[1:] - t[:-1]
    lower = 0.5 * (d[:-1] + d[1:] - (samples.speed_bound * h)[:, None])
    per_obstacle_lower = np.minimum(lower.min(axis=0), d.min(axis=0))
    d_exact = np.where(samples.exact, d, np.inf)
    dmin = d_exact.min(axis=1)
    k = int(np.argmin(dmin))
    # Coal's GJK/EPA pairs (boxes, cylinders, hulls) are accurate to ~1e-6 m (measured up to 1.05e-6 m too large)
    per_obstacle_lower = per_obstacle_lower - _DISTANCE_ACCURACY
    return Certificate(
        lower_bound=float(per_obstacle_lower.min()),
        sampled_min=float(dmin[k]),
        t_min=float(t[k]),
        obstacle_lower_bound=per_obstacle_lower,
        obstacle_sampled_min=d_exact.min(axis=0),
        samples=len(t),
    )
