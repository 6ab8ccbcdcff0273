"""The parts of :func:`cfpath.plan`'s strategy a :class:`~cfpath.replan.Replanner` changes for its replans: windows
of at least a minimum length (:class:`WidenedLayouts`) and a window solver that starts from the previous replan's
amplitude (:class:`WarmStart`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["WarmStart", "WidenedLayouts"]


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
class WarmStart:
    """A window solver (:class:`~cfpath.planning.strategy.WindowSolver`) whose iterations start from the amplitude
    of an earlier plan's window (``start=`` of :func:`~cfpath.planning.solver.optimise_window`) instead of zero.

    Each new window (its problem's ``t_s``, ``period``; the new plan's clock starts at ``clock`` [s] of the
    earlier windows' clock) takes the amplitude of the earlier window it overlaps most in time, if any: a replan
    a period after the last one meets the same obstacle at nearly the same time, so the SQP starts near its answer.
    A call that already has a ``start`` (a re-optimisation from the layout's own amplitude) keeps it. The result is
    a function of the problem and of ``windows``, which the replanner takes from its last replan (itself a function
    of the observations): same observations, same plans.

    Attributes:
        inner: The solver (the strategy's).
        windows: The earlier plan's windows ``(t_start, t_end, amplitude)`` [s, s, rad] on their clock.
        clock: The new plan's time 0 on that clock [s].
    """

    inner: object
    windows: tuple[tuple[float, float, np.ndarray], ...]
    clock: float

    def first_iterate(self, t_start: float, period: float) -> np.ndarray | None:
        """The amplitude of the earlier window that overlaps ``[t_start, t_start + period]`` (new clock) most, or
        None if none overlaps."""
        a, b = self.clock + t_start, self.clock + t_start + period
        best, chosen = 0.0, None
        for w0, w1, amplitude in self.windows:
            overlap = min(b, w1) - max(a, w0)
            if overlap > best:
                best, chosen = overlap, amplitude
        return chosen

    def __call__(self, problem, served, clearance, low, high, names, **options):
        if options.get("start") is None:
            start = self.first_iterate(problem.t_s, problem.period)
            if start is not None:
                options["start"] = start
        return self.inner(problem, served, clearance, low, high, names, **options)  # type: ignore[operator]
