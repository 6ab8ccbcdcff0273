"""``duration="min-time"`` and ``"min-energy"``: plan once at a reference duration, then time the path uniformly.

A uniform time scaling keeps the geometric path (the same configurations in the same order; see
:mod:`cfpath.trajectory.timing`), so the planner runs once, at a reference duration :func:`reference_duration` at which
the nominal's peak joint speed is :data:`REFERENCE_SPEED_FRACTION` (10 %) of the velocity limits: far from the velocity
limits, so the planner's own velocity-limit boxes on the window amplitudes
(:func:`cfpath.planning.window.amplitude_box`) do not bind and the windows are those of the obstacles alone. The planned
path is then scaled:

* ``"min-time"``: to the shortest duration at which the whole trajectory (nominal and windows) keeps the velocity,
  acceleration, jerk (C² trajectories only) and effort limits (the factors of
  :func:`cfpath.trajectory.timing.limit_report`: rigorous kinematic peaks on :data:`SAMPLES` samples; torques from RNEA
  with the robot's model on :data:`DYNAMICS_SAMPLES` samples refined around their peaks, within ``1 − effort_margin`` of
  the effort limits — sampled, not bounded: dense re-checks find them within 1e-5 of it, relative). The robot's
  acceleration and jerk limits apply here even when they are the generic defaults (:mod:`cfpath.model.limits`).
* ``"min-energy"``: to the duration in ``[min-time, max_duration]`` that minimises the energy
  ``∫ Σ |τ_j q̇_j| dt`` of the computed-torque reference (the paper's Fig. 10–11 measure): a grid of
  :data:`ENERGY_GRID` durations then a golden-section refinement, each duration a vector sum over one dynamics
  pass (:class:`EnergyCurve` holds the grid, with the peak power and torque, for :mod:`cfpath.figures.timing`).

The limits of the scaled trajectory follow from the reference's: its velocity, acceleration and jerk bounds are the
reference's rigorous peaks times ``k``, ``k²``, ``k³`` (``k = T_ref / T``; checked against the limits without a new
evaluation, :func:`_check_scaled`), and its configurations are the plan's, inside the position limits. Its clearance
certificate is the reference plan's when the obstacles stand still: a certificate bounds the distance at every
configuration the continuous path passes through, and the scaled trajectory passes through the same ones in the same
order, so the bound holds as it is (its sample times scale by ``T / T_ref``; the self-collision clearance likewise).
Obstacles that move in time meet the path at other times: then the scaled trajectory is certified anew
(:func:`cfpath.planning.certify.certify`) and the clearance it proves must reach the requested one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..errors import InvalidArgument, PlanningError
from ..geometry.scene import Scene
from ..model import Robot
from ..trajectory import Trajectory
from ..trajectory.retime import Retimed, retime
from ..trajectory.timing import (
    JointLimits,
    _bounds,
    _effort_factor,
    _grid,
    _ratio,
    _torque_parts,
    derivatives,
    is_c2,
    scaled,
)
from .certify import certify

__all__ = ["ENERGY_GRID", "REFERENCE_SPEED_FRACTION", "EnergyCurve", "RetimedPlan", "energy_curve",
           "reference_duration", "retimed_plan", "timed_plan"]

#: The reference duration makes the nominal's peak speed this fraction of the velocity limits.
REFERENCE_SPEED_FRACTION = 0.1
#: Durations of the energy grid of ``duration="min-energy"`` (before the golden-section refinement).
ENERGY_GRID = 48
#: Uniform samples of the kinematic peaks (plus both sides of every via and window edge; the allowances between
#: samples make the peaks rigorous).
SAMPLES = 513
#: Uniform samples of the one dynamics pass (RNEA: the torques of the effort limit and the energy), plus both sides of
#: every via and window edge (where a cosine window's acceleration, and so the torque, jumps). The torques are
#: sampled (refined near their peaks, see :data:`REFINE_PEAKS`), not bounded between samples.
DYNAMICS_SAMPLES = 129
#: Around the lowest per-sample effort factors (:data:`REFINE_PEAKS` per joint), :data:`REFINE_POINTS` more samples
#: on each side: the torque peak that sets a duration is found between the uniform samples.
REFINE_PEAKS, REFINE_POINTS = 1, 6
#: Joints whose uniformly sampled effort factor is more than this times the smallest factor are not refined.
REFINE_REACH = 1.25


@dataclass(frozen=True)
class EnergyCurve:
    """Energy, peak power and peak torque of one path against its duration (uniform time scaling).

    Attributes:
        durations: Durations T ``(n,)`` [s], increasing.
        energy: ``∫ Σ_j |τ_j q̇_j| dt`` of the inverse-dynamics reference at each T ``(n,)`` [J].
        peak_power: ``max_t Σ_j |τ_j q̇_j|`` at each T ``(n,)`` [W].
        peak_torque: The largest |τ_j| over time and joints at each T ``(n,)`` [N·m].
        chosen: The duration the plan took [s].
    """

    durations: np.ndarray
    energy: np.ndarray
    peak_power: np.ndarray
    peak_torque: np.ndarray
    chosen: float


class _Dynamics:
    """One dynamics pass on a path: evaluates energy, peak power and peak torque for any duration."""

    def __init__(self, robot: Robot, trajectory: Trajectory, samples: int = DYNAMICS_SAMPLES) -> None:
        self.T0 = trajectory.duration
        self.t = _grid(trajectory, samples)  # uniform, plus both sides of every via and window edge
        q, qd, qdd = trajectory(self.t)
        self.h, self.g = _torque_parts(robot, q, qd, qdd)
        self.speed = np.abs(qd)

    def at(self, T: float) -> tuple[float, float, float]:
        """``(energy [J], peak power [W], peak torque [N·m])`` of the path run in ``T`` [s]."""
        k = self.T0 / T
        tau = k * k * self.h + self.g
        p = (np.abs(tau) * self.speed).sum(axis=1)  # power / k, at the original times
        # ∫ k p dt_new with dt_new = dt / k: the energy is ∫ p dt over the original time
        return float(np.trapezoid(p, self.t)), float(k * p.max()), float(np.abs(tau).max())


def energy_curve(robot: Robot, trajectory: Trajectory, durations, chosen: float) -> EnergyCurve:
    """The :class:`EnergyCurve` of ``trajectory`` (any timing of the path) at ``durations`` [s]."""
    dyn = _Dynamics(robot, trajectory)
    Ts = np.sort(np.asarray(durations, dtype=float))
    rows = np.array([dyn.at(float(T)) for T in Ts])
    return EnergyCurve(Ts, rows[:, 0], rows[:, 1], rows[:, 2], float(chosen))


def _refined_effort_factor(robot: Robot, trajectory: Trajectory, dyn: _Dynamics, effort: np.ndarray,
                           binding: float = math.inf) -> np.ndarray:
    """The effort factor per joint from the uniform samples of ``dyn``, refined around the binding samples: for each
    joint whose uniform factor is within :data:`REFINE_REACH` of ``binding`` (the smallest factor of the other limits)
    or of the smallest effort factor, :data:`REFINE_POINTS` more samples on both intervals next to each of its
    :data:`REFINE_PEAKS` lowest per-sample factors (the torque peaks between the uniform samples that set the
    duration). A joint whose factor is farther than that cannot set the duration: the peak between two samples of a
    smooth torque differs from the sampled one by far less than :data:`REFINE_REACH` (a factor of 1.25 on k is 1.56
    on the torque left to the motion)."""
    h, g = dyn.h, dyn.g
    uniform = _effort_factor(h, g, effort)
    if not np.isfinite(effort).any() or np.any(np.abs(g) > effort):
        return uniform
    near = np.isfinite(effort) & (uniform <= REFINE_REACH * min(binding, float(uniform.min())))
    if not near.any():
        return uniform
    with np.errstate(divide="ignore", invalid="ignore"):
        room = np.where(h > 0.0, (effort - g) / h, np.where(h < 0.0, (effort + g) / -h, np.inf))
    dt = float(np.diff(dyn.t).max())
    centres = np.unique(dyn.t[np.argsort(room, axis=0)[:REFINE_PEAKS][:, near].ravel()])
    extra = np.unique(np.clip((centres[:, None] + np.linspace(-dt, dt, 2 * REFINE_POINTS + 1)[None]).ravel(),
                              0.0, dyn.T0))
    q, qd, qdd = trajectory(extra)
    h2, g2 = _torque_parts(robot, q, qd, qdd)
    return np.minimum(uniform, _effort_factor(h2, g2, effort))


@dataclass(frozen=True)
class _Shortest:
    """What :func:`shortest` finds: the duration [s], the ``(limit, joint index)`` that sets it, and the kinematic
    peaks of the path at its own timing: per limit, the rigorous peak per joint ``(nq,)`` and the power of the time
    scale it grows with (velocity 1, acceleration 2, jerk 3)."""

    duration: float
    limit: str
    joint: int
    peaks: dict[str, tuple[np.ndarray, int]]


def _shortest(robot: Robot, trajectory: Trajectory, effort_margin: float, dyn: _Dynamics) -> _Shortest:
    """The shortest duration of the path within the limits and ``(limit, joint)`` that sets it: the factors of
    :func:`cfpath.trajectory.timing.limit_report`, the kinematic peaks on :data:`SAMPLES` samples, the torques of
    ``dyn``.

    Raises:
        PlanningError: Gravity alone exceeds an effort limit on the path, or the path does not move.
    """
    limits = _limits(robot)
    t = _grid(trajectory, SAMPLES)
    h = float(np.diff(t).max())
    _, qd, qdd, jerk = derivatives(trajectory, t)
    jerk_bound, snap_bound = _bounds(trajectory)
    peaks = {"velocity": (np.abs(qd).max(axis=0) + trajectory.acceleration_bound() * h / 2.0, 1),
             "acceleration": (np.abs(qdd).max(axis=0) + jerk_bound * h / 2.0, 2)}
    if is_c2(trajectory):  # C²: the jerk is bounded
        peaks["jerk"] = (np.abs(jerk).max(axis=0) + snap_bound * h / 2.0, 3)
    factor = {kind: _ratio(getattr(limits, kind), peak, float(power)) for kind, (peak, power) in peaks.items()}
    binding = min(float(f.min()) for f in factor.values())
    factor["effort"] = _refined_effort_factor(robot, trajectory, dyn, limits.effort * (1.0 - effort_margin), binding)
    name, joint, k = "velocity", 0, math.inf
    for kind, f in factor.items():
        j = int(np.argmin(f))
        if f[j] < k:
            name, joint, k = kind, j, float(f[j])
    if k == 0.0:
        raise PlanningError(f"{robot.joint_label(joint)}: gravity alone exceeds its effort limit "
                            f"(with effort_margin = {effort_margin}) on this path; no duration can keep it",
                            constraint="effort_limit")
    if not math.isfinite(k):
        raise PlanningError("no limit constrains this path (it does not move): its duration is arbitrary",
                            constraint="velocity_limit")
    return _Shortest(trajectory.duration / k, name, joint, peaks)


def _check_scaled(robot: Robot, peaks: dict[str, tuple[np.ndarray, int]], k: float, what: str) -> None:
    """Raise PlanningError if the path run ``k`` times faster than the timing of ``peaks`` (see :class:`_Shortest`)
    may exceed a velocity, acceleration or jerk limit.

    The scaled trajectory is not evaluated again: each peak is a rigorous bound of a derivative of order p over the reference's continuous time (sampled maxima
    plus the allowance between samples), and that derivative of the path run k times faster is k^p times it at the
    corresponding time, so ``k^p · peak`` bounds it over the whole scaled trajectory.
    """
    for kind, (peak, power) in peaks.items():
        limit = getattr(robot, f"{kind}_limit")
        excess = peak * k**power - limit
        j = int(np.argmax(excess))
        if excess[j] > 1e-9 * max(1.0, float(limit[j])):
            unit = robot.unit(j, power)
            raise PlanningError(
                f"{what} exceeds the {kind} limit of {robot.joint_label(j)} by up to {excess[j]:.4g} "
                f"{unit} (limit {limit[j]:.4g} {unit})", constraint=f"{kind}_limit", amount=float(excess[j]))


def reference_duration(robot: Robot, nominal: Trajectory) -> float:
    """The duration [s] at which ``nominal`` (any timing) peaks at :data:`REFERENCE_SPEED_FRACTION` of the velocity
    limits (of the acceleration limits where no joint has a finite velocity limit), at least 0.1 s."""
    speed = nominal.velocity_bound() * nominal.duration  # at T = 1 s
    finite = np.isfinite(robot.velocity_limit)
    if finite.any() and speed[finite].max() > 0.0:
        T = float((speed[finite] / (REFERENCE_SPEED_FRACTION * robot.velocity_limit[finite])).max())
    else:
        acc = nominal.acceleration_bound() * nominal.duration**2
        T = math.sqrt(float((acc / (REFERENCE_SPEED_FRACTION * robot.acceleration_limit)).max()))
    return max(T, 0.1)


def _golden(f, lo: float, hi: float, iterations: int = 40) -> tuple[float, float]:
    """Minimum of ``f`` on ``[lo, hi]`` by golden-section search: ``(x, f(x))``."""
    r = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = hi - r * (hi - lo), lo + r * (hi - lo)
    fa, fb = f(a), f(b)
    for _ in range(iterations):
        if hi - lo <= 1e-5 * hi:
            break
        if fa < fb:
            hi, b, fb = b, a, fa
            a = hi - r * (hi - lo)
            fa = f(a)
        else:
            lo, a, fa = a, b, fb
            b = lo + r * (hi - lo)
            fb = f(b)
    return (a, fa) if fa < fb else (b, fb)


def _limits(robot: Robot) -> JointLimits:
    return JointLimits(robot.velocity_limit, robot.acceleration_limit, robot.jerk_limit, robot.effort_limit)


def timed_plan(planner, robot: Robot, mode: str, max_duration: float | None, effort_margin: float, nominal: Trajectory,
               certificate_tolerance: float, tolerance: float):
    """:func:`cfpath.plan` for ``duration="min-time"`` or ``"min-energy"`` (see the module docstring).

    Args:
        planner: ``planner(T)`` plans at the fixed duration T [s] (the other arguments of :func:`cfpath.plan` bound).
        robot: The robot.
        mode: ``"min-time"`` or ``"min-energy"``.
        max_duration: The deadline of ``"min-energy"`` [s] (required there; an upper bound for ``"min-time"``).
        effort_margin: Fraction of the effort limits kept free, in [0, 1).
        nominal: The nominal trajectory at any timing (for the reference duration).
        certificate_tolerance: The plan's certificate tolerance [m].
        tolerance: The plan's clearance tolerance [m].

    Returns:
        The plan at the duration found, with ``limiting`` and (min-energy) ``energy_curve`` set.
    """
    reference = planner(reference_duration(robot, nominal))
    dyn = _Dynamics(robot, reference.trajectory)
    found = _shortest(robot, reference.trajectory, effort_margin, dyn)
    t_min, limit, joint = found.duration, found.limit, found.joint
    t_min *= 1.0 + 1e-6  # the factors are exact; keep round-off on the admissible side
    limiting: tuple[str, str | None] = (limit, robot.joint_names[joint])
    if max_duration is not None and t_min > max_duration:
        raise PlanningError(
            f"duration={mode!r}: the shortest duration within the limits is {t_min:.4g} s (set by the {limit} limit "
            f"of {robot.joint_label(joint)}), longer than max_duration = {max_duration:.4g} s",
            constraint=f"{limit}_limit", amount=float(t_min - max_duration))
    T, curve = t_min, None
    if mode == "min-energy":
        assert max_duration is not None
        grid = np.linspace(t_min, max_duration, ENERGY_GRID)
        rows = np.array([dyn.at(float(x)) for x in grid])
        E = rows[:, 0]
        i = int(np.argmin(E))
        best, best_E = _golden(lambda x: dyn.at(x)[0], float(grid[max(i - 1, 0)]), float(grid[min(i + 1, len(grid) - 1)]))
        T = best if best_E < E[i] else float(grid[i])
        curve = EnergyCurve(grid, rows[:, 0], rows[:, 1], rows[:, 2], T)
        if T >= max_duration * (1.0 - 1e-9):
            limiting = ("deadline", None)
        elif T > t_min * (1.0 + 1e-6):
            limiting = ("energy", None)
    traj = scaled(reference.trajectory, T)
    if curve is not None:
        curve = replace(curve, chosen=traj.duration)
    c = traj.duration / reference.duration
    _check_scaled(robot, found.peaks, 1.0 / c, f"the {mode} trajectory")
    checker = reference.scene.checker(robot)
    cert = reference.certificate
    if cert is None or checker.timed:
        # obstacles that move in time meet the path at other times: a new certificate, the one that counts
        checker.reset()
        cert = certify(checker, traj, tolerance=certificate_tolerance, sufficient=reference.clearance,
                       max_gap=tolerance)
        if cert.lower_bound < reference.clearance:
            raise PlanningError(
                f"duration={mode!r}: the re-certified {T:.4g} s trajectory proves only {cert.lower_bound:.4g} m, below "
                f"the clearance {reference.clearance:.4g} m", constraint="clearance",
                amount=float(reference.clearance - cert.lower_bound))
        names = reference.scene.names
        per_obstacle = {name: float(cert.obstacle_sampled_min[o]) for o, name in enumerate(names)}
        found_clearance, found_time = cert.lower_bound, cert.t_min
    else:
        # still obstacles: the certificate bounds the distance at every configuration of the path, which the scaled
        # trajectory runs through in the same order (q_T(t) = q_ref(t / c)): it holds as it is, its times scaled
        cert = cert._replace(t_min=cert.t_min * c)
        per_obstacle = dict(reference.obstacle_clearance)
        found_clearance, found_time = reference.min_clearance, reference.min_clearance_time * c
    return replace(reference, trajectory=traj, nominal=scaled(reference.nominal, T), min_clearance=found_clearance,
                   min_clearance_time=found_time, obstacle_clearance=per_obstacle, certificate=cert,
                   limiting=limiting, energy_curve=curve, reference_duration=reference.duration,
                   certificate_samples=None)  # (the reference's samples are of another time scale)


@dataclass(frozen=True)
class RetimedPlan:
    """A certified plan's path re-timed by TOPP-RA (:meth:`cfpath.Plan.retimed`): what :func:`cfpath.simulate`
    tracks (its ``trajectory``, with the ``scene`` for the executed clearance).

    Attributes:
        robot: The robot.
        scene: The obstacles.
        trajectory: The re-timed motion (same configurations as ``plan.trajectory``, another timing).
        plan: The certified plan; its ``min_clearance`` holds for ``trajectory`` too (same configurations, and
            only still obstacles: :meth:`cfpath.Plan.retimed` refuses a scene with moving ones).
        method: ``"toppra"``.
    """

    robot: Robot
    scene: Scene
    trajectory: Retimed
    plan: object
    method: str = "toppra"

    @property
    def duration(self) -> float:
        """Duration of the re-timed motion [s]."""
        return self.trajectory.duration

    @property
    def min_clearance(self) -> float:
        """The plan's certified clearance [m] (the path is the same)."""
        return float(self.plan.min_clearance)  # type: ignore[attr-defined]


