"""Stage 2b: the window solver (sequential quadratic programming on the window minima) and the band search that
scales a feasible amplitude into the band."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import PlanningError
from .qp import min_norm, solve_gram
from .window import (
    CONSTRAINT_BAND,
    CORRECTION_BAND,
    EDGE_BUMP,
    MAX_STEP,
    PAIR_BAND,
    PROGRESS,
    WindowProblem,
    candidate_pairs,
)

__all__ = ["SolverBudget", "band_search", "optimise_window"]

#: an SQP iterate within this fraction of its norm of one up to ``LONGEST_CYCLE`` steps before (but the last) ends
#: the iterations
CYCLE = 0.02
LONGEST_CYCLE = 4
#: an iterate in the band is returned unless the minimum-norm step of its own linearisation is shorter than its
#: norm by at least this fraction (the optimality check of an SQP: at a least amplitude that step stays put)
SHRINK = 0.1


@dataclass
class SolverBudget:
    """A deterministic budget of the window solver's work over one plan request (made by :func:`cfpath.plan` for
    each call, never shared between calls): the distance-grid entries its window evaluations compute (the queries
    of each :meth:`WindowProblem.minima`), not wall time, so that a plan stays a function of its inputs.

    Attributes:
        queries: The entries allowed.
        spent: The entries computed so far.
    """

    queries: int
    spent: int = 0

    def charge(self, problem: WindowProblem) -> None:
        """Add the entries of ``problem``'s last evaluation."""
        last = getattr(problem, "last", None)
        if last is not None:
            self.spent += int(last[3].sum())

    @property
    def exhausted(self) -> bool:
        """Whether the budget is spent."""
        return self.spent >= self.queries


