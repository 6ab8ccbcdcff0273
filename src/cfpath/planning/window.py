"""Stage 2a: one window's problem, the distances along it as a function of its amplitude vector, and the box of
amplitudes the joint position, velocity, acceleration and jerk limits allow."""

from __future__ import annotations

import math

import numpy as np

from ..geometry.scene import Scene
from ..model import Robot
from ..trajectory._motion import BUMP_DERIVATIVE_MAX, WindowMotion
from ..trajectory.limit_check import enforced
from ..trajectory.timing import _bounds
from ..trajectory.trajectory import BUMP_MAX_ACC, Bump, Trajectory, _bump_value, bump
from .encounters import lower_bounds_at

__all__ = ["Candidate", "WindowProblem", "amplitude_box", "box_side", "candidate_pairs"]

#: A local minimum in time of one obstacle's distance over a window: ``(obstacle, distance [m], configuration
#: (nq,) [rad], bump value, is the window minimum, unit direction of the path's velocity there (nq,) or None)``.
Candidate = tuple[int, float, np.ndarray, float, bool, np.ndarray | None]


LIMIT_MARGIN = 1e-3  # [rad] kept from the joint limits by the optimised deviation
VELOCITY_MARGIN = 1e-3  # relative margin kept from the velocity limits by the optimised deviation
MOTION_MARGIN = 1e-3  # relative margin kept from the acceleration and jerk limits by the optimised deviation
CONSTRAINT_BAND = 5e-3  # [m] local distance minima this far above the band are constraints of the SQP too
PAIR_BAND = 5e-3  # [m] robot geometries this close to an obstacle's closest one are constraints too
CORRECTION_BAND = 2e-3  # [m] within this of the target the SQP switches to Gauss–Newton corrections
MAX_STEP = 0.5  # [rad] largest change of an amplitude vector in one SQP iteration
GRID = 33  # samples per window in the amplitude optimisation
MAX_GRID = 257  # at most this many in the merged windows of the fallback layouts (see window_layouts)
ACTIVE_SET_ENUMERATION = 3  # SQP steps with at most this many constraints try their active sets before the NNLS
FINE_STRIDE = 4  # the joint-limit grid is this many times finer (129 samples per window)
PROGRESS = 1e-4  # [m] an SQP step that raises the worst served minimum by less than this has stalled
EDGE_BUMP = 0.25  # a window minimum where the bump is below this fraction of its peak sits at the window's edge
RESCUE_SAMPLES = 128  # pseudo-random amplitude vectors tried for a window whose SQP failed (last resort)