def retimed_plan(plan, method: str, gridpoints: int, effort: bool, effort_margin: float) -> RetimedPlan:
    """:meth:`cfpath.Plan.retimed`: TOPP-RA within the robot's velocity, acceleration and effort limits (the
    acceleration limits apply even when they are the generic defaults, as for ``"min-time"``)."""
    if method != "toppra":
        raise InvalidArgument(f'retiming method must be "toppra", got {method!r}')
    if not 0.0 <= float(effort_margin) < 1.0:
        raise InvalidArgument(f"effort_margin must be in [0, 1), got {effort_margin!r}")
    moving = [name for name, ob in zip(plan.scene.names, plan.scene.obstacles) if ob.motion is not None]
    if moving:
        # the certificate bounds the distance at each configuration at the time the plan reaches it: re-timed, the
        # path reaches it at another time, where a moving obstacle is elsewhere (audit: a UR5 plan certified at
        # 50 mm, re-timed from 5 s to 1.12 s, went 73 mm into a moving sphere)
        raise InvalidArgument(
            f"Plan.retimed() cannot keep the clearance certificate among moving obstacles ({', '.join(moving)}): "
            "the re-timed path reaches each configuration at another time, where they are elsewhere; plan with "
            "duration=\"min-time\" instead (it certifies the timing it returns against their motion)")
    robot = plan.robot
    limits = _limits(robot)
    if effort_margin:
        limits = replace(limits, effort=limits.effort * (1.0 - effort_margin))
    return RetimedPlan(robot, plan.scene, retime(robot, plan.trajectory, limits, gridpoints=gridpoints,
                                                 effort=effort), plan)
