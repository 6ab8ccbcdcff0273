"""The global route's checks (issue 18): which configurations and straight joint-space motions are valid on
cfpath's distance model, and the deterministic shortcutter (:mod:`cfpath.planning.global_route` uses both).

* **Motions** (straight joint-space segments q(s) = a + s (b − a), s ∈ [0, 1]) are checked by *conservative
  advancement*, per column (an obstacle, or a self-collision pair): the distance of column o changes by at most
  ``L_o = Σ_j m_oj R_j |b_j − a_j|`` per unit of s (R: the distance model's per-joint reach over the segment's
  bounding box, ``reach_within``; m_o: all joints for an obstacle, the joints between its two links for a self pair,
  whose distance the other joints do not change), so a distance d_o measured at s
  keeps obstacle o at least ``clearance`` away on ``[s − r, s + r]``, ``r = (d_o − clearance) / L`` (both sides: the
  bound holds along the whole segment). Each column keeps a list of uncovered gaps; the next evaluations of a gap
  are placed 0.8 of the column's last radius past its start and then a guessed diameter apart (up to four points in
  one query of the distance model), so that each covers up to twice what a step of one-sided advancement covers (on
  8 fresh arm6, 6 UR5 and 5 Panda clutter-30 scenes: 30–35 % fewer evaluations, search + shortcut 38–55 % faster,
  the same routes). A motion is accepted when every obstacle's intervals cover the segment, and rejected
  as soon as one evaluation is closer than ``clearance + padding`` (so each evaluation covers at least padding / L, and
  every sampled configuration of an accepted motion is valid). A new configuration's columns are evaluated one by
  one and the first below its threshold refuses it (the column that refused last goes first): 3–12 % fewer
  evaluations on fresh clutter scenes, the same routes. An accepted segment therefore provably keeps every
  obstacle at least ``clearance`` away over its whole continuous length — no resolution to tune: far from obstacles
  one evaluation covers a long segment, near them the steps shrink. The certificate of the trajectory built on the
  route (:func:`cfpath.planning.global_route.plan_through`) is what guarantees the clearance of the timed motion.
* **Shortcutting** is deterministic (OMPL's ``PathSimplifier`` draws random shortcuts): greedily, from each kept
  waypoint the farthest later one reachable by a valid straight segment; then a few rounds that pull each via
  towards the midpoint of its neighbours (fractions 1, ½, ¼, else joint by joint: the joints the obstacles do not
  constrain, often the wrist, stop wandering), split every segment in four and shortcut greedily again (the path never
  lengthens). On the benchmark scenes the joint-by-joint pull halves the route's length.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Callable

import numpy as np

__all__ = ["Validity", "gravity_work", "path_length", "shortcut"]

#: Where an evaluation of a motion check is placed past the start of its gap, in radii of the last evaluation.
_LEAP = 0.8
#: Evaluations of one gap placed in one distance query (two-sided checks).
_BATCH = 4


class Validity:
    """Configuration and straight-motion validity on the distance model (see the module docstring).

    Per-call state only (a cache of the distances of the configurations already evaluated in full, counters).
    """

    def __init__(self, model, clearance: float, padding: float | np.ndarray, two_sided: bool = True) -> None:
        self.model = model
        # a new configuration is refused at its first column below threshold (not for a timed model)
        self.early_exit = not getattr(model, "timed", False)
        self.two_sided = two_sided
        self.clearance = clearance
        self.n_obstacles = int(model.n_obstacles)
        # per column, the distance every evaluation must keep [m]: clearance + that column's padding
        self.thresholds = clearance + np.broadcast_to(np.asarray(padding, dtype=float), (self.n_obstacles,))
        # the joints that move each column: all of them for an obstacle, the joints between its links for a self
        # pair (its distance changes through those only), so a self pair's steps are not held back by the others
        columns = getattr(model, "columns", ())
        nv = int(model.model.nv)
        masks = [getattr(c, "joint_mask", None) for c in columns] if len(columns) == self.n_obstacles else []
        self.masks = np.array([np.ones(nv) if m is None else np.asarray(m, dtype=float) for m in masks]
                              ) if masks else np.ones((self.n_obstacles, nv))
        self.evaluations = 0
        self._cache: dict[bytes, np.ndarray] = {}
        self._invalid: set[bytes] = set()
        # the order in which a new configuration's columns are evaluated: the column that refused one last, first
        self._order = list(range(self.n_obstacles))

    def distances(self, q: np.ndarray) -> np.ndarray:
        """Distance to each obstacle at ``q`` [m] (cached per configuration)."""
        key = q.tobytes()
        d = self._cache.get(key)
        if d is None:
            d = np.asarray(self.model.distances(q), dtype=float)
            self.evaluations += self.n_obstacles
            self._cache[key] = d
        return d

    def _checked(self, q: np.ndarray) -> np.ndarray | None:
        """Every column's distance at ``q`` [m] if each keeps its threshold, else None: the columns are evaluated one
        by one, the one that refused the last refused configuration first, and the first column below its threshold
        ends the evaluation (in clutter most of RRT-Connect's new configurations are refused, by few columns).
        Both answers are cached per configuration."""
        key = q.tobytes()
        d = self._cache.get(key)
        if d is not None:
            return d if bool(np.all(d >= self.thresholds)) else None
        if key in self._invalid:
            return None
        if not self.early_exit:
            d = self.distances(q)
            return d if bool(np.all(d >= self.thresholds)) else None
        column, threshold = self.model.distance_column, self.thresholds
        out = np.empty(self.n_obstacles)
        row = q[None, :]
        for k, o in enumerate(self._order):
            out[o] = column(row, o)[0]
            if out[o] < threshold[o]:
                self.evaluations += k + 1
                self._invalid.add(key)
                if k:
                    self._order.insert(0, self._order.pop(k))
                return None
        self.evaluations += self.n_obstacles
        self._cache[key] = out
        return out

    def state(self, q: np.ndarray) -> bool:
        """Every obstacle at least ``clearance + padding`` away."""
        return self.n_obstacles == 0 or self._checked(q) is not None

    def motion(self, a: np.ndarray, b: np.ndarray) -> bool:
        """The straight segment a → b keeps every obstacle at least ``clearance`` away (and ``b`` is valid)."""
        if self.n_obstacles == 0:
            return True
        d_b = self._checked(b)
        if d_b is None:
            return False
        d_a = self._checked(a)
        if d_a is None:
            return False
        delta = b - a
        reach = np.asarray(self.model.reach_within(np.minimum(a, b), np.maximum(a, b)), dtype=float)
        # per column, a bound on its distance's change per unit of s [m] (the motion of the robot points it sees)
        rates = self.masks @ (reach * np.abs(delta))
        if not np.any(rates > 0.0):
            return True
        c = self.clearance
        with np.errstate(divide="ignore"):
            covered = np.where(rates > 0.0, (d_a - c) / rates, np.inf).tolist()  # column o keeps c on [0, covered]
            tail = np.where(rates > 0.0, 1.0 - (d_b - c) / rates, -np.inf).tolist()  # ... and on [tail, 1]
        lipschitz = rates.tolist()
        column = self.model.distance_column
        threshold = self.thresholds.tolist()
        if not self.two_sided:
            return self._advance(a, delta, covered, tail, lipschitz, column, threshold)
        # the open gaps (start, end, column, the radius guess), lowest start first (ties by column: deterministic)
        heap = [(s, tail[o], o, s) for o, s in enumerate(covered) if s < tail[o]]
        heapq.heapify(heap)
        batch = _BATCH
        while heap:
            lo, hi, o, guess = heapq.heappop(heap)
            # one evaluation keeps column o at least c away on [x - r, x + r] (r = (d - c) / L): placed a guessed
            # radius past the gap's start (the last radius of this column), it covers up to twice what a step of
            # one-sided advancement covers; up to ``batch`` such points, a guessed diameter apart, in one query
            step = _LEAP * guess
            xs = [lo + min(step, 0.5 * (hi - lo))]
            while len(xs) < batch and xs[-1] + 2.0 * step < hi:
                xs.append(xs[-1] + 2.0 * step)
            ds = column(a[None, :] + np.array(xs)[:, None] * delta[None, :], o).tolist()
            self.evaluations += len(xs)
            r = guess
            for x, d in zip(xs, ds, strict=True):
                if d < threshold[o]:
                    return False
                r = (d - c) / lipschitz[o]
                if x - r > lo:
                    heapq.heappush(heap, (lo, x - r, o, r))
                lo = max(lo, x + r)
            if lo < hi:
                heapq.heappush(heap, (lo, hi, o, r))
        return True

    def _advance(self, a, delta, covered, tail, lipschitz, column, threshold) -> bool:
        """One-sided conservative advancement (each evaluation steps past the last covered point; the A/B
        reference of the two-sided placement, ``two_sided=False``)."""
        c = self.clearance
        heap = [(s, o) for o, s in enumerate(covered) if s < tail[o]]
        heapq.heapify(heap)
        while heap:
            s, o = heap[0]
            d = float(column((a + s * delta)[None, :], o)[0])
            self.evaluations += 1
            if d < threshold[o]:
                return False
            s += (d - c) / lipschitz[o]
            if s < tail[o]:
                heapq.heapreplace(heap, (s, o))
            else:
                heapq.heappop(heap)
        return True


def path_length(p: np.ndarray) -> float:
    """Euclidean joint-space length of the polyline ``p`` ``(k, nq)`` [rad]."""
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def gravity_work(robot, p: np.ndarray, samples: int = 16) -> float:
    """Quasi-static work of the polyline ``p`` ``(k, nq)`` [J]: ``Σ_j ∫ |g_j(q)| |dq_j|`` along it (g: the
    generalised gravity, midpoint rule with ``samples`` points per segment).

    The energy the benchmarks measure (``∫ Σ_j |τ_j q̇_j| dt``, drives that do not regenerate) tends to it when the
    motion is slow, whatever its timing (a rest-to-rest segment's joint velocities keep their sign): lifting a link
    and lowering it again both cost. On the arm6 routes of ``bench_global`` it is within 0–10 % of the tracked energy
    at their 10 s duration, except where the trajectory keeps moving through its vias.
    """
    s = (np.arange(samples) + 0.5) / samples
    work = 0.0
    for a, b in itertools.pairwise(p):
        delta = b - a
        for x in s:
            g = robot.gravity(a + x * delta)
            work += float(np.abs(g * delta).sum()) / samples
    return work


def shortcut(points: np.ndarray, valid: Callable[[np.ndarray, np.ndarray], bool], rounds: int = 3,
              split: int = 4) -> np.ndarray:
    """Deterministic shortcutting (see the module docstring); ``valid(a, b)`` checks a straight motion.

    Greedy farthest-reachable first; then per round, each via pulled towards its neighbours' midpoint (if no
    fraction is valid, joint by joint onto it), every segment
    split into ``split`` equal parts and the greedy pass again (it then shortcuts between points inside segments).
    No step lengthens the path (a chord is never longer than the polyline it replaces, and the pull moves a via
    along a convex function of its position towards its minimum); rounds stop when the length stops falling.
    """

    def greedy(p: np.ndarray) -> np.ndarray:
        keep = [0]
        i = 0
        while i < len(p) - 1:
            j = len(p) - 1
            while j > i + 1 and not valid(p[i], p[j]):
                j -= 1
            keep.append(j)
            i = j
        return p[keep]

    def pull(p: np.ndarray) -> np.ndarray:
        p = p.copy()
        for k in range(1, len(p) - 1):
            mid = 0.5 * (p[k - 1] + p[k + 1])
            for fraction in (1.0, 0.5, 0.25):
                candidate = p[k] + fraction * (mid - p[k])
                if valid(p[k - 1], candidate) and valid(candidate, p[k + 1]):
                    p[k] = candidate
                    break
            else:  # joint by joint: joints the obstacles do not constrain (often the wrist) stop wandering
                for j in range(p.shape[1]):
                    if p[k, j] == mid[j]:
                        continue
                    candidate = p[k].copy()
                    candidate[j] = mid[j]
                    if valid(p[k - 1], candidate) and valid(candidate, p[k + 1]):
                        p[k] = candidate
        return p

    def densify(p: np.ndarray) -> np.ndarray:
        f = np.arange(split)[:, None] / split
        parts = [p[i] + f * (p[i + 1] - p[i]) for i in range(len(p) - 1)]
        return np.vstack([*parts, p[-1:]])

    p = greedy(np.array(points, dtype=float))
    for _ in range(rounds):
        if len(p) <= 2:
            break
        before = path_length(p)
        p = greedy(densify(pull(p)))
        if path_length(p) > before - 1e-6 * max(before, 1.0):
            break
    return p
