"""Stage 4: the certificate of a layout's trajectory, with re-optimisation of its windows where it falls short."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..errors import PlanningError
from ..geometry.distance import DistanceModel
from ..model import Robot
from ..trajectory import Bump, Trajectory, Window
from .certify import (
    Certificate,
    DistanceSamples,
    certificate_from,
    certified_samples,
    local_minima,
)
from .limits import check_limits
from .strategy import Strategy
from .window import WindowProblem

__all__ = ["Certifier", "certificate_seed", "closest_configuration"]

#: re-optimisations of a layout's windows after a certificate below the clearance
REOPTIMISATIONS = 3


@dataclass(frozen=True)
class Certifier:
    """Certifies layouts of one plan request (the scan, band and tolerances of :func:`cfpath.plan`)."""

    robot: Robot
    checker: DistanceModel
    nominal: Trajectory
    scan: DistanceSamples
    names: tuple[str, ...]
    mode: str
    bump_kind: Bump
    clearance: float
    low: float
    high: float
    tolerance: float
    certificate_tolerance: float
    strategy: Strategy
    #: the samples of the last certificate (key ``"samples"``), for the plan's per-kind results
    last: dict = field(default_factory=dict)

    def certificate(self, traj: Trajectory, problems) -> tuple[Certificate, np.ndarray]:
        """The certificate of ``traj`` (nominal + windows), and the times of the sampled distance's lowest local
        minima below the band (empty if the certificate reaches the clearance)."""
        samples = certified_samples(self.checker, traj, tolerance=self.certificate_tolerance,
                                    sufficient=self.clearance, max_gap=self.tolerance,
                                    seed=certificate_seed(self.scan, traj.windows, problems))
        cert = certificate_from(samples)
        self.last["samples"] = samples
        return cert, (local_minima(samples, self.low) if cert.lower_bound < self.clearance else np.zeros(0))

    def certified(self, windows: list[Window], problems, rescue: bool) -> tuple[Trajectory, Certificate]:
        """The layout's trajectory and its certificate, the windows re-optimised where it falls short (rescued by
        the strategy's rescue if ``rescue``); raises PlanningError if it cannot be brought to the clearance."""
        nominal, mode, clearance, names = self.nominal, self.mode, self.clearance, self.names
        traj = nominal.with_windows(windows)
        if mode == "fixed":
            check_limits(self.robot, traj, "the fixed trajectory")
        cert, dips = self.certificate(traj, problems)
        for _ in range(REOPTIMISATIONS):
            if mode == "fixed" or cert.lower_bound >= clearance:
                break
            # dips between the window's grid samples: sample the grid finer around the certified minimum and the
            # sampled distance's other low local minima (all at once: one at a time, the next round finds the next)
            self.strategy.note("re-optimise")
            new_windows = []
            for (problem, served), window in zip(problems, windows):
                problem.refine_near(np.append(dips, cert.t_min))
                try:
                    a, served = self.strategy.solver(problem, served, clearance, self.low, self.high, names,
                                                     start=window.amplitude)
                except PlanningError:
                    rescued = self.strategy.rescue(problem, served, self.low, self.high) \
                        if rescue and self.strategy.rescue is not None else None
                    if rescued is None:
                        raise
                    a = rescued
                    self.strategy.note("rescue")
                new_windows.append(Window(window.t_start, window.period, a, self.bump_kind,
                                          tuple(names[o] for o in sorted(served))))
            if all(np.array_equal(w.amplitude, v.amplitude) and w.obstacles == v.obstacles
                   for w, v in zip(new_windows, windows)):
                break  # the same trajectory again: its certificate would fall short again (the layout fails)
            windows = new_windows
            traj = nominal.with_windows(windows)
            cert, dips = self.certificate(traj, problems)
        if cert.lower_bound < clearance:
            o = int(np.argmin(cert.obstacle_lower_bound))
            hint = " (increase the amplitude or period)" if mode == "fixed" else ""
            error = PlanningError(
                f"{mode} trajectory comes within {cert.lower_bound:.4g} m of obstacle {names[o]!r} at "
                f"t = {cert.t_min:.3f} s, closer than the clearance {clearance:.4g} m by "
                f"{clearance - cert.lower_bound:.3g} m{hint}",
                constraint="clearance",
                obstacle=names[o],
                amount=float(clearance - cert.lower_bound),
            )
            error.where = (o, closest_configuration(traj, self.last["samples"], o))  # type: ignore[attr-defined]
            raise error
        return traj, cert


def closest_configuration(traj: Trajectory, samples: DistanceSamples, o: int) -> np.ndarray:
    """The configuration [rad] where column ``o``'s sampled distance is smallest (to name the link there: the
    query is made by :func:`cfpath.plan` once it has given up, so that it cannot change later queries)."""
    d = np.where(samples.exact[:, o], samples.distances[:, o], np.inf)
    return traj.position(float(samples.t[int(np.argmin(d))]))


def certificate_seed(scan: DistanceSamples, windows: Sequence[Window], problems: Sequence[tuple[WindowProblem, set[int]]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distances already known on the final trajectory: the scan outside every window (the path is the nominal
    there) and each optimised window's last grid evaluation (if it was made with the window's final amplitude)."""
    outside = np.ones(len(scan.t), dtype=bool)
    for w in windows:
        outside &= (scan.t <= w.t_start) | (scan.t >= w.t_end)
    parts_t, parts_d, parts_e = [scan.t[outside]], [scan.distances[outside]], [scan.exact[outside]]
    for problem, _ in problems:
        last = getattr(problem, "last", None)
        if last is None:
            continue
        a, t, D, exact = last
        mine = [w for w in windows if w.t_start == problem.t_s and np.array_equal(a, w.amplitude)]
        if not mine:
            continue
        # the grid saw this window's deviation only: keep its samples where no other window is active
        alone = np.ones(len(t), dtype=bool)
        for w in windows:
            if w is not mine[0]:
                alone &= (t <= w.t_start) | (t >= w.t_end)
        parts_t.append(t[alone])
        parts_d.append(D[alone])
        parts_e.append(exact[alone])
    return np.concatenate(parts_t), np.concatenate(parts_d), np.concatenate(parts_e)