class WindowProblem:
    """The distances along one window as a function of its amplitude vector.

    Distances are sampled on a uniform grid over the window; each obstacle's minimum is then refined by one extra
    evaluation at the vertex of the parabola through the three samples around the discrete minimum.
    """

    def __init__(self, robot: Robot, scene: Scene, nominal: Trajectory, t_s: float, period: float, bump_kind: Bump,
                 n_grid: int, scan=None) -> None:
        self.robot, self.scene, self.checker = robot, scene, scene.checker(robot)
        self._masked = np.array(self.checker.masked, dtype=int)  # the self columns (see _shift)
        # the scan of the nominal bounds its distances at any time; the deviation b(t) a moves any robot point by
        # at most b(t) Σ_j R_j |a_j|, so grid entries far from every threshold need no query
        self.scan = scan
        self.nominal, self.bump_kind = nominal, bump_kind
        self.t_s, self.period = t_s, period
        # joint limits are cheap to check: a fine grid of their own, which contains the distance grid
        stride = FINE_STRIDE
        n_fine = stride * (n_grid - 1) + 1
        fine = t_s + period * (np.arange(n_fine) / (n_fine - 1))  # np.linspace costs ~10 µs
        self.q_fine, self.qd_fine = nominal.positions_velocities(fine)
        self.b_fine, self.db_fine, _ = bump((fine - t_s) / period, bump_kind)
        self._box: tuple[np.ndarray, np.ndarray] | None = None
        self._motion: WindowMotion | None = None
        self._set_times(fine[::stride], self.q_fine[::stride], self.b_fine[::stride], self.qd_fine[::stride],
                        self.db_fine[::stride])

    def amplitude_box(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounds ``lb <= a <= ub`` that keep the deviation inside the joint limits (:func:`amplitude_box`; computed
        once: it depends only on the fine grid, which :meth:`add_times` and :meth:`refine_near` leave as it is)."""
        if self._box is None:
            self._box = amplitude_box(self)
        return self._box[0].copy(), self._box[1].copy()

    @property
    def motion(self) -> WindowMotion:
        """The window's acceleration (and, smooth bump, jerk) terms on the fine grid plus the via times inside it
        (:class:`~cfpath.trajectory.WindowMotion`; computed once, like the box)."""
        if self._motion is None:
            self._motion = WindowMotion.of(self.nominal, self.t_s, self.period, self.bump_kind, len(self.b_fine))
        return self._motion

    def _set_times(self, t: np.ndarray, q_nom: np.ndarray | None = None, b: np.ndarray | None = None,
                   qd_nom: np.ndarray | None = None, db: np.ndarray | None = None) -> None:
        self.t = t
        self.q_nom = self.nominal(t)[0] if q_nom is None else q_nom
        self.b = bump((t - self.t_s) / self.period, self.bump_kind)[0] if b is None else b
        # the nominal's velocity and the bump's rate on the grid: the path's direction at a candidate (see minima)
        self.qd_nom = self.nominal.positions_velocities(t)[1] if qd_nom is None else qd_nom
        self.rate = (bump((t - self.t_s) / self.period, self.bump_kind)[1] if db is None else db) / self.period
        n_obs = self.checker.n_obstacles
        self.nominal_lower = np.full((len(t), n_obs), -np.inf) if self.scan is None else lower_bounds_at(self.scan, t)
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

    def _shift(self, x: np.ndarray) -> np.ndarray:
        """Per column, how far a deviation of amplitude magnitudes ``x`` ``(nq,)`` [rad] at the bump's peak can move
        its distance [m]: ``Σ_j R_j x_j`` with the robot's reach, the reach of the joints between its links for a
        self column (``(n_obstacles,)``)."""
        checker = self.checker
        shift = np.full(checker.n_obstacles, float(checker.reach @ x))
        if len(self._masked):
            shift[self._masked] = checker.masked_reach @ x
        return shift

    def _bounds(self, a: np.ndarray) -> np.ndarray:
        """Guaranteed lower bounds of every column's distance on the grid at amplitude ``a`` ``(n, n_obstacles)`` [m]:
        from the scan of the nominal and from the last call's entries (the deviation b(t) a moves the distances by at
        most b(t) Σ_j R_j |a_j|, the reach of the joints between its links for a self column)."""
        b = self.b[:, None]
        D = self.nominal_lower - b * self._shift(np.abs(a))
        if self._previous is not None:
            # the configurations moved by b(t) (a − a_prev) since the last call: the distances by at most
            # b(t) Σ_j R_j |a_j − a_prev_j|, so entries that stay well above the threshold need no query
            a_prev, D_prev = self._previous
            np.maximum(D, D_prev - b * self._shift(np.abs(a - a_prev)), out=D)
        return D

    def lowest(self, a: np.ndarray, columns: list[int], level: float) -> np.ndarray:
        """The window minimum [m] of each of ``columns`` at ``a`` where it may be below ``level`` [m] (computed
        where the bounds are below it), else a guaranteed lower bound ``>= level``. After :meth:`minima` at the same
        ``a``, the computed entries join its last evaluation (the certificate's seed)."""
        D = self._bounds(a)
        need = np.zeros(D.shape, dtype=bool)
        need[:, columns] = D[:, columns] < level
        if need.any():
            q = self.q_nom + self.b[:, None] * a
            rows = need.any(axis=1).nonzero()[0]
            block = D[rows]
            self.checker.fill(q[rows], block, need[rows], self.t[rows] if self.checker.timed else None)
            D[rows] = block
            last = getattr(self, "last", None)
            if last is not None and len(last[1]) == len(self.t) and np.array_equal(last[0], a):
                last[2][need] = D[need]
                last[3][need] = True
        return D[:, columns].min(axis=0)

    def minima(self, a: np.ndarray, threshold: float, skip: list[int] | None = None
               ) -> tuple[np.ndarray, list[Candidate]]:
        """Window minimum per obstacle [m], and every local minimum in time below ``threshold``.

        Columns in ``skip`` are not computed: their guaranteed lower bound stands in (in ``mins`` too), and they have
        no candidates (the solver checks unserved self columns only at the amplitudes it would return).

        Returns:
            ``(mins, candidates)``: ``mins`` ``(n_obstacles,)`` and, for each local minimum below the threshold,
            ``(obstacle, distance [m], configuration, bump value, is the window minimum, path direction)``. Several local minima of one obstacle become
            several constraints, so that the optimiser does not oscillate between them.
        """
        q = self.q_nom + self.b[:, None] * a
        D = self._bounds(a)
        need = D < threshold + CONSTRAINT_BAND
        if skip:
            need[:, skip] = False
        near = need.any(axis=0)
        self.checker.fill(q, D, need, self.t if self.checker.timed else None)
        a = a.copy()
        self._previous = (a, D)
        # these samples are exact (or guaranteed lower bounds where not ``need``) on the trajectory with this a:
        # the certificate can start from them (never written to again)
        self.last = (a, self.t, D, need)
        mins = D.min(axis=0)
        candidates = []
        # the time of each candidate's configuration (keyed by the array's id, held alive by the candidate): what
        # a moving obstacle's gradient needs (:meth:`time_of`)
        self.candidate_times: dict[int, float] = {}
        row = np.empty(D.shape[1])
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
                v = self.qd_nom[k] + self.rate[k] * a  # the deviated path's velocity at grid sample k
                speed = math.sqrt(float(v @ v))
                tangent = v / speed if speed > 1e-12 else None
                best = (o, float(d[k]), q[k], float(self.b[k]), k == k_min, tangent)
                self.candidate_times[id(best[2])] = float(self.t[k])
                if 0 < k < last and exact[k - 1 : k + 2].all():
                    t0, t1, t2 = self.t[k - 1 : k + 2]
                    d0, d1, d2 = d[k - 1 : k + 2]
                    denom = (t1 - t0) * (d1 - d2) - (t1 - t2) * (d1 - d0)
                    if denom != 0.0:
                        tv = t1 - 0.5 * ((t1 - t0) ** 2 * (d1 - d2) - (t1 - t2) ** 2 * (d1 - d0)) / denom
                        if t0 < tv < t2:
                            qv, bv = self._q(tv, a)
                            row[o] = self.checker.distance_column(qv[None, :], o, np.array([tv]))[0]
                            if row[o] < best[1]:
                                best = (o, float(row[o]), qv, bv, best[4], tangent)  # (tangent at t1)
                                self.candidate_times[id(qv)] = tv
                mins[o] = min(mins[o], best[1])
                candidates.append(best)
        return mins, candidates

    def time_of(self, q_c: np.ndarray) -> float | None:
        """The time [s] of a configuration of the last :meth:`minima`'s candidates (None if it is not one)."""
        return getattr(self, "candidate_times", {}).get(id(q_c))


def candidate_pairs(problem, q_c: np.ndarray, o: int, band: float, also: frozenset[int] | None = None) -> list:
    """``problem.checker.near_pairs`` at a candidate configuration of the last :meth:`WindowProblem.minima`, the
    moving obstacles at the candidate's time (:meth:`WindowProblem.time_of`; a problem or checker without moving
    obstacles is asked as before)."""
    time_of = getattr(problem, "time_of", None)
    t = None if time_of is None else time_of(q_c)
    if t is None:
        return problem.checker.near_pairs(q_c, o, band) if also is None else problem.checker.near_pairs(q_c, o, band, also)
    return problem.checker.near_pairs(q_c, o, band, frozenset() if also is None else also, t)

def box_side(value: np.ndarray, slack_up: np.ndarray, slack_down: np.ndarray, slope: np.ndarray,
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

def amplitude_box(problem: WindowProblem) -> tuple[np.ndarray, np.ndarray]:
    """Bounds ``lb <= a <= ub`` that keep the deviation inside the joint position, velocity, acceleration and (smooth
    bump) jerk limits.

    All four are linear in a: ``q_nom(t) + b(t) a``, ``q̇_nom(t) + b⁽¹⁾(t)/T' a``, ``q̈_nom(t) + b⁽²⁾(t)/T'² a`` and
    ``q⃛_nom(t) + b⁽³⁾(t)/T'³ a``, so on the fine grid they become a box per joint. Between grid samples (spacing h)
    a position can exceed its sampled value by ``A h² / 8`` and a velocity by ``A h / 2``, with ``A = A_nom + |a| β``
    the acceleration bound (β = max|b⁽²⁾| / T'²); the acceleration and jerk by the next-but-one derivative's bound
    times ``h² / 8`` (:class:`~cfpath.trajectory._motion.WindowMotion`, whose grid also holds the via times inside the
    window). Keeping those allowances too makes every amplitude in the box pass the final limit checks
    (:func:`~cfpath.planning.limits.window_limit_excess`, :func:`~cfpath.planning.limits.window_motion_excess`).
    The cosine bump's acceleration jumps at the window edges are the acceleration samples at the grid's ends; its
    jerk is unbounded and no jerk limit applies (see :mod:`cfpath.planning.limits`). The acceleration and jerk
    limits bound the box where they are enforced (:func:`cfpath.trajectory.limit_check.enforced`).
    """
    robot = problem.robot
    b, q = problem.b_fine, problem.q_fine
    c, v = problem.db_fine / problem.period, problem.qd_fine
    h = problem.period / (len(b) - 1)
    acc = problem.nominal.acceleration_bound()
    beta = BUMP_MAX_ACC[problem.bump_kind] / problem.period**2
    p_margin = LIMIT_MARGIN + acc * h * h / 8.0
    lb_p, ub_p = box_side(q, robot.upper - p_margin - q, q - robot.lower - p_margin, b[:, None], beta * h * h / 8.0)
    v_slack = robot.velocity_limit * (1.0 - VELOCITY_MARGIN) - acc * h / 2.0
    lb_v, ub_v = box_side(v, v_slack - v, v_slack + v, c[:, None], beta * h / 2.0)
    lb, ub = np.maximum(lb_p, lb_v), np.minimum(ub_p, ub_v)
    lb_pv, ub_pv = lb.copy(), ub.copy()
    check_acc, check_jerk = enforced(robot)
    # where the triangle inequality over the whole position/velocity box already keeps a limit, it cannot bind
    reach = np.maximum(np.abs(lb), np.abs(ub))
    check_acc = check_acc and bool(np.any(
        acc + reach * beta > robot.acceleration_limit * (1.0 - MOTION_MARGIN)))
    check_jerk = check_jerk and problem.bump_kind == "smooth" and bool(np.any(
        _bounds(problem.nominal)[0] + reach * BUMP_DERIVATIVE_MAX["smooth"][3] / problem.period**3
        > robot.jerk_limit * (1.0 - MOTION_MARGIN)))
    motion = problem.motion if check_acc or check_jerk else None
    if motion is not None and check_acc:
        slack = robot.acceleration_limit * (1.0 - MOTION_MARGIN) - motion.acc_allow
        lb_a, ub_a = box_side(motion.acc, slack - motion.acc, slack + motion.acc, motion.c2[:, None], motion.acc_gain)
        lb, ub = np.maximum(lb, lb_a), np.minimum(ub, ub_a)
    if motion is not None and check_jerk and motion.jerk is not None:
        assert motion.c3 is not None and motion.jerk_allow is not None
        slack = robot.jerk_limit * (1.0 - MOTION_MARGIN) - motion.jerk_allow
        lb_j, ub_j = box_side(motion.jerk, slack - motion.jerk, slack + motion.jerk, motion.c3[:, None],
                              motion.jerk_gain)
        lb, ub = np.maximum(lb, lb_j), np.minimum(ub, ub_j)
    empty = (lb > ub) & (lb_pv <= ub_pv)
    if np.any(empty):
        # a nominal within a limit but inside its margin where the bump's term vanishes: no amplitude keeps the
        # margin there; the joint keeps the nominal's own motion (the final check holds it to the limit itself)
        lb[empty] = ub[empty] = np.clip(0.0, lb_pv[empty], ub_pv[empty])
    return lb, ub
