"""Self-collision in the planner: the scene the planner's stages see (obstacle columns, then one robot–robot column
per self-collision link pair) and the translation of its results and errors back to true distances.

The stages (scan, encounters, windows, certificate) keep one clearance ``c`` for every column: a self column of
true distance ``d`` and required distance ``c_self`` is reported to them as ``d + c − c_self``
(:meth:`~cfpath.geometry.distance.DistanceModel.affine`), which is ``>= c`` exactly when ``d >= c_self``, with the
same gradient and the same speed bound as an obstacle's distance (rate 1: see :mod:`cfpath.geometry.self_columns`).
The reach and every obstacle column are then those of the obstacle-only model: plans whose self pairs stay far
from contact keep their windows (the self columns are bounded in configuration space by the scan, not queried,
where the bounds keep them far above the clearance, and the window solver checks an unserved self column only at
an amplitude it would return), up to the order of Coal's warm-started queries (~1e-6 m on GJK pairs).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import PlanningError
from ..geometry.distance import DistanceModel
from ..geometry.scene import Scene
from ..geometry.self_columns import planning_map
from ..model import Robot
from .certify import Certificate, DistanceSamples, certificate_from

__all__ = ["PlanningScene", "check_self_clear", "end_distances", "named_link", "planning_scene", "scan_seed"]


class PlanningScene:
    """What the planner's stages use of a scene (``names``, ``checker(robot)``, ``len``), with the self columns.

    Attributes:
        scene: The user's scene.
        names: Every column's name (the obstacles', then ``"link_a/link_b"`` per self pair).
        n_scene: Number of obstacle columns (the first ones).
        model: The distance model the stages see (self columns mapped, see the module docstring).
        scale: Per column, the map's scale (1 for obstacles).
        offset: Per column, the map's offset [m] (0 for obstacles).
    """

    def __init__(self, scene: Scene, model: DistanceModel, scale: np.ndarray, offset: np.ndarray) -> None:
        self.scene, self.model = scene, model
        self.obstacles = scene.obstacles
        self.names: tuple[str, ...] = model.names
        self.n_scene = len(scene)
        self.scale, self.offset = scale, offset

    def __len__(self) -> int:
        return len(self.names)

    def checker(self, robot: Robot) -> DistanceModel:
        """The mapped model (the robot is the plan's)."""
        return self.model

    def true_distance(self, o: int, value: float) -> float:
        """Column ``o``'s true distance [m] from the value the stages saw."""
        return (value - float(self.offset[o])) / float(self.scale[o])

    def results(self, cert: Certificate, samples: DistanceSamples | None
                ) -> tuple[Certificate, float, dict[str, float]]:
        """The obstacles' certificate (as without self columns), the certified self clearance [m] and, per self
        pair, its smallest sampled distance [m]."""
        n = self.n_scene
        if samples is None or len(self.names) == n:
            return cert, math.inf, {}
        speed = None if samples.column_speed is None else samples.column_speed[:, :n]
        obstacles = certificate_from(DistanceSamples(samples.t, samples.distances[:, :n], samples.speed_bound,
                                                     samples.exact[:, :n], speed))
        if n:  # the sample count stays that of the whole certificate
            obstacles = obstacles._replace(samples=cert.samples)
        else:
            obstacles = Certificate(math.inf, math.inf, cert.t_min, np.zeros(0), np.zeros(0), cert.samples)
        lower = (cert.obstacle_lower_bound[n:] - self.offset[n:]) / self.scale[n:]  # true distances
        sampled = (cert.obstacle_sampled_min[n:] - self.offset[n:]) / self.scale[n:]
        return obstacles, float(lower.min()), dict(zip(self.names[n:], sampled.tolist()))

    def translated(self, error: PlanningError, self_clearance: float) -> PlanningError:
        """A clearance error about a self column, restated in true distances (others unchanged)."""
        if error.obstacle not in self.names[self.n_scene:]:
            return error
        o = self.names.index(error.obstacle)
        a, b = error.obstacle.split("/", 1)
        amount = None if error.amount is None else float(error.amount) / float(self.scale[o])
        gap = "" if amount is None else (f" within {self_clearance - amount:.4g} m of each other, closer than the "
                                         f"self clearance {self_clearance:.4g} m by {amount:.3g} m")
        return PlanningError(f"no trajectory found that keeps links {a!r} and {b!r} apart: the closest layout brings "
                             f"them{gap} (self-collision)",
                             constraint="clearance", obstacle=error.obstacle, amount=amount, link=a)


def planning_scene(robot: Robot, scene: Scene, clearance: float, self_clearance: float | None
                   ) -> PlanningScene | None:
    """The scene with self columns for a plan, or None if there are none (``self_clearance`` None, or no pairs)."""
    if self_clearance is None or not robot.self_collision_pairs:
        return None
    model = scene.distance_model(robot, self_collision=True)
    kinds = tuple(c.kind for c in model.columns)
    scale, offset = planning_map(kinds, clearance, self_clearance)
    return PlanningScene(scene, model.affine(scale, offset), scale, offset)


def end_distances(checker: DistanceModel, points: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Every column's distance at each of ``points`` ``(k, nq)`` [rad] (start, vias, goal), the moving obstacles at
    ``times`` ``(k,)`` [s] → ``(k, n_obstacles)`` [m] (what the planner's stages see: self columns mapped)."""
    points = np.asarray(points, dtype=float)
    out = np.empty((len(points), checker.n_obstacles))
    block = getattr(checker, "block_columns", [])
    need = None
    if block:  # the self columns: one query per configuration for all of them
        need = np.ones(out.shape, dtype=bool)
        need[:, block] = False
        checker.fill_block(points, out)
    checker.fill(points, out, need, np.asarray(times, dtype=float) if checker.timed else None)
    return out


#: [m] a mapped self column within this of the clearance at a labelled configuration is checked by the robot's own
#: self-collision check (the columns' GJK warm start may differ from its fresh one by ~1e-6 m)
END_CHECK_MARGIN = 1e-4


def check_self_clear(robot: Robot, labelled, self_clearance: float, stages: PlanningScene | None = None,
                     distances: np.ndarray | None = None) -> None:
    """Raise ``PlanningError(constraint="self_collision")`` naming both links and the depth if a labelled
    configuration (start, via, goal) has a self-collision pair closer than ``self_clearance`` [m].

    With ``stages`` and ``distances`` (each configuration's row of :func:`end_distances` on ``stages.model``), only
    the configurations whose mapped self columns come within :data:`END_CHECK_MARGIN` of the clearance are checked
    again (the others are clear by that margin)."""
    if not robot.self_collision_pairs:
        return
    for k, (label, q) in enumerate(labelled):
        if stages is not None and distances is not None:
            n = stages.n_scene
            true = (distances[k, n:] - stages.offset[n:]) / stages.scale[n:]
            if not true.size or true.min() >= self_clearance + END_CHECK_MARGIN:
                continue
        robot.check_self_collision(q, label, self_clearance)


def named_link(error: PlanningError, checker: DistanceModel, names: tuple[str, ...]) -> PlanningError:
    """``error`` with its ``link`` (the robot link closest to its obstacle where the stage that raised it saw the
    obstacle closest, ``error.where``), and the link in its message; queried only here, once planning has given up,
    so that naming it cannot change any distance a plan computes."""
    where = getattr(error, "where", None)
    if error.link is not None or where is None:
        return error
    o, q = where
    link = checker.column_closest(q, o, gradient=False).link
    message = str(error).replace(f"obstacle {names[o]!r}", f"obstacle {names[o]!r} (link {link!r})", 1)
    return PlanningError(message, constraint=error.constraint, obstacle=error.obstacle, amount=error.amount,
                         link=link)


#: [m] a self column bounded this far above the scan's level is not queried at the first grid's samples
SCAN_MARGIN = 5e-3
#: with ``lazy_obstacles``: every this many samples of the scan's first grid each still obstacle is computed
LAZY_STRIDE = 4


def scan_seed(checker: DistanceModel, nominal, samples: int, level: float,
              ends: tuple[np.ndarray, np.ndarray] | None = None, *, lazy_obstacles: bool = False
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The scan's first grid (``samples`` uniform times, as :func:`~cfpath.planning.certify.sample_distances` makes it)
    with every obstacle column computed and the self columns (``checker.masked``) computed only where needed, by
    conservative advancement in configuration space; elsewhere a guaranteed lower bound stands in (``exact`` false).

    A self column's distance is Lipschitz in the configuration with the reach ``R`` of the joints between its links
    (:mod:`cfpath.geometry.self_columns`; the box reach over the nominal's whole configuration box, which holds
    every sample and every straight segment between two), so along the polygon through the samples
    ``d(q_k) >= d(q_i) − |S_k − S_i|`` with ``S_k = Σ_{l<k} Σ_j R_j |q_{l+1,j} − q_{l,j}|``. Every self column is
    computed at the same samples (one query per sample for all of them: the robot's
    :class:`~cfpath.geometry.self_columns.SelfBlock`), by bisection from the two ends: the middle sample of every
    gap between computed samples is computed while a sample in the gap has a column whose bound from the gap's
    ends is not ``SCAN_MARGIN`` [m] above ``level`` (plus what that column's certificate interval bound takes off
    on either side). Self pairs far from contact cost a few queries per plan, not one per sample and column.
    ``ends``: every column's distance at the nominal's start and end (known already:
    :func:`end_distances`), not queried again. ``lazy_obstacles``: the still robot–obstacle columns are bounded
    the same way, each column on its own (:func:`_lazy_columns`: one query per column and computed sample), instead
    of computed at every sample (see :attr:`cfpath.planning.strategy.Strategy.lazy_scan`)."""
    t = np.linspace(0.0, nominal.duration, max(2, int(samples)))
    q, qd = nominal.positions_velocities(t)
    n, m = len(t), checker.n_obstacles
    masked = list(checker.masked)
    lazy = [o for o in range(m) if o not in set(masked) and checker.column_speed[o] == 0.0] if lazy_obstacles else []
    need = np.ones((n, m), dtype=bool)
    need[:, masked] = False
    need[:, lazy] = False
    d = np.full((n, m), -np.inf)
    if ends is not None:
        d[0], d[-1] = ends
        need[[0, -1]] = False
    checker.fill(q, d, need, t)  # the obstacle columns (the times: moving obstacles need them)
    if ends is not None:
        need[[0, -1]] = True
    if lazy:
        _lazy_columns(checker, nominal, t, q, qd, d, need, np.array(lazy), level, ends is not None)
    if not masked:
        return t, d, need
    cols = np.array(masked)
    if set(masked) <= set(getattr(checker, "block_columns", ())):
        def compute(rows: np.ndarray) -> None:  # every masked column at these rows, one query per row
            block = np.empty((len(rows), m))
            checker.fill_block(q[rows], block)
            sub[rows] = block[:, cols]
    else:
        def compute(rows: np.ndarray) -> None:  # (columns without a block: one query per column and row)
            block = np.empty((len(rows), m))
            ask = np.zeros((len(rows), m), dtype=bool)
            ask[:, cols] = True
            checker.fill(q[rows], block, ask, t[rows])
            sub[rows] = block[:, cols]
    reach = checker.reach_within(*nominal.position_range())
    weights = reach[None, :] * (checker.masked_reach > 0.0)  # (masked, nv): the joints between each pair's links
    steps = np.abs(np.diff(q, axis=0)) @ weights.T  # (n − 1, masked)
    path = np.zeros((n, len(masked)))
    np.cumsum(steps, axis=0, out=path[1:])
    # a bound must stay above the level by the margin and by what the certificate's interval bound of the column
    # on each side of the sample takes off, (L_c h) / 2 (its speed bound with the configuration-independent
    # reach; on the nominal, outside the windows, the final trajectory's is no larger): then no far pair holds an
    # interval of the scan's grid down
    h = t[1:] - t[:-1]
    rates = checker.reach[None, :] * checker.column_weights[cols]
    taken = (0.5 * h)[:, None] * (((0.5 * (np.abs(qd[:-1]) + np.abs(qd[1:])))
                                   + nominal.acceleration_bound()[None, :] * h[:, None]) @ rates.T
                                  + checker.column_speed[cols])
    zero = np.zeros((1, len(cols)))
    floor = level + SCAN_MARGIN + np.maximum(np.vstack([taken, zero]), np.vstack([zero, taken]))  # (n, masked)
    sub = d[:, cols]  # (n, masked)
    if ends is None:
        compute(np.array([0, n - 1]))
    # bisection in the samples, every column at once: bound every sample from its nearest computed neighbours on
    # either side; compute the middle sample of every gap between computed samples that holds a sample whose
    # bound falls below the floor
    known = np.zeros(n, dtype=bool)
    known[[0, -1]] = True
    index = np.arange(n)
    while True:
        left = np.maximum.accumulate(np.where(known, index, 0))
        right = np.minimum.accumulate(np.where(known, index, n - 1)[::-1])[::-1]
        bound = np.maximum(sub[left] - (path - path[left]), sub[right] - (path[right] - path))
        open_ = ~known & (bound < floor).any(axis=1)
        if not open_.any():
            break
        gaps = np.unique(left[open_])
        rows = (gaps + right[gaps + 1]) // 2
        compute(rows)
        known[rows] = True
    d[:, cols] = np.where(known[:, None], sub, bound)
    need[:, cols] = known[:, None]
    return t, d, need


def _lazy_columns(checker: DistanceModel, nominal, t: np.ndarray, q: np.ndarray, qd: np.ndarray, d: np.ndarray,
                  need: np.ndarray, cols: np.ndarray, level: float, ends_known: bool) -> None:
    """:func:`scan_seed`'s bound for the columns ``cols`` (still robot–obstacle columns), each on its own: a column's
    distance changes by at most ``Σ_j R_j w_j |Δq_j|`` along a straight segment of the nominal's configuration box
    (R: the box reach, w: the column's weights), so ``d(q_k) >= d(q_i) − |S_k − S_i|`` along the polygon through
    the samples. Each column is computed at every :data:`LAZY_STRIDE`-th sample (and the ends), then at every
    sample whose bound from its two computed neighbours is below the floor (the level, :data:`SCAN_MARGIN` and what
    the certificate's interval bound takes off on either side, as for the self columns): two queries per column,
    each over its samples in time order (Coal's warm start follows the path). Writes ``d[:, cols]`` (distances
    where computed, bounds elsewhere) and ``need[:, cols]`` (computed) in place."""
    n, m = d.shape
    reach = checker.reach_within(*nominal.position_range())
    weights = reach[None, :] * checker.column_weights[cols]  # (c, nv)
    path = np.zeros((n, len(cols)))
    np.cumsum(np.abs(np.diff(q, axis=0)) @ weights.T, axis=0, out=path[1:])
    h = t[1:] - t[:-1]
    rates = checker.reach[None, :] * checker.column_weights[cols]
    taken = (0.5 * h)[:, None] * (((0.5 * (np.abs(qd[:-1]) + np.abs(qd[1:])))
                                   + nominal.acceleration_bound()[None, :] * h[:, None]) @ rates.T)
    zero = np.zeros((1, len(cols)))
    floor = level + SCAN_MARGIN + np.maximum(np.vstack([taken, zero]), np.vstack([zero, taken]))  # (n, c)
    coarse = np.zeros(n, dtype=bool)
    coarse[::LAZY_STRIDE] = True
    coarse[-1] = True
    ask = np.zeros((n, m), dtype=bool)
    ask[np.ix_(coarse, cols)] = True
    if ends_known:
        ask[[0, -1]] = False
    checker.fill(q, d, ask, t)
    index = np.arange(n)
    left = np.maximum.accumulate(np.where(coarse, index, 0))
    right = np.minimum.accumulate(np.where(coarse, index, n - 1)[::-1])[::-1]
    sub = d[:, cols]
    bound = np.maximum(sub[left] - (path - path[left]), sub[right] - (path[right] - path))
    fine = ~coarse[:, None] & (bound < floor)
    ask[:] = False
    ask[:, cols] = fine
    checker.fill(q, d, ask, t)
    known = coarse[:, None] | fine
    d[:, cols] = np.where(known, d[:, cols], bound)
    need[:, cols] = known
