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
* the signed distance is 1-Lipschitz in the points' motion, so each column's ``|ḋ_c| <= L_kc = Σ_j W_cj (…) + s_c``
  on the interval, and ``min d_c >= (d_c(t_k) + d_c(t_k + h) − L_kc h) / 2`` there: ``W_c`` is the reach on the
  joints that move the column's points relative to each other (every joint for an obstacle, those between its
  links for a self pair) and ``s_c`` the speed bound of the column's own moving obstacle (0 if it stands still),
  see :mod:`cfpath.planning.certify_bounds`.

Moving obstacles (:mod:`cfpath.geometry.moving`) are placed at each sample's time; the distance is 1-Lipschitz in
the motion of both sides, so with their speed in ``L_kc`` the bound holds over continuous time for the predicted
motion of the obstacles.

Intervals where a column's bound is not good enough are split, into as many pieces as the columns that fall short
need (conservative advancement in time, per column): far from obstacles the intervals stay long, near them they
shrink until the bound is within ``tolerance`` of the sampled minimum. The result
is a guaranteed lower bound on the minimum distance over the whole continuous trajectory. At the new samples, an
obstacle whose distance the neighbouring samples already guarantee to be far above the level is not queried: the
guaranteed lower bound stands in for it, which keeps every bound valid and makes far obstacles nearly free.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..geometry.distance import DistanceModel
from ..trajectory import Trajectory
from .certify_bounds import AccelerationBounds, ColumnRates
from .certify_bounds import box_reach as _box_reach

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


class DistanceSamples(NamedTuple):
    """Distances at sample times.

    Attributes:
        t: Sample times ``(n,)`` [s], increasing.
        distances: Distance to each obstacle ``(n, n_obstacles)`` [m], exact where ``exact`` is true and a
            guaranteed lower bound elsewhere.
        speed_bound: A bound on every column's rate on each interval ``(n − 1,)`` [m/s] (the largest of
            ``column_speed``).
        exact: Which entries of ``distances`` were computed ``(n, n_obstacles)``; far obstacles are only bounded.
        column_speed: Each column's own bound ``L_kc`` ``(n − 1, n_obstacles)`` [m/s] (see the module docstring),
            or None: ``speed_bound`` for every column.
    """

    t: np.ndarray
    distances: np.ndarray
    speed_bound: np.ndarray
    exact: np.ndarray
    column_speed: np.ndarray | None = None

    @property
    def rates(self) -> np.ndarray:
        """Each column's speed bound on each interval ``(n − 1, n_obstacles)`` [m/s] (``column_speed``, or
        ``speed_bound`` broadcast to every column)."""
        return self.speed_bound[:, None] if self.column_speed is None else self.column_speed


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
    accelerations = AccelerationBounds(trajectory, reach)
    rates = ColumnRates(checker, reach)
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
        h, lipschitz, lower = rates.interval_bounds(t, d, speed, accelerations)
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
        short = lower < target  # (interval, column): the columns whose bound falls short there
        fail = short.any(axis=1)
        if level is not None:
            dmin = d.min(axis=1)
            fail &= (dmin[:-1] >= level) & (dmin[1:] >= level)
        if min_step > 0.0:
            fail &= h > min_step
        if not fail.any() or len(t) >= max_samples:
            return DistanceSamples(t, d, lipschitz.max(axis=1), exact, lipschitz)
        idx = fail.nonzero()[0]
        short = short[idx]
        # a column may fall short only because an end holds a lower bound instead of a distance: compute those
        # exactly first (bisecting could never fix them, the bounds would stay)
        loose_a, loose_b = short & ~exact[idx], short & ~exact[idx + 1]
        if loose_a.any() or loose_b.any():
            which = np.zeros(d.shape, dtype=bool)
            which[idx] = loose_a
            which[idx + 1] |= loose_b
            rows = which.any(axis=1).nonzero()[0]
            _compute(checker, trajectory, t, d, exact, rows, which[rows])
            # the exact values only raise these intervals' bounds (and may lower the sampled minimum, hence the
            # target): re-assess the failing ones in place rather than in a whole new round
            reference, target = goal(np.where(exact, d, np.inf).min())
            lower[idx] = 0.5 * (d[idx] + d[idx + 1] - lipschitz[idx] * h[idx, None])
            short = np.less(lower[idx], target)
            keep = short.any(axis=1)
            idx, short = idx[keep], short[keep]
            if not idx.size:
                continue
        # split each failing interval into as many pieces as its columns' Lipschitz bounds say they need (at least
        # 2), so that few refinement rounds are needed: L h' / 2 <= (d_a + d_b) / 2 − target, with a safety factor
        # as the distance inside is usually lower than at the ends (a round costs the bookkeeping of ~60 queries)
        slack = 0.5 * (d[idx] + d[idx + 1]) - target
        needed = np.ceil(_SPLIT_SAFETY * h[idx, None] * lipschitz[idx] / (2.0 * np.maximum(slack, 1e-300)))
        needed = np.where(slack > 0.0, np.maximum(needed, 2.0), 2.0)
        pieces = np.minimum(np.where(short, needed, 2.0).max(axis=1), _MAX_PIECES).astype(int)
        if min_step > 0.0:
            pieces = np.minimum(pieces, np.maximum(2, (h[idx] / min_step).astype(int)))
        owner = np.repeat(idx, pieces - 1)
        # fractions 1/p, 2/p, …, (p−1)/p of each owner interval, vectorised
        first = np.repeat(np.cumsum(pieces - 1) - (pieces - 1), pieces - 1)
        frac = (np.arange(len(owner)) - first + 1) / np.repeat(pieces, pieces - 1)
        t_new = t[owner] + frac * h[owner]
        # a column whose distance is guaranteed to stay well above the reference there is only bounded
        reach_a = (frac * h[owner])[:, None]
        reach_b = ((1.0 - frac) * h[owner])[:, None]
        rate = lipschitz[owner]
        bound = np.maximum(d[owner] - rate * reach_a, d[owner + 1] - rate * reach_b)
        need = bound < reference + _LAZY_MARGIN
        d_new, speed_new = _evaluate(checker, trajectory, t_new, bound, need)
        t = np.concatenate([t, t_new])
        order = np.argsort(t, kind="stable")
        t = t[order]
        d = np.concatenate([d, d_new])[order]
        exact = np.concatenate([exact, need])[order]
        speed = np.concatenate([speed, speed_new])[order]


def certificate_from(samples: DistanceSamples) -> Certificate:
    """Turn adaptive samples into a certificate (valid whatever the sampling; tight if the sampling was)."""
    t, d = samples.t, samples.distances
    if d.shape[1] == 0:
        return Certificate(np.inf, np.inf, 0.0, np.zeros(0), np.zeros(0), 0)
    h = t[1:] - t[:-1]
    lower = 0.5 * (d[:-1] + d[1:] - samples.rates * h[:, None])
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
