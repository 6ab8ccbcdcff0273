"""Replanning while the arm moves: observe the obstacles, predict them, replan from the desired state, splice.

``cfpath.simulate(plan, controller, replan=cfpath.Replanner(period=0.05))`` runs a :class:`Replanner` over the
plan. Every ``period`` [s], at time t_k on the plan's clock:

1. **Observe** every obstacle of ``plan.scene`` (the true scene, with its true motions): its pose and velocity at
   ``t_k − latency`` plus seeded Gaussian noise (:class:`Sensing`); fixed obstacles are observed as they are.
2. **Predict**: constant linear and angular velocity from the observation (:class:`~cfpath.geometry.moving.Linear`),
   for ``horizon`` seconds after it if a horizon is given (then held: :class:`~cfpath.geometry.moving.Waypoints`,
   without rotation).
3. **Replan** from the *desired* state at t_k (``start_state``, the running reference's q, q̇, q̈) to the plan's goal,
   arriving at the plan's arrival time (at least ``min_duration`` later), on the prediction (``t0 = t_k``), with the
   smooth bump and windows at least ``min_window`` long (:class:`WidenedLayouts`), and **splice** it on
   (:func:`cfpath.splice`: no jump in q, q̇, q̈).
4. If the replan fails, the running reference is kept while it still holds the clearance against the new prediction
   (certified from t_k to its end, :func:`cfpath.certify`); otherwise the arm is brought to a **safe stop** along
   the current path (:class:`SafeStop`: the path re-timed so its speed falls smoothly to zero in ``stop_time``
   [s], so velocities only shrink and the positions stay on the path, inside the joint limits it kept).

The desired state never depends on the plant's measured state, so the replanner runs ahead of the integration,
causally (replan k uses only observations up to t_k): the rollout then tracks the spliced reference. Counted and
reported in :class:`ReplanReport` (``rollout.replan``): replans, failures, kept references, safe stops, replan wall
and CPU times (p50/p99); the rollout's executed clearance is measured against the true obstacles at the true times.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ._validate import positive
from .certify import certify
from .errors import PlanningError
from .geometry.moving import Linear, Waypoints, placement_at
from .planning.strategy import DEFAULT_STRATEGY, Strategy
from .scene import Scene
from .splice import Spliced, splice

__all__ = ["ReplanEvent", "ReplanReport", "Replanner", "SafeStop", "Sensing", "WidenedLayouts", "observe"]

#: [s] step of the central differences that give an observed obstacle's velocity
_DIFFERENCE_STEP = 1e-4


@dataclass(frozen=True)
class Sensing:
    """How the obstacles are observed: the true state plus noise, late.

    Attributes:
        position_noise: Standard deviation of the observed centre, per axis [m].
        velocity_noise: Standard deviation of the observed velocity, per axis [m/s].
        latency: Age of an observation when it is used [s].
        seed: Seed of the noise (required when any noise is non-zero).
    """

    position_noise: float = 0.0
    velocity_noise: float = 0.0
    latency: float = 0.0
    seed: int | None = None

    def __post_init__(self) -> None:
        for name, unit in (("position_noise", "m"), ("velocity_noise", "m/s"), ("latency", "s")):
            object.__setattr__(self, name, positive(getattr(self, name), f"Sensing.{name}", unit, allow_zero=True))
        if (self.position_noise or self.velocity_noise) and self.seed is None:
            raise ValueError("Sensing with noise needs an explicit seed (pass seed=<int>) so replans are reproducible")


def observe(scene: Scene, t: float, sensing: Sensing, rng: np.random.Generator | None,
            horizon: float | None = None) -> Scene:
    """The predicted scene from observing ``scene`` at time ``t`` [s], on a clock that starts at ``t`` (its time
    0 is ``t``).

    Each moving obstacle's pose and velocities at ``t − latency`` (central differences of its true motion), with
    noise, extrapolated at constant velocity (for ``horizon`` [s] after the observation, then held, if given).
    """
    seen = t - sensing.latency
    obstacles = []
    for ob in scene.obstacles:
        if getattr(ob, "motion", None) is None:
            obstacles.append(ob)
            continue
        h = _DIFFERENCE_STEP
        before, now, after = (placement_at(ob, seen + s) for s in (-h, 0.0, h))
        v = (after.translation - before.translation) / (2.0 * h)
        w = pin.log3(after.rotation @ before.rotation.T) / (2.0 * h)
        centre = np.array(now.translation)
        if rng is not None:
            centre = centre + rng.normal(0.0, sensing.position_noise, 3) if sensing.position_noise else centre
            v = v + rng.normal(0.0, sensing.velocity_noise, 3) if sensing.velocity_noise else v
        rotation = now.rotation
        if horizon is None or np.linalg.norm(w) > 0.0:
            # the pose at time 0 (= t) that moves through the observation (at −latency) at constant velocity
            motion: Linear | Waypoints = Linear(velocity=v, angular_velocity=w)
            pose = motion.placement(pin.SE3(rotation, centre), sensing.latency)
        else:
            lag = -sensing.latency
            motion = Waypoints(np.array([lag, lag + horizon]), np.array([centre, centre + v * horizon]))
            pose = pin.SE3(rotation, centre)
        changes: dict = {"center": np.array(pose.translation), "motion": motion}
        if "rpy" in ob.__dict__:
            changes["rpy"] = np.array(pin.rpy.matrixToRpy(pose.rotation))
        obstacles.append(dataclasses.replace(ob, **changes))
    return Scene(obstacles)


@dataclass(frozen=True)
class SafeStop:
    """The path of ``trajectory`` from ``t_stop`` on, re-timed so that it stops in ``stop_time`` [s].

    Path parameter ``s(τ) = τ − τ³/T² + τ⁴/(2T³)`` (T = ``stop_time``): ``ṡ`` falls from 1 to 0 with zero slope at
    both ends, so q, q̇, q̈ are continuous with the trajectory's at ``t_stop``, every velocity only shrinks
    (``q̇ = q'(s) ṡ``, ``0 <= ṡ <= 1``) and the arm rests at ``q(t_stop + T/2)``, on the path.

    Attributes:
        trajectory: The running trajectory (callable ``t -> (q, qd, qdd)``).
        t_stop: When the stop begins, on ``trajectory``'s clock [s].
        stop_time: How long the stop takes [s].
    """

    trajectory: object
    t_stop: float
    stop_time: float

    @property
    def duration(self) -> float:
        """The stop's duration [s] (it holds still after it)."""
        return self.stop_time

    @property
    def nq(self) -> int:
        """Number of joints."""
        return int(self.trajectory.nq)  # type: ignore[attr-defined]

    @property
    def goal(self) -> np.ndarray:
        """Where the arm stops [rad]."""
        return self(self.stop_time)[0]

    def __call__(self, t):
        """Positions, velocities and accelerations at times ``t`` [s] from the start of the stop."""
        t_arr = np.asarray(t, dtype=float)
        scalar = t_arr.ndim == 0
        T = self.stop_time
        tau = np.clip(t_arr.reshape(-1), 0.0, T)
        x = tau / T
        s = tau - tau**3 / T**2 + tau**4 / (2.0 * T**3)
        ds = 1.0 - 3.0 * x**2 + 2.0 * x**3
        dds = (-6.0 * x + 6.0 * x**2) / T
        q, qd, qdd = self.trajectory(self.t_stop + s)  # type: ignore[operator]
        out_qd = qd * ds[:, None]
        out_qdd = qdd * (ds * ds)[:, None] + qd * dds[:, None]
        if scalar:
            return q[0], out_qd[0], out_qdd[0]
        return q, out_qd, out_qdd


@dataclass(frozen=True)
class ReplanEvent:
    """One replanning period.

    Attributes:
        t: Time on the plan's clock [s].
        outcome: ``"replanned"``, ``"kept"`` (replan failed, the running reference still clears the prediction),
            ``"stopped"`` (replan failed and the reference does not clear it: safe stop) or ``"idle"`` (too close
            to the arrival time to replan: the reference is kept).
        wall_time: Wall time of the replan (planning and checks) [s].
        detail: The planning error's message for failures, else "".
        cpu_time: CPU time of this process during the replan [s] (``time.process_time``: unlike the wall time, it
            does not count time other processes held the CPU).

    (``"stopping"``: a replan failed while a safe stop runs; the stop goes on.)
    """

    t: float
    outcome: str
    wall_time: float
    detail: str = ""
    cpu_time: float = 0.0


@dataclass(frozen=True)
class ReplanReport:
    """What the replanner did (``rollout.replan``).

    Attributes:
        events: Every period's :class:`ReplanEvent`.
        trajectory: The spliced reference the rollout tracked.
    """

    events: tuple[ReplanEvent, ...]
    trajectory: object = field(repr=False)

    @property
    def replans(self) -> int:
        """Successful replans."""
        return sum(e.outcome == "replanned" for e in self.events)

    @property
    def failures(self) -> int:
        """Replans that failed (kept or stopped)."""
        return sum(e.outcome in ("kept", "stopped", "stopping") for e in self.events)

    @property
    def stops(self) -> int:
        """Safe stops."""
        return sum(e.outcome == "stopped" for e in self.events)

    @property
    def kept(self) -> int:
        """Failed replans whose running reference still held the clearance."""
        return sum(e.outcome == "kept" for e in self.events)

    def replan_time(self, percentile: float, *, cpu: bool = False) -> float:
        """A percentile of the replan wall times [s] (CPU times with ``cpu``; NaN if none ran)."""
        times = [e.cpu_time if cpu else e.wall_time for e in self.events if e.outcome != "idle"]
        return float(np.percentile(times, percentile)) if times else math.nan


@dataclass(frozen=True)
class WidenedLayouts:
    """A layout generator (:class:`~cfpath.planning.strategy.LayoutGenerator`) whose windows last at least
    ``min_period`` [s]: each shorter window of ``inner``'s layouts is widened about its middle (kept inside the
    trajectory), overlapping windows are merged, and a layout equal to an earlier one is skipped.

    Why: a replan from a moving state can meet a brief dip below the clearance (a few ms), and its window, a few ms
    long, has a huge acceleration bound (``48 |a| / T'²``) that makes the whole trajectory's certificate sample
    densely: on bench_moving's slowest replans such a layout cost ~0.5 s before the next layout succeeded.
    A window of at least ``min_period`` deviates the path a little longer but is smooth and cheap to certify.
    Deterministic: the layouts are a function of the encounters.
    """

    inner: object
    min_period: float

    def __call__(self, encounters, duration: float, period: float | None, scale: float, mode: str):
        seen: list = []
        for spans, spacing in self.inner(encounters, duration, period, scale, mode):  # type: ignore[operator]
            if period is None and mode == "optimised":
                spans = _widened(spans, self.min_period, duration)
            if spans in seen:
                continue
            seen.append(spans)
            yield spans, spacing


def _widened(spans, min_period: float, duration: float) -> list:
    """``spans`` ``(t_start, period, obstacles, t_closest)`` with every period at least ``min_period`` [s]."""
    out: list[list] = []
    for t0, T, obstacles, t_closest in sorted(spans, key=lambda s: s[0]):
        if T < min_period:
            width = min(min_period, duration)
            t0 = min(max(t0 + 0.5 * T - 0.5 * width, 0.0), duration - width)
            T = width
        if out and t0 < out[-1][0] + out[-1][1] - 1e-12:  # overlaps the previous window: one window for both
            prev = out[-1]
            start, end = prev[0], max(prev[0] + prev[1], t0 + T)
            out[-1] = [start, end - start, prev[2] | obstacles, 0.5 * (start + end)]
        else:
            out.append([t0, T, obstacles, t_closest])
    return [(float(a), float(b), frozenset(c), float(d)) for a, b, c, d in out]


@dataclass(frozen=True)
class Replanner:
    """Replan every ``period`` against observed, predicted obstacles (see the module docstring).

    Attributes:
        period: Time between replans [s].
        horizon: How long a constant-velocity prediction is trusted after its observation [s] (then held); None:
            for ever.
        sensing: How the obstacles are observed.
        clearance: d0 of the replans [m]; default the plan's.
        min_duration: Shortest replan [s]; with less time left before the arrival, the reference is kept.
        stop_time: Duration of a safe stop [s].
        strategy: The planner's strategy for replans (default cfpath's; ``Strategy(rescue=None)`` skips the rescue
            pass, which can take ~10× longer, but then more replans fail: measured on bench_moving, one of 100
            scenes then stopped the arm in the obstacle's way, which a safe stop cannot prevent).
        min_window: Shortest avoidance window of a replan [s] (:class:`WidenedLayouts` around the strategy's
            layouts); None: the strategy's windows as they are.
    """

    period: float = 0.05
    horizon: float | None = None
    sensing: Sensing = field(default_factory=Sensing)
    clearance: float | None = None
    min_duration: float = 0.5
    stop_time: float = 0.5
    strategy: Strategy = DEFAULT_STRATEGY
    min_window: float | None = 0.5

    def __post_init__(self) -> None:
        object.__setattr__(self, "period", positive(self.period, "Replanner.period", "s"))
        if self.horizon is not None:
            object.__setattr__(self, "horizon", positive(self.horizon, "Replanner.horizon", "s"))
        if self.clearance is not None:
            object.__setattr__(self, "clearance", positive(self.clearance, "Replanner.clearance", "m", allow_zero=True))
        object.__setattr__(self, "min_duration", positive(self.min_duration, "Replanner.min_duration", "s"))
        object.__setattr__(self, "stop_time", positive(self.stop_time, "Replanner.stop_time", "s"))
        if self.min_window is not None:
            object.__setattr__(self, "min_window", positive(self.min_window, "Replanner.min_window", "s"))
        if not isinstance(self.sensing, Sensing):
            raise TypeError(f"Replanner.sensing must be a cfpath.Sensing, got {type(self.sensing).__name__}")

    def run(self, plan, until: float) -> ReplanReport:
        """Replan ``plan`` (a :class:`cfpath.Plan`) every period from ``period`` to ``until`` [s]; the report's
        ``trajectory`` is the spliced reference."""
        from .planning.plan import plan as make_plan

        robot, truth, goal = plan.robot, plan.scene, plan.goal
        clearance = plan.clearance if self.clearance is None else self.clearance
        arrival = plan.duration
        sensing = self.sensing
        rng = np.random.default_rng(sensing.seed) if sensing.seed is not None else None
        strategy = self.strategy
        if self.min_window is not None:
            strategy = dataclasses.replace(strategy, layouts=WidenedLayouts(strategy.layouts, self.min_window))
        reference: object = plan.trajectory
        events = []
        n = math.floor(until / self.period + 1e-9)
        for k in range(1, n + 1):
            t_k = k * self.period
            remaining = arrival - t_k
            begin, begin_cpu = time.perf_counter(), time.process_time()
            if remaining < self.min_duration:
                events.append(ReplanEvent(t_k, "idle", 0.0))
                continue
            predicted = observe(truth, t_k, sensing, rng, self.horizon)  # on the clock of the replan (0 at t_k)
            state = reference(t_k)  # type: ignore[operator]
            try:
                new = make_plan(robot, predicted, None, goal, remaining, clearance, start_state=state,
                                bump_kind="smooth", strategy=strategy)
            except PlanningError as exc:
                piece = _running(reference, t_k)
                if isinstance(piece[0], SafeStop):  # already stopping: the stop goes on
                    events.append(ReplanEvent(t_k, "stopping", time.perf_counter() - begin, str(exc),
                                              time.process_time() - begin_cpu))
                elif _still_clear(robot, predicted, piece, t_k, arrival, clearance):
                    events.append(ReplanEvent(t_k, "kept", time.perf_counter() - begin, str(exc),
                                              time.process_time() - begin_cpu))
                else:
                    reference = Spliced(reference, SafeStop(reference, t_k, self.stop_time), t_k)
                    # the arrival moves back by the stop: later replans start from the (nearly) stopped arm
                    arrival = t_k + self.stop_time + max(remaining, self.min_duration)
                    events.append(ReplanEvent(t_k, "stopped", time.perf_counter() - begin, str(exc),
                                              time.process_time() - begin_cpu))
                continue
            reference = splice(reference, new.trajectory, t_k, tolerance=1e-6)
            events.append(ReplanEvent(t_k, "replanned", time.perf_counter() - begin, "",
                                      time.process_time() - begin_cpu))
        return ReplanReport(tuple(events), reference)


def _running(reference, t: float) -> tuple[object, float]:
    """The piece of a spliced reference that runs at time ``t``, and the time its own clock starts at [s]."""
    offset = 0.0
    while isinstance(reference, Spliced):
        if t - offset < reference.t_splice:
            reference = reference.old
        else:
            offset += reference.t_splice
            reference = reference.new
    return reference, offset


def _still_clear(robot, predicted: Scene, piece: tuple[object, float], t_k: float, t_end: float,
                 clearance: float) -> bool:
    """Whether the running piece of the reference stays at least ``clearance`` from the predicted obstacles
    (``predicted``'s clock starts at ``t_k``) from ``t_k`` to ``t_end`` [s] (certified, :func:`cfpath.certify`)."""
    traj, offset = piece
    if not hasattr(traj, "acceleration_bound"):
        return False
    checker = predicted.shifted(offset - t_k).checker(robot)  # on the piece's clock
    checker.reset()
    start = t_k - offset
    end = min(t_end - offset, traj.duration)  # type: ignore[attr-defined]
    if end <= start:
        return True
    return certify(checker, traj, t_start=start, t_end=end).lower_bound >= clearance  # type: ignore[arg-type]
