"""Replanning while the arm moves: observe the obstacles, predict them, replan from the desired state, splice.

``cfpath.simulate(plan, controller, replan=cfpath.Replanner(period=0.05))`` runs a :class:`Replanner` over the
plan. Every ``period`` [s], at time t_k on the plan's clock:

1. **Observe** every obstacle of ``plan.scene`` (the true scene, with its true motions): its pose and velocity at
   ``t_k − latency`` plus seeded Gaussian noise (:class:`Sensing`); fixed obstacles are observed as they are.
2. **Predict**: constant linear and angular velocity from the observation (:class:`~cfpath.geometry.moving.Linear`),
   for ``horizon`` seconds after it if a horizon is given (then held: :class:`~cfpath.geometry.moving.Waypoints`,
   without rotation).
3. **Hold** the running reference if it is still certified against the new prediction: the certificate it was
   planned with (per obstacle, over the rest of it) less how far the new prediction moves any obstacle point from
   where the certified one put it (:func:`cfpath.geometry.moving.drift`, no distance query) is still at least the
   clearance, over the whole rest or on every interval of the certificate (its bound there less the drift there:
   :mod:`cfpath.replan.hold`). The initial plan is never held this way (its certificate may be of another scene than
   ``plan.scene``, e.g. the obstacle frozen where it is at t = 0).
4. Otherwise **replan** from the *desired* state at t_k (``start_state``, the running reference's q, q̇, q̈) to the
   plan's goal, arriving at the plan's arrival time (at least ``min_duration`` later), on the prediction
   (``t0 = t_k``), with the smooth bump and windows at least ``min_window`` long (:class:`WidenedLayouts`), against
   the obstacles alone with its self clearance certified apart (:mod:`cfpath.replan.self_check`), and **splice** it on
   (:func:`cfpath.splice`: no jump in q, q̇, q̈).
5. If the replan fails, the running reference is kept while it still holds the clearance against the new prediction
   (certified from t_k to its end, :func:`cfpath.certify`); otherwise the arm is brought to a **safe stop** along
   the current path (:class:`SafeStop`: the path re-timed so its speed falls smoothly to zero, so velocities only
   shrink and the positions stay on the path, inside the joint limits it kept; the stop takes the shortest
   duration from ``stop_time`` [s] on whose sampled peaks keep the acceleration limits, and the jerk limits on a C²
   reference: :func:`cfpath.replan.splice.safe_stop`; a longer stop runs further along the uncertified path).

The desired state never depends on the plant's measured state, so the replanner runs ahead of the integration,
causally (replan k uses only observations up to t_k): the rollout then tracks the spliced reference. Counted and
reported in :class:`ReplanReport` (``rollout.replan``): replans, held references, failures, kept references, safe
stops, replan wall and CPU times of every period (p50/p99); the rollout's executed clearance is measured against
the true obstacles at the true times.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np

from .._validate import positive
from ..errors import PlanningError
from ..geometry.scene import Scene
from ..planning.certify import Certificate, certify
from ..planning.strategy import DEFAULT_STRATEGY, Strategy
from ..trajectory import Trajectory
from ..trajectory.timing import is_c2
from .hold import _Certified, _intervals
from .models import ReplanModels
from .report import ReplanEvent, ReplanReport
from .self_check import SelfCheck
from .sensing import Sensing, _observed
from .splice import SafeStop, Spliced, safe_stop, splice
from .strategy import WarmStart, WidenedLayouts

__all__ = ["Replanner"]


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
        stop_time: Shortest safe stop [s]: a stop takes the shortest of ``stop_time`` ×
            :data:`cfpath.replan.splice.STOP_LADDER` whose sampled peaks keep the robot's acceleration limits (and jerk
            limits on a C² reference), :func:`cfpath.replan.splice.safe_stop`; the event's detail says how long it
            took (up to 16 × ``stop_time``, running half that long along the path).
        strategy: The planner's strategy for replans (default cfpath's; ``Strategy(rescue=None)`` skips the rescue
            pass, which can take ~10× longer, but then more replans fail: measured on bench_moving, one of 100
            scenes then stopped the arm in the obstacle's way, which a safe stop cannot prevent).
        min_window: Shortest avoidance window of a replan [s] (:class:`WidenedLayouts` around the strategy's
            layouts); None: the strategy's windows as they are.
        tolerance: The replans' ``tolerance`` [m] (:func:`cfpath.plan`: their window minima land in
            ``[clearance, clearance + tolerance]``).
        certificate_tolerance: The replans' ``certificate_tolerance`` [m] (:func:`cfpath.plan`).
        hold: Hold the running reference while its certificate holds against the new prediction (step 3 of the
            module docstring); False: replan every period (each replan re-optimises the windows from the current
            state, which can lower the energy, at a full plan's cost every period).
        warm_start: Start each replan's window solver from the last replan's amplitude of the window it overlaps
            most (:class:`~cfpath.replan.strategy.WarmStart`; the replans stay a function of the observations);
            False: from zero.
        margin: Replan at ``clearance + margin`` [m], at the clearance if that fails; held at the clearance.
        split_self: Plan each replan against the obstacles alone and certify its self-collision clearance apart
            (:mod:`cfpath.replan.self_check`), with the self pairs in the plan only where that certificate falls short
            or the plan fails; False: every replan with the self pairs (:func:`cfpath.plan`'s default).
    """

    period: float = 0.05
    horizon: float | None = None
    sensing: Sensing = field(default_factory=Sensing)
    clearance: float | None = None
    min_duration: float = 0.5
    stop_time: float = 0.5
    strategy: Strategy = DEFAULT_STRATEGY
    min_window: float | None = 0.5
    tolerance: float = 1e-3
    certificate_tolerance: float = 2.5e-4
    hold: bool = True
    warm_start: bool = True
    margin: float = 0.0
    split_self: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "period", positive(self.period, "Replanner.period", "s"))
        if self.horizon is not None:
            object.__setattr__(self, "horizon", positive(self.horizon, "Replanner.horizon", "s"))
        if self.clearance is not None:
            object.__setattr__(self, "clearance", positive(self.clearance, "Replanner.clearance", "m", allow_zero=True))
        object.__setattr__(self, "min_duration", positive(self.min_duration, "Replanner.min_duration", "s"))
        object.__setattr__(self, "stop_time", positive(self.stop_time, "Replanner.stop_time", "s"))
        object.__setattr__(self, "margin", positive(self.margin, "Replanner.margin", "m", allow_zero=True))
        if self.min_window is not None:
            object.__setattr__(self, "min_window", positive(self.min_window, "Replanner.min_window", "s"))
        if not isinstance(self.sensing, Sensing):
            raise TypeError(f"Replanner.sensing must be a cfpath.Sensing, got {type(self.sensing).__name__}")

    def run(self, plan, until: float) -> ReplanReport:
        """Replan ``plan`` (a :class:`cfpath.Plan`) every period from ``period`` to ``until`` [s]; the report's
        ``trajectory`` is the spliced reference."""
        from ..planning.plan import plan as make_plan

        robot, truth, goal = plan.robot, plan.scene, plan.goal
        clearance = plan.clearance if self.clearance is None else self.clearance
        arrival = plan.duration
        sensing = self.sensing
        rng = np.random.default_rng(sensing.seed) if sensing.seed is not None else None
        strategy = self.strategy
        if self.min_window is not None:
            strategy = dataclasses.replace(strategy, layouts=WidenedLayouts(strategy.layouts, self.min_window))
        reference: object = plan.trajectory
        models = ReplanModels(robot, truth)  # set-up, before the first period (the report's setup_time)
        # what the running piece is certified against (None: the initial plan, whose scene may not be the one its
        # certificate was computed on, and safe stops)
        certified: _Certified | None = None
        warm: tuple = ()  # the last replan's windows on the plan's clock (WarmStart)
        events = []
        n = math.floor(until / self.period + 1e-9)
        for k in range(1, n + 1):
            t_k = k * self.period
            remaining = arrival - t_k
            begin, begin_cpu = time.perf_counter(), time.process_time()

            def event(outcome: str, detail: str = "", t_k=t_k, begin=begin, begin_cpu=begin_cpu) -> ReplanEvent:
                return ReplanEvent(t_k, outcome, time.perf_counter() - begin, detail, time.process_time() - begin_cpu)

            if remaining < self.min_duration:
                events.append(ReplanEvent(t_k, "idle", 0.0))
                continue
            # on the clock of the replan (0 at t_k), with the set-up's distance models
            predicted = models.scene(_observed(truth, t_k, sensing, rng, self.horizon), truth.allowed)
            piece = _running(reference, t_k)
            if self.hold and certified is not None and certified.holds(predicted, t_k, _end(piece, arrival), clearance):
                events.append(event("held"))
                continue
            state = reference(t_k)  # type: ignore[operator]
            solver = dataclasses.replace(strategy, solver=WarmStart(strategy.solver, warm, t_k)) if warm else strategy
            try:
                new = self._replan(make_plan, robot, predicted, goal, remaining, clearance, state, solver,
                                   models.self_check if self.split_self else None)
            except PlanningError as exc:
                if isinstance(piece[0], SafeStop):  # already stopping: the stop goes on
                    events.append(event("stopping", str(exc)))
                    continue
                cert = _clear_certificate(robot, predicted, piece, t_k, arrival, clearance)
                if cert is not None:
                    certified = _Certified(predicted, t_k, cert.obstacle_lower_bound)
                    events.append(event("kept", str(exc)))
                else:
                    stop, excess = _stop(robot, reference, piece, t_k, self.stop_time)
                    reference = Spliced(reference, stop, t_k)
                    certified, warm = None, ()
                    # the arrival moves back by the stop: later replans start from the (nearly) stopped arm
                    arrival = t_k + stop.stop_time + max(remaining, self.min_duration)
                    note = (f"; safe stop in {stop.stop_time:.3g} s" if excess <= 0.0 else
                            f"; safe stop in {stop.stop_time:.3g} s exceeds an acceleration or jerk limit by "
                            f"{100.0 * excess:.0f} % (the candidate of least excess)")
                    events.append(event("stopped", str(exc) + note))
                continue
            reference = splice(reference, new.trajectory, t_k, tolerance=1e-6, old_state=state)
            if self.warm_start:
                warm = tuple((t_k + w.t_start, t_k + w.t_start + w.period, w.amplitude) for w in new.trajectory.windows)
            certified = _Certified(predicted, t_k, new.certificate.obstacle_lower_bound, _intervals(new, t_k)) \
                if new.certificate is not None else None
            events.append(event("replanned"))
        return ReplanReport(tuple(events), reference, models.setup_time, models.setup_cpu)


    def _replan(self, make_plan, robot, predicted: Scene, goal, remaining: float, clearance: float, state, strategy,
                self_check: SelfCheck | None = None):
        """The replan from ``state``: at ``clearance + margin``, and if that fails (with a margin), at
        ``clearance``; each against the obstacles alone first, its self clearance certified apart by
        ``self_check`` (:mod:`cfpath.replan.self_check`), with the self pairs where that fails."""
        options = {"start_state": state, "bump_kind": "smooth", "strategy": strategy, "tolerance": self.tolerance,
                   "certificate_tolerance": self.certificate_tolerance}

        def attempt(level: float):
            if self_check is not None:
                try:
                    certified = self_check.certified(make_plan(robot, predicted, None, goal, remaining, level,
                                                               self_clearance=None, **options))
                except PlanningError:
                    certified = None  # (planned again with the self pairs: the same failures as before)
                if certified is not None:
                    return certified
            return make_plan(robot, predicted, None, goal, remaining, level, **options)

        if self.margin > 0.0:
            try:
                return attempt(clearance + self.margin)
            except PlanningError as exc:
                if exc.constraint != "clearance":
                    raise
        return attempt(clearance)