def optimise_window(problem: WindowProblem, served: set[int], clearance: float, low: float, high: float,
                     names: tuple[str, ...], max_iterations: int = 30,
                     start: np.ndarray | None = None, budget: SolverBudget | None = None) -> tuple[np.ndarray, set[int]]:
    """Smallest amplitude vector (a local optimum) for which every served obstacle's window minimum is >= ``low``
    and the smallest of them lies in ``[low, high]``, within the joint position, velocity, acceleration and jerk
    limits (the box of :func:`~cfpath.planning.window.amplitude_box`).

    Sequential quadratic programming: each iteration linearises every served obstacle's window minimum
    ``m_o(a) ≈ m_o(a_k) + g_o · (a − a_k)``, with ``g_o = b(s*) ∂d/∂q`` at the minimising time (envelope theorem),
    projected orthogonally to the path's velocity there (moving along it only re-times the path), and
    solves ``min ‖a‖²`` subject to ``m_o >= target`` and the limit box exactly (:func:`min_norm`); close to the
    band, a Gauss–Newton correction of the minima not above the band (and the worst one) instead. An iterate in the
    band is returned if the minimum-norm point of the last step's linearisation, or else of its own, is not shorter
    by ``SHRINK`` (the optimality check: at a least amplitude the step stays put; the first costs no distance
    query, and after an uncapped minimum-norm step it passes by construction: the check acts after Gauss–Newton
    corrections and capped steps); else that step is taken, and the least iterate in the band is returned once the steps find no smaller
    one. Obstacles that
    the deviation brings closer than ``low`` join the served set. An iterate that overshoots the band with its worst
    minimum at a window edge (where the bump, hence the gradient, is nearly zero) is followed by a regula falsi step
    back towards the last iterate short of the band. If the iterations run out with none in the band but one that
    clears every obstacle above it, the amplitude is searched on the segment from no deviation to that iterate
    (:func:`band_search`); only where that search fails too (its regula falsi steps run out, or the segment does
    not bracket the band) is the smallest feasible iterate returned, farther than the band. ``start``: the first iterate
    (default zero). ``budget``: the plan's solver budget (:class:`SolverBudget`), charged per window evaluation;
    once it is spent the iterations stop as if they had run out (a PlanningError unless an iterate is feasible).
    """
    nq = problem.robot.nq
    lb, ub = problem.amplitude_box()
    a = np.zeros(nq) if start is None else np.minimum(np.maximum(start, lb), ub)
    target = 0.5 * (low + high)
    best: tuple[float, np.ndarray] | None = None
    closest: tuple[float, np.ndarray, int] | None = None  # the iterate whose worst served minimum is the largest
    short: tuple[float, np.ndarray] | None = None  # the last iterate with a served minimum below ``low``
    # the iterates in the band: (norm, a, their grid evaluation, every self column checked clear)
    in_band: list[tuple[float, np.ndarray, tuple | None, bool]] = []
    # per obstacle, the robot geometries that have been near at some iterate: they stay constraints, so that the
    # step cannot undo what an earlier step did for a geometry that is no longer the closest (a 2-cycle)
    remembered: dict[int, frozenset[int]] = {}
    cuts: tuple[np.ndarray, np.ndarray] | None = None  # the previous minimum-norm step's constraints G a >= r
    previous_worst: float | None = None
    edge = EDGE_BUMP * float(problem.b.max())
    # self columns rarely bind: while unserved they are checked only at an amplitude the solver would return (one
    # found below ``low`` there joins the served ones and the iterations go on)
    lazy = set(getattr(getattr(problem, "checker", None), "masked", ()))

    def clear_of_lazy(a: np.ndarray) -> bool:
        """Whether every unserved self column is >= ``low`` at ``a`` (those below join ``served``)."""
        skipped = sorted(lazy - served)
        if not skipped:
            return True
        mins = problem.lowest(a, skipped, low)
        below = {o for o, m in zip(skipped, mins.tolist()) if m < low}
        served.update(below)
        return not below

    def settle(limit: float = math.inf) -> np.ndarray | None:
        """The least iterate in the band (up to ``limit`` in norm) whose self columns are clear (checked here
        where not yet: one that fails is dropped, its columns below ``low`` join ``served``), with its grid
        evaluation restored as the problem's last (the certificate's seed); None if there is none."""
        for entry in sorted(in_band, key=lambda e: e[0]):
            if entry[0] > limit:
                break
            if entry[2] is not None:
                problem.last = entry[2]  # (the self columns computed at it join its evaluation)
            if entry[3] or clear_of_lazy(entry[1]):
                return entry[1]
            in_band.remove(entry)
        return None

    history: list[np.ndarray] = []  # the last iterates the steps led to (see _cycling)
    lin: tuple[np.ndarray, np.ndarray] | None = None  # the last step's linearisation: G a >= r
    for _ in range(max_iterations):
        if budget is not None and budget.exhausted:
            break
        skip = sorted(lazy - served)
        if skip:
            mins, candidates = problem.minima(a, high + CONSTRAINT_BAND, skip)
            mins[skip] = np.inf  # not computed: only their bounds, which are checked at the end
        else:
            mins, candidates = problem.minima(a, high + CONSTRAINT_BAND)
        if budget is not None:
            budget.charge(problem)
        served |= set((mins < low).nonzero()[0].tolist())
        active = sorted(served)
        worst = min(active, key=lambda o: mins[o]) if active else int(np.argmin(mins))
        if closest is None or mins[worst] > closest[0]:
            closest = (float(mins[worst]), a.copy(), worst)
        feasible = all(mins[o] >= low for o in active)
        optimality_check = False
        if feasible:
            # feasible: the worst served minimum must be inside the band (the others may lie above it: they do
            # not hold the amplitude; whether it is the least one is checked below)
            excess = float(mins[worst]) - high if active else 0.0
            norm_a = math.sqrt(float(a @ a))
            if best is None or norm_a < best[0] - 1e-12 or (excess <= 0.0):
                best = (norm_a, a.copy())
            if excess <= 0.0:
                # in the band: returned if it is also the least amplitude of its own linearisation (the
                # minimum-norm step below, from here, would not shrink it by SHRINK); else that step is taken.
                # Its unserved self columns are checked once it is to be returned
                in_band.append((norm_a, a.copy(), getattr(problem, "last", None), False))
                # (first on the linearisation the last step was computed from, which costs no distance query: if
                # its minimum-norm point is no shorter, this iterate is returned as it is)
                if lin is not None:
                    a_lin = min_norm(lin[0], lin[1], lb, ub)
                    if math.sqrt(float(a_lin @ a_lin)) >= (1.0 - SHRINK) * norm_a:
                        settled = settle()
                        if settled is not None:
                            return settled, served
                        continue  # a self column below the band joined the served ones: optimise again from here
                optimality_check = True
            if short is not None and mins[worst] > high and all(
                b_c < edge for o, _, _, b_c, is_window_min, _ in candidates if is_window_min and o == worst
            ):
                # every served minimum is above the band, the worst one at a window edge, where the deviation
                # barely moves it: its gradient would send a far off (the minimum would jump to the window's
                # interior). Between the last iterate short of the band and this one the interior minimum crosses
                # the target: interpolate linearly for the crossing (regula falsi)
                m_short, a_short = short
                _, _, D, need = problem.last
                inner = need[:, worst] & (problem.b >= edge)
                m_now = float(D[inner, worst].min()) if inner.any() else float(mins[worst])
                aim = 0.5 * (target + high)  # the crossing is usually nearer the short end: aim above the middle
                a = a_short + ((aim - m_short) / (m_now - m_short)) * (a - a_short)
                continue
        else:
            short = (float(mins[worst]), a.copy())
        # short of the band again without progress on the worst served minimum: the linearisations are
        # alternating, so this step also keeps what earlier iterates saw (below)
        stalled = not feasible and previous_worst is not None and float(mins[worst]) <= previous_worst + PROGRESS
        previous_worst = None if feasible else float(mins[worst])
        grads: list[np.ndarray] = []
        dists: list[float] = []
        closest_rows: list[tuple[int, int, bool]] = []
        for o, _, q_c, b_c, is_window_min, tangent in candidates:
            if o in served:
                also = remembered.get(o, frozenset()) if stalled else frozenset()
                pairs = candidate_pairs(problem, q_c, o, PAIR_BAND, also)
                remembered[o] = remembered.get(o, frozenset()) | {p for p, _, _ in pairs}
                closest_rows.append((len(grads) + int(np.argmin([d_pair for _, d_pair, _ in pairs])), o,
                                     is_window_min))
                # the window minimum does not change when a moves along the path's velocity at the minimum (that
                # only re-times the path there, to first order), so its gradient is orthogonal to that velocity.
                # At a smooth minimum in time the pair's gradient already is; where the path runs through an
                # obstacle's deepest point (a cone point of the distance) it is ~0 and along the path, and
                # stepping along it would only re-time the path: project it
                for _, d_pair, g_pair in pairs:
                    g = g_pair * b_c
                    if tangent is not None:
                        g = g - float(g @ tangent) * tangent
                    grads.append(g)
                    dists.append(d_pair)
        if not grads:
            break  # every served minimum is far above the band (no sample near it to linearise): see below
        G, d = np.array(grads), np.array(dists)
        # close to the band: a Gauss–Newton correction of each near-binding local minimum from the current
        # amplitude (re-solving the minimum-norm problem would oscillate as the witness points move): the worst
        # served obstacle's window minimum and the minima not above the band. Not a minimum above it: it does not
        # bind, and driving it down to the target too would move the amplitude away from the least one
        rows = [k for k, o, is_window_min in closest_rows if d[k] <= high or (is_window_min and o == worst)]
        if optimality_check:
            r = target - d + G @ a
            a_new = min_norm(G, r, lb, ub)
            if math.sqrt(float(a_new @ a_new)) >= (1.0 - SHRINK) * norm_a:
                settled = settle()  # (the least amplitude in the band found)
                if settled is not None:
                    return settled, served
                continue  # a self column below the band joined the served ones: optimise again from here
            cuts = (G, r)
        elif rows and d.min() > target - CORRECTION_BAND:
            Gn = G[rows]
            a_new = a + Gn.T @ solve_gram(Gn @ Gn.T, target - d[rows])
            lin = (G, target - d + G @ a)
        else:
            # far from it: the minimum-norm amplitude meeting every near pair's linearised constraint and the box.
            # When stalled, also those of the previous step: the window minimum is a minimum over times and
            # geometries and each linearisation an outer bound of where it reaches the target, so keeping the last
            # step's cuts stops the iterates alternating between two linearisations that each undo the other
            r = target - d + G @ a
            if stalled and cuts is not None:
                a_new = min_norm(np.vstack([G, cuts[0]]), np.concatenate([r, cuts[1]]), lb, ub)
            else:
                a_new = min_norm(G, r, lb, ub)
            cuts = lin = (G, r)
        step = a_new - a
        norm = math.sqrt(float(step @ step))
        if not np.isfinite(step).all() or norm < 1e-10:
            break
        if norm > MAX_STEP:  # a poor linearisation must not throw the arm across the workspace
            step *= MAX_STEP / norm
        a = np.minimum(np.maximum(a + step, lb), ub)
        if _cycling(a, history):
            break  # the iterates came back to where they were: more of the same steps cannot change the result
        history = [*history[-(LONGEST_CYCLE - 1):], a.copy()]
    if in_band and (best is None or best[0] >= min(e[0] for e in in_band) - 1e-12):
        settled = settle()  # the steps from it found no smaller amplitude in the band
        if settled is not None:
            return settled, served
    if best is not None:
        # no iterate in the band (or only larger ones), but one clears every obstacle (above the band): the window
        # minimum is continuous
        # in a and below the band at a = 0, so somewhere between the two it lies in the band
        # (the unserved self columns are left out of the search and checked at its answer; one below ``low`` there
        # joins the served ones and the search runs again, now with it)
        while True:
            a_band = band_search(problem, served, best[1], lb, ub, short, low, high, lazy=lazy)
            if a_band is None or clear_of_lazy(a_band):
                break
        settled = settle() if a_band is None else None
        if settled is not None:
            return settled, served
        if a_band is None:
            clear_of_lazy(best[1])  # (a self column below the band joins the served ones for a re-optimisation)
        return (best[1] if a_band is None else a_band), served
    if closest is None:  # the budget was spent before the first evaluation
        raise PlanningError(
            f"the local method's budget of {budget.queries if budget else 0} window queries was spent before the "
            f"window [{problem.t_s:.3f}, {problem.t_s + problem.period:.3f}] s could be optimised",
            constraint="clearance")
    distance, a_closest, worst = closest
    if distance >= clearance:
        # clear of the clearance at the samples, short of the margin the certificate wants: let it decide
        return a_closest, served
    error = PlanningError(
        f"obstacle {names[worst]!r} cannot be avoided with clearance {clearance:.4g} m by a deviation in the window "
        f"[{problem.t_s:.3f}, {problem.t_s + problem.period:.3f}] s within the joint position, velocity, acceleration "
        "and jerk limits: "
        f"best distance {distance:.4g} m, short by {clearance - distance:.3g} m",
        constraint="clearance",
        obstacle=names[worst],
        amount=float(clearance - distance),
    )
    # where the link is named (by plan(), once it gives up): the last grid evaluation's closest sample
    a_last, t_grid, D, need = problem.last
    if len(t_grid) == len(problem.t):
        k = int(np.argmin(np.where(need[:, worst], D[:, worst], np.inf)))
        error.where = (worst, problem.q_nom[k] + problem.b[k] * a_last)  # type: ignore[attr-defined]
    raise error

