"""Self-collision in the planner: the scene the planner's stages see (obstacle columns, then one robot–robot column
per self-collision link pair) and the translation of its results and errors back to true distances.

The stages (scan, encounters, windows, certificate) keep one clearance ``c`` for every column: a self column of
true distance ``d`` and required distance ``c_self`` is reported to them as ``d + c − c_self``
(:meth:`~cfpath.geometry.distance.DistanceModel.affine`), which is ``>= c`` exactly when ``d >= c_self``, with the
same gradient and the same speed bound as an obstacle's distance (rate 1: see :mod:`cfpath.geometry.self_columns`).
The reach and every obstacle column are then bitwise those of the obstacle-only model: plans whose self pairs
stay far from contact keep their samples (the self columns are only bounded, not queried, where the bounds keep
them far above the clearance), and their windows.
"""

from __future__ import annotations

import math

import numpy as np

from ..certify import Certificate, DistanceSamples, certificate_from
from ..errors import PlanningError
from ..geometry.distance import DistanceModel
from ..geometry.self_columns import planning_map
from ..robot import Robot
from ..scene import Scene

__all__ = ["PlanningScene", "check_self_clear", "named_link", "planning_scene", "scan_seed"]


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
        obstacles = certificate_from(DistanceSamples(samples.t, samples.distances[:, :n], samples.speed_bound,
                                                     samples.exact[:, :n]))
        if n:  # the sample count stays that of the whole certificate
            obstacles = obstacles._replace(samples=cert.samples)
        else:
            obstacles = Certificate(math.inf, math.inf, cert.t_min, np.zeros(0), np.zeros(0), cert.samples)
        lower = [self.true_distance(o, float(cert.obstacle_lower_bound[o])) for o in range(n, len(self.names))]
        sampled = {self.names[o]: self.true_distance(o, float(cert.obstacle_sampled_min[o]))
                   for o in range(n, len(self.names))}
        return obstacles, min(lower), sampled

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


def check_self_clear(robot: Robot, labelled, self_clearance: float) -> None:
    """Raise ``PlanningError(constraint="self_collision")`` naming both links and the depth if a labelled
    configuration (start, via, goal) has a self-collision pair closer than ``self_clearance`` [m]."""
    if not robot.self_collision_pairs:
        return
    for label, q in labelled:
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


#: every this many samples of the scan's first grid the self columns are computed; between them they are bounded
SCAN_STRIDE = 4
#: [m] a self column bounded this far above the scan's level is not queried at the first grid's other samples
SCAN_MARGIN = 5e-3


def scan_seed(checker: DistanceModel, nominal, samples: int, level: float
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The scan's first grid (``samples`` uniform times, as :func:`~cfpath.certify.sample_distances` makes it) with
    every obstacle column computed, and the self columns (``checker.masked``) computed every :data:`SCAN_STRIDE`
    samples and, in between, only where the bound from those samples is below ``level + SCAN_MARGIN`` [m];
    elsewhere the bound stands in (``exact`` false). The bound on ``[t_a, t_b]``: ``d(t) >= d(t_a) − L (t − t_a)``
    and ``d(t_b) − L (t_b − t)``, ``L = Σ_j R_j (|q̇_j(t_a)| + |q̇_j(t_b)| + A_j h) / 2`` with the column's reach
    over the joints between its links (the certificate's bound, see :mod:`cfpath.certify`)."""
    t = np.linspace(0.0, nominal.duration, max(2, int(samples)))
    q, qd = nominal.positions_velocities(t)
    n, m = len(t), checker.n_obstacles
    masked = np.array(checker.masked, dtype=int)
    need = np.ones((n, m), dtype=bool)
    coarse = np.zeros(n, dtype=bool)
    coarse[::SCAN_STRIDE] = True
    coarse[-1] = True
    need[np.ix_(~coarse, masked)] = False
    d = np.full((n, m), -np.inf)
    checker.fill(q, d, need, t)  # (the times: moving obstacles need them)
    if masked.size and (~coarse).any():
        idx = coarse.nonzero()[0]
        speed, acc = np.abs(qd), nominal.acceleration_bound()
        fine = (~coarse).nonzero()[0]
        k = np.searchsorted(idx, fine)  # fine sample in (idx[k − 1], idx[k])
        a, b = idx[k - 1], idx[k]
        h = t[b] - t[a]
        vmax = 0.5 * (speed[a] + speed[b] + acc[None, :] * h[:, None])  # (fine, nv)
        lipschitz = vmax @ checker.masked_reach.T  # (fine, masked)
        cols = masked
        bound = np.maximum(d[a][:, cols] - lipschitz * (t[fine] - t[a])[:, None],
                           d[b][:, cols] - lipschitz * (t[b] - t[fine])[:, None])
        block = d[np.ix_(fine, cols)]
        near = bound < level + SCAN_MARGIN
        block[~near] = bound[~near]
        d[np.ix_(fine, cols)] = block
        exact_block = near
        sub = np.zeros((len(fine), m), dtype=bool)
        sub[:, cols] = near
        rows = sub.any(axis=1).nonzero()[0]
        if rows.size:
            part = d[fine[rows]]
            checker.fill(q[fine[rows]], part, sub[rows], t[fine[rows]])
            d[fine[rows]] = part
        need[np.ix_(fine, cols)] = exact_block
    return t, d, need
