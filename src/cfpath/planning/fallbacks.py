"""Stage 2c: the last resort for a window the solver cannot solve: sampling the limit box (rescue), then
minimum-norm steps that keep the rescued amplitude in the band (shrink)."""

from __future__ import annotations

import math

import numpy as np

from .qp import min_norm
from .solver import band_search
from .window import CONSTRAINT_BAND, PAIR_BAND, RESCUE_SAMPLES, WindowProblem, candidate_pairs

__all__ = ["rescue_window", "shrink"]


def rescue_window(problem: WindowProblem, served: set[int], low: float, high: float,
                   samples: int = RESCUE_SAMPLES) -> np.ndarray | None:
    """A last resort for a window whose SQP found no amplitude: the window minimum is not convex in a, and the SQP
    can wander between local linearisations (or stick at the limit box) where amplitudes that clear every obstacle
    exist. Pseudo-random amplitude vectors in the limit box (fixed seed: deterministic), smallest first, until one
    clears every obstacle (>= ``low`` over the window grid) and, if it is above the band, can be scaled into it on
    the segment from no deviation (:func:`band_search`); the result, in the band, is made smaller where
    :func:`shrink` can. None if no sample does (or the limit box is empty)."""
    lb, ub = problem.amplitude_box()
    if np.any(lb > ub):  # the nominal itself leaves no room within the limits somewhere in the window
        return None
    rng = np.random.default_rng(0)
    candidates = rng.uniform(lb, ub, size=(samples, len(lb))) * rng.uniform(0.0, 1.0, size=(samples, 1))
    candidates = np.minimum(np.maximum(candidates, lb), ub)  # scaled towards 0: outside the box only if 0 is
    threshold = high + CONSTRAINT_BAND
    # a sample is rejected as soon as one grid entry is below low: first the entries that rejected the last
    # samples (a few queries), then the columns but the self ones (rarely what rejects), then all of them
    checker = getattr(problem, "checker", None)  # (a stand-in problem without one: every sample in full)
    skip = [o for o in getattr(checker, "masked", ()) if o not in served]
    witnesses: list[tuple[int, int]] = []
    column = getattr(checker, "distance_column", None)
    timed = bool(getattr(checker, "timed", False))
    for a in candidates[np.argsort((candidates * candidates).sum(axis=1), kind="stable")]:
        if column is not None and any(float(column((problem.q_nom[k] + problem.b[k] * a)[None, :], o,
                            problem.t[k : k + 1] if timed else None)[0]) < low for k, o in witnesses):
            continue
        mins = None
        if skip:
            mins, _ = problem.minima(a, threshold, skip)
            mins[skip] = np.inf
        if mins is None or float(mins.min()) >= low:
            mins, _ = problem.minima(a, threshold)
        worst = float(mins.min())
        if worst < low:
            if column is None:
                continue
            _, _, D, need = problem.last
            exact = np.where(need, D, np.inf)
            k, o = np.unravel_index(int(np.argmin(exact)), exact.shape)
            if exact[k, o] < low and (int(k), int(o)) not in witnesses:
                witnesses = [(int(k), int(o)), *witnesses[:7]]
            continue
        if worst > high:
            a = band_search(problem, served, a, lb, ub, None, low, high)
        if a is not None and worst >= low:
            return shrink(problem, served, a, lb, ub, low, high)
    return None

def shrink(problem: WindowProblem, served: set[int], a: np.ndarray, lb: np.ndarray, ub: np.ndarray, low: float,
            high: float, steps: int = 10) -> np.ndarray:
    """A smaller amplitude than ``a`` (in the band), if minimum-norm steps on the linearised window minima find one.
    A step that would not make it smaller ends the search; one that lands short of ``low`` is halved (at most three
    times); one that clears every obstacle is kept, scaled back into the band if it is above it
    (:func:`band_search`; dropped, ending the search, if that fails). The result stays in the band."""
    target, threshold = 0.5 * (low + high), high + CONSTRAINT_BAND
    norm = math.sqrt(float(a @ a))
    for _ in range(steps):
        _, candidates = problem.minima(a, threshold)
        pairs = [(g * b_c, d) for o, _, q_c, b_c, _, _ in candidates if o in served
                 for _, d, g in candidate_pairs(problem, q_c, o, PAIR_BAND)]
        if not pairs:
            break
        G, d = np.array([g for g, _ in pairs]), np.array([d for _, d in pairs])
        try:
            step = min_norm(G, target - d + G @ a, lb, ub) - a
        except (np.linalg.LinAlgError, RuntimeError):  # (NNLS out of iterations): keep what clears
            return a
        for _ in range(4):
            a_new = np.minimum(np.maximum(a + step, lb), ub)
            norm_new = math.sqrt(float(a_new @ a_new))
            if norm_new >= norm * (1.0 - 1e-3):
                return a
            mins, _ = problem.minima(a_new, threshold)
            served |= set((mins < low).nonzero()[0].tolist())
            if mins.min() >= low:
                break
            step = 0.5 * step
        else:
            return a
        if mins.min() > high:
            a_band = band_search(problem, served, a_new, lb, ub, None, low, high)
            if a_band is None:
                return a
            a_new = a_band
        a, norm = a_new, math.sqrt(float(a_new @ a_new))
    return a