def _end(piece: tuple[object, float], arrival: float) -> float:
    """The end of the running piece's certified part on the plan's clock [s]: the arrival or the piece's end."""
    traj, offset = piece
    return min(arrival, offset + float(getattr(traj, "duration", math.inf)))


def _stop(robot, reference, piece: tuple[object, float], t_k: float, minimum: float) -> tuple[SafeStop, float]:
    """The shortest safe stop of ``reference`` from ``t_k`` of at least ``minimum`` [s] within ``robot``'s
    acceleration limits, and its jerk limits too where the running piece is C² (no cosine window: a cosine edge's
    acceleration jump has no finite jerk to keep), :func:`cfpath.replan.splice.safe_stop`."""
    running = piece[0]
    smooth = isinstance(running, Trajectory) and is_c2(running)
    return safe_stop(reference, t_k, minimum, robot.acceleration_limit, robot.jerk_limit if smooth else None)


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


def _clear_certificate(robot, predicted: Scene, piece: tuple[object, float], t_k: float, t_end: float,
                       clearance: float) -> Certificate | None:
    """The certificate of the running piece of the reference against the predicted obstacles (``predicted``'s
    clock starts at ``t_k``) from ``t_k`` to ``t_end`` [s] (:func:`cfpath.certify`) if it is at least
    ``clearance`` [m], else None."""
    traj, offset = piece
    if not hasattr(traj, "acceleration_bound"):
        return None
    checker = predicted.shifted(offset - t_k).checker(robot)  # on the piece's clock
    checker.reset()
    start = t_k - offset
    end = min(t_end - offset, traj.duration)  # type: ignore[attr-defined]
    if end <= start:
        return Certificate(math.inf, math.inf, start, np.full(len(predicted), math.inf),
                           np.full(len(predicted), math.inf), 0)
    cert = certify(checker, traj, t_start=start, t_end=end)  # type: ignore[arg-type]
    return cert if cert.lower_bound >= clearance else None
