"""The motion bounds of the certificate (:mod:`cfpath.planning.certify`): how fast each distance column can change on
each interval between two samples.

On an interval ``[t_k, t_k + h]`` with ``|q̈_j| <= A_j`` (:class:`AccelerationBounds`),
``|q̇_j(t)| <= (|q̇_j(t_k)| + |q̇_j(t_k + h)| + A_j h) / 2``. Column ``c``'s distance changes at most as fast as
the points it measures move: ``|ḋ_c| <= L_kc = Σ_j W_cj (…) + s_c`` (:class:`ColumnRates`), where

* ``W_cj = R_j`` (the reach, :class:`~cfpath.geometry.motion.MotionBounds`) for a robot–obstacle column (every
  joint moves some of its robot points), ``R_j`` on the joints between its two links and 0 elsewhere for a
  robot–robot column (a rigid motion of both links leaves their distance as it is: see
  :mod:`cfpath.geometry.self_columns`), scaled by the column's rate over the model's largest;
* ``s_c`` is the speed bound of column c's own obstacle when it moves (:meth:`Motion.speed_bound
  <cfpath.geometry.moving.Motion.speed_bound>`), 0 for a still obstacle and for a robot–robot pair: the signed
  distance is 1-Lipschitz in the motion of each side, so only the column's own sides count.

Each column's bound is then ``min d_c >= (d_c(t_k) + d_c(t_k + h) − L_kc h) / 2`` on the interval. (Until
issue 13's third speed round one ``L_k`` served every column: the whole robot's reach plus the fastest moving
obstacle's speed, a bound on each of them too, looser for self pairs and for still obstacles beside a moving one.)
"""

from __future__ import annotations

import numpy as np

from ..geometry.distance import DistanceModel
from ..trajectory import Trajectory

__all__ = ["AccelerationBounds", "ColumnRates"]

#: the box reach is used when it lowers the speed bound by at least this fraction
BOX_REACH_GAIN = 0.1
#: per-interval acceleration bounds are used when the windows' terms are at least this fraction of the bound
WINDOW_ACC_GAIN = 0.1


class ColumnRates:
    """Per column, the weights ``W`` ``(n_obstacles, nv)`` [m] of the joint speeds and its own speed ``s``
    ``(n_obstacles,)`` [m/s] in its Lipschitz bound (see the module docstring), for a given reach ``(nv,)``.

    A checker without per-column data (not a :class:`~cfpath.geometry.distance.DistanceModel`) gets the one bound
    of every column: ``W_c = reach`` and ``s_c = checker.obstacle_speed``.
    """

    def __init__(self, checker: DistanceModel, reach: np.ndarray) -> None:
        m = checker.n_obstacles
        weights = getattr(checker, "column_weights", None)
        self.weights = np.broadcast_to(reach, (m, len(reach))).copy() if weights is None else weights * reach
        speed = getattr(checker, "column_speed", None)
        self.speed = np.full(m, float(getattr(checker, "obstacle_speed", 0.0))) if speed is None else speed
        self.moving = bool(self.speed.any())
        self._sums: tuple | None = None  # the weights' acceleration terms (constant for a certify call)

    def interval_bounds(self, t: np.ndarray, d: np.ndarray, speed: np.ndarray, accelerations: AccelerationBounds
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Interval lengths ``h`` ``(n − 1,)`` [s], each interval's and column's Lipschitz bound ``L``
        ``(n − 1, n_obstacles)`` [m/s] and lower bound ``(n − 1, n_obstacles)`` [m], from the distances (or lower
        bounds) ``d`` ``(n, n_obstacles)`` and joint speeds ``speed`` ``(n, nv)`` at the times ``t`` ``(n,)``."""
        h = t[1:] - t[:-1]
        lipschitz = (0.5 * (speed[:-1] + speed[1:])) @ self.weights.T
        if self._sums is None or self._sums[0] is not accelerations:
            self._sums = (accelerations, accelerations.weighted(self.weights))
        lipschitz += (0.5 * h)[:, None] * accelerations.column_sums(t, self.weights, self._sums[1])
        if self.moving:
            lipschitz += self.speed
        lower = 0.5 * (d[:-1] + d[1:] - lipschitz * h[:, None])
        return h, lipschitz, lower


class AccelerationBounds:
    """Bounds on ``|q̈_j|`` per interval ``[t_k, t_k+1]`` of the sample times.

    A window's bump moves the joints only inside the window: its acceleration term (``Window.acceleration_bound``)
    counts on the intervals that overlap it, not everywhere (one short window, whose term ~1/T'² is large, would
    otherwise make every interval of the trajectory need a short step). The segments' term is the trajectory's
    without windows (:meth:`Trajectory.acceleration_bound` less the windows' terms). The one global bound serves every
    interval when the windows' terms are less than :data:`WINDOW_ACC_GAIN` of ``Σ_j reach_j A_j`` (a slightly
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
        if float(self._bumps_reach.sum()) < WINDOW_ACC_GAIN * float(self.global_bound @ reach):
            return
        self.windows = True
        # the segments' term: the global bound (segments + every window, summed in floating point) less the
        # windows' terms, plus the rounding of those sums (<= 2 (k + 1) eps · global for k windows, doubled here):
        # the same bound as the trajectory's without windows, without building that trajectory
        rounding = 4.0 * (len(windows) + 1) * np.finfo(float).eps * self.global_bound
        self.segments = np.maximum(self.global_bound - self.bumps.sum(axis=0), 0.0) + rounding
        self.starts = np.array([w.t_start for w in windows])
        self.ends = np.array([w.t_end for w in windows])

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

    def weighted(self, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """What :meth:`column_sums` needs of ``weights`` ``(m, nq)``, independent of the sample times: the
        segments' (or, without windows, the global) term ``(m,)`` and each window's ``(n_windows, m)`` (None)."""
        if not self.windows:
            return weights @ self.global_bound, None
        return weights @ self.segments, self.bumps @ weights.T

    def column_sums(self, t: np.ndarray, weights: np.ndarray,
                    weighted: tuple[np.ndarray, np.ndarray | None] | None = None) -> np.ndarray:
        """``Σ_j W_cj A_kj`` for each interval k of ``t`` and each row c of ``weights`` ``(m, nq)`` →
        ``(n − 1, m)`` (a broadcast row when the global bound serves every interval); ``weighted``:
        :meth:`weighted` of ``weights`` if already computed (the same values)."""
        base, bumps = self.weighted(weights) if weighted is None else weighted
        if not self.windows:
            return base[None, :]
        assert bumps is not None, "windows have their terms"
        out = np.tile(base, (len(t) - 1, 1))
        for (first, stop), bump in zip(self._ranges(t), bumps):
            out[first:stop] += bump
        return out


def box_reach(checker: DistanceModel, trajectory: Trajectory, t_start: float, t_end: float) -> np.ndarray | None:
    """The reach over the box of configurations the trajectory visits on ``[t_start, t_end]``, if it lowers the
    speed bound Σ_j R_j max|q̇_j| by at least :data:`BOX_REACH_GAIN` (a slightly tighter bound saves no samples)."""
    if checker.n_obstacles == 0:
        return None
    reach = checker.reach_within(*trajectory.position_range(t_start, t_end))
    speed = trajectory.velocity_bound()
    return reach if float(reach @ speed) < (1.0 - BOX_REACH_GAIN) * float(checker.reach @ speed) else None

