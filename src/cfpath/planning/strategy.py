"""The injectable parts of :func:`cfpath.plan`: the window solver, the last-resort rescue and the window layouts.

:class:`Strategy` bundles them with the defaults of cfpath; tests (and experiments) pass another one to
:func:`cfpath.planning.plan.plan` instead of patching module functions.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .encounters import Encounter
from .fallbacks import rescue_window
from .layouts import Span, window_layouts
from .solver import SolverBudget, optimise_window
from .window import WindowProblem

__all__ = ["DEFAULT_STRATEGY", "LayoutGenerator", "Strategy", "WindowRescue", "WindowSolver"]


class WindowSolver(Protocol):
    """Finds a window's amplitude vector (see :func:`~cfpath.planning.solver.optimise_window`)."""

    def __call__(self, problem: WindowProblem, served: set[int], clearance: float, low: float, high: float,
                 names: tuple[str, ...], *, start: np.ndarray | None = None,
                 budget: SolverBudget | None = None) -> tuple[np.ndarray, set[int]]:
        """The amplitude [rad] whose window minima are in ``[low, high]`` [m] and the obstacles served; raises
        :class:`~cfpath.PlanningError` (constraint ``"clearance"``) if it finds none. ``start``: warm start.
        ``budget``: the plan's work budget (:class:`~cfpath.planning.solver.SolverBudget`), passed only with a
        fallback (a solver without this keyword works without one)."""
        ...


class WindowRescue(Protocol):
    """A last resort for a window the solver failed on (see :func:`~cfpath.planning.fallbacks.rescue_window`)."""

    def __call__(self, problem: WindowProblem, served: set[int], low: float, high: float) -> np.ndarray | None:
        """An amplitude [rad] whose window minimum is in ``[low, high]`` [m], or None."""
        ...


class LayoutGenerator(Protocol):
    """The window layouts to try in turn (see :func:`~cfpath.planning.layouts.window_layouts`)."""

    def __call__(self, encounters: list[Encounter], duration: float, period: float | None, scale: float,
                 mode: str) -> Iterable[tuple[list[Span], float | None]]:
        """``(spans, grid spacing [s] or None)`` per layout."""
        ...


@dataclass(frozen=True)
class Strategy:
    """How :func:`cfpath.plan` finds windows.

    Attributes:
        solver: The window solver (default: the SQP of :func:`~cfpath.planning.solver.optimise_window`).
        rescue: Called for a window the solver failed on, in a second pass over the layouts once every layout has
            failed; ``None``: no second pass.
        layouts: The layouts tried in turn.
        observe: Called with a short event name at each layer a plan goes through (``"layout 0"``, ``"layout 1"``
            …, ``"rescue pass"``, ``"rescue"``, ``"re-optimise"``, ``"solved"``); for measurements. ``None``: silent.
        lazy_scan: The scan's first grid bounds each still obstacle's distance in configuration space from the
            samples where it is computed, and computes it only where that bound comes within a margin of the
            clearance (as it always does for the self pairs; :func:`~cfpath.planning.self_collision.scan_seed`),
            instead of computing every obstacle at every sample. For nominals that keep their distance by
            construction, through a global route's vias (:func:`~cfpath.planning.global_route.plan_through` sets
            it): there most obstacles are far from most samples. Every bound is below the distance, so the
            encounters and the certificate stay sound; the window problems see looser bounds of the nominal, so
            a plan with windows may differ (default False: cfpath's local plans are unchanged).
    """

    solver: WindowSolver = optimise_window
    rescue: WindowRescue | None = rescue_window
    layouts: LayoutGenerator = window_layouts
    observe: Callable[[str], None] | None = None
    lazy_scan: bool = False

    def note(self, event: str) -> None:
        """Tell :attr:`observe` (if any) that the plan went through ``event``."""
        if self.observe is not None:
            self.observe(event)


#: cfpath's defaults.
DEFAULT_STRATEGY = Strategy()
