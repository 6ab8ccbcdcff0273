"""Joint position, velocity, acceleration and jerk limit checks with rigorous allowances between samples.

Acceleration and jerk limits are checked where they are enforced (:func:`cfpath.trajectory.limit_check.enforced`: given
ones, and the generic defaults unless :data:`cfpath.trajectory.limit_check.ENFORCE_DEFAULTS` is off, when a plan that
exceeds one warns instead). The jerk is checked on C² trajectories only (quintic segments, smooth bumps, non-stop vias):
the paper's cosine bump jumps in acceleration at its window edges (unbounded jerk), and those jumps are checked against
the acceleration limit instead (the acceleration is taken on both sides of every window edge). The optimised windows'
own terms (:func:`window_motion_excess`) make the check of an amplitude from the box exact in the sense that it passes
by construction (see :mod:`cfpath.trajectory._motion`).
"""

from __future__ import annotations

import itertools

import numpy as np

from ..errors import PlanningError
from ..model import Robot
from ..trajectory import Trajectory
from ..trajectory._motion import _BASIS, nominal_peaks, sampled_motion_peaks
from ..trajectory.limit_check import enforced, warn_default_limits
from ..trajectory.timing import _bounds, is_c2

__all__ = ["check_limits", "check_motion_limits", "limit_excess", "motion_excess",
           "polynomial_excess", "window_limit_excess", "window_motion_excess"]



def limit_excess(robot: Robot, traj: Trajectory, samples: int) -> tuple[np.ndarray, np.ndarray]:
    """Rigorous upper bounds of the position- and velocity-limit excess of each joint [rad, rad/s].

    Sampled maxima plus what can happen between samples: ``A h² / 8`` for positions and ``A h / 2`` for velocities,
    with A the trajectory's analytic acceleration bound and h the sample spacing.
    """
    t = np.linspace(0.0, traj.duration, samples)
    q, qd = traj.positions_velocities(t)
    return sampled_excess(robot, q, qd, t[1] - t[0], traj.acceleration_bound())

def sampled_excess(robot: Robot, q: np.ndarray, qd: np.ndarray, h: float, acc: np.ndarray):
    """The limit excess bounds of :func:`limit_excess` from samples ``q``, ``qd`` ``(n, nq)`` spaced ``h`` [s] apart
    on a path whose accelerations are bounded by ``acc`` ``(nq,)``."""
    pos = np.maximum(q.max(axis=0) - robot.upper, robot.lower - q.min(axis=0)) + acc * h * h / 8.0
    vel = np.abs(qd).max(axis=0) - robot.velocity_limit + acc * h / 2.0
    return pos, vel

