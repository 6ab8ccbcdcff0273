"""Stage 3: the window layouts tried in turn, and the windows of one layout (fixed or optimised amplitudes)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InvalidArgument, PlanningError
from ..geometry.scene import Scene
from ..model import Robot
from ..trajectory import Bump, Trajectory, Window, paper_amplitude
from .encounters import Encounter, window_spans
from .window import GRID, MAX_GRID, WindowProblem

if TYPE_CHECKING:
    from .solver import SolverBudget
    from .strategy import Strategy

__all__ = ["Span", "build_windows", "grid_size", "shortfall", "window_layouts"]

#: One window's span: ``(t_start [s], period [s], obstacles served, time of the closest approach [s])``.
Span = tuple[float, float, frozenset[int], float]


def window_layouts(encounters: list[Encounter], duration: float, period: float | None, scale: float, mode: str):
    """The window layouts to try in turn: the encounters' windows, then (optimised mode, user period unset) one
    window over all of them if there are several (windows cut half-way between neighbouring groups barely move the
    path near the cut), and one over the whole trajectory if that is longer. Each layout differs from the others.

    (Until issue 13 the encounters' windows 1.5 and 2.25 times longer came second and third. On 600 random scenes
    of the benchmark's generator, seeds 0-99 and 1000-1099 of each robot, no scene needed them: without them the
    same 48 of the 49 scenes that need a fallback were solved, with 13 % and 27 % fewer distance queries in all;
    of the 14 that those layouts had solved, 13 got other amplitudes, 10 smaller (norm ratio 0.26-1.36, median
    0.73);
    the 16 clutter scenes of bench_planner were solved alike, with the same amplitudes.)"""
    first = window_spans(encounters, duration, period, scale, merge_shifted=(mode == "optimised"))
    yield first, None
    if period is not None or mode == "fixed" or not first:
        return
    # the merged windows keep the first layout's grid spacing, so that each encounter is sampled as finely
    spacing = min(span[1] for span in first) / (GRID - 1)
    obstacles = frozenset().union(*(span[2] for span in first))
    t0, t1 = min(span[0] for span in first), max(span[0] + span[1] for span in first)
    if len(first) > 1:
        yield [(t0, t1 - t0, obstacles, 0.5 * (t0 + t1))], spacing
    if t0 > 0.0 or t1 < duration:
        yield [(0.0, duration, obstacles, 0.5 * duration)], spacing

def shortfall(error: PlanningError) -> float:
    """How far a failed layout was from the clearance [m] (infinite if unknown)."""
    return error.amount if error.amount is not None else math.inf

def grid_size(period: float, spacing: float | None) -> int:
    """Samples of a window's grid: ``GRID``, or as many as ``spacing`` [s] asks (up to ``MAX_GRID``)."""
    return GRID if spacing is None else min(MAX_GRID, max(GRID, math.ceil(period / spacing) + 1))

def build_windows(robot: Robot, scene: Scene, nominal: Trajectory, spans, mode: str, amplitude, bump_kind: Bump,
                   clearance: float, low: float, high: float, scan, spacing: float | None, tried: dict,
                   strategy: Strategy, rescue: bool = False, budget: SolverBudget | None = None
                   ) -> tuple[list[Window], list[tuple[WindowProblem, set[int]]]]:
    """One window per span: the user's amplitude (fixed mode) or the optimised one (on a grid of ``GRID`` samples,
    or as many as ``spacing`` [s] asks, up to ``MAX_GRID``).

    ``tried`` records each optimised window, keyed by span and grid size: its problem, served obstacles, amplitude
    (None if its SQP failed), error (with its traceback) and whether it was rescued. With ``rescue`` (the last pass over the layouts, see
    :func:`plan`) a recorded window is not optimised again (its amplitude is reused, or :func:`rescue_window` is
    tried once for it), and a new one whose SQP fails is rescued at once. Without it every window is optimised
    afresh: Coal's distance queries keep warm-start guesses, so a recorded result need not be what a new run gives,
    and the plans the SQP finds must not depend on the layouts tried before. ``budget``: passed to the solver (only
    when given, so that a solver without that keyword still works without one).
    """
    names = scene.names
    windows: list[Window] = []
    problems: list[tuple[WindowProblem, set[int]]] = []
    for t0, T, obstacles, t_closest in spans:
        key = (t0, T, frozenset(obstacles), grid_size(T, spacing))
        served = set(obstacles)
        if mode == "fixed":
            if np.ndim(amplitude) == 0:
                k = int(np.clip(np.searchsorted(nominal.times, t_closest) - 1, 0, len(nominal.times) - 2))
                a = paper_amplitude(float(amplitude), nominal.waypoints[k], nominal.waypoints[k + 1])
            else:
                a = np.asarray(amplitude, dtype=float)
                if a.shape != (robot.nq,):
                    raise InvalidArgument(f"amplitude must be a scalar or {robot.nq} finite numbers [rad], got {amplitude!r}")
        else:
            if rescue and key in tried:
                problem, served, a, error, rescued = tried[key]
            else:
                problem = WindowProblem(robot, scene, nominal, t0, T, bump_kind, key[3], scan)
                rescued, error = False, None
                try:
                    extra: dict[str, Any] = {} if budget is None else {"budget": budget}  # a solver may not take it
                    a, served = strategy.solver(problem, served, clearance, low, high, names, **extra)
                except PlanningError as exc:
                    a, error = None, (exc, exc.__traceback__)
            if a is None and rescue and not rescued and strategy.rescue is not None:
                a, rescued = strategy.rescue(problem, served, low, high), True
                if a is not None:
                    strategy.note("rescue")
            tried[key] = (problem, served, a, error, rescued)
            if a is None:
                assert error is not None
                raise error[0].with_traceback(error[1])  # (a recorded error keeps the traceback it was raised with)
            problems.append((problem, served))
        assert a is not None  # fixed mode always has one; optimised mode raised above without one
        windows.append(Window(t0, T, a, bump_kind, tuple(names[o] for o in sorted(served))))
    return windows, problems
