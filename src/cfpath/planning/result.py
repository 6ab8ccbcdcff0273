""":class:`Plan`, the result of :func:`cfpath.plan`: the certified trajectory and what was planned around."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ..geometry.scene import Scene
from ..model import Robot
from ..trajectory import Trajectory, Window
from ..trajectory.limit_check import MotionLimitCheck, motion_limit_check
from .certify import Certificate, DistanceSamples
from .duration import EnergyCurve, RetimedPlan, retimed_plan

__all__ = ["Plan"]


@dataclass(frozen=True)
class Plan:
    """A planned, certified trajectory.

    Attributes:
        robot: The robot planned for.
        scene: The obstacles planned around.
        trajectory: The collision-free trajectory (callable: ``q, qd, qdd = plan.trajectory(t)``).
        nominal: The same segments without avoidance windows (the paper's "desired" path, for comparison).
        clearance: The requested minimum distance d0 [m].
        mode: ``"optimised"`` (amplitudes tuned so the minimum distance is d0) or ``"fixed"`` (user amplitude/period).
        min_clearance: Certified lower bound of the robot–obstacle distance over the whole continuous trajectory [m]
            (obstacles only).
        min_clearance_time: Time at which the sampled minimum robot–obstacle distance occurs [s].
        obstacle_clearance: Per obstacle name, the smallest exact distance at the certificate's samples [m]: an
            *upper* bound on that obstacle's true minimum. Samples are dense only where a distance comes near the
            clearance, so for a far obstacle this can be well above its true minimum; the certified lower bound is
            :attr:`obstacle_lower_bound`, and the true minimum lies between the two.
        planning_time: Wall time spent in :func:`cfpath.plan`, certificate included [s].
        certificate: The distance certificate of the trajectory (samples used, per-obstacle bounds; obstacles only).
        self_clearance: The requested minimum distance between self-collision pairs [m] (None: not planned).
        min_self_clearance: Certified lower bound over the whole continuous trajectory of the distance between every
            pair of ``robot.self_collision_pairs`` [m] (``inf`` when not planned or without pairs). It is refined only
            until it proves ``self_clearance``, so it can lie far below the true minimum (an independent audit:
            median 39 mm below); :attr:`self_pair_clearance` gives the sampled minima, an upper bound.
        self_pair_clearance: Per self-collision pair ``"link_a/link_b"``, the smallest exact distance at the samples
            [m] (like :attr:`obstacle_clearance`, an upper bound on the pair's true minimum).
        route: ``"local"`` (the nominal deformed by avoidance windows, the paper's method) or ``"global"`` (the
            local method failed and ``fallback="ompl"`` found a route: the trajectory runs through its via points).
        route_waypoints: The global route's configurations ``(k, nq)`` [rad], start and goal included (``None`` for a
            local plan).
        limiting: With ``duration="min-time"`` or ``"min-energy"``: ``(limit, joint name)`` that set the duration
            (``limit`` one of ``"velocity"``, ``"acceleration"``, ``"jerk"``, ``"effort"``; or ``("energy", None)``
            when the least-energy duration is longer than the shortest one, ``("deadline", None)`` at
            ``max_duration``); ``None`` for a given duration.
        energy_curve: With ``duration="min-energy"``: energy, peak power and peak torque against the duration.
        reference_duration: With ``duration="min-time"``/``"min-energy"``: the duration planned at before the
            uniform scaling [s] (see :mod:`cfpath.planning.duration`).
        certificate_samples: The obstacle columns' samples behind ``certificate`` (times [s], distances or their
            lower bounds [m], per-interval rate bounds [m/s]: :class:`~cfpath.planning.certify.DistanceSamples`), from
            which each interval's certified bound follows (a replanner's hold rule uses them); None when not kept.
    """

    robot: Robot
    scene: Scene
    trajectory: Trajectory
    nominal: Trajectory
    clearance: float
    mode: Literal["optimised", "fixed"]
    min_clearance: float
    min_clearance_time: float
    obstacle_clearance: dict[str, float] = field(default_factory=dict)
    planning_time: float = 0.0
    certificate: Certificate | None = None
    route: Literal["local", "global"] = "local"
    route_waypoints: np.ndarray | None = None
    limiting: tuple[str, str | None] | None = None
    energy_curve: EnergyCurve | None = None
    reference_duration: float | None = None
    self_clearance: float | None = None
    min_self_clearance: float = float("inf")
    self_pair_clearance: dict[str, float] = field(default_factory=dict)
    certificate_samples: DistanceSamples | None = field(default=None, repr=False, compare=False)

    def retimed(self, method: Literal["toppra"] = "toppra", *, gridpoints: int = 401, effort: bool = True,
                effort_margin: float = 0.0) -> RetimedPlan:
        """The same path re-timed time-optimally by TOPP-RA within the velocity, acceleration and (``effort``)
        effort limits (:func:`cfpath.trajectory.retime.retime`): the configurations are those of this plan, so its
        clearance certificate holds; :func:`cfpath.simulate` accepts the result. See :mod:`cfpath.planning.duration`.

        Raises:
            InvalidArgument: The scene has moving obstacles (the re-timed path meets them at other times: the
                certificate does not carry over; ``duration="min-time"`` certifies its own timing).
        """
        return retimed_plan(self, method, gridpoints, effort, effort_margin)

    @property
    def duration(self) -> float:
        """Trajectory duration [s]."""
        return self.trajectory.duration

    @property
    def limit_check(self) -> MotionLimitCheck:
        """The trajectory's peak acceleration and jerk per joint against the robot's limits, and which of them are
        enforced (given limits) or only reported (the generic defaults); see :mod:`cfpath.trajectory.limit_check`."""
        return motion_limit_check(self.robot, self.trajectory)

    @property
    def obstacle_lower_bound(self) -> dict[str, float]:
        """Per obstacle name, the certified lower bound of its distance over the whole continuous trajectory [m]
        (``{}`` without a certificate). ``obstacle_lower_bound[n] <= true minimum <= obstacle_clearance[n]``."""
        cert = self.certificate
        names = tuple(self.scene.names)
        if cert is None or np.shape(cert.obstacle_lower_bound) != (len(names),):
            return {}
        return {name: float(b) for name, b in zip(names, cert.obstacle_lower_bound, strict=True)}

    @property
    def windows(self) -> tuple[Window, ...]:
        """The avoidance windows (obstacles served, t_s, T', amplitude vector)."""
        return self.trajectory.windows

    @property
    def start(self) -> np.ndarray:
        """Initial configuration [rad]."""
        return self.trajectory.start

    @property
    def goal(self) -> np.ndarray:
        """Final configuration [rad]."""
        return self.trajectory.goal

    def __repr__(self) -> str:
        return (f"Plan({self.mode} on {self.robot.name!r}, {self.duration:.4g} s, {len(self.windows)} window(s), "
                f"certified >= {self.min_clearance:.4g} m (d0 {self.clearance:.4g} m), {self.route} route, "
                f"planned in {1e3 * self.planning_time:.3g} ms)")

    def summary(self) -> str:
        """A readable table: the plan's numbers with their units, one row per avoidance window, one per obstacle."""
        lines = [
            (f"{self.mode} plan on {self.robot.name!r} ({self.route} route): {self.duration:.4g} s, "
             f"{len(self.trajectory.times) - 2} via(s), planned in {1e3 * self.planning_time:.3g} ms"),
            (f"certified clearance >= {self.min_clearance:.5g} m over the continuous motion "
             f"(d0 = {self.clearance:.4g} m); sampled minimum at t = {self.min_clearance_time:.3f} s"),
        ]
        if self.windows:
            header = ("window", "t_s [s]", "T' [s]", "|a| [rad]", "bump")
            lines.append("{:>6}  {:>8}  {:>11}  {:>9}  {:<6}  obstacles".format(*header))
            for k, w in enumerate(self.windows):
                lines.append(f"{k:>6}  {w.t_start:>8.3f}  {w.period:>11.3f}  {float(np.linalg.norm(w.amplitude)):>9.4f}  "
                             f"{w.bump:<6}  {', '.join(w.obstacles) or '-'}")
        if self.obstacle_clearance:
            width = max(len("obstacle"), *(len(name) for name in self.obstacle_clearance))
            lower = self.obstacle_lower_bound
            lines.append(f"{'obstacle':<{width}}  certified >= [m]  sampled minimum [m]")
            lines.extend(f"{name:<{width}}  {lower.get(name, float('nan')):>16.5g}  {d:.5g}"
                         for name, d in self.obstacle_clearance.items())
        return "\n".join(lines)