def polynomial_excess(robot: Robot, traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """The exact position- and velocity-limit excess of a trajectory without windows [rad, rad/s]: each segment
    is a quintic polynomial per joint (boundary states included), whose extrema lie at its ends or at real roots
    in (0, 1) of its derivative (:func:`_unit_roots`: eigenvalues of companion matrices, all segments and joints
    of one degree in one batch)."""
    deltas = traj.waypoints[1:] - traj.waypoints[:-1]
    durations = traj.times[1:] - traj.times[:-1]
    boundary = traj.boundary_terms
    m, nq = deltas.shape
    coef = np.empty((m, nq, 6))  # q(τ) − q_k in τ⁰ … τ⁵, per segment and joint
    for k in range(m):
        for j in range(nq):
            coef[k, j] = deltas[k, j] * _BASIS[0] + boundary[k, :, j] @ _BASIS[1:]
    dcoef = coef[:, :, 1:] * np.arange(1.0, 6.0)  # dq/dτ (as np.polynomial's deriv: i·c_i)
    ddcoef = dcoef[:, :, 1:] * np.arange(1.0, 5.0)  # d²q/dτ²
    T = durations[:, None]
    start = traj.waypoints[:-1]
    pos = _poly_extreme_excess(coef, dcoef, robot.upper - start, robot.lower - start, 1.0)
    vel = _poly_extreme_excess(dcoef, ddcoef, robot.velocity_limit * T, -robot.velocity_limit * T, 1.0 / T)
    return pos, vel


def _poly_extreme_excess(coef: np.ndarray, dcoef: np.ndarray, upper: np.ndarray, lower: np.ndarray,
                         scale) -> np.ndarray:
    """Per joint ``(nq,)`` the greatest of ``(max p − upper) · scale`` and ``(lower − min p) · scale`` over the
    segments, with p the polynomials ``coef`` ``(m, nq, n)`` on τ ∈ [0, 1] (extrema at 0, 1 and the real roots
    in (0, 1) of their derivatives ``dcoef``)."""
    tau = np.concatenate([np.zeros(coef.shape[:2] + (1,)), np.ones(coef.shape[:2] + (1,)), _unit_roots(dcoef)],
                         axis=2)
    values = coef[:, :, -1:] + tau * 0  # Horner's scheme, as np.polynomial.polynomial.polyval
    for i in range(2, coef.shape[2] + 1):
        values = coef[:, :, -i, None] + values * tau
    excess = np.maximum((values.max(axis=2) - upper) * scale, (lower - values.min(axis=2)) * scale)
    return np.max(excess, axis=0, initial=-np.inf)


def _unit_roots(coef: np.ndarray) -> np.ndarray:
    """The real roots in (0, 1) of the polynomials ``coef`` ``(m, nq, n)`` (τ⁰ … τⁿ⁻¹) → ``(m, nq, n − 1)``, 0 in
    the unused places. As ``np.polynomial.polynomial.polyroots`` (the same numbers): zero leading coefficients
    dropped (a polynomial of lower degree), then ``−c₀/c₁`` for degree 1, companion matrices' eigenvalues above,
    one ``np.linalg.eigvals`` call per degree; real if the imaginary part is below 1e-9."""
    n = coef.shape[2]
    flat = coef.reshape(-1, n)
    nonzero = flat != 0.0
    degree = np.where(nonzero.any(axis=1), n - 1 - np.argmax(nonzero[:, ::-1], axis=1), 0)
    roots = np.zeros((len(flat), n - 1))
    degrees = np.unique(degree).tolist()
    for d in degrees:
        if d == 0:
            continue
        rows = slice(None) if len(degrees) == 1 else np.flatnonzero(degree == d)
        c = flat[rows, :d + 1]
        if d == 1:
            r = -c[:, :1] / c[:, 1:]
        else:
            mat = np.zeros((len(c), d, d))
            mat[:, np.arange(1, d), np.arange(d - 1)] = 1.0
            mat[:, :, -1] -= c[:, :-1] / c[:, -1:]
            r = np.linalg.eigvals(mat)
        real = (np.abs(r.imag) < 1e-9) & (r.real > 0.0) & (r.real < 1.0)
        roots[rows, :d] = np.where(real, r.real, 0.0)
    return roots.reshape(coef.shape[:2] + (n - 1,))


def window_limit_excess(robot: Robot, traj: Trajectory, problems) -> tuple[np.ndarray, np.ndarray] | None:
    """:func:`limit_excess` inside the windows only, from their problems' fine grids (no trajectory evaluation).

    Valid when the windows are disjoint and each has its problem (optimised mode): outside the windows the path
    is the nominal, checked exactly before. ``None`` otherwise.
    """
    windows = traj.windows
    if len(problems) != len(windows) or any(w1.t_end > w2.t_start + 1e-12 for w1, w2 in itertools.pairwise(windows)):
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
        pos_w, vel_w = sampled_excess(robot, q, qd, w.period / (len(problem.b_fine) - 1), acc)
        pos, vel = np.maximum(pos, pos_w), np.maximum(vel, vel_w)
    return pos, vel

def motion_excess(robot: Robot, traj: Trajectory, samples: int = 2001) -> tuple[np.ndarray, np.ndarray | None]:
    """Rigorous upper bounds of the acceleration- and jerk-limit excess of each joint [rad/s², rad/s³] (jerk:
    ``None`` when a cosine window makes it unbounded).

    First the analytic bounds of the whole trajectory (triangle inequality over segments and windows); where they
    exceed a limit, the exact peaks of a trajectory without windows (:func:`~cfpath.trajectory._motion.nominal_peaks`),
    or sampled maxima with windows (both sides of every via and window edge) plus the allowance between samples
    (:func:`~cfpath.trajectory._motion.sampled_motion_peaks`).
    """
    acc, jerk = _bound_excess(robot, traj)
    if acc.max() > 0.0 or (jerk is not None and jerk.max() > 0.0):
        acc, jerk = _peak_excess(robot, traj, acc, jerk, samples)
    return acc, jerk


def _bound_excess(robot: Robot, traj: Trajectory) -> tuple[np.ndarray, np.ndarray | None]:
    """The excess by the analytic bounds of the whole trajectory (see :func:`motion_excess`)."""
    smooth = is_c2(traj)
    jerk_bound, _ = _bounds(traj)
    return (traj.acceleration_bound() - robot.acceleration_limit,
            jerk_bound - robot.jerk_limit if smooth else None)


def _peak_excess(robot: Robot, traj: Trajectory, acc: np.ndarray, jerk: np.ndarray | None,
                 samples: int) -> tuple[np.ndarray, np.ndarray | None]:
    """``acc``, ``jerk`` lowered to the exact (no windows) or sampled peaks' excess (see :func:`motion_excess`)."""
    acc_peak, jerk_peak = nominal_peaks(traj) if not traj.windows else sampled_motion_peaks(traj, samples)
    acc = np.minimum(acc, acc_peak - robot.acceleration_limit)
    return acc, None if jerk is None else np.minimum(jerk, jerk_peak - robot.jerk_limit)

def window_motion_excess(robot: Robot, traj: Trajectory, problems) -> tuple[np.ndarray, np.ndarray | None] | None:
    """:func:`motion_excess` from the optimised windows' problems (the terms their amplitude boxes were built
    from, :attr:`cfpath.planning.window.WindowProblem.motion`): inside each window at its amplitude, outside them
    the nominal's exact peaks. An amplitude inside the box passes this check by construction. Valid when the windows
    are disjoint and each has its problem (optimised mode); ``None`` otherwise."""
    windows = traj.windows
    if len(problems) != len(windows) or any(w1.t_end > w2.t_start + 1e-12 for w1, w2 in itertools.pairwise(windows)):
        return None
    acc_peak, jerk_peak = nominal_peaks(traj.nominal())
    acc, jerk = acc_peak - robot.acceleration_limit, jerk_peak - robot.jerk_limit
    smooth = is_c2(traj)
    for (problem, _), w in zip(problems, windows):
        if problem.t_s != w.t_start or problem.period != w.period or problem.bump_kind != w.bump:
            return None
        acc_w, jerk_w = problem.motion.excess(w.amplitude, robot.acceleration_limit, robot.jerk_limit)
        acc = np.maximum(acc, acc_w)
        if jerk_w is not None:
            jerk = np.maximum(jerk, jerk_w)
        elif np.any(w.amplitude != 0.0):
            smooth = False  # (a cosine window without amplitude adds no jerk: the nominal's peaks stand)
    return acc, (jerk if smooth else None)


def check_motion_limits(robot: Robot, traj: Trajectory, what: str, jerk: bool = True, problems=()) -> None:
    """Raise PlanningError (``constraint="acceleration_limit"`` or ``"jerk_limit"``, ``amount`` the excess) if the
    trajectory may exceed an enforced acceleration or (``jerk``) jerk limit
    (:func:`cfpath.trajectory.limit_check.enforced`; see the module docstring). A final check (``jerk``) warns where it
    exceeds a limit that is reported only (:func:`cfpath.trajectory.limit_check.warn_default_limits`). ``problems``: the
    optimised windows' problems, if any (:func:`window_motion_excess`)."""
    check_acc, check_jerk = enforced(robot)
    if jerk and not (check_acc and check_jerk):
        warn_default_limits(robot, traj)
    check_jerk = check_jerk and jerk
    if not (check_acc or check_jerk):
        return
    def failing() -> bool:
        return bool((check_acc and acc.max() > 1e-9) or (check_jerk and jrk is not None and jrk.max() > 1e-9))

    # the analytic bounds, then the windows' own terms (no trajectory evaluation), then sampled or exact peaks: each
    # only where the ones before fail (the excess is the least of those computed, whatever their order)
    acc, jrk = _bound_excess(robot, traj)
    if failing() and problems:
        fast = window_motion_excess(robot, traj, problems)
        if fast is not None:
            acc = np.minimum(acc, fast[0])
            jrk = None if jrk is None or fast[1] is None else np.minimum(jrk, fast[1])
    if failing():
        acc, jrk = _peak_excess(robot, traj, acc, jrk, 2001)
    if failing() and traj.windows:
        acc_fine, jrk_fine = motion_excess(robot, traj, 8193)  # closer samples: a tighter allowance
        acc = np.minimum(acc, acc_fine)
        jrk = None if jrk is None or jrk_fine is None else np.minimum(jrk, jrk_fine)
    for kind, excess, limit, order, on in (("acceleration", acc, robot.acceleration_limit, 2, check_acc),
                                           ("jerk", jrk, robot.jerk_limit, 3, check_jerk)):
        if not on or excess is None:
            continue
        j = int(np.argmax(excess))
        if excess[j] > 1e-9:
            unit = robot.unit(j, order)
            jumps = " (including the acceleration jumps at the cosine windows' edges)" \
                if kind == "acceleration" and not is_c2(traj) else ""
            raise PlanningError(
                f"{what} exceeds the {kind} limit of {robot.joint_label(j)} by up to {excess[j]:.4g} "
                f"{unit} (limit {limit[j]:.4g} {unit}, peak up to {limit[j] + excess[j]:.4g} {unit}){jumps}: "
                "lengthen the duration or the window period",
                constraint=f"{kind}_limit",
                amount=float(excess[j]),
            )


def check_limits(robot: Robot, traj: Trajectory, what: str, problems=(), *, jerk: bool = True) -> None:
    """Raise PlanningError if the trajectory may leave the joint, velocity, acceleration or jerk limits (bounds
    between samples; acceleration and jerk where given, see the module docstring).

    ``problems``: the optimised windows' problems, if any, whose grids give the check inside the windows.
    ``jerk=False``: no jerk check (the nominal of a plan whose windows may be cosine bumps, unbounded in jerk), and
    no warning about the generic defaults (the plan's final trajectory is checked after).
    """
    if not traj.windows and traj.stops:
        pos = np.zeros(robot.nq) - 1.0  # rest-to-rest quintic segments stay between their end points, checked on input
        vel = traj.velocity_bound() - robot.velocity_limit  # exact maximum of each quintic segment
    elif not traj.windows:  # boundary velocities may overshoot the end points: sampled, exact extrema if it fails
        pos, vel = limit_excess(robot, traj, 257)
        if pos.max() > 0.0 or vel.max() > 0.0:
            pos, vel = polynomial_excess(robot, traj)
    else:
        # (segments with boundary velocities may overshoot their end points: no windows or not, sampled)
        fast = window_limit_excess(robot, traj, problems) if problems else None
        pos, vel = fast if fast is not None else limit_excess(robot, traj, 257)
        if pos.max() > 0.0 or vel.max() > 0.0:
            pos, vel = limit_excess(robot, traj, 8193)
    j = int(np.argmax(vel))
    if vel[j] > 1e-9:
        raise PlanningError(
            f"{what} exceeds the velocity limit of {robot.joint_label(j)} by up to {vel[j]:.4g} {robot.unit(j, 1)} "
            f"(limit {robot.velocity_limit[j]:.4g} {robot.unit(j, 1)}): lengthen the duration or the window period",
            constraint="velocity_limit",
            amount=float(vel[j]),
        )
    j = int(np.argmax(pos))
    if pos[j] > 1e-9:
        raise PlanningError(
            f"{what} may leave the limits of {robot.joint_label(j)} by up to {pos[j]:.4g} {robot.unit(j)}",
            constraint="joint_limit",
            amount=float(pos[j]),
        )
    check_motion_limits(robot, traj, what, jerk, problems)