def _cycling(a: np.ndarray, history: list[np.ndarray]) -> bool:
    """Whether the iterate ``a`` is back within ``CYCLE`` (relative) of the one two to ``LONGEST_CYCLE`` steps before:
    the SQP's linearisations alternate between a few iterates (a 2-, 3- or 4-cycle, each step undoing the last; 4-cycles
    were seen in UR5 windows that cannot be solved), so the remaining
    iterations would only repeat them; the solver then ends as if they had run out (the band search from the best
    feasible iterate, or the failure of the closest one)."""
    scale = max(math.sqrt(float(a @ a)), 1e-3)
    return any(float(np.abs(a - h).max()) <= CYCLE * scale for h in history[-LONGEST_CYCLE:-1])

def band_search(problem: WindowProblem, served: set[int], a_over: np.ndarray, lb: np.ndarray, ub: np.ndarray,
                 short: tuple[float, np.ndarray] | None, low: float, high: float,
                 max_steps: int = 30, lazy: set[int] | frozenset[int] = frozenset()) -> np.ndarray | None:
    """An amplitude on the segment from no deviation (or the last iterate ``short`` of it, if a = 0 is outside the
    limit box) to ``a_over``, whose window minimum over all obstacles lies in ``[low, high]``: the minimum is
    continuous along the segment, below ``low`` at its start and above ``high`` at its end (Illinois regula falsi,
    which keeps a bracket). Obstacles found below ``low`` on the way join ``served``. None if the steps run out.

    ``lazy``: columns (the self columns) left out of the search while not in ``served``: not computed, so the
    caller must check them at the answer (:func:`optimise_window` does, and searches again with any found below
    ``low``; with none below ``low`` there the minimum over all columns is in the band too).

    The segment lies in the (convex) limit box when both its ends do, so the result keeps the limits.
    """
    threshold = high + CONSTRAINT_BAND
    target = 0.5 * (low + high)
    zero = np.zeros_like(a_over)
    a_lo = zero if np.all(lb <= 0.0) and np.all(ub >= 0.0) else (short[1] if short is not None else None)
    if a_lo is None:
        return None

    skip = sorted(set(lazy) - served)

    def worst(a: np.ndarray) -> float:
        if skip:
            mins, _ = problem.minima(a, threshold, skip)
            mins[skip] = np.inf  # not computed: checked by the caller at the answer
        else:
            mins, _ = problem.minima(a, threshold)
        served.update((mins < low).nonzero()[0].tolist())
        return float(mins.min())

    f_lo, f_hi = worst(a_lo) - target, worst(a_over) - target
    if not (f_lo + target < low and f_hi + target > high):
        return None
    lo, hi, side = 0.0, 1.0, 0
    for _ in range(max_steps):
        lam = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
        a = a_lo + lam * (a_over - a_lo)
        m = worst(a)
        if low <= m <= high:
            return a
        if m < low:
            lo, f_lo = lam, m - target
            if side < 0:
                f_hi *= 0.5  # Illinois: the same end moved twice, halve the other's weight
            side = -1
        else:
            hi, f_hi = lam, m - target
            if side > 0:
                f_lo *= 0.5
            side = 1
    return None
